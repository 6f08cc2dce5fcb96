"""The generalised loads the cables must balance along the chapter-8 motion, by inverse dynamics.

The motion of a structure is the thesis's commanded cable-length *excursions* from the structure's own
home: l(t) = l_home + (amp / 2)(1 - cos(om (t - t0))) on its original cables (``amplitude_scale`` scales
amp). For the thesis manipulator l_home is the thesis's l_b, so this is the chapter-8 trajectory itself;
for a structure at another home pose it is the same command, started from there. Cables added by the
prestress study (:data:`tensdrake.prestress.ADDED_GROUP`) do not drive the motion: they follow it.

The load is Q = J_q^T t with t any tensions that produce the motion on the model's Drake plant (the
minimum-norm ones of :class:`~diagrams.inverse_dynamics.InverseDynamics`): the generalised force of
gravity and d'Alembert in :class:`~tensdrake.kinematics.Kinematics` coordinates, whatever cables carry it.
It does not depend on the cables (they are massless).
"""

from __future__ import annotations

import numpy as np

from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity
from tensdrake.prestress import MotionLoads, original_cables
from tensdrake.trajectory import ReferenceMotion, ReferenceTrajectory

from .inverse_dynamics import InverseDynamics


def reference_motion(model: Tensegrity, amplitude_scale: float = 1.0, **trajectory) -> ReferenceMotion:
    """The chapter-8 command from this model's home (see the module), on its original cables."""
    if not (np.isfinite(amplitude_scale) and amplitude_scale >= 0):
        raise ModelError(f"amplitude scale {amplitude_scale}: must be finite and >= 0")
    base = original_cables(model)
    ref = ReferenceTrajectory.from_reference(**trajectory)
    tr = ReferenceTrajectory(base.cable_lengths(), amplitude_scale * ref.amp, ref.om, ref.t0, ref.t_end)
    return ReferenceMotion(base, tr)


def motion_loads(model: Tensegrity, times, amplitude_scale: float = 1.0, motion: ReferenceMotion | None = None,
                 **trajectory) -> MotionLoads:
    """Loads (gravity + inertia, generalised) at ``times`` along the chapter-8 command from home."""
    motion = reference_motion(model, amplitude_scale, **trajectory) if motion is None else motion
    inv = InverseDynamics(model)    # this model's own plant and cables (min-norm tensions if redundant)
    kin = Kinematics(model)
    s = motion.sample(np.asarray(times, dtype=float))
    loads = []
    for q, q_dot, q_ddot in zip(s.q, s.v, s.a):
        v, v_dot = inv.velocities(q, q_dot, q_ddot)
        loads.append(kin.cable_jacobian(q).T @ inv.tensions(q, v, v_dot))
    return MotionLoads(s.t, s.q, np.array(loads),
                       f"inverse dynamics along the chapter-8 command from {model.name}'s home "
                       f"(amplitude x {amplitude_scale:g})")


def design_times(motion: ReferenceMotion, n: int = 21) -> np.ndarray:
    """Sampled instants for the selection: rest, then n instants over the first half cycle starting just
    after t0 (the acceleration steps there). With one frequency the loads of the second half mirror the
    first (same poses and accelerations, velocities reversed: Coriolis is quadratic in v)."""
    tr = motion.trajectory
    if n < 2:
        raise ModelError(f"design times: need at least 2 instants of the motion (got {n})")
    half = tr.period / 2 if tr.uniform else (tr.t_end - tr.t0 if tr.t_end is not None else 1.0)
    return np.r_[0.0, np.linspace(tr.t0 + 1e-9, tr.t0 + half, n)]


def check_times(motion: ReferenceMotion, n: int = 100) -> np.ndarray:
    """n evenly spaced instants over the whole motion [t0, t_end] (the end points just inside it, where the
    acceleration of the raised cosine is not yet or still non-zero), for the check after the selection."""
    tr = motion.trajectory
    if n < 2:
        raise ModelError(f"check times: need at least 2 (got {n})")
    end = tr.t_end if tr.t_end is not None else tr.t0 + tr.period
    t = np.linspace(tr.t0, end, n)
    t[0], t[-1] = tr.t0 + 1e-9, end - 1e-9
    return t
