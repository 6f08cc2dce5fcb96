"""Wall time of the gain synthesis on P_a1 (five operating points of Table 16), and of its inner loop.

Targets: single-gain tuning under 5 s, multi-gain under 60 s. Rows:

* the peak gain of one closed loop: ``tensdrake.control.lti.peak_gain`` against ``control.linfnorm``
  (the same loop, the same process: their ratio is what the machine's load does not change);
* single-gain IFF with the force high-pass, the default search (stable with a 6 dB margin);
* single-gain IFF as the thesis searched (fminsearch from g = 0 on the sigma-bound peak);
* multi-gain IFF with the high-pass (Nelder-Mead in log gains from the single optimum, constrained);
* multi-gain IFF as the thesis searched (fminsearch from the single optimum);
* single-gain with NLopt COBYLA through Drake's MathematicalProgram (4 starts).

The plant is linearised first (not timed) or read with ``--plants FILE.npz`` (``tensdrake plant --out``).
CPU time is printed beside wall time: on a shared machine the wall time includes the others' load.

    .venv/bin/python benchmarks/bench_tuning.py [--plants pa1.npz] [--skip-multi] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import control
from threadpoolctl import threadpool_limits

from tensdrake import catalog
from tensdrake.control import lti, tuning
from tensdrake.diagrams.plant_study import THESIS_TIMES
from tensdrake.diagrams.tuning_study import tuning_problem


def _problem(path):
    return tuning_problem(catalog.load("manipulator"), "pa1", THESIS_TIMES, "dynamics", plants_file=path)[0]


def _timed(label, fn, rows):
    print(f"  {label} ...", file=sys.stderr, flush=True)
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    rows.append({"case": label, "wall_s": time.perf_counter() - t, "cpu_s": time.process_time() - c})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", help="P_a1 from `tensdrake plant manipulator --plant pa1 --out FILE.npz`")
    ap.add_argument("--skip-multi", action="store_true", help="leave out the multi-gain searches (minutes)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    pr = _problem(a.plants)
    build_s = time.perf_counter() - t0
    rows = []
    # the inner loop: one closed loop at T/2, g = 4e3 (no high-pass)
    law = tuning.SingleIFF(pr)
    lp = pr.plants[2]
    A, B, C, D = lp.close(*law.matrices([4e3]))
    with threadpool_limits(1, user_api="blas"):
        lti.peak_gain(A, B, C, D)      # compile the kernel
        n = 20
        t = time.perf_counter()
        for _ in range(n):
            ours = lti.peak_gain(A, B, C, D)
        t_ours = (time.perf_counter() - t) / n
        t = time.perf_counter()
        for _ in range(n):
            ref = control.linfnorm(control.ss(A, B, C, D))
        t_ref = (time.perf_counter() - t) / n
    inner = {"states": A.shape[0], "peak_gain_ms": 1e3 * t_ours, "linfnorm_ms": 1e3 * t_ref,
             "speedup": t_ref / t_ours, "relative_difference": abs(ours[0] / ref[0] - 1)}
    results = {}
    results["single_highpass"] = _timed("single gain + high-pass (default search)",
                                        lambda: tuning.tune(pr, tuning.SingleIFF(pr, highpass=True)), rows)
    results["single_thesis"] = _timed("single gain as the thesis (fminsearch from 0)",
                                      lambda: tuning.tune(*tuning.thesis_structure(pr, "single"), as_thesis=True), rows)
    results["single_nlopt"] = _timed("single gain + high-pass, NLopt COBYLA x4 starts",
                                     lambda: tuning.tune(pr, tuning.SingleIFF(pr, highpass=True), method="nlopt"), rows)
    if not a.skip_multi:
        results["multi_highpass"] = _timed("multi-gain + high-pass (default search)",
                                           lambda: tuning.tune(pr, tuning.MultiIFF(pr, highpass=True)), rows)
        results["multi_thesis"] = _timed("multi-gain as the thesis (fminsearch from the single optimum)",
                                         lambda: tuning.tune(*tuning.thesis_structure(pr, "multi"), as_thesis=True),
                                         rows)
    for row, (key, r) in zip(rows, results.items()):
        row.update({"evaluations": r.evaluations, "hinf_closed_dB": r.hinf_closed_dB,
                    "gains": None if r.params is None else r.params.tolist(),
                    "stable": None if r.evaluation is None else r.evaluation.stable_all,
                    "target_s": 5.0 if key.startswith("single") else 60.0})
    out = {"plant_build_s": build_s, "distinct_operating_points": len(pr.unique), "inner_loop": inner, "rows": rows}
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"P_a1, {len(pr.plants)} operating points ({len(pr.unique)} distinct), plant {'read' if a.plants else 'built'} "
          f"in {build_s:.1f} s")
    print(f"inner loop ({inner['states']} states): peak_gain {inner['peak_gain_ms']:.1f} ms, linfnorm "
          f"{inner['linfnorm_ms']:.1f} ms (x{inner['speedup']:.2f}), relative difference {inner['relative_difference']:.1e}")
    for r in rows:
        print(f"  {r['case']:62s} {r['wall_s']:7.2f} s wall ({r['cpu_s']:6.2f} s cpu, target {r['target_s']:.0f} s), "
              f"{r['evaluations']:5d} evaluations, {r['hinf_closed_dB']:.2f} dB, stable {r['stable']}")


if __name__ == "__main__":
    main()
