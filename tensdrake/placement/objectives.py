"""The two kinds of placement objective, over 0/1 placement vectors c of a fixed size ||c||_1 = n.

* :class:`Quadratic`: S(c) = c^T Q c (the balanced sensitivity of ch. 6, eq. 6.5).
* :class:`MaxMin`: F(c) = min_r [ L_r . c + sum_p W_rp phi_p(c) ] (DEGC, DEGO and the balanced
  criterion of ch. 7.4): each row r is one mode, L_r its linear energies (a single mode: sum_j c_j b_rj^2),
  and phi_p a concave *piece* for the modes whose energy is not linear in c (a cluster of repeated modes,
  the geometric mean of controllability and observability).

Every piece is the minimum of a family of linear forms, phi(c) = min_u w(u) . c, so each member is a
global over-estimator (a *cut*) that is exact at the c it was taken at: the exact solver (``milp.py``)
keeps a few cuts and adds the one at each candidate it meets (outer approximation), and its optimum is
proven when no placement reaches the incumbent on the cut model.

All evaluations are vectorised over a stack of placements C (P x n) for enumeration and the GA.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import ModelError


def as_placements(C, n_vars: int) -> np.ndarray:
    """A (P, n_vars) float array of 0/1 rows from one vector or a stack.

    Args:
        C: one placement vector (n_vars,) or a stack (P, n_vars).
        n_vars: the number of candidates.

    Returns:
        The placements as a (P, n_vars) float array.

    Raises:
        ModelError: the vectors have another length.
    """
    C = np.atleast_2d(np.asarray(C, dtype=float))
    if C.shape[1] != n_vars:
        raise ModelError(f"placement vectors must have {n_vars} entries (got {C.shape[1]})")
    return C


# --------------------------------------------------------------------------------------------------
# Concave pieces
# --------------------------------------------------------------------------------------------------

def _min_eig(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest eigenvalue and its unit eigenvector of each symmetric k x k matrix in a stack (P, k, k)."""
    if M.shape[-1] == 1:
        return M[:, 0, 0], np.ones((M.shape[0], 1))
    lam, vec = np.linalg.eigh(M)
    return lam[:, 0], vec[:, :, 0]


def _directions(k: int) -> list[np.ndarray]:
    if k == 1:
        return [np.ones(1)]
    if k == 2:
        return [np.array([np.cos(t), np.sin(t)]) for t in np.arange(16) * np.pi / 16]
    e = np.eye(k)
    return [e[a] for a in range(k)] + [(e[a] + s * e[b]) / np.sqrt(2) for a in range(k) for b in range(a + 1, k)
                                       for s in (1, -1)]


@dataclass
class MinEig:
    """phi(c) = lambda_min(sum_j c_j G_j), G_j (n, k, k) positive semidefinite (a cluster's Gramian block).

    The cut at c is w_j = u^T G_j u with u the eigenvector of the smallest eigenvalue at c (the
    Rayleigh quotient is linear in c for a fixed u, and lambda_min is its minimum over unit u).

    Args:
        G: the candidates' blocks G_j, (n, k, k), each positive semidefinite.
    """
    G: np.ndarray

    def __post_init__(self):
        self.G = np.asarray(self.G, dtype=float)

    @property
    def k(self) -> int:
        """The cluster's size (the blocks are k x k)."""
        return self.G.shape[1]

    def matrix(self, C: np.ndarray) -> np.ndarray:
        """sum_j c_j G_j for each placement.

        Args:
            C: placements, (P, n).

        Returns:
            The matrices, (P, k, k).
        """
        return np.einsum("pj,jab->pab", C, self.G)

    def values(self, C: np.ndarray) -> np.ndarray:
        """phi at each placement.

        Args:
            C: placements, (P, n).

        Returns:
            phi(c) per placement, (P,).
        """
        if self.k == 1:
            return C @ self.G[:, 0, 0]
        if self.k == 2:   # closed form, for enumeration speed
            p, q, r = (C @ self.G.reshape(-1, 4)[:, [0, 3, 1]]).T
            return np.maximum(0.5 * (p + q) - np.hypot(0.5 * (p - q), r), 0.0)
        return _min_eig(self.matrix(C))[0]

    def cut(self, c: np.ndarray) -> np.ndarray:
        """The linear over-estimator of phi that is exact at c.

        Args:
            c: one placement, (n,).

        Returns:
            Its coefficients w, (n,): phi(c') <= w . c' for every c', with equality at c.
        """
        _, u = _min_eig(self.matrix(c[None]))
        return np.einsum("a,jab,b->j", u[0], self.G, u[0])

    def initial_cuts(self) -> list[np.ndarray]:
        """A first outer model: for a pair, 16 directions spaced 11.25 degrees (over-estimating lambda_min by
        at most 1 % of the eigenvalue spread); for larger clusters the basis vectors and their +-45 degree
        combinations.

        Returns:
            The cuts' coefficient vectors, each (n,).
        """
        return [np.einsum("a,jab,b->j", u, self.G, u) for u in _directions(self.k)]


@dataclass
class GeoMean:
    """phi(c) = sqrt(lambda_min(Gc(c)) lambda_min(Go(c))): the least controllable and the least
    observable direction of a mode cluster together (the balanced criterion; for one mode it is the
    Hankel singular value of the diagonal Gramians, sqrt(W_c,ii W_o,ii)).

    Concave (the geometric mean is concave and increasing, lambda_min concave), and
    sqrt(x y) = min_{s > 0} (s x + y / s) / 2, so the cut at c is (s u^T Gc_j u + v^T Go_j v / s) / 2
    with u, v the eigenvectors of the smallest eigenvalues and s = sqrt(y / x) at c.

    Args:
        Gc: the candidates' controllability blocks, (n, k, k).
        Go: their observability blocks, (n, k, k).
        S_MAX: the cap on s where one side is zero (the cut is then exact to about 1 / S_MAX).
    """
    Gc: np.ndarray
    Go: np.ndarray
    S_MAX: float = field(default=1e4, repr=False)   # caps s where one side is zero (cut exact to ~1/S_MAX;
                                                    # larger caps make the LPs ill-conditioned)

    def __post_init__(self):
        self.Gc = np.asarray(self.Gc, dtype=float)
        self.Go = np.asarray(self.Go, dtype=float)
        # scale so that the two sides have equal size at the full placement: s stays near 1
        xc = _min_eig(np.einsum("jab->ab", self.Gc)[None])[0][0]
        xo = _min_eig(np.einsum("jab->ab", self.Go)[None])[0][0]
        self._s0 = float(np.sqrt(xo / xc)) if xc > 0 and xo > 0 else 1.0
        self._c, self._o = MinEig(self.Gc), MinEig(self.Go)

    def values(self, C: np.ndarray) -> np.ndarray:
        """phi at each placement.

        Args:
            C: placements, (P, n).

        Returns:
            phi(c) per placement, (P,).
        """
        x, y = self._c.values(C), self._o.values(C)
        return np.sqrt(np.clip(x, 0, None) * np.clip(y, 0, None))

    def _cut(self, u, v, s) -> np.ndarray:
        return 0.5 * (s * np.einsum("a,jab,b->j", u, self.Gc, u) + np.einsum("a,jab,b->j", v, self.Go, v) / s)

    def cut(self, c: np.ndarray) -> np.ndarray:
        """The linear over-estimator of phi that is exact at c (up to the cap on s).

        Args:
            c: one placement, (n,).

        Returns:
            Its coefficients w, (n,).
        """
        x, u = _min_eig(np.einsum("j,jab->ab", c, self.Gc)[None])
        y, v = _min_eig(np.einsum("j,jab->ab", c, self.Go)[None])
        x, y = max(float(x[0]), 0.0), max(float(y[0]), 0.0)
        lo, hi = self._s0 / self.S_MAX, self._s0 * self.S_MAX
        s = np.clip(np.sqrt(y / x), lo, hi) if x > 0 else hi
        return self._cut(u[0], v[0], s)

    def initial_cuts(self) -> list[np.ndarray]:
        """A first outer model: cuts along a few directions and three scales s.

        Returns:
            The cuts' coefficient vectors, each (n,).
        """
        dirs = _directions(self.Gc.shape[1])
        dirs = dirs[::2] if len(dirs) == 16 else dirs
        return [self._cut(u, u, f * self._s0) for f in (0.5, 1.0, 2.0) for u in dirs]


# --------------------------------------------------------------------------------------------------
# Objectives
# --------------------------------------------------------------------------------------------------

@dataclass
class Quadratic:
    """S(c) = c^T Q c with Q symmetric (ch. 6, eq. 6.5). Called on placements C, it returns S per placement.

    Args:
        Q: a finite square matrix (symmetrised here).
        names: one label per variable (cable labels), or None.

    Raises:
        ModelError: Q is not a finite square matrix.
    """
    Q: np.ndarray
    names: list[str] | None = None    # one per variable (cable labels)

    def __post_init__(self):
        Q = np.asarray(self.Q, dtype=float)
        if Q.ndim != 2 or Q.shape[0] != Q.shape[1] or not np.all(np.isfinite(Q)):
            raise ModelError(f"Q must be a finite square matrix (got shape {Q.shape})")
        self.Q = 0.5 * (Q + Q.T)

    @property
    def n_vars(self) -> int:
        """The number of candidates."""
        return self.Q.shape[0]

    def __call__(self, C) -> np.ndarray:
        C = as_placements(C, self.n_vars)
        return np.einsum("pi,ij,pj->p", C, self.Q, C)


@dataclass
class MaxMin:
    """F(c) = min_r row_r(c), row_r(c) = L_r . c + sum_p W_rp phi_p(c) (see the module docstring).

    ``rows`` names the rows (modes). Rows with all-zero data are refused: they would make F = 0
    for every placement (the caller drops modes no candidate can reach and says so). Called on placements
    C, it returns F per placement.

    Args:
        linear: L, (R, n), each >= 0.
        pieces: the concave pieces phi_p (:class:`MinEig`, :class:`GeoMean`).
        weights: W, (R, P), each >= 0 (None: no pieces used).
        rows: the rows' names (None: ``row 1``, ...).

    Raises:
        ModelError: a negative energy or weight.
    """
    linear: np.ndarray                       # (R, n)
    pieces: list = field(default_factory=list)
    weights: np.ndarray | None = None        # (R, P)
    rows: list[str] | None = None

    def __post_init__(self):
        self.linear = np.atleast_2d(np.asarray(self.linear, dtype=float))
        R = self.linear.shape[0]
        P = len(self.pieces)
        self.weights = np.zeros((R, P)) if self.weights is None else np.asarray(self.weights, dtype=float).reshape(R, P)
        if np.any(self.linear < 0) or np.any(self.weights < 0):
            raise ModelError("MaxMin: energies and weights must be >= 0")
        if self.rows is None:
            self.rows = [f"row {r + 1}" for r in range(R)]

    @property
    def n_vars(self) -> int:
        """The number of candidates."""
        return self.linear.shape[1]

    def piece_values(self, C) -> np.ndarray:
        """Every piece at every placement.

        Args:
            C: placements, one 0/1 vector (n_vars,) or a stack (P, n_vars).

        Returns:
            phi_p(c), (P, n_pieces).
        """
        C = as_placements(C, self.n_vars)
        if not self.pieces:
            return np.zeros((C.shape[0], 0))
        return np.column_stack([p.values(C) for p in self.pieces])

    def row_values(self, C) -> np.ndarray:
        """Every row at every placement.

        Args:
            C: placements, one 0/1 vector (n_vars,) or a stack (P, n_vars).

        Returns:
            row_r(c), (P, R).
        """
        C = as_placements(C, self.n_vars)
        out = C @ self.linear.T
        if self.pieces:
            out = out + self.piece_values(C) @ self.weights.T
        return out

    def __call__(self, C) -> np.ndarray:
        return self.row_values(C).min(axis=1)

    def row(self, r: int) -> "MaxMin":
        """The single row r as its own objective (its maximum is the normaliser of ch. 7.4).

        Args:
            r: the row's index, 0-based.

        Returns:
            A one-row objective with only the pieces that row uses.
        """
        used = np.flatnonzero(self.weights[r] > 0)
        return MaxMin(self.linear[r:r + 1], [self.pieces[p] for p in used], self.weights[r:r + 1, used],
                      [self.rows[r]])

    def scaled(self, factors) -> "MaxMin":
        """Each row divided by its factor (the normalisers): F = min_r row_r / N_r.

        Args:
            factors: N_r, one per row, each > 0.

        Returns:
            The scaled objective.

        Raises:
            ModelError: a factor is not positive.
        """
        f = np.asarray(factors, dtype=float).reshape(-1, 1)
        if np.any(f <= 0):
            raise ModelError("MaxMin.scaled: normalisers must be positive")
        return MaxMin(self.linear / f, self.pieces, self.weights / f, self.rows)

    def upper_bounds(self) -> np.ndarray:
        """Each piece's value at the full placement (pieces grow with c: an upper bound of t_p).

        Returns:
            The bounds, (n_pieces,).
        """
        return self.piece_values(np.ones(self.n_vars))[0]
