"""The search behind manipulator-prestressed for the joint-space ch. 8 motion (tensdrake/catalog.py:
PRESTRESSED_POSE, PRESTRESSED_CABLES).

The motion of a structure at another home is the thesis's motion in joint space (diagrams/trajectory_loads.py,
``"joints"``). The design found for the cable-length command (benchmarks/prestress_design.py) does not hold
it: at its pose even all 36 candidate cables together have no tension-only distribution near the peak.
So the pose moves again, searched with the same lexicographic goal (fewest added cables, then the smallest
pose change, then the least added length):

  0. explore: seeded stage poses (half uniform, half about the previous design pose) where every candidate
     together can prestress home (LP); ranked by the *signed* relaxation margin at 7 instants
     (tensdrake.prestress.tension_margin(signed=True): below zero it says how hard a cable would have to
     push, so it has a direction where the plain margin is -inf);
  1. Nelder-Mead from the best explored poses on d + 0.05 m/N max(0, target - signed margin) at 11 instants
     (every candidate available), target --target (default 15 N);
  2. the MILP (21 instants) at the accepted poses; then alternate (benchmarks/prestress_design.py's step 3:
     the pose nearest home with those cables and margin >= 12 N, the MILP there);
  3. the check: the tension margin LP every 1 ms of the whole motion [t0, t_end] with the cables chosen, and
     the conditioning of all cables' Jacobian there.

    .venv/bin/python benchmarks/prestress_joint_design.py [--samples 600] [--target 15] [--out FILE]
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from scipy.optimize import minimize

from tensdrake import catalog, prestress as ps
from tensdrake.diagrams.trajectory_loads import design_times, motion_loads, reference_motion
from tensdrake.kinematics import Kinematics

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from prestress_design import alternate, finish, loads_for  # noqa: E402


def relaxation(base, pose, n):
    """Signed relaxation margin (N) of a stage pose along the joint-space motion at n + 1 instants."""
    moved = ps.model_at_pose(base, pose.q(base))
    motion = reference_motion(moved, motion="joints")
    loads = motion_loads(moved, design_times(motion, n), motion=motion)
    allc = ps.with_added_cables(moved, ps.candidate_cables(moved))
    return ps.tension_margin(allc, loads, ps.T_MAX, range(len(base.cables)), signed=True).worst[0]


def explore(base, n, seed, log):
    rng = np.random.default_rng(seed)
    prev = np.array(catalog.PRESTRESSED_POSE)
    found = []
    for i in range(n):
        if i % 2:
            x = prev + rng.normal(0, [0.25, 0.25, 0.25, 0.25, 0.5, 0.08])
        else:
            x = np.r_[rng.uniform(-1.3, 1.3, 4), rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 0.8)]
        pose = ps.StagePose.from_vector(x)
        moved = ps.model_at_pose(base, pose.q(base))
        allc = ps.with_added_cables(moved, ps.candidate_cables(moved))
        if ps.prestress_margin(allc, required=range(len(base.cables))) < 0.05:
            continue
        m = relaxation(base, pose, 6)
        found.append((m, pose))
        if len(found) % 20 == 0:
            best = max(found, key=lambda r: r[0])
            log(f"explore {i + 1}/{n}: {len(found)} prestressable, best signed margin {best[0]:.1f} N")
    found.sort(key=lambda r: -r[0])
    return found


def refine(base, start, target, max_evals, log, tag):
    history = []

    def cost(x):
        pose = ps.StagePose.from_vector(x)
        d = ps.node_displacement(base, pose.q(base))
        m = relaxation(base, pose, 10)
        history.append((pose, d, m))
        if len(history) % 10 == 0:
            log(f"refine {tag} eval {len(history)}: {d:.4f} m, signed margin {m:.1f} N")
        return d + 0.05 * max(0.0, target - m)

    minimize(cost, start.vector(), method="Nelder-Mead", options={"maxfev": max_evals, "xatol": 1e-4, "fatol": 1e-5})
    return history


def check(base, pose, added, t_min, step=1e-3):
    """Margin every ``step`` s of the whole motion, and all cables' conditioning there."""
    moved = ps.model_at_pose(base, pose.q(base))
    design = ps.prestressed_model(moved, added, t_min)
    motion = reference_motion(design, motion="joints")
    tr = motion.trajectory
    times = np.r_[0.0, tr.t0 + 1e-9, np.arange(tr.t0 + step, tr.t_end - 1e-9, step), tr.t_end - 1e-9]
    loads = motion_loads(design, times, motion=motion)
    mg = ps.tension_margin(design, loads)
    kin = Kinematics(design)
    cond = np.array([(lambda sv: sv[-1] / sv[0])(np.linalg.svd(kin.cable_jacobian(q), compute_uv=False))
                     for q in loads.q])
    k, c = int(np.argmin(mg.best_min_tension)), int(np.argmin(cond))
    return {"check_instants": int(times.size), "check_step_s": step, "min_tension_N": float(mg.best_min_tension[k]),
            "min_tension_time_s": float(times[k]), "conditioning_all_cables": float(cond[c]),
            "conditioning_time_s": float(times[c])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=600, help="stage poses to explore")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--starts", type=int, default=2, help="explored poses to refine from")
    ap.add_argument("--target", type=float, default=15.0)
    ap.add_argument("--t-min", type=float, default=10.0, dest="t_min")
    ap.add_argument("--max-evals", type=int, default=150, dest="max_evals")
    ap.add_argument("--start", help="comma-separated stage pose vector: skip the exploration")
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    args.motion = "joints"          # for prestress_design.alternate
    base = catalog.load("manipulator")
    started = time.perf_counter()
    log = lambda *a: print(f"[{time.perf_counter() - started:7.0f} s]", *a, file=sys.stderr, flush=True)  # noqa: E731

    def milp_at(pose):
        moved = ps.model_at_pose(base, pose.q(base))
        return ps.select_cables(moved, loads_for(21, "joints")(moved), args.t_min)

    if args.start:
        starts = [ps.StagePose.from_vector([float(v) for v in args.start.split(",")])]
    else:
        found = explore(base, args.samples, args.seed, log)
        log("explored:", [(round(m, 1), [round(v, 3) for v in p.vector()]) for m, p in found[:5]])
        starts = [p for _, p in found[:args.starts]]
    rows = []
    for i, start in enumerate(starts):
        hist = refine(base, start, args.target, args.max_evals, log, i)
        ok = sorted([h for h in hist if h[2] >= args.target], key=lambda h: h[1])
        picks = ok[:1] + sorted(ok, key=lambda h: -h[2])[:2]
        for pose, d, m in {tuple(p.vector()): (p, d, m) for p, d, m in picks}.values():
            sel = milp_at(pose)
            log(f"start {i}: MILP at {d:.4f} m (margin {m:.1f} N): "
                f"{len(sel.added) if sel.feasible else 'infeasible'} cables {sel.added}")
            if sel.feasible:
                rows.append((len(sel.added), d, pose, sel))
    if not rows:
        log("no feasible design found")
        return 1
    fewest = min(r[0] for r in rows)
    branches = sorted((r for r in rows if r[0] == fewest), key=lambda r: r[1])[:2]
    finals = [alternate(base, args, milp_at, b[2], b[3], b[1], log, tag=f"{i}") for i, b in enumerate(branches)]
    count, d, pose, sel = min(finals, key=lambda r: (r[0], r[1]))
    log("checking every 1 ms ...")
    return finish(args, pose, d, sel, started, {"motion": "joints", **check(base, pose, sel.added, args.t_min)})


if __name__ == "__main__":
    sys.exit(main())
