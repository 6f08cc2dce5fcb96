"""Cost of one evaluation of the cable system after a state change: compiled (numba) vs generic path.

    .venv/bin/python benchmarks/bench_cables.py [--budget 0.05] [--sizes 9 18 100 300] [--json]

Each row builds a plant and its cable system (tensdrake.diagrams.plant for catalog structures; random cables on
N ~ 4n/9 free bodies otherwise: 1 in 6 ends on the world, half piezo, some slack) and times, after the
plant-state input changed, the evaluation of

* ``gen``: the generalised forces (what the plant reads every step: one Python callback, the inputs
  read, one compiled call), and
* ``all``: the generalised forces, tensions, lengths and length rates (one callback too: the outputs
  share the evaluator's vector),

for the compiled path and the generic numpy path (what AutoDiffXd runs, here on floats). The input
change itself is timed alone and subtracted. Times are this thread's CPU time (on a shared machine
wall time counts the others' load too); repeats fill ``--budget`` seconds per measurement and the best
of 5 is printed, in microseconds. Progress goes to stderr. The in-simulation cost per step is
measured by bench_simulation.py (plant with and without cables).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia

from tensdrake import catalog
from tensdrake.diagrams.plant import build_diagram
from tensdrake.kinematics import Kinematics
from tensdrake.model import Cable, Node, Piezo, Tensegrity
from tensdrake.systems.cables import FAST_KERNELS, CableAttachments, CableForces, joint_tree

SIZES = (9, 18, 100, 300)
CATALOG = ("manipulator", "s3-simplex", "tower-6", "manipulator-10")


def random_setup(n_cables: int, seed: int = 0):
    """(plant, plant context, model, attachments) with n_cables random cables on ~4n/9 free bodies."""
    rng = np.random.default_rng(seed)
    n_bodies = max(2, round(4 * n_cables / 9))
    plant = MultibodyPlant(0.0)
    for i in range(n_bodies):
        plant.AddRigidBody(f"b{i}", SpatialInertia.SolidSphereWithMass(1.0, 0.05))
    plant.Finalize()
    pc = plant.CreateDefaultContext()
    q = plant.GetPositions(pc)
    for i in range(n_bodies):  # quaternion (normalised) + position per free body
        quat = rng.normal(size=4)
        q[7 * i:7 * i + 4] = quat / np.linalg.norm(quat)
        q[7 * i + 4:7 * i + 7] = rng.uniform(-1.0, 1.0, 3)
    plant.SetPositions(pc, q)
    plant.SetVelocities(pc, rng.normal(size=plant.num_velocities()))

    bodies = [int(plant.GetBodyByName(f"b{i}").index()) for i in range(n_bodies)]
    body_a = rng.choice(bodies, n_cables)
    body_b = np.array([rng.choice([x for x in bodies if x != a]) for a in body_a])
    body_a[rng.random(n_cables) < 1 / 3] = 0  # 1 in 6 ends on the world
    p_a, p_b = rng.uniform(-0.1, 0.1, (n_cables, 3)), rng.uniform(-0.1, 0.1, (n_cables, 3))
    att = CableAttachments(body_a, p_a, body_b, p_b, plant.num_bodies())

    poses = plant.get_body_poses_output_port().Eval(pc)
    ends_a = np.array([poses[b].multiply(p) for b, p in zip(body_a, p_a)])
    ends_b = np.array([poses[b].multiply(p) for b, p in zip(body_b, p_b)])
    lengths = np.linalg.norm(ends_b - ends_a, axis=1)
    nodes, cables = [], []
    piezo = Piezo(stiffness=11.86e6, rest_length=0.061, stroke_min=-6e-5, stroke_max=6e-5)
    for i in range(n_cables):
        nodes += [Node(f"a{i}", tuple(ends_a[i])), Node(f"b{i}", tuple(ends_b[i]))]
        L0 = lengths[i] * rng.uniform(0.95, 1.02)  # mostly taut, some slack
        is_piezo = i % 2 == 0 and L0 > 0.1
        cables.append(Cable(f"C{i + 1}", (f"a{i}", f"b{i}"), specific_stiffness=179e3, specific_damping=17.0,
                            rest_length=L0, actuation="piezo" if is_piezo else "spool",
                            piezo=piezo if is_piezo else None))
    model = Tensegrity(f"random{n_cables}", tuple(nodes), (), tuple(cables))
    return plant, pc, model, att


def catalog_setup(name: str):
    """(plant, context, model, attachments) of a catalog structure at its model configuration, built by
    tensdrake.diagrams.plant; rest lengths 0.1 % below the cable lengths (all taut)."""
    model = catalog.load(name)
    kin = Kinematics(model)
    model = model.with_rest_lengths(0.999 * kin.cable_lengths(kin.q0))
    md = build_diagram(model)
    plant = md.plant
    return plant, plant.GetMyContextFromRoot(md.diagram.CreateDefaultContext()), model, md.model_plant.attachments, md


def best_us(fn, budget: float) -> float:
    """Best of 5 of the mean thread CPU time of fn over enough calls to fill budget / 5 seconds, in us."""
    clock = time.thread_time
    fn()  # warm up (numba load, first-call allocations)
    t0, n = clock(), 0
    while clock() - t0 < budget / 25 or n < 3:
        fn()
        n += 1
    reps = max(3, int(n * 5))
    runs = []
    for _ in range(5):
        t0 = clock()
        for _ in range(reps):
            fn()
        runs.append((clock() - t0) / reps * 1e6)
    return min(runs)


def time_outputs(system, x, budget: float) -> dict:
    """Microseconds per evaluation after a state change: the generalised forces alone, all four vectors."""
    ctx = system.CreateDefaultContext()
    fixed = system.GetInputPort("plant_state").FixValue(ctx, x)
    gen = system.GetOutputPort("generalized_forces")
    outs = [system.GetOutputPort(nm) for nm in ("generalized_forces", "tensions", "lengths", "length_rates")]

    def invalidate_only():
        fixed.GetMutableData()

    def one():
        fixed.GetMutableData()
        gen.Eval(ctx)

    def every():
        fixed.GetMutableData()
        for p in outs:
            p.Eval(ctx)

    base = best_us(invalidate_only, budget)
    return {"gen": best_us(one, budget) - base, "all": best_us(every, budget) - base}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=0.05, help="seconds of calls per measurement (default 0.05)")
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES), help="random-cable rows")
    ap.add_argument("--catalog", nargs="*", default=list(CATALOG), help="catalog structures (tensdrake.diagrams.plant)")
    ap.add_argument("--json", action="store_true", help="one JSON document instead of the table")
    args = ap.parse_args(argv)
    # The numpy fallback of the fast path *is* the generic code on float arrays: one column.
    paths = ([("numba", "numba")] if "numba" in FAST_KERNELS else []) + [("generic", False)]
    setups = [(f"random {n}", lambda n=n: random_setup(n) + (None,)) for n in args.sizes]
    setups += [(name, lambda name=name: catalog_setup(name)) for name in args.catalog]
    rows = []
    if not args.json:
        print("us per evaluation after a state change ('gen': generalised forces; 'all': + tensions, lengths, rates)")
        print(f"{'structure':>15} {'cables':>6} {'bodies':>6} " + " ".join(f"{p + ' gen':>11} {p + ' all':>11}"
                                                                       for p, _ in paths), flush=True)
    for k, (label, setup) in enumerate(setups, 1):
        print(f"[{k}/{len(setups)}] {label} ...", file=sys.stderr, flush=True)
        plant, pc, model, att, _keep = setup()  # _keep: the diagram that owns a catalog plant
        tree, x = joint_tree(plant), plant.GetPositionsAndVelocities(pc)
        row = {"structure": label, "cables": len(model.cables), "bodies": int(len(att.carried_bodies()))}
        for path, fast in paths:
            t = time_outputs(CableForces(model, att, tree, fast=fast), x, args.budget)
            row[f"{path}_gen_us"], row[f"{path}_all_us"] = t["gen"], t["all"]
        rows.append(row)
        if not args.json:
            print(f"{label:>15} {row['cables']:>6} {row['bodies']:>6} "
                  + " ".join(f"{row[p + '_gen_us']:>11.1f} {row[p + '_all_us']:>11.1f}" for p, _ in paths), flush=True)
    if args.json:
        print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
