"""The chapter-8 reference trajectory (thesis ch. 8.1, Figures 52-53), given in cable-length space, and the
kinematics that turn it into joint coordinates.

* :class:`ReferenceTrajectory` - the commanded cable lengths
  ``l_i(t) = l_b,i + (amp_i / 2) (1 - cos(om_i (t - t0)))`` for ``t0 < t < t_end`` (``l_b`` before, the
  value at ``t_end`` after), with exact first and second time derivatives. The second derivative jumps
  at ``t0`` and ``t_end`` (the thesis's profile starts with a step in acceleration).
* :class:`ForwardKinematics` - cable lengths -> coordinates q by Newton on ``cable_lengths(q) = l``
  (square, full-rank cable Jacobian), with a straight-line homotopy in length space from a known pose;
  rates ``v = J^-1 l_dot`` and ``a = J^-1 (l_ddot - Jdot v)``; the inverse direction q -> lengths; the
  pose of a platform (position, ZYX Euler angles, linear and angular velocity).
* :class:`ReferenceMotion` - both together along time, following the solution branch from the home
  pose (continuation), cached; ``state(t)`` and ``sample(times)``.
* :class:`JointMotion` - that motion carried to a structure at another home in joint space (the same
  coordinate excursions; every cable's length follows), with the same interface.

Coordinates are those of :class:`tensdrake.kinematics.Kinematics` (for the manipulator: ``top.roll,
pitch, yaw, x, y, z`` then ``U1.x, U1.y, ..., U6.y``); q_dot are their time derivatives (for the free
platform: rpy rates, not Drake's angular velocity). With the reference amplitudes the peak of the cycle
(``t = t0 + T/2``, lengths ``l_b + amp``) lies close to a fold of the length map: the cable Jacobian's
smallest singular value drops from 0.074 at home to 0.020 there, and ``l_b + s amp`` is unreachable
beyond s = 1.0051 (measured). Expect quick changes of q near the peak.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, fields

import numpy as np

from .catalog import load, reference
from .kinematics import Kinematics, matrix_rpy
from .model import ModelError, Platform, Tensegrity

_H = 1e-30                                   # complex-step size (first derivatives, exact)
_W = np.exp(1j * np.pi / 4)                  # direction of the complex second-derivative step
_H2 = 1e-3                                   # its size: error ~ h^4 (truncation) + eps / h (rounding)


class TrajectoryError(ModelError):
    """A trajectory or kinematics request that cannot be met; the message says which and why."""


# --------------------------------------------------------------------------------------------------
# Cable lengths in time
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ReferenceTrajectory:
    """Commanded cable lengths of the thesis (one raised-cosine cycle per cable), exact in time.

    ``t_end = None`` repeats the cycle for ever; otherwise the lengths hold their ``t_end`` value after it.

    Args:
        l_b: the cable lengths before the motion, shape (n,), m.
        amp: the peak-to-peak length change of each cable, shape (n,) or one value for all, m.
        om: the angular frequency of each cable, shape (n,) or one value for all, rad/s.
        t0: the start of the motion, s.
        t_end: the end of the motion, s (None: periodic for ever).

    Raises:
        TrajectoryError: a value is not finite, the sizes disagree, a length is or would become <= 0, a
            frequency is <= 0, t0 < 0 or t_end <= t0.
    """
    l_b: np.ndarray                       # (n,) lengths before the motion, m
    amp: np.ndarray                       # (n,) peak-to-peak length change, m
    om: np.ndarray                        # (n,) angular frequency, rad/s
    t0: float = 0.5                       # start of the motion, s
    t_end: float | None = 1.5             # end of the motion, s (None: periodic for ever)

    def __post_init__(self):
        arrays = {}
        for name in ("l_b", "amp", "om"):
            a = np.array(getattr(self, name), dtype=float).reshape(-1)
            if not np.all(np.isfinite(a)):
                raise TrajectoryError(f"trajectory {name}: every value must be finite")
            arrays[name] = a
        n = arrays["l_b"].size
        for name in ("amp", "om"):
            if arrays[name].size == 1:
                arrays[name] = np.full(n, arrays[name][0])
            if arrays[name].size != n:
                raise TrajectoryError(f"trajectory {name}: {arrays[name].size} values for {n} cables")
        if n == 0 or np.any(arrays["l_b"] <= 0):
            raise TrajectoryError("trajectory l_b: cable lengths must be positive (and at least one cable)")
        if np.any(arrays["om"] <= 0):
            raise TrajectoryError("trajectory om: angular frequencies must be positive")
        if np.any(arrays["l_b"] + np.minimum(arrays["amp"], 0) <= 0):
            raise TrajectoryError("trajectory amp: a cable length would become zero or negative")
        if not (math.isfinite(self.t0) and self.t0 >= 0):
            raise TrajectoryError(f"trajectory t0 = {self.t0}: must be finite and >= 0")
        if self.t_end is not None and not (math.isfinite(self.t_end) and self.t_end > self.t0):
            raise TrajectoryError(f"trajectory t_end = {self.t_end}: must be finite and > t0 = {self.t0}")
        for name, a in arrays.items():
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "t0", float(self.t0))
        if self.t_end is not None:
            object.__setattr__(self, "t_end", float(self.t_end))

    @classmethod
    def from_reference(cls, **overrides) -> "ReferenceTrajectory":
        """The thesis trajectory from ``manipulator_type1.json`` (key ``reference_trajectory``).

        Args:
            **overrides: any of ``l_b`` (m), ``amp`` (m), ``om`` (rad/s), ``t0`` (s), ``t_end`` (s), or
                ``period`` (s; sets every ``om = 2 pi / period``).

        Returns:
            The trajectory.

        Raises:
            TrajectoryError: an unknown key, or a period that is not finite and positive.
        """
        ref = reference("manipulator_type1")["reference_trajectory"]
        data = dict(l_b=ref["l_b_m"], amp=ref["amp_m"], om=ref["om_rad_s"], t0=ref["t_0"], t_end=ref["t_k"])
        period = overrides.pop("period", None)
        unknown = set(overrides) - set(data)
        if unknown:
            raise TrajectoryError(f"unknown trajectory parameter(s) {sorted(unknown)}: use l_b, amp, om, t0, "
                                  "t_end or period")
        data.update(overrides)
        if period is not None:
            if not (math.isfinite(period) and period > 0):
                raise TrajectoryError(f"trajectory period = {period}: must be finite and > 0")
            data["om"] = [2 * math.pi / period]
        return cls(**data)

    @property
    def n_cables(self) -> int:
        """The number of cables commanded."""
        return self.l_b.size

    @property
    def uniform(self) -> bool:
        """All cables share one frequency: the lengths then move on one straight segment in length space."""
        return bool(np.all(self.om == self.om[0]))

    @property
    def period(self) -> float:
        """The common period 2 pi / om, s (:class:`TrajectoryError` if the cables' frequencies differ)."""
        if not self.uniform:
            raise TrajectoryError("the cables have different frequencies: there is no common period")
        return 2 * math.pi / float(self.om[0])

    def _moving_time(self, t: float) -> float | None:
        """Time since t0 that drives the lengths, or None before the motion."""
        if not math.isfinite(t):
            raise TrajectoryError(f"time {t}: must be finite")
        if t <= self.t0:
            return None
        return (min(t, self.t_end) if self.t_end is not None else t) - self.t0

    def lengths(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The commanded lengths and their derivatives at time t. Exact.

        Args:
            t: the time, s.

        Returns:
            ``(l, l_dot, l_ddot)``, each shape (n,): m, m/s, m/s^2.

        Raises:
            TrajectoryError: t is not finite.
        """
        tau = self._moving_time(float(t))
        if tau is None:
            z = np.zeros(self.n_cables)
            return self.l_b.copy(), z, z.copy()
        ph = self.om * tau
        l = self.l_b + 0.5 * self.amp * (1 - np.cos(ph))
        if self.t_end is not None and t >= self.t_end:
            z = np.zeros(self.n_cables)
            return l, z, z.copy()
        return l, 0.5 * self.amp * self.om * np.sin(ph), 0.5 * self.amp * self.om ** 2 * np.cos(ph)

    def path_time(self, t: float) -> float:
        """A time with the same lengths as t, in the shortest stretch that covers them all.

        One frequency: lengths depend only on the cosine of the phase, so every time folds into
        [t0, t0 + T/2]. Otherwise: clamped to [t0, t_end].

        Args:
            t: the time, s.

        Returns:
            The path time, s.
        """
        tau = self._moving_time(float(t))
        if tau is None:
            return self.t0
        if self.uniform:
            ph = math.fmod(float(self.om[0]) * tau, 2 * math.pi)
            return self.t0 + (math.pi - abs(math.pi - ph)) / float(self.om[0])
        return self.t0 + tau

    def home_length_mismatch(self, model: Tensegrity) -> np.ndarray:
        """l_b minus the model's cable lengths at its model configuration (the home pose).

        Args:
            model: the structure (as many cables as the trajectory).

        Returns:
            The mismatch, shape (n,), m.

        Raises:
            TrajectoryError: the cable counts differ.
        """
        if len(model.cables) != self.n_cables:
            raise TrajectoryError(f"the trajectory has {self.n_cables} cable lengths but structure "
                                  f"{model.name!r} has {len(model.cables)} cables")
        return self.l_b - model.cable_lengths()


# --------------------------------------------------------------------------------------------------
# Kinematics: lengths <-> coordinates
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FKSolution:
    """The result of :meth:`ForwardKinematics.solve`.

    Args:
        q: the coordinates found, shape (nq,).
        iterations: Newton iterations in all homotopy steps.
        jacobians: cable Jacobians evaluated.
        steps: homotopy steps taken.
        residual: max abs(cable_lengths(q) - l), m.
    """
    q: np.ndarray
    iterations: int          # Newton iterations in all homotopy steps
    jacobians: int           # cable Jacobians evaluated
    steps: int               # homotopy steps taken
    residual: float          # max |cable_lengths(q) - l|, m


@dataclass(frozen=True)
class PlatformState:
    """A platform frame's pose and motion (:meth:`TaskKinematics.platform_state`), world frame.

    Args:
        position: the frame origin, m.
        euler_zyx_deg: [yaw, pitch, roll] with R = Rz(yaw) Ry(pitch) Rx(roll), deg.
        velocity: the origin's velocity, m/s.
        angular_velocity: rad/s.
        acceleration: the origin's acceleration, m/s^2 (zeros when no coordinate acceleration was given).
        angular_acceleration: rad/s^2 (zeros when no coordinate acceleration was given).
    """
    position: np.ndarray             # frame origin in world, m
    euler_zyx_deg: np.ndarray        # [yaw, pitch, roll], R = Rz(yaw) Ry(pitch) Rx(roll), deg
    velocity: np.ndarray             # origin velocity in world, m/s
    angular_velocity: np.ndarray     # in world, rad/s
    acceleration: np.ndarray         # origin acceleration in world, m/s^2 (zeros without a)
    angular_acceleration: np.ndarray  # in world, rad/s^2 (zeros without a)


class TaskKinematics:
    """Coordinates -> cable lengths, their rates and the pose of a platform, for any number of cables.

    Coordinate rates v and accelerations a are the time derivatives of q (for a free joint: rpy rates,
    not Drake's angular velocity).

    Args:
        model: the structure.
    """

    def __init__(self, model: Tensegrity):
        self.model = model
        self.kin = Kinematics(model)
        self.n_cables = len(model.cables)
        self.q_names = self.kin.q_names

    # -- inverse kinematics: q -> lengths -------------------------------------------------------
    def lengths(self, q) -> np.ndarray:
        """The cable lengths at coordinates q.

        Args:
            q: the coordinates, shape (nq,).

        Returns:
            Lengths, shape (n_cables,), m.

        Raises:
            TrajectoryError: q has the wrong shape or a value that is not finite.
        """
        return self.kin.cable_lengths(self._q(q))

    def length_rates(self, q, v) -> np.ndarray:
        """l_dot = J(q) v (complex step, exact).

        Args:
            q: the coordinates, shape (nq,).
            v: their rates, shape (nq,).

        Returns:
            l_dot, shape (n_cables,), m/s.
        """
        return self._directional(self.kin.cable_lengths, self._q(q), np.asarray(v, float))

    def length_accelerations(self, q, v, a) -> np.ndarray:
        """l_ddot = J(q) a + Jdot v.

        Args:
            q: the coordinates, shape (nq,).
            v: their rates, shape (nq,).
            a: their second derivatives, shape (nq,).

        Returns:
            l_ddot, shape (n_cables,), m/s^2.
        """
        q = self._q(q)
        return self._directional(self.kin.cable_lengths, q, np.asarray(a, float)) + self.jdot_v(q, v)

    def jdot_v(self, q, v) -> np.ndarray:
        """Jdot(q, v) v = d^2/ds^2 cable_lengths(q + s v) at s = 0.

        Complex step along e^{i pi/4}: Im[f(h w) + f(-h w)] / h^2 = f'' + O(h^4), with no subtraction of
        the (real) value f(0); the first-order parts cancel, leaving a rounding error ~ eps |f'| / h.

        Args:
            q: the coordinates, shape (nq,).
            v: their rates, shape (nq,).

        Returns:
            Jdot v, shape (n_cables,), m/s^2.
        """
        return self._second_directional(self.kin.cable_lengths, self._q(q), np.asarray(v, float))

    @staticmethod
    def _second_directional(f, q, v) -> np.ndarray:
        scale = float(np.max(np.abs(v)))
        if scale == 0.0:
            return np.zeros(np.shape(f(q)))
        u = v / scale
        return np.imag(f(q + _H2 * _W * u) + f(q - _H2 * _W * u)) / _H2 ** 2 * scale ** 2

    # -- task space -------------------------------------------------------------------------------
    def platform_state(self, q, v, a=None, platform: str | None = None) -> PlatformState:
        """Pose, velocity and (given a) acceleration of a platform frame (default: the platform on a free
        joint, the top). With R the body rotation: omega = vee(R_dot R^T), alpha = vee(R_ddot R^T)
        (the R_dot R_dot^T part of d/dt(R_dot R^T) is symmetric).

        Args:
            q: the coordinates, shape (nq,).
            v: their rates, shape (nq,).
            a: their second derivatives, shape (nq,), or None (accelerations reported as zeros).
            platform: the platform's name (None: the single platform on a free joint).

        Returns:
            The platform's :class:`PlatformState`.

        Raises:
            TrajectoryError: no such platform, or no single free one when ``platform`` is None.
        """
        b = self.kin.body_names.index(self.platform_name(platform))
        q, v = self._q(q), np.asarray(v, float)
        pose = lambda qq: np.concatenate([m.reshape(len(self.kin.body_names), -1)
                                          for m in self.kin.body_poses(qq)], axis=1)[b]
        R, p = (x[b] for x in self.kin.body_poses(q))
        d1 = self._directional(pose, q, v)
        R_dot, p_dot = d1[:9].reshape(3, 3), d1[9:]
        if a is None:
            R_dd, p_dd = np.zeros((3, 3)), np.zeros(3)
        else:
            d2 = self._directional(pose, q, np.asarray(a, float)) + self._second_directional(pose, q, v)
            R_dd, p_dd = d2[:9].reshape(3, 3), d2[9:]
        return PlatformState(p.copy(), np.degrees(matrix_rpy(R)[::-1]), p_dot, _vee(R_dot @ R.T), p_dd,
                             _vee(R_dd @ R.T))

    def platform_name(self, platform: str | None = None) -> str:
        """The platform a task-space request is about.

        Args:
            platform: a platform's name, or None for the single platform on a free joint.

        Returns:
            The platform's name.

        Raises:
            TrajectoryError: no such platform, or no single free one when ``platform`` is None.
        """
        if platform is None:
            free = [j.child for j in self.model.joints
                    if j.kind == "free" and isinstance(self.model.body(j.child), Platform)]
            if len(free) != 1:
                raise TrajectoryError(f"structure {self.model.name!r}: name the platform (no single free one)")
            return free[0]
        if platform not in self.kin.body_names or not isinstance(self.model.body(platform), Platform):
            raise TrajectoryError(f"structure {self.model.name!r} has no platform {platform!r}")
        return platform

    # -- checks -----------------------------------------------------------------------------------
    def _q(self, q) -> np.ndarray:
        q = np.asarray(q)
        if q.shape != (self.kin.nq,):
            raise TrajectoryError(f"coordinates: expected {self.kin.nq} values, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise TrajectoryError("coordinates: every value must be finite")
        return q

    def _lengths(self, l, positive: bool = True) -> np.ndarray:
        l = np.asarray(l, dtype=float)
        if l.shape != (self.n_cables,):
            raise TrajectoryError(f"cable lengths: expected {self.n_cables} values, got shape {l.shape}")
        if not np.all(np.isfinite(l)) or (positive and np.any(l <= 0)):
            raise TrajectoryError("cable lengths: every value must be finite" + (" and positive" if positive else ""))
        return l

    @staticmethod
    def _directional(f, q, v) -> np.ndarray:
        return np.imag(f(q.astype(complex) + 1j * _H * v)) / _H



class ForwardKinematics(TaskKinematics):
    """Cable lengths <-> coordinates for a structure with as many cables as coordinates.

    ``tol`` is the Newton stopping bound on the length residual (m); the coordinate error is that over
    the cable Jacobian's smallest singular value (about 1.4e-11 at the manipulator's home for 1e-12).
    ``max_newton_step`` rejects a Newton update larger than this (rad or m), so that a solve never
    jumps to another solution branch: the homotopy step is halved instead.

    Args:
        model: the structure (as many cables as coordinates).
        tol: the Newton stopping bound on the length residual, m.
        max_iter: the most Newton iterations per homotopy step.
        max_newton_step: the largest accepted Newton update, rad or m (per coordinate).
        min_homotopy_step: the smallest homotopy step (a fraction of the way) before giving up.

    Raises:
        TrajectoryError: the structure has not as many cables as coordinates.
    """

    def __init__(self, model: Tensegrity, tol: float = 1e-12, max_iter: int = 30,
                 max_newton_step: float = 0.1, min_homotopy_step: float = 1e-4):
        super().__init__(model)
        if self.n_cables != self.kin.nq:
            raise TrajectoryError(f"structure {model.name!r} has {self.n_cables} cables and {self.kin.nq} "
                                  "coordinates: forward kinematics from cable lengths needs as many cables as "
                                  "coordinates (the chapter-8 manipulator has 18 of each)")
        self.tol, self.max_iter = float(tol), int(max_iter)
        self.max_newton_step, self.min_homotopy_step = float(max_newton_step), float(min_homotopy_step)

    # -- forward kinematics: lengths -> q -------------------------------------------------------
    def solve(self, lengths, q_start=None, J_start=None) -> FKSolution:
        """Coordinates with ``cable_lengths(q) = lengths``, on the branch reached from ``q_start``
        (default: the model configuration) along the straight segment in length space.

        Newton with a reused ("chord") Jacobian, refreshed whenever the residual stops shrinking fast:
        a Jacobian costs 18 kinematics evaluations, a chord step one. ``J_start``: the cable Jacobian at
        ``q_start`` if known.

        Args:
            lengths: the cable lengths to reach, shape (n_cables,), m.
            q_start: the start coordinates, shape (nq,) (None: the model configuration).
            J_start: the cable Jacobian at ``q_start``, shape (n_cables, nq), or None.

        Returns:
            The :class:`FKSolution`.

        Raises:
            TrajectoryError: the lengths are not reachable from the start along the segment (a singular
                pose, or lengths the structure cannot take); the message gives the Jacobian's conditioning.
        """
        return self._solve(lengths, q_start, J_start)[0]

    def _solve(self, lengths, q_start, J) -> tuple[FKSolution, np.ndarray]:
        """:meth:`solve`, plus the (chord) Jacobian last used, a good start for the next nearby solve."""
        target = self._lengths(lengths)
        q = self.kin.q0.copy() if q_start is None else self._q(q_start).copy()
        l_from = self.kin.cable_lengths(q)
        lam, step, iters, jacs, steps = 0.0, 1.0, 0, 0, 0
        while True:
            lam_to = min(1.0, lam + step)
            l_to = l_from + lam_to * (target - l_from)
            ok, q_new, J_new, n, nj = self._newton(q, l_to, J)
            iters, jacs = iters + n, jacs + nj
            if ok:
                q, J, lam, steps = q_new, J_new, lam_to, steps + 1
                if lam >= 1.0:
                    res = float(np.max(np.abs(self.kin.cable_lengths(q) - target)))
                    return FKSolution(q, iters, jacs, steps, res), J
                step = min(2 * step, 1.0 - lam) if n <= 4 else step
            else:
                J = None
                step /= 2
                if step < self.min_homotopy_step:
                    raise self._failure(q, lam, l_from, target)

    def _newton(self, q, l, J=None):
        """(converged, q, J last used, iterations, Jacobian evaluations)."""
        q = q.copy()
        fresh, n_jac = J is None, 0
        if J is None:
            J, n_jac = self.kin.cable_jacobian(q), 1
        r = self.kin.cable_lengths(q) - l
        rmax = float(np.max(np.abs(r)))
        it = 0
        while rmax > self.tol:
            if it >= self.max_iter or not np.isfinite(rmax):
                return False, q, J, it, n_jac
            try:
                dq = np.linalg.solve(J, r)
            except np.linalg.LinAlgError:
                dq = np.full_like(q, np.nan)
            r_new = None
            if np.all(np.isfinite(dq)) and np.max(np.abs(dq)) <= self.max_newton_step:
                r_new = self.kin.cable_lengths(q - dq) - l
            if r_new is None or not np.max(np.abs(r_new)) < rmax:     # no progress: fresh Jacobian or give up
                if fresh:
                    return False, q, J, it, n_jac
                J, fresh, n_jac = self.kin.cable_jacobian(q), True, n_jac + 1
                continue
            q, r, it = q - dq, r_new, it + 1
            r_prev, rmax = rmax, float(np.max(np.abs(r_new)))
            fresh = False
            if rmax > 0.1 * r_prev and rmax > self.tol:                # slow contraction: refresh
                J, fresh, n_jac = self.kin.cable_jacobian(q), True, n_jac + 1
        return True, q, J, it, n_jac

    def _failure(self, q, lam, l_from, target) -> TrajectoryError:
        sv = np.linalg.svd(self.kin.cable_jacobian(q), compute_uv=False)
        gap = target - (l_from + lam * (target - l_from))
        worst = int(np.argmax(np.abs(target - l_from)))
        return TrajectoryError(
            f"cable lengths not reachable: Newton stopped {lam:.1%} of the way from the start pose "
            f"(remaining change up to {np.max(np.abs(gap)):.3g} m; largest requested change in cable "
            f"{worst + 1}); the cable Jacobian's smallest singular value there is {sv[-1]:.2e} "
            f"(condition {sv[0] / sv[-1]:.3g}): a singular pose or lengths the structure cannot take")

    def rates(self, q, l_dot, l_ddot, J=None) -> tuple[np.ndarray, np.ndarray]:
        """Coordinate rates from length rates: v = J^-1 l_dot, a = J^-1 (l_ddot - Jdot v).

        Args:
            q: the coordinates, shape (nq,).
            l_dot: the length rates, shape (n_cables,), m/s.
            l_ddot: the length accelerations, shape (n_cables,), m/s^2.
            J: the cable Jacobian at q if already known, shape (n_cables, nq).

        Returns:
            ``(v, a)``, each shape (nq,).
        """
        q = self._q(q)
        J = self.kin.cable_jacobian(q) if J is None else J
        v = np.linalg.solve(J, self._lengths(l_dot, positive=False))
        a = np.linalg.solve(J, self._lengths(l_ddot, positive=False) - self.jdot_v(q, v))
        return v, a

def _vee(W) -> np.ndarray:
    """The vector of the skew-symmetric part of W."""
    return 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])


# --------------------------------------------------------------------------------------------------
# The motion along time
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MotionSamples:
    """The reference motion at one time (arrays of shape (k,)) or at n times (shape (n, k)).

    Args:
        t: the time(s), s.
        lengths: the cable lengths, m.
        length_rates: m/s.
        length_accelerations: m/s^2.
        q: the coordinates (rad, m).
        v: their time derivatives.
        a: their second time derivatives.
        position: the platform frame's origin, world, m.
        euler_zyx_deg: its [yaw, pitch, roll], deg.
        velocity: the origin's velocity, world, m/s.
        angular_velocity: world, rad/s.
        acceleration: the origin's acceleration, world, m/s^2.
        angular_acceleration: world, rad/s^2.
        newton_iterations: Newton iterations spent on this time (0 when the pose was cached).
    """
    t: np.ndarray
    lengths: np.ndarray
    length_rates: np.ndarray
    length_accelerations: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    position: np.ndarray            # top platform frame origin, m
    euler_zyx_deg: np.ndarray       # [yaw, pitch, roll], deg
    velocity: np.ndarray            # m/s, world
    angular_velocity: np.ndarray    # rad/s, world
    acceleration: np.ndarray        # m/s^2, world
    angular_acceleration: np.ndarray  # rad/s^2, world
    newton_iterations: np.ndarray   # spent on this time (0 when the pose was cached)

    @classmethod
    def stack(cls, states: list["MotionSamples"]) -> "MotionSamples":
        """Samples at single times joined along a new first axis.

        Args:
            states: samples, each at one time.

        Returns:
            The samples at all those times.
        """
        return cls(**{f.name: np.array([getattr(s, f.name) for s in states]) for f in fields(cls)})


class ReferenceMotion:
    """A :class:`ReferenceTrajectory` carried into coordinates and task space for one structure.

    Poses are found by continuation along the path from the home pose (steps of at most ``max_dt``
    seconds of path time) and cached, so ``state(t)`` at any t is on the branch through home.
    ``fold=True`` (one frequency only) maps every time to [t0, t0 + T/2] by the symmetry of the cosine;
    ``fold=False`` follows the path through the whole cycle (a check that it comes back to its start).

    Args:
        model: the structure (None: the chapter-8 manipulator); its home cable lengths must be ``l_b``.
        trajectory: the length command (None: the thesis's, :meth:`ReferenceTrajectory.from_reference`).
        platform: the platform whose pose ``state`` reports (None: the single free one).
        max_dt: the largest continuation step in path time, s.
        fold: fold times by the cosine's symmetry (one frequency only).
        home_tolerance: the largest accepted difference between ``l_b`` and the home lengths, m.
        **fk_options: passed to :class:`ForwardKinematics` (``tol``, ``max_iter``, ``max_newton_step``,
            ``min_homotopy_step``).

    Raises:
        TrajectoryError: the structure does not start where the trajectory does, or a setting is invalid.
    """

    def __init__(self, model: Tensegrity | None = None, trajectory: ReferenceTrajectory | None = None,
                 platform: str | None = None, max_dt: float = 0.02, fold: bool = True,
                 home_tolerance: float = 1e-6, **fk_options):
        if model is None:
            model = load("manipulator")
        self.model = model
        self.trajectory = ReferenceTrajectory.from_reference() if trajectory is None else trajectory
        mismatch = self.trajectory.home_length_mismatch(model)
        worst = int(np.argmax(np.abs(mismatch)))
        if abs(mismatch[worst]) > home_tolerance:
            raise TrajectoryError(
                f"structure {model.name!r} does not start where the trajectory does: its home length of cable "
                f"{worst + 1} differs from l_b by {mismatch[worst]:.3g} m (tolerance {home_tolerance:g} m); "
                "use the chapter-8 manipulator or a structure with the same topology and home pose")
        self.fk = ForwardKinematics(model, **fk_options)
        self.platform = self.fk.platform_name(platform)
        if not (math.isfinite(max_dt) and max_dt > 0):
            raise TrajectoryError(f"max_dt = {max_dt}: must be finite and > 0")
        self.max_dt = float(max_dt)
        self.fold = bool(fold) and self.trajectory.uniform
        self._keys: list[float] = []
        self._poses: list[np.ndarray] = []
        self._jacobians: dict[float, np.ndarray] = {}     # at cached poses, by path time
        t0 = self.trajectory.t0
        sol = self.fk.solve(self.trajectory.lengths(t0)[0], self.fk.kin.q0)
        self.home_iterations = sol.iterations
        self._remember(t0, sol.q)

    @property
    def q_names(self) -> list[str]:
        """The coordinates' names, model order (see :attr:`tensdrake.kinematics.Kinematics.q_names`)."""
        return self.fk.q_names

    def _key(self, t: float) -> float:
        """Path time of t, rounded to 1e-12 s so that times with the same lengths share one cache entry."""
        tr = self.trajectory
        if self.fold:
            k = tr.path_time(t)
        else:
            k = tr.t0 if t <= tr.t0 else (min(t, tr.t_end) if tr.t_end is not None else t)
        return round(k, 12)

    def _remember(self, key: float, q: np.ndarray) -> None:
        i = bisect.bisect_left(self._keys, key)
        if i < len(self._keys) and self._keys[i] == key:
            return
        self._keys.insert(i, key)
        self._poses.insert(i, q)

    def pose(self, t: float) -> tuple[np.ndarray, int]:
        """The coordinates at time t, continuing from the nearest pose already found.

        Args:
            t: the time, s.

        Returns:
            ``(q, iterations)``: the coordinates, shape (nq,), and the Newton iterations spent.

        Raises:
            TrajectoryError: the continuation fails (lengths not reachable).
        """
        key = self._key(float(t))
        i = bisect.bisect_left(self._keys, key)
        if i < len(self._keys) and self._keys[i] == key:
            return self._poses[i].copy(), 0
        near = min((j for j in (i - 1, i) if 0 <= j < len(self._keys)), key=lambda j: abs(self._keys[j] - key))
        k_from, q = self._keys[near], self._poses[near]
        J = self._jacobians.get(k_from)
        n = max(1, math.ceil(abs(key - k_from) / self.max_dt - 1e-9))
        ks = np.linspace(k_from, key, n + 1)[1:]
        ks[-1] = key
        iters = 0
        for k in map(float, ks):
            sol, J = self.fk._solve(self.trajectory.lengths(k)[0], q, J)
            q, iters = sol.q, iters + sol.iterations
            self._remember(k, q)
        return q.copy(), iters

    def state(self, t: float) -> MotionSamples:
        """The whole motion at time t: lengths, coordinates, their rates and the platform's pose.

        Args:
            t: the time, s.

        Returns:
            The :class:`MotionSamples` at t (arrays of one time).
        """
        t = float(t)
        l, ld, ldd = self.trajectory.lengths(t)
        q, iters = self.pose(t)
        key = self._key(t)
        J = self._jacobians.get(key)
        if J is None:
            J = self._jacobians[key] = self.fk.kin.cable_jacobian(q)
        v, a = self.fk.rates(q, ld, ldd, J)
        ps = self.fk.platform_state(q, v, a, self.platform)
        return MotionSamples(np.array(t), l, ld, ldd, q, v, a, ps.position, ps.euler_zyx_deg, ps.velocity,
                             ps.angular_velocity, ps.acceleration, ps.angular_acceleration, np.array(iters))

    def sample(self, times) -> MotionSamples:
        """The motion on a time grid (any order; solved in increasing path time for continuation).

        Args:
            times: the times, s.

        Returns:
            The :class:`MotionSamples`, first axis the times in the order given.

        Raises:
            TrajectoryError: no time, or a time that is not finite.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        if times.size == 0 or not np.all(np.isfinite(times)):
            raise TrajectoryError("sample times: need at least one time, all finite")
        order = np.argsort([self._key(t) for t in times], kind="stable")
        states: list[MotionSamples | None] = [None] * times.size
        for i in order:
            states[i] = self.state(times[i])
        return MotionSamples.stack(states)

    def cable_lengths(self, t: float) -> np.ndarray:
        """The commanded cable lengths at time t (closed form, exact).

        Args:
            t: the time, s.

        Returns:
            Lengths, shape (n_cables,), m.
        """
        return self.trajectory.lengths(float(t))[0]

    def node_positions(self, t: float) -> np.ndarray:
        """The node positions at time t.

        Args:
            t: the time, s.

        Returns:
            Positions, shape (n_nodes, 3), world, m.
        """
        return self.fk.kin.node_positions(self.pose(t)[0])


def _first_difference(names: list[str], reference: list[str]) -> str:
    """Where two coordinate lists part: their counts and the first coordinate that differs."""
    i = next((k for k, (a, b) in enumerate(zip(names, reference)) if a != b), min(len(names), len(reference)))
    here = names[i] if i < len(names) else "none"
    there = reference[i] if i < len(reference) else "none"
    return f"{len(names)} coordinates vs {len(reference)}; coordinate {i + 1} is {here} vs {there}"


class JointMotion:
    """The chapter-8 motion carried to a structure with the thesis manipulator's joint tree, in joint space:

        q(t) = q_home + (q_ref(t) - q_ref(t0)),   v(t) = v_ref(t),   a(t) = a_ref(t),

    with ``reference`` the motion of the thesis manipulator (a :class:`ReferenceMotion`: its cable-length
    command solved on its own home's branch) and q_home this structure's model configuration. The free
    platform's coordinates move by the thesis's displacement path, every strut tilts by the thesis's angle
    excursions, and every cable of the structure (however many) has the length its attachments give at q.

    Why not the thesis's length command from another home: from the home of ``manipulator-prestressed``
    that command passes a fold of the 18 cables' length map (sigma_min / sigma_max 3.8e-4 at t = 0.566 s),
    where it swings the structure at 5.8 m/s; the joint-space motion has the thesis's speeds wherever the
    structure is. For the thesis manipulator itself both definitions agree (to the Newton tolerance).

    The interface is :class:`ReferenceMotion`'s (``pose``, ``state``, ``sample``, ``cable_lengths``, ``fk``
    with ``kin`` and ``n_cables``, ``trajectory`` for the timing: t0, t_end, period; its ``lengths`` are
    the thesis cables', not this structure's).

    Args:
        model: the structure (the thesis manipulator's coordinates).
        reference: the thesis manipulator's motion (None: a new :class:`ReferenceMotion`).
        platform: the platform whose pose ``state`` reports (None: the single free one).

    Raises:
        TrajectoryError: the structure's coordinates are not the reference's.
    """

    def __init__(self, model: Tensegrity, reference: ReferenceMotion | None = None, platform: str | None = None):
        self.model = model
        self.reference = ReferenceMotion() if reference is None else reference
        self.fk = TaskKinematics(model)
        if self.fk.q_names != self.reference.q_names:
            raise TrajectoryError(f"structure {model.name!r} does not have the joint tree of the reference motion's "
                                  f"structure {self.reference.model.name!r} "
                                  f"({_first_difference(self.fk.q_names, self.reference.q_names)}): the chapter-8 "
                                  f"motion needs the same coordinates; give the structure a motion of its own (a "
                                  f"scenario's motion: kind lengths, joints or pose)")
        self.platform = self.fk.platform_name(platform)
        self.trajectory = self.reference.trajectory
        self.q_home = self.fk.kin.q0.copy()
        self._offset = self.q_home - self.reference.pose(self.trajectory.t0)[0]

    @property
    def q_names(self) -> list[str]:
        """The coordinates' names, model order (see :attr:`tensdrake.kinematics.Kinematics.q_names`)."""
        return self.fk.q_names

    def pose(self, t: float) -> tuple[np.ndarray, int]:
        """The coordinates at time t.

        Args:
            t: the time, s.

        Returns:
            ``(q, iterations)``: the coordinates, shape (nq,), and the reference's Newton iterations.
        """
        q, iters = self.reference.pose(t)
        return q + self._offset, iters

    def state(self, t: float) -> MotionSamples:
        """The whole motion at time t (this structure's cable lengths and platform pose).

        Args:
            t: the time, s.

        Returns:
            The :class:`MotionSamples` at t.
        """
        return self._carry(self.reference.state(t))

    def sample(self, times) -> MotionSamples:
        """The motion on a time grid (the reference's poses solved in increasing path time).

        Args:
            times: the times, s.

        Returns:
            The :class:`MotionSamples`, first axis the times in the order given.
        """
        r = self.reference.sample(times)
        return MotionSamples.stack([self._carry(MotionSamples(**{f.name: getattr(r, f.name)[i] for f in fields(r)}))
                                    for i in range(r.t.size)])

    def _carry(self, r: MotionSamples) -> MotionSamples:
        """The reference's state at one time, moved to this structure's home."""
        q = r.q + self._offset
        ps = self.fk.platform_state(q, r.v, r.a, self.platform)
        return MotionSamples(r.t, self.fk.lengths(q), self.fk.length_rates(q, r.v),
                             self.fk.length_accelerations(q, r.v, r.a), q, r.v, r.a, ps.position, ps.euler_zyx_deg,
                             ps.velocity, ps.angular_velocity, ps.acceleration, ps.angular_acceleration,
                             r.newton_iterations)

    def cable_lengths(self, t: float) -> np.ndarray:
        """Every cable's length at time t (from the exact q).

        Args:
            t: the time, s.

        Returns:
            Lengths, shape (n_cables,), m.
        """
        return self.fk.lengths(self.pose(t)[0])

    def node_positions(self, t: float) -> np.ndarray:
        """The node positions at time t.

        Args:
            t: the time, s.

        Returns:
            Positions, shape (n_nodes, 3), world, m.
        """
        return self.fk.kin.node_positions(self.pose(t)[0])


def held_pose_note(trajectory, t: float) -> str | None:
    """What the reference trajectory does at t when t is outside its motion (None inside it): the pose
    is held before the start and after the end, which a user asking for t = 100 s should be told.

    Args:
        trajectory: anything with ``t0`` and ``t_end`` (s), e.g. a :class:`ReferenceTrajectory`.
        t: the time, s.

    Returns:
        One sentence, or None inside the motion.
    """
    if t < trajectory.t0:
        return (f"t = {t:g} s is before the motion starts ({trajectory.t0:g} s): the start pose is held "
                f"(at rest)")
    if trajectory.t_end is not None and t > trajectory.t_end:
        return (f"t = {t:g} s is after the motion ends ({trajectory.t_end:g} s): the end pose is held "
                f"(at rest)")
    return None


# --------------------------------------------------------------------------------------------------
# A motion of one's own in joint space
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RaisedCosine:
    """The thesis's profile for any quantity: d(t) = (amp / 2) (1 - cos(om (t - t0))) for t0 < t < t_end,
    0 before, its t_end value after (``t_end`` None: periodic for ever). Exact derivatives; the
    acceleration steps at t0 and t_end as the thesis's does.

    Args:
        amp: the peak-to-peak excursion of each quantity, shape (n,) (rad or m).
        om: the angular frequency, rad/s.
        t0: the start, s.
        t_end: the end, s (None: periodic for ever).

    Raises:
        TrajectoryError: a value is not finite, om <= 0, t0 < 0 or t_end <= t0.
    """
    amp: np.ndarray                 # (n,) peak-to-peak excursion (rad or m)
    om: float                       # rad/s
    t0: float = 0.5
    t_end: float | None = 1.5

    def __post_init__(self):
        amp = np.array(self.amp, dtype=float).reshape(-1)
        if not np.all(np.isfinite(amp)):
            raise TrajectoryError("motion amplitudes: every value must be finite")
        if not (math.isfinite(self.om) and self.om > 0):
            raise TrajectoryError(f"motion frequency {self.om}: must be finite and > 0")
        if not (math.isfinite(self.t0) and self.t0 >= 0):
            raise TrajectoryError(f"motion start {self.t0}: must be finite and >= 0 s")
        if self.t_end is not None and not (math.isfinite(self.t_end) and self.t_end > self.t0):
            raise TrajectoryError(f"motion end {self.t_end}: must be finite and after its start {self.t0} s")
        amp.setflags(write=False)
        object.__setattr__(self, "amp", amp)
        object.__setattr__(self, "om", float(self.om))

    uniform = True

    @property
    def period(self) -> float:
        """2 pi / om, s."""
        return 2 * math.pi / self.om

    def value(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The excursion and its derivatives at time t. Exact.

        Args:
            t: the time, s.

        Returns:
            ``(d, d_dot, d_ddot)``, each shape (n,).

        Raises:
            TrajectoryError: t is not finite.
        """
        t = float(t)
        if not math.isfinite(t):
            raise TrajectoryError(f"time {t}: must be finite")
        z = np.zeros(self.amp.size)
        if t <= self.t0:
            return z, z.copy(), z.copy()
        ph = self.om * ((min(t, self.t_end) if self.t_end is not None else t) - self.t0)
        d = 0.5 * self.amp * (1 - np.cos(ph))
        if self.t_end is not None and t >= self.t_end:
            return d, z, z.copy()
        return d, 0.5 * self.amp * self.om * np.sin(ph), 0.5 * self.amp * self.om ** 2 * np.cos(ph)


class CoordinateMotion:
    """A motion in joint space from a structure's home: q(t) = q_home + d(t), d a :class:`RaisedCosine` per
    coordinate (model order), with exact rates. A pose path of a body on a free joint is one of these:
    its free joint's coordinates (roll, pitch, yaw, x, y, z) are its pose, an exact inverse kinematics.

    The interface is :class:`ReferenceMotion`'s (``pose``, ``state``, ``sample``, ``cable_lengths``,
    ``node_positions``, ``fk`` with ``kin`` and ``n_cables``, ``trajectory`` for the timing). ``platform``:
    the body whose pose ``state`` reports (a platform; None: the single free one, if any).

    Args:
        model: the structure.
        profile: the excursion of every coordinate, model order (one amplitude per coordinate).
        platform: the platform whose pose ``state`` reports (None: the single free one, if any).
        label: a name for the motion (reports).

    Raises:
        TrajectoryError: the amplitudes do not match the coordinates, ``platform`` names no platform, or
            the motion turns a free body other than its platform.
    """

    def __init__(self, model: Tensegrity, profile: RaisedCosine, platform: str | None = None, label: str = ""):
        self.model = model
        self.fk = TaskKinematics(model)
        if profile.amp.size != self.fk.kin.nq:
            raise TrajectoryError(f"motion: {profile.amp.size} amplitudes for the {self.fk.kin.nq} coordinates of "
                                  f"{model.name}")
        self.trajectory = profile
        self.label = label
        try:
            self.platform = self.fk.platform_name(platform)
        except TrajectoryError:
            if platform is not None:
                raise
            self.platform = None
        self.q_home = self.fk.kin.q0.copy()
        # Drake's velocities of a free joint's rotation are the angular velocity, not rpy rates: the
        # reference source converts the platform's; a motion that turns another free body is refused
        moved = set(np.flatnonzero(profile.amp))
        for j in model.joints:
            if j.kind == "free" and j.child != self.platform:
                start = self.q_names.index(f"{j.name}.roll")
                if moved & {start, start + 1, start + 2}:
                    raise TrajectoryError(f"motion: it turns free body {j.child!r}, which is not the motion's "
                                          f"platform; move only its x, y, z or make it the platform")

    @property
    def q_names(self) -> list[str]:
        """The coordinates' names, model order (see :attr:`tensdrake.kinematics.Kinematics.q_names`)."""
        return self.fk.q_names

    def pose(self, t: float) -> tuple[np.ndarray, int]:
        """The coordinates at time t.

        Args:
            t: the time, s.

        Returns:
            ``(q, 0)``: the coordinates, shape (nq,), and no Newton iterations.
        """
        return self.q_home + self.trajectory.value(t)[0], 0

    def state(self, t: float) -> MotionSamples:
        """The whole motion at time t (the platform's pose NaN when there is no platform).

        Args:
            t: the time, s.

        Returns:
            The :class:`MotionSamples` at t.
        """
        d, dd, ddd = self.trajectory.value(t)
        q = self.q_home + d
        if self.platform is not None:
            ps = self.fk.platform_state(q, dd, ddd, self.platform)
            task = (ps.position, ps.euler_zyx_deg, ps.velocity, ps.angular_velocity, ps.acceleration,
                    ps.angular_acceleration)
        else:
            task = tuple(np.full(3, np.nan) for _ in range(6))
        return MotionSamples(np.array(float(t)), self.fk.lengths(q), self.fk.length_rates(q, dd),
                             self.fk.length_accelerations(q, dd, ddd), q, dd, ddd, *task, np.array(0))

    def sample(self, times) -> MotionSamples:
        """The motion on a time grid.

        Args:
            times: the times, s.

        Returns:
            The :class:`MotionSamples`, first axis the times in the order given.

        Raises:
            TrajectoryError: no time, or a time that is not finite.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        if times.size == 0 or not np.all(np.isfinite(times)):
            raise TrajectoryError("sample times: need at least one time, all finite")
        return MotionSamples.stack([self.state(t) for t in times])

    def cable_lengths(self, t: float) -> np.ndarray:
        """Every cable's length at time t.

        Args:
            t: the time, s.

        Returns:
            Lengths, shape (n_cables,), m.
        """
        return self.fk.lengths(self.pose(t)[0])

    def node_positions(self, t: float) -> np.ndarray:
        """The node positions at time t.

        Args:
            t: the time, s.

        Returns:
            Positions, shape (n_nodes, 3), world, m.
        """
        return self.fk.kin.node_positions(self.pose(t)[0])
