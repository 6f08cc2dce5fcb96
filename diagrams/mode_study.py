"""Natural frequencies and damping ratios of a structure, as ``tensdrake modes`` reports them.

:func:`mode_study` picks the model: the multibody plant linearised at the static equilibrium found from
the pose (``tensdrake.diagrams.modes``), the nodal FEM (``tensdrake.fem``, struts and cables only), or
the multibody plant at an operating point of the ch. 8 motion. Each result says what its model counts,
which cables are slack or push, and which modes are overdamped (no frequency anyone will see).
"""

from __future__ import annotations

import numpy as np

from tensdrake import checks
from tensdrake.fem import TAUT_TOLERANCE, fem_modes
from tensdrake.kinematics import Kinematics
from tensdrake.modal import modal_analysis
from tensdrake.model import WORLD, ModelError, Tensegrity
from tensdrake.trajectory import held_pose_note

from .equilibrium import home_rest_lengths
from .linearization import LinearizationDiagram
from .modes import multibody_modes
from .trajectory_loads import scenario_motion
from .vibration_plants import operating_point

POSES = ("home",)
MODELS = ("multibody", "fem")

# What each model counts, said with its figures: the two differ by design (docs/guide/plant.md, "Modes: multibody vs FEM").
MULTIBODY_MODEL = ("multibody: Drake Linearize of the continuous plant + cables; rigid struts (solid cylinders, "
                   "spin included) and platforms on the joint tree, massless cables; each taut cable adds k_s/L0 "
                   "along itself, the geometric stiffness of its tension, and damping b_s/L0; a slack cable "
                   "adds nothing")
FEM_MODEL = ("FEM (ch. 7.1-7.3): nodal bars; struts elastic (EA, else 1e4 x the stiffest cable: their axial "
             "modes appear at the top) with consistent mass and no spin, cables with their mass per length, "
             "tangent stiffness k_s/L0 + geometric stiffness of the tension; cable damping projected on the "
             "undamped modes (modal); a cable within 1e-6 of its rest length counts taut")


def mode_study(model: Tensegrity, pose: str = "home", kind: str = "multibody", bilateral: bool = False,
               time: float | None = None, hold: str | None = None, scenario: str | None = None) -> dict:
    """The modes of ``model`` at ``pose`` by the ``kind`` of model (multibody or fem), cables bilateral
    or tension-only; with ``time`` at that operating point of the ch. 8 motion instead (multibody,
    bilateral, moving with the motion or at rest there: ``hold`` dynamics, the default, or statics);
    ``scenario``: a scenario file whose motion it is instead."""
    if pose not in POSES:
        raise ModelError(f"pose must be one of {', '.join(POSES)} (got {pose!r})")
    if kind not in MODELS:
        raise ModelError(f"model must be one of {', '.join(MODELS)} (got {kind!r})")
    if time is not None:
        time = checks.positive(time, "time along the motion (s)", ModelError, zero_ok=True)
    if time is None and hold is not None:
        raise ModelError("hold chooses how an operating point of the motion is held: give its time too")
    if time is not None:
        if bilateral:
            raise ModelError("the motion's operating points use bilateral cables already (bilateral is for the "
                             "pose)")
        if kind == "fem":
            raise ModelError("the motion's operating points are for the multibody model (the FEM takes no "
                             "platforms)")
        data = _along_trajectory(model, time, hold or "dynamics", scenario)
    elif kind == "fem":
        data = _fem(model, bilateral)
    else:
        data = _multibody(model, bilateral)
    data["pose"] = data.get("pose", pose)
    data.update(_overdamped(data))
    return data


def _overdamped(d) -> dict:
    """A mode with zeta >= 1 does not oscillate: it has two decay rates omega (zeta -+ sqrt(zeta^2 - 1)),
    and its omega is no frequency anyone will see. Said apart from the oscillating modes."""
    f = np.asarray(d["frequencies_Hz"], float)
    z = np.asarray(d["damping_ratios"], float)
    over = z >= 1.0
    rates = [[float(2 * np.pi * fi * (zi - np.sqrt(zi * zi - 1))), float(2 * np.pi * fi * (zi + np.sqrt(zi * zi - 1)))]
             for fi, zi in zip(f[over], z[over])]
    return {"overdamped": over.tolist(), "overdamped_modes": [int(i) + 1 for i in np.flatnonzero(over)],
            "overdamped_decay_rates_1_s": rates}


def _fem(model, bilateral: bool) -> dict:
    for j in model.joints:
        if j.child in {p.name for p in model.platforms} and not (j.kind == "weld" and j.parent == WORLD):
            raise ModelError(f"the nodal FEM has struts and cables only, and platform {j.child!r} is not welded "
                             f"to the world: use the multibody model for {model.name}")
    note, source = "", "model"
    if any(c.rest_length is None for c in model.cables):   # as the multibody path: held by inverse statics
        op = home_rest_lengths(model, bilateral)
        model, bilateral, note, source = model.with_rest_lengths(op.rest_lengths), op.bilateral, op.note, op.source
    out = dict(fem_modes(model, bilateral=bilateral))
    L, L0 = model.cable_lengths(), np.array([c.rest_length for c in model.cables])
    at_rest_length = [i + 1 for i, (l, l0) in enumerate(zip(L, L0)) if abs(l - l0) <= TAUT_TOLERANCE * l0]
    names = [c.name for c in model.cables]
    out.update({"structure": model.name, "model": "fem", "model_description": FEM_MODEL,
                "cables": "bilateral" if bilateral else "tension-only", "bilateral": bool(bilateral),
                "rest_lengths": source, "note": note,
                "configuration": f"the model configuration as given (the FEM is not solved for equilibrium, and "
                                 f"its struts carry no prestress, as the thesis: nodal force residual "
                                 f"{out['equilibrium_residual_N']:.3g} N)",
                "slack_cables": [names.index(n) + 1 for n in out["slack_cables"]],
                "zero_tension_taut_cables": [] if bilateral else at_rest_length})
    return out


def _multibody(model, bilateral: bool) -> dict:
    op = home_rest_lengths(model, bilateral)
    modes, eq = multibody_modes(model, rest_lengths=op.rest_lengths, bilateral=op.bilateral)
    data = {"structure": model.name, "model": "multibody", "model_description": MULTIBODY_MODEL,
            "cables": "bilateral" if op.bilateral else "tension-only", "bilateral": op.bilateral,
            "rest_lengths": op.source, "note": op.note, **modes.as_dict(),
            "equilibrium_residual": eq.residual, "equilibrium_relative_residual": eq.relative_residual,
            "tensions_N": eq.tensions.tolist(),
            "slack_cables": [i + 1 for i, t in enumerate(eq.tensions) if t == 0.0]}
    # the modes belong to the static equilibrium found from the pose: say how far it is from it
    kin = Kinematics(model)
    offset = float(np.abs(kin.node_positions(eq.q) - model.positions()).max())
    data["equilibrium_node_offset_m"] = offset
    other = offset > 1e-6 * max(1.0, float(np.ptp(model.positions())))
    data["configuration"] = (f"another equilibrium: the pose is not one with these rest lengths; the static "
                             f"equilibrium found from it lies up to {offset:.3g} m away (node positions)" if other else
                             f"the static equilibrium at the pose (nodes within {offset:.2g} m)")
    if other:
        data["note"] = (data["note"] + "; " if data["note"] else "") + (
            f"the pose is not an equilibrium with these rest lengths: the static equilibrium found from it "
            f"lies up to {offset:.3g} m away (node positions), and the modes are those of that equilibrium")
    return data


def _along_trajectory(model, t: float, hold: str, scenario: str | None = None) -> dict:
    motion = scenario_motion(model, scenario)
    op = operating_point(model, t, motion, hold=hold)
    # (the diagram also has a wrench input and a body-velocity output; for the modes any body will do)
    ld = LinearizationDiagram(model, op.rest_lengths, body=model.bodies[-1], bilateral=True)
    lin = ld.linearize(op.q, op.v)
    modes = modal_analysis(lin.A, model.dof)
    held = held_pose_note(motion.trajectory, t)
    return {"structure": model.name, "model": "multibody", "model_description": MULTIBODY_MODEL,
            "pose": f"trajectory t = {t:g} s", "time_s": t, "pose_held": held,
            "hold": hold, "operating_point": op.description, "cables": "bilateral", "bilateral": True,
            "configuration": f"the trajectory's pose at t = {t:g} s, {op.description}",
            **modes.as_dict(), "tensions_N": op.tensions.tolist(), "slack_cables": [],
            "compressive_cables": [i + 1 for i, x in enumerate(op.tensions) if x < 0],
            "note": held or ""}
