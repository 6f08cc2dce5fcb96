"""tensdrake modes STRUCTURE [--pose home] [--model multibody|fem] [--bilateral] [--time T [--hold ...]]."""

from __future__ import annotations

import math

import numpy as np

from .common import CLIError, add_command, emit, load_structure, trajectory_time_note

POSES = ("home",)

# What each model counts, said with its figures: the two differ by design (see README, "Modes").
MULTIBODY_MODEL = ("multibody: Drake Linearize of the continuous plant + cables; rigid struts (solid cylinders, "
                   "spin included) and platforms on the joint tree, massless cables; each taut cable adds k_s/L0 "
                   "along itself, the geometric stiffness of its tension, and damping b_s/L0; a slack cable "
                   "adds nothing")
FEM_MODEL = ("FEM (ch. 7.1-7.3): nodal bars; struts elastic (EA, else 1e4 x the stiffest cable: their axial "
             "modes appear at the top) with consistent mass and no spin, cables with their mass per length, "
             "tangent stiffness k_s/L0 + geometric stiffness of the tension; cable damping projected on the "
             "undamped modes (modal); a cable within 1e-6 of its rest length counts taut")


def register(sub):
    p = add_command(sub, "modes", "natural frequencies (Hz) and damping ratios at a pose: Drake linearisation "
                                  "of plant + cables (multibody) or the nodal FEM", run)
    p.add_argument("--pose", default="home", help="operating pose: home (the model configuration)")
    p.add_argument("--model", default="multibody", choices=("multibody", "fem"), help="which model (default multibody)")
    p.add_argument("--bilateral", action="store_true", help="cables may push (the thesis's model)")
    p.add_argument("--time", type=float, help="time along the ch. 8 reference trajectory (s): modes at that "
                                              "operating point instead of the home pose (multibody only)")
    p.add_argument("--hold", choices=("dynamics", "statics"), default=None,
                   help="with --time: moving with the trajectory (inverse dynamics, default) or at rest there "
                        "(inverse statics); bilateral cables either way, as the thesis")


def run(args):
    if args.pose not in POSES:
        raise CLIError(f"--pose must be one of {', '.join(POSES)} (got {args.pose!r})")
    if args.time is not None and not (math.isfinite(args.time) and args.time >= 0):
        raise CLIError(f"--time must be finite and >= 0 s (got {args.time})")
    model = load_structure(args.structure)
    if args.time is None and args.hold is not None:
        raise CLIError("--hold chooses how a trajectory operating point is held: give --time too")
    if args.time is not None:
        if args.bilateral or args.pose != "home":
            raise CLIError("--time: the trajectory's operating points use bilateral cables and the trajectory's "
                           "pose; drop --bilateral / --pose")
        args.hold = args.hold or "dynamics"
        if args.model == "fem":
            raise CLIError("--time: the trajectory's operating points are for the multibody model (the FEM "
                           "takes no platforms)")
        data = _along_trajectory(model, args.time, args.hold)
    elif args.model == "fem":
        data = _fem(model, args.bilateral)
    else:
        data = _multibody(model, args.bilateral)
    data["pose"] = data.get("pose", args.pose)
    data.update(_overdamped(data))
    emit(args, data, _text)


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
    from ..fem import TAUT_TOLERANCE, fem_modes
    from ..model import WORLD
    for j in model.joints:
        if j.child in {p.name for p in model.platforms} and not (j.kind == "weld" and j.parent == WORLD):
            raise CLIError(f"--model fem: the nodal FEM has struts and cables only, and platform {j.child!r} is not "
                           f"welded to the world: use --model multibody (the default) for {model.name}")
    note, source = "", "model"
    if any(c.rest_length is None for c in model.cables):   # as the multibody path: held by inverse statics
        from tensdrake.diagrams.equilibrium import home_rest_lengths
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
    from tensdrake.diagrams.equilibrium import home_rest_lengths
    from tensdrake.diagrams.modes import multibody_modes
    op = home_rest_lengths(model, bilateral)
    modes, eq = multibody_modes(model, rest_lengths=op.rest_lengths, bilateral=op.bilateral)
    data = {"structure": model.name, "model": "multibody", "model_description": MULTIBODY_MODEL,
            "cables": "bilateral" if op.bilateral else "tension-only", "bilateral": op.bilateral,
            "rest_lengths": op.source, "note": op.note, **modes.as_dict(),
            "equilibrium_residual": eq.residual, "equilibrium_relative_residual": eq.relative_residual,
            "tensions_N": eq.tensions.tolist(),
            "slack_cables": [i + 1 for i, t in enumerate(eq.tensions) if t == 0.0]}
    # the modes belong to the static equilibrium found from the pose: say how far it is from it
    from ..kinematics import Kinematics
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


def _along_trajectory(model, t: float, hold: str) -> dict:
    from tensdrake.diagrams.linearization import LinearizationDiagram
    from tensdrake.diagrams.vibration_plants import operating_point
    from ..modal import modal_analysis
    from tensdrake.diagrams.trajectory_loads import reference_motion
    motion = reference_motion(model)   # a TrajectoryError (wrong structure) is one line on stderr
    op = operating_point(model, t, motion, hold=hold)
    # (the diagram also has a wrench input and a body-velocity output; for the modes any body will do)
    ld = LinearizationDiagram(model, op.rest_lengths, body=model.bodies[-1], bilateral=True)
    lin = ld.linearize(op.q, op.v)
    modes = modal_analysis(lin.A, model.dof)
    held = trajectory_time_note(motion.trajectory, t)
    return {"structure": model.name, "model": "multibody", "model_description": MULTIBODY_MODEL,
            "pose": f"trajectory t = {t:g} s", "time_s": t, "pose_held": held,
            "hold": hold, "operating_point": op.description, "cables": "bilateral", "bilateral": True,
            "configuration": f"the trajectory's pose at t = {t:g} s, {op.description}",
            **modes.as_dict(), "tensions_N": op.tensions.tolist(), "slack_cables": [],
            "compressive_cables": [i + 1 for i, x in enumerate(op.tensions) if x < 0],
            "note": held or ""}


def _cable_list(cables) -> str:
    return ", ".join(map(str, cables)) if cables else "none"


def _text(d) -> str:
    f = np.asarray(d["frequencies_Hz"], float)
    z = np.asarray(d["damping_ratios"], float)
    over = np.asarray(d["overdamped"], bool)
    head = f"{d['structure']} ({d['model']}, pose {d['pose']}, {d['cables']} cables): {int((~over).sum())} modes"
    if over.any():
        head += f" + {int(over.sum())} overdamped"
    if d.get("excluded_modes"):
        head += f", {d['excluded_modes']} excluded (rigid / zero stiffness)"
    lines = [head, f"  model: {d['model_description']}", f"  configuration: {d['configuration']}"]
    if d["model"] == "fem":
        lines.append(f"  slack cables (no stiffness, no damping): {_cable_list(d['slack_cables'])}"
                     + (f"; taut at zero tension (full axial stiffness): {_cable_list(d['zero_tension_taut_cables'])}"
                        if d["zero_tension_taut_cables"] else ""))
    elif not d["bilateral"]:
        lines.append(f"  slack cables at that equilibrium (no stiffness, no damping: a mode held by prestress "
                     f"alone has zeta 0): {_cable_list(d['slack_cables'])}")
    elif d.get("compressive_cables"):
        lines.append(f"  cables pushing (bilateral): {_cable_list(d['compressive_cables'])}")
    lines.append("  mode  frequency [Hz]  damping ratio")
    lines += [f"  {i + 1:4d}  {fi:14.3f}  {zi:13.4f}" for i, (fi, zi) in enumerate(zip(f, z)) if not over[i]]
    if over.any():
        lines.append("  overdamped (zeta >= 1: no oscillation, two decay rates instead of a frequency)")
        lines += [f"  {i:4d}  decay rates {a:.4g} and {b:.4g} 1/s  (zeta {z[i - 1]:.4f})"
                  for i, (a, b) in zip(d["overdamped_modes"], d["overdamped_decay_rates_1_s"])]
    lines.append("  compare: --model multibody and --model fem differ where they count different cables slack, "
                 "sit at different configurations, or (FEM) add strut axial modes")
    if d.get("note"):
        lines.append(f"  note: {d['note']}")
    return "\n".join(lines)
