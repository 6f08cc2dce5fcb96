"""Statics in generalised coordinates of the rigid-body joint tree (struts rigid, cables as forces).

Equilibrium of generalised forces at coordinates q (tension t > 0 pulls a cable's ends together, so
the generalised cable force is -J^T t with J = dL/dq):

    A t = Q_g + Q_ext,      A = J^T (nq x n_cables),  Q_ext = J_node^T f.

Counting (Pellegrino-Calladine, in generalised coordinates): with r = rank J,

* self-stress states  s = n_cables - r   (null space of A: tensions in equilibrium with no load),
* mechanisms          m = nq - n_trivial - r, where the *trivial* directions move no node at all
  (null space of the node Jacobian: e.g. a ball-jointed strut spinning about its own axis).

Rank tolerance: singular values below ``RANK_RTOL`` x the largest count as zero. The Jacobians are
complex-step exact: the dropped singular values are <= 3e-16 relative, while the smallest kept ones are
>= 1.9e-3 relative for every catalog and generated structure (up to a 300-cable 9 x 6 tower);
1e-9 sits six decades from both.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linprog

from . import allocation
from .allocation import RANK_RTOL
from .cable_law import cable_parameters, rest_length_for_tension, tension
from .kinematics import Kinematics
from .model import ModelError, Tensegrity

# --------------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------------

def _kinematics(model: Tensegrity | Kinematics) -> Kinematics:
    kin = model if isinstance(model, Kinematics) else Kinematics(model)
    if kin.model.loops:
        raise ModelError(f"{kin.model.name}: statics here work on joint trees; this structure closes "
                         f"{len(kin.model.loops)} loop(s) ({', '.join(j.name for j in kin.model.loops)}): "
                         f"use its tree variant, or the Drake equilibrium solve")
    return kin


def _coordinates(kin: Kinematics, q) -> np.ndarray:
    if q is None:
        return kin.q0.copy()
    q = np.asarray(q, dtype=float)
    if q.ndim != 1 or q.shape[0] != kin.nq:
        raise ModelError(f"{kin.model.name}: q must be a vector of {kin.nq} coordinates "
                         f"({', '.join(kin.q_names[:3])}, ...), got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ModelError(f"{kin.model.name}: q must be finite")
    return q


def _node_forces(kin: Kinematics, node_forces) -> np.ndarray:
    n = len(kin.model.nodes)
    if node_forces is None:
        return np.zeros((n, 3))
    if isinstance(node_forces, dict):
        f = np.zeros((n, 3))
        for name, v in node_forces.items():
            if name not in kin.model.node_names:
                raise ModelError(f"{kin.model.name}: node_forces names unknown node {name!r}")
            v = np.asarray(v, dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ModelError(f"node_forces[{name!r}] must be a finite 3-vector (N), got {v.tolist()}")
            f[kin.model.node_index(name)] += v
        return f
    f = np.asarray(node_forces, dtype=float)
    if f.shape != (n, 3):
        raise ModelError(f"{kin.model.name}: node_forces must have shape ({n}, 3) (one world-frame force "
                         f"per node, N) or be a dict node -> force; got shape {f.shape}")
    if not np.all(np.isfinite(f)):
        raise ModelError(f"{kin.model.name}: node_forces must be finite")
    return f


def _rank(s: np.ndarray, rtol: float = RANK_RTOL) -> int:
    return int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0


def null_space(M: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Orthonormal basis of the null space of a matrix, by SVD.

    Args:
        M: the matrix (a row vector is taken as one row).
        rtol: singular values below ``rtol`` x the largest count as zero.

    Returns:
        The basis as columns (shape: M's column count by the null space's dimension).
    """
    M = np.atleast_2d(M)
    if M.shape[0] == 0:
        return np.eye(M.shape[1])
    _, s, vt = np.linalg.svd(M)
    r = _rank(s, rtol)
    return vt[r:].T.copy()


# --------------------------------------------------------------------------------------------------
# Equilibrium matrix and counts
# --------------------------------------------------------------------------------------------------

def equilibrium_matrix(model: Tensegrity | Kinematics, q=None) -> np.ndarray:
    """The equilibrium matrix A = J^T: column i is the generalised force of unit tension in cable i.

    Its sign is that of -force: A t balances the applied generalised load.

    Args:
        model: the structure, or its :class:`~tensdrake.kinematics.Kinematics` (joint trees only).
        q: the coordinates (model order; default: the model configuration).

    Returns:
        A, shape (nq, n_cables).
    """
    kin = _kinematics(model)
    return kin.cable_jacobian(_coordinates(kin, q)).T


@dataclass
class StaticsResult:
    """Rank, self-stress states and mechanisms of a structure at a pose (made by :func:`analyse`).

    Args:
        nq: the number of generalised coordinates.
        n_cables: the number of cables.
        rank: r, the rank of the cable Jacobian J = dL/dq.
        n_trivial: the number of trivial directions (coordinate rates that move no node).
        self_stress: shape (n_cables, s): orthonormal columns, tension vectors in equilibrium with no load.
        mechanisms: shape (nq, m): orthonormal columns, coordinate rates that keep every cable length
            (to first order) and are orthogonal to the trivial directions.
        trivial: shape (nq, n_trivial): orthonormal columns, coordinate rates that move no node.
        singular_values: J's singular values, descending.
    """
    nq: int
    n_cables: int
    rank: int
    n_trivial: int
    self_stress: np.ndarray      # (n_cables, s): orthonormal columns, tension vectors
    mechanisms: np.ndarray       # (nq, m): orthonormal columns, coordinate rates
    trivial: np.ndarray          # (nq, n_trivial): coordinate rates that move no node
    singular_values: np.ndarray  # of J, descending

    @property
    def self_stress_states(self) -> int:
        """s, the number of independent self-stress states (n_cables - r)."""
        return self.self_stress.shape[1]

    @property
    def mechanism_count(self) -> int:
        """m, the number of infinitesimal mechanisms (nq - n_trivial - r)."""
        return self.mechanisms.shape[1]

    @property
    def dof(self) -> int:
        """Coordinates that move nodes (nq minus the trivial directions)."""
        return self.nq - self.n_trivial


def analyse(model: Tensegrity | Kinematics, q=None, rtol: float = RANK_RTOL) -> StaticsResult:
    """Rank, self-stress states and infinitesimal mechanisms at a pose.

    Args:
        model: the structure, or its :class:`~tensdrake.kinematics.Kinematics` (joint trees only).
        q: the coordinates (model order; default: the model configuration).
        rtol: the rank tolerance, relative to the largest singular value of J.

    Returns:
        The counts, the self-stress states (orthonormal tension vectors), the mechanisms and the trivial
        directions (orthonormal coordinate rates) and J's singular values.
    """
    kin = _kinematics(model)
    q = _coordinates(kin, q)
    J = kin.cable_jacobian(q)
    nc, nq = J.shape
    if J.size:  # one SVD gives the rank, the singular values and the self-stress (left null space of J)
        U, s, _ = np.linalg.svd(J)
        r = _rank(s, rtol)
        self_stress = U[:, r:].copy()
    else:
        s, r, self_stress = np.zeros(0), 0, np.eye(nc)
    trivial = null_space(kin.node_jacobian(q), rtol)
    # mechanisms: cable-length-preserving rates orthogonal to the trivial ones
    mechanisms = null_space(np.vstack([J, trivial.T]), rtol) if nq else np.zeros((0, 0))
    res = StaticsResult(nq, nc, r, trivial.shape[1], self_stress, mechanisms, trivial, s)
    assert res.mechanism_count == nq - res.n_trivial - r, "mechanism count breaks the rank identity"
    return res


def prestress_stiffness(model: Tensegrity | Kinematics, tensions, q=None, mechanisms=None) -> np.ndarray:
    """Geometric (prestress) stiffness on the infinitesimal mechanisms: K_ij = sum_c t_c mu_i' H_c mu_j,
    H_c the Hessian of cable length c (gravity's own Hessian left out). Positive definite means the
    self-stress stiffens every first-order mechanism (Pellegrino-Calladine: prestress-stable).

    Second derivatives by central differences of the complex-step Jacobian along each mechanism
    (step 1e-5: truncation ~1e-10 relative, well below any stiffness that matters).

    Args:
        model: the structure, or its :class:`~tensdrake.kinematics.Kinematics` (joint trees only).
        tensions: one tension per cable, N.
        q: the coordinates (model order; default: the model configuration).
        mechanisms: the mechanisms as columns (default: those :func:`analyse` finds at q).

    Returns:
        K, square, one row and column per mechanism (N m or N per unit of the coordinates).
    """
    kin = _kinematics(model)
    q = _coordinates(kin, q)
    t = np.asarray(tensions, dtype=float)
    if t.shape != (len(kin.model.cables),):
        raise ModelError(f"{kin.model.name}: tensions must have one entry per cable ({len(kin.model.cables)}), "
                         f"got shape {t.shape}")
    M = analyse(kin, q).mechanisms if mechanisms is None else np.asarray(mechanisms, dtype=float)
    if M.ndim != 2 or M.shape[0] != kin.nq:
        raise ModelError(f"{kin.model.name}: mechanisms must be columns of {kin.nq} coordinate rates, "
                         f"got shape {M.shape}")
    h = 1e-5
    K = np.zeros((M.shape[1], M.shape[1]))
    for j in range(M.shape[1]):
        dJ = (kin.cable_jacobian(q + h * M[:, j]) - kin.cable_jacobian(q - h * M[:, j])) / (2 * h)
        K[:, j] = M.T @ (dJ.T @ t)
    return 0.5 * (K + K.T)


# --------------------------------------------------------------------------------------------------
# Inverse statics
# --------------------------------------------------------------------------------------------------

@dataclass
class InverseStaticsResult:
    """Cable tensions that hold a pose, and how well (made by :func:`inverse_statics`).

    Args:
        tensions: shape (n_cables,), N, cable order.
        residual: ||A t - Q|| (N or N m, generalised).
        method: ``"least-squares"`` (unique tensions), ``"qp"`` (redundant, tension-only) or
            ``"min-norm"``.
        feasible: the pose is held by these tensions, every one >= t_min (tension-only).
        held: the load lies in range(A) (bilateral cables could hold the pose).
        t_min: the least tension asked of a tension-only cable, N.
        load: the generalised load Q = Q_g + Q_ext balanced by A t (N or N m per coordinate).
        self_stress_states: s, the number of independent self-stress states.
        cable_names: the cables' names, cable order.
        message: why the pose is not held or not feasible ("" when it is).
        limiting_cables: 1-based numbers of the cables that limit the least tension; set when
            tension-only fails.
    """
    tensions: np.ndarray          # (n_cables,) N, cable order
    residual: float               # ||A t - Q|| (N or N m, generalised)
    method: str                   # "least-squares" (unique), "qp" (redundant, tension-only), "min-norm"
    feasible: bool                # the pose is held by these tensions, every one >= t_min (tension-only)
    held: bool                    # the load lies in range(A) (bilateral cables could hold the pose)
    t_min: float
    load: np.ndarray              # generalised load Q = Q_g + Q_ext balanced by A t
    self_stress_states: int
    cable_names: list[str] = field(default_factory=list)
    message: str = ""
    limiting_cables: list[int] = field(default_factory=list)  # 1-based; set when tension-only fails

    @property
    def min_tension(self) -> float:
        """The smallest tension, N (0 without cables)."""
        return float(np.min(self.tensions)) if self.tensions.size else 0.0

    @property
    def compressive_cables(self) -> list[int]:
        """1-based numbers of the cables that would have to push (t < 0 beyond round-off)."""
        tol = 1e-9 * max(1.0, float(np.max(np.abs(self.tensions), initial=0.0)))
        return [i + 1 for i, t in enumerate(self.tensions) if t < -tol]


def generalised_load(model: Tensegrity | Kinematics, q=None, node_forces=None) -> np.ndarray:
    """Q = Q_g + J_node^T f: gravity plus external world-frame node forces, as generalised forces.

    Args:
        model: the structure, or its :class:`~tensdrake.kinematics.Kinematics` (joint trees only).
        q: the coordinates (model order; default: the model configuration).
        node_forces: world-frame forces, N: an array (n_nodes, 3) or a dict node name -> 3-vector
            (default: none).

    Returns:
        Q, one entry per coordinate (N or N m).
    """
    kin = _kinematics(model)
    q = _coordinates(kin, q)
    f = _node_forces(kin, node_forces)
    Q = kin.gravity_force(q)
    if np.any(f):
        Q = Q + kin.node_jacobian(q).T @ f.ravel()
    return Q


def inverse_statics(model: Tensegrity | Kinematics, q=None, node_forces=None, t_min: float = 0.0,
                    bilateral: bool = False, rtol: float = RANK_RTOL) -> InverseStaticsResult:
    """Cable tensions that hold the structure at q against gravity and node forces (the one tension
    solve of :mod:`tensdrake.allocation` with A = J^T).

    * Unique tensions (s = 0): least squares; ``held`` says whether the load lies in range(A).
    * Redundant (s > 0), tension-only: the least prestress that holds the pose with every cable at
      least t_min (t = t_p + N a, a QP in the self-stress coordinates). If no such a exists,
      ``feasible`` is False and the minimum-norm tensions are returned (its negative entries name the
      cables that would push).
    * ``bilateral=True``: the minimum-norm solution of the equality only (cables may push); ``feasible``
      still reports whether *these* tensions are all >= t_min.

    Args:
        model: the structure, or its :class:`~tensdrake.kinematics.Kinematics` (joint trees only).
        q: the coordinates (model order; default: the model configuration).
        node_forces: world-frame forces on nodes, N (see :func:`generalised_load`).
        t_min: the least tension a tension-only cable must carry, N.
        bilateral: cables may push (the thesis's model).
        rtol: the rank tolerance of the equilibrium matrix.

    Returns:
        The tensions (N, cable order), the residual, the method, whether the pose is held and feasible,
        and the cables that limit it.
    """
    kin = _kinematics(model)
    q = _coordinates(kin, q)
    if not (np.isfinite(t_min) and t_min >= 0):
        raise ModelError(f"t_min = {t_min} N: must be finite and >= 0 (a tension-only cable never pushes; "
                         f"use bilateral cables to let cables push)")
    A = kin.cable_jacobian(q).T
    Q = generalised_load(kin, q, node_forces)
    names = [c.name for c in kin.model.cables]
    al = allocation.allocate(A, Q, t_min=t_min, bilateral=bilateral, rtol=rtol)
    s = al.self_stress_states
    method = {"interval": "qp"}.get(al.method, al.method)
    r = InverseStaticsResult(al.tensions, al.residual, method, al.feasible, al.held, t_min, Q, s, names,
                             limiting_cables=al.limiting_cables)
    if not al.held:
        r.message = (f"the load is outside the range of the equilibrium matrix: no cable tensions hold "
                     f"this pose (residual {al.residual:.3g})")
    elif bilateral:
        pass
    elif s == 0 and not r.feasible:
        r.message = (f"the tensions are unique and cables {r.compressive_cables or '(none)'} would have "
                     f"to push (or lie below t_min = {t_min} N): a tension-only structure cannot hold this pose")
    elif al.best_min_tension is not None:
        r.message = (f"no tension-only solution with t >= {t_min} N exists: the best minimum tension is "
                     f"{al.best_min_tension:.6g} N, limited by cables {al.limiting_cables}; in the "
                     f"minimum-norm solution cables {r.compressive_cables} push")
    return r


def best_prestress(model: Tensegrity | Kinematics, q=None) -> tuple[np.ndarray, float, list[int]]:
    """The self-stress state whose smallest cable tension is largest, for a largest tension of 1.

    An LP over the self-stress space; ties go to the largest total tension.

    Args:
        model: the structure, or its :class:`~tensdrake.kinematics.Kinematics` (joint trees only).
        q: the coordinates (model order; default: the model configuration).

    Returns:
        The state (one tension per cable, the largest 1), its smallest tension (> 0: every cable can be
        prestressed) and the 1-based cables that sit at that smallest value. Without self-stress:
        (zeros, 0, every cable).
    """
    a = analyse(model, q)
    N = a.self_stress
    nc = a.n_cables
    if N.shape[1] == 0:
        return np.zeros(nc), 0.0, list(range(1, nc + 1))
    # max tau s.t. tau <= t = N x <= 1 (basis-independent; optimal whenever tau >= 0); among the optimal
    # states the one with the largest total tension (else t = 0 would do whenever tau = 0)
    zero = np.zeros(nc)
    best = allocation.max_min_tension(zero, N, upper=1.0)
    t = zero
    if best is not None:
        res = linprog(-N.sum(axis=0), A_ub=np.vstack([-N, N]),
                      b_ub=np.r_[np.full(nc, -(best[1] - 1e-12)), np.ones(nc)],
                      bounds=[(None, None)] * N.shape[1], method="highs")
        t = N @ res.x if res.success else best[0]
    if np.max(t) <= 1e-6:   # the LPs work to ~1e-9; a real state here reaches a largest tension of 1
        # no state with t >= 0 but t = 0: every state makes some cable push. A largest tension of 1 means
        # some cable k sits at 1; one LP per k, keep the largest smallest tension.
        tops = [b for b in (allocation.max_min_tension(zero, N, upper=1.0, top=k) for k in range(nc)) if b is not None]
        t = max(tops, key=lambda b: b[1])[0] if tops else N[:, 0] * np.sign(N[np.argmax(np.abs(N[:, 0])), 0])
    t = t / np.max(np.abs(t))
    tol = 1e-9
    return t, float(np.min(t)), [i + 1 for i in range(nc) if t[i] <= np.min(t) + tol]


def rest_length_tensions(model: Tensegrity | Kinematics, q=None) -> tuple[np.ndarray, float]:
    """The tensions of the cables at their own rest lengths, and what they leave unbalanced.

    Tension-only law, at rest, zero stroke.

    Args:
        model: the structure, or its :class:`~tensdrake.kinematics.Kinematics` (joint trees only).
        q: the coordinates (model order; default: the model configuration).

    Returns:
        The tensions (N, cable order) and the generalised force they leave unbalanced against gravity,
        ||A t - Q_g|| (N or N m).
    """
    kin = _kinematics(model)
    q = _coordinates(kin, q)
    m = kin.model
    if any(c.rest_length is None for c in m.cables):
        raise ModelError(f"{m.name}: cables {', '.join(c.name for c in m.cables if c.rest_length is None)} "
                         f"have no rest length")
    k_s, b_s, l_a00, c_a = cable_parameters(m)
    L0 = np.array([c.rest_length for c in m.cables])
    t = tension(kin.cable_lengths(q), 0.0, L0, 0.0, 0.0, k_s, b_s, l_a00, c_a)
    return t, float(np.linalg.norm(kin.cable_jacobian(q).T @ t - kin.gravity_force(q)))


# --------------------------------------------------------------------------------------------------
# Rest lengths
# --------------------------------------------------------------------------------------------------

def rest_lengths_for_pose(model: Tensegrity, q=None, bilateral: bool = True, node_forces=None,
                          t_min: float = 0.0) -> tuple[np.ndarray, InverseStaticsResult]:
    """Rest lengths L0 (m, cable order) that make the inverse-statics tensions the cables' elastic
    tensions at q (eq. 9.30; piezo cables at zero stroke).

    Args:
        model: the structure (joint trees only).
        q: the coordinates (model order; default: the model configuration).
        bilateral: cables may push (the thesis's model); with False the tensions must be tension-only.
        node_forces: world-frame forces on nodes, N (see :func:`generalised_load`).
        t_min: the least tension of a tension-only cable, N.

    Returns:
        The rest lengths (m, cable order) and the inverse-statics result they come from.

    Raises:
        ModelError: a tension-only request at a pose that needs pushing cables (the message names them),
            or a tension that no rest length gives.
    """
    kin = _kinematics(model)
    q = _coordinates(kin, q)
    res = inverse_statics(kin, q, node_forces=node_forces, t_min=t_min, bilateral=bilateral)
    if not res.held:
        raise ModelError(f"{kin.model.name}: {res.message}")
    if not bilateral and not res.feasible:
        raise ModelError(f"{kin.model.name}: {res.message}")
    return rest_lengths_for_tensions(kin.model, res.tensions, kin.cable_lengths(q)), res


def rest_lengths_for_tensions(model: Tensegrity, tensions, lengths) -> np.ndarray:
    """The rest lengths that give these tensions at these lengths (eq. 9.30 per cable, zero stroke).

    Args:
        model: the structure.
        tensions: one tension per cable, N.
        lengths: one length per cable, m.

    Returns:
        The rest lengths, m, cable order.

    Raises:
        ModelError: a shape that does not match the cables, or a rest length not above the piezo's rest
            length (0 for a spool cable).
    """
    k_s, _, l_a00, c_a = cable_parameters(model)
    nc = len(model.cables)
    t, L = np.asarray(tensions, dtype=float), np.asarray(lengths, dtype=float)
    if t.shape != (nc,) or L.shape != (nc,):
        raise ModelError(f"{model.name}: need one tension and one length per cable ({nc}), got shapes "
                         f"{t.shape} and {L.shape}")
    L0 = rest_length_for_tension(t, L, k_s, l_a00, c_a)
    for c, l0, f in zip(model.cables, L0, t):
        lim = c.piezo.rest_length if c.piezo else 0.0
        if not l0 > lim:
            raise ModelError(f"cable {c.name!r}: tension {f:.6g} N asks for rest length {l0:.6g} m, "
                             f"not above {lim} m (the piezo's rest length, 0 for a spool cable)")
    return L0


def model_at_rest_lengths_for_pose(model: Tensegrity, q=None, bilateral: bool = True, node_forces=None,
                                   t_min: float = 0.0) -> Tensegrity:
    """The model with the rest lengths of :func:`rest_lengths_for_pose`: a model in static equilibrium.

    Args:
        model: the structure (joint trees only).
        q: the coordinates (model order; default: the model configuration).
        bilateral: cables may push (the thesis's model).
        node_forces: world-frame forces on nodes, N.
        t_min: the least tension of a tension-only cable, N.

    Returns:
        A copy of the model with those rest lengths.

    Raises:
        ModelError: as :func:`rest_lengths_for_pose`.
    """
    L0, _ = rest_lengths_for_pose(model, q, bilateral=bilateral, node_forces=node_forces, t_min=t_min)
    return model.with_rest_lengths(L0)


# --------------------------------------------------------------------------------------------------
# Cables no motion lengthens, and why a pose is not held
# --------------------------------------------------------------------------------------------------

def fixed_nodes(model: Tensegrity) -> set[str]:
    """Nodes no motion of the joint tree moves: points of bodies welded to the world (directly or through
    welds), and the joint points of joints whose parent is such a body or the world (a ball joint's
    centre stays put) unless the joint slides (ball_on_line, ball_on_plane) or is free.

    Args:
        model: the structure.

    Returns:
        The names of the fixed nodes.
    """
    grounded = {"world"}
    changed = True
    while changed:
        changed = False
        for j in model.joints:
            if j.kind == "weld" and j.parent in grounded and j.child not in grounded:
                grounded.add(j.child)
                changed = True
    out = set()
    for p in model.platforms:
        if p.name in grounded:
            out.update(p.attachments)
    for s in model.struts:
        if s.name in grounded:
            out.update(s.nodes)
    for j in model.joints:
        if j.parent in grounded and j.node is not None and j.kind in ("ball", "universal", "revolute", "weld"):
            out.add(j.node)
    return out


def ground_cables(model: Tensegrity) -> dict[int, str]:
    """{1-based cable: why} for cables whose length no motion changes: both ends fixed to the ground
    (a base ring), or both on one rigid body. Such a cable keeps the tension its rest length gives
    it, acts on no body (a self-stress of its own in :func:`analyse`), can be neither sensed nor actuated
    to any effect: placement leaves it out.

    Args:
        model: the structure.

    Returns:
        {1-based cable number: why}, for every such cable.
    """
    fixed = fixed_nodes(model)
    carriers = {}
    for s in model.struts:
        for n in s.nodes:
            carriers.setdefault(n, set()).add(s.name)
    for p in model.platforms:
        for n in p.attachments:
            carriers.setdefault(n, set()).add(p.name)
    out = {}
    for i, c in enumerate(model.cables):
        a, b = c.nodes
        if a in fixed and b in fixed:
            out[i + 1] = "both ends fixed to the ground"
        elif carriers.get(a, set()) & carriers.get(b, set()):
            body = sorted(carriers[a] & carriers[b])[0]
            out[i + 1] = f"both ends on body {body}"
    return out


def unheld_explanation(model: Tensegrity | Kinematics, tensions=None, q=None) -> dict | None:
    """Why inverse statics finds no tensions for a pose that a simulation may show standing, or None when
    the load lies in the range of the equilibrium matrix.

    Inverse statics solves A t = Q at the given pose with the struts rigid and the geometry fixed (first
    order). When gravity does work on an infinitesimal mechanism m (m^T Q != 0), no tensions do that.
    A prestress t stiffens the mechanism to second order (:func:`prestress_stiffness`, K = m^T H(t) m):
    if K is positive definite the structure stands a little away from this pose, where the geometry has
    changed by about dq = m K^-1 m^T Q (a first estimate of the sag, ``sag_estimate_m``: its largest node
    displacement). ``tensions``: the prestress to judge it by (default: the model's rest lengths', else
    the best self-stress state scaled to 100 N).

    Args:
        model: the structure, or its :class:`~tensdrake.kinematics.Kinematics` (joint trees only).
        tensions: the prestress to judge the pose by, N per cable (default: as above).
        q: the coordinates (model order; default: the model configuration).

    Returns:
        None when the load lies in the range of the equilibrium matrix; else a dict: ``residual``,
        ``mechanisms`` (their number), ``gravity_work``, ``prestress_source``,
        ``prestress_stiffness_eigenvalues``, ``prestress_stable`` and ``sag_estimate_m`` (m, None when
        the prestress does not stiffen every mechanism).
    """
    kin = _kinematics(model)
    q = _coordinates(kin, q)
    a = analyse(kin, q)
    Q = generalised_load(kin, q)
    A = kin.cable_jacobian(q).T
    al = allocation.allocate(A, Q, bilateral=True)
    if al.held or a.mechanism_count == 0:
        return None
    M = a.mechanisms
    if tensions is None:
        if all(c.rest_length is not None for c in kin.model.cables):
            tensions, _ = rest_length_tensions(kin, q)
            source = "the model's rest lengths"
        else:
            state, _, _ = best_prestress(kin, q)
            tensions, source = 100.0 * state, "the best self-stress state at 100 N"
    else:
        source = "the given tensions"
    K = prestress_stiffness(kin, tensions, q, M)
    eig = np.linalg.eigvalsh(K) if K.size else np.zeros(0)
    work = M.T @ Q
    out = {"residual": float(al.residual), "mechanisms": int(M.shape[1]), "gravity_work": float(np.linalg.norm(work)),
           "prestress_source": source, "prestress_stiffness_eigenvalues": eig.tolist(),
           "prestress_stable": bool(eig.size and eig.min() > 0), "sag_estimate_m": None}
    if out["prestress_stable"]:
        dq = M @ np.linalg.solve(K, work)
        moved = kin.node_positions(q + dq) - kin.node_positions(q)
        out["sag_estimate_m"] = float(np.max(np.linalg.norm(moved, axis=1)))
    return out
