"""Wall time per simulated second of a passive run (plant + cables), S3 simplex and ch.-8 manipulator.

Rows from ``tensdrake.diagrams.simulation.simulate`` (loggers at 1 ms included): the discrete plant at its stable
step (1 / omega_max from the modes), the continuous plant with the error-controlled integrator (RK3,
the thesis's accuracy 1e-3 and max step 1 ms), and the continuous plant with fixed-step semi-explicit
Euler at the stable step. Every run starts 1 mrad off the equilibrium so the integrators have motion
to follow. Then the manipulator's discrete plant without loggers: alone (no cables), with the cables
writing generalised forces (the default), and with the cables writing spatial forces: what the cable
path costs per step is the difference to the plant alone.

RTF = simulated / wall time; RTF(cpu) uses the process CPU time instead (the same on an idle machine;
on a shared one wall time includes others' load). Each run is repeated ``--repeat`` times and the
fastest kept.
Usage:

    .venv/bin/python benchmarks/bench_simulation.py [--duration 1.0] [--repeat 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from tensdrake import catalog
from tensdrake.diagrams.equilibrium import home_rest_lengths
from tensdrake.diagrams.plant import add_cables, build_plant
from tensdrake.diagrams.simulation import simulate, stable_time_step
from tensdrake.kinematics import Kinematics


def _row(structure, plant, step, sim_s, wall, cpu, steps, **extra) -> dict:
    return {"structure": structure, "plant": plant, "step_s": step, "sim_s": sim_s, "wall_s": wall,
            "wall_per_sim_s": wall / sim_s, "realtime_factor": sim_s / wall, "cpu_realtime_factor": sim_s / cpu,
            "steps": steps, "us_per_step": 1e6 * wall / max(steps, 1), "cpu_us_per_step": 1e6 * cpu / max(steps, 1),
            **extra}


def run(name: str, duration: float, repeat: int) -> list[dict]:
    m = catalog.load(name)
    op = home_rest_lengths(m)
    q0 = Kinematics(m).q0 + 1e-3 * np.random.default_rng(0).standard_normal(m.dof)
    dt = stable_time_step(m, op.rest_lengths, op.bilateral)
    cases = [("discrete", dict(time_step=dt)),
             ("continuous RK3 (acc 1e-3, max 1 ms)", dict(time_step=0.0, integrator="runge_kutta3",
                                                         accuracy=1e-3, max_step=1e-3)),
             ("continuous semi-explicit Euler", dict(time_step=0.0, integrator="semi_explicit_euler",
                                                     max_step=dt))]
    rows = []
    for label, kw in cases:
        print(f"  {name}: {label} ...", file=sys.stderr, flush=True)
        # warm-up (numba kernel load, first-call costs), then the timed runs
        simulate(m, 0.01, rest_lengths=op.rest_lengths, bilateral=op.bilateral, initial_q=q0, progress=False, **kw)
        best = min((simulate(m, duration, rest_lengths=op.rest_lengths, bilateral=op.bilateral, initial_q=q0,
                             progress=False, **kw) for _ in range(repeat)), key=lambda r: r.wall_s)
        rows.append(_row(name, label, kw.get("time_step") or kw.get("max_step"), best.sim_time_s, best.wall_s,
                         best.cpu_s, best.steps, final_max_abs_v=float(np.max(np.abs(best.v[-1])))))
    return rows


def discrete_variants(name: str, duration: float, repeat: int) -> list[dict]:
    """The discrete plant at its stable step, no loggers: alone, + cables (generalised), + cables (spatial)."""
    m = catalog.load(name)
    op = home_rest_lengths(m)
    dt = stable_time_step(m, op.rest_lengths, op.bilateral)
    q0 = Kinematics(m).q0 + 1e-3 * np.random.default_rng(0).standard_normal(m.dof)
    rows = []
    for label, forces in (("discrete, plant only (no cables)", None),
                          ("discrete, cables -> generalised forces", "generalized"),
                          ("discrete, cables -> spatial forces", "spatial")):
        print(f"  {name}: {label} ...", file=sys.stderr, flush=True)
        runs = []
        for _ in range(repeat + 1):  # the first is a warm-up
            b = DiagramBuilder()
            mp = build_plant(b, m, dt, visuals=False, sampled_output_ports=False)  # as simulate() builds it
            if forces:
                add_cables(b, mp, bilateral=op.bilateral, rest_lengths=op.rest_lengths, forces=forces)
            sim = Simulator(b.Build())
            mp.set_positions(mp.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), q0)
            sim.Initialize()
            wall0, cpu0 = time.perf_counter(), time.process_time()
            sim.AdvanceTo(duration)
            runs.append((time.perf_counter() - wall0, time.process_time() - cpu0,
                         sim.get_num_discrete_updates() + sim.get_num_unrestricted_updates()))
        wall, cpu, steps = min(runs[1:])
        rows.append(_row(name, label, dt, duration, wall, cpu, steps))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per row; the fastest is kept")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    rows = run("s3-simplex", args.duration, args.repeat) + run("manipulator", args.duration, args.repeat) \
        + discrete_variants("manipulator", args.duration, args.repeat)
    by = {r["plant"]: r for r in rows if r["structure"] == "manipulator"}
    cost = {k: {unit: by[f"discrete, cables -> {k} forces"][unit] - by["discrete, plant only (no cables)"][unit]
                for unit in ("us_per_step", "cpu_us_per_step")} for k in ("generalised", "spatial")}
    load = (load0, os.getloadavg()[0])
    if args.json:
        print(json.dumps({"rows": rows, "manipulator_cable_us_per_step": cost, "loadavg_1min": load}, indent=2))
        return
    print(f"{'structure':12s} {'plant':40s} {'step s':>9s} {'steps':>7s} {'us/step':>8s} {'cpu us':>7s} "
          f"{'wall/sim':>9s} {'RTF':>6s} {'RTF(cpu)':>8s}")
    for r in rows:
        print(f"{r['structure']:12s} {r['plant']:40s} {r['step_s']:9.3g} {r['steps']:7d} {r['us_per_step']:8.1f} "
              f"{r['cpu_us_per_step']:7.1f} {r['wall_per_sim_s']:9.3f} {r['realtime_factor']:6.2f} "
              f"{r['cpu_realtime_factor']:8.2f}")
    g, s = cost["generalised"], cost["spatial"]
    print(f"manipulator, the cables' cost per discrete step (18 cables, wall / cpu): generalised forces "
          f"{g['us_per_step']:.1f} / {g['cpu_us_per_step']:.1f} us, spatial forces {s['us_per_step']:.1f} / "
          f"{s['cpu_us_per_step']:.1f} us (1-min load average {load[0]:.1f} -> {load[1]:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
