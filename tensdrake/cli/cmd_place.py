"""tensdrake place STRUCTURE --criterion sensitivity|degc|dego|debi --n N|all [--solver exact|ga|brute] ...

Optimal cables for actuators / sensors: the balanced sensitivity of ch. 6 (eq. 6.6) or the Gramian
criteria of ch. 7.4 (DEGC, DEGO, the balanced criterion), over the operating points. Prints the chosen
cables (thesis labels, 1-based numbers), the objective, the least controllable/observable mode and the
solve time; ``--n all`` gives one record per n (a JSON list with --json). A structure with a free
platform, which the nodal FEM refuses, is placed through the multibody linearisation
(``tensdrake.diagrams.placement_data``), with the same output keys: manipulator-prestressed at its home
(its own rest lengths), the thesis's manipulator at poses of the ch. 8 motion held by inverse statics
(``--bilateral``: its cables push). ``--judge LIST`` rates a given placement (value, worst-reached mode,
rank among all placements of its size).
"""

from __future__ import annotations

from ..io import atomic_write
from .common import CLIError, add_command, add_output, cable_numbers, emit, load_structure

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
    from .. import placement
    from ..placement import sensitivity, study

    n = _n(args.n)
    if args.time_limit is not None and not args.time_limit > 0:
        raise CLIError(f"--time-limit must be positive (got {args.time_limit})")
    if args.criterion == "sensitivity" and (args.ops is not None or args.per_mode or args.multi_op != "text"):
        raise CLIError("--ops, --per-mode and --multi-op belong to the vibration criteria (degc, dego, debi)")
    if args.workers is not None and args.workers < 1:
        raise CLIError(f"--workers must be >= 1 (got {args.workers})")
    if args.workers is not None and args.scheduler is not None:
        raise CLIError("give --workers or --scheduler, not both")
    sweep = ({"max_workers": args.workers} if args.workers else {"scheduler": args.scheduler} if args.scheduler
             else None)
    if sweep is not None and args.criterion == "sensitivity":
        raise CLIError("--workers / --scheduler parallelise the vibration criteria (degc, dego, debi)")
    if args.judge and args.criterion == "sensitivity":
        raise CLIError("--judge rates a placement by a vibration criterion (degc, dego, debi)")
    if args.iterate and (args.criterion == "sensitivity" or n == "all"):
        raise CLIError("--iterate re-places one size (--n N) with a vibration criterion (degc, dego, debi)")
    model = load_structure(args.structure)
    if args.iterate:
        from tensdrake.diagrams.placement_data import free_platforms
        if not free_platforms(model):
            raise CLIError(f"--iterate: {model.name} is placed by the nodal FEM, whose cables have no piezo stacks "
                           f"to move; it applies to a free-platform structure (the multibody route)")
    kw = dict(seed=args.seed) if args.solver == "ga" else {}
    if args.solver == "exact":
        kw.update(engine=args.engine, time_limit=args.time_limit)
    settings = {"structure": model.name, "criterion": args.criterion, "solver": args.solver}
    if args.criterion == "sensitivity":
        table = placement.sensitivity_table(model, args.table)
        obj = sensitivity.sensitivity_objective(table)
        if n != "all" and n > obj.n_vars:
            raise CLIError(f"--n {n}: {model.name} has {obj.n_vars} cables")
        records = study.sensitivity_study(obj, n, args.solver, **kw)
        settings.update(table=table.source, table_settings=table.settings, weights="Table 11")
        positions = None
        extra = {}
    else:
        ops, notes = _operating_points(model, args)
        ops, fixed = placement.without_fixed_cables(model, ops)
        if fixed:
            notes = dict(notes, left_out={model.cables[k - 1].name: why for k, why in fixed.items()})
        N = len(ops[0].candidates)
        if n != "all" and n > N:
            raise CLIError(f"--n {n}: {model.name} has {N} cables" + (" that a motion lengthens" if fixed else ""))
        res = study.vibration_study(ops, args.criterion, n, args.solver, basis_free=not args.per_mode,
                                    multi_op=args.multi_op, sweep=sweep, **kw)
        if args.iterate:
            res = _iterate(model, args, n, res, kw)
            ops = res.pop("data")
        records = res["records"]
        settings.update(basis_free=not args.per_mode, multi_op=args.multi_op, **notes)
        if args.judge:
            judged = study.judge_placement(ops, args.criterion, cable_numbers(model, args.judge, "--judge"),
                                           basis_free=not args.per_mode, multi_op=args.multi_op)
            for r in records:
                r["judged"] = judged
        extra = {k: res[k] for k in ("modes", "frequencies_Hz", "dropped_modes")}
        positions = ops[0].positions
    for r in records:
        r.update(settings)
        r.update(extra)
    if args.plot:
        _plot(args, model, records, positions, res if args.criterion != "sensitivity" else None)
    out = records if n == "all" else records[0]
    emit(args, out, _text)


def _operating_points(model, args):
    """The FEM's operating points, or for a free platform (which the nodal FEM refuses) the multibody
    linearisation (tensdrake.diagrams.placement_data: same M, K, J = dL/dtheta and gains): at the home a
    model's own rest lengths hold, or at poses of the motion held by inverse statics."""
    from .. import placement
    from tensdrake.diagrams.placement_data import free_platforms, multibody_placement_data

    if not free_platforms(model):
        return placement.vibration_operating_points(model, args.ops, args.op_model, args.bilateral)
    if args.op_model != "plate":
        raise CLIError(f"{model.name}: --op-model belongs to the ch. 7 tower")
    return multibody_placement_data(model, args.ops, args.bilateral)


def _iterate(model, args, n, first, kw) -> dict:
    """--iterate: rounds of placement on the structure with the stacks moved to the last choice."""
    from tensdrake.diagrams.placement_data import self_consistent_placement
    from ..placement import study
    last = {}

    def place(data):
        # round 1 is the placement already solved on the model as it is
        res = first if not last else study.vibration_study(data, args.criterion, n, args.solver,
                                                           basis_free=not args.per_mode, multi_op=args.multi_op, **kw)
        last.update(res=res, data=data)
        return res["records"][0]["cable_numbers"], res["records"][0]
    rounds, status = self_consistent_placement(model, place, MAX_ROUNDS, args.ops, args.bilateral)
    names = [c.name for c in model.cables]
    res = dict(last["res"], data=last["data"])
    res["records"][0].update(
        self_consistent=status,
        iterations=[{"piezo_cables": [names[k - 1] for k in r["piezo_cables"]],
                     "cables": r["record"]["cables"], "cable_numbers": r["chosen"],
                     "objective": r["record"]["objective"]} for r in rounds])
    return res


def _plot(args, model, records, positions, res):
    import matplotlib
    matplotlib.use("Agg")
    from ..placement import plots

    if args.n == "all":
        fig = (plots.sensitivity_figure(records) if res is None else
               plots.vibration_figure(res, f"{model.name}: {args.criterion.upper()} over {len(res['operating_points'])} "
                                           f"operating point(s)"))
    else:
        fig = plots.placement_figure(model, records, positions, f"{model.name}: best {args.criterion} placement")
    try:
        with atomic_write(args.plot, "wb") as f:     # complete or not at all
            fig.savefig(f, format=args.plot.rsplit(".", 1)[-1].lower(), dpi=120)
    except OSError as e:
        raise CLIError(f"--plot {args.plot}: cannot write it ({e.strerror or e})") from None


def _text(out) -> str:
    records = out if isinstance(out, list) else [out]
    r0 = records[0]
    lines = [f"{r0['structure']}: {r0['criterion']} placement, solver {r0['solver']}"]
    if r0.get("left_out"):
        lines.append(f"  left out (no motion changes their length): "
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
