"""Nodal FEM of uniaxial elements (thesis ch. 7.1-7.3): mass, stiffness, force Jacobians, modal state space.

Every strut and cable is a two-node bar. Nodes carry the degrees of freedom (x, y, z; x, y for a
``planar`` model); the model's joints to the world remove them: ``ball``/``revolute``/``universal``
to the world fix the joint node, ``weld`` to the world fixes every node of the body, ``ball_on_line``
leaves only the line direction, ``ball_on_plane`` removes the plane normal. Nodes on no body are
ground anchors (fixed). Joints between bodies are spherical in this model (struts share the node);
the strut's spin about its own axis is not a degree of freedom (as the thesis: "excluding the strut
parasitic rotation"). Platforms are rigid bodies, not uniaxial elements: only platforms welded to the
world (their attachments fixed) are accepted; use the multibody linearisation for the others.

Elements (struts first, then cables, each in model order; thesis element e = 1.. in that order):

* axial stiffness k_s: cables ``Cable.specific_stiffness`` (with a piezo in series through the one
  force law, :func:`tensdrake.cable_law.series_stiffness`); struts ``Strut.axial_stiffness`` (EA), or,
  when that is ``None`` (rigid strut), ``RIGID_STRUT_FACTOR`` = 1e4 x the largest cable k_s: stiff
  enough that the strut modes sit two decades (sqrt 1e4) above the cable modes, not so stiff that
  the eigenproblem loses the soft prestress modes in round-off.
* free length l0: cables their ``rest_length``; struts their model length (unprestressed, as
  appendix A: eq. 9.7 has no strut geometric term) unless ``strut_prestress`` says otherwise.
* force (eq. 7.10): f_e = k_s (l - l0) / l0, tension positive. Cables are tension-only by default:
  a slack cable (l < l0 (1 - 1e-6)) contributes neither force nor stiffness; one within that
  tolerance of its rest length is taut (its force, |f| <= 1e-6 k_s, is kept as the law gives it).
  ``bilateral=True`` is the thesis's model: cables may push.

Stiffness (eq. 7.9) K_e = k_ax h h^T + (f_e / l) [R^T R - h h^T], h = R^T n, R = [-I I]:

* ``stiffness_model="tangent"`` (default): k_ax = k_s / l0, the exact derivative of the force law
  (7.10) (and the gain of eq. 7.11): K = -d f_internal / dx, what a linearisation of the multibody
  model with the same law gives.
* ``stiffness_model="thesis"``: k_ax = k_s / l as eq. (7.9) is printed, and the sensing gain
  k_s / l as appendix A uses it (eq. 9.6: L0 holds the current lengths). This reproduces eqs. (9.7)
  and (9.13) for any prestress. The two differ by the strain (l - l0) / l0 in the material term.

The geometric term is the same in both: f_e / l = k_s (Δl + Δl0) / (l0 l) of eq. (7.9).

Mass (``mass_model``):

* ``"consistent"`` (default): the bar's consistent mass m_e / 6 [[2I, I], [I, 2I]]. It reproduces
  a rigid bar's mass and transverse rotational inertia m l^2 / 12 exactly.
* ``"thesis"``: eq. (7.8) as printed, m_e [[2I, -I], [-I, 2I]], which appendix A's eq. (9.8) uses.
  It is 6 x too heavy at a fixed-end node and couples the two ends with the wrong sign (a rigid
  translation u1 = u2 = u gets kinetic energy m_e u^2 instead of m_e u^2 / 2), so its frequencies are
  not the bar's; it is offered to reproduce the thesis.

m_e is the element mass: the strut's mass (``Tensegrity.strut_mass``), a cable's specific mass x its
free length. ``node_masses`` adds lumped masses (kg) at nodes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg

from . import cable_law
from .formfinding import nodal_equilibrium_matrix
from .kinematics import plane_axes
from .model import LENGTH_TOLERANCE, WORLD, ModelError, Platform, Tensegrity

RIGID_STRUT_FACTOR = 1.0e4
MASS_MODELS = ("consistent", "thesis")
STIFFNESS_MODELS = ("tangent", "thesis")
OUTPUT_SCALINGS = ("force", "appendix-a")
TAUT_TOLERANCE = LENGTH_TOLERANCE  # relative: a cable this close to its rest length counts as taut
ZERO_TOL = 1e-10  # |lambda| below this x max |lambda| is a rigid / zero-stiffness mode


# --------------------------------------------------------------------------------------------------
# Element matrices
# --------------------------------------------------------------------------------------------------

def projection_vector(direction: np.ndarray) -> np.ndarray:
    """h^e = [-n, n] (eq. 7.9): d(length) = h . [d_i, d_j].

    Args:
        direction: the element's unit vector from node 0 to node 1, (dim,).

    Returns:
        h, (2 dim,).
    """
    n = np.asarray(direction, dtype=float)
    return np.concatenate([-n, n])


def element_stiffness(k_axial: float, force: float, length: float, direction: np.ndarray) -> np.ndarray:
    """K_e = k_axial h h^T + (force / length) [R^T R - h h^T] (eq. 7.9), shape (2d, 2d).

    Args:
        k_axial: the material stiffness, N/m.
        force: the element force, N, tension positive.
        length: the current length, m.
        direction: the unit vector from node 0 to node 1, (d,).

    Returns:
        K_e, N/m, (2d, 2d).
    """
    n = np.asarray(direction, dtype=float)
    d = n.size
    h = projection_vector(n)
    R = np.hstack([-np.eye(d), np.eye(d)])
    return k_axial * np.outer(h, h) + force / length * (R.T @ R - np.outer(h, h))


def element_mass(mass: float, dim: int, mass_model: str = "consistent") -> np.ndarray:
    """Bar mass matrix: consistent m/6 [[2I, I], [I, 2I]] or the thesis's (7.8) m [[2I, -I], [-I, 2I]].

    Args:
        mass: the element's mass, kg.
        dim: 2 or 3.
        mass_model: ``consistent`` or ``thesis``.

    Returns:
        The matrix, kg, (2 dim, 2 dim).

    Raises:
        ModelError: an unknown mass model.
    """
    I = np.eye(dim)
    if mass_model == "consistent":
        return mass / 6.0 * np.block([[2 * I, I], [I, 2 * I]])
    if mass_model == "thesis":
        return mass * np.block([[2 * I, -I], [-I, 2 * I]])
    raise ModelError(f"mass_model must be one of {MASS_MODELS} (got {mass_model!r})")


# --------------------------------------------------------------------------------------------------
# The assembled model
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FEM:
    """The assembled FEM at one configuration (:func:`assemble`). Matrices are in the free DOF q
    (``dof_names``).

    Args:
        model: the structure.
        positions: the configuration, (n_nodes, 3), m.
        dim: 2 (planar) or 3.
        names: element names, struts then cables.
        kinds: ``strut`` or ``cable``, per element.
        nodes: (n_e, 2) 0-based node indices.
        k_specific: k_s per element, N.
        free_length: l0 per element, m.
        length: l at this configuration, m.
        direction: (n_e, dim) unit vectors node 0 -> node 1.
        force: f_e (eq. 7.10), N, tension positive (0 for a slack cable).
        k_axial: the material stiffness used in K, N/m.
        gain: the sensing gain K_s L0^-1 (eq. 7.12), N/m.
        damping_coeff: the damping per unit length rate, N s/m (0 for struts).
        element_masses: m_e, kg.
        slack: the names of slack cables (no force, no stiffness).
        basis: T, (dim n_nodes, n_dof): the full nodal displacement is T q.
        dof_names: the free DOF's names (``<node>.x`` or ``<node>.t1`` along a joint's axes).
        M: the mass matrix, kg.
        K: the stiffness matrix, N/m.
        C: the damping matrix from the cables' b_s, N s/m.
        mass_model: ``consistent`` or ``thesis``.
        stiffness_model: ``tangent`` or ``thesis``.
    """
    model: Tensegrity
    positions: np.ndarray          # (n_nodes, 3) configuration
    dim: int                       # 2 (planar) or 3
    names: list[str]               # element names, struts then cables
    kinds: list[str]               # "strut" / "cable"
    nodes: np.ndarray              # (n_e, 2) 0-based node indices
    k_specific: np.ndarray         # k_s (N) per element
    free_length: np.ndarray        # l0
    length: np.ndarray             # l at this configuration
    direction: np.ndarray          # (n_e, dim) unit vectors node 0 -> node 1
    force: np.ndarray              # f_e (7.10), tension positive (0 for a slack cable)
    k_axial: np.ndarray            # material stiffness used in K (N/m)
    gain: np.ndarray               # sensing gain K_s L0^-1 (N/m), eq. 7.12
    damping_coeff: np.ndarray      # b_s / l0 (N s/m), 0 for struts
    element_masses: np.ndarray     # m_e (kg)
    slack: list[str]               # names of slack cables (no force, no stiffness)
    basis: np.ndarray              # T: (dim n_nodes, n_dof), full nodal displacement = T q
    dof_names: list[str]
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray                  # damping matrix from the cables' b_s
    mass_model: str
    stiffness_model: str

    @property
    def n_elements(self) -> int:
        """The number of elements (struts and cables)."""
        return len(self.names)

    @property
    def n_dof(self) -> int:
        """The number of free DOF."""
        return self.basis.shape[1]

    def element_index(self, name: str) -> int:
        """An element's index by name.

        Args:
            name: the element's name.

        Returns:
            Its 0-based index (struts first, then cables).

        Raises:
            ModelError: no element of that name.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise ModelError(f"{self.model.name}: no element named {name!r} (elements: {', '.join(self.names)})") from None

    @property
    def cable_names(self) -> list[str]:
        """The cables' names, model order."""
        return [n for n, k in zip(self.names, self.kinds) if k == "cable"]


def _free_basis(model: Tensegrity, dim: int) -> tuple[np.ndarray, list[str]]:
    """T (dim n_nodes x n_dof): columns are the free directions of each node, node by node."""
    n = len(model.nodes)
    idx = model._node_index()
    # Per node: list of constraint normals (rows); "fixed" = all directions.
    fixed = [False] * n
    normals: list[list[np.ndarray]] = [[] for _ in range(n)]
    prefer: list[list[np.ndarray]] = [[] for _ in range(n)]   # free axes to use for sign / exact basis
    on_body = set()
    for s in model.struts:
        on_body.update(idx[x] for x in s.nodes)
    for p in model.platforms:
        on_body.update(idx[x] for x in p.attachments)
    for j in model.joints:
        body = model.body(j.child)
        is_platform = isinstance(body, Platform)
        body_nodes = [idx[x] for x in (body.attachments if is_platform else body.nodes)]
        if is_platform and not (j.kind == "weld" and j.parent == WORLD):
            raise ModelError(f"platform {body.name!r}: the nodal FEM has uniaxial elements only; a platform must be "
                             f"welded to the world (got a {j.kind} joint to {j.parent!r}); use the multibody "
                             f"linearisation for this structure")
        if j.parent != WORLD:
            continue  # body-to-body joints: the bodies share the joint node (spherical in this model)
        if j.kind == "weld":
            for k in body_nodes:
                fixed[k] = True
            continue
        if j.kind == "free":
            continue
        k = idx[j.node]
        if j.kind in ("ball", "revolute", "universal") or dim == 2:
            fixed[k] = True
            continue
        axis = np.asarray(j.axes[0], float) / np.linalg.norm(j.axes[0])   # world frame (as kinematics.py)
        if j.kind == "ball_on_line":
            normals[k] += list(plane_axes(axis))
            prefer[k].append(axis)
        elif j.kind == "ball_on_plane":
            normals[k].append(axis)
            prefer[k] += list(plane_axes(axis))
    for k in range(n):
        if k not in on_body:
            fixed[k] = True  # a ground anchor
    cols, names = [], []
    axis_names = "xyz"
    for k in range(n):
        if fixed[k]:
            continue
        if not normals[k]:
            free = np.eye(dim)
            labels = [f"{model.nodes[k].name}.{axis_names[i]}" for i in range(dim)]
        else:
            N = np.array(normals[k])
            free = scipy.linalg.null_space(N)
            if free.shape[1] == 0:
                continue
            if free.shape[1] == len(prefer[k]):   # one joint: use its own axes, exactly
                free = np.array(prefer[k]).T
            labels = [f"{model.nodes[k].name}.t{i + 1}" for i in range(free.shape[1])]
        block = np.zeros((dim * n, free.shape[1]))
        block[dim * k:dim * k + dim, :] = free
        cols.append(block)
        names += labels
    if not cols:
        raise ModelError(f"{model.name}: every node is fixed; the FEM has no degree of freedom")
    return np.hstack(cols), names


def _strut_free_lengths(model: Tensegrity, l_s: np.ndarray, k_strut: np.ndarray, strut_prestress,
                        equilibrium: np.ndarray, f_c: np.ndarray) -> np.ndarray:
    """Free lengths of the struts (current lengths ``l_s``). ``equilibrium``: the pin-jointed
    equilibrium matrix at the free DOF, struts' columns first (for ``"balance"``); ``f_c`` the cable forces."""
    lengths_model = np.array([s.length if s.length is not None else model.strut_length(s) for s in model.struts])
    if strut_prestress is None:
        return lengths_model
    ns = len(model.struts)
    if isinstance(strut_prestress, str):
        if strut_prestress != "balance":
            raise ModelError(f"strut_prestress must be None, 'balance' or {ns} strut forces (got {strut_prestress!r})")
        # strut forces that (in least squares) cancel the cable forces at the free DOF
        forces, *_ = np.linalg.lstsq(equilibrium[:, :ns], -equilibrium[:, ns:] @ f_c, rcond=None)
    else:
        forces = np.asarray(strut_prestress, dtype=float).ravel()
        if forces.size != ns or not np.all(np.isfinite(forces)):
            raise ModelError(f"strut_prestress: need {ns} finite strut forces (N, tension positive), got {forces.size}")
    if np.any(forces <= -k_strut):
        raise ModelError("strut_prestress: a compression at or above the strut's axial stiffness EA has no free length")
    return k_strut * l_s / (forces + k_strut)   # f = k (l - l0) / l0


def assemble(model: Tensegrity, positions: np.ndarray | None = None, mass_model: str = "consistent",
             stiffness_model: str = "tangent", strut_prestress=None, bilateral: bool = False,
             node_masses: dict[str, float] | None = None) -> FEM:
    """The FEM of ``model`` at ``positions`` ((n_nodes, 3); default the model configuration).

    ``strut_prestress``: ``None`` (struts unprestressed, free length = model length, as the thesis),
    ``"balance"`` (strut forces that balance the cable tensions at the free DOF, least squares), or
    an array of strut forces (N, tension positive).

    Args:
        model: the structure (platforms only welded to the world; every cable with a rest length).
        positions: the configuration, (n_nodes, 3), m (None: the model configuration).
        mass_model: ``consistent`` or ``thesis`` (module docstring).
        stiffness_model: ``tangent`` or ``thesis`` (module docstring).
        strut_prestress: None, ``"balance"`` or one force per strut, N.
        bilateral: cables may push (the thesis's model).
        node_masses: node name -> a lumped mass added there, kg.

    Returns:
        The :class:`FEM`.

    Raises:
        ModelError: an unknown option, bad positions, a cable without rest length, a platform not welded
            to the world, no free DOF, or a bad strut prestress or node mass.
    """
    if mass_model not in MASS_MODELS:
        raise ModelError(f"mass_model must be one of {MASS_MODELS} (got {mass_model!r})")
    if stiffness_model not in STIFFNESS_MODELS:
        raise ModelError(f"stiffness_model must be one of {STIFFNESS_MODELS} (got {stiffness_model!r})")
    dim = 2 if model.planar else 3
    x = model.positions() if positions is None else np.asarray(positions, dtype=float)
    if x.shape != (len(model.nodes), 3) or not np.all(np.isfinite(x)):
        raise ModelError(f"{model.name}: positions must be a finite ({len(model.nodes)}, 3) array (got shape {x.shape})")
    for c in model.cables:
        if c.rest_length is None:
            raise ModelError(f"cable {c.name!r}: no rest length; set the rest lengths (Tensegrity.with_rest_lengths) "
                             f"before building the FEM")
    ij = np.vstack([model.strut_node_indices().reshape(-1, 2), model.cable_node_indices().reshape(-1, 2)])
    names = [s.name for s in model.struts] + [c.name for c in model.cables]
    kinds = ["strut"] * len(model.struts) + ["cable"] * len(model.cables)
    ns = len(model.struts)
    k_c, b_c, la00, c_a = cable_law.cable_parameters(model)
    k_cable_max = float(k_c.max()) if k_c.size else 1.0
    k_strut = np.array([s.axial_stiffness if s.axial_stiffness is not None else RIGID_STRUT_FACTOR * k_cable_max
                        for s in model.struts])
    k_s = np.concatenate([k_strut, k_c])
    d_vec = (x[ij[:, 1]] - x[ij[:, 0]])[:, :dim]
    l = np.linalg.norm(d_vec, axis=1)
    if np.any(l <= 1e-12):
        bad = names[int(np.argmin(l))]
        raise ModelError(f"element {bad!r}: zero length at this configuration")
    n_dir = d_vec / l[:, None]
    L0_c = np.array([c.rest_length for c in model.cables], dtype=float)
    basis, dof_names = _free_basis(model, dim)

    # Cable forces through the one force law (piezo in series: series stiffness of eq. 9.28).
    k_ser = cable_law.series_stiffness(L0_c, k_c, la00, c_a)
    f_c = cable_law.elastic_force(l[ns:], L0_c, 0.0, k_ser)
    # Taut: stretch >= 0 within TAUT_TOLERANCE (a cable at its rest length is taut with zero force, as
    # eq. 9.7 at Δl0 = 0; the S3 table's zero-force cables sit 2e-8 above their lengths by rounding).
    taut = np.ones(len(model.cables), bool) if bilateral else l[ns:] >= L0_c * (1.0 - TAUT_TOLERANCE)
    f_c = np.where(taut, f_c, 0.0)   # within the tolerance: the law's (tiny, maybe negative) force
    equilibrium = basis.T @ nodal_equilibrium_matrix(x[:, :dim], ij) if strut_prestress is not None else None
    l0_s = _strut_free_lengths(model, l[:ns], k_strut, strut_prestress, equilibrium, f_c)
    f_s = k_strut * (l[:ns] - l0_s) / l0_s
    l0 = np.concatenate([l0_s, L0_c])
    force = np.concatenate([f_s, f_c])

    if stiffness_model == "tangent":
        k_ax = np.concatenate([k_strut / l0_s, k_ser])
    else:   # eq. (7.9) as printed: k_s / l (piezo compliance ignored, as the thesis)
        k_ax = k_s / l
    active = np.concatenate([np.ones(ns, bool), taut])
    k_ax = np.where(active, k_ax, 0.0)
    gain = k_ax.copy()
    # the law's damping force per unit length rate (eq. 9.39: b_s / (L0 - l_a00)), N s/m
    damp_c = cable_law.damping_force(1.0, 0.0, L0_c, b_c, la00)
    damp = np.concatenate([np.zeros(ns), np.where(taut, damp_c, 0.0)])
    m_e = np.concatenate([[model.strut_mass(s) for s in model.struts],
                          [c.specific_mass * c.rest_length for c in model.cables]])

    n = len(model.nodes)
    Kf = np.zeros((dim * n, dim * n))
    Mf = np.zeros_like(Kf)
    Cf = np.zeros_like(Kf)
    for e in range(len(names)):
        dofs = np.r_[dim * ij[e, 0]:dim * ij[e, 0] + dim, dim * ij[e, 1]:dim * ij[e, 1] + dim]
        sl = np.ix_(dofs, dofs)
        Kf[sl] += element_stiffness(k_ax[e], force[e], l[e], n_dir[e])
        Mf[sl] += element_mass(m_e[e], dim, mass_model)
        h = projection_vector(n_dir[e])
        Cf[sl] += damp[e] * np.outer(h, h)
    for name, mass in (node_masses or {}).items():
        if name not in model._node_index():
            raise ModelError(f"node_masses: unknown node {name!r}")
        if not (isinstance(mass, (int, float, np.number)) and np.isfinite(mass) and mass >= 0):
            raise ModelError(f"node_masses: mass of node {name!r} must be a finite number >= 0 kg (got {mass!r})")
        k = model.node_index(name)
        Mf[dim * k:dim * k + dim, dim * k:dim * k + dim] += mass * np.eye(dim)
    T = basis
    return FEM(model=model, positions=x, dim=dim, names=names, kinds=kinds, nodes=ij, k_specific=k_s,
               free_length=l0, length=l, direction=n_dir, force=force, k_axial=k_ax, gain=gain,
               damping_coeff=damp, element_masses=m_e,
               slack=[c.name for c, t in zip(model.cables, taut) if not t], basis=T, dof_names=dof_names,
               M=T.T @ Mf @ T, K=T.T @ Kf @ T, C=T.T @ Cf @ T, mass_model=mass_model,
               stiffness_model=stiffness_model)


# --------------------------------------------------------------------------------------------------
# The thesis's assembly operators, built literally (eqs. 7.3-7.7, 7.16)
# --------------------------------------------------------------------------------------------------

def incidence_operator(fem: FEM, reduced: bool = True) -> np.ndarray:
    """Pi (eq. 7.6): maps element-local DOF (element e, local node i) to global node DOF.

    Unreduced: (dim n_nodes, 2 dim n_e) of 0/1 with column sums 1 and row sums n_ej (eq. 7.7).
    Reduced (the thesis's, e.g. eq. 9.1): T^T Pi, rows the free DOF q.

    Args:
        fem: the assembled FEM.
        reduced: rows the free DOF (True) or every node DOF.

    Returns:
        Pi.
    """
    d, n, ne = fem.dim, len(fem.model.nodes), fem.n_elements
    Pi = np.zeros((d * n, 2 * d * ne))
    for e in range(ne):
        for i in range(2):
            j = fem.nodes[e, i]
            Pi[d * j:d * j + d, 2 * d * e + d * i:2 * d * e + d * i + d] = np.eye(d)
    return fem.basis.T @ Pi if reduced else Pi


def element_selector(e: int, n_elements: int, dim: int) -> np.ndarray:
    """Psi_e (eq. 7.5): places element e's 2 dim local DOF in the stacked element vector.

    Args:
        e: the element's index.
        n_elements: the number of elements.
        dim: 2 or 3.

    Returns:
        Psi_e, (2 dim n_elements, 2 dim).
    """
    Psi = np.zeros((2 * dim * n_elements, 2 * dim))
    Psi[2 * dim * e:2 * dim * (e + 1), :] = np.eye(2 * dim)
    return Psi


def projection_matrix(fem: FEM) -> np.ndarray:
    """H (eq. 7.16 gives H^T): (2 dim n_e, n_e), column e is Psi_e h_e.

    Args:
        fem: the assembled FEM.

    Returns:
        H.
    """
    d, ne = fem.dim, fem.n_elements
    H = np.zeros((2 * d * ne, ne))
    for e in range(ne):
        H[2 * d * e:2 * d * (e + 1), e] = projection_vector(fem.direction[e])
    return H


def _element_rows(fem: FEM, elements) -> list[int]:
    if elements is None:
        return list(range(fem.n_elements))
    return [fem.element_index(e) if isinstance(e, str) else int(e) for e in elements]


def assemble_literal(fem: FEM, which: str = "K", elements=None) -> np.ndarray:
    """M or K as eqs. (7.3)/(7.4): Pi (sum_e Psi_e X_e Psi_e^T) Pi^T. A second formulation for tests.
    ``elements`` (names or indices) restricts the sum (e.g. the cables' part of K).

    Args:
        fem: the assembled FEM.
        which: ``K`` or ``M``.
        elements: element names or indices (None: all).

    Returns:
        The matrix in the free DOF.

    Raises:
        ModelError: ``which`` is neither, or an unknown element.
    """
    Pi = incidence_operator(fem)
    ne, d = fem.n_elements, fem.dim
    S = np.zeros((2 * d * ne, 2 * d * ne))
    for e in _element_rows(fem, elements):
        if which == "K":
            Xe = element_stiffness(fem.k_axial[e], fem.force[e], fem.length[e], fem.direction[e])
        elif which == "M":
            Xe = element_mass(fem.element_masses[e], d, fem.mass_model)
        else:
            raise ModelError(f"assemble_literal: which must be 'K' or 'M' (got {which!r})")
        Psi = element_selector(e, ne, d)
        S += Psi @ Xe @ Psi.T
    return Pi @ S @ Pi.T


# --------------------------------------------------------------------------------------------------
# Internal forces (the independent truth for K) and the equilibrium residual
# --------------------------------------------------------------------------------------------------

def nodal_internal_forces(fem: FEM, positions: np.ndarray | None = None, elements=None) -> np.ndarray:
    """Forces of the elements on the nodes, (dim n_nodes,), with each element's free length fixed.

    Uses the element law f = k_s (l - l0) / l0 on the FEM's taut elements (the branch the
    linearisation is on; slack cables stay out). K (tangent) = -T^T d f / dx T.

    Args:
        fem: the assembled FEM.
        positions: the node positions, (n_nodes, 3), m (None: the FEM's).
        elements: element names or indices (None: all).

    Returns:
        The forces, N, (dim n_nodes,).
    """
    x = fem.positions if positions is None else np.asarray(positions, dtype=float)
    d, n, ns = fem.dim, len(fem.model.nodes), len(fem.model.struts)
    # per element, the stiffness k of f = k (l - l0): struts k_s / l0 (eq. 7.10), cables the one force
    # law's series stiffness (eq. 9.28: the same k_s / L0 for a spool cable)
    k_c, _, la00, c_a = cable_law.cable_parameters(fem.model)
    k = np.concatenate([fem.k_specific[:ns] / fem.free_length[:ns],
                        cable_law.series_stiffness(fem.free_length[ns:], k_c, la00, c_a)])
    out = np.zeros(d * n)
    active = np.array([nm not in fem.slack for nm in fem.names])
    for e in _element_rows(fem, elements):
        if not active[e]:
            continue
        a, b = fem.nodes[e]
        v = (x[b] - x[a])[:d]
        l = np.linalg.norm(v)
        f = cable_law.elastic_force(l, fem.free_length[e], 0.0, k[e])
        out[d * a:d * a + d] += f * v / l
        out[d * b:d * b + d] -= f * v / l
    return out


def equilibrium_residual(fem: FEM) -> np.ndarray:
    """Unbalanced internal force at the free DOF, T^T f_internal (N): zero at an equilibrium.

    Args:
        fem: the assembled FEM.

    Returns:
        The residual, N, (n_dof,).
    """
    return fem.basis.T @ nodal_internal_forces(fem)


# --------------------------------------------------------------------------------------------------
# Modes
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Modes:
    """The elastic modes of a FEM (:func:`modes`).

    Args:
        omega: natural angular frequencies of the kept (elastic) modes, rad/s, ascending.
        Phi: the mode shapes, (n_dof, n_kept), Phi^T M Phi = I.
        excluded: rigid / zero-stiffness modes dropped.
        negative: modes with a negative eigenvalue (unstable: dropped, counted).
        eigenvalues: all lambda = omega^2, ascending, (rad/s)^2.
    """
    omega: np.ndarray        # natural angular frequencies (rad/s) of the kept (elastic) modes, ascending
    Phi: np.ndarray          # (n_dof, n_kept), Phi^T M Phi = I
    excluded: int            # rigid / zero-stiffness modes dropped (|lambda| <= tol)
    negative: int            # modes with lambda < -tol (unstable: dropped, counted)
    eigenvalues: np.ndarray = field(repr=False, default=None)   # all lambda = omega^2, ascending

    @property
    def frequencies_Hz(self) -> np.ndarray:
        """The kept modes' frequencies, Hz."""
        return self.omega / (2.0 * np.pi)


def modes(fem: FEM, zero_tol: float = ZERO_TOL) -> Modes:
    """Generalised eigenproblem K phi = lambda M phi; zero (|lambda| <= zero_tol max|lambda|) and
    negative modes are excluded and counted. Each mode's largest-magnitude entry is made positive.

    Args:
        fem: the assembled FEM.
        zero_tol: the zero threshold, relative to the largest eigenvalue magnitude.

    Returns:
        The :class:`Modes`.

    Raises:
        ModelError: the mass matrix is singular (a massless DOF).
    """
    try:
        scipy.linalg.cholesky(fem.M)
    except np.linalg.LinAlgError:
        massless = [fem.dof_names[i] for i in range(fem.n_dof) if fem.M[i, i] <= 0.0]
        raise ModelError(f"{fem.model.name}: the mass matrix is singular (massless DOF: {', '.join(massless) or '?'}); "
                         f"give the cables a specific mass or add node_masses") from None
    lam, Phi = scipy.linalg.eigh(fem.K, fem.M)
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    keep = lam > zero_tol * scale
    negative = int(np.sum(lam < -zero_tol * scale))
    Phi = Phi[:, keep]
    sign = np.sign(Phi[np.argmax(np.abs(Phi), axis=0), np.arange(Phi.shape[1])])
    Phi = Phi * sign
    return Modes(omega=np.sqrt(lam[keep]), Phi=Phi, excluded=int(np.sum(~keep)) - negative, negative=negative,
                 eigenvalues=lam)


# --------------------------------------------------------------------------------------------------
# Force Jacobians (eqs. 7.12-7.18)
# --------------------------------------------------------------------------------------------------

def placement_vector(fem: FEM, placement) -> np.ndarray:
    """A 0/1 vector over the elements from element names, a 0/1 sequence of length n_e, or None (all cables).

    Args:
        fem: the assembled FEM.
        placement: element names, a 0/1 sequence of length n_e, or None.

    Returns:
        The 0/1 vector, (n_e,).

    Raises:
        ModelError: an unknown name, or a sequence that is not n_e zeros and ones.
    """
    if placement is None:
        return np.array([k == "cable" for k in fem.kinds], dtype=float)
    items = list(placement)
    if items and all(isinstance(p, str) for p in items):
        v = np.zeros(fem.n_elements)
        for p in items:
            v[fem.element_index(p)] = 1.0
        return v
    try:
        v = np.asarray(items, dtype=float)
    except (TypeError, ValueError):
        v = np.zeros(0)   # e.g. names mixed with numbers: refused below
    if v.shape != (fem.n_elements,) or not np.all((v == 0) | (v == 1)):
        raise ModelError(f"placement vector must be {fem.n_elements} zeros/ones (elements {', '.join(fem.names)}) "
                         f"or a list of element names (got {placement!r})")
    return v


def placement_matrix(p: np.ndarray) -> np.ndarray:
    """R_c(diag(p)): the columns of diag(p) that are not empty (eq. 7.18); S_s = its transpose (7.15).

    Args:
        p: a 0/1 placement vector, (n_e,).

    Returns:
        The selection matrix, (n_e, sum p).
    """
    return np.diag(p)[:, p > 0]


def force_jacobians(fem: FEM, actuators=None, sensors=None) -> tuple[np.ndarray, np.ndarray]:
    """(J_a, J_s) = (Pi H S_a, S_s H^T Pi^T), eqs. (7.14), (7.17), in the free DOF.

    Pi H is the pin-jointed nodal equilibrium matrix reduced to the free DOF, T^T A, and is computed as
    that (:func:`tensdrake.formfinding.nodal_equilibrium_matrix`); the literal operators
    :func:`incidence_operator` and :func:`projection_matrix` give the same matrix (a test checks it).

    Args:
        fem: the assembled FEM.
        actuators: the actuated elements (see :func:`placement_vector`; None: every cable).
        sensors: the sensed elements (None: every cable).

    Returns:
        ``(J_a, J_s)``: (n_dof, n_a) and (n_s, n_dof).
    """
    PiH = fem.basis.T @ nodal_equilibrium_matrix(fem.positions[:, :fem.dim], fem.nodes)
    Sa = placement_matrix(placement_vector(fem, actuators))
    Ss = placement_matrix(placement_vector(fem, sensors)).T
    return PiH @ Sa, Ss @ PiH.T


def modal_damping(fem: FEM, m: Modes, zeta=None) -> np.ndarray:
    """Delta = diag(2 zeta_i Omega_i): from given ratio(s), or from the cables' b_s as diag(Phi^T C Phi).

    Args:
        fem: the assembled FEM.
        m: its modes.
        zeta: one damping ratio, one per kept mode, or None (the cables' damping).

    Returns:
        Delta, rad/s, (n_kept, n_kept).

    Raises:
        ModelError: the wrong number of ratios, or one negative or not finite.
    """
    if zeta is None:
        return np.diag(np.diag(m.Phi.T @ fem.C @ m.Phi))
    z = np.asarray(zeta, dtype=float)
    if z.ndim > 1 or z.size not in (1, m.omega.size):
        raise ModelError(f"damping ratios: one for all modes or one per kept mode ({m.omega.size}), got {z.size}")
    z = np.broadcast_to(z, m.omega.shape)
    if not np.all(np.isfinite(z)) or np.any(z < 0):
        raise ModelError(f"damping ratios must be finite and >= 0 (got {zeta!r})")
    return np.diag(2.0 * z * m.omega)


def modal_state_space(fem: FEM, actuators=None, sensors=None, zeta=None, output_scaling: str = "force",
                      m: Modes | None = None):
    """Almost-balanced modal state space (eqs. 7.19-7.21) as a python-control StateSpace.

    x = [Omega alpha; alpha_dot] (kept modes), u = actuator forces (N, along the element, a positive
    force pushes its nodes apart), y = sensed element forces (N, tension positive).
    ``output_scaling="force"``: C = [G J_s Phi Omega^-1, 0] (eq. 7.21, y is the force);
    ``"appendix-a"``: C = [G J_s Phi, 0] as eq. (9.13) prints it (y is force x Omega).
    Inputs and outputs are named by element.

    Args:
        fem: the assembled FEM.
        actuators: the actuated elements (see :func:`placement_vector`; None: every cable).
        sensors: the sensed elements (None: every cable).
        zeta: modal damping ratio(s), or None (the cables' damping).
        output_scaling: ``force`` or ``appendix-a``.
        m: the FEM's modes, if already computed.

    Returns:
        The ``control.StateSpace``.

    Raises:
        ModelError: an unknown scaling, or no actuator or no sensor.
    """

    if output_scaling not in OUTPUT_SCALINGS:
        raise ModelError(f"output_scaling must be one of {OUTPUT_SCALINGS} (got {output_scaling!r})")
    m = modes(fem) if m is None else m
    a, s = placement_vector(fem, actuators), placement_vector(fem, sensors)
    if a.sum() == 0 or s.sum() == 0:
        raise ModelError("modal_state_space: need at least one actuator and one sensor")
    Ja, Js = force_jacobians(fem, a, s)
    G = np.diag(fem.gain[s > 0])
    Om = np.diag(m.omega)
    Delta = modal_damping(fem, m, zeta)
    nm = m.omega.size
    A = np.block([[np.zeros((nm, nm)), Om], [-Om, -Delta]])
    B = np.vstack([np.zeros((nm, Ja.shape[1])), m.Phi.T @ Ja])
    Cq = G @ Js @ m.Phi
    if output_scaling == "force":
        Cq = Cq / m.omega[None, :]
    C = np.hstack([Cq, np.zeros_like(Cq)])
    D = np.zeros((C.shape[0], B.shape[1]))
    states = [f"Omega_alpha{i + 1}" for i in range(nm)] + [f"alpha_dot{i + 1}" for i in range(nm)]
    return control.ss(A, B, C, D, inputs=[fem.names[i] for i in np.flatnonzero(a)],
                      outputs=[fem.names[i] for i in np.flatnonzero(s)], states=states,
                      name=f"{fem.model.name}_fem")


def iff_plant(fem: FEM, active, zeta=None, m: Modes | None = None):
    """Collocated stroke -> force plant of the active elements (eqs. 3.27-3.28): u = strokes delta (m,
    positive lengthens the actuator), y = element tensions k (h^T x - delta) (N). Its zeros are the
    frequencies with the active elements' axial stiffness removed (eq. 3.17).

    Args:
        fem: the assembled FEM.
        active: the active elements (see :func:`placement_vector`).
        zeta: modal damping ratio(s), or None (the cables' damping).
        m: the FEM's modes, if already computed.

    Returns:
        The ``control.StateSpace``, inputs ``delta_<element>`` (m), outputs the element names (N).
    """

    sys = modal_state_space(fem, active, active, zeta=zeta, m=m)
    k = fem.gain[placement_vector(fem, active) > 0]
    return control.ss(sys.A, sys.B * k[None, :], sys.C, -np.diag(k), inputs=[f"delta_{n}" for n in sys.input_labels],
                      outputs=sys.output_labels, states=sys.state_labels, name=f"{fem.model.name}_iff")


def active_stiffness(fem: FEM, active) -> np.ndarray:
    """K_a = J_a G J_s: the assembled axial (material) stiffness of the active elements (eq. 3.27 b K_a b^T).

    Args:
        fem: the assembled FEM.
        active: the active elements (see :func:`placement_vector`).

    Returns:
        K_a in the free DOF, N/m.
    """
    p = placement_vector(fem, active)
    Ja, Js = force_jacobians(fem, p, p)
    return Ja @ np.diag(fem.gain[p > 0]) @ Js


# --------------------------------------------------------------------------------------------------
# The figures a person reads (the CLI's `modes --model fem`)
# --------------------------------------------------------------------------------------------------

def fem_modes(model: Tensegrity, positions: np.ndarray | None = None, mass_model: str = "consistent",
              stiffness_model: str = "tangent", strut_prestress=None, bilateral: bool = False) -> dict:
    """Frequencies (Hz, ascending) and cable-damping ratios of the elastic modes, rigid/zero modes excluded.

    Args:
        model: the structure.
        positions: the configuration, (n_nodes, 3), m (None: the model configuration).
        mass_model: ``consistent`` or ``thesis``.
        stiffness_model: ``tangent`` or ``thesis``.
        strut_prestress: None, ``"balance"`` or one force per strut, N.
        bilateral: cables may push.

    Returns:
        ``frequencies_Hz``, ``damping_ratios``, ``excluded_modes``, ``negative_modes``, ``dof``, the two
        models, ``slack_cables`` and ``equilibrium_residual_N``.
    """
    fem = assemble(model, positions, mass_model=mass_model, stiffness_model=stiffness_model,
                   strut_prestress=strut_prestress, bilateral=bilateral)
    m = modes(fem)
    Delta = np.diag(modal_damping(fem, m))
    return {"frequencies_Hz": [float(v) for v in m.frequencies_Hz],
            "damping_ratios": [float(v) for v in Delta / (2.0 * m.omega)],
            "excluded_modes": m.excluded, "negative_modes": m.negative, "dof": fem.n_dof,
            "mass_model": mass_model, "stiffness_model": stiffness_model, "slack_cables": fem.slack,
            "equilibrium_residual_N": float(np.linalg.norm(equilibrium_residual(fem)))}


# --------------------------------------------------------------------------------------------------
# Nonlinear statics of the nodal model (the equilibria the FEM is linearised at)
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Bar:
    """An element added to a static solve: force k (l - l0) (N) along nodes ``nodes`` (names).
    E.g. the edges of a rigid plate, or a cable held at a prescribed length (a very stiff bar).

    Args:
        name: the bar's name.
        nodes: its two end nodes' names.
        stiffness: k, N/m (> 0).
        free_length: l0, m (> 0).
        tension_only: it goes slack below its free length.
    """
    name: str
    nodes: tuple[str, str]
    stiffness: float        # N/m
    free_length: float      # m
    tension_only: bool = False


@dataclass(frozen=True)
class StaticSolution:
    """A static equilibrium of the nodal model: positions (n_nodes, 3), element forces (N, tension
    positive; struts, cables, then the added bars), the largest unbalanced force at a free DOF (N).

    Args:
        positions: the node positions, (n_nodes, 3), m.
        forces: the element forces, N, tension positive (struts, cables, then the added bars).
        names: the elements' names, in that order.
        residual: the largest unbalanced force at a free DOF, N.
        iterations: Newton iterations.
        slack: the names of the slack tension-only elements.
        reactions: the forces the prescribed constraints exert, N, one per row (None without them).
    """
    positions: np.ndarray
    forces: np.ndarray
    names: list[str]
    residual: float
    iterations: int
    slack: list[str]
    reactions: np.ndarray | None = None   # forces (N) the prescribed constraints exert, one per row


def _element_arrays(model: Tensegrity, rest_lengths, bilateral: bool, extra):
    """(ij, k, l0, tension_only, names): the one element law f = k (l - l0) for struts (the FEM's EA or
    RIGID_STRUT_FACTOR stiffness, free length the model length), cables (eq. 9.28 series stiffness), bars."""
    idx = model._node_index()
    ns = len(model.struts)
    k_c, _, la00, c_a = cable_law.cable_parameters(model)
    L0 = np.array([c.rest_length if c.rest_length is not None else np.nan for c in model.cables], float)
    if rest_lengths is not None:
        L0 = np.asarray(rest_lengths, dtype=float).ravel()
        if L0.size != len(model.cables):
            raise ModelError(f"{model.name}: need {len(model.cables)} rest lengths (got {L0.size})")
    if not np.all(np.isfinite(L0) & (L0 > 0)):
        bad = [c.name for c, v in zip(model.cables, L0) if not (np.isfinite(v) and v > 0)]
        raise ModelError(f"{model.name}: cable(s) {', '.join(bad)} have no positive rest length")
    k_cable_max = float(k_c.max()) if k_c.size else 1.0
    k_strut = np.array([s.axial_stiffness if s.axial_stiffness is not None else RIGID_STRUT_FACTOR * k_cable_max
                        for s in model.struts])
    l0_s = np.array([s.length if s.length is not None else model.strut_length(s) for s in model.struts])
    for b in extra:
        for nd in b.nodes:
            if nd not in idx:
                raise ModelError(f"bar {b.name!r}: unknown node {nd!r}")
        if not (b.stiffness > 0 and b.free_length > 0):
            raise ModelError(f"bar {b.name!r}: stiffness and free length must be positive")
    ij = np.vstack([model.strut_node_indices().reshape(-1, 2), model.cable_node_indices().reshape(-1, 2),
                    np.array([[idx[b.nodes[0]], idx[b.nodes[1]]] for b in extra], int).reshape(-1, 2)])
    k = np.concatenate([k_strut / l0_s, cable_law.series_stiffness(L0, k_c, la00, c_a), [b.stiffness for b in extra]])
    l0 = np.concatenate([l0_s, L0, [b.free_length for b in extra]])
    tension_only = np.concatenate([np.zeros(ns, bool), np.full(len(model.cables), not bilateral),
                                   [b.tension_only for b in extra]]).astype(bool)
    names = [s.name for s in model.struts] + [c.name for c in model.cables] + [b.name for b in extra]
    return ij, k, l0, tension_only, names


def static_equilibrium(model: Tensegrity, rest_lengths=None, positions=None, bilateral: bool = False,
                       extra: tuple[Bar, ...] = (), prescribed=None, loads=None, rtol: float = 1e-10,
                       max_iterations: int = 200) -> StaticSolution:
    """The static equilibrium of the nodal model near ``positions`` (default the model configuration).

    Elements as the FEM has them (struts elastic bars, cables through the one force law, tension-only
    unless ``bilateral``), nodes constrained by the model's joints (as the FEM), plus ``extra`` bars,
    ``prescribed`` = (A, d): linear constraints A x = d on the stacked node coordinates x (3 n_nodes),
    e.g. a plate centroid held at a point, and nodal ``loads`` (n_nodes, 3) in N.

    Newton's method on the potential energy U = sum_e k_e max(l_e - l0_e, 0)^2 / 2 (tension-only; the
    square for struts, bars and bilateral cables) - loads . x, which is smooth where a cable goes slack,
    with a backtracking line search and a Levenberg shift where the tangent stiffness is not positive
    definite. Converged when the largest unbalanced force is below ``rtol`` x the largest element
    force (or the round-off floor 1e4 eps k_max size of the stiffest element), or when the steps
    stagnate at round-off below 1e-5 x that force; otherwise raises ModelError saying how far it got.

    Args:
        model: the structure (not planar).
        rest_lengths: the cables' rest lengths, m (None: the model's).
        positions: the start, (n_nodes, 3), m (None: the model configuration).
        bilateral: cables may push.
        extra: bars added to the solve.
        prescribed: ``(A, d)``, linear constraints on the stacked node coordinates, or None.
        loads: nodal loads, (n_nodes, 3), N, or None.
        rtol: the convergence bound, relative to the largest element force.
        max_iterations: the most Newton steps.

    Returns:
        The :class:`StaticSolution`.

    Raises:
        ModelError: bad inputs, constraints the joints cannot meet, or no convergence.
    """
    dim = 3
    if model.planar:
        raise ModelError("static_equilibrium: planar models are not supported")
    x0 = model.positions() if positions is None else np.asarray(positions, dtype=float)
    n = len(model.nodes)
    if x0.shape != (n, 3) or not np.all(np.isfinite(x0)):
        raise ModelError(f"{model.name}: positions must be a finite ({n}, 3) array")
    ij, k, l0, tension_only, names = _element_arrays(model, rest_lengths, bilateral, extra)
    T, _ = _free_basis(model, dim)
    f_ext = np.zeros(3 * n) if loads is None else np.asarray(loads, dtype=float).reshape(3 * n)
    base = x0.ravel().copy()
    if prescribed is not None:
        A, d = (np.atleast_2d(np.asarray(prescribed[0], float)), np.atleast_1d(np.asarray(prescribed[1], float)))
        AT = A @ T
        q_p, *_ = np.linalg.lstsq(AT, d - A @ base, rcond=None)
        if np.linalg.norm(AT @ q_p - (d - A @ base)) > 1e-9 * max(1.0, np.linalg.norm(d)):
            raise ModelError(f"{model.name}: the prescribed constraints cannot be met with the joints' free directions")
        base = base + T @ q_p
        N = scipy.linalg.null_space(AT)
        T = T @ N
    a, b = ij[:, 0], ij[:, 1]

    def state(z):
        x = (base + T @ z).reshape(n, 3)
        v = x[b] - x[a]
        l = np.linalg.norm(v, axis=1)
        stretch = l - l0
        active = ~tension_only | (stretch > 0)
        f = np.where(active, k * stretch, 0.0)
        return x, v, l, f, active

    def energy(z):
        x, _, _, f, active = state(z)
        return 0.5 * float(np.sum(np.where(active, f ** 2 / k, 0.0))) - f_ext @ x.ravel()

    def gradient_hessian(z):
        x, v, l, f, active = state(z)
        u = v / l[:, None]
        g = np.zeros(3 * n)
        fu = f[:, None] * u
        np.add.at(g, (3 * a[:, None] + np.arange(3)).ravel(), -fu.ravel())
        np.add.at(g, (3 * b[:, None] + np.arange(3)).ravel(), fu.ravel())
        g -= f_ext
        H = np.zeros((3 * n, 3 * n))
        kk = np.where(active, k, 0.0)
        blocks = (kk - f / l)[:, None, None] * np.einsum("ei,ej->eij", u, u) + (f / l)[:, None, None] * np.eye(3)
        for p, q, sign in ((a, a, 1.0), (b, b, 1.0), (a, b, -1.0), (b, a, -1.0)):
            rows = (3 * p[:, None, None] + np.arange(3)[None, :, None]) * np.ones(3, int)[None, None, :]
            cols = (3 * q[:, None, None] + np.arange(3)[None, None, :]) * np.ones(3, int)[None, :, None]
            np.add.at(H, (rows.ravel(), cols.ravel()), sign * blocks.ravel())
        return T.T @ g, T.T @ H @ T, f

    z = np.zeros(T.shape[1])
    scale = 1.0
    # round-off floor of the residual: a position error of eps x size in the stiffest element
    size = float(np.linalg.norm(x0.max(axis=0) - x0.min(axis=0))) or 1.0
    floor = 1e4 * np.finfo(float).eps * float(k.max()) * size
    for it in range(1, max_iterations + 1):
        r, Hr, f = gradient_hessian(z)
        scale = max(float(np.max(np.abs(f), initial=0.0)), float(np.max(np.abs(f_ext), initial=0.0)), 1e-12)
        if np.max(np.abs(r), initial=0.0) <= max(rtol * scale, floor):
            break
        mu = 0.0
        while True:
            try:
                L = scipy.linalg.cho_factor(Hr + mu * np.eye(Hr.shape[0]))
                break
            except np.linalg.LinAlgError:
                mu = max(2.0 * mu, 1e-9 * float(np.max(np.abs(np.diag(Hr)), initial=1.0)))
        step = -scipy.linalg.cho_solve(L, r)
        U0, slope = energy(z), float(r @ step)
        t = 1.0
        while energy(z + t * step) > U0 + 1e-4 * t * slope and t > 1e-12:
            t *= 0.5
        if np.linalg.norm(t * step) <= 1e-13 * size and np.max(np.abs(r)) <= 1e-5 * scale:
            break   # stagnated at round-off (the energy cannot resolve a smaller step)
        z = z + t * step
    else:
        raise ModelError(f"{model.name}: no static equilibrium within {max_iterations} Newton steps "
                         f"(largest unbalanced force {np.max(np.abs(r)):.3g} N of {scale:.3g} N)")
    x, _, l, f, active = state(z)
    reactions = None
    if prescribed is not None:
        # multipliers of A x = d: the constraint forces that balance the elements' residual
        T0, _ = _free_basis(model, dim)
        g_full = np.zeros(3 * n)
        u = (x[b] - x[a]) / l[:, None]
        np.add.at(g_full, (3 * a[:, None] + np.arange(3)).ravel(), -(f[:, None] * u).ravel())
        np.add.at(g_full, (3 * b[:, None] + np.arange(3)).ravel(), (f[:, None] * u).ravel())
        g_full -= f_ext
        lam, *_ = np.linalg.lstsq((A @ T0).T, T0.T @ g_full, rcond=None)
        reactions = lam
    return StaticSolution(positions=x, forces=f, names=names, residual=float(np.max(np.abs(r), initial=0.0)),
                          iterations=it, slack=[nm for nm, t_o, act in zip(names, tension_only, active) if t_o and not act],
                          reactions=reactions)
