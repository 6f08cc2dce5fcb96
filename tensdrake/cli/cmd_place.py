"""tensdrake place STRUCTURE --criterion sensitivity|degc|dego|debi --n N|all [--solver exact|ga|brute] ...

Optimal cables for actuators / sensors: the balanced sensitivity of ch. 6 (eq. 6.6) or the Gramian
criteria of ch. 7.4 (DEGC, DEGO, the balanced criterion), over the operating points. Prints the chosen
cables (thesis labels, 1-based numbers), the objective, the least controllable/observable mode and the
solve time; ``--n all`` gives one record per n (a JSON list with --json). A structure with a free
platform, which the nodal FEM refuses, is placed through the multibody linearisation
(``tensdrake.diagrams.placement_data``), with the same output keys: manipulator-prestressed at its home
(its own rest lengths), the thesis's manipulator at poses of the ch. 8 motion held by inverse statics
(``--bilateral``: its cables push). ``--judge LIST`` rates a given placement (value, worst-reached mode,
rank among all placements of its size). The study is ``tensdrake.diagrams.placement_study``; this command
parses, runs it and prints.
"""

from __future__ import annotations

from .common import CLIError, add_command, add_output, cable_numbers, emit, load_structure

# tensdrake.diagrams.placement_study's, spelled here so that --help needs no Drake import
CRITERIA = ("sensitivity", "degc", "dego", "debi")
MAX_ROUNDS = 8


def register(sub):
    p = add_command(sub, "place", "optimal actuator / sensor cables: balanced sensitivity (ch. 6) or DEGC / DEGO / "
                                  "balanced Gramian criterion (ch. 7.4), solved exactly with a proof", run)
    p.add_argument("--criterion", required=True, choices=CRITERIA, help="objective to maximise")
    p.add_argument("--n", required=True, help="number of cables to place, or 'all' (every n)")
    p.add_argument("--solver", default="exact", choices=("exact", "ga", "brute"),
                   help="exact (MILP with proof, default), ga (thesis Table 13), brute (enumeration)")
    p.add_argument("--engine", default="auto", choices=("auto", "bnb", "highs", "enumerate"),
                   help="exact solver: auto (enumeration when small, Drake's MixedIntegerBranchAndBound up to 40 "
                        "cables, HiGHS beyond), bnb, highs (scipy HiGHS), enumerate")
    p.add_argument("--ops", type=int, default=None,
                   help="tower: number of operating points along the spiral (7 = the thesis's snapshots, default; "
                        "0 = the published geometry); a free-platform structure held by inverse statics (the "
                        "thesis's manipulator): instants of the ch. 8 motion, evenly spaced (5 = the thesis's "
                        "operating times 0, T/4, T/2, 3T/4, T, default; 1 = home); other structures: 1")
    p.add_argument("--op-model", default="plate", choices=("plate", "thesis"),
                   help="tower operating points: with the top plate held by the drive (default) or the thesis's "
                        "plate-less 18-DOF FEM")
    p.add_argument("--multi-op", default="text", choices=("text", "files"),
                   help="several operating points: eq. 7.26 as printed (text) or the mean of per-point ratios "
                        "(the author's files)")
    p.add_argument("--per-mode", action="store_true",
                   help="the thesis's per-mode criterion in the eigensolver's basis (default: repeated modes as "
                        "one subspace, basis-free)")
    p.add_argument("--bilateral", action="store_true",
                   help="cables may push (the thesis's model; the thesis's manipulator needs it: tension-only "
                        "cables cannot hold its poses)")
    p.add_argument("--judge", metavar="LIST",
                   help="also rate this placement (cable numbers or names, e.g. 7,8,9,10,11,12): its criterion "
                        "value, the mode it reaches worst and its rank among all placements of its size")
    p.add_argument("--table", default="computed",
                   help="sensitivity: response table computed (S3 statics, default), thesis, or a CSV FILE")
    p.add_argument("--seed", type=int, default=0, help="GA seed")
    p.add_argument("--time-limit", type=float, default=None,
                   help="exact solver: stop after this many seconds (the result then says it is not proven; "
                        "a single Drake B&B run is not interrupted)")
    p.add_argument("--workers", type=int, default=None,
                   help="vibration criteria: solve the sizes in parallel on this many local processes (sweep runner)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="vibration criteria: solve the sizes on a dask.distributed scheduler (tcp://host:port)")
    add_output(p, "--plot", directory=False, suffixes=(".png", ".pdf", ".svg"), metavar="FILE.png",
               help="save a figure (PNG, PDF or SVG): the curves for --n all, else the chosen cables on the structure")
    p.add_argument("--iterate", action="store_true",
                   help="a structure placed through the multibody model (a free platform): move the piezo stacks to "
                        "the choice and place again on the moved structure, until the choice repeats (at most "
                        f"{MAX_ROUNDS} rounds); the record is the last round's, with every round under 'iterations'")


def _n(text: str):
    if text == "all":
        return "all"
    try:
        n = int(text)
    except ValueError:
        raise CLIError(f"--n must be a positive integer or 'all' (got {text!r})") from None
    if n < 1:
        raise CLIError(f"--n must be a positive integer or 'all' (got {text!r})")
    return n


def run(args):
    from tensdrake.diagrams.placement_study import PlacementStudy, run_placement
    model = load_structure(args.structure)
    st = PlacementStudy(
        criterion=args.criterion, n=_n(args.n), solver=args.solver, engine=args.engine, ops=args.ops,
        op_model=args.op_model, multi_op=args.multi_op, per_mode=args.per_mode, bilateral=args.bilateral,
        judge=tuple(cable_numbers(model, args.judge, "--judge")) if args.judge else (), table=args.table,
        seed=args.seed, time_limit=args.time_limit, workers=args.workers, scheduler=args.scheduler,
        iterate=args.iterate, plot=args.plot)
    emit(args, run_placement(model, st), _text)


def _text(out) -> str:
    records = out if isinstance(out, list) else [out]
    r0 = records[0]
    lines = [f"{r0['structure']}: {r0['criterion']} placement, solver {r0['solver']}"]
    if r0.get("left_out"):
        lines.append("  left out (no motion changes their length): "
                     + "; ".join(f"{c} ({why})" for c, why in r0["left_out"].items()))
    for r in records:
        proof = "proven optimal" if r["proven_optimal"] else ("not proven" if r["gap"] is None
                                                              else f"gap <= {r['gap']:.3g}")
        lm = r.get("least_mode")
        least = f"; least reached mode {lm['index']} ({lm['frequency_Hz']:.4g} Hz)" if lm else ""
        lines.append(f"  n = {r['n']:3d}: {', '.join(r['cables'])}  objective {r['objective']:.6g} ({proof}, "
                     f"{r['solve_s']:.3g} s){least}")
        for k, it in enumerate(r.get("iterations", [])):
            lines.append(f"    round {k + 1}: stacks on {', '.join(it['piezo_cables'])} -> {', '.join(it['cables'])} "
                         f"(objective {it['objective']:.6g})")
        if "self_consistent" in r:
            lines.append(f"    {r['self_consistent']} after {len(r['iterations'])} round(s)")
    if r0.get("judged"):
        j = r0["judged"]
        rank = f"rank {j['rank']} of {j['placements']}" if j["rank"] is not None else f"{j['placements']} placements"
        lines.append(f"  judged: {', '.join(j['cables'])}  objective {j['objective']:.6g} ({rank}); least reached "
                     f"mode {j['least_mode']['index']} ({j['least_mode']['frequency_Hz']:.4g} Hz)")
    return "\n".join(lines)
