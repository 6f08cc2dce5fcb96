"""tensdrake modes STRUCTURE [--pose home] [--model multibody|fem] [--bilateral] [--time T [--hold ...]]."""

from __future__ import annotations

import numpy as np

from .common import CLIError, add_command, emit, load_structure

POSES = ("home",)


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
        if not (np.isfinite(args.time) and args.time >= 0):
            raise CLIError(f"--time must be finite and >= 0 s (got {args.time})")
        emit(args, _along_trajectory(model, args.time, args.hold), _text)
        return
    if args.model == "fem":
        data = _fem(model)
        data.update({"structure": model.name, "model": "fem", "pose": args.pose})
    else:
        data = _multibody(model, args.bilateral)
        data["pose"] = args.pose
    emit(args, data, _text)


def _fem(model) -> dict:
    from ..fem import fem_modes
    out = dict(fem_modes(model))
    out.setdefault("excluded_modes", None)
    return out


def _multibody(model, bilateral: bool) -> dict:
    from diagrams.equilibrium import home_rest_lengths
    from diagrams.modes import multibody_modes
    op = home_rest_lengths(model, bilateral)
    modes, eq = multibody_modes(model, rest_lengths=op.rest_lengths, bilateral=op.bilateral)
    data = {"structure": model.name, "model": "multibody",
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
    if offset > 1e-6 * max(1.0, float(np.ptp(model.positions()))):
        data["note"] = (data["note"] + "; " if data["note"] else "") + (
            f"the pose is not an equilibrium with these rest lengths: the static equilibrium found from it "
            f"lies up to {offset:.3g} m away (node positions), and the modes are those of that equilibrium")
    return data


def _along_trajectory(model, t: float, hold: str) -> dict:
    from diagrams.linearization import LinearizationDiagram
    from diagrams.vibration_plants import operating_point
    from ..modal import modal_analysis
    op = operating_point(model, t, hold=hold)
    # (the diagram also has a wrench input and a body-velocity output; for the modes any body will do)
    ld = LinearizationDiagram(model, op.rest_lengths, body=model.bodies[-1], bilateral=True)
    lin = ld.linearize(op.q, op.v)
    modes = modal_analysis(lin.A, model.dof)
    return {"structure": model.name, "model": "multibody", "pose": f"trajectory t = {t:g} s", "time_s": t,
            "hold": hold, "operating_point": op.description, "cables": "bilateral", "bilateral": True,
            **modes.as_dict(), "tensions_N": op.tensions.tolist(),
            "compressive_cables": [i + 1 for i, x in enumerate(op.tensions) if x < 0]}


def _text(d) -> str:
    f = np.asarray(d["frequencies_Hz"], float)
    z = np.asarray(d["damping_ratios"], float)
    head = f"{d['structure']} ({d['model']}, pose {d['pose']}"
    if "cables" in d:
        head += f", {d['cables']} cables"
    head += f"): {len(f)} modes"
    if d.get("excluded_modes") is not None:
        head += f", {d['excluded_modes']} excluded (rigid / zero stiffness)"
    lines = [head] + [f"  {i + 1:3d}  {fi:10.3f} Hz   zeta {zi:.4f}" for i, (fi, zi) in enumerate(zip(f, z))]
    if d.get("note"):
        lines.append(f"  note: {d['note']}")
    return "\n".join(lines)
