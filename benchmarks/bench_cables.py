"""Time per evaluation of the cable system's outputs: fast path (numba / numpy) vs the generic path.

    .venv/bin/python benchmarks/bench_cables.py [--repeat 2000]

For n cables it builds a plant with N free bodies (N ~ 4n/9, the manipulator's 18 cables on 8 bodies;
1 in 6 cable ends on the world), a random state, random attachments (half the cables piezo, some slack)
and times one evaluation of "spatial_forces" and of all four outputs after the inputs changed (the
cache is invalidated through a fixed input value; that invalidation's own cost is subtracted).
Rows for catalog structures (the chapter-8 manipulator: 18 cables on 8 bodies) and for generated
n-stage prism towers (about 9, 18, 100, 300 cables) use the plant of diagrams.plant. Prints a table in
microseconds per call.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia

from systems.cables import FAST_KERNELS, CableAttachments, CableForces
from tensdrake.model import Cable, Node, Piezo, Tensegrity

SIZES = (9, 18, 100, 300)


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


# n-stage prism towers of tensdrake.generators (stages, struts per stage)
TOWERS = ((1, 5), (1, 9), (4, 5), (9, 6))   # 10, 18, 100, 300 cables


def catalog_setup(name: str, model=None):
    """(plant, context, model, attachments) of a catalog structure (or a given model) at its model
    configuration, built by diagrams.plant; rest lengths 0.1 % below the cable lengths (all taut)."""
    from diagrams.plant import build_diagram
    from tensdrake import catalog
    from tensdrake.kinematics import Kinematics
    model = catalog.load(name) if model is None else model
    kin = Kinematics(model)
    model = model.with_rest_lengths(0.999 * kin.cable_lengths(kin.q0))
    md = build_diagram(model)
    return md.plant, md.plant.CreateDefaultContext(), model, md.model_plant.attachments


def time_outputs(system, plant, pc, repeat: int) -> tuple[float, float]:
    """Microseconds per evaluation of spatial_forces, and of all outputs, after an input change."""
    ctx = system.CreateDefaultContext()
    system.GetInputPort("body_poses").FixValue(ctx, plant.get_body_poses_output_port().Eval(pc))
    system.GetInputPort("body_spatial_velocities").FixValue(
        ctx, plant.get_body_spatial_velocities_output_port().Eval(pc))
    rest = system.GetInputPort("rest_lengths")  # connected, as the plant builder does
    rest.FixValue(ctx, np.array([c.rest_length for c in system.model.cables]))
    strokes = system.GetInputPort("strokes")
    fixed = strokes.FixValue(ctx, np.zeros(strokes.size()))
    forces = system.GetOutputPort("spatial_forces")
    outs = [system.GetOutputPort(nm) for nm in ("spatial_forces", "tensions", "lengths", "length_rates")]

    def invalidate_only():
        fixed.GetMutableData()

    def one_force():
        fixed.GetMutableData()
        forces.Eval(ctx)

    def all_outputs():
        fixed.GetMutableData()
        for p in outs:
            p.Eval(ctx)

    def best(fn):
        fn()  # warm up (numba compile, allocations)
        runs = []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(repeat):
                fn()
            runs.append((time.perf_counter() - t0) / repeat * 1e6)
        return min(runs)

    base = best(invalidate_only)
    return best(one_force) - base, best(all_outputs) - base


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2000)
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--catalog", nargs="*", default=["manipulator", "s3-simplex"],
                    help="catalog structures to time too (plant from diagrams.plant)")
    args = ap.parse_args(argv)
    # The numpy fallback of the fast path *is* the generic code on float arrays: one column.
    paths = ([("numba", "numba")] if "numba" in FAST_KERNELS else []) + [("generic", False)]
    head = f"{'cables':>11} {'bodies':>6} " + " ".join(f"{p + ' F':>11} {p + ' all':>11}" for p, _ in paths)
    print("us per call (spatial_forces 'F' / all four outputs 'all'), after an input change")
    print(head)
    setups = [(str(n), lambda n=n: random_setup(n)) for n in args.sizes]
    setups += [(name, lambda name=name: catalog_setup(name)) for name in args.catalog]
    from tensdrake.generators import prism_tower
    setups += [(f"tower{st}x{p}", lambda st=st, p=p: catalog_setup("", prism_tower(st, struts_per_stage=p)))
               for st, p in TOWERS]
    for label, setup in setups:
        try:
            plant, pc, model, att = setup()
        except ImportError as e:  # diagrams.plant is another module's; the random rows stand alone
            print(f"{label}: skipped ({e})")
            continue
        row = f"{label:>11} {len(att.carried_bodies()):>6} "
        for _, fast in paths:
            t_f, t_all = time_outputs(CableForces(model, att, fast=fast), plant, pc, args.repeat)
            row += f"{t_f:>11.1f} {t_all:>11.1f} "
        print(row + (f"  ({model.name}: {len(model.cables)} cables)" if label in args.catalog or label.startswith("tower")
                     else ""))


if __name__ == "__main__":
    main()
