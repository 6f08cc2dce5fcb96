"""tensdrake settle STRUCTURE --out FILE.yaml: the structure moved to where its own rest lengths hold it."""

from __future__ import annotations

import sys

from .common import add_command, add_output, emit, load_structure


def register(sub):
    p = add_command(sub, "settle", "the static equilibrium a structure comes to under gravity with its own rest "
                                   "lengths (or prestress), written back as a structure file", run)
    add_output(p, "--out", directory=False, suffixes=(".yaml", ".yml"), required=True, metavar="FILE.yaml",
               help="the settled structure (nodes and platforms moved, rest lengths kept)")
    p.add_argument("--bilateral", action="store_true", help="let cables push (the thesis's model)")


def run(args):
    from tensdrake.diagrams.equilibrium import settle

    from ..io import save_yaml
    model = load_structure(args.structure)
    s = settle(model, bilateral=args.bilateral)
    save_yaml(s.model, args.out)
    eq = s.equilibrium
    data = {"structure": model.name, "out": args.out, "displacement_m": s.displacement,
            "residual": eq.residual, "relative_residual": eq.relative_residual, "tolerance": s.tolerance,
            "force_scale": eq.force_scale, "iterations": eq.iterations, "tensions_N": eq.tensions.tolist(),
            "slack_cables": s.slack_cables, "bilateral": args.bilateral, "q": eq.q.tolist()}
    emit(args, data, _text)
    print(f"tensdrake settle: wrote {args.out}", file=sys.stderr)


def _text(d) -> str:
    t = d["tensions_N"]
    lines = [f"{d['structure']}: settled {d['displacement_m'] * 1e3:.4g} mm from the given positions (largest node "
             f"displacement), cables {'bilateral' if d['bilateral'] else 'tension-only'}",
             f"  equilibrium: every generalised force below {d['residual']:.3g} (N or N m), {d['relative_residual']:.2g} "
             f"of the force scale {d['force_scale']:.3g} (tolerance {d['tolerance']:g})",
             f"  tensions {min(t):.4g} .. {max(t):.4g} N"
             + (f"; slack cables {', '.join(map(str, d['slack_cables']))}" if d["slack_cables"] else ""),
             f"  written: {d['out']} (analyse it with `tensdrake statics {d['out']}`)"]
    return "\n".join(lines)
