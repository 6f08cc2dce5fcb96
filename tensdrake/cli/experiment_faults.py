"""``tensdrake experiment faults``: the fault campaign (tensdrake.diagrams.experiments.faults)."""

from __future__ import annotations

from .common import CLIError, add_output, emit, sweep_errors, warn


def register_faults(sub):
    p = sub.add_parser("faults", help="every single-cable snap and six sensor/piezo faults: kept pose, worst "
                                      "tracking error, IFF stable, the presets side by side",
                       description="The fault campaign: one station run per fault (every cable snapping, a loop "
                                   "cable's force sensor stuck/zero/noisy, its piezo dead or saturated at either "
                                   "limit), each acting from --fault-time on; the verdicts are the equilibrium "
                                   "monitor's (see diagrams/experiments/faults.py)")
    p.add_argument("--preset", default="both",
                   help="a station preset (thesis: bilateral cables; physical: tension-only prestressed manipulator; "
                        "thesis-unlimited, ...) or both = thesis and physical side by side (default)")
    p.add_argument("--duration", type=float,
                   help="simulated time per run, s (default: the preset's, 1.5 s: the whole motion, which starts at "
                        "0.5 s)")
    p.add_argument("--fault-time", type=float, default=0.1, help="when every fault starts, s (default 0.1)")
    p.add_argument("--cable", type=int, default=7, help="the loop cable whose sensor/piezo fails (default 7)")
    p.add_argument("--gain", type=float, help="IFF gain g, m/s (default: the preset's 70)")
    p.add_argument("--only", metavar="CASES",
                   help="comma-separated cases to run: baseline, snap-K, sensor-stuck, sensor-zero, sensor-noisy, "
                        "piezo-dead, piezo-upper, piezo-lower (default: all)")
    p.add_argument("--workers", type=int, help="local processes (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a dask.distributed scheduler (tcp://host:8786) to run on")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_output(p, "--out", directory=True, required=True,
               help="results, written complete or not at all: faults.json, faults.md, the scenario files")
    p.add_argument("--json", action="store_true", help="print the figures as JSON on stdout")
    p.set_defaults(func=run_faults)


def run_faults(args):
    from tensdrake.diagrams.experiments import faults as fx
    presets = list(fx.PRESETS) if args.preset == "both" else [args.preset]
    only = [c.strip() for c in args.only.split(",") if c.strip()] if args.only else None
    with sweep_errors(args.scheduler, "campaign"):
        result = fx.experiment(presets, args.duration, args.fault_time, args.cable, only, args.gain,
                               scheduler=args.scheduler, max_workers=args.workers, progress=not args.no_progress)
    try:
        data = fx.write(result, args.out)
    except OSError as e:
        raise CLIError(f"cannot write the results: {e}") from None
    emit(args, data, _text)
    for w in data["warnings"]:
        warn("experiment faults", w)


def _text(d) -> str:
    s = d["settings"]
    kept = {p: sum(r["kept_pose"] for r in d["faults"] if r["preset"] == p) for p in s["presets"]}
    runs = {p: sum(r["preset"] == p for r in d["faults"]) for p in s["presets"]}
    from tensdrake.diagrams.experiments.faults import table
    lengths = sorted(set(s["duration_s"].values()))
    per_run = (f"{lengths[0]:g} s" if len(lengths) == 1 else
               ", ".join(f"{p} {d:g} s" for p, d in s["duration_s"].items()))
    head = (f"fault campaign: {per_run} per run, faults from {s['fault_time_s']:g} s, loop cable "
            f"{s['loop_cable']}; kept pose: " + ", ".join(f"{p} {kept[p]}/{runs[p]}" for p in s["presets"]))
    return head + "\n" + table(d["faults"]) + f"files: {', '.join(d['files'].values())}"
