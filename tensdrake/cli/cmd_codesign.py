"""tensdrake codesign STRUCTURE [--n 6] [--objective table20|hinf|damping] [--seeds 3] --out DIR: the vibration
loop designed together with its structure.

Which cables carry the piezo stacks, the IFF gains, the force sensor's high-pass corner and the prestress
level, chosen on the linear plants along the motion with the piezo's stroke, the sensor's range and
stability at every operating point as constraints (``tensdrake.codesign``, ``tensdrake.diagrams.codesign``),
then the best design run in the station under the pulse and Table 19's noise (Table 20, the IFF's
energy, the smallest tension, the saturated samples). Writes ``codesign.json`` and ``scenario.yaml``
(the closed loop: ``tensdrake simulate STRUCTURE --scenario DIR/scenario.yaml``).
"""

from __future__ import annotations

from .common import CLIError, add_command, add_output, emit, sweep_errors

OBJECTIVES = ("table20", "hinf", "damping")


def register(sub):
    p = add_command(sub, "codesign", "piezo placement, IFF gains, the sensor's high-pass and the prestress chosen "
                                     "together on the linear plants, then checked in the station (Table 20)", run)
    p.add_argument("--n", type=int, default=6, help="number of piezo cables (default 6)")
    p.add_argument("--objective", choices=OBJECTIVES, default="table20",
                   help="table20: the linear forecast of Table 20 (mean of its 24 entries, every entry kept "
                        "positive; default); hinf: the H-infinity norm w -> z over the operating points; damping: "
                        "the smallest damping ratio of the closed-loop modes below 100 Hz")
    p.add_argument("--seeds", type=int, default=3, help="noise realisations of the station check (default 3)")
    p.add_argument("--floors", default="100,125,150",
                   help="prestress floors (N) to compare, the first is the design's (default 100,125,150)")
    p.add_argument("--swap-rounds", type=int, default=1,
                   help="rounds of the swap search over placements (default 1; each round tunes ~50 placements)")
    p.add_argument("--workers", type=int, help="local processes for the sweeps (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a dask.distributed scheduler (tcp://host:8786)")
    add_output(p, "--out", directory=True, required=True,
               help="codesign.json and scenario.yaml (written complete or not at all)")


def run(args):
    import sys

    from .common import parse_floats
    if args.n < 1:
        raise CLIError(f"--n must be a positive number of cables (got {args.n})")
    if args.seeds < 1:
        raise CLIError(f"--seeds must be >= 1 (got {args.seeds})")
    if args.swap_rounds < 0:
        raise CLIError(f"--swap-rounds must be >= 0 (got {args.swap_rounds})")
    if args.workers is not None and args.scheduler is not None:
        raise CLIError("give --workers or --scheduler, not both")
    floors = parse_floats(args.floors, "--floors")
    if not floors:
        raise CLIError("--floors: give at least one prestress floor (N)")
    from tensdrake.diagrams.codesign import run_codesign
    sweep = {"scheduler": args.scheduler} if args.scheduler else {"max_workers": args.workers or None}
    say = None if args.json else (lambda text: print(text, file=sys.stderr, flush=True))
    with sweep_errors(args.scheduler, "codesign"):
        data = run_codesign(args.structure, args.n, args.objective, args.seeds, args.out, sweep, say,
                            floors=tuple(floors), swap_rounds=args.swap_rounds)
    emit(args, data, _text)


def _text(d) -> str:
    from tensdrake.diagrams.experiments.attenuation import AXES, SIGNALS
    lines = [f"{d['structure']}: loops on {', '.join(d['cable_names'])}, gain(s) "
             f"{', '.join(f'{g:.4g}' for g in d['gains'])} m/s, high-pass {d['highpass_hz']:.3g} Hz, prestress floor "
             f"{d['prestress_floor_N']:g} N (objective {d['objective']['name']}; search {d['solve_s']:.0f} s CPU)"]
    for dist in ("pulse", "noise"):
        t = d["attenuation_percent"][dist]
        lines.append(f"  Table 20, {dist} (u / u_dot / phi / phi_dot, %): " + "; ".join(
            f"{a} " + " / ".join(f"{t[a][w]:.1f}" for w in SIGNALS) for a in AXES))
        lines.append(f"    IFF energy {', '.join(f'{e:.3g}' for e in d['iff_energy_J'][dist])} J; smallest tension "
                     f"{min(d['min_tension_N'][dist]):.1f} N; saturated samples {d['stroke_saturations'][dist]}")
    for name, t in d["targets"].items():
        lines.append(f"  target {name}: {'met' if t['met'] else 'NOT met'} "
                     f"({', '.join(f'{k} {v:.3g}' for k, v in t.items() if k != 'met')})")
    for why in d["binding"]:
        lines.append(f"  {why}")
    lines.append(f"  scenario: {d['scenario']}")
    return "\n".join(lines)
