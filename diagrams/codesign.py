"""The co-design's linear data from the multibody model (``tensdrake.codesign`` searches on them).

A design's structure is the base model at a prestress level (every cable's home tension the least that
holds home with every cable >= the floor, inverse statics; rest lengths follow) with its piezo stacks
moved to the loop cables, home tensions kept (``tensdrake.transforms.with_piezo_cables``). Its linear data:

* operating points at ``times`` of the ch. 8 motion (default t0, T/4, T/2; the second half of the cycle
  repeats these poses): the pose at rest held by the least tensions >= the floor (inverse statics, what
  the CTC's tension-bounded allocation asks at rest), the rest lengths that give them with this
  structure's stacks, and there P_a1 (``vibration_plants.vibration_plant``) with every cable's tension;
* the nominal tensions along the motion: the CTC's allocation at the reference (inverse dynamics, every
  cable >= the floor) every ``step`` s: what the loop's sensors see when nothing disturbs the run.

The nominal tensions and the operating points' tensions do not depend on where the stacks are (the
allocation balances loads, the stacks change only rest lengths and stiffness), so they are computed once
per prestress level; only the plants are linearised again for each placement.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import control
import numpy as np

from tensdrake import catalog, codesign as cd
from tensdrake.cable_law import cable_parameters
from tensdrake.codesign import DesignData, LoopResult, OperatingPlant, Pulse
from tensdrake.control.lti import LoopPlant
from tensdrake.control.registry import SiffLoop
from tensdrake.io import dump_yaml, write_json
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity
from tensdrake.placement import study
from tensdrake.statics import inverse_statics, rest_lengths_for_tensions
from tensdrake.sweep import SerialExecutor, run_sweep
from tensdrake.systems.trajectory_source import ReferenceTrajectorySource
from tensdrake.transforms import with_piezo_cables

from .experiments import attenuation
from .experiments.attenuation import AXES, SIGNALS
from .inverse_dynamics import InverseDynamics
from .placement_data import multibody_modal_data
from .scenario import load_scenario, save_scenario
from .station import _reference_at, reference_tables
from .trajectory_loads import reference_motion
from .vibration_plants import OperatingPoint, vibration_plant

DESIGN_TIMES = (0.5, 0.75, 1.0)        # s: t0, T/4, T/2 of the ch. 8 motion
MOTION_STEP = 0.002                    # s: the nominal tensions' sample period
POSE_STATES = ("x", "y", "z", "roll", "pitch", "yaw")


def at_prestress(model: Tensegrity, floor_N: float) -> Tensegrity:
    """``model`` with every cable's home tension the least that holds home with every cable >= floor_N
    (inverse statics; the rest lengths follow, eq. 9.30)."""
    if not (np.isfinite(floor_N) and floor_N >= 0):
        raise ModelError(f"prestress floor must be finite and >= 0 N (got {floor_N!r})")
    r = inverse_statics(model, t_min=float(floor_N))
    if not r.feasible:
        raise ModelError(f"{model.name}: its home cannot be held with every tension >= {floor_N:g} N: {r.message}")
    return replace(model, cables=tuple(replace(c, prestress=float(t), rest_length=None)
                                       for c, t in zip(model.cables, r.tensions)))


def structure(model: Tensegrity, cables, floor_N: float) -> Tensegrity:
    """The design's structure: ``model`` at the prestress floor with its stacks on ``cables`` (1-based)."""
    return with_piezo_cables(at_prestress(model, floor_N), cables)


_NOMINAL: dict = {}


def _nominal(model: Tensegrity, floor_N: float, step: float, times: tuple):
    motion = reference_motion(model)
    tr = motion.trajectory
    end = tr.t_end if tr.t_end is not None else tr.t0 + tr.period
    at = _reference_at(ReferenceTrajectorySource(tables=reference_tables(model)))
    inv = InverseDynamics(model)
    t = np.arange(tr.t0, end + 0.5 * step, step)
    T = np.array([inv.tensions(*at(ti), t_min=floor_N) for ti in t])
    poses, held = [], []
    for ti in times:
        q = np.asarray(motion.state(float(ti)).q, float)
        r = inverse_statics(model, q, t_min=floor_N)
        if not r.feasible:
            raise ModelError(f"{model.name}: the pose at t = {ti:g} s cannot be held with every tension >= "
                             f"{floor_N:g} N: {r.message}")
        poses.append(q)
        held.append(np.asarray(r.tensions, float))
    return t, T, poses, held


def nominal(model: Tensegrity, floor_N: float, step: float = MOTION_STEP, times=DESIGN_TIMES):
    """(motion times, tensions (times, cables) along the motion, poses at ``times``, their tensions at
    rest), every tension the least >= ``floor_N`` (module docstring). Cached per structure and floor."""
    key = (dump_yaml(model), float(floor_N), float(step), tuple(float(t) for t in times))
    if key not in _NOMINAL:
        _NOMINAL[key] = _nominal(model, *key[1:])
    return _NOMINAL[key]


def operating_plant(model: Tensegrity, q, tensions, time_s: float) -> OperatingPlant:
    """P_a1 of ``model`` at rest at pose ``q`` held by ``tensions`` (its rest lengths from them, with its
    own stacks), every cable's tension an output."""
    L = Kinematics(model).cable_lengths(q)
    op = OperatingPoint(float(time_s), np.asarray(q, float), rest_lengths_for_tensions(model, tensions, L),
                        np.asarray(tensions, float))
    P = vibration_plant(model, op, "pa1", all_tensions=True)
    outs, states = list(P.output_labels), list(P.state_labels)
    names = [c.name for c in model.cables]
    rows = [outs.index(f"y_{n}") if f"y_{n}" in outs else outs.index(f"t_{n}") for n in names]
    A, B, C, D = (np.asarray(m, float) for m in (P.A, P.B, P.C, P.D))
    ins = list(P.input_labels)
    iw = [i for i, n in enumerate(ins) if n.startswith("w")]
    iu = [i for i, n in enumerate(ins) if n.startswith("u_")]
    top = next(s for s in states if s.startswith("q_") and s.endswith(".x"))[2:-2]
    Cp = np.zeros((6, len(states)))
    for r, k in enumerate(POSE_STATES):
        Cp[r, states.index(f"q_{top}.{k}")] = 1.0
    loop = LoopPlant.from_ss(control.ss(A, B, C, D, inputs=ins, outputs=outs, name=f"t{round(time_s * 1000)}ms"))
    return OperatingPlant(loop, C[rows], D[np.ix_(rows, iw)], D[np.ix_(rows, iu)], Cp, float(time_s),
                          np.asarray(tensions, float))


def design_data(model: Tensegrity, cables, floor_N: float, times=DESIGN_TIMES, step: float = MOTION_STEP,
                pulse: Pulse | None = None) -> DesignData:
    """The linear data of ``model`` at the prestress floor with its loops on ``cables`` (module docstring)."""
    base = at_prestress(model, floor_N)
    moved = with_piezo_cables(base, cables)
    t, T, poses, held = nominal(base, floor_N, step, times)
    plants = [operating_plant(moved, q, h, ti) for q, h, ti in zip(poses, held, times)]
    ks = cable_parameters(moved)[0][np.asarray(sorted(cables), int) - 1]
    if not np.allclose(ks, ks[0]):
        raise ModelError(f"loop cables of different specific stiffness {ks.tolist()}: one normaliser k_s needed")
    return DesignData(sorted(int(k) for k in cables), [c.name for c in model.cables], plants, float(ks[0]), t, T,
                      float(floor_N), pulse or Pulse(), label=f"{model.name}, floor {floor_N:g} N, loops "
                                                          f"{','.join(str(k) for k in sorted(cables))}")


# --------------------------------------------------------------------------------------------------
# A design in the station
# --------------------------------------------------------------------------------------------------

TRACKING_HZ = 200.0     # the back-calculation's corner in the station: above the loop's modes, so a clipped
                        # command returns to the limit within ~1 ms of a loop period


def design_scenario(structure_name: str, cables, setting, floor_N: float, base: str = "physical"):
    """The station scenario of a design: the ``base`` preset (CTC + loop, tension-only, the piezo's and
    the sensor's ranges) on the structure at the prestress floor (``structure_name:t_min=floor``, the CTC's
    allocation floor the same), the stacks and the loops on ``cables``, the stroke-limited IFF
    (``ctc+siff``: the gains and leak of ``setting``, back-calculation at :data:`TRACKING_HZ`) behind the
    sensor's high-pass at the corner of ``setting`` (a :class:`tensdrake.codesign.LoopSetting`)."""
    s = load_scenario(base)
    name = structure_name if floor_N == catalog.PRESTRESSED_T_MIN else f"{structure_name}:t_min={floor_N:g}"
    cables = sorted(int(k) for k in cables)
    loop = SiffLoop(gains=[float(g) for g in setting.gains], cables=cables, leak_hz=float(setting.leak_hz),
                    tracking_hz=TRACKING_HZ)
    return replace(s, structure=name, piezo_cables=cables, controller="ctc+siff", loop=loop,
                   sensor=replace(s.sensor, highpass_hz=float(setting.highpass_hz),
                                  highpass_zeta=float(setting.zeta)),
                   ctc=replace(s.ctc, t_min=float(floor_N)),
                   note=f"co-design: loops on {','.join(map(str, cables))}, prestress floor {floor_N:g} N")


def validate(scenario, seeds: int = 3, max_workers: int | None = None, scheduler: str | None = None,
             executor=None, progress: bool = True) -> dict:
    """The design's scenario in the station under the pulse and Table 19's noise (``seeds`` realisations):
    Table 20 (eq. 8.5), the IFF's energy, the smallest tension and the saturated stroke samples of every
    closed-loop run (``diagrams.experiments.attenuation``, through ``tensdrake.sweep``)."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="codesign-") as tmp:
        path = Path(tmp) / "design.yaml"
        save_scenario(scenario, path)
        for disturbance in ("pulse", "noise"):
            out[disturbance] = _validated(attenuation.experiment(disturbance, str(path), None, seeds,
                                                                 scheduler=scheduler, executor=executor,
                                                                 max_workers=max_workers, progress=progress))
    return out


def _validated(r: dict) -> dict:
    """What the co-design keeps of one Table 20 experiment (its runs' arrays dropped)."""
    runs = r.pop("runs")
    return {
        "valid": r["valid"], "collapsed_runs": r["collapsed_runs"],
        "attenuation_percent": {a: {w: r["attenuation_percent"][a][w] for w in attenuation.SIGNALS}
                                for a in attenuation.AXES},
        "spread_percent": {a: r["attenuation_percent"][a]["spread"] for a in attenuation.AXES},
        # eq. 8.4's undisturbed run(s) and the window the table above was measured with, and the table
        # under every convention the experiment measured
        "reference": r.get("reference", "per-loop"), "window": r.get("window", "onset"),
        "by_reference_percent": {ref: {a: {w: t[a][w] for w in attenuation.SIGNALS} for a in attenuation.AXES}
                                 for ref, t in r.get("by_reference", {}).items()},
        "iff_energy_J": r["iff_energy_J"],
        "min_tension_N": [float(run["summary"]["min_tension_N"]) for run in runs],
        "stroke_saturations": [int(run["summary"]["stroke_saturations"]) for run in runs],
        "runs": [f"{run['case'].controller} {run['case'].disturbance} seed {run['case'].seed}" for run in runs],
        "cpu_s": float(sum(run["summary"]["cpu_s"] for run in runs)),
        "max_tracking_error_m": r["max_tracking_error_m"]}


# --------------------------------------------------------------------------------------------------
# The whole co-design: placements, the loop, the prestress level, trade-offs, the nonlinear check
# --------------------------------------------------------------------------------------------------

TARGETS = {"pulse_mean_percent": 76.0, "noise_mean_percent": 59.0}   # the thesis's Table 20 means


def tuned(task) -> LoopResult:
    """One placement tuned (a sweep task: plain values in, a LoopResult out): (structure name, cables,
    floor, objective, Limits, tune_loop keywords, operating times, motion_in_loop)."""
    name, cables, floor, objective, limits, kw, times, motion_in_loop = task
    data = design_data(catalog.load(name), cables, floor, times)
    if not motion_in_loop:
        data = replace(data, motion_in_loop=False)
    return cd.tune_loop(data, limits, objective, **kw)


def _many(tasks, sweep: dict | None, desc: str):
    opts = dict(sweep or {})
    if not opts:
        opts["executor"] = SerialExecutor()
    return run_sweep(tuned, tasks, desc=desc, **{"progress": False, **opts})


def criterion_placement(model: Tensegrity, n: int, criterion: str = "degc") -> list[int]:
    """The exact placement (proven MILP) of ``n`` cables by a Gramian criterion at ``model``'s home."""
    data, _ = multibody_modal_data(model)
    return list(study.vibration_study([data], criterion, n)["records"][0]["cable_numbers"])


def codesign(structure_name: str = "manipulator-prestressed", n: int = 6, objective: str = "table20",
             limits=None, floors=(100.0, 125.0, 150.0), stroke_limits_um=(60.0, 120.0, 240.0, 480.0, 960.0),
             swap_rounds: int = 2, alternating_rounds: int = 6, times=DESIGN_TIMES, sweep: dict | None = None,
             progress=None) -> dict:
    """The co-design of ``structure_name`` on its linear plants (``tensdrake.codesign``), in steps:

    1. starts: the structure's own loop cables and the exact DEGC and DEBI placements at its home;
    2. the alternating search (DEGC placement on the structure with the stacks moved <-> tuning) and the
       swap search (one cable in, one out; the pool: the starts' cables) from the best start, every
       placement's loop tuned on a coarse grid (gain, high-pass, leak);
    3. the best placement's loop tuned finely, one gain per loop;
    4. the prestress floor (``floors``: home prestress and the CTC's allocation floor) and the stroke
       limit (``stroke_limits_um``) swept as trade-off curves, and the what-if of a loop that never sees
       the motion's tensions.

    Sweeps run through ``tensdrake.sweep`` (``sweep``: its ``max_workers`` / ``scheduler``; default in
    this process). Returns a JSON-able dict (the design, every search's rounds, the curves, CPU times)."""
    t0 = __import__("time").process_time()
    limits = limits or cd.Limits()
    say = progress or (lambda text: None)
    base = catalog.load(structure_name)
    floor0 = float(floors[0])
    screen = dict(grid_points=4, polish=0)
    task = lambda cables, floor=floor0, lim=limits, kw=screen, mil=True: (structure_name, sorted(cables), floor, objective,  # noqa: E731
                                                                          lim, kw, tuple(times), mil)
    own = [k + 1 for k, c in enumerate(base.cables) if c.actuation == "piezo"]
    starts = {"loop cables": own if len(own) == n else None,
              "DEGC": criterion_placement(base, n, "degc"), "DEBI": criterion_placement(base, n, "debi")}
    starts = {k: sorted(v) for k, v in starts.items() if v is not None}
    say(f"starts: {starts}")
    evaluated = {}

    def evaluate_many(list_of_cables):
        todo = [c for c in list_of_cables if tuple(sorted(c)) not in evaluated]
        for c, r in zip(todo, _many([task(c) for c in todo], sweep, "placements")):
            evaluated[tuple(sorted(c))] = r
        return [evaluated[tuple(sorted(c))] for c in list_of_cables]

    def evaluate(cables):
        return evaluate_many([cables])[0]

    evaluate_many(list(starts.values()))
    best_start = min(starts, key=lambda k: cd.rank(evaluated[tuple(starts[k])]))

    def propose(cables):
        return criterion_placement(structure(base, cables, floor0), n, "degc")

    alt = cd.alternating_search(evaluate, propose, starts[best_start], alternating_rounds)
    say(f"alternating: {alt.status}, best {alt.best[0]}")
    pool = sorted({k for v in starts.values() for k in v})
    swp = cd.swap_search(evaluate, min([alt.best, (starts[best_start], evaluated[tuple(starts[best_start])])],
                                       key=lambda b: cd.rank(b[1]))[0], pool, swap_rounds, evaluate_many)
    say(f"swap: {swp.status}, best {swp.best[0]}")
    best_cables = min([alt.best, swp.best], key=lambda b: cd.rank(b[1]))[0]
    final_kw = dict(grid_points=5, polish=2, per_loop=True)
    final = _many([task(best_cables, kw=final_kw)], sweep, "final tuning")[0]
    single = _many([task(best_cables, kw=dict(grid_points=5, polish=2))], sweep, "final tuning")[0]
    if cd.rank(single) <= cd.rank(final):
        final = single
    say(f"final: {best_cables}, {final.setting.as_dict()}")
    # trade-off curves
    tasks = [task(best_cables, floor=float(f), kw=dict(grid_points=5, polish=1)) for f in floors]
    tasks += [task(best_cables, lim=replace(limits, stroke_m=u * 1e-6), kw=dict(grid_points=5, polish=1))
              for u in stroke_limits_um]
    tasks += [task(best_cables, kw=dict(grid_points=5, polish=1), mil=False)]
    curves = _many(tasks, sweep, "trade-offs")
    nf = len(floors)
    prestress = [{"floor_N": float(f), **_summary(r)} for f, r in zip(floors, curves[:nf])]
    stroke = [{"stroke_limit_um": float(u), **_summary(r)} for u, r in zip(stroke_limits_um, curves[nf:-1])]
    data0 = design_data(base, best_cables, floor0, times)
    return {"structure": structure_name, "n": n, "objective": objective, "limits": limits.__dict__,
            "operating_times_s": list(times), "starts": starts, "placements_evaluated": len(evaluated),
            "searches": {"alternating": alt.as_dict(), "swap": swp.as_dict()},
            "best": {"cables": best_cables, "cable_names": [base.cables[k - 1].name for k in best_cables],
                     "floor_N": floor0, **final.as_dict()},
            "open_loop": cd.open_loop_prediction(data0, limits),
            "tradeoff": {"prestress_floor": prestress, "stroke_limit": stroke,
                         "loop_without_motion_tensions": _summary(curves[-1])},
            "evaluated": [{"cables": list(k), **_summary(v)} for k, v in evaluated.items()],
            "solve_cpu_s": __import__("time").process_time() - t0,
            "solve_cpu_s_note": "this process only; sweep workers' CPU is in each result's cpu_s"}


def _summary(r) -> dict:
    """The figures of one tuned design a trade-off curve shows."""
    p = r.prediction
    t20 = p.table20 if p is not None else None
    return {"feasible": bool(r.feasible), "rank": list(cd.rank(r)),
            "setting": None if r.setting is None else r.setting.as_dict(),
            "table20_linear_mean_percent": cd.table20_mean(t20) if t20 else None,
            "table20_linear_min_percent": cd.table20_min(t20) if t20 else None,
            "pulse_mean_percent": float(np.mean(cd.table20_entries(t20)[:12])) if t20 else None,
            "noise_mean_percent": float(np.mean(cd.table20_entries(t20)[12:])) if t20 else None,
            "hinf_dB": None if p is None else p.hinf_dB, "min_damping": None if p is None else p.min_damping,
            "stroke_peak_um": None if p is None else {k: 1e6 * v for k, v in p.stroke_peak_m.items()},
            "tension_min_N": None if p is None else p.tension_min_N,
            "tension_max_N": None if p is None else p.tension_max_N,
            "binding": None if p is None else p.binding, "cpu_s": r.cpu_s, "evaluations": r.evaluations}


def run_codesign(structure_name: str = "manipulator-prestressed", n: int = 6, objective: str = "table20",
                 seeds: int = 3, out_dir=None, sweep: dict | None = None, progress=None, **search) -> dict:
    """:func:`codesign`, then the best design in the station (:func:`validate`: CTC + IFF, the pulse and
    Table 19's noise over ``seeds`` realisations), the targets read off the nonlinear runs, and (if
    ``out_dir``) ``codesign.json`` and ``scenario.yaml`` (the closed loop, to run again) written there
    complete or not at all. Returns the JSON-able result."""

    t0 = time.process_time()
    lin = codesign(structure_name, n, objective, sweep=sweep, progress=progress, **search)
    best = lin["best"]
    st = best["setting"]
    setting = cd.LoopSetting(st["gains_m_per_s"], st["highpass_hz"], st["leak_hz"], st["highpass_zeta"])
    scenario = design_scenario(structure_name, best["cables"], setting, best["floor_N"])
    solve_s = time.process_time() - t0
    (progress or (lambda s: None))("validating in the station")
    val = validate(scenario, seeds, executor=(sweep or {}).get("executor"), max_workers=(sweep or {}).get("max_workers"),
                   scheduler=(sweep or {}).get("scheduler"), progress=False)
    table = {d: val[d]["attenuation_percent"] for d in ("pulse", "noise")}
    entries = [table[d][a][w] for d in table for a in AXES for w in SIGNALS]
    means = {d: float(np.mean([table[d][a][w] for a in AXES for w in SIGNALS])) for d in table}
    energies = val["pulse"]["iff_energy_J"] + val["noise"]["iff_energy_J"]
    tensions = val["pulse"]["min_tension_N"] + val["noise"]["min_tension_N"]
    targets = {
        "every_entry_positive": {"met": bool(min(entries) > 0), "smallest_percent": float(min(entries))},
        "pulse_mean": {"met": bool(means["pulse"] >= TARGETS["pulse_mean_percent"]), "percent": means["pulse"],
                       "target_percent": TARGETS["pulse_mean_percent"]},
        "noise_mean": {"met": bool(means["noise"] >= TARGETS["noise_mean_percent"]), "percent": means["noise"],
                       "target_percent": TARGETS["noise_mean_percent"]},
        "iff_takes_energy_out": {"met": bool(min(energies) > 0), "smallest_J": float(min(energies))},
        "no_cable_slack": {"met": bool(min(tensions) > 0), "smallest_N": float(min(tensions))}}
    result = {
        "structure": structure_name, "cables": best["cables"], "cable_names": best["cable_names"],
        "gains": setting.gains.tolist(), "highpass_hz": setting.highpass_hz, "leak_hz": setting.leak_hz,
        "prestress_floor_N": best["floor_N"], "objective": {"name": objective, "linear": best["prediction"]},
        "attenuation_percent": table,
        "iff_energy_J": {d: val[d]["iff_energy_J"] for d in table},
        "min_tension_N": {d: val[d]["min_tension_N"] for d in table},
        "stroke_saturations": {d: val[d]["stroke_saturations"] for d in table},
        "runs": {d: val[d]["runs"] for d in table},
        "targets": targets, "targets_met": all(t["met"] for t in targets.values()),
        "binding": binding_reason(lin, targets, val),
        "tradeoff": lin["tradeoff"], "searches": lin["searches"], "starts": lin["starts"],
        "evaluated": lin["evaluated"], "open_loop_linear": lin["open_loop"], "limits": lin["limits"],
        "solve_s": solve_s, "validation_cpu_s": {d: val[d]["cpu_s"] for d in table},
        "validation": {d: {k: v for k, v in val[d].items() if k != "attenuation_percent"} for d in table},
        "scenario": "scenario.yaml"}
    if out_dir is not None:
        out = Path(out_dir)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
        try:
            save_scenario(scenario, tmp / "scenario.yaml")
            write_json(tmp / "codesign.json", result)
            out.mkdir(exist_ok=True)
            os.replace(tmp / "scenario.yaml", out / "scenario.yaml")
            os.replace(tmp / "codesign.json", out / "codesign.json")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        result["scenario"] = str(out / "scenario.yaml")
    return result


def binding_reason(lin: dict, targets: dict, validation: dict | None = None) -> list[str]:
    """Which constraints bind, in words, from the linear search (the best design's margins and the
    trade-off curves), the station's runs (``validation``: a slack the CTC alone reaches too is the
    disturbance's, not the loop's) and the targets the nonlinear runs missed."""
    out = []
    if validation:
        least = {}
        for d, v in validation.items():
            for t, run in zip(v["min_tension_N"], v["runs"]):
                law, dist = run.split()[:2]
                if dist != "none":
                    key = ("loop" if "+" in law else "ctc", d)
                    least[key] = min(least.get(key, math.inf), float(t))
        ctc = {d: t for (who, d), t in least.items() if who == "ctc"}
        if ctc and min(ctc.values()) <= 0.0:
            out.append("cables slack without the loop too: the least tension of the CTC alone is "
                       + ", ".join(f"{t:.1f} N under the {d}" for d, t in ctc.items()) + " (with the loop "
                       + ", ".join(f"{t:.1f} N under the {d}" for (who, d), t in least.items() if who == "loop")
                       + "): the disturbance, not the loop, takes them to slack")
    best = lin["best"]["prediction"]
    m = best["margins"]
    tight = [k for k, v in sorted(m.items(), key=lambda kv: kv[1]) if k not in ("table20_positive",) and v < 0.05]
    if tight:
        out.append("linear margins at or past their limit: " + ", ".join(f"{k} {v:+.2f}" for k, v in
                                                                            sorted(m.items(), key=lambda kv: kv[1])
                                                                            if k in tight))
    curve = lin["tradeoff"]["stroke_limit"]
    if curve:
        out.append("stroke limit: linear Table 20 mean " + ", ".join(
            f"{c['table20_linear_mean_percent']:.1f} % at {c['stroke_limit_um']:g} um" for c in curve
            if c["table20_linear_mean_percent"] is not None))
    free = lin["tradeoff"]["loop_without_motion_tensions"]
    if free.get("table20_linear_mean_percent") is not None:
        out.append(f"a loop that never sees the motion's tensions: linear mean {free['table20_linear_mean_percent']:.1f} %")
    pre = lin["tradeoff"]["prestress_floor"]
    if pre:
        out.append("prestress floor: smallest linear tension under the pulse " + ", ".join(
            f"{c['tension_min_N']['pulse']:.0f} N (largest {c['tension_max_N']['pulse']:.0f} N) at {c['floor_N']:g} N"
            for c in pre if c["tension_min_N"]))
    missed = [k for k, t in targets.items() if not t["met"]]
    if missed:
        out.append("targets missed in the station: " + ", ".join(missed))
    return out
