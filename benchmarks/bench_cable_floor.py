"""Where the cable system's cost per plant step goes: variants between "no cables" and ``add_cables``.

    .venv/bin/python benchmarks/bench_cable_floor.py [--repeat 3] [--duration 0.2] [--json FILE]

The passive manipulator's discrete plant (live output ports, its stable step, from 1 mrad off home) is
stepped with, in turn (each row adds one thing to the one before; CPU us per step, the fastest of
``--repeat`` runs, all in one invocation):

1. nothing on the plant's applied-generalised-force port;
2. a C++ source of zero forces on it (what the plant's reading of a connected port costs);
3. a Python system writing zeros there (the Python call itself, with ``SetFromVector``);
4. the same reading the plant's state (``EvalBasicVector(...).get_value()``);
5. the same running the compiled cable kernel on that state, its buffers on the system;
6. the cable evaluator of ``tensdrake.systems.cables`` (per-context buffers in a cache entry, five inputs, one
   packed output) with its Demultiplexer, added flat;
7. ``CableForces`` as ``tensdrake.diagrams.plant.add_cables`` adds it (the same in a nested Diagram).

Then the same Python operations timed in a tight loop (warm caches) and the kernel after a cache flush.
The difference between the two is the point: after the plant's step every Python operation runs on
cold caches, several times slower than in a loop, so the floor of a Python cable system is the cost of
a few Drake calls and one compiled call on cold caches, not its arithmetic.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import AffineSystem, Demultiplexer

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_peer import Passive  # noqa: E402

from tensdrake import cable_law  # noqa: E402
from tensdrake.diagrams.plant import add_cables, build_plant  # noqa: E402
from tensdrake.systems.cables import CableEvaluator, joint_tree  # noqa: E402
from tensdrake.tree_kernels import CableWorkspace, cable_kernel  # noqa: E402

ROWS = {"plant": "plant alone (live output ports)",
        "cpp_zero": "+ C++ zero-force source on the generalised-force port",
        "py_zero": "+ Python system writing zeros instead (the call + SetFromVector)",
        "py_state": "+ reading the plant state (EvalBasicVector().get_value())",
        "py_kernel": "+ the compiled cable kernel on it (buffers on the system)",
        "evaluator": "cable evaluator + Demultiplexer, flat (cache entry, 5 inputs)",
        "cable_forces": "CableForces as add_cables adds it (nested Diagram)"}


class PythonForces(LeafSystem):
    """Generalised forces from Python: zeros, or the cable kernel's when given a workspace."""

    def __init__(self, nx: int, nv: int, read_state: bool, workspace: CableWorkspace | None = None):
        super().__init__()
        self._x = self.DeclareVectorInputPort("state", nx)
        self._zeros, self._read, self._w, self._nv = np.zeros(nv), read_state, workspace, nv
        self.DeclareVectorOutputPort("forces", nv, self._calc, prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc(self, context, output):
        if self._w is not None:
            w = self._w
            cable_kernel(self._x.EvalBasicVector(context).get_value(), w.ints, w.reals)
            output.SetFromVector(w.out[:self._nv])
            return
        if self._read:
            self._x.EvalBasicVector(context).get_value()
        output.SetFromVector(self._zeros)


def workspace(p: Passive, mp) -> CableWorkspace:
    model = p.model.with_rest_lengths(p.op.rest_lengths)
    att = mp.attachments
    return CableWorkspace(joint_tree(mp.plant), att.body_a, att.p_a, att.body_b, att.p_b,
                          cable_law.cable_parameters(model), np.array([c.rest_length for c in model.cables]),
                          p.op.bilateral)


def build(p: Passive, variant: str) -> Simulator:
    b = DiagramBuilder()
    mp = build_plant(b, p.model, p.dt, visuals=False, sampled_output_ports=False)
    plant = mp.plant
    nx, nv = plant.num_positions() + plant.num_velocities(), plant.num_velocities()
    state, forces = plant.get_state_output_port(), plant.get_applied_generalized_force_input_port()
    if variant == "cpp_zero":
        s = b.AddSystem(AffineSystem(D=np.zeros((nv, nx)), y0=np.zeros(nv)))
    elif variant.startswith("py_"):
        s = b.AddSystem(PythonForces(nx, nv, variant != "py_zero", workspace(p, mp) if variant == "py_kernel" else None))
    if variant in ("cpp_zero", "py_zero", "py_state", "py_kernel"):
        b.Connect(state, s.get_input_port(0))
        b.Connect(s.get_output_port(0), forces)
    elif variant == "evaluator":
        model = p.model.with_rest_lengths(p.op.rest_lengths)
        ev = b.AddSystem(CableEvaluator(model, mp.attachments, joint_tree(plant), bilateral=p.op.bilateral))
        split = b.AddSystem(Demultiplexer(list(ev._sizes)))
        b.Connect(state, ev.GetInputPort("plant_state"))
        b.Connect(ev.GetOutputPort("packed"), split.get_input_port())
        b.Connect(split.get_output_port(0), forces)
    elif variant == "cable_forces":
        add_cables(b, mp, bilateral=p.op.bilateral, rest_lengths=p.op.rest_lengths)
    sim = Simulator(b.Build())
    mp.set_positions(plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), p.q0)
    sim.Initialize()
    return sim


def step_costs(duration: float, repeat: int) -> dict:
    p = Passive("manipulator")
    best = {v: np.inf for v in ROWS}
    for rep in range(repeat + 1):  # the first round warms up
        for v in ROWS:
            sim = build(p, v)
            c0 = time.process_time()
            sim.AdvanceTo(duration)
            us = (time.process_time() - c0) / sim.get_num_discrete_updates() * 1e6
            if rep:
                best[v] = min(best[v], us)
    return best


def loop_costs(n: int = 20000) -> dict:
    """The callback's operations in a tight loop (warm caches), us per call."""
    p = Passive("manipulator")
    mp = build_plant(DiagramBuilder(), p.model, p.dt, visuals=False)
    plant = mp.plant
    nx, nv = plant.num_positions() + plant.num_velocities(), plant.num_velocities()
    s = PythonForces(nx, nv, True)
    ctx = s.CreateDefaultContext()
    pctx = plant.CreateDefaultContext()
    mp.set_positions(pctx, p.q0)
    s.get_input_port(0).FixValue(ctx, plant.GetPositionsAndVelocities(pctx))
    w = workspace(p, mp)
    x = s.get_input_port(0).EvalBasicVector(ctx).get_value()
    out = s.get_output_port(0).Allocate().get_mutable_value()
    port = s.get_input_port(0)
    ops = {"EvalBasicVector": lambda: port.EvalBasicVector(ctx),
           "EvalBasicVector().get_value()": lambda: port.EvalBasicVector(ctx).get_value(),
           "SetFromVector (18)": lambda: out.SetFromVector(w.out[:nv]),
           "cable_kernel (numba dispatch + 18 cables)": lambda: cable_kernel(x, w.ints, w.reals)}
    res = {}
    for label, f in ops.items():
        f()
        t0 = time.process_time()
        for _ in range(n):
            f()
        res[label] = (time.process_time() - t0) / n * 1e6
    flush, total = np.ones(1 << 20), 0.0        # 8 MB streamed: the L1 and L2 caches evicted
    for _ in range(500):
        flush.sum()
        t0 = time.perf_counter()
        cable_kernel(x, w.ints, w.reals)
        total += time.perf_counter() - t0
    res["cable_kernel after streaming 8 MB (cold caches)"] = total / 500 * 1e6
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per variant (fastest kept)")
    ap.add_argument("--duration", type=float, default=0.2, help="simulated seconds per run")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    steps, loop = step_costs(args.duration, args.repeat), loop_costs()
    print("passive manipulator, CPU us per plant step (each row: the one before plus one thing):")
    prev = None
    for v, label in ROWS.items():
        inc = "" if prev is None else f"  ({steps[v] - steps[prev]:+6.1f})"
        print(f"  {label:66s} {steps[v]:7.1f}{inc}")
        prev = v
    print(f"  cable system over the plant alone: {steps['cable_forces'] - steps['plant']:.1f} us")
    print("the same operations in a tight loop (warm caches), us per call:")
    for label, us in loop.items():
        print(f"  {label:66s} {us:7.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"step_us": steps, "loop_us": loop}, indent=2))


if __name__ == "__main__":
    main()
