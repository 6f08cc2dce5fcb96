"""Loss of equilibrium, detected while simulating: a monitor system that stops the run with one cause.

:class:`EquilibriumMonitor` is a LeafSystem that reads the plant's state (and, for some checks, the top
platform's pose and the reference, the cable lengths and rest lengths, the loop's strokes). Every
check period a periodic publish event checks, in this order:

``non_finite``   the plant state has a NaN or an infinity;
``energy``       the structure's kinetic energy exceeds ``energy_growth`` times the largest kinetic
                 energy of the reference motion over the run (``energy_floor_J`` when that is smaller,
                 e.g. without a reference): energy the motion cannot explain, the signature of an
                 instability;
``pose``         the top platform is farther from the reference than ``max_pose_error_m`` (distance of
                 the frame origin) or ``max_pose_error_deg`` (angle of R_ref^T R);
``slack``        a tension-only cable (not snapped) is slack by more than ``max_slack_m``:
                 L0 + delta - L, with L0 the commanded rest length and delta the applied stroke.

A threshold of 0 switches its check off. On the first failed check the event returns
``EventStatus.ReachedTermination``: ``AdvanceTo`` returns at that time, and ``EquilibriumMonitor.trip``
holds the time, the cause, the measured value and a one-line diagnostic. Its wiring next to a station
is ``tensdrake.diagrams.experiments.monitor.add_monitor``. Cost: one Python call per check period,
nothing per step; ``benchmarks/bench_monitor.py`` measures it.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from tensdrake.errors import ScenarioError
from tensdrake.kinematics import rpy_matrix

CAUSES = ("non_finite", "energy", "pose", "slack")


@dataclass
class MonitorConfig:
    """The loss-of-equilibrium monitor: it stops a run whose structure left the reference (each check off
    at 0).

    Attributes:
        enabled: Whether the monitor runs at all.
        check_period: s between checks (0 = the log period).
        max_pose_error_m: m, the largest distance of the top platform's origin from the reference.
        max_pose_error_deg: deg, the largest rotation of the top platform from the reference.
        max_slack_m: m, the largest slack of a tension-only cable.
        energy_growth: The largest kinetic energy, as a multiple of the reference motion's peak.
        energy_floor_J: J, the energy bound used when the reference's is smaller.
    """
    enabled: bool = True
    check_period: float = 0.0          # s between checks; 0 = the log period
    max_pose_error_m: float = 0.05     # m, top platform origin from the reference; 0 = off
    max_pose_error_deg: float = 30.0   # deg, rotation from the reference; 0 = off
    max_slack_m: float = 2e-3          # m, tension-only cables only; 0 = off
    energy_growth: float = 10.0        # x the reference motion's peak kinetic energy; 0 = off
    energy_floor_J: float = 1.0        # J, the energy bound when the reference's is smaller

    def check(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ScenarioError(f"monitor enabled = {self.enabled!r}: must be true or false")
        for name in ("check_period", "max_pose_error_m", "max_pose_error_deg", "max_slack_m", "energy_growth",
                     "energy_floor_J"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ScenarioError(f"monitor {name} = {v!r}: must be finite and >= 0 (0 = off)")
        if self.energy_growth > 0 and self.energy_floor_J <= 0:
            raise ScenarioError("monitor energy_floor_J must be positive when the energy check is on")


@dataclass
class Trip:
    """Why and when a run was stopped."""
    time: float
    cause: str          # one of CAUSES
    value: float        # the measured quantity (J, m, deg, m; nan for non_finite)
    limit: float
    message: str        # one line: time, cause, figures

    def as_dict(self) -> dict:
        num = lambda x: None if not math.isfinite(x) else float(x)
        return {"time_s": float(self.time), "cause": self.cause, "value": num(self.value),
                "limit": num(self.limit), "diagnostic": self.message}


def _rotation_deg(rpy_a, rpy_b) -> float:
    c = (np.trace(rpy_matrix(rpy_b).T @ rpy_matrix(rpy_a)) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def _rpy_rows(r: float, p: float, y: float) -> tuple:
    """Rz(y) Ry(p) Rx(r) row by row, in scalar floats (no arrays: the check's fast path)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp, cp * sr, cp * cr)


def _rotation_deg_fast(rpy_a, rpy_b) -> float:
    """The angle of :func:`_rotation_deg` in scalar arithmetic, ~20x faster and equal to it within
    round-off (trace(B^T A) = sum of the entrywise products): what every check computes; the exact
    function decides and reports only when this one comes near the limit."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = _rpy_rows(*rpy_a.tolist())
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = _rpy_rows(*rpy_b.tolist())
    c = (a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 + a4 * b4 + a5 * b5 + a6 * b6 + a7 * b7 + a8 * b8 - 1.0) / 2.0
    return math.degrees(math.acos(min(1.0, max(-1.0, c))))


# the fast paths of the checks differ from the exact figures by round-off only (1e-6 deg near a zero
# angle, where arccos amplifies it): within this margin of a limit the exact figure decides
SCREEN, SCREEN_DEG = 0.99, 1e-4


class EquilibriumMonitor(LeafSystem):
    """The checks of the module docstring as a periodic publish event.

    Inputs: ``state`` (the plant's [q, v]); with the pose check ``pose`` (the top platform's rpy + xyz)
    and ``reference`` (the reference coordinates); with the slack check ``lengths``, ``rest_lengths``
    (every cable's, m) and ``strokes`` (the loop cables' applied strokes, m).

    Args:
        plant: The MultibodyPlant whose ``state`` is read (its kinetic energy).
        config: The thresholds (:class:`MonitorConfig`).
        period: s between checks.
        name: The structure's name, for the messages.
        cable_names: Every cable's name, in order.
        reference_energy: J, the largest kinetic energy of the reference motion (0: none).
        reference_rows: (first row, size) of the top platform's roll, pitch, yaw, x, y, z in the reference
            coordinates (size: their count); None: no pose check (no platform or no reference).
        tension_only: The cables cannot push: the slack check applies.
        loop: 0-based indices of the loop cables (whose strokes lengthen them).
        snaps: (0-based cable, time s) of the cables that snap (no slack check from then on).
    """

    def __init__(self, plant, config: MonitorConfig, period: float, name: str, cable_names: list[str],
                 reference_energy: float = 0.0, reference_rows: tuple[int, int] | None = None,
                 tension_only: bool = False, loop=(), snaps=()):
        super().__init__()
        config.check()
        if not period > 0:
            raise ScenarioError(f"monitor check period {period!r} must be > 0")
        self.config, self._name, self._cable_names = config, name, list(cable_names)
        self.trip: Trip | None = None
        self.checks = 0
        self._plant, self._pctx = plant, plant.CreateDefaultContext()
        nx = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("state", nx)
        self._ref_energy = reference_energy if config.energy_growth > 0 else 0.0
        self.energy_limit = (config.energy_growth * max(self._ref_energy, config.energy_floor_J)
                             if config.energy_growth > 0 else 0.0)
        self._pose = None
        if reference_rows is not None and (config.max_pose_error_m > 0 or config.max_pose_error_deg > 0):
            start, size = reference_rows
            self._ref_rows = slice(start, start + 6)
            self._pose = self.DeclareVectorInputPort("pose", 6)
            self._ref = self.DeclareVectorInputPort("reference", size)
        self._lengths = None
        if tension_only and config.max_slack_m > 0:
            n = len(self._cable_names)
            self._lengths = self.DeclareVectorInputPort("lengths", n)
            self._rest = self.DeclareVectorInputPort("rest_lengths", n)
            self._loop = np.array(list(loop), int)
            self._strokes = self.DeclareVectorInputPort("strokes", max(len(self._loop), 1))
            self._snaps = [(int(i), float(t)) for i, t in snaps]
        self.DeclarePeriodicPublishEvent(period, 0.0, self._check)

    # -- the checks ------------------------------------------------------------------------------
    def _stop(self, t: float, cause: str, value: float, limit: float, what: str):
        self.trip = Trip(float(t), cause, float(value), float(limit),
                         f"{self._name}: loss of equilibrium at t = {t:.6g} s ({cause}): {what}")
        return EventStatus.ReachedTermination(self, self.trip.message)

    def _check(self, context):
        if self.trip is not None:
            return EventStatus.DidNothing()
        t = context.get_time()
        self.checks += 1
        c = self.config
        x = self._state.Eval(context)
        if not np.isfinite(x).all():
            bad = int(np.flatnonzero(~np.isfinite(x))[0])
            return self._stop(t, "non_finite", math.nan, math.nan, f"the plant state is not finite (entry {bad} of "
                              f"[q, v] is {x[bad]}): usually a time step above the stable one")
        if self.energy_limit > 0:
            self._plant.SetPositionsAndVelocities(self._pctx, x)
            ke = float(self._plant.EvalKineticEnergy(self._pctx))
            if ke > self.energy_limit:
                what = "the reference motion's peak" if self._ref_energy >= c.energy_floor_J else "the floor"
                return self._stop(t, "energy", ke, self.energy_limit,
                                  f"kinetic energy {ke:.4g} J > {self.energy_limit:.4g} J ({c.energy_growth:g} x "
                                  f"{what} {max(self._ref_energy, c.energy_floor_J):.4g} J): the motion is growing")
        if self._pose is not None:
            p, r = self._pose.Eval(context), self._ref.Eval(context)[self._ref_rows]
            d = p[3:] - r[3:]
            if c.max_pose_error_m > 0 and float(d @ d) > (SCREEN * c.max_pose_error_m) ** 2:
                dist = float(np.linalg.norm(d))
                if dist > c.max_pose_error_m:
                    return self._stop(t, "pose", dist, c.max_pose_error_m,
                                      f"the top platform is {1e3 * dist:.4g} mm from the reference (limit "
                                      f"{1e3 * c.max_pose_error_m:.4g} mm)")
            lim = c.max_pose_error_deg
            if lim > 0 and _rotation_deg_fast(p[:3], r[:3]) > SCREEN * lim - SCREEN_DEG:
                ang = _rotation_deg(p[:3], r[:3])
                if ang > lim:
                    return self._stop(t, "pose", ang, c.max_pose_error_deg,
                                      f"the top platform is turned {ang:.4g} deg from the reference (limit "
                                      f"{c.max_pose_error_deg:.4g} deg)")
        if self._lengths is not None:
            slack = self.slack(context, t)
            k = int(np.argmax(slack))
            if slack[k] > c.max_slack_m:
                return self._stop(t, "slack", slack[k], c.max_slack_m,
                                  f"cable {self._cable_names[k]} is slack by {1e3 * slack[k]:.4g} mm "
                                  f"(limit {1e3 * c.max_slack_m:.4g} mm; tension-only cables)")
        return EventStatus.Succeeded()

    def slack(self, context, t: float) -> np.ndarray:
        """L0 + delta - L per cable (m; > 0 slack), snapped cables (from their snap on) at -inf."""
        out = np.array(self._rest.Eval(context), float) - self._lengths.Eval(context)
        if self._loop.size:
            out[self._loop] += self._strokes.Eval(context)
        for i, t_snap in self._snaps:
            if t >= t_snap:
                out[i] = -math.inf
        return out
