"""tensdrake tune STRUCTURE --plant pa1|pa2 --law single|multi|dvf|ppf|central: H-infinity gain synthesis.

The plants are linearised here (``tensdrake.diagrams.vibration_plants``, as ``tensdrake plant``) or read from a
file written by ``tensdrake plant --out``; the synthesis is ``tensdrake.control.tuning``.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

from .. import documents
from .common import THESIS_STRUCTURE, CLIError, add_command, add_output, cable_numbers, emit, load_structure, parse_floats

THESIS_TIMES = "0.5,0.75,1.0,1.25,1.5"   # Table 16: 0, T/4, T/2, 3T/4, T of the ch. 8 trajectory
COMPARED = ("single", "multi", "dvf", "ppf", "central")


def register(sub):
    p = add_command(sub, "tune", "H-infinity-optimal vibration-control gains over the operating points of P_a1/P_a2 "
                                 "(thesis ch. 8.2, Tables 17 and 18), stability stated at every operating point", run)
    p.add_argument("--plant", choices=["pa1", "pa2"], default="pa1", help="pa1: with base excitation w2; pa2: without")
    p.add_argument("--law", choices=list(COMPARED), default="single",
                   help="single / multi: decentralised IFF, one gain or one per loop (Table 17); dvf: direct velocity "
                        "feedback; ppf: positive position feedback (eq. 3.31); central: a full IFF gain matrix (LQ, "
                        "eqs. 3.2-3.7)")
    p.add_argument("--with-highpass", action="store_true",
                   help="the force sensor's second-order high-pass in front of the law (ch. 8.3)")
    p.add_argument("--highpass-hz", type=float, default=5.0, help="its corner frequency (default 5 Hz, zeta = 1)")
    p.add_argument("--as-thesis", action="store_true",
                   help="the thesis's search: fminsearch on the sigma-bound peak, stability not required (reported)")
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
                        "motion within +-UM micrometres (the piezo's half range, 60): what makes the thesis preset "
                        "collapse at g = 70 (README); tensions by inverse dynamics along the reference, or --loop-tensions")
    p.add_argument("--loop-tensions", metavar="FILE.npz",
                   help="with --trajectory-stroke: the tensions of a run instead (the timeseries.npz of `tensdrake "
                        "simulate ... --controller ctc`: the CTC loop's own tracking included)")
    p.add_argument("--with-ctc", action="store_true",
                   help="linearise the vibration loop inside the trajectory control: the thesis station with its "
                        "CTC closed (continuous) at the reference state at each --times (needs --plant pa2: the "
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
    p.add_argument("--plants", metavar="FILE.npz", help="use the plant written by `tensdrake plant --out` instead of "
                                                         "linearising again")
    add_output(p, "--plot", directory=True,
               help="write the singular-value bounds (Figs. 59-62) and damping against gain (root locus, Fig. 26) as "
                    "PNG into DIR")
    p.add_argument("--robustness", action="store_true",
                   help="also check the tuned loop on plants with the cables' stiffness and the masses +-20 %% "
                        "(linearises the structure four more times)")
    p.add_argument("--compare", action="store_true",
                   help="every law (single, multi, dvf, ppf, central, and the thesis's two searches) side by side: "
                        "attenuation, stability, margins, energy, complexity (and robustness with --robustness)")


def run(args):
    if args.starts < 1:
        raise CLIError(f"--starts: need at least 1 start, got {args.starts}")
    if not (math.isfinite(args.gain_margin) and args.gain_margin >= 1.0):
        raise CLIError(f"--gain-margin: a factor >= 1, got {args.gain_margin}")
    if not (math.isfinite(args.highpass_hz) and args.highpass_hz > 0):
        raise CLIError(f"--highpass-hz: a positive corner frequency in Hz, got {args.highpass_hz}")
    if args.stroke_limit is not None and not (math.isfinite(args.stroke_limit) and args.stroke_limit > 0):
        raise CLIError(f"--stroke-limit: a positive stroke in micrometres, got {args.stroke_limit}")
    if args.stroke_limit is not None and (args.as_thesis or args.method == "nlopt" or args.law == "central"):
        raise CLIError("--stroke-limit: applies to the default search (not --as-thesis, nlopt or the central LQ)")
    if args.trajectory_stroke is not None and not (math.isfinite(args.trajectory_stroke) and args.trajectory_stroke > 0):
        raise CLIError(f"--trajectory-stroke: a positive stroke in micrometres, got {args.trajectory_stroke}")
    if args.trajectory_stroke is not None and (args.as_thesis or args.method == "nlopt" or args.law == "central"
                                               or args.compare):
        raise CLIError("--trajectory-stroke: applies to the default search of one law (not --as-thesis, nlopt, "
                       "the central LQ or --compare)")
    if args.loop_tensions and args.trajectory_stroke is None:
        raise CLIError("--loop-tensions: give the limit too (--trajectory-stroke UM)")
    if args.method == "nlopt" and args.law in ("ppf", "central"):
        raise CLIError(f"--method nlopt: runs on the gains of single, multi and dvf, not on {args.law}")
    if args.as_thesis and args.law not in ("single", "multi"):
        raise CLIError("--as-thesis: the thesis tuned single- and multi-gain IFF only")
    start = time.perf_counter()
    model = load_structure(args.structure)
    if args.piezo_cables:
        model = piezo_model(model, args.piezo_cables, args.plants)
    run_tensions = _read_run_tensions(args.loop_tensions, model) if args.loop_tensions else None
    problem, plant_info = build_problem(model, args)
    thesis = model.name == THESIS_STRUCTURE     # the thesis figures are of its structure
    variants = _perturbed_problems(model, args, problem) if args.robustness else None
    if args.compare:
        data = compare(problem, args, variants, thesis)
        data.update({"structure": model.name, "plant": args.plant, **plant_info, "wall_s": time.perf_counter() - start})
        if args.plot:
            data["plots"] = [compare_plot(problem, args, data, args.plot)]
        emit(args, data, _compare_text)
        return
    law = make_law(problem, args.law, args.with_highpass, args.highpass_hz)
    history = None
    if args.trajectory_stroke is not None:
        history = (_run_loop_tensions(run_tensions, args.loop_tensions, model, problem.cables) if args.loop_tensions
                   else reference_loop_tensions(model, problem.cables))
    result = _tune(problem, law, args, args.as_thesis, history)
    data = report(problem, law, result, args.plant, thesis)
    if history is not None:
        data["trajectory_stroke"] = trajectory_stroke_report(law, result, history, args.trajectory_stroke)
    if variants is not None:
        data["robustness"] = robustness(variants, law, result)
    data.update({"structure": model.name, "plant": args.plant, **plant_info, "wall_s": time.perf_counter() - start})
    if args.plot:
        data["plots"] = plots(problem, law, result, args.plant, args.plot, thesis)
    emit(args, data, _text)


def _tune(problem, law, args, as_thesis, history=None):
    from ..control import tuning
    if law.name == "central":
        return tuning.central_lq(problem, law, gain_margin=args.gain_margin)
    limit = getattr(args, "stroke_limit", None)
    peak = getattr(args, "trajectory_stroke", None)
    return tuning.tune(problem, law, as_thesis=as_thesis, method=args.method, starts=args.starts,
                       gain_margin=args.gain_margin,
                       stroke_rms=None if (limit is None or as_thesis) else limit * 1e-6 / 3.0,
                       trajectory=history, stroke_peak=None if history is None else peak * 1e-6)


TRAJECTORY_STEP_S = 0.004    # the tension history's sample period (the stroke peak moves 0.6 % from 2 ms)


def reference_loop_tensions(model, cables, step: float = TRAJECTORY_STEP_S):
    """The loop cables' tensions along the reference the station's CTC follows (its tables), by inverse
    dynamics (minimum-norm tensions; unique for the thesis manipulator): what perfect tracking asks."""
    import sys
    from tqdm.auto import tqdm
    from tensdrake.diagrams.inverse_dynamics import InverseDynamics
    from tensdrake.diagrams.station import _reference_at, reference_tables
    from tensdrake.diagrams.trajectory_loads import reference_motion
    from tensdrake.systems.trajectory_source import ReferenceTrajectorySource
    from ..control.tuning import LoopTensions
    from ..model import ModelError
    names = [c.name for c in model.cables]
    idx = [names.index(c) for c in cables]
    try:
        at = _reference_at(ReferenceTrajectorySource(tables=reference_tables(model)))
        inv = InverseDynamics(model)
        tr = reference_motion(model).trajectory
        end = tr.t_end if tr.t_end is not None else tr.t0 + tr.period
        times = np.arange(0.0, end + 0.5 * step, step)
        F = np.array([inv.tensions(*at(t))[idx] for t in tqdm(times, desc="loop tensions along the reference",
                                                               unit="t", file=sys.stderr, disable=None)])
    except ModelError as e:
        raise CLIError(f"--trajectory-stroke: {e}") from None
    return LoopTensions(times, F, list(cables), "inverse dynamics along the reference")


def _read_run_tensions(path, model):
    """(t, tensions) of a run's timeseries.npz, read before any work (a bad file fails at once)."""
    d = documents.read_npz(path, "--loop-tensions", ("t", "tensions"), "the timeseries.npz of `tensdrake simulate`")
    t, T = np.asarray(d["t"], float), np.asarray(d["tensions"], float)
    n = len(model.cables)
    if T.ndim != 2 or T.shape[1] != n:
        raise CLIError(f"--loop-tensions {path}: {T.shape[1] if T.ndim == 2 else '?'} cables, {model.name} has {n}")
    return t, T


def _run_loop_tensions(run, path, model, cables):
    from ..control.tuning import LoopTensions
    names = [c.name for c in model.cables]
    t, T = run
    return LoopTensions(t, T[:, [names.index(c) for c in cables]], list(cables), f"run {path}")


def trajectory_stroke_report(law, result, history, limit_um) -> dict:
    from ..control import tuning
    out = {"limit_um": float(limit_um), "source": history.source, "sample_period_s": float(history.times_s[1] - history.times_s[0]),
           "peak_um": None, "peak_time_s": None}
    if result.params is not None:
        s = tuning.trajectory_strokes(law, result.params, history)
        k = int(np.argmax(np.max(np.abs(s), axis=1)))
        out.update(peak_um=1e6 * float(np.max(np.abs(s))), peak_time_s=float(history.times_s[k]),
                   peak_per_loop_um=(1e6 * np.max(np.abs(s), axis=0)).tolist())
    return out


PERTURBATIONS = [("cable stiffness x0.8", 0.8, 1.0), ("cable stiffness x1.2", 1.2, 1.0),
                 ("masses x0.8", 1.0, 0.8), ("masses x1.2", 1.0, 1.2)]


def _perturbed_problems(model, args, nominal):
    """The plants of the structure with every cable's specific stiffness, or every strut's and platform's
    mass, scaled (+-20 %), at the same operating times; the laws keep the nominal normalisation."""
    from dataclasses import replace
    import argparse
    from ..control.tuning import Problem
    out = []
    for label, fk, fm in PERTURBATIONS:
        cables = tuple(replace(c, specific_stiffness=c.specific_stiffness * fk) for c in model.cables)
        struts = tuple(replace(s, mass=None if s.mass is None else s.mass * fm,
                               density=None if s.density is None else s.density * fm) for s in model.struts)
        platforms = tuple(replace(p, density=p.density * fm) for p in model.platforms)
        m = replace(model, cables=cables, struts=struts, platforms=platforms)
        a = argparse.Namespace(**{**vars(args), "plants": None, "times": ",".join(map(str, nominal.times_s)),
                                  "hold": args.hold if not args.plants else "dynamics"})
        p, _ = build_problem(m, a)
        out.append((label, Problem(p.plants, p.times_s, nominal.normaliser, nominal.axial_stiffness, p.name)))
    return out


def robustness(variants, law, result) -> list[dict] | None:
    """The tuned controller, unchanged, on each perturbed plant: stable at every operating point?"""
    from ..control import tuning
    if result.params is None:
        return None
    K = law.matrices(result.params)
    rows = []
    for label, pr in variants:
        ev = tuning.evaluate(pr, K)
        rows.append({"case": label, "stable_at_all_operating_points": ev.stable_all,
                     "max_real_part_rad_s": float(ev.max_real.max()), "hinf_closed_dB": ev.peak_dB})
    return rows


def compare(problem, args, variants, thesis: bool = True) -> dict:
    """Every law tuned on the same plant, one row each (the comparison table of ch. 8.2 widened)."""
    import sys
    from tqdm.auto import tqdm
    from ..control import tuning
    rows = []
    cases = [(name, args.with_highpass, False) for name in COMPARED] + [("single", False, True), ("multi", False, True)]
    for name, hp, thesis in tqdm(cases, desc="laws", unit="law", file=sys.stderr, disable=None):
        law = make_law(problem, name, hp, args.highpass_hz)
        result = _tune(problem, law, args, thesis)
        r = report(problem, law, result, args.plant, thesis)
        K = None if result.params is None else tuning.prune(law.matrices(result.params))
        energy = r.get("energy") if isinstance(r.get("energy"), list) else None
        row = {"law": name, "search": "thesis" if thesis else ("lq" if name == "central" else args.method),
               "with_highpass": hp, "feasible": result.feasible, "gains": r["gains"], "gain_units": law.units,
               "hinf_closed_dB": r["hinf_closed_dB"], "attenuation_dB": r["attenuation_dB"],
               "stable_at_all_operating_points": r["stable_at_all_operating_points"],
               "upward_gain_margin": r["upward_gain_margin"], "margins": r.get("margins"),
               "energy": None if not energy else {
                   "mean_power_W": max(e["total_power_W"] for e in energy if e),
                   "rms_stroke_um": 1e6 * max(max(e["rms_stroke_m"]) for e in energy if e)},
               "complexity": None if K is None else {
                   "parameters": int(law.n_params), "controller_states": int(K[0].shape[0]),
                   "centralised": law.name == "central"},
               "search_evaluations": result.evaluations, "search_wall_s": result.wall_s, "message": result.message}
        if variants is not None:
            row["robustness"] = robustness(variants, law, result)
        if thesis:
            row["thesis"] = r.get("thesis")
        rows.append(row)
    return {"hinf_open_dB": tuning.open_loop(problem).peak_dB,
            "laws": rows, "noise_intensity": tuning.THESIS_NOISE_INTENSITY,
            "thesis_attenuation_dB": tuning.THESIS_ATTENUATION_DB.get(args.plant) if thesis else None}


def compare_plot(problem, args, data, out_dir) -> str:
    """One sigma-bound plot with every law of the comparison (Figs. 61-62 widened)."""
    import os
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..control import tuning
    os.makedirs(out_dir, exist_ok=True)
    w = np.logspace(np.log10(2 * np.pi * 1.0), np.log10(2 * np.pi * 2e4), 1500)
    fig, ax = plt.subplots(figsize=(9, 5))
    ax.semilogx(w / (2 * np.pi), 20 * np.log10(tuning.sigma_bound(problem, None, w)), "k", lw=1.5, label="open loop")
    for r in data["laws"]:
        if r["gains"] is None:
            continue
        law = make_law(problem, r["law"], r["with_highpass"], args.highpass_hz)
        s = tuning.sigma_bound(problem, law.matrices(r["gains"]), w)
        label = (f"{r['law']}{' + HP' if r['with_highpass'] else ''} ({r['search']}"
                 f"{'' if r['stable_at_all_operating_points'] else ', UNSTABLE'})")
        ax.semilogx(w / (2 * np.pi), 20 * np.log10(s), "--" if r["search"] == "thesis" else "-", lw=1, label=label)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("sigma bound, w -> z (dB)")
    ax.set_title(f"P_{args.plant[-1]}: singular-value bound of each law over {len(problem.plants)} operating points")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    path = os.path.join(out_dir, f"sigma_bound_{args.plant}_laws.png")
    _save_png(fig, path)
    return path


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


def piezo_model(model, text: str, plants_file=None):
    """``model`` with its piezo stacks on the cables listed in ``text`` (numbers, ranges or names, comma-separated)."""
    from tensdrake.diagrams.placement_data import with_piezo_cables
    from ..model import ModelError
    if plants_file:
        raise CLIError("--piezo-cables: the plants of --plants are already linearised; give one or the other")
    numbers = cable_numbers(model, text, "--piezo-cables")
    try:
        return with_piezo_cables(model, numbers)
    except ModelError as e:
        raise CLIError(f"--piezo-cables: {e}") from None


def build_problem(model, args):
    """The tuning problem of ``args``: linearised now, or read from ``--plants``."""
    if not {"lower", "upper"} <= set(model.bodies):
        raise CLIError(f"{model.name}: the vibration plant needs a welded 'lower' base and a free 'upper' platform "
                       f"(the ch. 8 manipulator)")
    if getattr(args, "with_ctc", False):
        if args.plant != "pa2" or args.plants:
            raise CLIError("--with-ctc: the CTC-closed plant has the top wrench as disturbance, not the base: use "
                           "--plant pa2, without --plants")
        from tensdrake.diagrams.scenario import ScenarioError
        from tensdrake.diagrams.station_linearization import ctc_loop_plants
        times = parse_floats(args.times, "--times")
        if not times or any(not math.isfinite(t) or t < 0 for t in times):
            raise CLIError(f"--times: need finite times >= 0 s, got {args.times!r}")
        try:
            plants, st = ctc_loop_plants(times, model=model)
        except ScenarioError as e:
            raise CLIError(f"--with-ctc: {e}") from None
        rest = [st.rest_lengths] * len(times)
        hold = "CTC closed (thesis station, continuous), at the reference state"
    elif args.plants:
        plants, times, rest = _read_plants(args.plants, args.plant)
        hold = "from file"
    elif args.hold == "model":
        from tensdrake.diagrams.vibration_plants import model_operating_point, vibration_plant
        op = model_operating_point(model)
        plants, times, rest, hold = [vibration_plant(model, op, args.plant)], [0.0], [op.rest_lengths], "model"
    else:
        from tensdrake.diagrams.trajectory_loads import reference_motion
        from tensdrake.diagrams.vibration_plants import operating_point, vibration_plant
        times = parse_floats(args.times, "--times")
        if not times or any(not math.isfinite(t) or t < 0 for t in times):
            raise CLIError(f"--times: need finite times >= 0 s, got {args.times!r}")
        motion = reference_motion(model)   # the ch. 8 motion from this structure's home
        ops = [operating_point(model, t, motion, args.hold) for t in times]
        plants = [vibration_plant(model, op, args.plant) for op in ops]
        rest = [op.rest_lengths for op in ops]
        hold = args.hold
    return problem_of(model, plants, times, rest, args.plant, hold)


def problem_of(model, plants, times, rest, variant: str, hold: str = "dynamics"):
    """The tuning problem (and its description) of linearised plants (``tensdrake.diagrams.vibration_plants``) at
    ``times`` with the operating points' rest lengths ``rest``: Table 17's normaliser k_s, the active
    cables' mean axial stiffness."""
    import control
    from ..cable_law import cable_parameters, series_stiffness
    from ..control.tuning import Problem
    ks, bs, la, ca = cable_parameters(model)
    names = [c.name for c in model.cables]
    plants = [control.ss(p.A, p.B, p.C, p.D, inputs=list(p.input_labels), outputs=list(p.output_labels),
                         name=f"OP{k + 1}") for k, p in enumerate(plants)]
    active = [names.index(str(n)[2:]) for n in plants[0].input_labels if str(n).startswith("u_")]
    if not active:
        raise CLIError("the plant has no piezo strokes u_<cable>")
    k_s = ks[active]
    if not np.allclose(k_s, k_s[0]):
        raise CLIError(f"the active cables have different specific stiffness {k_s.tolist()}: Table 17's normalisation "
                       f"needs one k_s")
    axial = np.mean([series_stiffness(r, ks, la, ca)[active] for r in rest], axis=0)
    problem = Problem.from_statespaces(plants, times, float(k_s[0]), axial, name=variant)
    return problem, {"operating_times_s": list(map(float, times)), "hold": hold,
                     "normaliser_N": float(k_s[0]), "active_cables": [names[i] for i in active],
                     "distinct_operating_points": len(problem.unique)}


def _read_plants(path, variant):
    import control
    kind = "a plant file of `tensdrake plant --out`"
    d = documents.read_npz(path, "--plants", ("settings_json", "input_names", "output_names", "times_s", "A_0"), kind)
    try:
        settings = json.loads(str(d["settings_json"]))
        n = sum(1 for k in d if k.startswith("A_"))
        ins, outs = [str(s) for s in d["input_names"]], [str(s) for s in d["output_names"]]
        plants = [control.ss(d[f"A_{k}"], d[f"B_{k}"], d[f"C_{k}"], d[f"D_{k}"], inputs=ins, outputs=outs)
                  for k in range(n)]
        rest = [d[f"rest_lengths_{k}"] for k in range(n)]
        times = [float(t) for t in d["times_s"]]
    except (KeyError, ValueError) as e:
        raise CLIError(f"--plants {path}: not {kind} (its arrays do not fit: {e})") from None
    if settings.get("plant") != variant:
        raise CLIError(f"--plants {path}: holds plant {settings.get('plant')!r}, not --plant {variant}")
    return plants, times, rest


def make_law(problem, name, highpass, corner_hz):
    from ..control import tuning
    return tuning.LAWS[name](problem, highpass=highpass, corner_hz=corner_hz)


def report(problem, law, result, variant, thesis: bool = True) -> dict:
    """The figures of one tuned law, with the thesis's beside them when ``thesis`` (the thesis's structure,
    operating points moving with its motion; another structure's figures have no thesis counterpart)."""
    from ..control import lti, tuning
    data = {"law": law.name, "with_highpass": law.highpass, "highpass_Hz": law.corner_hz if law.highpass else None,
            "as_thesis": result.as_thesis, "method": result.method, "feasible": result.feasible,
            "gains": None if result.params is None else result.params.tolist(), "gain_units": law.units,
            "hinf_open_dB": result.hinf_open_dB, "hinf_closed_dB": result.hinf_closed_dB,
            "stable_at_all_operating_points": bool(result.evaluation is not None and result.evaluation.stable_all),
            "gain_margin_required": result.gain_margin, "upward_gain_margin": result.upward_gain_margin,
            "search": {"evaluations": result.evaluations, "wall_s": result.wall_s, "starts": result.starts},
            "message": result.message, "law_settings": result.describe,
            "sigma_band_Hz": list(tuning.THESIS_BAND_HZ) if result.as_thesis else None,
            "rms_stroke_um": None if result.params is None or not result.evaluation.stable_all
            else 1e6 * tuning.rms_stroke(problem, law.matrices(result.params))}
    if law.name == "central" and result.params is not None:
        n = len(problem.cables)
        data["gain_matrix"] = np.reshape(result.params, (n, n)).tolist()
    K = None if result.params is None else law.matrices(result.params)
    per_op = []
    for i, lp in enumerate(problem.plants):
        row = {"time_s": problem.times_s[i]}
        if K is not None:
            A = lp.close(*tuning.prune(K))[0]
            row.update(lti.stability(A).as_dict())
            row["hinf_closed_dB"] = lti.db(result.evaluation.peaks[i])
            row["peak_Hz"] = float(result.evaluation.peak_rad_s[i] / (2 * np.pi))
        per_op.append(row)
    data["per_operating_point"] = per_op
    if K is not None:
        data["attenuation_dB"] = tuning.attenuation(problem, K, hinf_open=result.hinf_open_dB,
                                                    hinf_closed=result.hinf_closed_dB)
        if result.evaluation.stable_all:
            m = [lti.margins(problem.plants[j], tuning.prune(K)) for j in problem.unique]
            data["margins"] = {k: _min_or_none([getattr(x, k) for x in m]) for k in m[0].__dict__}
            try:
                data["energy"] = tuning.energy(problem, K)
            except tuning.TuningError as e:
                data["energy"] = {"note": str(e)}
    else:
        data["attenuation_dB"] = None
    if law.name in ("single", "multi", "central"):
        data["dc_diagnosis"] = tuning.dc_diagnosis(problem.subset(problem.unique))
    if thesis and law.name in ("single", "multi") and variant in tuning.THESIS_GAINS:
        data["thesis"] = {"gains": tuning.THESIS_GAINS[variant][law.name],
                          "attenuation_dB": tuning.THESIS_ATTENUATION_DB[variant][law.name],
                          "hinf_open_dB": tuning.THESIS_OPEN_DB[variant],
                          "nonlinear_gain_with_5Hz_highpass": tuning.THESIS_NONLINEAR_GAIN}
        thesis_law = tuning.LAWS[law.name](problem, highpass=False)
        ev = tuning.evaluate(problem, thesis_law.matrices(tuning.THESIS_GAINS[variant][law.name]),
                             band_hz=tuning.THESIS_BAND_HZ)
        data["thesis"]["our_model_at_thesis_gains"] = {
            "sigma_peak_dB_1Hz_100kHz": ev.peak_dB, "stable_at_all_operating_points": ev.stable_all,
            "max_real_part_rad_s": ev.max_real.tolist()}
    return data


def _min_or_none(values):
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(min(v)) if v else None


def plots(problem, law, result, variant, out_dir, thesis: bool = True) -> list[str]:
    """Sigma bounds (open loop, the tuned law, the thesis's gains) and damping against gain per operating
    point with Preumont's maximum damping of each mode."""
    import os
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..control import tuning
    os.makedirs(out_dir, exist_ok=True)
    written = []
    w = np.logspace(np.log10(2 * np.pi * 1.0), np.log10(2 * np.pi * 2e4), 1500)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.semilogx(w / (2 * np.pi), 20 * np.log10(tuning.sigma_bound(problem, None, w)), "k", label="open loop")
    if result.params is not None:
        K = law.matrices(result.params)
        tag = "as thesis" if result.as_thesis else "stable"
        ax.semilogx(w / (2 * np.pi), 20 * np.log10(tuning.sigma_bound(problem, K, w)),
                    label=f"{law.name}{' + high-pass' if law.highpass else ''} ({tag}), "
                          f"g = {', '.join(f'{g:.4g}' for g in result.params[:6])} {law.units}")
    if thesis and law.name in ("single", "multi") and variant in tuning.THESIS_GAINS:
        th = tuning.LAWS[law.name](problem, highpass=False)
        ax.semilogx(w / (2 * np.pi), 20 * np.log10(tuning.sigma_bound(
            problem, th.matrices(tuning.THESIS_GAINS[variant][law.name]), w)), "--", label="thesis's gains (Table 17)")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("sigma bound, w -> z (dB)")
    ax.set_title(f"P_{variant[-1]}: singular-value bound over {len(problem.plants)} operating points")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    path = os.path.join(out_dir, f"sigma_bound_{variant}_{law.name}.png")
    _save_png(fig, path)
    written.append(path)
    if law.name in ("single", "multi"):
        gains = np.logspace(0, 6, 97)
        loc = tuning.damping_vs_gain(problem, lambda p: tuning.SingleIFF(p, law.highpass, corner_hz=law.corner_hz),
                                     gains, max_hz=120.0)
        ops = loc["operating_points"]
        fig, axes = plt.subplots(1, len(ops), figsize=(4 * len(ops), 3.6), squeeze=False, sharey=True)
        for ax, op in zip(axes[0], ops):
            for b in op["branches"][:4]:
                line, = ax.semilogx(gains, b["damping"], label=f"{b['start_Hz']:.1f} Hz")
                if b["preumont_max_damping"] is not None:
                    ax.axhline(b["preumont_max_damping"], color=line.get_color(), ls=":", lw=1)
            if op["first_unstable_gain"] is not None:
                ax.axvspan(op["first_unstable_gain"], gains[-1], color="red", alpha=0.08, lw=0)
            ax.set_title(f"t = {op['time_s']:.3g} s")
            ax.set_xlabel("IFF gain g (m/s)" + (" , with high-pass" if law.highpass else ""))
            ax.set_ylim(0, 1)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7, title="mode", title_fontsize=7)
        axes[0][0].set_ylabel("damping ratio\n(dotted: Preumont's maximum; red: unstable)")
        path = os.path.join(out_dir, f"damping_vs_gain_{variant}{'_highpass' if law.highpass else ''}.png")
        _save_png(fig, path)
        written.append(path)
    return written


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
    lines = [f"{d['structure']}: {d['law']} law{' + force high-pass ' + format(d['highpass_Hz'], 'g') + ' Hz' if d['with_highpass'] else ''} "
             f"on {d['plant']} {_where(d)} "
             f"({'the thesis search, stability not required' if d['as_thesis'] else 'stable loops only, gain margin ' + format(d['gain_margin_required'], 'g')})"]
    if not d["feasible"]:
        lines.append(f"  no result: {d['message']}")
    else:
        g = d["gains"]
        lines.append(f"  gains ({d['gain_units']}): {', '.join(f'{x:.5g}' for x in g[:6])}{' ...' if len(g) > 6 else ''}")
        lines.append(f"  H-inf w -> z: open {d['hinf_open_dB']:.2f} dB, closed {d['hinf_closed_dB']:.2f} dB")
        a = d["attenuation_dB"]
        lines.append("  sigma-bound attenuation (dB): " + ", ".join(
            f"mode {i} ({a['mode_frequencies_Hz'][i - 1]:.1f} Hz) {a[f'mode{i}']:.2f}" for i in (1, 2, 3)
            if f"mode{i}" in a) + f", H-inf {a['hinf']:.2f}")
        st = "yes" if d["stable_at_all_operating_points"] else "NO"
        lines.append(f"  stable at every operating point: {st}"
                     + (f"; upward gain margin x{d['upward_gain_margin']:.3g}" if d.get("upward_gain_margin") else ""))
        for r in d["per_operating_point"]:
            extra = "" if r.get("stable") else (f"  unstable: {r['unstable_poles']} poles, fastest {r['max_real_part_rad_s']:.3g} "
                                                f"1/s (doubling {r['doubling_time_s']:.3g} s)")
            lines.append(f"    t = {r['time_s']:5.3f} s: {r['hinf_closed_dB']:7.2f} dB at {r['peak_Hz']:8.1f} Hz{extra}")
        if d.get("rms_stroke_um") is not None:
            lines.append(f"  RMS stroke under Table 19's noise: {d['rms_stroke_um']:.3g} um (largest loop and operating point; "
                         f"the piezo's range is +-60 um)")
        if d.get("trajectory_stroke") and d["trajectory_stroke"]["peak_um"] is not None:
            ts = d["trajectory_stroke"]
            lines.append(f"  stroke along the motion: peak {ts['peak_um']:.3g} um at t = {ts['peak_time_s']:.3f} s "
                         f"(limit {ts['limit_um']:g} um; tensions: {ts['source']})")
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
        lines.append(f"  our model at the thesis's gains: {o['sigma_peak_dB_1Hz_100kHz']:.2f} dB (sigma peak, 1 Hz - 100 kHz), "
                     f"stable at every operating point: "
                     f"{'yes' if o['stable_at_all_operating_points'] else 'no'} (largest real part "
                     f"{max(o['max_real_part_rad_s']):.3g} 1/s)")
    if d.get("plots"):
        lines.append("  plots: " + ", ".join(d["plots"]))
    return "\n".join(lines)


def _save_png(fig, path: str) -> None:
    """Write a figure as PNG atomically (complete or not at all) and close it."""
    import matplotlib.pyplot as plt
    from ..io import atomic_write
    with atomic_write(path, "wb") as f:
        fig.savefig(f, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)

