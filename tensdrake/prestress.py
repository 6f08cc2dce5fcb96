"""Design study: the smallest change that lets a structure follow a motion with every cable in tension.

The cables of a structure moving along q(t) must balance, at every instant, the generalised load of
gravity and of the motion itself (d'Alembert: inverse dynamics),

    J(q_k)^T t_k = Q_k,      t_min <= t_k <= t_max      (every cable of the design, every instant k).

Here Q_k is the load at instant k in the coordinates of :class:`~tensdrake.kinematics.Kinematics` (for a
static pose it is the generalised gravity force of :func:`tensdrake.statics.generalised_load`). It is
data: :class:`MotionLoads`, computed by ``tensdrake.diagrams.trajectory_loads`` on the Drake plant (cables are
massless, so the load does not depend on which cables are chosen).

*Why added cables alone cannot help* (a first-order argument, Farkas' lemma): if some motion dq shortens
every cable of the design, J dq <= 0 with the original cables strictly shortening, then t^T J dq < 0
for every tension-only t, so J^T t = Q needs Q^T dq < 0. :func:`collapse_motion` finds such a dq for a
set of cables; when it exists for *all* candidate cables and gravity works on it, no choice of added
cables holds the pose tension-only.

*Cable selection* (:func:`select_cables`): a mixed-integer linear program over binaries z_j (candidate
cable j added) and tensions at the sampled instants, big-M = ``t_max``, a cable's working load (a
physical bound: with a self-stress, tensions are otherwise unbounded),

    t_min z_j <= t_kj <= t_max z_j,

solved lexicographically (:mod:`tensdrake.milp`: HiGHS, or Drake's ``MixedIntegerBranchAndBound``):
first the fewest added cables, then, with that count fixed, the least added length (= added mass at
one specific mass).

*Pose* (:class:`StagePose`, :func:`search_pose`): the home pose of a two-platform manipulator in the
symmetric family of the chapter-8 structure (every strut on one platform at the same universal-joint
angles, the free platform on the axis, turned by ``yaw`` at ``height``). The search minimises the RMS
node displacement from the original home subject to a positive tension margin along the motion, with
every candidate cable available (the relaxation of the selection); the selection then runs at the pose
found.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np
from pydrake.solvers import MathematicalProgram
from scipy.optimize import linprog, minimize

from . import milp
from .allocation import allocate
from .kinematics import Kinematics, matrix_rpy
from .model import Cable, ModelError, Tensegrity
from .statics import inverse_statics, null_space

ADDED_GROUP = "added (prestress)"
# Assumed: solid steel wire of the chapter-8 cables' EA = 179 kN (E = 200 GPa: 0.895 mm^2, 7850 kg/m^3).
# The thesis gives no cable mass (its multibody model has massless cables); every added-mass figure is
# this times the added length, which is reported too.
CABLE_SPECIFIC_MASS = 7.0e-3   # kg/m
T_MAX = 1000.0                 # N: default working load of a cable (a 0.9 mm^2 steel wire yields near 1.3 kN)
# Tension equality residuals of the LPs are ~1e-9 N; a tension this far below t_min counts as below it.
TENSION_TOL = 1e-6


# --------------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------------

def check_tension_bounds(t_min: float, t_max: float | None = None) -> tuple[float, float | None]:
    """(t_min, t_max) as floats (t_max None: no upper bound), or one ModelError naming the bad value.

    Args:
        t_min: N (>= 0).
        t_max: N (> t_min), or None.

    Returns:
        ``(t_min, t_max)``.

    Raises:
        ModelError: a value that is not a finite number, t_min < 0 or t_max <= t_min.
    """
    for name, v in (("minimum tension", t_min), ("maximum tension", t_max)):
        if v is None and name == "maximum tension":
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
            raise ModelError(f"{name} must be a finite number of newtons (got {v!r})")
    if t_min < 0:
        raise ModelError(f"minimum tension {t_min} N: must be >= 0 (a tension-only cable never pushes)")
    if t_max is not None and not t_max > t_min:
        raise ModelError(f"maximum tension {t_max} N must exceed the minimum tension {t_min} N")
    return float(t_min), None if t_max is None else float(t_max)


# --------------------------------------------------------------------------------------------------
# Candidates and the design model
# --------------------------------------------------------------------------------------------------

def candidate_cables(model: Tensegrity) -> list[tuple[str, str]]:
    """Node pairs that may take an added cable: not a strut, not already a cable, and not two nodes of
    one platform (their distance never changes, so such a cable carries no load), in node order.

    Args:
        model: the structure.

    Returns:
        The node-name pairs.
    """
    used = {frozenset(s.nodes) for s in model.struts} | {frozenset(c.nodes) for c in model.cables}
    rigid = [set(p.attachments) for p in model.platforms]
    return [(a, b) for a, b in itertools.combinations(model.node_names, 2)
            if frozenset((a, b)) not in used and not any({a, b} <= r for r in rigid)]


def spool_template(model: Tensegrity) -> Cable:
    """The added cables' properties: those of the model's spool cables, or of its cables without a piezo
    stack where it has no spool cable (they must all agree).

    Args:
        model: the structure.

    Returns:
        The cable to copy.

    Raises:
        ModelError: no such cable, or cables that differ.
    """
    spools = [c for c in model.cables if c.actuation == "spool"]
    kind = "spool"
    if not spools:
        spools, kind = [c for c in model.cables if c.actuation != "piezo"], "passive"
    if not spools:
        raise ModelError(f"{model.name}: no spool or passive cable to copy the added cables' properties from")
    keys = {(c.specific_stiffness, c.specific_damping, c.specific_mass) for c in spools}
    if len(keys) > 1:
        raise ModelError(f"{model.name}: the {kind} cables differ in stiffness, damping or mass; "
                         f"give the added cables' properties explicitly")
    return spools[0]


def with_added_cables(model: Tensegrity, pairs: Sequence[tuple[str, str]], name: str | None = None,
                      template: Cable | None = None) -> Tensegrity:
    """The model with spool cables ``A1, A2, ...`` between ``pairs`` (appended: the original cable
    numbers stay), each a copy of ``template`` (default :func:`spool_template`) without rest length.

    Args:
        model: the structure.
        pairs: node-name pairs.
        name: the new model's name (None: the model's).
        template: the cable to copy, or None.

    Returns:
        The model (every cable without rest length or prestress).

    Raises:
        ModelError: an unknown node.
    """
    tpl = spool_template(model) if template is None else template
    known = set(model.node_names)
    for a, b in pairs:
        if a not in known or b not in known:
            raise ModelError(f"{model.name}: an added cable names unknown node {a if a not in known else b!r}")
    added = tuple(replace(tpl, name=f"A{i + 1}", nodes=(a, b), rest_length=None, prestress=None,
                          actuation="spool", piezo=None, group=ADDED_GROUP)
                  for i, (a, b) in enumerate(pairs))
    cables = tuple(replace(c, rest_length=None, prestress=None) for c in model.cables) + added
    return replace(model, name=name or model.name, cables=cables)


def original_cables(model: Tensegrity) -> Tensegrity:
    """The model without the cables added by this study (the cables the reference trajectory drives).

    Args:
        model: the structure.

    Returns:
        The model.
    """
    return replace(model, cables=tuple(c for c in model.cables if c.group != ADDED_GROUP))


def model_at_pose(model: Tensegrity, q, name: str | None = None) -> Tensegrity:
    """The same bodies, joints and cables at coordinates q: nodes and platforms moved rigidly, so that the
    new model's configuration is q (its joint frames stay in their parents, as the joints demand).
    Rest lengths and prestress belong to the old pose and are dropped.

    Args:
        model: the structure.
        q: the coordinates, model order.
        name: the new model's name (None: the model's).

    Returns:
        The moved model.

    Raises:
        ModelError: q of the wrong size or not finite.
    """
    kin = Kinematics(model)
    q = np.asarray(q, dtype=float)
    if q.shape != (kin.nq,) or not np.all(np.isfinite(q)):
        raise ModelError(f"{model.name}: a pose needs {kin.nq} finite coordinates, got shape {q.shape}")
    R, p = kin.body_poses(q)
    index = {b: i for i, b in enumerate(kin.body_names)}
    platforms = tuple(replace(pl, position=tuple(float(v) for v in p[index[pl.name]]),
                              rpy=tuple(float(v) for v in matrix_rpy(R[index[pl.name]])))
                      for pl in model.platforms)
    moved = replace(model.with_positions(kin.node_positions(q)), platforms=platforms, name=name or model.name)
    moved = replace(moved, cables=tuple(replace(c, rest_length=None, prestress=None) for c in moved.cables))
    return moved


@dataclass(frozen=True)
class StagePose:
    """A symmetric home pose of a manipulator with one welded and one free platform: every strut on the
    welded platform at universal-joint angles ``lower`` (x, y), every strut on the free one at ``upper``,
    the free platform on the z axis, level, turned by ``yaw`` (rad) with its frame at ``height`` (m).

    Args:
        lower: the universal-joint angles (x, y) on the welded platform, rad.
        upper: those on the free platform, rad.
        yaw: rad.
        height: m.
    """
    lower: tuple[float, float]
    upper: tuple[float, float]
    yaw: float
    height: float

    @classmethod
    def from_vector(cls, x) -> "StagePose":
        """A pose from its :meth:`vector`.

        Args:
            x: [lower x, lower y, upper x, upper y, yaw, height].

        Returns:
            The pose.
        """
        x = [float(v) for v in x]
        return cls((x[0], x[1]), (x[2], x[3]), x[4], x[5])

    def vector(self) -> np.ndarray:
        """The pose as [lower x, lower y, upper x, upper y, yaw, height] (rad, m).

        Returns:
            The vector.
        """
        return np.array([*self.lower, *self.upper, self.yaw, self.height])

    def q(self, model: Tensegrity | Kinematics) -> np.ndarray:
        """The coordinates of this pose.

        Args:
            model: the manipulator (one welded and one free platform), or its Kinematics.

        Returns:
            q, model order.

        Raises:
            ModelError: not one welded and one free platform.
        """
        kin = model if isinstance(model, Kinematics) else Kinematics(model)
        m = kin.model
        free = [j for j in m.joints if j.kind == "free"]
        fixed = [j for j in m.joints if j.kind == "weld"]
        if len(free) != 1 or len(fixed) != 1:
            raise ModelError(f"{m.name}: a stage pose needs one welded and one free platform")
        q = kin.q0.copy()
        frames = kin.joint_frames
        q[frames[free[0].name].q_slice] = (0.0, 0.0, self.yaw, 0.0, 0.0, self.height)
        for j in m.joints:
            if j.kind == "universal":
                if j.parent == fixed[0].child:
                    q[frames[j.name].q_slice] = self.lower
                elif j.parent == free[0].child:
                    q[frames[j.name].q_slice] = self.upper
        return q

    def as_dict(self) -> dict:
        """The pose in degrees and metres, as plain JSON values.

        Returns:
            ``lower_deg``, ``upper_deg``, ``yaw_deg``, ``height_m``.
        """
        return {"lower_deg": [math.degrees(a) for a in self.lower], "upper_deg": [math.degrees(a) for a in self.upper],
                "yaw_deg": math.degrees(self.yaw), "height_m": self.height}


def node_displacement(model: Tensegrity, q) -> float:
    """RMS distance (m) between the nodes at q and at the model configuration: the size of a pose change.

    Args:
        model: the structure.
        q: the coordinates, model order.

    Returns:
        The distance, m.
    """
    kin = Kinematics(model)
    d = kin.node_positions(np.asarray(q, float)) - kin.node_positions(kin.q0)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


# --------------------------------------------------------------------------------------------------
# Loads along a motion (data)
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MotionLoads:
    """Generalised loads the cables must balance along a motion: J(q[k])^T t = load[k].

    ``q`` and ``load`` are in :class:`Kinematics` coordinates of the structure they were computed for
    (same joint tree: the coordinates do not depend on which cables it has).

    Args:
        times: (K,), s.
        q: (K, nq), the coordinates.
        load: (K, nq), N or N m.
        source: how the loads were computed.

    Raises:
        ModelError: shapes that do not fit, or a value not finite.
    """
    times: np.ndarray      # (K,) s
    q: np.ndarray          # (K, nq)
    load: np.ndarray       # (K, nq) N or N m
    source: str = ""

    def __post_init__(self):
        t, q, f = (np.asarray(a, dtype=float) for a in (self.times, self.q, self.load))
        if t.ndim != 1 or q.ndim != 2 or q.shape != f.shape or q.shape[0] != t.shape[0] or t.size == 0:
            raise ModelError(f"motion loads: need times (K,), q and load (K, nq) with K >= 1; got shapes "
                             f"{t.shape}, {q.shape}, {f.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q)) and np.all(np.isfinite(f))):
            raise ModelError("motion loads: times, q and load must be finite")
        for name, a in (("times", t), ("q", q), ("load", f)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def subset(self, index) -> "MotionLoads":
        """Some of the instants.

        Args:
            index: a numpy index into the instants.

        Returns:
            The loads at those instants.
        """
        return MotionLoads(self.times[index], self.q[index], self.load[index], self.source)


def jacobians(kin: Kinematics, loads: MotionLoads) -> np.ndarray:
    """Cable Jacobians (K, n_cables, nq) at the instants of ``loads``.

    Args:
        kin: the structure's kinematics.
        loads: the loads along the motion.

    Returns:
        The Jacobians.

    Raises:
        ModelError: loads in other coordinates.
    """
    if loads.q.shape[1] != kin.nq:
        raise ModelError(f"{kin.model.name}: the loads have {loads.q.shape[1]} coordinates, the structure {kin.nq}")
    return np.array([kin.cable_jacobian(q) for q in loads.q])


# --------------------------------------------------------------------------------------------------
# Why cables alone cannot help: a motion that shortens every cable
# --------------------------------------------------------------------------------------------------

def collapse_motion(model: Tensegrity | Kinematics, q=None, required: Sequence[int] | None = None) -> np.ndarray | None:
    """A coordinate rate dq (unit norm) with J dq <= 0 for every cable and J_i dq <= -scale for the
    ``required`` cables (0-based; default all), or None if none exists.

    If it exists, no self-stress has every required cable in tension, and a load holds the pose
    tension-only only if it does negative work on dq (Farkas' lemma, see the module).

    Args:
        model: the structure, or its Kinematics.
        q: the pose, model order (None: the model configuration).
        required: 0-based cables that must strictly shorten (None: all).

    Returns:
        dq, or None.
    """

    kin = model if isinstance(model, Kinematics) else Kinematics(model)
    q = kin.q0 if q is None else np.asarray(q, float)
    J = kin.cable_jacobian(q)
    nc = J.shape[0]
    req = np.zeros(nc, bool)
    req[list(range(nc)) if required is None else list(required)] = True
    b = np.where(req, -1.0, 0.0) * float(np.max(np.linalg.norm(J, axis=1)))
    res = linprog(np.zeros(kin.nq), A_ub=J, b_ub=b, bounds=[(None, None)] * kin.nq, method="highs")
    if res.status != 0:
        return None
    return res.x / np.linalg.norm(res.x)


def prestress_margin(model: Tensegrity | Kinematics, q=None, required: Sequence[int] | None = None) -> float:
    """The largest smallest tension of the ``required`` cables (0-based, default all) over self-stress
    states with every cable >= 0 and <= 1 (an LP): > 0 means those cables can all be prestressed.

    Args:
        model: the structure, or its Kinematics.
        q: the pose, model order (None: the model configuration).
        required: 0-based cables (None: all).

    Returns:
        The margin (0..1; 0 when the LP fails).
    """

    kin = model if isinstance(model, Kinematics) else Kinematics(model)
    q = kin.q0 if q is None else np.asarray(q, float)
    J = kin.cable_jacobian(q)
    nc, nq = J.shape
    req = np.zeros(nc, bool)
    req[list(range(nc)) if required is None else list(required)] = True
    A_ub = np.hstack([-np.eye(nc)[req], np.ones((int(req.sum()), 1))])      # tau - t_i <= 0
    res = linprog(np.r_[np.zeros(nc), -1.0], A_ub=A_ub, b_ub=np.zeros(A_ub.shape[0]),
                  A_eq=np.hstack([J.T, np.zeros((nq, 1))]), b_eq=np.zeros(nq),
                  bounds=[(0.0, 1.0)] * nc + [(None, None)], method="highs")
    return float(res.x[-1]) if res.status == 0 else 0.0


# --------------------------------------------------------------------------------------------------
# Tension margin along a motion (the check, independent of the selection)
# --------------------------------------------------------------------------------------------------

@dataclass
class TensionMargin:
    """Per instant: the largest smallest tension any tension distribution with every cable <= t_max can
    have while balancing the load (an LP); -inf where no tension-only distribution exists at all.

    Args:
        times: (K,), s.
        best_min_tension: (K,) N, -inf where infeasible.
        tensions: (K, n_cables) N, the max-min distribution (nan where infeasible).
        t_max: N, the working load used.
    """
    times: np.ndarray
    best_min_tension: np.ndarray      # (K,) N, -inf where infeasible
    tensions: np.ndarray              # (K, n_cables) N, the max-min distribution (nan where infeasible)
    t_max: float

    @property
    def worst(self) -> tuple[float, float]:
        """(smallest best_min_tension along the motion, its time)."""
        k = int(np.argmin(self.best_min_tension))
        return float(self.best_min_tension[k]), float(self.times[k])


def tension_margin(model: Tensegrity | Kinematics, loads: MotionLoads, t_max: float = T_MAX,
                   floor: Sequence[int] | None = None, signed: bool = False) -> TensionMargin:
    """At each instant, max tau s.t. J^T t = load, tau <= t_i (cables in ``floor``, default all),
    0 <= t <= t_max. Solved instant by instant (HiGHS): the instants are independent.

    ``signed=True``: the continuation below zero for searches, where -inf gives no direction. Where no
    tension-only distribution exists, max tau with every cable in [tau, t_max] and -t_max <= tau < 0:
    how hard the worst cable must push. Where the plain margin is finite both are equal.

    Args:
        model: the structure, or its Kinematics.
        loads: the loads along the motion.
        t_max: N, every cable's working load.
        floor: 0-based cables the margin is over (None: all).
        signed: continue below zero where no tension-only distribution exists.

    Returns:
        The :class:`TensionMargin`.
    """

    kin = model if isinstance(model, Kinematics) else Kinematics(model)
    Js = jacobians(kin, loads)
    K, nc, nq = Js.shape
    fl = np.zeros(nc, bool)
    fl[list(range(nc)) if floor is None else list(floor)] = True

    def lp(k, rows, lo):
        A_ub = np.hstack([-np.eye(nc)[rows], np.ones((int(rows.sum()), 1))])
        return linprog(np.r_[np.zeros(nc), -1.0], A_ub=A_ub, b_ub=np.zeros(A_ub.shape[0]),
                       A_eq=np.hstack([Js[k].T, np.zeros((nq, 1))]), b_eq=loads.load[k],
                       bounds=[(lo, t_max)] * nc + [(None, None)], method="highs")

    best, T = np.full(K, -np.inf), np.full((K, nc), np.nan)
    for k in range(K):
        res = lp(k, fl, 0.0)
        if res.status != 0 and signed:
            res = lp(k, np.ones(nc, bool), -t_max)
        if res.status == 0:
            best[k], T[k] = res.x[-1], res.x[:nc]
    return TensionMargin(loads.times.copy(), best, T, float(t_max))


# --------------------------------------------------------------------------------------------------
# Cable selection: the MILP
# --------------------------------------------------------------------------------------------------

@dataclass
class Selection:
    """The cables the MILP added, with the tensions it found at the sampled instants.

    Args:
        added: the added cables' node pairs, in candidate order.
        added_indices: their indices into the candidate list.
        added_length: their total length at the model configuration, m.
        tensions: (K, n_cables + len(added)) N at the sampled instants.
        solve_s: the wall time of both MILP solves, s.
        feasible: a selection was found.
        message: the solver's words.
        candidates: the candidate pairs.
        solve_cpu_s: the process CPU time of both solves, s (wall time counts other processes' load too).
    """
    added: list[tuple[str, str]]          # node pairs, in candidate order
    added_indices: list[int]              # into the candidate list
    added_length: float                   # m, at the model configuration
    tensions: np.ndarray                  # (K, n_cables + len(added)) N at the sampled instants
    solve_s: float                        # wall time of both MILP solves
    feasible: bool
    message: str = ""
    candidates: list[tuple[str, str]] = field(default_factory=list)
    solve_cpu_s: float = math.nan         # process CPU time of both solves (wall time counts others' load)

    @property
    def added_mass(self) -> float:
        """The added cables' mass, kg (``CABLE_SPECIFIC_MASS`` x their length: an assumed steel wire)."""
        return self.added_length * CABLE_SPECIFIC_MASS


def _selection_program(Js: np.ndarray, loads: np.ndarray, n_orig: int, t_min: float, t_max: float):
    """MathematicalProgram with binaries z (one per candidate) and tensions t_k per instant."""

    K, nc, _ = Js.shape
    n = nc - n_orig
    prog = MathematicalProgram()
    z = prog.NewBinaryVariables(n, "z")
    ts = []
    on = np.hstack([np.eye(n), -t_min * np.eye(n)])      # t_kj - t_min z_j >= 0
    cap = np.hstack([np.eye(n), -t_max * np.eye(n)])     # t_kj - t_max z_j <= 0
    for k in range(K):
        t = prog.NewContinuousVariables(nc, f"t{k}")
        prog.AddLinearEqualityConstraint(Js[k].T, loads[k], t)
        prog.AddBoundingBoxConstraint(t_min, t_max, t[:n_orig])
        prog.AddBoundingBoxConstraint(0.0, t_max, t[n_orig:])
        if n:
            prog.AddLinearConstraint(on, np.zeros(n), np.full(n, np.inf), np.r_[t[n_orig:], z])
            prog.AddLinearConstraint(cap, np.full(n, -np.inf), np.zeros(n), np.r_[t[n_orig:], z])
        ts.append(t)
    return prog, z, ts


def select_cables(model: Tensegrity, loads: MotionLoads, t_min: float = 10.0, t_max: float = T_MAX,
                  candidates: Sequence[tuple[str, str]] | None = None, solver: str = "highs",
                  time_limit: float | None = None) -> Selection:
    """The fewest candidate cables, then the least added length, with which every cable (original and
    added) carries t_min..t_max at every instant of ``loads`` (see the module for the MILP).

    ``solver``: ``"highs"`` or Drake's ``"bnb"`` (see :mod:`tensdrake.milp`); both solve the same
    MathematicalProgram. Both are exact on the count (an integer); the length stage is optimal within
    the solver's gap (HiGHS 1e-4 relative, Drake's branch and bound 1e-2).

    Args:
        model: the structure.
        loads: the loads along the motion.
        t_min: N, every cable's least tension.
        t_max: N, every cable's working load.
        candidates: node pairs that may take a cable (None: :func:`candidate_cables`).
        solver: ``highs`` or ``bnb``.
        time_limit: s per MILP solve (HiGHS), or None.

    Returns:
        The :class:`Selection` (``feasible`` False when no selection holds the motion).

    Raises:
        ModelError: bad tension bounds.
    """

    t_min, t_max = check_tension_bounds(t_min, t_max)
    cands = candidate_cables(model) if candidates is None else [tuple(c) for c in candidates]
    n_orig = len(model.cables)
    kin = Kinematics(with_added_cables(model, cands))
    Js = jacobians(kin, loads)
    lengths = kin.cable_lengths(kin.q0)[n_orig:]
    start, cpu = time.perf_counter(), time.process_time()
    prog, z, ts = _selection_program(Js, loads.load, n_orig, t_min, t_max)
    count = prog.AddLinearCost(np.ones(len(cands)), 0.0, z) if len(cands) else None
    first = milp.solve(prog, solver, time_limit)
    if not first.ok:
        return Selection([], [], 0.0, np.zeros((len(loads.times), n_orig)), time.perf_counter() - start, False,
                         f"no set of the {len(cands)} candidate cables keeps every tension in "
                         f"[{t_min:g}, {t_max:g}] N at all {len(loads.times)} sampled instants ({first.message})",
                         cands, time.process_time() - cpu)
    best = first
    if len(cands):
        n_best = int(round(float(first.value(prog, z).sum())))
        # second stage: that many cables, the shortest in total
        prog.RemoveCost(count)
        prog.AddLinearEqualityConstraint(np.ones((1, len(cands))), [float(n_best)], z)
        prog.AddLinearCost(lengths, 0.0, z)
        second = milp.solve(prog, solver, time_limit)
        best = second if second.ok else first
    zs = best.value(prog, z) if len(cands) else np.zeros(0)
    chosen = [j for j in range(len(cands)) if zs[j] > 0.5]
    keep = list(range(n_orig)) + [n_orig + j for j in chosen]
    T = np.array([best.value(prog, t) for t in ts])[:, keep]
    return Selection([cands[j] for j in chosen], chosen, float(lengths[chosen].sum()), T,
                     time.perf_counter() - start, True, best.message, cands, time.process_time() - cpu)


def brute_force_selection(model: Tensegrity, loads: MotionLoads, candidates: Sequence[tuple[str, str]],
                          t_min: float, t_max: float = T_MAX) -> list[tuple[tuple[str, str], ...]]:
    """Every smallest subset of ``candidates`` with which every tension can stay in [t_min, t_max] at
    every instant: all subsets of increasing size, one feasibility LP per instant (HiGHS). The reference
    for :func:`select_cables` on small instances.

    Args:
        model: the structure.
        loads: the loads along the motion.
        candidates: node pairs that may take a cable.
        t_min: N, every cable's least tension.
        t_max: N, every cable's working load.

    Returns:
        Every smallest subset (of node pairs); empty if none holds the motion.
    """

    n_orig = len(model.cables)
    Js = jacobians(Kinematics(with_added_cables(model, candidates)), loads)

    def feasible(subset) -> bool:
        cols = list(range(n_orig)) + [n_orig + j for j in subset]
        return all(linprog(np.zeros(len(cols)), A_eq=J[cols].T, b_eq=f, bounds=[(t_min, t_max)] * len(cols),
                           method="highs").status == 0 for J, f in zip(Js, loads.load))

    for size in range(len(candidates) + 1):
        found = [tuple(candidates[j] for j in s) for s in itertools.combinations(range(len(candidates)), size)
                 if feasible(s)]
        if found:
            return found
    return []


# --------------------------------------------------------------------------------------------------
# The design and its check
# --------------------------------------------------------------------------------------------------

def prestressed_model(model: Tensegrity, added: Sequence[tuple[str, str]], t_min: float = 10.0,
                      name: str | None = None, description: str | None = None) -> Tensegrity:
    """The model (at its home pose) with the added spool cables and every cable's ``prestress`` set to
    the least tensions that hold the home pose against gravity with every cable >= t_min (the
    tension-bounded allocation of inverse statics); the rest lengths follow from them (eq. 9.30).

    Args:
        model: the structure.
        added: the added cables' node pairs.
        t_min: N, every cable's least tension at home.
        name: the new model's name (None: the model's).
        description: its description (None: the model's).

    Returns:
        The prestressed model.

    Raises:
        ModelError: bad t_min, or a home pose those cables cannot hold with every tension >= t_min.
    """

    t_min, _ = check_tension_bounds(t_min)
    m = with_added_cables(model, added, name=name)
    r = inverse_statics(m, t_min=t_min)
    if not r.feasible:
        raise ModelError(f"{m.name}: the home pose cannot be held with every tension >= {t_min} N: {r.message}")
    cables = tuple(replace(c, prestress=float(t), rest_length=None) for c, t in zip(m.cables, r.tensions))
    return replace(m, cables=cables, description=description or m.description)


@dataclass
class TrajectoryCheck:
    """Tensions a tension-bounded controller would command along a motion (the allocation with
    t_min <= t <= t_max at each instant), and the highest floor reachable at each instant.

    Args:
        times: (K,), s.
        tensions: (K, n_cables) N.
        feasible: (K,) bool, the bounds met at each instant.
        best_floor: (K,) N, the tension margin LP.
        self_stress_states: at the first instant.
        t_min: N.
        t_max: N.
    """
    times: np.ndarray
    tensions: np.ndarray          # (K, n_cables) N
    feasible: np.ndarray          # (K,) bool
    best_floor: np.ndarray        # (K,) N: the tension margin LP
    self_stress_states: int       # at the first instant
    t_min: float
    t_max: float

    @property
    def all_feasible(self) -> bool:
        """The bounds are met at every instant."""
        return bool(np.all(self.feasible))

    def _argmin(self) -> tuple[int, int]:
        k, i = np.unravel_index(int(np.argmin(self.tensions)), self.tensions.shape)
        return int(k), int(i)

    @property
    def min_tension(self) -> float:
        """The smallest tension along the motion, N."""
        return float(np.min(self.tensions))

    @property
    def min_tension_time(self) -> float:
        """When it occurs, s."""
        return float(self.times[self._argmin()[0]])

    @property
    def min_tension_cable(self) -> int:
        """The cable that carries it, 1-based."""
        return self._argmin()[1] + 1

    @property
    def max_tension(self) -> float:
        """The largest tension along the motion, N."""
        return float(np.max(self.tensions))

    @property
    def best_floor_min(self) -> float:
        """The lowest best floor along the motion, N."""
        return float(np.min(self.best_floor))

    @property
    def best_floor_time(self) -> float:
        """When it occurs, s."""
        return float(self.times[int(np.argmin(self.best_floor))])


def check_along(model: Tensegrity, loads: MotionLoads, t_min: float = 10.0, t_max: float = T_MAX) -> TrajectoryCheck:
    """The tension-bounded allocation (:func:`tensdrake.allocation.allocate`) at every instant of
    ``loads`` for this model's cables, and the tension margin there.

    Args:
        model: the structure.
        loads: the loads along the motion.
        t_min: N, every cable's least tension.
        t_max: N, every cable's working load.

    Returns:
        The :class:`TrajectoryCheck`.

    Raises:
        ModelError: bad tension bounds.
    """

    t_min, t_max = check_tension_bounds(t_min, t_max)
    kin = Kinematics(model)
    Js = jacobians(kin, loads)
    allocs = [allocate(J.T, f, t_min=t_min, t_max=t_max) for J, f in zip(Js, loads.load)]
    margin = tension_margin(kin, loads, t_max)
    return TrajectoryCheck(loads.times.copy(), np.array([a.tensions for a in allocs]),
                           np.array([a.feasible for a in allocs]), margin.best_min_tension,
                           allocs[0].self_stress_states, t_min, t_max)


# --------------------------------------------------------------------------------------------------
# The home pose
# --------------------------------------------------------------------------------------------------

LoadsFor = Callable[[Tensegrity], MotionLoads]
"""A model at some home pose -> the loads along its motion from there (``tensdrake.diagrams.trajectory_loads``);
raises ModelError if the motion cannot be reached from that home."""


def pose_margin(model: Tensegrity, pose: StagePose, loads_for: LoadsFor,
                added: Sequence[tuple[str, str]] | None = None, t_max: float = T_MAX) -> float:
    """The worst tension margin (N, :func:`tension_margin`) along the motion from ``pose`` with these
    added cables; ``added=None``: every candidate available (the relaxation: the floor applies to the
    original cables only). -inf if the motion is unreachable from there.

    Args:
        model: the manipulator.
        pose: the home pose tried.
        loads_for: a model -> the loads along its motion.
        added: the added cables' node pairs, or None (every candidate).
        t_max: N, every cable's working load.

    Returns:
        The margin, N.
    """
    moved = model_at_pose(model, pose.q(model))
    try:
        loads = loads_for(moved)
    except ModelError:
        return -math.inf
    if added is None:
        big, floor = with_added_cables(moved, candidate_cables(moved)), range(len(model.cables))
    else:
        big, floor = with_added_cables(moved, added), None
    return tension_margin(big, loads, t_max, floor).worst[0]


@dataclass
class PoseSearch:
    """The result of :func:`refine_pose`.

    Args:
        pose: the pose found.
        displacement: its RMS node displacement from the original home, m.
        margin: its worst tension margin along the motion, N.
        evaluations: the poses evaluated.
        history: (pose, displacement, margin) of every evaluation.
    """
    pose: StagePose
    displacement: float        # m, RMS node displacement from the original home
    margin: float              # N, worst tension margin along the motion there
    evaluations: int
    history: list = field(default_factory=list)   # (pose, displacement, margin) of every evaluation


def refine_pose(model: Tensegrity, start: StagePose, loads_for: LoadsFor, target: float,
                added: Sequence[tuple[str, str]] | None = None, t_max: float = T_MAX, max_evals: int = 300,
                progress: Callable[[int, float, float], None] | None = None) -> PoseSearch:
    """The stage pose nearest the original home (RMS node displacement) whose tension margin along the
    motion is >= ``target`` with these added cables (or with every candidate: ``added=None``).

    Nelder-Mead from ``start`` on the exact penalty  d(p) + w max(0, target - margin(p)), w = 0.05 m/N
    (a shortfall of 1 N weighs as much as 5 cm of displacement); the result is the nearest evaluated pose
    that meets the target (``start`` if none does better). The margin is an LP value: continuous,
    piecewise smooth, so a derivative-free method.

    Args:
        model: the manipulator.
        start: the first pose.
        loads_for: a model -> the loads along its motion.
        target: N, the margin to reach (>= 0).
        added: the added cables' node pairs, or None (every candidate).
        t_max: N, every cable's working load.
        max_evals: the most evaluations.
        progress: called with (evaluations, displacement, margin) after each, or None.

    Returns:
        The :class:`PoseSearch`.

    Raises:
        ModelError: a bad target.
    """

    if not (math.isfinite(target) and target >= 0):
        raise ModelError(f"margin target {target} N: must be finite and >= 0")
    history: list[tuple[StagePose, float, float]] = []
    best: list = [None]

    def evaluate(x) -> float:
        pose = StagePose.from_vector(x)
        d = node_displacement(model, pose.q(model))
        mg = pose_margin(model, pose, loads_for, added, t_max)
        history.append((pose, d, mg))
        if mg >= target and (best[0] is None or d < best[0][1]):
            best[0] = (pose, d, mg)
        if progress is not None:
            progress(len(history), d, mg)
        return d + 0.05 * (max(0.0, target - mg) if math.isfinite(mg) else 1e3)

    minimize(evaluate, start.vector(), method="Nelder-Mead",
             options={"maxfev": int(max_evals), "xatol": 1e-4, "fatol": 1e-5})
    if best[0] is None:
        _, d0, m0 = history[0]
        return PoseSearch(start, d0, m0, len(history), history)
    pose, d, mg = best[0]
    return PoseSearch(pose, d, mg, len(history), history)


# --------------------------------------------------------------------------------------------------
# Conditioning of the command along the motion
# --------------------------------------------------------------------------------------------------

def jacobian_conditioning(kin: Kinematics, qs, times) -> tuple[float, float]:
    """(smallest sigma_min / sigma_max of the cable Jacobian over the poses ``qs``, the time of it), on the
    coordinate rates that move a node: a ball-jointed strut's spin about its own axis changes no length,
    and no motion asks the cables for it.

    Args:
        kin: the structure's kinematics.
        qs: the poses, model order.
        times: their times, s.

    Returns:
        ``(ratio, time)``.
    """
    def ratio(q):
        J = kin.cable_jacobian(q)
        still = null_space(kin.node_jacobian(q))
        if still.shape[1]:
            J = J @ null_space(still.T)
        sv = np.linalg.svd(J, compute_uv=False)
        return sv[-1] / sv[0]

    ratios = np.array([ratio(q) for q in qs])
    k = int(np.argmin(ratios))
    return float(ratios[k]), float(np.asarray(times)[k])


def length_map_conditioning(motion, times) -> tuple[float, float]:
    """(smallest sigma_min / sigma_max of the commanded cables' length Jacobian dl/dq at ``times`` of a
    :class:`~tensdrake.trajectory.ReferenceMotion`, the time where it occurs).

    Only for a cable-length command: a joint-space motion (:class:`~tensdrake.trajectory.JointMotion`)
    never inverts that map (check :func:`jacobian_conditioning` of all cables instead).

    The motion is a cable-length command: q_dot = J^-1 l_dot, so where J nears singular (a fold of the
    length map) a smooth command asks for a fast swing of the structure and huge accelerations, and the
    loads of a few milliseconds there are out of reach of any tension-only set of cables. Sampled instants
    spaced wider than that swing miss it; this is the check that does not (sample it densely).

    Args:
        motion: the cable-length command's motion.
        times: s.

    Returns:
        ``(ratio, time)``.
    """
    times = np.asarray(times, dtype=float)
    return jacobian_conditioning(motion.fk.kin, motion.sample(times).q, times)
