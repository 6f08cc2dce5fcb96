"""``tensdrake demo --scenario FILE``: the report of a user's scenario, the sections that apply to it.

The chapter-8 demo (:mod:`tensdrake.diagrams.demo`) tells the thesis's story; this one tells a
structure's own, each section computed by the library as the commands compute it: the structure and its
statics (why it stands where inverse statics says it cannot), its modes, the tracking of its own motion
when the scenario has a CTC, the tuned vibration loop on its plant, and open against closed loop under
its own disturbance when it has one. A section that does not apply (no CTC, no loop law, no disturbance)
is left out and said in the introduction.
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

from tensdrake import statics
from tensdrake.io import check_writable
from tensdrake.report import Report, provenance
from tensdrake.sweep import SerialExecutor

from .demo import DemoResult
from .experiments import attenuation
from .experiments.run import run
from .mode_study import mode_study
from .scenario import has_top_wrench, load_scenario, loop_law_name, save_scenario, scenario_model, uses_ctc
from .station import build_station
from .tuning_study import TuningStudy, run_study


def run_scenario_demo(scenario_file: str | Path, out_dir: str | Path, quick: bool = False,
                      progress: bool = True):
    """Write the report of ``scenario_file`` into ``out_dir`` (complete or not at all); returns the
    :class:`tensdrake.diagrams.demo.DemoResult`. ``quick`` shortens the runs (the tests use it)."""

    check_writable(str(out_dir), "out", directory=True)
    s = load_scenario(str(scenario_file))
    model = scenario_model(s)
    start = time.perf_counter()
    made = provenance()
    skipped = []
    steps = [("structure and statics", _structure), ("modes", _modes)]
    if uses_ctc(s.controller):
        steps.append(("tracking its motion", _tracking))
    else:
        skipped.append("tracking (the scenario has no CTC)")
    if loop_law_name(s.controller):
        steps.append(("vibration loop tuning", _tuning))
    else:
        skipped.append("loop tuning (the scenario has no loop law)")
    if loop_law_name(s.controller) and has_top_wrench(s):
        steps.append(("open vs closed loop", _attenuation))
    else:
        skipped.append("open vs closed loop (the scenario has no disturbance on its top wrench, or no loop)")
    rep = Report(f"tensdrake demo: {model.name}", f"The report of scenario {Path(scenario_file).name}"
                 + (" (quick run: shortened settings)" if quick else "")
                 + (f"; not applicable to it: {'; '.join(skipped)}" if skipped else ""), made=made)
    figures: dict = {"scenario": str(scenario_file), "structure": model.name, "skipped": skipped}
    ctx = {"scenario": s, "file": str(scenario_file), "model": model, "quick": quick}
    for name, step in tqdm(steps, desc="demo", unit="step", disable=not progress):
        t0 = time.perf_counter()
        step(rep, ctx, figures)
        figures.setdefault("step_wall_s", {})[name] = time.perf_counter() - t0
    wall = time.perf_counter() - start
    figures["wall_s"] = wall
    meta = rep.section("Settings and versions", "The scenario that produced this report, and what it was made with.")
    meta.file(Path(scenario_file).name, save_scenario(s, None), "the scenario")
    meta.facts({"date": made["date"], "commit": made["commit"] or "not a git checkout",
                **{f"{k} version": v for k, v in made["versions"].items()}}, caption="Made with")
    meta.file("figures.json", json.dumps(figures, indent=2, default=_plain), "figures.json (every number above)")
    return DemoResult(rep.write(out_dir), figures, wall)


def _structure(rep, ctx, figures):
    m = ctx["model"]
    a = statics.analyse(m)
    inv = statics.inverse_statics(m)
    ground = statics.ground_cables(m)
    figures["structure"] = {"dof": m.dof, "cables": len(m.cables), "struts": len(m.struts),
                            "self_stress_states": a.self_stress_states, "mechanisms": a.mechanism_count,
                            "held": inv.held, "feasible": inv.feasible, "fixed_cables": sorted(ground)}
    sec = rep.section(f"The structure: {m.name}", m.description or "")
    sec.table([{"quantity": "coordinates", "value": m.dof}, {"quantity": "struts", "value": len(m.struts)},
               {"quantity": "cables", "value": len(m.cables)},
               {"quantity": "piezo cables", "value": sum(c.actuation == "piezo" for c in m.cables)},
               {"quantity": "self-stress states", "value": a.self_stress_states},
               {"quantity": "mechanisms", "value": a.mechanism_count},
               {"quantity": "held by tension-only cables at its pose", "value": "yes" if inv.feasible else "no"}])
    if ground:
        sec.text(f"Cables {', '.join(m.cables[k - 1].name for k in ground)} join points no motion moves apart "
                 f"({'; '.join(sorted(set(ground.values())))}): they act on no body, carry a self-stress of their "
                 f"own, and placement leaves them out.", note=True)
    u = None if inv.held else statics.unheld_explanation(m)
    if u is not None:
        figures["structure"]["unheld"] = u
        text = (f"Inverse statics balances gravity at this exact pose with the struts rigid: gravity does work on "
                f"{u['mechanisms']} infinitesimal mechanism(s) here, which no tension balances.")
        if u["prestress_stable"]:
            text += (f" The prestress stiffens it (geometric stiffness {min(u['prestress_stiffness_eigenvalues']):.4g} "
                     f"> 0): the structure stands about {1e3 * u['sag_estimate_m']:.3g} mm lower (first order), where "
                     f"`tensdrake settle` puts it.")
        sec.text(text, note=True)


def _modes(rep, ctx, figures):
    d = mode_study(ctx["model"])
    f, z = d["frequencies_Hz"][:8], d["damping_ratios"][:8]
    figures["modes"] = {"frequencies_Hz": d["frequencies_Hz"], "damping_ratios": d["damping_ratios"]}
    sec = rep.section("Modes", d["configuration"])
    sec.table([{"mode": k + 1, "frequency": fk, "damping ratio": zk} for k, (fk, zk) in enumerate(zip(f, z))],
              units={"frequency": "Hz"}, caption="The lowest modes (multibody, tension-only cables)")


def _tracking(rep, ctx, figures):

    s = ctx["scenario"]
    run_s = replace(s, controller="ctc", disturbance="none", top_wrench=type(s.top_wrench)(),
                    duration=min(s.duration, 0.3) if ctx["quick"] else s.duration)
    st = build_station(run_s)
    r = run(st, progress=False)
    sm = r.summary
    figures["tracking"] = {k: sm.get(k) for k in ("max_tracking_error_m", "max_tracking_error_deg", "min_tension_N",
                                                  "max_tension_N", "complete", "stopped")}
    sec = rep.section("Tracking its own motion", f"The scenario's CTC along its {s.motion.kind} motion (start "
                      f"{s.motion.start:g} s, period {s.motion.period:g} s) over {run_s.duration:g} s, no disturbance, "
                      f"no vibration loop.")
    rows = [{"quantity": "smallest cable tension", "value": sm["min_tension_N"], "unit": "N"},
            {"quantity": "largest cable tension", "value": sm["max_tension_N"], "unit": "N"}]
    if sm["max_tracking_error_m"] is not None:
        rows = [{"quantity": "largest position error", "value": 1e3 * sm["max_tracking_error_m"], "unit": "mm"},
                {"quantity": "largest rotation error", "value": sm["max_tracking_error_deg"], "unit": "deg"}] + rows
    sec.table(rows)
    if not sm["complete"]:
        sec.text(f"The run stopped: {sm['stopped']['diagnostic']}", note=True)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(r.t, r.series["tensions"], lw=0.7)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cable tension (N)")
    ax.grid(alpha=0.3)
    sec.figure(fig, "tracking_tensions.png", "The cable tensions along the motion")


def _tuning(rep, ctx, figures):
    s, m = ctx["scenario"], ctx["model"]
    body = s.disturbed_body
    hold = "model" if not uses_ctc(s.controller) or ctx["quick"] else "dynamics"
    loops = [i + 1 for i, c in enumerate(m.cables) if c.actuation == "piezo"]
    moved = tuple(s.loop.cables) if sorted(s.loop.cables) != loops else ()
    study = TuningStudy(plant="pa2", law="single", hold=hold, body=body, scenario=ctx["file"], piezo_cables=moved)
    d = run_study(m, study)
    figures["tuning"] = {k: d.get(k) for k in ("gains", "hinf_open_dB", "hinf_closed_dB",
                                               "stable_at_all_operating_points", "rms_stroke_um", "message")}
    sec = rep.section("The vibration loop, tuned", f"Single-gain IFF on cables {', '.join(d.get('active_cables') or [])} "
                      f"tuned to the smallest H-infinity norm of the disturbance to the velocity of "
                      f"{body or 'the top platform'} ({'at its home' if hold == 'model' else 'along its motion'}), "
                      f"every loop stable up to twice the gain.")
    if d.get("gains") is None:
        sec.text(f"No gain: {d.get('message')}", note=True)
        return
    sec.table([{"quantity": "gain", "value": d["gains"][0], "unit": "m/s"},
               {"quantity": "H-inf open loop", "value": d["hinf_open_dB"], "unit": "dB"},
               {"quantity": "H-inf closed loop", "value": d["hinf_closed_dB"], "unit": "dB"},
               {"quantity": "RMS stroke under the scenario's noise" if d.get("noise") else
                "RMS stroke under Table 19's noise", "value": d["rms_stroke_um"], "unit": "um"},
               {"quantity": "stable at every operating point",
                "value": "yes" if d["stable_at_all_operating_points"] else "NO"}])
    if s.loop.gains and abs(float(s.loop.gains[0]) - d["gains"][0]) > 0.05 * d["gains"][0]:
        sec.text(f"The scenario runs gain {float(s.loop.gains[0]):g} m/s; the tuned one is {d['gains'][0]:.4g} m/s.",
                 note=True)


def _attenuation(rep, ctx, figures):

    res = attenuation.experiment("scenario", ctx["file"], executor=SerialExecutor() if ctx["quick"] else None,
                                 progress=False)
    figures["attenuation"] = {k: v for k, v in res.items() if k != "runs"}
    sec = rep.section("Open against closed loop under its own disturbance",
                      f"Relative average power attenuation (eq. 8.5) of the deviation of "
                      f"{ctx['scenario'].disturbed_body or 'the top platform'} from the undisturbed run (eq. 8.4), "
                      f"{res['seeds']} seed(s), window from {res['window_from_s']:g} s; the open loop is the scenario "
                      f"without its loop law.")
    heads = {"u": "position u", "u_dot": "velocity u'", "phi": "angle \u03c6", "phi_dot": "rate \u03c6'"}
    sec.table([{"axis": a, **{h: ("not excited" if res["attenuation_percent"][a][w] is None
                                  else f"{res['attenuation_percent'][a][w]:.1f}") for w, h in heads.items()}}
               for a in attenuation.AXES], caption="Attenuation in %")
    for w in res["warnings"]:
        sec.text(w, note=True)
    with tempfile.TemporaryDirectory() as tmp:
        for path in attenuation.plots(res, tmp):
            p = Path(path)
            sec.image(p.name, p.read_bytes(), p.stem.replace("_", " "))


def _plain(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return str(x)
