"""The chapter-8 station: CTC tracking (continuous vs sampled), and the cost of the closed loop.

Rows (every run the full thesis trajectory unless --duration says otherwise, no disturbance unless the
row says so): the CTC on the 12 spool cables continuous, at 1 kHz with the spool rate held (the
default), at 1 kHz with the rest lengths held (plain zero-order hold), and the thesis scenario
(preset ``thesis-ctc``: CTC + IFF g = 70 with the 5 Hz high-pass) with the thesis's noise; then a passive
run of the same plant in the same invocation, so that the cost of the closed loop is a ratio measured
under the same load. RTF = simulated / wall time (cpu: process CPU time).

    .venv/bin/python benchmarks/bench_station.py [--duration 1.5] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

from tensdrake.diagrams.experiments.run import RunError, run
from tensdrake.diagrams.scenario import CtcConfig, Scenario, load_scenario, with_disturbance
from tensdrake.diagrams.station import build_station

CTC_CABLES = [1, 2, 3, 4, 5, 6, 13, 14, 15, 16, 17, 18]


def measure(label: str, scenario: Scenario) -> dict:
    t0 = time.perf_counter()
    st = build_station(scenario)
    build = time.perf_counter() - t0
    try:
        s = run(st, progress=False).summary
    except RunError as e:
        return {"case": label, "error": str(e)}
    keys = ("sim_time_s", "wall_s", "cpu_s", "steps", "realtime_factor", "max_tracking_error_m",
            "max_tracking_error_deg", "tracking_error", "min_tension_N", "iff_energy_J", "stroke_saturations")
    return {"case": label, "build_s": build, **{k: s[k] for k in keys}, "ctc": s.get("ctc")}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=1.5)
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    base = Scenario(controller="ctc", duration=a.duration, ctc=CtcConfig(cables=CTC_CABLES))
    cases = [("CTC continuous", replace(base, ctc=replace(base.ctc, sample_period=0.0))),
             ("CTC 1 kHz, spool rate held", base),
             ("CTC 1 kHz, rest lengths held (ZOH)", replace(base, ctc=replace(base.ctc, hold="value"))),
             ("thesis-ctc preset + noise (CTC + IFF g = 70)",
              with_disturbance(replace(load_scenario("thesis-ctc"), duration=a.duration), "noise")),
             ("passive (same plant, rest lengths held)", replace(base, controller="none"))]
    rows = [measure(label, s) for label, s in cases]
    passive = rows[-1]
    for r in rows:
        if "wall_s" in r and "wall_s" in passive:
            r["cost_vs_passive"] = (r["wall_s"] / r["sim_time_s"]) / (passive["wall_s"] / passive["sim_time_s"])
    if a.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'case':44s} {'err mm':>9s} {'err deg':>9s} {'RTF':>7s} {'x passive':>9s}")
    for r in rows:
        if "error" in r:
            print(f"{r['case']:44s} diverged: {r['error'][:80]}")
            continue
        mm = "-" if r["max_tracking_error_m"] is None else f"{r['max_tracking_error_m'] * 1e3:.4g}"
        deg = "-" if r["max_tracking_error_deg"] is None else f"{r['max_tracking_error_deg']:.4g}"
        print(f"{r['case']:44s} {mm:>9s} {deg:>9s} {r['realtime_factor']:7.3g} {r.get('cost_vs_passive', 1):9.3g}")


if __name__ == "__main__":
    main()
