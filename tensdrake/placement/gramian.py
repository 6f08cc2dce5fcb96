"""Vibration placement criteria of thesis ch. 7.4 from the modal state space (7.19-7.21), at one or
several operating points.

At an operating point the almost-balanced modal model has, for element j placed, the input column
b_j = Phi^T h_j (J_a = Pi H S_a, eq. 7.17) and the output row c_j = g_j b_j^T Omega^-1
(C = k_s L0^-1 J_s Phi Omega^-1, eq. 7.21; g_j the sensing gain k_s / l0). With light modal damping
the Gramians are block diagonal by mode, and their mode-i entries are (eqs. 7.24, 7.29)

    W_c,ii = sum_j a_j b_ij^2 / (4 zeta_i Omega_i),   W_o,ii = sum_j s_j g_j^2 b_ij^2 / (Omega_i^2 4 zeta_i Omega_i).

The criteria divide each mode's energy by its best value over all placements of the same size, so the
factor 1 / (4 zeta_i Omega_i) cancels: only b, g and Omega matter.

* DEGC (7.25/7.26) uses E^c_i(a) = sum_j a_j b_ij^2, DEGO (7.30/7.31) E^o_i(s) = sum_j s_j g_j^2 b_ij^2 / Omega_i^2,
  the balanced criterion (7.35) on the almost-balanced model (the one the thesis used) the Hankel
  singular value of the diagonal Gramians, sqrt(E^c_i(p) E^o_i(p)), with collocated a = s = p.
* **Repeated modes.** Within a cluster of equal frequencies the eigenvectors are any orthonormal
  basis of the eigenspace, and the per-mode entries above depend on that choice. ``basis_free=True``
  (default) treats each cluster as one subspace: its energy is the smallest eigenvalue of the
  cluster's Gramian block, lambda_min(sum_j a_j b_Cj b_Cj^T) (the least controllable direction in the
  subspace), the same for every mode of the cluster; for the balanced criterion the geometric mean of
  the least controllable and the least observable direction. These are invariant under any rotation
  within the cluster and reduce to the thesis's entries for a single mode. ``basis_free=False`` is the
  thesis's per-mode definition, in whatever basis the eigensolver returned.
* **Operating points.** ``multi_op="text"`` is (7.26)/(7.31)/(7.35) as printed: each mode's energies
  summed over the operating points, divided by the best such sum. ``multi_op="files"`` is how the
  author's files compute it: each operating point's ratio E_ik / max E_ik, averaged over the points.

The normalisers (each mode's best value over all placements of the size) are exact: the sum of the n
largest coefficients for an energy linear in the placement, an exact mixed-integer solve otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .. import fem as fem_mod
from ..model import ModelError
from .heuristic import combinations
from .milp import AUTO_ENUMERATION, solve_exact
from .objectives import GeoMean, MaxMin, MinEig

CRITERIA = ("degc", "dego", "debi")
MULTI_OP = ("text", "files")
CLUSTER_RTOL = 1e-6   # relative frequency gap below which modes count as repeated (symmetric pairs: ~1e-13)
ZERO_RTOL = 1e-12     # a mode whose total energy is below this x the largest is unreachable by any element


@dataclass(frozen=True)
class ModalData:
    """The modal model of one operating point, for placement.

    ``b`` (modes x candidates): Phi^T h_j for each candidate element j (mass-normalised modes);
    ``gain``: sensing gains g_j (N/m); ``omega``: natural angular frequencies (rad/s), ascending.

    Args:
        omega: the natural angular frequencies, rad/s, ascending, (m,).
        b: Phi^T h_j per candidate, (m, n).
        gain: the sensing gains g_j = k_s / l0, N/m, (n,).
        candidates: the candidates' element names.
        label: the operating point's name.
        zeta: the modal damping ratios, (m,), or None.
        inactive: candidates that are slack here (their columns are zero).
        positions: the node positions of this operating point, (n_nodes, 3), m, for drawing.
        numbers: the candidates' 1-based cable numbers when some cables are left out.
    """
    omega: np.ndarray
    b: np.ndarray
    gain: np.ndarray
    candidates: list[str]
    label: str = ""
    zeta: np.ndarray | None = None
    inactive: tuple[str, ...] = ()     # candidates that are slack here (their columns are zero)
    positions: np.ndarray | None = None   # node positions (n_nodes, 3) of this operating point, for drawing
    numbers: tuple[int, ...] = ()      # the candidates' 1-based cable numbers when some cables are left out

    @property
    def n_modes(self) -> int:
        """The number of modes m."""
        return self.omega.size

    def rotated(self, rng, cluster_rtol: float = CLUSTER_RTOL) -> "ModalData":
        """The same model with a random orthogonal basis inside every cluster of repeated modes.

        Args:
            rng: a numpy random generator.
            cluster_rtol: the relative frequency gap below which modes count as repeated.

        Returns:
            The rotated model.
        """
        b = self.b.copy()
        for C in clusters(self.omega, cluster_rtol):
            if C.size > 1:
                Qr, _ = np.linalg.qr(rng.normal(size=(C.size, C.size)))
                b[C] = Qr.T @ b[C]
        return ModalData(self.omega, b, self.gain, self.candidates, self.label, self.zeta, self.inactive,
                         self.positions, self.numbers)


def modal_data_from_matrices(M: np.ndarray, K: np.ndarray, J: np.ndarray, gain, candidates, label: str = "",
                             zeta=0.01, inactive=(), positions=None) -> ModalData:
    """ModalData from mass and stiffness matrices and the force Jacobian J (DOF x candidates, J = Pi H S_a):
    the generalised eigenproblem, mass-normalised; zero and negative (unstable) modes are refused.
    ``inactive`` candidates (slack cables: they can neither pull nor sense) get zero columns.

    Args:
        M: the mass matrix, (d, d).
        K: the stiffness matrix, (d, d).
        J: the force Jacobian, (d, n).
        gain: the sensing gains, N/m, (n,).
        candidates: the candidates' names.
        label: the operating point's name.
        zeta: the modal damping ratio(s).
        inactive: names of slack candidates.
        positions: the node positions, for drawing.

    Returns:
        The :class:`ModalData`.

    Raises:
        ModelError: a zero or negative stiffness mode (not a stable equilibrium).
    """
    lam, Phi = scipy.linalg.eigh(K, M)
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    if np.any(lam <= fem_mod.ZERO_TOL * scale):
        bad = int(np.sum(lam <= fem_mod.ZERO_TOL * scale))
        raise ModelError(f"{label or 'operating point'}: {bad} zero or negative stiffness mode(s): not a stable "
                         f"equilibrium, no placement criterion")
    omega = np.sqrt(lam)
    Phi = Phi * np.sign(Phi[np.argmax(np.abs(Phi), axis=0), np.arange(Phi.shape[1])])
    z = np.broadcast_to(np.asarray(zeta, float), omega.shape).copy()
    b = Phi.T @ J
    names = list(candidates)
    off = [names.index(c) for c in inactive]
    b[:, off] = 0.0
    gain = np.asarray(gain, float).copy()
    gain[off] = 0.0
    return ModalData(omega, b, gain, names, label, z, tuple(inactive), positions)


def modal_data(fem: fem_mod.FEM, candidates=None, m: fem_mod.Modes | None = None, label: str = "",
               zeta=0.01) -> ModalData:
    """ModalData from a FEM: candidates are element names (default: every cable, as the thesis).
    Rigid / zero modes that the FEM excludes are left out here too; slack candidates get zero columns.

    Args:
        fem: the FEM at the operating point.
        candidates: element names (None: every cable).
        m: its modes, if already computed (None: computed here).
        label: the operating point's name (default: the model's).
        zeta: the modal damping ratio(s).

    Returns:
        The :class:`ModalData`.

    Raises:
        ModelError: no candidate elements.
    """
    m = fem_mod.modes(fem) if m is None else m
    names = fem.cable_names if candidates is None else list(candidates)
    if not names:
        raise ModelError(f"{fem.model.name}: no candidate elements for placement")
    idx = [fem.element_index(n) for n in names]
    slack = tuple(n for n in names if n in fem.slack)
    PiH = fem.basis.T @ fem_mod.nodal_equilibrium_matrix(fem.positions[:, :fem.dim], fem.nodes)
    b = m.Phi.T @ PiH[:, idx]
    gain = fem.gain[idx].copy()
    off = [names.index(c) for c in slack]
    b[:, off] = 0.0
    gain[off] = 0.0
    z = np.broadcast_to(np.asarray(zeta, float), m.omega.shape).copy()
    return ModalData(m.omega.copy(), b, gain, names, label or fem.model.name, z, slack, fem.positions.copy())


def clusters(omega: np.ndarray, rtol: float = CLUSTER_RTOL) -> list[np.ndarray]:
    """Groups of consecutive modes whose frequencies agree to ``rtol`` (ascending omega).

    Args:
        omega: the frequencies, ascending.
        rtol: the relative gap below which modes count as repeated.

    Returns:
        The clusters, each an array of 0-based mode indices.
    """
    out, cur = [], [0]
    for i in range(1, omega.size):
        if omega[i] - omega[cur[-1]] <= rtol * omega[i]:
            cur.append(i)
        else:
            out.append(np.array(cur))
            cur = [i]
    out.append(np.array(cur))
    return out


# --------------------------------------------------------------------------------------------------
# Mode energies E_ik(c) at every operating point
# --------------------------------------------------------------------------------------------------

@dataclass
class ModeEnergies:
    """E_ik(c) for operating point k and mode i: linear[k, i] . c, or piece piece_of[k, i] when >= 0.

    Args:
        linear: the linear energies, (K, m, n).
        pieces: the concave pieces (:class:`~tensdrake.placement.objectives.MinEig`,
            :class:`~tensdrake.placement.objectives.GeoMean`).
        piece_of: (K, m) int: the piece of each entry, -1 for a linear one.
        modes: the kept modes' 0-based indices into each operating point's modes.
        dropped: the modes no candidate reaches (0-based).
        labels: the operating points' names.
        candidates: the candidates' names.
        frequencies_Hz: the kept modes' frequencies at the first operating point, Hz.
    """
    linear: np.ndarray          # (K, m, n)
    pieces: list
    piece_of: np.ndarray        # (K, m) int
    modes: np.ndarray           # kept mode indices (0-based) into each operating point's modes
    dropped: list[int]          # modes no candidate reaches (0-based)
    labels: list[str]
    candidates: list[str] = field(default_factory=list)
    frequencies_Hz: np.ndarray | None = None   # of the kept modes at the first operating point

    @property
    def shape(self):
        """(K, m): operating points by kept modes."""
        return self.linear.shape[:2]

    def values(self, C) -> np.ndarray:
        """Every energy at every placement.

        Args:
            C: placements, one (n,) or a stack (P, n).

        Returns:
            E_ik(c), (P, K, m).
        """
        C = np.atleast_2d(np.asarray(C, float))
        out = np.einsum("pj,kij->pki", C, self.linear)
        if self.pieces:
            pv = np.column_stack([p.values(C) for p in self.pieces])
            k, i = np.nonzero(self.piece_of >= 0)
            out[:, k, i] = pv[:, self.piece_of[k, i]]
        return out

    def row(self, weights: np.ndarray) -> MaxMin:
        """The MaxMin with row i = sum_k weights[k, i] E_ik (weights (K, m) >= 0).

        Args:
            weights: (K, m), each >= 0.

        Returns:
            The :class:`~tensdrake.placement.objectives.MaxMin`, one row per kept mode.
        """
        K, m, n = self.linear.shape
        lin = np.einsum("ki,kij->ij", weights * (self.piece_of < 0), self.linear)
        W = np.zeros((m, len(self.pieces)))
        for k, i in zip(*np.nonzero(self.piece_of >= 0)):
            W[i, self.piece_of[k, i]] += weights[k, i]
        return MaxMin(lin, self.pieces, W, [f"mode {i + 1}" for i in self.modes])


def mode_energies(ops: list[ModalData], criterion: str = "degc", basis_free: bool = True,
                  cluster_rtol: float = CLUSTER_RTOL, modes=None) -> ModeEnergies:
    """The energies of every mode at every operating point for ``criterion`` (module docstring).

    ``modes``: 0-based mode indices to keep (default all); modes that no candidate reaches at any
    operating point are dropped and listed in ``dropped``.

    Args:
        ops: the modal models of the operating points (same modes and candidates).
        criterion: ``degc``, ``dego`` or ``debi`` (the balanced criterion).
        basis_free: treat each cluster of repeated modes as one subspace (module docstring).
        cluster_rtol: the relative frequency gap below which modes count as repeated.
        modes: 0-based mode indices to keep (None: all).

    Returns:
        The :class:`ModeEnergies`.

    Raises:
        ModelError: an unknown criterion, no or mismatched operating points, bad mode indices, or no
            mode reached by any candidate.
    """
    if criterion not in CRITERIA:
        raise ModelError(f"criterion must be one of {CRITERIA} (got {criterion!r})")
    if not ops:
        raise ModelError("need at least one operating point")
    m, n = ops[0].b.shape
    for op in ops:
        if op.b.shape != (m, n) or op.candidates != ops[0].candidates:
            raise ModelError(f"operating point {op.label!r}: {op.b.shape[0]} modes x {op.b.shape[1]} candidates; "
                             f"every operating point needs the same modes and candidates ({m} x {n})")
    keep = np.arange(m) if modes is None else np.asarray(modes, int)
    if keep.size == 0 or keep.min() < 0 or keep.max() >= m:
        raise ModelError(f"modes must be indices in 0..{m - 1}")
    K = len(ops)
    linear = np.zeros((K, m, n))
    piece_of = -np.ones((K, m), int)
    pieces = []
    for k, op in enumerate(ops):
        bc2 = op.b ** 2
        bo2 = bc2 * op.gain[None, :] ** 2 / op.omega[:, None] ** 2
        groups = clusters(op.omega, cluster_rtol) if basis_free else [np.array([i]) for i in range(m)]
        for C in groups:
            if C.size == 1 and criterion != "debi":
                linear[k, C[0]] = bc2[C[0]] if criterion == "degc" else bo2[C[0]]
                continue
            bC = op.b[C].T                                             # (n, |C|)
            Gc = np.einsum("ja,jb->jab", bC, bC)
            scale = op.gain[:, None] / op.omega[C][None, :]
            bO = bC * scale
            Go = np.einsum("ja,jb->jab", bO, bO)
            piece = {"degc": lambda: MinEig(Gc), "dego": lambda: MinEig(Go), "debi": lambda: GeoMean(Gc, Go)}[criterion]()
            pieces.append(piece)
            piece_of[k, C] = len(pieces) - 1
    full = ModeEnergies(linear, pieces, piece_of, np.arange(m), [], [op.label for op in ops])
    total = full.values(np.ones(n))[0].sum(axis=0)                    # (m,)
    reach = total > ZERO_RTOL * total.max()
    kept = np.array([i for i in keep if reach[i]], int)
    dropped = [int(i) for i in keep if not reach[i]]
    if kept.size == 0:
        raise ModelError("no mode is reached by any candidate element")
    used = sorted({int(p) for p in piece_of[:, kept].ravel() if p >= 0})
    remap = {p: q for q, p in enumerate(used)}
    po = np.vectorize(lambda p: remap.get(int(p), -1))(piece_of[:, kept]) if used else -np.ones((K, kept.size), int)
    return ModeEnergies(linear[:, kept], [pieces[p] for p in used], po.astype(int), kept, dropped, full.labels,
                        list(ops[0].candidates), ops[0].omega[kept] / (2 * np.pi))


# --------------------------------------------------------------------------------------------------
# Normalisers and the criterion
# --------------------------------------------------------------------------------------------------

def best_row_values(rows: MaxMin, n: int, engine: str = "auto") -> np.ndarray:
    """Each row's maximum over ||c||_1 = n, exactly: the n largest coefficients of a linear row; for
    rows with pieces one enumeration of every placement when it is small (``engine`` "auto" or
    "enumerate"), otherwise an exact solve per row.

    Args:
        rows: the objective whose rows are maximised.
        n: the number of elements placed.
        engine: the exact solver's engine (:func:`~tensdrake.placement.milp.solve_exact`).

    Returns:
        Each row's maximum, (R,).
    """

    R, N = rows.linear.shape
    out = np.sort(rows.linear, axis=1)[:, ::-1][:, :n].sum(axis=1)
    nonlinear = np.flatnonzero(rows.weights.sum(axis=1) > 0)
    if nonlinear.size == 0:
        return out
    if engine == "enumerate" or (engine == "auto" and math.comb(N, n) <= AUTO_ENUMERATION):
        used = np.flatnonzero(rows.weights[nonlinear].sum(axis=0) > 0)      # evaluate only these pieces
        sub = MaxMin(rows.linear[nonlinear], [rows.pieces[p] for p in used], rows.weights[np.ix_(nonlinear, used)])
        best = np.full(nonlinear.size, -np.inf)
        for C in combinations(N, n):
            best = np.maximum(best, sub.row_values(C).max(axis=0))
        out[nonlinear] = best
        return out
    for r in nonlinear:
        out[r] = solve_exact(rows.row(int(r)), n, engine=engine).objective
    return out


@dataclass
class Criterion:
    """A normalised max-min criterion at size n, ready for a solver, with what it was built from.

    ``objective`` is min_i row_i(c) / N_i over the modes that some placement of this size reaches
    (``reachable``). A mode that none reaches (a cluster of m repeated modes needs at least m elements:
    one input column cannot control a two-dimensional eigenspace) has criterion 0 for every
    placement; the solver then still picks the best placement for the reachable modes, and
    :meth:`value` reports the criterion as defined (0).

    Args:
        objective: the normalised max-min objective over the reachable modes.
        n: the number of elements placed.
        energies: the mode energies it was built from.
        weights: (K, m), the weights of E_ik in row i (before the normaliser).
        normalisers: (m,), N_i(n) (0 where unreachable).
        op_normalisers: (K, m), max E_ik over placements of size n.
        reachable: (m,) bool.
        kind: the criterion (``degc``, ``dego``, ``debi``).
        multi_op: ``text`` or ``files`` (module docstring).
    """
    objective: MaxMin
    n: int
    energies: ModeEnergies
    weights: np.ndarray          # (K, m) weights of E_ik in row i (before the normaliser)
    normalisers: np.ndarray      # (m,) N_i(n) (0 where unreachable)
    op_normalisers: np.ndarray   # (K, m): max E_ik over placements of size n
    reachable: np.ndarray        # (m,) bool
    kind: str
    multi_op: str

    def ratios(self, c) -> np.ndarray:
        """row_i(c) / N_i for every mode (0 for the unreachable ones).

        Args:
            c: one placement, (n,).

        Returns:
            The ratios, (m,).
        """
        out = np.zeros(self.reachable.size)
        out[self.reachable] = self.objective.row_values(c)[0]
        return out

    def value(self, c) -> float:
        """The criterion as defined: the smallest ratio over every mode (0 if one is unreachable).

        Args:
            c: one placement, (n,).

        Returns:
            The criterion's value.
        """
        return float(self.ratios(c).min())


def op_normalisers(energies: ModeEnergies, n: int, engine: str = "auto") -> np.ndarray:
    """(K, m): each operating point's best value of each mode at size n (exact: sorting for the
    linear energies, one enumeration for all the others when it is small, else an exact solve each).

    Args:
        energies: the mode energies.
        n: the number of elements placed.
        engine: the exact solver's engine.

    Returns:
        The normalisers, (K, m).
    """

    K, m, N = energies.linear.shape
    out = np.sort(energies.linear, axis=2)[:, :, ::-1][:, :, :n].sum(axis=2)
    has_piece = energies.piece_of >= 0
    if not has_piece.any():
        return out
    if engine == "enumerate" or (engine == "auto" and math.comb(N, n) <= AUTO_ENUMERATION):
        best = np.full((K, m), -np.inf)
        for C in combinations(N, n):
            best = np.maximum(best, energies.values(C).max(axis=0))
        return np.where(has_piece, best, out)
    for k in range(K):
        w = np.zeros((K, m))
        w[k] = 1.0
        out[k] = best_row_values(energies.row(w), n, engine)
    return out


def build_criterion(energies: ModeEnergies, n: int, kind: str, multi_op: str = "text", engine: str = "auto",
                    op_norm: np.ndarray | None = None) -> Criterion:
    """DEGC/DEGO/balanced criterion of size n (module docstring): F(c) = min_i row_i(c) / N_i(n).

    Args:
        energies: the mode energies.
        n: the number of elements placed.
        kind: the criterion's name, kept in the result.
        multi_op: ``text`` or ``files`` (module docstring).
        engine: the exact solver's engine for the normalisers.
        op_norm: the per-point normalisers if already known, (K, m).

    Returns:
        The :class:`Criterion`.

    Raises:
        ModelError: an unknown ``multi_op``, or no mode reachable with n elements.
    """
    if multi_op not in MULTI_OP:
        raise ModelError(f"multi_op must be one of {MULTI_OP} (got {multi_op!r})")
    K, m = energies.shape
    if op_norm is None:
        op_norm = op_normalisers(energies, n, engine) if (multi_op == "files" or K == 1) else None
    if multi_op == "files":
        # an operating point where no placement of this size reaches the mode contributes ratio 0
        reached = op_norm > ZERO_RTOL * energies.values(np.ones(energies.linear.shape[2]))[0]
        weights = np.where(reached, 1.0 / (K * np.where(reached, op_norm, 1.0)), 0.0)
    else:
        weights = np.ones((K, m))
    rows = energies.row(weights)
    if multi_op == "files":
        norm = np.ones(m)
    elif K == 1:
        norm = op_norm[0].copy()
    else:
        norm = best_row_values(rows, n, engine)
    full = rows.row_values(np.ones(rows.n_vars))[0]
    reach = norm > ZERO_RTOL * full
    if multi_op == "files":   # a mode reached at no operating point
        reach = np.any(op_norm > ZERO_RTOL * energies.values(np.ones(rows.n_vars))[0], axis=0)
    if not reach.any():
        raise ModelError(f"no mode can be reached with {n} element(s)")
    norm = np.where(reach, norm, 0.0)
    obj = MaxMin(rows.linear[reach] / norm[reach, None], rows.pieces, rows.weights[reach] / norm[reach, None],
                 [rows.rows[i] for i in np.flatnonzero(reach)])
    if op_norm is None:
        op_norm = op_normalisers(energies, n, engine)
    return Criterion(obj, n, energies, weights, norm, op_norm, reach, kind, multi_op)
