"""The chapter-8 reference motion as a Drake source system, for the computed-torque controller.

``ReferenceTrajectorySource_[T]`` (T = float, AutoDiffXd, Expression; no inputs, no state) has four
vector output ports, all in model coordinate order (:attr:`tensdrake.kinematics.Kinematics.q_names`):

``q_desired``              (nq)       coordinates
``v_desired``              (nq)       their rates q_dot (``velocity_convention="qdot"``), or Drake's
                                      velocities (``"drake"``: a free joint's rotational entries become
                                      the world angular velocity, as in RpyFloatingJoint)
``a_desired``              (nq)       the time derivative of ``v_desired``
``cable_lengths_desired``  (n_cables) exact (no interpolation): the closed-form command of a
                                      ReferenceMotion, every cable at the exact q of a JointMotion

The exact kinematics (:class:`tensdrake.trajectory.ReferenceMotion` or ``JointMotion``, a Newton solve
per time) is too slow for a simulation step, so the moving part [t0, t_end] is precomputed on a grid of step ``dt`` and
interpolated: q by cubic Hermite with slopes q_dot, v by cubic Hermite with slopes a, a by a not-a-knot
cubic spline. All three are O(dt^4). The grid starts at ``dt`` and halves each segment whose midpoint
misses the exact motion by more than ``tolerances``; :func:`interpolation_error` measures the result.
Before t0 the outputs hold the home pose (v = a = 0), after t_end its end pose. A trajectory without an
end (``t_end = None``, one frequency) is precomputed for one period and repeated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem
from pydrake.trajectories import PiecewisePolynomial

from tensdrake.trajectory import JointMotion, MotionSamples, ReferenceMotion, TrajectoryError

VELOCITY_CONVENTIONS = ("qdot", "drake")
DEFAULT_TOLERANCES = (1e-9, 1e-7, 1e-4)     # q (rad, m), v (per s), a (per s^2) at segment midpoints


@dataclass(frozen=True)
class _Tables:
    """What the ports read; built once and shared by every scalar type's copy of the system."""
    motion: ReferenceMotion | JointMotion
    t0: float
    t1: float
    periodic: bool
    q_pp: PiecewisePolynomial
    v_pp: PiecewisePolynomial
    a_pp: PiecewisePolynomial
    q_before: np.ndarray
    q_after: np.ndarray
    velocity_convention: str
    segments: int
    midpoint_error: tuple[float, float, float]   # max |interpolated - exact| of q, v, a at segment midpoints
    grid: dict = field(default_factory=dict, hash=False, compare=False)   # the arrays the tables are built from (build_tables(grid=...))

    def window(self, t: float) -> tuple[str, float]:
        """("before" | "moving" | "after", the time to read the tables at)."""
        if t <= self.t0:
            return "before", t
        if self.periodic:
            return "moving", self.t0 + math.fmod(t - self.t0, self.t1 - self.t0)
        return ("after", t) if t >= self.t1 else ("moving", t)

    def q(self, where: str, t: float) -> np.ndarray:
        return self.q_before if where == "before" else self.q_after if where == "after" else self.q_pp.value(t)[:, 0]

    def v(self, where: str, t: float) -> np.ndarray:
        return np.zeros(self.q_before.size) if where != "moving" else self.v_pp.value(t)[:, 0]

    def a(self, where: str, t: float) -> np.ndarray:
        return np.zeros(self.q_before.size) if where != "moving" else self.a_pp.value(t)[:, 0]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, a) at time t: what the source's ports give, without a context (a controller's look-ahead)."""
        where, t = self.window(float(t))
        return self.q(where, t), self.v(where, t), self.a(where, t)


def _rotation_rows(motion: ReferenceMotion | JointMotion) -> slice | None:
    """Coordinates of the free joint of the motion's platform that Drake replaces by angular velocity
    (its roll, pitch, yaw, located by the kinematics' own coordinate names)."""
    for j in motion.model.joints:
        if j.kind == "free" and j.child == motion.platform:
            start = motion.q_names.index(f"{j.name}.roll")
            return slice(start, start + 3)
    return None


def _velocities(motion: ReferenceMotion | JointMotion, s: MotionSamples, convention: str) -> tuple[np.ndarray, np.ndarray]:
    v, a = np.array(s.v, copy=True), np.array(s.a, copy=True)
    rows = _rotation_rows(motion) if convention == "drake" else None
    if rows is not None:
        v[..., rows] = s.angular_velocity
        a[..., rows] = s.angular_acceleration
    return v, a


def build_tables(motion: ReferenceMotion | JointMotion | None = None, dt: float = 0.01, tolerances=DEFAULT_TOLERANCES,
                 velocity_convention: str = "qdot", max_rounds: int = 8, grid: dict | None = None) -> _Tables:
    """Precompute the moving window on a grid that starts at step ``dt`` and halves every segment whose
    midpoint misses the exact motion by more than ``tolerances`` = (q, v, a) in coordinate units (at most
    ``max_rounds`` times; the midpoint errors reached are kept in ``midpoint_error``).

    The grid refines itself where the motion is quick to change: with the reference amplitudes the
    peak of the cycle sits near a fold of the length map (see :mod:`tensdrake.trajectory`).
    ``grid``: the ``grid`` of tables built before for the same motion and settings (e.g. read from a
    disk cache): the same tables without the solves.

    Args:
        motion: the motion (None: the thesis's :class:`~tensdrake.trajectory.ReferenceMotion`).
        dt: s, the first grid step (at most a quarter of the motion).
        tolerances: (q, v, a) midpoint tolerances, in coordinate units.
        velocity_convention: ``qdot`` (coordinate rates) or ``drake`` (Drake's velocities: the free
            platform's angular velocity).
        max_rounds: the most halvings.
        grid: the grid of tables built before, or None.

    Returns:
        The tables (``at(t)`` gives (q, v, a); ``grid`` the data to rebuild them).

    Raises:
        TrajectoryError: a bad convention, step or tolerances, or a periodic motion of several frequencies.
    """
    motion = ReferenceMotion() if motion is None else motion
    if velocity_convention not in VELOCITY_CONVENTIONS:
        raise TrajectoryError(f"velocity_convention {velocity_convention!r}: use one of {VELOCITY_CONVENTIONS}")
    tr = motion.trajectory
    t0 = tr.t0
    if tr.t_end is not None:
        t1, periodic = tr.t_end, False
    elif tr.uniform:
        t1, periodic = t0 + tr.period, True
    else:
        raise TrajectoryError("a trajectory without t_end needs one frequency for all cables (it is repeated)")
    if not (math.isfinite(dt) and 0 < dt <= (t1 - t0) / 4):
        raise TrajectoryError(f"dt = {dt}: must be > 0 and at most a quarter of the motion ({t1 - t0:g} s)")
    tol = np.asarray(tolerances, dtype=float)
    if tol.shape != (3,) or not np.all(tol > 0):
        raise TrajectoryError(f"tolerances {tolerances!r}: expected three positive numbers (q, v, a)")
    if grid is not None:
        return _from_grid(motion, t0, t1, periodic, velocity_convention, grid)
    eps = 1e-9 * (t1 - t0)      # one-sided values at the ends: the acceleration jumps at t0 and t_end
    exact: dict[float, tuple[np.ndarray, ...]] = {}      # time -> (q, v, a, q_dot), exact

    def at(times):
        new = [t for t in times if t not in exact]
        if new:
            shifted = np.clip(new, t0 + eps, t1 - eps)
            s = motion.sample(shifted)
            v, a = _velocities(motion, s, velocity_convention)
            for i, t in enumerate(new):
                d = t - shifted[i]          # undo the end shift to first order
                exact[t] = (s.q[i] + d * s.v[i], v[i] + d * a[i], a[i], s.v[i] + d * s.a[i])
        return [exact[t] for t in times]

    breaks = list(np.linspace(t0, t1, max(4, math.ceil((t1 - t0) / dt - 1e-9)) + 1))
    for round_ in range(max_rounds + 1):
        q, v, a, q_dot = (np.array(x) for x in zip(*at(breaks)))
        pps = (PiecewisePolynomial.CubicHermite(breaks, q.T, q_dot.T),   # q_dot: also for Drake's v
               PiecewisePolynomial.CubicHermite(breaks, v.T, a.T),
               PiecewisePolynomial.CubicWithContinuousSecondDerivatives(breaks, a.T, False))
        mids = [0.5 * (x + y) for x, y in zip(breaks[:-1], breaks[1:])]
        errors = np.array([[np.max(np.abs(pp.value(m)[:, 0] - e)) for pp, e in zip(pps, ex[:3])]
                           for m, ex in zip(mids, at(mids))])
        bad = [m for m, e in zip(mids, errors) if np.any(e > tol)]
        if not bad or round_ == max_rounds:
            break
        breaks = sorted(breaks + bad)
    grid = {"breaks": np.asarray(breaks, float), "q": q, "v": v, "a": a, "q_dot": q_dot,
            "q_before": motion.pose(t0)[0], "q_after": motion.pose(t1)[0], "midpoint_error": errors.max(axis=0)}
    return _from_grid(motion, t0, t1, periodic, velocity_convention, grid, pps)


def _from_grid(motion, t0, t1, periodic, velocity_convention, grid, pps=None) -> _Tables:
    breaks = [float(b) for b in grid["breaks"]]
    if pps is None:
        q, v, a, q_dot = (np.asarray(grid[k], float) for k in ("q", "v", "a", "q_dot"))
        pps = (PiecewisePolynomial.CubicHermite(breaks, q.T, q_dot.T),
               PiecewisePolynomial.CubicHermite(breaks, v.T, a.T),
               PiecewisePolynomial.CubicWithContinuousSecondDerivatives(breaks, a.T, False))
    return _Tables(motion, t0, t1, periodic, *pps, np.asarray(grid["q_before"], float),
                   np.asarray(grid["q_after"], float), velocity_convention, len(breaks) - 1,
                   tuple(float(e) for e in grid["midpoint_error"]), dict(grid))


@TemplateSystem.define("ReferenceTrajectorySource_")
def ReferenceTrajectorySource_(T):

    class Impl(LeafSystem_[T]):
        """Desired q, v, a and cable lengths of the reference motion at the context's time (outputs
        ``q_desired``, ``v_desired``, ``a_desired``, ``cable_lengths_desired``).

        Args:
            motion: the motion (see :func:`build_tables`), when no ``tables`` are given.
            dt: s, the first grid step.
            tolerances: (q, v, a) midpoint tolerances.
            velocity_convention: ``qdot`` or ``drake``.
            tables: tables built before (:func:`build_tables`), or None.
            converter: Drake's scalar converter (None: the default).
        """

        def _construct(self, motion: ReferenceMotion | JointMotion | None = None, dt: float = 0.01,
                       tolerances=DEFAULT_TOLERANCES, velocity_convention: str = "qdot",
                       tables: _Tables | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.tables = tables if tables is not None else build_tables(motion, dt, tolerances,
                                                                         velocity_convention)
            m = self.tables.motion
            nq, nc = m.fk.kin.nq, m.fk.n_cables
            self.DeclareVectorOutputPort("q_desired", nq, self._calc_q)
            self.DeclareVectorOutputPort("v_desired", nq, self._calc_v)
            self.DeclareVectorOutputPort("a_desired", nq, self._calc_a)
            self.DeclareVectorOutputPort("cable_lengths_desired", nc, self._calc_lengths)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, tables=other.tables, converter=converter)

        # -- time -> phase of the precomputed window ------------------------------------------
        def _time(self, context) -> float:
            t = context.get_time()
            return float(t.value()) if hasattr(t, "value") else float(t)

        def _calc_q(self, context, output):
            output.SetFromVector(self.tables.q(*self.tables.window(self._time(context))))

        def _calc_v(self, context, output):
            output.SetFromVector(self.tables.v(*self.tables.window(self._time(context))))

        def _calc_a(self, context, output):
            output.SetFromVector(self.tables.a(*self.tables.window(self._time(context))))

        def _calc_lengths(self, context, output):
            output.SetFromVector(self.tables.motion.cable_lengths(self._time(context)))

    return Impl


ReferenceTrajectorySource = ReferenceTrajectorySource_[None]


def interpolation_error(source, times) -> dict[str, float]:
    """Max |interpolated - exact| of q, v, a over ``times`` (exact: a fresh Newton solve per time).

    Args:
        source: a ReferenceTrajectorySource.
        times: s.

    Returns:
        ``q``, ``v``, ``a`` and ``cable_lengths``: the largest absolute errors.
    """
    tb = source.tables
    exact = tb.motion.sample(times)
    v_ex, a_ex = _velocities(tb.motion, exact, tb.velocity_convention)
    ctx = source.CreateDefaultContext()
    err = {"q": 0.0, "v": 0.0, "a": 0.0, "cable_lengths": 0.0}
    ports = {"q": "q_desired", "v": "v_desired", "a": "a_desired", "cable_lengths": "cable_lengths_desired"}
    truth = {"q": exact.q, "v": v_ex, "a": a_ex, "cable_lengths": exact.lengths}
    for i, t in enumerate(np.asarray(times, float)):
        ctx.SetTime(float(t))
        for key, port in ports.items():
            y = source.GetOutputPort(port).Eval(ctx)
            err[key] = max(err[key], float(np.max(np.abs(y - truth[key][i]))))
    return err
