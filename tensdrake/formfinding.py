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

from dataclasses import dataclass, replace as _replace

import numpy as np
from scipy.optimize import brentq, fsolve, linprog, minimize_scalar

from .cable_law import cable_parameters, tension
from .model import ModelError
from .statics import fixed_nodes

# scipy.optimize is imported where it is used: the FEM imports this module for its equilibrium matrix
# and should not pay for the optimiser (~0.2 s).


# --------------------------------------------------------------------------------------------------
# General force density method
# --------------------------------------------------------------------------------------------------

def incidence_matrix(connectivity, n_nodes: int) -> np.ndarray:
    """C (n_elements x n_nodes): +1 at the first node of each element, -1 at the second.

    Args:
        connectivity: (n_elements, 2) 0-based node indices.
        n_nodes: the number of nodes.

    Returns:
        C.

    Raises:
        ModelError: a node index out of range, or an element joining a node to itself.
    """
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
    """D = C^T diag(q) C. ``force_densities`` (N/m) are real numbers of any sign (cables > 0, struts < 0).

    Args:
        connectivity: (n_elements, 2) 0-based node indices.
        force_densities: q per element, N/m.
        n_nodes: the number of nodes.

    Returns:
        D, (n_nodes, n_nodes), N/m.

    Raises:
        ModelError: another number of densities than elements, or bad connectivity.
    """
    C = incidence_matrix(connectivity, n_nodes)
    q = np.asarray(force_densities, dtype=float).ravel()
    if q.shape[0] != C.shape[0]:
        raise ModelError(f"{q.shape[0]} force densities given for {C.shape[0]} elements")
    return C.T @ (q[:, None] * C)


def solve_fixed_nodes(connectivity, force_densities, positions, fixed, loads=None) -> np.ndarray:
    """Schek's linear FDM: the free nodes' positions (n_nodes x 3 returned, fixed rows kept) in
    equilibrium under ``loads`` (n_nodes x 3, N) with the given force densities.

    Args:
        connectivity: (n_elements, 2) 0-based node indices.
        force_densities: q per element, N/m.
        positions: (n_nodes, 3), m (the fixed nodes' rows are kept).
        fixed: the fixed nodes (a boolean mask or indices), or None.
        loads: (n_nodes, 3), N, or None.

    Returns:
        The positions, (n_nodes, 3), m.

    Raises:
        ModelError: loads of another shape, or a singular free-node block (the densities leave the shape
            free).
    """
    x = np.array(positions, dtype=float)
    n = x.shape[0]
    fixed = _node_mask(fixed, n) if fixed is not None else np.zeros(n, bool)
    D = force_density_matrix(connectivity, force_densities, n)
    p = np.zeros_like(x) if loads is None else np.asarray(loads, dtype=float)
    if p.shape != x.shape:
        raise ModelError(f"loads: shape {p.shape}, expected {x.shape} (one force per node, N)")
    free = ~fixed
    Dff = D[np.ix_(free, free)]
    if np.linalg.matrix_rank(Dff) < Dff.shape[0]:
        raise ModelError("force-density matrix of the free nodes is singular: these force densities "
                         "admit a self-stress, the shape is not fixed by the supports")
    x[free] = np.linalg.solve(Dff, p[free] - D[np.ix_(free, fixed)] @ x[fixed])
    return x


def nodal_equilibrium_matrix(positions, connectivity, free=None) -> np.ndarray:
    """Pin-jointed equilibrium matrix (d n_free x n_elements, d = 2 or 3 the columns of ``positions``):
    A t = f for element tensions t (N) and external node forces f, node by node. Column e is the
    gradient of element e's length: -u at its first node, +u at its second (u the unit vector from the
    first to the second). Rows of fixed nodes are dropped (``free``: a boolean mask or node indices).

    The one pin-jointed equilibrium matrix of the package: the FEM's strut balance uses it, and its
    reduced form T^T A is the FEM's J_a = Pi H (eqs. 7.14, 7.16) over all elements; the joint-tree
    statics' A = J^T is J_node^T times its cable columns (chain rule).

    Args:
        positions: (n_nodes, d), m.
        connectivity: (n_elements, 2) 0-based node indices.
        free: the free nodes (a boolean mask or indices), or None (all).

    Returns:
        A, (d n_free, n_elements).
    """
    x = np.asarray(positions, dtype=float)
    ij = np.asarray(connectivity, dtype=int).reshape(-1, 2)
    n, d = x.shape
    incidence_matrix(ij, n)   # checks the node indices
    v = x[ij[:, 1]] - x[ij[:, 0]]
    u = v / np.linalg.norm(v, axis=1)[:, None]
    A = np.zeros((n, d, len(ij)))
    e = np.arange(len(ij))
    A[ij[:, 0], :, e] = -u    # an element's two ends are distinct nodes: no entry is written twice
    A[ij[:, 1], :, e] = u
    return A[_node_mask(free, n)].reshape(-1, len(ij))


def _node_mask(nodes, n: int) -> np.ndarray:
    """A boolean mask over n nodes from a mask, node indices, or None (all nodes)."""
    if nodes is None:
        return np.ones(n, bool)
    arr = np.asarray(nodes)
    if arr.dtype == bool:
        if arr.shape != (n,):
            raise ModelError(f"node mask: {arr.size} flags for {n} nodes")
        return arr
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        raise ModelError(f"node indices {arr.tolist()}: outside 0..{n - 1}")
    mask = np.zeros(n, bool)
    mask[arr.astype(int)] = True
    return mask


def member_forces(positions, connectivity, force_densities) -> np.ndarray:
    """Axial forces (N, tension positive) = force density x length.

    Args:
        positions: (n_nodes, 3), m.
        connectivity: (n_elements, 2) 0-based node indices.
        force_densities: q per element, N/m.

    Returns:
        The forces, N.
    """
    x = np.asarray(positions, dtype=float)
    ij = np.asarray(connectivity, dtype=int).reshape(-1, 2)
    return np.asarray(force_densities, float) * np.linalg.norm(x[ij[:, 0]] - x[ij[:, 1]], axis=1)


# --------------------------------------------------------------------------------------------------
# Cyclic symmetry: rings of p nodes
# --------------------------------------------------------------------------------------------------

def cyclic_block(D: np.ndarray, n_rings: int, p: int, k: int) -> np.ndarray:
    """D restricted to Fourier mode k of a structure whose node (ring r, index j) is r * p + j and
    which is invariant under j -> j + 1: the (n_rings x n_rings) Hermitian block F_k^H D F_k.

    Args:
        D: the force-density matrix, (n_rings p, n_rings p).
        n_rings: the number of rings.
        p: the nodes per ring.
        k: the Fourier mode.

    Returns:
        The block, complex (n_rings, n_rings).
    """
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
    """Elements of a p-prism (nodes: bottom 0..p-1, top p..2p-1) and their group names.

    Args:
        p: the struts (>= 3).

    Returns:
        ``(elements, groups)``: (4p, 2) node indices, and ``bottom``, ``top``, ``vertical`` or ``strut`` each.
    """
    _check_p(p)
    j = np.arange(p)
    nxt = (j + 1) % p
    elems = np.vstack([np.c_[j, nxt], np.c_[p + j, p + nxt], np.c_[j, p + j], np.c_[j, p + nxt]])
    groups = [g for g in PRISM_GROUPS for _ in range(p)]
    return elems, groups


def prism_positions(p: int, twist: float, radius: float = 1.0, height: float = 1.0,
                    top_radius: float | None = None) -> np.ndarray:
    """Nodes of a p-prism: bottom ring at z = 0, top ring at ``height`` turned by ``twist`` (rad),
    measured from bottom node i to top node i (along the vertical cables).

    Args:
        p: the struts (>= 3).
        twist: rad.
        radius: the bottom ring's radius, m.
        height: m.
        top_radius: the top ring's radius, m (None: ``radius``).

    Returns:
        The positions, (2p, 3), m.
    """
    _check_p(p)
    rt = radius if top_radius is None else top_radius
    a = 2 * np.pi * np.arange(p) / p
    bottom = np.c_[radius * np.cos(a), radius * np.sin(a), np.zeros(p)]
    top = np.c_[rt * np.cos(a + twist), rt * np.sin(a + twist), np.full(p, height)]
    return np.vstack([bottom, top])


@dataclass(frozen=True)
class PrismEquilibrium:
    """The regular p-prism's self-stress and shape (:func:`prism_equilibrium`).

    Args:
        p: the struts.
        force_densities: per group (``bottom``, ``top``, ``vertical``, ``strut``), strut = -1.
        twist: rad, bottom i -> top i (along the vertical cables).
        radius_ratio: the top / bottom radius from the null space.
    """
    p: int
    force_densities: dict[str, float]   # per group, strut = -1
    twist: float                        # rad, bottom i -> top i (along the vertical cables)
    radius_ratio: float                 # top / bottom radius from the null space

    @property
    def strut_twist(self) -> float:
        """Angle between a strut's bottom and top node, rad (pi/2 + pi/p)."""
        return self.twist + 2 * np.pi / self.p


def prism_equilibrium(p: int = 3) -> PrismEquilibrium:
    """Force densities of the regular p-prism's self-stress and the shape they give (FDM null space).

    With the strut density fixed at -1 and equal top/bottom densities, the vertical density makes the
    mode-0 (axial) block of D singular and the ring density the mode-1 (lateral) block; both are found
    by root finding on D's cyclic blocks (mode 0: its one non-zero eigenvalue, the trace; mode 1: its
    determinant). The twist and the radius ratio are then read
    off the mode-1 null vector (top amplitude / bottom amplitude).

    Args:
        p: the struts (>= 3).

    Returns:
        The :class:`PrismEquilibrium`.
    """

    _check_p(p)
    elems, groups = prism_connectivity(p)

    def D_of(q_ring, q_vert):
        dens = {"bottom": q_ring, "top": q_ring, "vertical": q_vert, "strut": -1.0}
        return force_density_matrix(elems, [dens[g] for g in groups], 2 * p), dens

    # Axial mode: the null vectors of the mode-0 block are (1, 1) (translation) and the height.
    def axial_eigenvalue(q_vert):
        # M0 always kills (1, 1); the other eigenvalue is its trace
        return np.trace(cyclic_block(D_of(1.0, q_vert)[0], 2, p, 0).real)

    q_vert = brentq(axial_eigenvalue, 1e-6, 1e3)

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
    equilibrium matrix with one column per element group (a second formulation of the prism twist).

    Args:
        p: the struts (>= 3).
        radius: m.
        height: m.

    Returns:
        The twist, rad.

    Raises:
        ModelError: no self-stressed twist found.
    """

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


# --------------------------------------------------------------------------------------------------
# Stacked class-1 prism towers (fixed base ring)
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TowerForm:
    """A self-stressed tower of ``stages`` p-prisms. Node (ring r, index j) is r * p + j with rings
    B0, T0, B1, T1, ... (stage bottom and top). The base ring B0 is fixed (it takes reactions).

    Args:
        stages: the number of prisms.
        p: the struts per prism.
        positions: (2 stages p, 3), m.
        elements: (n_elements, 2) node indices.
        groups: per element: ``strut``, ``vertical``, ``top``, ``bottom``, ``saddle`` or ``diagonal``.
        stage_of: per element, its 0-based stage (interface elements: the lower stage).
        force_densities: per element, N/m.
    """
    stages: int
    p: int
    positions: np.ndarray          # (2 stages p, 3)
    elements: np.ndarray           # (n_elements, 2) node indices
    groups: list[str]              # per element: "strut", "vertical", "top", "bottom", "saddle", "diagonal"
    stage_of: list[int]            # per element, 0-based stage (interface elements: the lower stage)
    force_densities: np.ndarray    # per element, N/m (struts -1 before scaling)

    @property
    def is_strut(self) -> np.ndarray:
        """A boolean mask of the struts among the elements."""
        return np.array([g == "strut" for g in self.groups])

    def forces(self) -> np.ndarray:
        """The elements' axial forces (:func:`member_forces`).

        Returns:
            The forces, N, tension positive.
        """
        return member_forces(self.positions, self.elements, self.force_densities)

    def residual(self) -> float:
        """Largest nodal force imbalance at the free nodes (N) of the self-stress.

        Returns:
            The imbalance, N.
        """
        free = np.ones(len(self.positions), bool)
        free[:self.p] = False
        A = nodal_equilibrium_matrix(self.positions, self.elements, free)
        return float(np.max(np.abs(A @ self.forces()), initial=0.0))


def _tower_topology(n: int, p: int):
    node = lambda r, j: r * p + (j % p)  # noqa: E731
    elems, names, groups, stage = [], [], [], []

    def add(i, j, group, name, k):
        elems.append((i, j))
        groups.append(group)
        names.append(name)
        stage.append(k)

    for k in range(n):
        B, T = 2 * k, 2 * k + 1
        for j in range(p):
            add(node(B, j), node(T, j + 1), "strut", f"s{k}", k)
            add(node(B, j), node(T, j), "vertical", f"v{k}", k)
            if k > 0:
                add(node(B, j), node(B, j + 1), "bottom", f"b{k}", k)
            add(node(T, j), node(T, j + 1), "top", f"t{k}", k)
        if k < n - 1:
            for j in range(p):
                add(node(T, j), node(B + 2, j), "saddle", f"sa{k}", k)
                add(node(T, j), node(B + 2, j + 1), "saddle", f"sb{k}", k)
                add(node(B + 2, j), node(B, j), "diagonal", f"d{k}", k)
    return np.array(elems), groups, names, stage


def prism_tower_form(stages: int, p: int = 3, radius: float = 1.0, stage_height: float = 1.0,
                     overlap: float = 0.3) -> TowerForm:
    """Form finding of a class-1 tower of stacked p-prisms on a fixed base ring (no two struts touch).

    Topology per stage: struts (bottom j -> top j+1), vertical cables (bottom j -> top j), a top ring,
    a bottom ring above the base; between stages two saddle cables from each top node to the next
    stage's bottom nodes j, j+1 and a diagonal cable from each bottom node down to the stage below.
    Rings have equal radii, stage k's bottom ring sits at k (stage_height - overlap).

    The force densities (one per element family and stage, strut = -1) and the ring angles are found
    in three exact steps of the force density method, each on a cyclic (mode 0 or mode 1) block:
    1. vertical equilibrium (mode 0) is linear in the non-ring densities: an LP keeps them in
       [0.2, 5], as close to 1 as it can;
    2. tangential equilibrium (mode 1) involves only the ring angles: a square root-finding problem;
    3. radial equilibrium then gives each ring's own density, which must come out positive.

    Args:
        stages: the number of prisms (>= 1).
        p: the struts per prism (>= 3).
        radius: m, the rings' radius.
        stage_height: m, one prism's height.
        overlap: m, in [0, stage_height).

    Returns:
        The :class:`TowerForm`.

    Raises:
        ModelError: a setting out of range, or no equilibrium with positive cable densities.
    """
    if not isinstance(stages, (int, np.integer)) or stages < 1:
        raise ModelError(f"a tower needs an integer number of stages >= 1 (got {stages!r})")
    _check_p(p)
    for v, what in ((radius, "radius"), (stage_height, "stage height")):
        if not (np.isfinite(v) and v > 0):
            raise ModelError(f"tower {what} must be positive (got {v})")
    if not 0.0 <= overlap < stage_height:
        raise ModelError(f"tower overlap must lie in [0, stage height) (got {overlap})")
    n = stages
    elems, groups, names, stage = _tower_topology(n, p)
    families = list(dict.fromkeys(names))
    fam = np.array([families.index(s) for s in names])
    G = np.zeros((len(elems), len(families)))
    G[np.arange(len(elems)), fam] = 1.0
    kind = {f: next(g for g, s in zip(groups, names) if s == f) for f in families}
    is_strut = np.array([kind[f] == "strut" for f in families])
    is_ring = np.array([kind[f] in ("top", "bottom") for f in families])
    other = ~is_strut & ~is_ring
    R = 2 * n
    z = np.array([k * (stage_height - overlap) + (stage_height if top else 0.0)
                  for k in range(n) for top in (0, 1)])

    def D_of(g):
        return force_density_matrix(elems, G @ g, R * p)

    # 1. vertical equilibrium of the free rings: Z g = 0, linear in g
    E = np.eye(len(families))
    Z = np.array([(cyclic_block(D_of(E[i]), R, p, 0).real @ z)[1:] for i in range(len(families))]).T
    idx = np.where(other)[0]
    no = len(idx)
    g = np.where(is_strut, -1.0, 0.0)
    if no:
        cost = np.r_[np.zeros(no), np.ones(no)]
        A_ub = np.block([[np.eye(no), -np.eye(no)], [-np.eye(no), -np.eye(no)]])
        b_ub = np.r_[np.ones(no), -np.ones(no)]
        lp = linprog(cost, A_ub=A_ub, b_ub=b_ub, A_eq=np.c_[Z[:, idx], np.zeros((Z.shape[0], no))],
                     b_eq=Z[:, is_strut].sum(axis=1), bounds=[(0.2, 5.0)] * no + [(0, None)] * no,
                     method="highs")
        if lp.status != 0:
            raise ModelError(f"tower {n} x {p}: no positive cable force densities balance the stage heights "
                             f"(overlap {overlap}, stage height {stage_height})")
        g[idx] = lp.x[:no]
    else:  # a single prism: vertical density from its mode-0 condition
        g[families.index("v0")] = -Z[:, is_strut].sum() / Z[:, families.index("v0")].sum()

    # 2. tangential equilibrium: Im((M1 u)_m / u_m) = 0 for u = radius e^{i theta}, theta_B0 = 0
    M1 = cyclic_block(D_of(g), R, p, 1)

    def tangential(theta):
        u = np.exp(1j * np.r_[0.0, theta])
        return ((M1 @ u) / u)[1:].imag

    best = None
    phi = np.pi / 2 - np.pi / p
    for psi in np.radians(np.arange(-150, 181, 30)):
        th0 = np.array([k * psi + (phi if top else 0.0) for k in range(n) for top in (0, 1)])[1:]
        th = fsolve(tangential, th0, xtol=1e-14, full_output=True)[0]
        # judged by the residual, not MINPACK's flag: "xtol too small" (ier 3) is also reported at a
        # residual of 1e-16, where no step can do better (tower-7 had only such solutions)
        if np.max(np.abs(tangential(th))) > 1e-10:
            continue
        u = np.exp(1j * np.r_[0.0, th])
        q_ring = -((M1 @ u) / u)[1:].real / (2.0 - 2.0 * np.cos(2 * np.pi / p))
        if q_ring.min() > 0 and (best is None or q_ring.min() > best[0]):
            best = (q_ring.min(), th, q_ring)
    if best is None:
        raise ModelError(f"tower {n} x {p}: no tangential equilibrium with positive ring cables found")
    _, th, q_ring = best
    # 3. ring densities: ring r >= 1 has family "t{k}" (odd r) or "b{k}" (even r)
    for r in range(1, R):
        k = r // 2
        g[families.index(f"t{k}" if r % 2 else f"b{k}")] = q_ring[r - 1]
    theta = np.r_[0.0, th]
    a = 2 * np.pi * np.arange(p) / p
    X = np.vstack([np.c_[radius * np.cos(a + theta[r]), radius * np.sin(a + theta[r]), np.full(p, z[r])]
                   for r in range(R)])
    return TowerForm(n, p, X, elems, groups, stage, G @ g)


# --------------------------------------------------------------------------------------------------
# Form finding of a user's structure
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FoundForm:
    """A form-found structure (:func:`form_find`).

    Args:
        model: the structure at the found positions, cables prestressed.
        force_densities: element name -> q, N/m, as used (after scaling).
        forces: element name -> axial force, N, tension > 0.
        displacement: the largest node displacement from the given positions, m.
        residual: the largest force imbalance at a free node (pin-jointed), N.
    """
    model: object                  # the structure at the found positions, cables prestressed (Tensegrity)
    force_densities: dict          # element name -> q (N/m), as used (after scaling)
    forces: dict                   # element name -> axial force (N, tension > 0)
    displacement: float            # m, largest node displacement from the given positions
    residual: float                # N, largest force imbalance at a free node (pin-jointed)


def _element_densities(model, positions) -> dict:
    """Force densities from the structure as written: each cable's tension (its prestress, or what its rest
    length pulls there) over its length, each strut's force from the free nodes' equilibrium (least
    squares) over its length."""
    x = positions
    idx = model._node_index()
    if any(c.rest_length is None for c in model.cables):
        missing = [c.name for c in model.cables if c.rest_length is None]
        raise ModelError(f"{model.name}: cables {', '.join(missing)} have neither prestress nor a rest length: give "
                         f"force densities for every group (--densities)")
    k_s, b_s, l_a00, c_a = cable_parameters(model)
    L = model.cable_lengths()
    t = tension(L, 0.0, np.array([c.rest_length for c in model.cables]), 0.0, 0.0, k_s, b_s, l_a00, c_a)
    cable_ij = model.cable_node_indices()
    strut_ij = model.strut_node_indices()
    free = np.array([n.name not in fixed_nodes(model) for n in model.nodes])
    A_c = nodal_equilibrium_matrix(x, cable_ij, free)
    A_s = nodal_equilibrium_matrix(x, strut_ij, free)
    f_s, *_ = np.linalg.lstsq(A_s, -A_c @ t, rcond=None)
    Ls = np.linalg.norm(x[strut_ij[:, 1]] - x[strut_ij[:, 0]], axis=1)
    out = {c.name: float(ti / li) for c, ti, li in zip(model.cables, t, L)}
    out.update({s.name: float(fi / li) for s, fi, li in zip(model.struts, f_s, Ls)})
    del idx
    return out


def form_find(model, densities: dict | None = None, prestress: float | None = None) -> FoundForm:
    """The shape in which ``model``'s connectivity is in equilibrium with the given force densities
    (Schek's linear force density method, :func:`solve_fixed_nodes`), nodes fixed to the ground held
    where they are (a ball joint's centre, a welded body's points).

    ``densities``: {element name or group: q (N/m)} (cables > 0, struts < 0; a group is a cable's
    ``group`` or its first word, ``strut`` for every strut); elements not named keep the density of the
    structure as written (its cables' tensions over their lengths, its struts' forces from the free
    nodes' equilibrium). ``prestress``: scale every density so that the largest strut compression is
    this (N). The found structure carries the forces q x L as its cables' prestress (the rest lengths
    follow); gravity is not in it (a form-finding of the self-stress): `settle` adds gravity's sag.
    Pin-jointed: a structure with platforms is refused (their plates are rigid bodies, not bars).

    Args:
        model: the structure.
        densities: element or group name -> q, N/m, or None.
        prestress: N, the largest strut compression after scaling, or None (no scaling).

    Returns:
        The :class:`FoundForm`.

    Raises:
        ModelError: platforms, no fixed node, unknown names, densities of the wrong sign, cables without
            rest length or prestress, or densities that leave the shape free.
    """
    if model.platforms:
        raise ModelError(f"{model.name}: form finding here is pin-jointed (struts and cables between nodes); this "
                         f"structure has platforms ({', '.join(p.name for p in model.platforms)}), rigid bodies the "
                         f"force density method does not hold: write its geometry and use `tensdrake settle`")
    x0 = model.positions()
    fixed = fixed_nodes(model)
    if not fixed:
        raise ModelError(f"{model.name}: no node is fixed to the ground (a ball or weld joint to the world): the "
                         f"force density method needs supports to fix the shape's position")
    elements = list(model.struts) + list(model.cables)
    given = dict(densities or {})
    base = {} if given and _covers(elements, given) else _element_densities(model, x0)
    q = []
    used = set()
    for e in elements:
        groups = ["strut"] if e in model.struts else [e.group, e.group.split(" ")[0] if e.group else ""]
        key = next((k for k in [e.name, *groups] if k and k in given), None)
        if key is not None:
            used.add(key)
            q.append(float(given[key]))
        else:
            q.append(base[e.name])
    unknown = set(given) - used
    if unknown:
        raise ModelError(f"{model.name}: force densities for {sorted(unknown)} name no element or group (elements: "
                         f"struts, cables; groups: strut, {', '.join(sorted({c.group for c in model.cables if c.group}))})")
    q = np.array(q)
    ns = len(model.struts)
    if np.any(q[:ns] >= 0) or np.any(q[ns:] <= 0):
        bad = [e.name for e, v in zip(elements, q) if (v >= 0) == (e in model.struts)]
        raise ModelError(f"{model.name}: force densities of {', '.join(bad)} have the wrong sign (struts < 0, "
                         f"cables > 0)")
    conn = np.vstack([model.strut_node_indices(), model.cable_node_indices()])
    fixed_mask = np.array([n.name in fixed for n in model.nodes])
    x = _nearest_shape(conn, q, x0, fixed_mask)
    L = np.linalg.norm(x[conn[:, 1]] - x[conn[:, 0]], axis=1)
    if prestress is not None:
        if not (np.isfinite(prestress) and prestress > 0):
            raise ModelError(f"prestress {prestress!r} N: must be positive (the largest strut compression)")
        q = q * prestress / float(np.max(-q[:ns] * L[:ns]))
    forces = q * L
    moved = model.with_positions(x)
    moved = _replace(moved, struts=tuple(_replace(s, length=None) for s in moved.struts),
                     cables=tuple(_replace(c, rest_length=None, prestress=float(f))
                                  for c, f in zip(moved.cables, forces[ns:])))
    moved = type(model).from_dict(moved.to_dict())        # validated, rest lengths derived from the prestress
    residual = float(np.max(np.abs(nodal_equilibrium_matrix(x, conn, ~fixed_mask) @ forces), initial=0.0))
    return FoundForm(moved, {e.name: float(v) for e, v in zip(elements, q)},
                     {e.name: float(f) for e, f in zip(elements, forces)},
                     float(np.max(np.linalg.norm(x - x0, axis=1))), residual)


SHAPE_RTOL = 1e-5  # the free nodes' force imbalance left, x (largest density x size): an equilibrium to that
FREE_RTOL = 1e-4   # singular values of D_ff below this x the largest: directions the densities leave free


def _nearest_shape(conn, q, x0, fixed) -> np.ndarray:
    """The free nodes' positions in equilibrium with densities ``q`` (D_ff x_f = -D_fs x_s) nearest the
    given ones: a self-stress's densities leave directions free (a prism's height, a shear of its top;
    D_ff singular), and those keep the given positions (minimum-norm correction, singular values below
    FREE_RTOL x the largest count as zero: a geometry and prestress written to 5-6 digits make them ~1e-5, not 0)."""
    x = np.array(x0, float)
    free = ~fixed
    D = force_density_matrix(conn, q, len(x))
    Dff, Dfs = D[np.ix_(free, free)], D[np.ix_(free, fixed)]
    rhs = -Dfs @ x[fixed] - Dff @ x[free]                # the correction's right-hand side
    U, sv, Vt = np.linalg.svd(Dff)
    keep = sv > FREE_RTOL * sv[0]
    dx = Vt[keep].T @ ((U[:, keep].T @ rhs) / sv[keep, None])
    x[free] = x[free] + dx
    left = np.abs(Dff @ x[free] + Dfs @ x[fixed]).max()
    scale = float(np.abs(q).max() * np.abs(x).max())
    if left > SHAPE_RTOL * scale:
        raise ModelError(f"no shape holds these force densities with these supports (a force imbalance of "
                         f"{left:.3g} N stays at the free nodes): give densities of a self-stress of this connectivity")
    return x


def _covers(elements, given: dict) -> bool:
    """Whether ``given`` names a density for every element (then the structure's own are not needed)."""
    def named(e):
        groups = ["strut"] if e.__class__.__name__ == "Strut" else [e.group, e.group.split(" ")[0] if e.group else ""]
        return any(k and k in given for k in [e.name, *groups])
    return all(named(e) for e in elements)
