"""Why the feedback set-up (preset thesis-ctc-unlimited) collapses, measured: the nonlinear runs and the linear truth beside them.

Nonlinear rows (full thesis trajectory, thesis station: bilateral cables, CTC Kp = 300 on the 12 spool
cables at 1 kHz, IFF on cables 7-12 behind the 5 Hz high-pass): the IFF gain, the high-pass, the CTC
knowing the strokes, the piezo's +-60 um range, the Table 19 noise (three realisations), and the gain
``tensdrake tune manipulator --plant pa2 --with-highpass --with-ctc --trajectory-stroke 60`` returns
(``--tuned``). Linear rows: the largest real part of the closed loop (station with the continuous CTC,
IFF + high-pass) at the cycle's peak (t = 1 s) against the gain, and the peak stroke the law commands in
answer to the loop cables' tensions along the reference (inverse dynamics), both from tensdrake.

    .venv/bin/python benchmarks/bench_collapse.py [--tuned 31.8] [--quick] [--json]

Several minutes (about 20 runs of 1.5 s); on the shared machine the wall times mean little.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from tensdrake.control.tuning import Problem, SingleIFF
from tensdrake.diagrams.experiments.run import RunError, run
from tensdrake.diagrams.scenario import load_scenario, with_disturbance
from tensdrake.diagrams.station import build_station
from tensdrake.diagrams.station_linearization import ctc_loop_plants
from tensdrake.systems import disturbances as dist


def _case(label, s):
    try:
        r = run(build_station(s), progress=False).summary
    except RunError as e:
        return {"case": label, "error": str(e)}
    return {"case": label, "max_error_mm": 1e3 * r["max_tracking_error_m"], "max_error_deg": r["max_tracking_error_deg"],
            "min_tension_N": r["min_tension_N"], "iff_energy_J": r["iff_energy_J"],
            "saturated_samples": r["stroke_saturations"], "wall_s": r["wall_s"],
            # the runner's loss-of-equilibrium monitor stops a collapsing run: its time and cause
            "stopped": r.get("stopped")}


def nonlinear(tuned: float, quick: bool) -> list[dict]:
    th = load_scenario("thesis-ctc")
    unlimited = replace(th, piezo=replace(th.piezo, half_range=0.0))
    g = lambda s, x: replace(s, loop=replace(s.loop, gains=[x]))        # noqa: E731
    cases = [("CTC alone (g = 0)", g(unlimited, 0.0)),
             ("g = 70, no stroke limit (the thesis's model)", g(unlimited, 70.0)),
             ("g = 50, no stroke limit", g(unlimited, 50.0)),
             (f"g = {tuned:g} (tuned), no stroke limit", g(unlimited, tuned)),
             ("g = 70, +-60 um stroke (thesis-ctc preset)", g(th, 70.0)),
             ("g = 70, no high-pass", replace(g(unlimited, 70.0), sensor=replace(th.sensor, highpass_hz=0.0))),
             ("g = 70, CTC compensating the strokes", replace(g(unlimited, 70.0), ctc=replace(th.ctc, loop_strokes="compensated")))]
    if not quick:
        for k, (top, base) in enumerate([(dist.DEFAULT_TOP_SEED, dist.DEFAULT_BASE_SEED), (101, 201), (102, 202)]):
            def noisy(s):
                n = with_disturbance(s, "noise")
                return replace(n, top_wrench=replace(n.top_wrench, noise=dist.thesis_top_noise(top)),
                               base_motion=replace(n.base_motion, noise=dist.thesis_base_noise(base)))
            cases += [(f"noise #{k + 1}: CTC alone", noisy(g(unlimited, 0.0))),
                      (f"noise #{k + 1}: g = {tuned:g}, no stroke limit", noisy(g(unlimited, tuned))),
                      (f"noise #{k + 1}: g = 70, +-60 um stroke", noisy(g(th, 70.0)))]
    return [_case(label, s) for label, s in cases]


def linear(gains) -> list[dict]:
    plants, _ = ctc_loop_plants([1.0])
    law = SingleIFF(Problem.from_statespaces(plants, [1.0], 179e3, 1e6), highpass=True)
    lp = law.problem.plants[0]
    rows = []
    for x in gains:
        p = np.linalg.eigvals(lp.close(*law.matrices([x]))[0])
        p = p[np.abs(p) > 1e-6]
        k = int(np.argmax(p.real))
        rows.append({"gain_m_s": x, "max_real_part_1_s": float(p[k].real), "at_Hz": float(abs(p[k].imag) / (2 * np.pi))})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tuned", type=float, default=31.8, help="the tuned gain to check (m/s)")
    ap.add_argument("--quick", action="store_true", help="no noise rows")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out = {"linear_at_peak": linear([0.0, 35.0, 70.0, 300.0, 1200.0, 1400.0]), "nonlinear": nonlinear(a.tuned, a.quick)}
    if a.json:
        print(json.dumps(out, indent=1))
        return
    print("closed loop with the CTC at t = 1 s (linear): gain m/s -> largest real part 1/s")
    for r in out["linear_at_peak"]:
        print(f"  {r['gain_m_s']:7.1f}  {r['max_real_part_1_s']:+8.3f}  ({r['at_Hz']:.1f} Hz)")
    print("nonlinear runs, 1.5 s: max error mm / deg, min tension N, IFF energy J, saturated samples "
          "(a collapsing run is stopped by the loss-of-equilibrium monitor: its figures are up to the stop)")
    for r in out["nonlinear"]:
        if "error" in r:
            print(f"  {r['case']:48s} {r['error']}")
            continue
        print(f"  {r['case']:48s} {r['max_error_mm']:7.2f} {r['max_error_deg']:6.2f} {r['min_tension_N']:9.0f} "
              f"{r['iff_energy_J'] if r['iff_energy_J'] is not None else float('nan'):8.3f} {r['saturated_samples']:5d}"
              + (f"  stopped at {r['stopped'].get('time_s', float('nan')):.3f} s ({r['stopped'].get('cause')})"
                 if r.get("stopped") else ""))


if __name__ == "__main__":
    main()
