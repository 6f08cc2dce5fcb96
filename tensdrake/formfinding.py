"""Form finding of pin-jointed tensegrities by the force density method (Schek 1974).

Each element e = (i, j) carries a force density q_e = force / length (cables > 0, struts < 0). Nodal
equilibrium with external loads p is linear in the coordinates,

    D x = p,     D = C^T diag(q) C    (the force-density matrix, n_nodes x n_nodes; C the incidence),

one system per coordinate direction. With fixed nodes the free coordinates follow from
D_ff x_f = p_f - D_fs x_s. A self-stressed structure (p = 0) needs D (or D_ff) singular, and its shape
lies in the null space: that is how the twist of a regular prism *comes out* of the force densities.

Regular p-prism (struts per stage p, bottom node i, top node i, 0-based):
bottom cables (i, i+1), top cables (i, i+1), vertical cables (bottom i, top i), struts (bottom i,
top i+1). Its self-stress relative to the strut force density -1 is bottom = top = 1 / (2 sin(pi/p))
(1/sqrt(3) for p = 3) and vertical = 1; the top ring is turned by pi/2 - pi/p along the verticals,
i.e. pi/2 + pi/p (150 deg for p = 3) along the struts, as in the S3 reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .model import ModelError


# --------------------------------------------------------------------------------------------------
# General force density method
# --------------------------------------------------------------------------------------------------

def incidence_matrix(connectivity, n_nodes: int) -> np.ndarray:
    """C (n_elements x n_nodes): +1 at the first node of each element, -1 at the second."""
    ij = np.asarray(connectivity, dtype=int).reshape(-1, 2)
    if ij.size and (ij.min() < 0 or ij.max() >= n_nodes):
        raise ModelError(f"connectivity refers to node {ij.max() if ij.max() >= n_nodes else ij.min()}, "
                         f"outside 0..{n_nodes - 1}")
    if np.any(ij[:, 0] == ij[:, 1]):
        raise ModelError("connectivity: an element joins a node to itself")
    C = np.zeros((len(ij), n_nodes))
    C[np.arange(len(ij)), ij[:, 0]] = 1.0
    C[np.arange(len(ij)), ij[:, 1]] = -1.0
    return C


def force_density_matrix(connectivity, force_densities, n_nodes: int) -> np.ndarray:
    """D = C^T diag(q) C. ``force_densities`` may be complex-free floats of any sign."""
    C = incidence_matrix(connectivity, n_nodes)
    q = np.asarray(force_densities, dtype=float).ravel()
    if q.shape[0] != C.shape[0]:
        raise ModelError(f"{q.shape[0]} force densities given for {C.shape[0]} elements")
    return C.T @ (q[:, None] * C)


def solve_fixed_nodes(connectivity, force_densities, positions, fixed, loads=None) -> np.ndarray:
    """Schek's linear FDM: the free nodes' positions (n_nodes x 3 returned, fixed rows kept) in
    equilibrium under ``loads`` (n_nodes x 3, N) with the given force densities."""
    x = np.array(positions, dtype=float)
    n = x.shape[0]
    fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed)
    if fixed.dtype != bool:
        mask = np.zeros(n, bool)
        mask[fixed] = True
        fixed = mask
    D = force_density_matrix(connectivity, force_densities, n)
    p = np.zeros((n, 3)) if loads is None else np.asarray(loads, dtype=float)
    free = ~fixed
    Dff = D[np.ix_(free, free)]
    if np.linalg.matrix_rank(Dff) < Dff.shape[0]:
        raise ModelError("force-density matrix of the free nodes is singular: these force densities "
                         "admit a self-stress, the shape is not fixed by the supports")
    x[free] = np.linalg.solve(Dff, p[free] - D[np.ix_(free, fixed)] @ x[fixed])
    return x


def nodal_equilibrium_matrix(positions, connectivity, free=None) -> np.ndarray:
    """Pin-jointed equilibrium matrix (3 n_free x n_elements): A t = f for element tensions t (N) and
    external node forces f; rows of fixed nodes are dropped."""
    x = np.asarray(positions, dtype=float)
    ij = np.asarray(connectivity, dtype=int).reshape(-1, 2)
    n = x.shape[0]
    A = np.zeros((n, 3, len(ij)))
    d = x[ij[:, 0]] - x[ij[:, 1]]
    u = d / np.linalg.norm(d, axis=1)[:, None]
    for e, (i, j) in enumerate(ij):
        A[i, :, e] += u[e]
        A[j, :, e] -= u[e]
    free = np.ones(n, bool) if free is None else np.asarray(free, bool)
    return A[free].reshape(-1, len(ij))


def member_forces(positions, connectivity, force_densities) -> np.ndarray:
    """Axial forces (N, tension positive) = force density x length."""
    x = np.asarray(positions, dtype=float)
    ij = np.asarray(connectivity, dtype=int).reshape(-1, 2)
    return np.asarray(force_densities, float) * np.linalg.norm(x[ij[:, 0]] - x[ij[:, 1]], axis=1)


# --------------------------------------------------------------------------------------------------
# Cyclic symmetry: rings of p nodes
# --------------------------------------------------------------------------------------------------

def cyclic_block(D: np.ndarray, n_rings: int, p: int, k: int) -> np.ndarray:
    """D restricted to Fourier mode k of a structure whose node (ring r, index j) is r * p + j and
    which is invariant under j -> j + 1: the (n_rings x n_rings) Hermitian block F_k^H D F_k."""
    w = np.exp(2j * np.pi * k * np.arange(p) / p) / np.sqrt(p)
    F = np.zeros((n_rings * p, n_rings), dtype=complex)
    for r in range(n_rings):
        F[r * p:(r + 1) * p, r] = w
    return F.conj().T @ D @ F


# --------------------------------------------------------------------------------------------------
# The regular p-prism
# --------------------------------------------------------------------------------------------------

PRISM_GROUPS = ("bottom", "top", "vertical", "strut")


def prism_connectivity(p: int) -> tuple[np.ndarray, list[str]]:
    """Elements of a p-prism (nodes: bottom 0..p-1, top p..2p-1) and their group names."""
    _check_p(p)
    j = np.arange(p)
    nxt = (j + 1) % p
    elems = np.vstack([np.c_[j, nxt], np.c_[p + j, p + nxt], np.c_[j, p + j], np.c_[j, p + nxt]])
    groups = [g for g in PRISM_GROUPS for _ in range(p)]
    return elems, groups


def prism_positions(p: int, twist: float, radius: float = 1.0, height: float = 1.0,
                    top_radius: float | None = None) -> np.ndarray:
    """Nodes of a p-prism: bottom ring at z = 0, top ring at ``height`` turned by ``twist`` (rad),
    measured from bottom node i to top node i (along the vertical cables)."""
    _check_p(p)
    rt = radius if top_radius is None else top_radius
    a = 2 * np.pi * np.arange(p) / p
    bottom = np.c_[radius * np.cos(a), radius * np.sin(a), np.zeros(p)]
    top = np.c_[rt * np.cos(a + twist), rt * np.sin(a + twist), np.full(p, height)]
    return np.vstack([bottom, top])


@dataclass(frozen=True)
class PrismEquilibrium:
    p: int
    force_densities: dict[str, float]   # per group, strut = -1
    twist: float                        # rad, bottom i -> top i (along the vertical cables)
    radius_ratio: float                 # top / bottom radius from the null space

    @property
    def strut_twist(self) -> float:
        """Angle between a strut's bottom and top node, rad (pi/2 + pi/p)."""
        return self.twist + 2 * np.pi / self.p


def prism_equilibrium(p: int = 3, top_bottom_equal: bool = True) -> PrismEquilibrium:
    """Force densities of the regular p-prism's self-stress and the shape they give (FDM null space).

    With the strut density fixed at -1 and equal top/bottom densities, the vertical density makes the
    mode-0 (axial) block of D singular and the ring density the mode-1 (lateral) block; both are found
    by root finding on determinants of D's cyclic blocks. The twist and the radius ratio are then read
    off the mode-1 null vector (top amplitude / bottom amplitude).
    """
    _check_p(p)
    elems, groups = prism_connectivity(p)

    def D_of(q_ring, q_vert):
        dens = {"bottom": q_ring, "top": q_ring, "vertical": q_vert, "strut": -1.0}
        return force_density_matrix(elems, [dens[g] for g in groups], 2 * p), dens

    # Axial mode: the null vectors of the mode-0 block are (1, 1) (translation) and the height.
    def axial_det(q_vert):
        # M0 always kills (1, 1); the other eigenvalue is its trace
        return np.trace(cyclic_block(D_of(1.0, q_vert)[0], 2, p, 0).real)

    q_vert = brentq(axial_det, 1e-6, 1e3)

    def lateral_det(q_ring):
        return np.linalg.det(cyclic_block(D_of(q_ring, q_vert)[0], 2, p, 1)).real

    # det is -|..|^2 at q_ring = 0 and grows like q_ring^2: one positive root
    hi = 1.0
    while lateral_det(hi) < 0:
        hi *= 2
    q_ring = brentq(lateral_det, 1e-9, hi, xtol=1e-15)
    D, dens = D_of(q_ring, q_vert)
    M1 = cyclic_block(D, 2, p, 1)
    w, v = np.linalg.eigh(M1)
    u = v[:, np.argmin(np.abs(w))]
    ratio = u[1] / u[0]                     # top / bottom complex amplitude
    twist = float(np.angle(ratio))
    return PrismEquilibrium(p, {g: float(dens[g]) for g in PRISM_GROUPS}, twist, float(abs(ratio)))


def prism_self_stress_twist(p: int = 3, radius: float = 1.0, height: float = 1.0) -> float:
    """The twist (rad, along the verticals) at which the prism's pin-jointed equilibrium matrix gains a
    cyclically symmetric self-stress: found by minimising the smallest singular value of the
    equilibrium matrix with one column per element group (a second formulation of the prism twist)."""
    elems, groups = prism_connectivity(p)
    G = np.zeros((len(groups), len(PRISM_GROUPS)))
    for e, g in enumerate(groups):
        G[e, PRISM_GROUPS.index(g)] = 1.0

    def sigma_min(twist):
        A = nodal_equilibrium_matrix(prism_positions(p, twist, radius, height), elems)
        return np.linalg.svd(A @ G, compute_uv=False)[-1]

    # the verticals and the struts span twist and twist + 2 pi / p; search the twists where a strut
    # is longer than a vertical (0 < twist < pi - 2 pi / p): one root there
    res = minimize_scalar(sigma_min, bounds=(1e-3, np.pi - 2 * np.pi / p - 1e-3), method="bounded",
                          options={"xatol": 1e-12})
    if sigma_min(res.x) > 1e-8:
        raise ModelError(f"prism p = {p}: no self-stressed twist found (sigma_min {sigma_min(res.x):.3g})")
    return float(res.x)


def _check_p(p):
    if not isinstance(p, (int, np.integer)) or p < 3:
        raise ModelError(f"a prism needs an integer number of struts p >= 3 (got {p!r})")
