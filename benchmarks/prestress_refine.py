"""Refine the earlier manipulator-prestressed's home pose (catalog.LENGTH_COMMAND_POSE) so that the ch. 8
cable-length command stays away from a fold of the length map (tensdrake.prestress.length_map_conditioning),
keeping its added cables. (Superseded: the joint-space motion has no such fold, see
benchmarks/prestress_joint_design.py.)

Why: from the design pose of benchmarks/prestress_design.py the thesis's cable-length command passes
near a singularity of the 18 original cables' length map at t = 0.566 s (sigma_min/sigma_max 3.8e-4;
the thesis home's worst along its motion is 8.3e-3): the commanded structure swings 3 cm in ~10 ms with
accelerations of 5.7e4 (rad or m)/s^2, and for ~5 ms no tensions <= 1 kN balance the loads. The pose
search sampled 11 instants of the half cycle, the final check 100 of the cycle (10 ms apart): both step
over it. This search adds the conditioning, sampled every 5 ms, to the pose search's penalty:

    cost = d + 0.05 m/N max(0, target - margin) + 0.2 m max(0, ln(c* / c)),

d the RMS node displacement from the thesis home, margin the tension margin (11 instants, the given
cables), c the smallest conditioning along the half cycle, c* the floor asked (--conditioning).
Nelder-Mead from the current design pose; the result is checked at 1001 instants (margin) and printed.

    .venv/bin/python benchmarks/prestress_refine.py [--conditioning 4e-3] [--target 12] [--max-evals 300] [--step 0.01]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
from scipy.optimize import minimize

from tensdrake import catalog, prestress as ps
from tensdrake.diagrams.trajectory_loads import check_times, design_times, motion_loads, reference_motion
from tensdrake.io import write_json
from tensdrake.model import ModelError
from tensdrake.trajectory import TrajectoryError


def half_cycle(motion, n=251):
    tr = motion.trajectory
    return np.linspace(tr.t0 + 1e-9, tr.t0 + tr.period / 2, n)


def evaluate_pose(base, pose, added, samples=11, dense=101):
    """(displacement, margin, conditioning, its time) of a stage pose with these added cables."""
    moved = ps.model_at_pose(base, pose.q(base))
    d = ps.node_displacement(base, pose.q(base))
    try:
        motion = reference_motion(moved, motion="lengths")
        cond, tc = ps.length_map_conditioning(motion, half_cycle(motion, dense))
        loads = motion_loads(moved, design_times(motion, samples), motion=motion)
    except (ModelError, TrajectoryError):
        return d, -math.inf, 0.0, math.nan
    margin = ps.tension_margin(ps.with_added_cables(moved, added), loads).worst[0]
    return d, margin, cond, tc


def main(argv=None) -> int:

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conditioning", type=float, default=4e-3)
    ap.add_argument("--target", type=float, default=12.0, help="tension margin asked at 11 instants, N")
    ap.add_argument("--max-evals", type=int, default=300, dest="max_evals")
    ap.add_argument("--start", help="comma-separated stage pose vector (default: catalog.LENGTH_COMMAND_POSE)")
    ap.add_argument("--step", type=float, default=0.01, help="initial simplex step (rad, m)")
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    base = catalog.load("manipulator")
    added = list(catalog.LENGTH_COMMAND_CABLES)
    start = [float(v) for v in args.start.split(",")] if args.start else list(catalog.LENGTH_COMMAND_POSE)
    t0 = time.perf_counter()
    best, history = [None], []

    def cost(x):
        pose = ps.StagePose.from_vector(x)
        d, mg, c, tc = evaluate_pose(base, pose, added)
        ok = mg >= args.target and c >= args.conditioning
        history.append((list(map(float, x)), d, mg, c))
        if ok and (best[0] is None or d < best[0][1]):
            best[0] = (list(map(float, x)), d, mg, c, tc)
        print(f"[{time.perf_counter() - t0:6.0f} s] eval {len(history)}: d {d:.4f} m margin {mg:.2f} N "
              f"cond {c:.2e} at {tc:.3f} s{' ok' if ok else ''}", file=sys.stderr, flush=True)
        pen_m = max(0.0, args.target - mg) if math.isfinite(mg) else 1e3
        pen_c = math.log(args.conditioning / c) if c > 0 else 50.0
        return d + 0.05 * pen_m + 0.2 * max(0.0, pen_c)

    minimize(cost, np.array(start), method="Nelder-Mead",
             options={"maxfev": args.max_evals, "xatol": 1e-4, "fatol": 1e-5,
                      "initial_simplex": np.array(start) + np.vstack([np.zeros(6), args.step * np.eye(6)])})
    if best[0] is None:
        print(json.dumps({"found": False, "evaluations": len(history)}))
        return 1
    x, d, mg, c, tc = best[0]
    pose = ps.StagePose.from_vector(x)
    moved = ps.model_at_pose(base, pose.q(base))
    motion = reference_motion(moved, motion="lengths")
    design = ps.prestressed_model(moved, added, 10.0)
    dense = check_times(motion, 1001)
    check = ps.check_along(design, motion_loads(design, dense, motion=motion), 10.0)
    out = {"found": True, "pose_vector": x, "pose": pose.as_dict(), "displacement_m": d, "margin_11_N": mg,
           "conditioning": c, "conditioning_time_s": tc,
           "check_1001": {"feasible": check.all_feasible, "min_tension_N": check.min_tension,
                          "best_floor_N": check.best_floor_min, "best_floor_time_s": check.best_floor_time,
                          "max_tension_N": check.max_tension},
           "evaluations": len(history), "wall_s": time.perf_counter() - t0}
    print(json.dumps(out, indent=1))
    if args.out:
        write_json(args.out, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
