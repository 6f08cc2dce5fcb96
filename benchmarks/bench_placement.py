"""Placement solvers: time and optimality gap, exact vs GA vs brute force.

    .venv/bin/python benchmarks/bench_placement.py            # everything (~10-20 min on 2 busy cores)
    .venv/bin/python benchmarks/bench_placement.py --quick    # the tower and the S3 only
    .venv/bin/python benchmarks/bench_placement.py --only tower-6 [--time-limit 60]

Prints, for each case, wall and CPU time (CPU is the fairer figure on a shared machine: the solvers are
single-threaded except HiGHS) and the gap to the proven optimum.

* S3 simplex, balanced sensitivity (ch. 6), n = 1..12: exact (Drake MixedIntegerBranchAndBound on the
  McCormick + RLT MILP) vs enumeration vs the Table 13 GA.
* The tower (15 cables), DEGC / DEGO / balanced criterion over the 7 spiral operating points, basis-free,
  every n: the whole curve exact (engine auto = enumeration, and the MILP engines bnb and highs), brute
  force, GA over seeds. Target: the whole curve exact in < 1 s.
* tower-6 (96 cables), DEGC at its model configuration, basis-free (33 repeated pairs): every mode (99)
  and the first 12 modes, exact (engine auto: enumeration for n <= 3 and n >= 93, HiGHS between) with a
  time limit per n, GA and local search. Target: exact in < 60 s with the gap closed.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tensdrake import catalog, fem
from tensdrake.placement import gramian, operating_points as opm, sensitivity, study
from tensdrake.placement.heuristic import enumerate_best, local_search
from tensdrake.placement.milp import solve_exact
from tensdrake.placement.responses import thesis_table


def timed(f, *a, **k):
    w, c = time.perf_counter(), time.process_time()
    out = f(*a, **k)
    return out, time.perf_counter() - w, time.process_time() - c


def ga_misses(obj_of_n, optimum_of_n, ns, seeds):
    misses, worst, secs = 0, 0.0, 0.0
    for n in ns:
        obj = obj_of_n(n)
        for s in seeds:
            p, w, _ = timed(study.solve, obj, n, "ga", seed=s)
            secs += w
            gap = optimum_of_n[n] - p.objective
            misses += gap > 1e-9 * max(1.0, abs(optimum_of_n[n]))
            worst = max(worst, gap)
    return misses, len(ns) * len(seeds), worst, secs


def bench_s3(seeds):
    obj = sensitivity.sensitivity_objective(thesis_table())
    ex, w, c = timed(study.sensitivity_study, obj, "all", "exact", engine="bnb")
    br, wb, cb = timed(study.sensitivity_study, obj, "all", "brute")
    gap = max(abs(a["objective"] - b["objective"]) for a, b in zip(ex, br))
    opt = {r["n"]: r["objective"] for r in ex}
    m, runs, worst, gs = ga_misses(lambda n: obj, opt, range(1, 13), seeds)
    print(f"S3 sensitivity, n = 1..12: exact (bnb) {w:.3f} s wall / {c:.3f} s CPU, all proven "
          f"{all(r['proven_optimal'] for r in ex)}; brute {wb:.3f} s; max |exact - brute| {gap:.1e}; "
          f"GA misses {m}/{runs} runs (worst gap {worst:.3g}, {gs:.1f} s)")


def bench_tower(seeds, engines):
    ops, w_ops, _ = timed(opm.spiral_operating_points)
    data = opm.operating_point_modal_data(ops)
    print(f"tower: 7 spiral operating points in {w_ops:.2f} s (nonlinear statics, continuation)")
    for kind in ("degc", "dego", "debi"):
        for engine in engines:
            res, w, c = timed(study.vibration_study, data, kind, "all", engine=engine)
            recs = res["records"]
            solve = sum(r["solve_s"] for r in recs)
            print(f"  {kind} whole curve (n = 1..15), exact/{engine}: {w:.2f} s wall, {c:.2f} s CPU "
                  f"(placement solves {solve:.2f} s, normalisers {sum(r['normalisers_s'] for r in recs):.2f} s); "
                  f"proven {sum(r['proven_optimal'] for r in recs)}/15")
            if engine == engines[0]:
                energies = gramian.mode_energies(data, kind)
                crits = {n: gramian.build_criterion(energies, n, kind) for n in range(1, 15)}
                t0 = time.perf_counter()
                opt = {n: enumerate_best(crits[n].objective, n)[0] for n in crits}
                tb = time.perf_counter() - t0
                chosen = {r["n"]: np.array([x in r["cables"] for x in data[0].candidates], float) for r in recs}
                gaps = [opt[n] - crits[n].objective(chosen[n])[0] for n in crits]
                m, runs, worst, gs = ga_misses(lambda n: crits[n].objective, opt, range(1, 15), seeds)
                print(f"    brute force n = 1..14: {tb:.2f} s, max (brute - exact) {max(gaps):.1e}; "
                      f"GA (Table 13) misses {m}/{runs} runs, worst gap {worst:.3g} ({gs:.1f} s)")


def bench_tower6(time_limit, sizes, engines):
    model = catalog.load("tower-6")
    F = fem.assemble(model)
    op = gramian.modal_data(F)
    print(f"tower-6: {len(op.candidates)} cables, {op.n_modes} modes, "
          f"{sum(c.size == 2 for c in gramian.clusters(op.omega))} repeated pairs")
    for label, modes in (("all modes", None), ("first 12 modes", range(12))):
        energies = gramian.mode_energies([op], "degc", modes=modes)
        total = {e: 0.0 for e in engines}
        for n in sizes:
            crit, tn, _ = timed(gramian.build_criterion, energies, n, "degc")
            ls, tl, _ = timed(local_search, crit.objective, n)
            v_ls = float(crit.objective(ls)[0])
            ga, tg, _ = timed(study.solve, crit.objective, n, "ga", seed=0)
            line = [f"  {label}, n = {n:2d}: normalisers {tn:.2f} s; local search {v_ls:.4f} ({tl:.2f} s); "
                    f"GA {ga.objective:.4f} ({tg:.1f} s)"]
            for engine in engines:
                p, w, c = timed(solve_exact, crit.objective, n, engine=engine, time_limit=time_limit)
                total[engine] += w
                state = "proven" if p.proven else f"NOT proven, bound {p.bound:.4f}"
                line.append(f"exact/{engine} {p.objective:.4f} {state} ({w:.1f} s wall, {c:.1f} s CPU)")
            print("; ".join(line), flush=True)
        print(f"  {label}: total exact time over n = {list(sizes)}: " +
              ", ".join(f"{e} {t:.1f} s" for e, t in total.items()))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="S3 and the tower only")
    ap.add_argument("--only", choices=("s3", "tower", "tower-6"), help="one part only")
    ap.add_argument("--time-limit", type=float, default=60.0, help="tower-6: seconds per exact solve (default 60)")
    args = ap.parse_args()
    seeds = range(5) if args.quick else range(20)
    if args.only in (None, "s3"):
        bench_s3(seeds)
    if args.only in (None, "tower"):
        bench_tower(seeds, ("auto", "bnb") if args.quick else ("auto", "bnb", "highs"))
    if not args.quick and args.only in (None, "tower-6"):
        bench_tower6(args.time_limit, (1, 2, 3, 6, 12, 24, 48, 90, 95), ("auto",))


if __name__ == "__main__":
    main()
