"""The main job, ``tensdrake demo``: the chapter-8 story end to end, written as one report folder.

Each step computes its figures with the library (nothing here is a result of its own), adds a section
to the report and its numbers to ``figures`` (printed as JSON by the command line). ``quick`` shortens
every step (fewer operating points, shorter runs) so the suite can run the whole chain in about a
minute; the full run takes a few minutes on two cores.
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import control
import matplotlib.pyplot as plt
import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from tqdm import tqdm

from tensdrake import catalog, statics
from tensdrake.control import tuning
from tensdrake.control.tuning_plots import sigma_bound_plot
from tensdrake.control.tuning_report import make_law, problem_of, report as tuning_report
from tensdrake.diagrams.experiments import attenuation
from tensdrake.diagrams.experiments.run import error_series, run
from tensdrake.diagrams.scenario import load_scenario, save_scenario, with_disturbance
from tensdrake.diagrams.station import build_station
from tensdrake.diagrams.vibration_plants import assemble, disturbance_channels, hinf, operating_point, vibration_plant
from tensdrake.io import check_writable
from tensdrake.modal import modal_analysis
from tensdrake.report import Report, number, provenance
from tensdrake.sweep import SerialExecutor
from tensdrake.trajectory import ReferenceMotion

THESIS = {"pa1_hinf_dB": 91.0, "pa2_hinf_dB": 14.6}


@dataclass
class DemoSettings:
    """What the demo runs (:meth:`make` gives the full and the quick settings).

    Args:
        quick: the shortened run.
        structure: the catalog structure.
        preset: the station scenario of the nonlinear runs.
        operating_times_s: the operating points' times along the motion, s (Table 16).
        tracking_duration_s: s of the CTC run along the trajectory (Figs. 54-55).
        disturbances: Table 20's columns (``noise``, ``pulse``).
        seeds: noise realisations per Table 20 entry.
        attenuation_duration_s: s per disturbance (None: the preset's whole trajectory).
    """
    quick: bool = False
    structure: str = "manipulator"
    preset: str = "thesis"                     # the station scenario of the nonlinear runs
    operating_times_s: list[float] = field(default_factory=lambda: [0.5, 0.75, 1.0, 1.25, 1.5])  # Table 16
    tracking_duration_s: float = 1.5           # the CTC run along the whole trajectory (Figs. 54-55)
    disturbances: list[str] = field(default_factory=lambda: ["noise", "pulse"])   # Table 20's two columns
    seeds: int = 3                             # noise realisations per Table 20 entry
    # s per disturbance (None: the preset's whole trajectory; the noise is measured over the motion, t > 0.5 s)
    attenuation_duration_s: dict = field(default_factory=lambda: {"noise": None, "pulse": None})

    @classmethod
    def make(cls, quick: bool) -> DemoSettings:
        """The full or the quick settings.

        Args:
            quick: the shortened run (two operating points, short runs, one noise realisation).

        Returns:
            The settings.
        """
        if quick:
            return cls(quick=True, operating_times_s=[0.5, 1.0], tracking_duration_s=0.75,
                       disturbances=["noise"], seeds=1, attenuation_duration_s={"noise": 0.6})
        return cls()


@dataclass
class DemoResult:
    """What :func:`run_demo` wrote.

    Args:
        index: the report's index.html.
        figures: every number of the report (also in figures.json).
        wall_s: the demo's wall time, s.
    """
    index: Path
    figures: dict
    wall_s: float


# --------------------------------------------------------------------------------------------------
# Steps
# --------------------------------------------------------------------------------------------------

def step_structure(rep: Report, s: DemoSettings, figures: dict, ctx: dict) -> None:
    """The structure and its statics: degrees of freedom, cables, the inverse-statics tensions at home.

    Args:
        rep: the report the section is added to.
        s: the demo's settings.
        figures: the numbers reported, added to.
        ctx: what the steps hand on to the later ones (the plants of each variant, ...).
    """
    model = catalog.load(s.structure)
    st = statics.analyse(model)
    inv = statics.inverse_statics(model, bilateral=True)
    pushing = inv.compressive_cables
    figures["structure"] = {"name": model.name, "cables": len(model.cables), "struts": len(model.struts),
                            "dof": model.dof, "self_stress_states": st.self_stress_states,
                            "mechanisms": st.mechanism_count, "compressive_cables_at_home": pushing}
    sec = rep.section("The manipulator (thesis ch. 8)",
                      "Two-stage type-1 tensegrity manipulator: struts on universal joints between a welded "
                      "lower platform and a free upper platform, 18 cables, the mid cables 7-12 active (piezo).")
    sec.table([{"quantity": "degrees of freedom", "value": model.dof},
               {"quantity": "cables", "value": len(model.cables)},
               {"quantity": "self-stress states at home", "value": st.self_stress_states},
               {"quantity": "mechanisms at home", "value": st.mechanism_count},
               {"quantity": "cables pushing in the gravity tensions", "value": len(pushing)}])
    if pushing:
        sec.text(f"The cable Jacobian is full rank at home: the tensions that hold the structure against "
                 f"gravity are unique, and cables {', '.join(map(str, pushing))} would have to push. The thesis's "
                 f"model lets cables push (bilateral cables); so do the thesis-reproducing runs below.", note=True)


def step_plants(rep: Report, s: DemoSettings, figures: dict, ctx: dict) -> None:
    """P_a1 / P_a2 at the operating points (Table 16), their open-loop norms, modes and singular values.

    Args:
        rep: the report the section is added to.
        s: the demo's settings.
        figures: the numbers reported, added to.
        ctx: what the steps hand on to the later ones (the plants of each variant, ...).
    """


    model = catalog.load(s.structure)
    motion = ReferenceMotion(model)
    ops = [operating_point(model, t, motion, "dynamics") for t in s.operating_times_s]
    rows, plants = [], {}
    for variant in ("pa1", "pa2"):
        ps = [vibration_plant(model, op, variant) for op in ops]
        plants[variant] = ps
        ctx[variant] = (ps, [op.rest_lengths for op in ops])
        db, hz = hinf(disturbance_channels(assemble(ps)))
        figures[f"{variant}_hinf_dB"] = db
        figures[f"{variant}_peak_Hz"] = hz
        rows.append({"plant": variant.upper().replace("PA", "P_a"), "H-inf (this library)": db,
                     "H-inf (thesis)": THESIS[f"{variant}_hinf_dB"], "difference": db - THESIS[f"{variant}_hinf_dB"],
                     "peak": hz})
    sec = rep.section("Open-loop plants P_a1, P_a2 (Table 15, Table 16, ch. 8.1)",
                      f"Linearised by Drake at {len(ops)} operating points of the reference trajectory "
                      f"(t = {', '.join(f'{t:g}' for t in s.operating_times_s)} s), moving with it (inverse-dynamics "
                      f"rest lengths, bilateral cables); w -> z is the disturbance-to-velocity channel.")
    sec.table(rows, units={"H-inf (this library)": "dB", "H-inf (thesis)": "dB", "difference": "dB",
                           "peak": "Hz"}, caption="Open-loop H-infinity norms")

    # modes along the trajectory
    freqs = []
    for p in plants["pa2"]:
        idx = [i for i, n in enumerate(p.state_labels) if n.startswith(("q_", "v_"))]
        freqs.append(modal_analysis(np.asarray(p.A)[np.ix_(idx, idx)], len(idx) // 2).frequencies_Hz[:6])
    freqs = np.array(freqs)
    figures["first_mode_Hz_per_op"] = freqs[:, 0].tolist()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for k in range(freqs.shape[1]):
        ax.plot(s.operating_times_s, freqs[:, k], "o-", label=f"mode {k + 1}")
    ax.set_xlabel("time along the trajectory (s)")
    ax.set_ylabel("natural frequency (Hz)")
    ax.set_title("Structural modes along the trajectory")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))     # beside the axes, over no curve
    sec.figure(fig, "modes_along_trajectory.png", "The six lowest structural modes at each operating point: the "
                                                   "structure softens towards the middle of the motion (t = 1 s).")

    # singular-value bound of w -> z per operating point (Figs. 59-62, open loop)
    f = np.logspace(0, 4, 300 if not s.quick else 120)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=False)
    for ax, variant in zip(axes, ("pa1", "pa2")):
        for t, p in zip(s.operating_times_s, plants[variant]):
            sv = _sigma_max(disturbance_channels(p), 2 * np.pi * f)
            ax.semilogx(f, 20 * np.log10(sv), label=f"t = {t:g} s")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("largest singular value of w -> z (dB)")
        ax.set_title(f"{variant.upper().replace('PA', 'P_a')}, open loop")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3)   # below the axes
    sec.figure(fig, "singular_values_open_loop.png", "Open-loop singular-value bounds per operating point")


def _sigma_max(sys, w) -> np.ndarray:
    return np.asarray(control.singular_values_response(sys, w).magnitude)[0, 0, :]


def step_tracking(rep: Report, s: DemoSettings, figures: dict, ctx: dict) -> None:
    """The CTC alone in feedback along the trajectory (Table 14, Figs. 54-55), recorded for the Meshcat replay:
    the run whose rest lengths the thesis preset replays open loop.

    Args:
        rep: the report the section is added to.
        s: the demo's settings.
        figures: the numbers reported, added to.
        ctx: what the steps hand on to the later ones (the plants of each variant, ...).
    """



    base = load_scenario(s.preset)
    scenario = with_disturbance(replace(base, controller="ctc", duration=s.tracking_duration_s,
                                        ctc=replace(base.ctc, replay=False)), "none")
    meshcat = Meshcat(MeshcatParams(port=0))
    station = build_station(scenario, meshcat=meshcat)
    r = run(station, progress=False, meshcat=meshcat, record=True)
    sm = r.summary
    figures["tracking"] = {k: sm.get(k) for k in ("max_tracking_error_m", "max_tracking_error_deg", "min_tension_N",
                                                  "max_tension_N", "sim_time_s", "wall_s", "realtime_factor", "ctc")}
    joint = station.model.joint_of(station.top_platform).name
    dp, da = error_series(r.series["q"], r.series["q_reference"], station.model_plant.kinematics.q_names, joint)
    dp = 1e3 * dp                                   # mm
    sec = rep.section("Tracking with computed-torque control (ch. 8.1, Table 14, Figs. 54-55)",
                      f"The {s.preset} preset's CTC (Kp = {scenario.ctc.kp:g}, cables "
                      f"{', '.join(map(str, station.ctc_cables))}, sampled every {scenario.ctc.sample_period * 1e3:g} ms) "
                      f"along {s.tracking_duration_s:g} s of the reference motion, no disturbance, no vibration loop.")
    sec.table([{"quantity": "largest position error", "value": 1e3 * sm["max_tracking_error_m"], "unit": "mm"},
               {"quantity": "largest rotation error", "value": sm["max_tracking_error_deg"], "unit": "deg"},
               {"quantity": "smallest cable tension", "value": sm["min_tension_N"], "unit": "N"},
               {"quantity": "largest cable tension", "value": sm["max_tension_N"], "unit": "N"},
               {"quantity": "simulated / wall time", "value": sm["realtime_factor"], "unit": "x real time"}])
    sec.text("The thesis's Figs. 54-55 are plots without printed values. The author ran this CTC once along the "
             "undisturbed reference and replayed its rest lengths of all 18 cables open loop in the vibration runs "
             "below (the thesis preset). With the CTC on the 12 spool cables only (preset thesis-ctc) the 18 "
             "generalised forces cannot all be produced while the mid cables are held, and the error grows to "
             "millimetres.", note=True)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for k, a in enumerate("xyz"):
        axes[0].plot(r.t, dp[:, k], label=a)
    for k, a in enumerate(("roll", "pitch", "yaw")):
        axes[1].plot(r.t, da[:, k], label=a)
    axes[2].plot(r.t, r.series["tensions"], lw=0.7)
    axes[0].set_ylabel("position error (mm)")
    axes[1].set_ylabel("angle error (deg)")
    axes[2].set_ylabel("cable tension (N)")
    axes[2].set_xlabel("time (s)")
    for ax in axes[:2]:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))   # beside the axes
    for ax in axes:
        ax.grid(alpha=0.3)
    sec.figure(fig, "tracking.png", "Top-platform task-space errors (Figs. 54-55) and the 18 cable tensions "
                                    "(negative: the bilateral cable pushes)")
    sec.embed("replay.html", r.html, "Meshcat replay of the tracking run: cables blue to red by tension, green "
                                     "while pushing; the reference pose as a ghost. Drag to rotate; works offline")
    sec.file("scenario_tracking.yaml", save_scenario(scenario, None), "scenario_tracking.yaml (the run's settings)")


def step_tuning(rep: Report, s: DemoSettings, figures: dict, ctx: dict) -> None:
    """Single-gain IFF tuned on P_a1 and P_a2 as the thesis did and constrained to stable loops (ch. 8.2).

    Args:
        rep: the report the section is added to.
        s: the demo's settings.
        figures: the numbers reported, added to.
        ctx: what the steps hand on to the later ones (the plants of each variant, ...).
    """


    model = catalog.load(s.structure)
    rows, curves = [], {}
    w = np.logspace(np.log10(2 * np.pi), np.log10(2 * np.pi * 2e4), 300 if not s.quick else 150)
    for variant in ("pa1", "pa2"):
        plants, rest = ctx[variant]
        problem, _ = problem_of(model, plants, s.operating_times_s, rest, variant)
        name = variant.upper().replace("PA", "P_a")
        curves[variant] = (problem, [])
        for label, highpass, as_thesis in (("IFF, the thesis's search", False, True),
                                           ("IFF + 5 Hz high-pass, stable (6 dB margin)", True, False)):
            p_law, law = (tuning.thesis_structure(problem, "single") if as_thesis
                          else (problem, make_law(problem, "single", highpass, 5.0)))
            res = tuning.tune(p_law, law, as_thesis=as_thesis)
            d = tuning_report(p_law, law, res, variant)
            att = d.get("attenuation_dB") or {}
            th = tuning.THESIS_ATTENUATION_DB[variant]["single"]
            row = {"plant": name, "law": label, "gain": None if d["gains"] is None else d["gains"][0],
                   "thesis gain": tuning.THESIS_GAINS[variant]["single"][0] if as_thesis else None,
                   "H-inf closed": d["hinf_closed_dB"],
                   **{head: _attenuation_cell(att.get(m), th[m] if as_thesis else None) for m, head in ATTENUATION},
                   "stable at every operating point": "yes" if d["stable_at_all_operating_points"] else "NO"}
            rows.append(row)
            figures.setdefault("tuning", []).append({"plant": variant, "as_thesis": as_thesis, "highpass": highpass,
                                                     "gains": d["gains"], "hinf_closed_dB": d["hinf_closed_dB"],
                                                     "attenuation_dB": att,
                                                     "stable": d["stable_at_all_operating_points"]})
            if res.params is not None:
                curves[variant][1].append((f"{label}, g = {number(res.params[0], 3)} m/s", p_law,
                                           law.matrices(res.params)))
    sec = rep.section("IFF gain synthesis (ch. 8.2, Tables 17 and 18, Figs. 59-62)",
                      "Decentralised IFF C0 = g / (s k_s) on the mid cables 7-12, tuned to the smallest largest "
                      "H-infinity norm w -> z over the operating points. The thesis's search as its author ran it "
                      "(the tensions weighted by F0 = s/(s+1) in front of the law, the outputs by F1 = s/(s+1e-3), "
                      "fminsearch from g = 0 on the peak over all frequencies) and the default search, which accepts "
                      "only gains that keep every operating point stable up to twice the gain, with the force "
                      "sensor's high-pass.")
    sec.table(rows, units={"gain": "m/s", "thesis gain": "m/s", "H-inf closed": "dB",
                           **{head: "dB" for _, head in ATTENUATION}},
              caption="Tuned single gains and the sigma-bound attenuation at the first three modes and at the peak "
                      "(eq. 8.2); the thesis's Tables 17/18 in brackets beside its own search")
    sec.text("Pure IFF cannot be stable on the thesis's manipulator at any gain: removing the six mid cables "
             "leaves a mechanism held only by gravity, so the stroke-to-tension plant has real zeros in the "
             "right half-plane and the integrators move there. The thesis's optimum is unstable on its own "
             "structure too (F0 makes the integrator a low-pass, which does not change that); the high-pass "
             "removes the integrator at DC. The nonlinear runs below use g = 70 behind the high-pass, as the "
             "thesis did.", note=True)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for ax, variant in zip(axes, ("pa1", "pa2")):
        problem, tuned = curves[variant]
        sigma_bound_plot(ax, problem, [], w)
        for label, p_law, K in tuned:       # each on the structure it was tuned on
            ax.semilogx(w / (2 * np.pi), 20 * np.log10(tuning.sigma_bound(p_law, K, w)), "-", label=label)
        ax.set_title(variant.upper().replace("PA", "P_a"))
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16))   # below the axes
    sec.figure(fig, "singular_values_closed_loop.png", "Singular-value bounds, open and closed loop (Figs. 59-62)")


ATTENUATION = [("mode1", "mode 1"), ("mode2", "mode 2"), ("mode3", "mode 3"), ("hinf", "H-inf peak")]


def _attenuation_cell(ours, thesis) -> str:
    text = "\u2013" if ours is None else f"{ours:.1f}"
    return text if thesis is None else f"{text} ({thesis:.1f})"


SIGNAL_HEADS = {"u": "position u", "u_dot": "velocity u'", "phi": "angle \u03c6", "phi_dot": "rate \u03c6'"}


def _table20_rows(result: dict) -> list[dict]:
    """Table 20's layout: one row per axis, 'mean +- spread (thesis)' in % per signal; one seed has no spread
    to give, and a preset that is not the thesis's no thesis column."""
    rows = []
    spread = result["seeds"] > 1
    theirs_all = result.get("thesis_percent")
    for axis in ("x", "y", "z"):
        ours = result["attenuation_percent"][axis]
        cells = {}
        for w, head in SIGNAL_HEADS.items():
            text = f"{ours[w]:.1f}" + (f" \u00b1 {ours['spread'][w]:.1f}" if spread else "")
            cells[head] = text + (f" ({theirs_all[axis][w]:.1f})" if theirs_all else "")
        rows.append({"axis": axis, **cells})
    return rows


PLOT_CAPTIONS = {
    "deviation": "Deviation of the top platform from the undisturbed run, open loop (CTC) against closed loop "
                 "(CTC + IFF): position u, velocity, roll-pitch-yaw angles and rates (eq. 8.4, Figs. 63-64)",
    "cable_forces": "Mid-cable force fluctuations: disturbed minus undisturbed tension of each IFF cable (Fig. 65)",
    "iff_power": "Power the IFF loops take out of the structure, F d(delta)/dt summed over the loops; positive "
                 "dissipates (eq. 8.6, Fig. 66)",
}


def _caption(stem: str) -> str:
    return next((c for prefix, c in PLOT_CAPTIONS.items() if stem.startswith(prefix)), stem.replace("_", " "))


def step_attenuation(rep: Report, s: DemoSettings, figures: dict, ctx: dict) -> None:
    """Open (CTC) against closed loop (CTC + IFF) under the thesis's disturbances (ch. 8.3, Table 20).

    Args:
        rep: the report the section is added to.
        s: the demo's settings.
        figures: the numbers reported, added to.
        ctx: what the steps hand on to the later ones (the plants of each variant, ...).
    """


    executor = SerialExecutor() if s.quick else None       # the quick run is shorter than a pool's start-up
    for dist in s.disturbances:
        res = attenuation.experiment(dist, preset=s.preset, seeds=s.seeds, duration=s.attenuation_duration_s.get(dist),
                                     executor=executor, progress=False)
        fig = {k: v for k, v in res.items() if k != "runs"}
        figures[f"attenuation_{dist}"] = fig
        what = ("Band-limited white noise on the top platform and the base (Table 19)" if dist == "noise"
                else "The 148 N force pulse on the top platform, measured after its falling edge")
        seeds = f"{res['seeds']} seed{'s' if res['seeds'] > 1 else ''}"
        sec = rep.section(f"Vibration suppression in the nonlinear run: {dist} (ch. 8.3, Table 20, Figs. 63-66)",
                          f"{what}; relative average power attenuation (eq. 8.5) of the top platform's deviation "
                          f"from the undisturbed run (eq. 8.4; reference: {res['reference']}), over t >= "
                          f"{res['window_from_s']:.3g} s, {seeds}, the {s.preset} preset's IFF gain "
                          f"({', '.join(f'{g:g}' for g in res['gains_m_per_s'])} m/s), runs of {res['duration_s']:g} s"
                          + (f", the pulse on {res['pulse_direction']}" if dist == "pulse" else "") + ".")
        sec.table(_table20_rows(res), caption="Attenuation in %" + (" (mean \u00b1 spread over the seeds)"
                                                                     if res["seeds"] > 1 else "")
                  + ("; the thesis's Table 20 in brackets" if res.get("thesis_percent") else ""))
        for w in res["warnings"]:      # what in the result contradicts the experiment's purpose
            sec.text(w, note=True)
        if not res["valid"]:
            left = ", ".join(f"{name} at {t:.3g} s" for name, t in res["collapsed_runs"].items())
            sec.text(f"Runs left the reference by more than {1e3 * res['collapse_threshold_m']:g} mm ({left}): their "
                     f"deviations measure the collapse, not the vibration.", note=True)
        with tempfile.TemporaryDirectory() as tmp:
            for path in attenuation.plots(res, tmp):
                p = Path(path)
                sec.image(p.name, p.read_bytes(), _caption(p.stem))
        sec.table(_run_rows(res), units={"largest tracking error": "mm"},
                  caption="The runs: largest distance of the top platform from the reference")
        sec.facts({"IFF gain": ", ".join(f"{g:g}" for g in res["gains_m_per_s"]),
                   "energy the IFF loops took out": [round(e, 4) for e in res["iff_energy_J"]],
                   "share of the window with power flowing in": [f"{100 * x:.1f} %" for x in res["iff_inward_power_fraction"]],
                   "stroke saturations (logged samples)": res["closed_loop"]["stroke_saturations"],
                   "smallest tension, closed loop": [round(x, 1) for x in res["closed_loop"]["min_tension_N"]]},
                  units={"IFF gain": "m/s", "energy the IFF loops took out": "J, per seed",
                         "smallest tension, closed loop": "N, per seed"},
                  caption="The vibration loop in the disturbed closed-loop runs")


def _run_rows(res: dict) -> list[dict]:
    loops = {"ctc": "open loop (CTC)", "ctc+iff": "closed loop (CTC + IFF)"}
    rows = []
    for name, err in res["max_tracking_error_m"].items():
        controller, disturbance, _, seed = name.split(" ")
        rows.append({"run": loops.get(controller, controller), "disturbance": disturbance, "seed": int(seed),
                     "largest tracking error": None if err is None else 1e3 * err})
    return rows


STEPS = [("structure and statics", step_structure), ("open-loop plants along the trajectory", step_plants),
         ("CTC tracking", step_tracking), ("IFF gain synthesis", step_tuning),
         ("open vs closed loop", step_attenuation)]


def run_demo(out_dir: str | Path, quick: bool = False, progress: bool = True) -> DemoResult:
    """The demo: every step in turn, written as one report folder (module docstring).

    Args:
        out_dir: the report's folder.
        quick: the shortened run.
        progress: a progress bar on stderr.

    Returns:
        The :class:`DemoResult`.

    Raises:
        TensdrakeError: ``out_dir`` cannot be written (before anything runs).
    """

    check_writable(str(out_dir), "out", directory=True)
    s = DemoSettings.make(quick)
    start = time.perf_counter()
    made = provenance()
    rep = Report("tensdrake demo: the chapter-8 tensegrity manipulator",
                 "Tensegrity Mechanisms with Active Vibration Suppression, reproduced in Drake"
                 + (" (quick run: shortened settings)" if quick else ""), made=made)
    figures: dict = {}
    ctx: dict = {}
    bar = tqdm(STEPS, desc="demo", unit="step", disable=not progress)
    for name, step in bar:
        bar.set_postfix_str(name)
        t0 = time.perf_counter()
        step(rep, s, figures, ctx)
        figures.setdefault("step_wall_s", {})[name] = time.perf_counter() - t0
    wall = time.perf_counter() - start
    figures["wall_s"] = wall
    figures["made"] = made
    figures["settings"] = dict(s.__dict__)
    meta = rep.section("Settings and versions", "Everything needed to run this report again: the settings of "
                                                "each step, and what the report was made with and when.")
    meta.facts(_settings_facts(s), caption="Settings (tensdrake.diagrams.demo.DemoSettings)")
    meta.facts({"date": made["date"], "commit": made["commit"] or "not a git checkout",
                "local changes": made["local_changes"], **{f"{k} version": v for k, v in made["versions"].items()}},
               caption="Made with")
    meta.file("figures.json", json.dumps(figures, indent=2, default=_plain), "figures.json (every number above)")
    index = rep.write(out_dir)
    return DemoResult(index, figures, wall)


SETTING_LABELS = {"quick": "quick run", "structure": "structure", "preset": "station preset of the nonlinear runs",
                  "operating_times_s": "operating points (s along the motion)",
                  "tracking_duration_s": "CTC tracking run (s)", "disturbances": "disturbances of Table 20",
                  "seeds": "noise realisations", "attenuation_duration_s": "Table 20 runs (s)"}


def _settings_facts(s: DemoSettings) -> dict:
    out = {}
    for key, label in SETTING_LABELS.items():
        v = getattr(s, key)
        if isinstance(v, dict):
            v = {k: "the preset's whole motion" if x is None else x for k, x in v.items() if k in s.disturbances}
        out[label] = v
    return out


def _plain(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return str(x)
