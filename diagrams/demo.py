"""The main job, ``tensdrake demo``: the chapter-8 story end to end, written as one report folder.

Each step computes its figures with the library (nothing here is a result of its own), adds a section
to the report and its numbers to ``figures`` (printed as JSON by the command line). ``quick`` shortens
every step (fewer operating points, shorter runs) so the suite can run the whole chain in about a
minute; the full run takes a few minutes on two cores.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tensdrake import catalog, statics
from tensdrake.report import Report

THESIS = {"pa1_hinf_dB": 91.0, "pa2_hinf_dB": 14.6}


@dataclass
class DemoSettings:
    quick: bool = False
    structure: str = "manipulator"
    operating_times_s: list[float] = field(default_factory=lambda: [0.5, 0.75, 1.0, 1.25, 1.5])  # Table 16
    replay_duration_s: float = 0.3

    @classmethod
    def make(cls, quick: bool) -> "DemoSettings":
        if quick:
            return cls(quick=True, operating_times_s=[0.5, 1.0], replay_duration_s=0.05)
        return cls()


@dataclass
class DemoResult:
    index: Path
    figures: dict
    wall_s: float


def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version
    out = {}
    for p in ("tensdrake", "drake", "numpy", "scipy", "control", "slycot", "numba", "matplotlib"):
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = None
    return out


# --------------------------------------------------------------------------------------------------
# Steps
# --------------------------------------------------------------------------------------------------

def step_structure(rep: Report, s: DemoSettings, figures: dict) -> None:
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


def step_plants(rep: Report, s: DemoSettings, figures: dict) -> None:
    """P_a1 / P_a2 at the operating points (Table 16), their open-loop norms, modes and singular values."""
    import matplotlib.pyplot as plt

    from diagrams.vibration_plants import assemble, disturbance_channels, hinf, operating_point, vibration_plant
    from tensdrake.modal import modal_analysis
    from tensdrake.trajectory import ReferenceMotion

    model = catalog.load(s.structure)
    motion = ReferenceMotion(model)
    ops = [operating_point(model, t, motion, "dynamics") for t in s.operating_times_s]
    rows, plants = [], {}
    for variant in ("pa1", "pa2"):
        ps = [vibration_plant(model, op, variant) for op in ops]
        plants[variant] = ps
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
    ax.legend(fontsize=7, ncol=3)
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
        ax.legend(fontsize=7)
    sec.figure(fig, "singular_values_open_loop.png", "Open-loop singular-value bounds per operating point")


def _sigma_max(sys, w) -> np.ndarray:
    import control
    return np.asarray(control.singular_values_response(sys, w).magnitude)[0, 0, :]


def step_replay(rep: Report, s: DemoSettings, figures: dict) -> None:
    from pydrake.geometry import Meshcat, MeshcatParams

    from diagrams.simulation import simulate
    model = catalog.load(s.structure)
    meshcat = Meshcat(MeshcatParams(port=0))
    res = simulate(model, s.replay_duration_s, meshcat=meshcat, record=True, progress=False)
    figures["replay"] = {"duration_s": s.replay_duration_s, "wall_s": res.wall_s}
    sec = rep.section("Meshcat replay",
                      "The manipulator held at home (passive, bilateral cables); cables blue to red by tension, "
                      "green while pushing. Drag to rotate; the replay works offline.")
    sec.embed("replay.html", meshcat.StaticHtml(), f"{s.replay_duration_s:g} s at home")


STEPS = [("structure and statics", step_structure), ("open-loop plants along the trajectory", step_plants),
         ("Meshcat replay", step_replay)]


def run_demo(out_dir: str | Path, quick: bool = False, progress: bool = True) -> DemoResult:
    from tqdm import tqdm

    s = DemoSettings.make(quick)
    start = time.perf_counter()
    rep = Report("tensdrake demo: the chapter-8 tensegrity manipulator",
                 "Tensegrity Mechanisms with Active Vibration Suppression, reproduced in Drake"
                 + (" (quick run: shortened settings)" if quick else ""))
    figures: dict = {}
    bar = tqdm(STEPS, desc="demo", unit="step", disable=not progress)
    for name, step in bar:
        bar.set_postfix_str(name)
        step(rep, s, figures)
    wall = time.perf_counter() - start
    figures["wall_s"] = wall
    meta = rep.section("Settings and versions", "Everything needed to run this report again.")
    meta.json({"settings": s.__dict__, "versions": _versions()})
    meta.file("figures.json", json.dumps(figures, indent=2, default=float), "figures.json (every number above)")
    index = rep.write(out_dir)
    return DemoResult(index, figures, wall)
