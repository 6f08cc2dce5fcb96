"""tensdrake experiment SUBCOMMAND: the chapter-8 experiments that run the station many times.

Each experiment is one function ``register_<name>(sub)`` that adds its parser to ``sub`` (and sets
``func``), listed in ``SUBCOMMANDS``: another experiment (``faults``) adds its function and one entry
there, nothing else. The experiments' code lives in ``diagrams/experiments/`` (imported lazily).
"""

from __future__ import annotations

from .common import CLIError, add_output, cable_numbers, emit, sweep_errors, warn
from .experiment_faults import register_faults


def register(sub):
    p = sub.add_parser("experiment", help="the chapter-8 experiments over many station runs (attenuation, faults)",
                       description="the chapter-8 experiments over many station runs")
    inner = p.add_subparsers(dest="experiment", metavar="EXPERIMENT", parser_class=type(p))
    inner.required = True
    for reg in SUBCOMMANDS:
        reg(inner)


def register_attenuation(sub):
    p = sub.add_parser("attenuation", help="Table 20: open vs closed loop along the ch. 8 motion under noise or the "
                                           "force pulse, over noise seeds, both presets",
                       description="Table 20 (thesis ch. 8.3): the relative average power attenuation (eq. 8.5) of the "
                                   "top platform's deviations (eq. 8.4), CTC alone against CTC + IFF")
    p.add_argument("--disturbance", choices=["noise", "pulse", "scenario"], default=None,
                   help="noise: Table 19's white noise on the top platform and the base; pulse: the 148 N force pulse; "
                        "scenario: the --scenario file's own top wrench, sized for its structure (the default with "
                        "--scenario)")
    p.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="a scenario file (any structure): its closed loop against the same without its loop law, "
                        "the performance output its disturbed body's (default: the top platform's)")
    p.add_argument("--preset", default="thesis",
                   help="the station preset (thesis: the author's set-up, the CTC's rest lengths replayed open loop on "
                        "all 18 cables, no stroke limit; thesis-ctc / thesis-ctc-unlimited: the CTC in feedback on 12 "
                        "cables, with / without the piezo's +-60 um; physical: tension-only prestressed manipulator, "
                        "stroke and sensor ranges; physical-codesign: the same with the co-designed loop, `tensdrake codesign`), "
                        "or 'both' (thesis and physical side by side)")
    p.add_argument("--reference", choices=["shared", "shared-closed", "per-loop"], default="shared",
                   help="the undisturbed run each deviation (eq. 8.4) is taken from: shared (default, the author's "
                        "post-processing: one run, here the open loop's), shared-closed (the closed loop's), per-loop "
                        "(each loop's own); the JSON holds all three (by_reference)")
    p.add_argument("--window", choices=["thesis", "onset"], default="thesis",
                   help="thesis (default, the author's): the noise over the motion, t > 0.5 s; onset: from the noise's "
                        "onset, 0.1 s. The pulse is measured after its falling edge either way")
    p.add_argument("--pulse-direction", choices=["x", "y", "z", "xyz", "all-six"], default=None,
                   help="the pulse's 148 N along +x, +y, +z or (1, 1, 1), or all-six: 148 on each of Fx .. Tz (Simulink's "
                        "scalar expansion of the author's one pulse signal); default all-six with --preset thesis, "
                        "else x")
    p.add_argument("--top-filter", action="store_true",
                   help="the top wrench through the same second-order input filter as the base motion (tau = 1 ms): "
                        "a reading of the author's model, whose input converters may filter the force too")
    p.add_argument("--gain", type=float, help="IFF gain g (m/s; default: the preset's, 70 as the thesis ran)")
    p.add_argument("--loop-cables", metavar="LIST",
                   help="IFF on these cables: numbers, ranges (7-12) or names (e.g. a `tensdrake place` result): the piezo stacks are "
                        "moved there, every cable keeping its home tension (scenario piezo_cables; a prestressed "
                        "structure such as the physical preset's), in both the open and the closed loop "
                        "(default: the preset's loop cables)")
    p.add_argument("--seeds", type=int, default=3, help="noise realisations (default 3; the pulse needs one)")
    p.add_argument("--duration", type=float, help="simulated time per run, s (default: the preset's 1.5 s)")
    p.add_argument("--workers", type=int, help="local processes (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a dask.distributed scheduler (tcp://host:8786) to run on")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_output(p, "--out", directory=True, required=True,
               help="results (written complete or not at all): attenuation.json, plots, scenario files, time series")
    p.add_argument("--json", action="store_true", help="print the figures as JSON on stdout")
    p.set_defaults(func=run_attenuation)


SUBCOMMANDS = [register_attenuation, register_faults]


def run_attenuation(args):
    from pathlib import Path

    from tensdrake.diagrams.experiments import attenuation as at
    if args.scenario:
        if args.preset != "thesis":
            raise CLIError("give --preset or --scenario, not both")
        if not args.scenario.lower().endswith((".yaml", ".yml")):
            raise CLIError(f"--scenario: expected a .yaml file, got {args.scenario!r}")
        args.disturbance = args.disturbance or "scenario"
    elif args.disturbance in (None, "scenario"):
        raise CLIError("--disturbance: noise or pulse (scenario: the disturbance of a --scenario file)")
    presets = ["thesis", "physical"] if args.preset == "both" else [args.scenario or args.preset]
    if args.loop_cables and len(presets) > 1:
        raise CLIError("--loop-cables: name one preset (the cables are those of its structure), not 'both'")
    loop = _loop_cables(args.loop_cables, presets[0]) if args.loop_cables else None
    out = {p: (Path(args.out) / p if len(presets) > 1 else Path(args.out)) for p in presets}
    computed = {}
    for preset in presets:          # every preset computed before anything is written
        with sweep_errors(args.scheduler, "experiment"):
            computed[out[preset]] = at.experiment(args.disturbance, preset, args.gain, args.seeds, args.duration,
                                                  scheduler=args.scheduler, max_workers=args.workers,
                                                  progress=not (args.json or args.no_progress), loop_cables=loop,
                                                  reference=args.reference, window=args.window,
                                                  pulse_direction=args.pulse_direction,
                                                  top_filter_tau=1e-3 if args.top_filter else 0.0)
    written = at.write_many(computed)
    results = {p: written[out[p]] for p in presets}
    data = dict(results[presets[0]]) if len(presets) == 1 else {
        "disturbance": args.disturbance, "presets": results,
        "attenuation_percent": {p: results[p]["attenuation_percent"] for p in presets}}
    data["out"] = str(args.out)
    emit(args, data, lambda d: _text(results, args.disturbance))
    for preset in presets:
        for w in results[preset]["warnings"]:
            warn("experiment attenuation", w if len(presets) == 1 else f"{preset}: {w}")


def _loop_cables(text: str, preset: str) -> list[int]:
    from tensdrake.diagrams.scenario import load_scenario, preset_names

    from .. import catalog
    if preset not in preset_names() and not preset.lower().endswith((".yaml", ".yml")):
        raise CLIError(f"--preset: one of {', '.join(preset_names())} or both (got {preset!r})")
    model = catalog.load(load_scenario(preset).structure)
    return cable_numbers(model, text, "--loop-cables")


def _text(results, disturbance):
    from tensdrake.diagrams.experiments.attenuation import AXES, SIGNALS
    heads = {"u": "du", "u_dot": "du/dt", "phi": "dphi", "phi_dot": "dphi/dt"}
    lines = [f"Table 20, {disturbance}: relative average power attenuation (%)"]
    for preset, r in results.items():
        spread, thesis = r["seeds"] > 1, r["thesis_percent"]
        kind = "" if preset.lower().endswith((".yaml", ".yml")) else "preset "
        lines.append(f"  {kind}{preset}: {r['seeds']} seed{'s' if r['seeds'] > 1 else ''}"
                     f"{' (mean +- spread)' if spread else ''}, window from {r['window_from_s']:g} s ({r['window']}), "
                     f"deviations from the {r['reference']} undisturbed run(s)"
                     f"{', pulse ' + r['pulse_direction'] if r['pulse_direction'] else ''}, "
                     f"{r['duration_s']:g} s runs, IFF gain {', '.join(f'{g:g}' for g in r['gains_m_per_s'])} m/s "
                     f"on cables {', '.join(map(str, r['loop_cables']))}"
                     f"{' (piezo stacks moved there)' if r['piezo_cables_moved'] else ''}"
                     f"{'; the thesis in brackets' if thesis else ''}")
        if not r["valid"]:
            left = ", ".join(f"{name} at {t:.3g} s" for name, t in r["collapsed_runs"].items())
            lines.append(f"    NOT VALID: runs left the reference by more than {1e3 * r['collapse_threshold_m']:g} mm "
                         f"({left}); what follows measures a collapsed structure")
        width = 9 + (7 if spread else 0) + (8 if thesis else 0)
        lines.append("    " + "".join(f"{heads[w]:>{width}s}" for w in SIGNALS))
        for a in AXES:
            row = r["attenuation_percent"][a]
            cells = "".join((f"{row[w]:9.1f}" + (f" +-{row['spread'][w]:4.1f}" if spread else "")
                             if row[w] is not None else f"{'-':>{9 + (7 if spread else 0)}s}")
                            + (f" ({thesis[a][w]:5.1f})" if thesis else "") for w in SIGNALS)
            lines.append(f"  {a} {cells}")
        yaw_first = (r.get("phi_as_yaw_pitch_roll") or {}).get(r["reference"])
        if thesis and yaw_first and all(yaw_first[a] is not None for a in AXES):
            # the author's angles are [yaw, pitch, roll] (quat2eul 'ZYX'): Table 20's phi rows read that way
            lines.append("    dphi with the rows as the author's [yaw, pitch, roll]: " + ", ".join(
                f"{a} {yaw_first[a]:.1f} ({thesis[a]['phi']:.1f})" for a in AXES))
        if any(r["attenuation_percent"][a][w] is None for a in AXES for w in SIGNALS):
            lines.append("    (-: not excited, the open-loop deviation below 1 % of its largest axis's rms)")
        cl = r["closed_loop"]
        lines.append(f"    IFF energy {', '.join(f'{e:.3g}' for e in r['iff_energy_J'])} J (> 0 dissipated), inward power "
                     f"{', '.join(f'{100 * x:.0f} %' for x in r['iff_inward_power_fraction'])} of the time; stroke "
                     f"saturations {', '.join(str(n or 0) for n in cl['stroke_saturations'])} logged samples"
                     f"{' (per seed)' if r['seeds'] > 1 else ''}")
        lines.append(f"    plots: {', '.join(r.get('plots', []))}")
    return "\n".join(lines)
