"""The search behind the earlier manipulator-prestressed, for the thesis's cable-length command from the
design's home (tensdrake/catalog.py: LENGTH_COMMAND_POSE, LENGTH_COMMAND_CABLES; ``--motion joints``: the
same search for the joint-space motion; benchmarks/prestress_joint_design.py is the one behind today's
PRESTRESSED_POSE).

The design problem, lexicographically: fewest added cables (each is a new spool: hardware), then the
smallest home-pose change (the same bodies and joints, other cable lengths: no hardware), then the
least added length. The thesis's own home admits no solution at all (a motion shortens every possible
cable: ``tensdrake prestress manipulator --pose home``), so the pose must move. The pose is continuous,
the cable set discrete; the search alternates:

  0. explore (``--explore``): seeded random stage poses; keep those where every candidate cable together
     can prestress home (LP) and the ch. 8 command is reachable; the relaxation margin along the motion
     (all candidates available, loads by inverse dynamics) ranks them;
  1. pose for the relaxation: the stage pose nearest the thesis home with relaxation margin >= 15 N
     (tensdrake.prestress.refine_pose, Nelder-Mead on an exact penalty), from the best explored pose;
  2. cables: the MILP (fewest, then shortest) at poses step 1 accepted: its end, the four with the largest
     margins and four spread over the displacement; keep the best (count, displacement);
  3. alternate, from each pose tied at the fewest cables in step 2: the pose nearest home with *those*
     cables and margin >= 12 N, then the MILP there; the previous cables stay feasible, so the count
     never rises; stop when neither improves; keep the best branch.

``--from-pose`` skips steps 0-2 and alternates from that pose (the MILP there gives its cables).

The loads in the pose searches use 11 instants of the half cycle (the MILP 21, the final check 100):
the 12 and 15 N targets leave room for what the sparser sampling misses. Expect ~1 h on a loaded
2-core machine. Prints the design and writes it as JSON (--out).

    .venv/bin/python benchmarks/prestress_design.py [--explore] [--start x1,...,x6] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from tensdrake import catalog, prestress as ps
from tensdrake.diagrams.trajectory_loads import design_times, motion_loads, reference_motion
from tensdrake.io import write_json
from tensdrake.trajectory import TrajectoryError

# the best pose of the seeded exploration (step 0, seed 7, 4000 samples): relaxation margin 10.9 N
EXPLORED_START = (math.radians(41.2), math.radians(8.7), math.radians(-64.7), math.radians(2.4),
                  math.radians(-93.3), 0.324)


def loads_for(samples: int, motion_kind: str = "lengths"):
    def f(moved):
        motion = reference_motion(moved, motion=motion_kind)
        return motion_loads(moved, design_times(motion, samples), motion=motion)
    return f


def explore(base, n: int = 4000, seed: int = 7, keep: int = 8, motion: str = "lengths") -> list[tuple[float, ps.StagePose]]:
    rng = np.random.default_rng(seed)
    found = []
    for _ in range(n):
        x = [*rng.uniform(-1.3, 1.3, 4), rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 0.8)]
        pose = ps.StagePose.from_vector(x)
        moved = ps.model_at_pose(base, pose.q(base))
        allc = ps.with_added_cables(moved, ps.candidate_cables(moved))
        if ps.prestress_margin(allc, required=range(len(base.cables))) < 0.05:
            continue
        try:
            reference_motion(moved, motion="lengths").sample([1.0])          # the peak of the command is reachable
        except TrajectoryError:
            continue
        found.append(pose)
    scored = [(ps.pose_margin(base, p, loads_for(11, motion)), p) for p in found]
    scored.sort(key=lambda s: -s[0])
    return scored[:keep]


def alternate(base, args, milp_at, pose, sel, d, log, tag=""):
    """Step 3 from (pose, its MILP cables): the pose nearest home with those cables, the MILP there, until
    neither the count nor the displacement (by > 0.1 mm) improves."""
    for round_ in range(4):
        ref = ps.refine_pose(base, pose, loads_for(11, args.motion), 1.2 * args.t_min, added=sel.added, max_evals=args.max_evals,
                             progress=lambda i, dd, m: log(f"step 3.{tag}.{round_} eval {i}: {dd:.4f} m, margin {m:.2f} N"))
        new = milp_at(ref.pose)
        log(f"step 3.{tag}.{round_}: pose {ref.displacement:.4f} m, MILP {len(new.added)} cables")
        if not new.feasible or (len(new.added), ref.displacement) >= (len(sel.added), d - 1e-4):
            break
        pose, sel, d = ref.pose, new, ref.displacement
    return len(sel.added), d, pose, sel


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--explore", action="store_true", help="run step 0 instead of starting from EXPLORED_START")
    ap.add_argument("--start", help="comma-separated stage pose vector to start step 1 from")
    ap.add_argument("--t-min", type=float, default=10.0, dest="t_min")
    ap.add_argument("--max-evals", type=int, default=250, dest="max_evals")
    ap.add_argument("--from-pose", dest="from_pose", help="comma-separated stage pose vector: step 3 only, from there")
    ap.add_argument("--motion", default="lengths", choices=("lengths", "joints"),
                    help="the ch. 8 motion from each home (diagrams/trajectory_loads.py; default lengths: this search's)")
    ap.add_argument("--out", help="write the design as JSON here")
    args = ap.parse_args(argv)
    base = catalog.load("manipulator")
    started = time.perf_counter()
    log = lambda *a: print(f"[{time.perf_counter() - started:7.0f} s]", *a, file=sys.stderr, flush=True)  # noqa: E731

    def milp_at(pose):
        moved = ps.model_at_pose(base, pose.q(base))
        return ps.select_cables(moved, loads_for(21, args.motion)(moved), args.t_min)

    if args.from_pose:
        pose = ps.StagePose.from_vector([float(v) for v in args.from_pose.split(",")])
        sel = milp_at(pose)
        count, d, pose, sel = alternate(base, args, milp_at, pose, sel, ps.node_displacement(base, pose.q(base)), log)
        return finish(args, pose, d, sel, started)

    if args.explore:
        best = explore(base, motion=args.motion)
        log("explored:", [(round(m, 2), p.as_dict()) for m, p in best])
        start = best[0][1]
    else:
        start = ps.StagePose.from_vector([float(v) for v in args.start.split(",")] if args.start else EXPLORED_START)

    step1 = ps.refine_pose(base, start, loads_for(11, args.motion), 1.5 * args.t_min, max_evals=args.max_evals,
                           progress=lambda i, d, m: log(f"step 1 eval {i}: displacement {d:.4f} m, margin {m:.2f} N"))
    log("step 1:", step1.pose.as_dict(), step1.displacement, step1.margin)

    # step 2: the MILP at poses step 1 accepted (margin >= its target): the most robust ones (largest
    # margins: the fewer cables they tend to need) and a spread over the displacement, plus the end
    target = 1.5 * args.t_min
    accepted = sorted({(round(dd, 6), round(mm, 6)): (p, dd, mm) for p, dd, mm in step1.history
                       if mm >= target}.values(), key=lambda r: r[1])
    picks = sorted(accepted, key=lambda r: -r[2])[:4]
    picks += [accepted[int(i)] for i in np.linspace(0, len(accepted) - 1, min(4, len(accepted)))]
    tried = [step1.pose] + [p for p, _, _ in picks]
    rows = []
    for pose in {tuple(p.vector()): p for p in tried}.values():
        sel = milp_at(pose)
        d = ps.node_displacement(base, pose.q(base))
        rows.append((len(sel.added) if sel.feasible else math.inf, d, pose, sel))
        log(f"step 2: {len(sel.added) if sel.feasible else 'infeasible'} cables at {d:.4f} m ({sel.solve_s:.1f} s)")
    # step 3: alternate from every pose tied at the fewest cables (the count is discrete: ties are common,
    # and which one leads nearest home is not known in advance); keep the best (count, displacement)
    fewest = min(r[0] for r in rows)
    branches = sorted((r for r in rows if r[0] == fewest), key=lambda r: r[1])[:3]
    finals = [alternate(base, args, milp_at, b[2], b[3], b[1], log, tag=f"{i}") for i, b in enumerate(branches)]
    count, d, pose, sel = min(finals, key=lambda r: (r[0], r[1]))
    return finish(args, pose, d, sel, started)


def finish(args, pose, d, sel, started, extra=None) -> int:
    """Print (and with --out write) the design found: its pose, added cables, ``extra`` and the wall time."""
    out = {"pose_vector": pose.vector().tolist(), "pose": pose.as_dict(), "displacement_m": d,
           "added_cables": [list(c) for c in sel.added], "added_length_m": sel.added_length,
           "added_mass_kg": sel.added_mass, "t_min_N": args.t_min, **(extra or {}),
           "wall_s": time.perf_counter() - started}
    print(json.dumps(out, indent=1))
    if args.out:
        write_json(args.out, out)
    return 0

if __name__ == "__main__":
    sys.exit(main())
