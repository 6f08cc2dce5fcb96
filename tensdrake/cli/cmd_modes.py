"""tensdrake modes STRUCTURE [--pose home] [--model multibody|fem] [--bilateral] [--time T [--hold ...]].

The study is ``tensdrake.diagrams.mode_study``; this command parses, runs it and prints."""

from __future__ import annotations

import numpy as np

from .common import add_command, emit, load_structure, scenario_structure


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
    p.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="the operating points lie on this scenario's motion (default: the chapter-8 motion)")


def run(args):
    from tensdrake.diagrams.mode_study import mode_study
    model = load_structure(args.structure)
    scenario_structure(args)
    emit(args, mode_study(model, args.pose, args.model, args.bilateral, args.time, args.hold, args.scenario), _text)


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
