"""``tensdrake experiment faults``: the fault campaign (tensdrake.diagrams.experiments.faults)."""

from __future__ import annotations

import math

from .common import CLIError, add_output, emit, sweep_errors, warn


def register_faults(sub):
    p = sub.add_parser("faults", help="every single-cable snap and six sensor/piezo faults, judged against the "
                                      "undisturbed run: kept (pose, slack cables, energy), worst tracking error, "
                                      "the scenarios side by side",
                       description="The fault campaign: one station run per fault (every cable snapping; with a "
                                   "vibration loop, a loop cable's force sensor stuck/zero/noisy, its piezo dead or "
                                   "saturated at either limit), each acting from --fault-time on, each judged "
                                   "against the undisturbed run of the same scenario: its nodes' positions, its "
                                   "cables' tensions and its kinetic energy (see docs/guide/faults.md)")
    p.add_argument("--preset", default=None,
                   help="a station preset (thesis-ctc: bilateral cables, the CTC in feedback on 12 cables; physical: "
                        "tension-only prestressed manipulator; thesis, thesis-ctc-unlimited, ...) or both = thesis-ctc "
                        "and physical side by side (the default without --scenario)")
    p.add_argument("--scenario", metavar="FILE.yaml", action="append", default=None,
                   help="a scenario file (any structure; repeat for several side by side)")
    p.add_argument("--duration", type=float,
                   help="simulated time per run, s (default: the scenario's; the presets': 1.5 s, the whole motion, "
                        "which starts at 0.5 s)")
    p.add_argument("--fault-time", type=float, default=0.1, help="when every fault starts, s (default 0.1)")
    p.add_argument("--cable", type=int, default=None,
                   help="the loop cable whose sensor/piezo fails (default: the scenario's first loop cable)")
    p.add_argument("--gain", type=float, help="loop gain g, m/s (default: the scenario's)")
    p.add_argument("--pose-limit", type=float, default=None, metavar="M",
                   help="largest node displacement from the undisturbed run that still counts as kept, m "
                        "(default 0.02)")
    p.add_argument("--pose-limit-deg", type=float, default=None, metavar="DEG",
                   help="largest rotation of a free body from the undisturbed run that still counts as kept, deg "
                        "(default 10)")
    p.add_argument("--only", metavar="CASES",
                   help="comma-separated cases to run besides the baseline (always run: the verdicts are judged "
                        "against it): snap-K, sensor-stuck, sensor-zero, sensor-noisy, piezo-dead, piezo-upper, "
                        "piezo-lower (default: all)")
    p.add_argument("--workers", type=int, help="local processes (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a dask.distributed scheduler (tcp://host:8786) to run on")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_output(p, "--out", directory=True, required=True,
               help="results, written complete or not at all: faults.json, faults.md, the scenario files")
    p.add_argument("--json", action="store_true", help="print the figures as JSON on stdout")
    p.set_defaults(func=run_faults)


def _scenarios(args) -> list[str]:
    from tensdrake.diagrams.experiments import faults as fx
    if args.preset and args.scenario:
        raise CLIError("give --preset or --scenario, not both")
    for f in args.scenario or []:
        if not f.lower().endswith((".yaml", ".yml")):
            raise CLIError(f"--scenario: expected a .yaml file, got {f!r}")
    if args.scenario:
        return list(args.scenario)
    return list(fx.PRESETS) if args.preset in (None, "both") else [args.preset]


def run_faults(args):
    from tensdrake.diagrams.experiments import faults as fx
    limits = {}
    for flag, v, key in (("--pose-limit", args.pose_limit, "pose_limit_m"),
                         ("--pose-limit-deg", args.pose_limit_deg, "pose_limit_deg")):
        if v is not None:
            if not (math.isfinite(v) and v > 0):
                raise CLIError(f"{flag}: a positive limit, got {v}")
            limits[key] = float(v)
    presets = _scenarios(args)
    only = [c.strip() for c in args.only.split(",") if c.strip()] if args.only else None
    with sweep_errors(args.scheduler, "campaign"):
        result = fx.experiment(presets, args.duration, args.fault_time, args.cable, only, args.gain,
                               scheduler=args.scheduler, max_workers=args.workers, progress=not args.no_progress,
                               **limits)
    try:
        data = fx.write(result, args.out)
    except OSError as e:
        raise CLIError(f"cannot write the results: {e}") from None
    emit(args, data, _text)
    for w in data["warnings"]:
        warn("experiment faults", w)


def _text(d) -> str:
    s = d["settings"]
    kept = {p: sum(r["kept"] for r in d["faults"] if r["preset"] == p) for p in s["presets"]}
    runs = {p: sum(r["preset"] == p for r in d["faults"]) for p in s["presets"]}
    from tensdrake.diagrams.experiments.faults import table
    cables = {p: c for p, c in s["loop_cable"].items() if c is not None}
    loops = ", ".join(f"{c} ({p})" if len(s["presets"]) > 1 else str(c) for p, c in cables.items())
    lengths = sorted(set(s["duration_s"].values()))
    per_run = (f"{lengths[0]:g} s" if len(lengths) == 1 else
               ", ".join(f"{p} {d:g} s" for p, d in s["duration_s"].items()))
    head = (f"fault campaign: {per_run} per run, faults from {s['fault_time_s']:g} s"
            + (f", device faults on loop cable {loops}" if loops else "")
            + f"; judged against the undisturbed run (moved at most {1e3 * s['pose_limit_m']:g} mm / "
              f"{s['pose_limit_deg']:g} deg, no cable left slack, no energy growth); kept: "
            + ", ".join(f"{p} {kept[p]}/{runs[p]}" for p in s["presets"]))
    return head + "\n" + table(d["faults"]) + f"files: {', '.join(d['files'].values())}"
