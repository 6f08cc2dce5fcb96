"""tensdrake tune STRUCTURE --plant pa1|pa2 --law single|multi|dvf|ppf|central: H-infinity gain synthesis.

The study is ``tensdrake.diagrams.tuning_study`` (the plants linearised as ``tensdrake plant`` does, or read
from its file; the synthesis ``tensdrake.control.tuning``); this command parses, runs it and prints.
"""

from __future__ import annotations

from ..control import registry
from .common import CLIError, add_command, add_output, cable_numbers, emit, load_structure, parse_floats, scenario_structure, warn

THESIS_TIMES = "0.5,0.75,1.0,1.25,1.5"   # Table 16: 0, T/4, T/2, 3T/4, T of the ch. 8 trajectory


def register(sub):
    laws = registry.laws()
    searches = registry.family_names()
    p = add_command(sub, "tune", "H-infinity-optimal vibration-control gains over the operating points of P_a1/P_a2 "
                                 "(thesis ch. 8.2, Tables 17 and 18), stability stated at every operating point", run)
    p.add_argument("--plant", choices=["pa1", "pa2"], default="pa1", help="pa1: with base excitation w2; pa2: without")
    p.add_argument("--law", choices=searches + [law.name for law in laws if law.name not in searches], default="single",
                   help="; ".join(f"{' / '.join(law.families)}: {law.summary}" + (", one gain or one per loop"
                                                                                  if len(law.families) > 1 else "")
                                  for law in laws) + f" (a loop law's name is its first search: "
                        f"{', '.join(f'{law.name} = {next(iter(law.families))}' for law in laws if law.name not in searches)})")
    p.add_argument("--with-highpass", action="store_true",
                   help="the force sensor's second-order high-pass in front of the law (ch. 8.3)")
    p.add_argument("--highpass-hz", type=float, default=5.0, help="its corner frequency (default 5 Hz, zeta = 1)")
    p.add_argument("--as-thesis", action="store_true",
                   help="the thesis's search as its author ran it: F0 = s/(s+1) on the tensions in front of the law, "
                        "F1 = s/(s+1e-3) on the outputs, fminsearch on the peak over all frequencies, stability not "
                        "required (reported)")
    p.add_argument("--method", choices=["nelder-mead", "nlopt"], default="nelder-mead",
                   help="Nelder-Mead (scan + Brent for one gain; with --as-thesis fminsearch's rules), or NLopt through "
                        "Drake's MathematicalProgram from --starts starts (COBYLA with the stability constraint; "
                        "BOBYQA on the thesis's cost with --as-thesis): do the starts agree, is the optimum global?")
    p.add_argument("--starts", type=int, default=4, help="NLopt starts (default 4)")
    p.add_argument("--gain-margin", type=float, default=2.0,
                   help="the returned gains must stay stable up to this factor on every gain (default 2 = 6 dB)")
    p.add_argument("--stroke-limit", type=float, metavar="UM",
                   help="keep 3 x the RMS stroke under Table 19's noise within this many micrometres (the piezo's "
                        "half range, e.g. 60); default: no limit")
    p.add_argument("--trajectory-stroke", type=float, metavar="UM",
                   help="keep the strokes the law commands in answer to the loop cables' own tensions along the "
                        "motion within +-UM micrometres (the piezo's half range, 60): what makes the feedback set-up "
                        "(preset thesis-ctc-unlimited) collapse at g = 70 (docs/guide/station.md); tensions by inverse "
                        "dynamics along the reference, or --loop-tensions")
    p.add_argument("--loop-tensions", metavar="FILE.npz",
                   help="with --trajectory-stroke: the tensions of a run instead (the timeseries.npz of `tensdrake "
                        "simulate ... --controller ctc`: the CTC loop's own tracking included)")
    p.add_argument("--with-ctc", action="store_true",
                   help="linearise the vibration loop inside the trajectory control: the thesis-ctc station with its "
                        "CTC (12 cables) closed (continuous) at the reference state at each --times (needs --plant pa2: the "
                        "station's base is not an input)")
    p.add_argument("--times", default=THESIS_TIMES,
                   help=f"operating times along the trajectory, s (default: Table 16, {THESIS_TIMES})")
    p.add_argument("--hold", choices=["dynamics", "statics", "model"], default="dynamics",
                   help="operating points moving with the trajectory (default) or at rest (as `tensdrake plant`); "
                        "model: the model's home held by its own rest lengths (a prestressed structure such as "
                        "manipulator-prestressed; --times ignored)")
    p.add_argument("--piezo-cables", metavar="LIST",
                   help="move the piezo stacks (the IFF loops) to these cables: numbers, ranges or names (e.g. 3,4,6,9,16,18 "
                        "or the `tensdrake place ... --json` record's cables), every cable keeping its home tension "
                        "(new rest lengths, eq. 9.30); a prestressed structure such as manipulator-prestressed")
    p.add_argument("--loop-cables", metavar="LIST", dest="piezo_cables_alias",
                   help="the same as --piezo-cables (the loops' cables, as `simulate` and `experiment` take them)")
    p.add_argument("--body", default="",
                   help="the body the disturbance acts on and whose velocity is the performance output (default: the "
                        "platform on a free joint; a structure without one names a body, e.g. a strut)")
    p.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="the operating points lie on this scenario's motion (default: the chapter-8 motion); --times "
                        "defaults to its start and quarter periods")
    p.add_argument("--plants", metavar="FILE.npz", help="use the plant written by `tensdrake plant --out` instead of "
                                                         "linearising again")
    p.add_argument("--filtered-rates", action="store_true",
                   help="the author's linearisation models: every cable's length rate through c s / (s + c), c = 1e4 "
                        "rad/s (with --plants: a file written by `tensdrake plant --filtered-rates`)")
    add_output(p, "--plot", directory=True,
               help="write the singular-value bounds (Figs. 59-62) and damping against gain (root locus, Fig. 26) as "
                    "PNG into DIR")
    add_output(p, "--scenario-out", directory=False, suffixes=(".yaml", ".yml"), metavar="FILE.yaml",
               help="write a station scenario that runs the tuned law (the structure's preset, the CTC, the tuned "
                    "gains on the tuned cables, the high-pass as tuned): tensdrake simulate STRUCTURE --scenario FILE")
    p.add_argument("--robustness", action="store_true",
                   help="also check the tuned loop on plants with the cables' stiffness and the masses +-20 %% "
                        "(linearises the structure four more times)")
    p.add_argument("--compare", action="store_true",
                   help=f"every law ({', '.join(searches)}, and the thesis's two searches) side by side: "
                        "attenuation, stability, margins, energy, complexity (and robustness with --robustness)")


def run(args):
    from tensdrake.diagrams.tuning_study import TuningStudy, run_study
    model = load_structure(args.structure)
    scenario_structure(args)
    study = TuningStudy(
        plant=args.plant, law=args.law, with_highpass=args.with_highpass, highpass_hz=args.highpass_hz,
        as_thesis=args.as_thesis, method=args.method, starts=args.starts, gain_margin=args.gain_margin,
        stroke_limit_um=args.stroke_limit, trajectory_stroke_um=args.trajectory_stroke,
        loop_tensions=args.loop_tensions, with_ctc=args.with_ctc, times=tuple(parse_floats(args.times, "--times")),
        hold=args.hold, plants=args.plants, plot=args.plot, robustness=args.robustness, compare=args.compare,
        piezo_cables=_piezo_cables(model, args), body=args.body, scenario=args.scenario,
        filtered_rates=args.filtered_rates)
    if args.scenario_out and args.compare:
        raise CLIError("--scenario-out: a scenario runs one law; tune one law (without --compare)")
    data = run_study(model, study)
    if args.scenario_out:
        from tensdrake.diagrams.scenario import save_scenario
        from tensdrake.diagrams.tuning_study import tuned_scenario
        scenario, notes = tuned_scenario(args.structure, model, study, data)
        save_scenario(scenario, args.scenario_out)
        data["scenario_out"] = args.scenario_out
        data.setdefault("warnings", []).extend(notes)
    emit(args, data, _compare_text if args.compare else _text)
    for w in data.get("warnings", []):
        warn("tune", w)


def _piezo_cables(model, args) -> tuple[int, ...]:
    if args.piezo_cables and args.piezo_cables_alias:
        raise CLIError("give --piezo-cables or --loop-cables, not both")
    text = args.piezo_cables or args.piezo_cables_alias
    if not text:
        return ()
    numbers = cable_numbers(model, text, "--loop-cables" if args.piezo_cables_alias else "--piezo-cables")
    if all(model.cables[k - 1].actuation == "piezo" for k in numbers) and \
            numbers == [i + 1 for i, c in enumerate(model.cables) if c.actuation == "piezo"]:
        return ()          # the structure's own piezo cables: nothing to move
    return tuple(numbers)


def _compare_text(d):
    lines = [f"{d['structure']}: laws on {d['plant']} {_where(d)}; "
             f"open-loop H-inf {d['hinf_open_dB']:.2f} dB; energy under Table 19's noise",
             f"  {'law':8s} {'search':11s} {'hp':3s} {'H-inf dB':>8s} {'att m1/m2/m3/Hinf (dB)':>25s} {'stable':>6s} "
             f"{'GM up':>6s} {'GM/PM (loop)':>13s} {'power W':>9s} {'stroke um':>9s} {'params':>6s} {'states':>6s}"
             + ("  robust +-20% (k, m)" if any(r.get("robustness") for r in d["laws"]) else "")]
    for r in d["laws"]:
        a = r["attenuation_dB"]
        att = "-" if a is None else f"{a['mode1']:.1f}/{a['mode2']:.1f}/{a['mode3']:.1f}/{a['hinf']:.1f}"
        m = r.get("margins") or {}
        inf = {None: "inf"}     # a margin with no crossing is unbounded
        gmpm = (f"{inf.get(m['gain_margin_dB']) or format(m['gain_margin_dB'], '.1f')}/"
                f"{inf.get(m['phase_margin_deg']) or format(m['phase_margin_deg'], '.0f')}") if m else "-"
        e = r.get("energy") or {}
        c = r.get("complexity") or {}
        rob = ""
        if r.get("robustness"):
            rob = "  " + " ".join("ok" if x["stable_at_all_operating_points"] else "UNST" for x in r["robustness"])
        lines.append(f"  {r['law']:8s} {r['search']:11s} {'yes' if r['with_highpass'] else 'no':3s} "
                     f"{_fmt(r['hinf_closed_dB']):>8s} {att:>25s} {('yes' if r['stable_at_all_operating_points'] else 'NO'):>6s} "
                     f"{_fmt(r['upward_gain_margin'], '.2f'):>6s} {gmpm:>13s} {_fmt(e.get('mean_power_W'), '.3g'):>9s} "
                     f"{_fmt(e.get('rms_stroke_um'), '.3g'):>9s} {str(c.get('parameters', '-')):>6s} "
                     f"{str(c.get('controller_states', '-')):>6s}{rob}")
        if not r["feasible"]:
            lines.append(f"      ({r['message'][:150]}...)")
    if d.get("plots"):
        lines.append("  plots: " + ", ".join(d["plots"]))
    t = d.get("thesis_attenuation_dB")
    if t:
        lines.append("  thesis (Table 18): " + "; ".join(f"{k}: {v['mode1']}/{v['mode2']}/{v['mode3']}/{v['hinf']}" for k, v in t.items()))
    return "\n".join(lines)


def _fmt(x, spec=".2f"):
    return "-" if x is None else format(x, spec)


def _margin(x, unit: str, spec: str = ".2f") -> str:
    """A margin; None: no crossing at any frequency, so the margin is unbounded (JSON has no infinity)."""
    return "unbounded" if x is None else f"{x:{spec}} {unit}"


def _where(d) -> str:
    if d["hold"] == "model":
        return "at the model's home (held by its rest lengths)"
    return f"over t = {', '.join(f'{t:g}' for t in d['operating_times_s'])} s"


def _text(d):
    search = ("the thesis search, stability not required" if d["as_thesis"] else
              f"stable loops only, gain margin {d['gain_margin_required']:g}")
    lines = [f"{d['structure']}: {d['law']} law{' + force high-pass ' + format(d['highpass_Hz'], 'g') + ' Hz' if d['with_highpass'] else ''} "
             f"on {d['plant']} {_where(d)} "
             f"({search})"]
    if not d["feasible"]:
        lines.append(f"  no result: {d['message']}")
    else:
        g = d["gains"]
        lines.append(f"  gains ({d['gain_units']}): {', '.join(f'{x:.5g}' for x in g[:6])}{' ...' if len(g) > 6 else ''}")
        lines.append(f"  H-inf w -> z: open {d['hinf_open_dB']:.2f} dB, closed {d['hinf_closed_dB']:.2f} dB")
        a = d["attenuation_dB"]
        lines.append("  sigma-bound attenuation (dB): " + ", ".join(
            f"mode {i} ({'/'.join(format(f, '.1f') for f in a['mode_frequencies_Hz'][i - 1])} Hz) {a[f'mode{i}']:.2f}"
            for i in (1, 2, 3) if f"mode{i}" in a) + f", H-inf {a['hinf']:.2f}")
        st = "yes" if d["stable_at_all_operating_points"] else "NO"
        lines.append(f"  stable at every operating point: {st}"
                     + (f"; upward gain margin x{d['upward_gain_margin']:.3g}" if d.get("upward_gain_margin") else ""))
        low = [r for r in d["per_operating_point"] if r.get("lowest_modes")]
        if low:
            # the operating point whose lowest mode the loop damps least
            worst = min(low, key=lambda r: r["lowest_modes"][0]["closed_damping"] or 0.0)
            lines.append(f"  damping of the lowest modes, open -> closed (t = {worst['time_s']:.3f} s): " + "; ".join(
                f"{m['open_Hz']:.1f} Hz {m['open_damping']:.3g} -> {m['closed_damping']:.3g}"
                for m in worst["lowest_modes"] if m["closed_damping"] is not None))
        for r in d["per_operating_point"]:
            extra = "" if r.get("stable") else (f"  unstable: {r['unstable_poles']} poles, fastest {r['max_real_part_rad_s']:.3g} "
                                                f"1/s (doubling {r['doubling_time_s']:.3g} s)")
            lines.append(f"    t = {r['time_s']:5.3f} s: {r['hinf_closed_dB']:7.2f} dB at {r['peak_Hz']:8.1f} Hz{extra}")
        if d.get("rms_stroke_um") is not None:
            piezo = d.get("piezo_half_range_um")
            lines.append(f"  RMS stroke under {'the scenario' if d.get('noise') else 'Table 19'}'s noise: "
                         f"{d['rms_stroke_um']:.3g} um (largest loop and operating point"
                         + (f"; the piezo's range is +-{piezo:.3g} um)" if piezo else ")"))
        if d.get("trajectory_stroke") and d["trajectory_stroke"]["peak_um"] is not None:
            ts = d["trajectory_stroke"]
            lines.append(f"  stroke along the motion: peak {ts['peak_um']:.3g} um at t = {ts['peak_time_s']:.3f} s "
                         f"(limit {ts['limit_um']:g} um; tensions: {ts['source']})")
        if d.get("robustness"):
            lines.append("  the tuned gains on the perturbed structure: " + "; ".join(
                f"{r['case']}: {'stable' if r['stable_at_all_operating_points'] else 'UNSTABLE'}, "
                f"{r['hinf_closed_dB']:.2f} dB" for r in d["robustness"]))
        if d.get("margins"):
            m = d["margins"]
            lines.append(f"  margins (worst loop, worst OP): gain {_margin(m['gain_margin_dB'], 'dB')}, phase "
                         f"{_margin(m['phase_margin_deg'], 'deg', '.1f')}; disk {_margin(m['disk_gain_margin_dB'], 'dB')} / "
                         f"{_margin(m['disk_phase_margin_deg'], 'deg', '.1f')}")
    if d.get("thesis"):
        t = d["thesis"]
        ta = t["attenuation_dB"]
        lines.append(f"  thesis (Table 17/18): gains {', '.join(f'{x:.4g}' for x in t['gains'])}; attenuation "
                     f"{ta['mode1']}, {ta['mode2']}, {ta['mode3']}, H-inf {ta['hinf']} dB (open {t['hinf_open_dB']} dB)")
        o = t["our_model_at_thesis_gains"]
        oa = o["attenuation_dB"]
        lines.append(f"  our model at the thesis's gains ({o['structure']}): {o['peak_dB']:.2f} dB, attenuation "
                     f"{oa['mode1']:.2f}, {oa['mode2']:.2f}, {oa['mode3']:.2f}, H-inf {oa['hinf']:.2f} dB; stable at every "
                     f"operating point: {'yes' if o['stable_at_all_operating_points'] else 'no'} (largest real part "
                     f"{max(o['max_real_part_rad_s']):.3g} 1/s)")
    if d.get("near_optimal_range"):
        r = d["near_optimal_range"]
        rng = " - ".join("open" if x is None else format(x, ".4g") for x in r["range"])
        lines.append(f"  near-optimal gains (within {r['within_dB']:g} dB of {r['minimum_dB']:.2f} dB): {rng} {r['units']}"
                     + (f"; the thesis's {r['reference_gain']:.4g}: {r['reference_peak_dB']:.2f} dB, "
                        f"{'inside' if r['reference_inside'] else 'outside'}" if r.get("reference_gain") else ""))
    if d.get("plots"):
        lines.append("  plots: " + ", ".join(d["plots"]))
    if d.get("scenario_out"):
        lines.append(f"  scenario that runs this law: {d['scenario_out']} (tensdrake simulate {d['structure']} "
                     f"--scenario {d['scenario_out']} --out DIR)")
    return "\n".join(lines)
