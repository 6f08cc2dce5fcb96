"""The chapter-8 motion of a structure, and the generalised loads its cables must balance along it, by
inverse dynamics.

The motion of a structure with the thesis manipulator's joint tree is defined one of two ways
(:data:`MOTIONS`; ``amplitude_scale`` scales the thesis's cable-length excursions amp):

* ``"lengths"``: the thesis's cable-length *excursions* from the structure's own home,
  l(t) = l_home + (amp / 2)(1 - cos(om (t - t0))) on its original cables, solved for q by forward
  kinematics (:class:`~tensdrake.trajectory.ReferenceMotion`). For the thesis manipulator this is the
  chapter-8 trajectory itself. From another home it is a different motion, and it can pass a fold of the
  length map: from ``manipulator-prestressed``'s home at t = 0.566 s (sigma_min / sigma_max 3.8e-4), where
  the smooth length command swings the structure at 5.8 m/s and no tension-only cable set holds it.
* ``"joints"``: the thesis manipulator's motion carried over in joint space,
  q(t) = q_home + (q_thesis(t) - q_thesis(t0)), with the thesis's v and a
  (:class:`~tensdrake.trajectory.JointMotion`): the top platform's coordinates move by the thesis's
  displacement path, the struts tilt by its angle excursions, every cable (added ones included) has the
  length q gives. For the thesis manipulator it equals ``"lengths"`` (tests/test_trajectory.py).

``None`` picks ``"lengths"`` for a structure whose original cables start at the thesis's l_b (the thesis
manipulator) and ``"joints"`` otherwise. Cables added by the prestress study
(:data:`tensdrake.prestress.ADDED_GROUP`) never drive the motion: they follow it.

The load is Q = J_q^T t with t any tensions that produce the motion on the model's Drake plant (the
minimum-norm ones of :class:`~tensdrake.diagrams.inverse_dynamics.InverseDynamics`): the generalised force of
gravity and d'Alembert in :class:`~tensdrake.kinematics.Kinematics` coordinates, whatever cables carry it.
It does not depend on the cables (they are massless).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from tensdrake.catalog import load
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity
from tensdrake.prestress import MotionLoads, original_cables
from tensdrake.trajectory import CoordinateMotion, JointMotion, RaisedCosine, ReferenceMotion, ReferenceTrajectory, TrajectoryError

from .inverse_dynamics import InverseDynamics
from .scenario import load_scenario

MOTIONS = ("lengths", "joints")
HOME_TOLERANCE = 1e-6      # m: a structure whose original cables start this near the thesis's l_b is at its home

_THESIS_MOTIONS: dict = {}


def _thesis_motion(amplitude_scale: float, trajectory: dict) -> ReferenceMotion:
    """The thesis manipulator's ch. 8 motion at this amplitude, one per process (its poses are cached)."""
    key = (float(amplitude_scale), tuple(sorted((k, repr(v)) for k, v in trajectory.items())))
    if key not in _THESIS_MOTIONS:
        ref = ReferenceTrajectory.from_reference(**trajectory)
        tr = ReferenceTrajectory(ref.l_b, amplitude_scale * ref.amp, ref.om, ref.t0, ref.t_end)
        _THESIS_MOTIONS[key] = ReferenceMotion(load("manipulator"), tr)
    return _THESIS_MOTIONS[key]


def default_motion(model: Tensegrity) -> str:
    """``"lengths"`` if the model's original cables start at the thesis's l_b (its home is the thesis's),
    else ``"joints"`` (see the module).

    Args:
        model: the structure.

    Returns:
        ``lengths`` or ``joints``.
    """
    base = original_cables(model)
    try:
        mismatch = ReferenceTrajectory.from_reference().home_length_mismatch(base)
    except TrajectoryError:         # another number of cables: no length command of the thesis applies
        return "joints"
    return "lengths" if float(np.max(np.abs(mismatch))) <= HOME_TOLERANCE else "joints"


def reference_motion(model: Tensegrity, amplitude_scale: float = 1.0, motion: str | None = None,
                     **trajectory) -> ReferenceMotion | JointMotion:
    """The chapter-8 motion of this model from its home (see the module): ``motion`` "lengths" (the
    command on its original cables), "joints" (the thesis's joint excursions; every cable follows) or
    None (:func:`default_motion`).

    Args:
        model: the structure.
        amplitude_scale: the excursions, x the thesis's (>= 0).
        motion: ``lengths``, ``joints`` or None.
        **trajectory: overrides of the thesis trajectory (:meth:`tensdrake.trajectory.ReferenceTrajectory.from_reference`).

    Returns:
        The :class:`~tensdrake.trajectory.ReferenceMotion` or :class:`~tensdrake.trajectory.JointMotion`.

    Raises:
        ModelError: a bad amplitude or motion.
    """
    if not (np.isfinite(amplitude_scale) and amplitude_scale >= 0):
        raise ModelError(f"amplitude scale {amplitude_scale}: must be finite and >= 0")
    motion = default_motion(model) if motion is None else motion
    if motion not in MOTIONS:
        raise ModelError(f"motion {motion!r}: use one of {', '.join(MOTIONS)}")
    if motion == "joints":
        return JointMotion(model, _thesis_motion(amplitude_scale, trajectory))
    base = original_cables(model)
    ref = ReferenceTrajectory.from_reference(**trajectory)
    tr = ReferenceTrajectory(base.cable_lengths(), amplitude_scale * ref.amp, ref.om, ref.t0, ref.t_end)
    return ReferenceMotion(base, tr)


def motion_loads(model: Tensegrity, times, amplitude_scale: float = 1.0,
                 motion: ReferenceMotion | JointMotion | None = None, **trajectory) -> MotionLoads:
    """Loads (gravity + inertia, generalised) at ``times`` along the chapter-8 command from home.

    Args:
        model: the structure.
        times: s.
        amplitude_scale: the excursions, x the thesis's.
        motion: the motion, or None (:func:`reference_motion`).
        **trajectory: overrides of the thesis trajectory (:meth:`tensdrake.trajectory.ReferenceTrajectory.from_reference`).

    Returns:
        The :class:`tensdrake.prestress.MotionLoads` (N, N m).
    """
    motion = reference_motion(model, amplitude_scale, **trajectory) if motion is None else motion
    inv = InverseDynamics(model)    # this model's own plant and cables (min-norm tensions if redundant)
    kin = Kinematics(model)
    s = motion.sample(np.asarray(times, dtype=float))
    loads = []
    for q, q_dot, q_ddot in zip(s.q, s.v, s.a):
        v, v_dot = inv.velocities(q, q_dot, q_ddot)
        loads.append(kin.cable_jacobian(q).T @ inv.tensions(q, v, v_dot))
    if getattr(motion, "label", ""):        # a motion of the structure's own (motion_from_config)
        what = f"the {motion.label}"
    else:
        what = "the chapter-8 " + ("joint-space motion" if isinstance(motion, JointMotion) else "cable-length command")
    return MotionLoads(s.t, s.q, np.array(loads), f"inverse dynamics along {what} from {model.name}'s home"
                       + ("" if getattr(motion, "label", "") else f" (amplitude x {amplitude_scale:g})"))


def design_times(motion: ReferenceMotion | JointMotion, n: int = 21) -> np.ndarray:
    """Sampled instants for the selection: rest, then n instants over the first half cycle starting just
    after t0 (the acceleration steps there). With one frequency the loads of the second half mirror the
    first (same poses and accelerations, velocities reversed: Coriolis is quadratic in v).

    Args:
        motion: the motion.
        n: the instants over the half cycle (>= 2).

    Returns:
        The times, s (n + 1, rest first).

    Raises:
        ModelError: n < 2.
    """
    tr = motion.trajectory
    if n < 2:
        raise ModelError(f"design times: need at least 2 instants of the motion (got {n})")
    half = tr.period / 2 if tr.uniform else (tr.t_end - tr.t0 if tr.t_end is not None else 1.0)
    return np.r_[0.0, np.linspace(tr.t0 + 1e-9, tr.t0 + half, n)]


def check_times(motion: ReferenceMotion | JointMotion, n: int = 100) -> np.ndarray:
    """n evenly spaced instants over the whole motion [t0, t_end] (the end points just inside it, where the
    acceleration of the raised cosine is not yet or still non-zero), for the check after the selection.

    Args:
        motion: the motion.
        n: the number of instants (>= 2).

    Returns:
        The times, s.

    Raises:
        ModelError: n < 2.
    """
    tr = motion.trajectory
    if n < 2:
        raise ModelError(f"check times: need at least 2 (got {n})")
    end = tr.t_end if tr.t_end is not None else tr.t0 + tr.period
    t = np.linspace(tr.t0, end, n)
    t[0], t[-1] = tr.t0 + 1e-9, end - 1e-9
    return t


def motion_from_config(model: Tensegrity, config, amplitude_scale: float = 1.0):
    """The motion a scenario's ``motion`` section (:class:`tensdrake.diagrams.scenario.MotionConfig`)
    defines on ``model``, its excursions times ``amplitude_scale``: the chapter-8 motion
    (:func:`reference_motion`) for ``thesis``, else one of the structure's own (see MotionConfig).

    Args:
        model: the structure.
        config: the scenario's motion settings.
        amplitude_scale: the excursions' factor.

    Returns:
        The motion (:class:`~tensdrake.trajectory.ReferenceMotion`, :class:`~tensdrake.trajectory.JointMotion`
        or :class:`~tensdrake.trajectory.CoordinateMotion`).

    Raises:
        ModelError: settings that do not fit the structure (cables, coordinates, body).
    """
    c = config
    t_end = None if c.cycles == 0 else float(c.start + c.cycles * c.period)
    if c.kind == "thesis":
        timing = {} if (c.start, c.period, c.cycles) == (0.5, 1.0, 1.0) else \
            {"t0": float(c.start), "period": float(c.period), "t_end": t_end}
        return reference_motion(model, amplitude_scale, **timing)
    amp = amplitude_scale * np.asarray(c.amplitudes, float)
    om = 2 * np.pi / float(c.period)
    kin = Kinematics(model)
    if c.kind == "lengths":
        numbers = list(c.cables) or list(range(1, len(model.cables) + 1))
        bad = [k for k in numbers if not 1 <= int(k) <= len(model.cables)]
        if bad:
            raise ModelError(f"motion cables {bad}: {model.name} has cables 1..{len(model.cables)}")
        if len(amp) != len(numbers):
            raise ModelError(f"motion: {len(amp)} amplitudes for {len(numbers)} cables")
        driving = replace(model, cables=tuple(model.cables[int(k) - 1] for k in numbers))
        tr = ReferenceTrajectory(driving.cable_lengths(), amp, om, float(c.start), t_end)
        motion = ReferenceMotion(driving, tr)
        motion.label = "lengths motion"
        return motion
    full = np.zeros(kin.nq)
    if c.kind == "joints":
        for name, a in zip(c.coordinates, amp):
            if name not in kin.q_names:
                raise ModelError(f"motion coordinate {name!r}: {model.name} has {', '.join(kin.q_names)}")
            full[kin.q_names.index(name)] = a
        platform = None
    else:                                   # pose: a body on a free joint
        body = c.body or next((j.child for j in model.joints if j.kind == "free"
                               and j.child in {p.name for p in model.platforms}), None)
        if body is None:
            raise ModelError(f"motion kind pose: {model.name} has no platform on a free joint; name a body "
                             f"on one (motion.body) or give a joint-space motion (kind joints)")
        joint = next((j for j in model.joints if j.child == body), None)
        if joint is None or joint.kind != "free":
            raise ModelError(f"motion kind pose: body {body!r} is not on a free joint, whose coordinates would be "
                             f"its pose; give a joint-space motion (kind joints) for it")
        start = kin.q_names.index(f"{joint.name}.roll")
        full[start:start + 6] = amp
        platform = body if body in {p.name for p in model.platforms} else None
    return CoordinateMotion(model, RaisedCosine(full, om, float(c.start), t_end), platform=platform,
                            label=f"{c.kind} motion")


def scenario_motion(model: Tensegrity, scenario: str | None, amplitude_scale: float = 1.0):
    """The motion of a scenario file (its ``motion`` section, scaled by its ``ctc.amplitude`` and by
    ``amplitude_scale``) on ``model``; the chapter-8 motion (:func:`reference_motion`) without one.

    Args:
        model: the structure.
        scenario: a scenario file or preset, or None.
        amplitude_scale: the excursions' factor.

    Returns:
        The motion.
    """
    if not scenario:
        return reference_motion(model, amplitude_scale)
    s = load_scenario(scenario)
    return motion_from_config(model, s.motion, s.ctc.amplitude * amplitude_scale)
