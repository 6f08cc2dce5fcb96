"""tensdrake formfind STRUCTURE --out FILE.yaml [--densities GROUP=Q,...] [--prestress N]: the shape in which a
structure's connectivity holds a self-stress (force density method), written as a structure file."""

from __future__ import annotations

import sys

from .common import CLIError, add_command, add_output, emit, load_structure


def register(sub):
    p = add_command(sub, "formfind", "form finding of a structure's connectivity by the force density method: the "
                                     "shape in which given force densities are in equilibrium, nodes fixed to the "
                                     "ground held; written with its cables' prestress", run)
    add_output(p, "--out", directory=False, suffixes=(".yaml", ".yml"), required=True, metavar="FILE.yaml",
               help="the form-found structure (nodes moved, cables prestressed)")
    p.add_argument("--densities", metavar="NAME=Q,...",
                   help="force densities q (N/m; cables > 0, struts < 0) by element name or group (a cable's group "
                        "or its first word, 'strut' for every strut), e.g. strut=-1,top=0.577,vertical=1; elements "
                        "not named keep the structure's own (its cables' tensions and struts' forces over their lengths)")
    p.add_argument("--prestress", type=float, default=None, metavar="N",
                   help="scale the densities so that the largest strut compression is N newtons")


def _densities(text: str | None) -> dict:
    out = {}
    for item in filter(None, (t.strip() for t in (text or "").split(","))):
        k, eq, v = (x.strip() for x in item.partition("="))
        try:
            if not eq or not k:
                raise ValueError
            out[k] = float(v)
        except ValueError:
            raise CLIError(f"--densities: {item!r} is not NAME=Q (a name or group and a force density in N/m)") from None
    return out


def run(args):
    from ..formfinding import SHAPE_RTOL, form_find
    from ..io import save_yaml
    model = load_structure(args.structure)
    r = form_find(model, _densities(args.densities), args.prestress)
    save_yaml(r.model, args.out)
    data = {"structure": model.name, "out": args.out, "displacement_m": r.displacement, "residual_N": r.residual,
            "tolerance": SHAPE_RTOL, "force_densities": r.force_densities, "forces_N": r.forces}
    emit(args, data, _text)
    print(f"tensdrake formfind: wrote {args.out}", file=sys.stderr)


def _text(d) -> str:
    f = d["forces_N"]
    lines = [f"{d['structure']}: form-found, nodes moved up to {1e3 * d['displacement_m']:.4g} mm; the free nodes in "
             f"equilibrium to {d['residual_N']:.3g} N (pin-jointed, gravity left out: `tensdrake settle` adds its sag)",
             f"  {'element':10s} {'q [N/m]':>12s} {'force [N]':>12s}"]
    lines += [f"  {k:10s} {d['force_densities'][k]:12.5g} {v:12.5g}" for k, v in f.items()]
    lines.append(f"  written: {d['out']}")
    return "\n".join(lines)
