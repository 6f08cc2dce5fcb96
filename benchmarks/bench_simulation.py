"""Wall time per simulated second of a passive run (plant + cables), S3 simplex and ch.-8 manipulator.

Rows: the discrete plant at its stable step (1 / omega_max from the modes), the continuous plant with
the error-controlled integrator (RK3, the thesis's accuracy 1e-3 and max step 1 ms), and the continuous
plant with fixed-step semi-explicit Euler at the stable step. Every run starts 1 mrad off the
equilibrium so the integrators have motion to follow. RTF = simulated / wall time; RTF(cpu) uses the
process CPU time instead (the same on an idle machine; on a shared one wall time includes others' load).
A last row runs the manipulator's discrete plant alone (no cables): what the cable path adds is the
difference.
Usage:

    .venv/bin/python benchmarks/bench_simulation.py [--duration 1.0] [--json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from diagrams.equilibrium import home_rest_lengths
from diagrams.simulation import simulate, stable_time_step
from tensdrake import catalog
from tensdrake.kinematics import Kinematics


def run(name: str, duration: float) -> list[dict]:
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
        # warm-up (numba kernel load, first-call costs), then the timed run
        simulate(m, 0.01, rest_lengths=op.rest_lengths, bilateral=op.bilateral, initial_q=q0, progress=False, **kw)
        res = simulate(m, duration, rest_lengths=op.rest_lengths, bilateral=op.bilateral, initial_q=q0,
                       progress=False, **kw)
        rows.append({"structure": name, "plant": label, "step_s": kw.get("time_step") or kw.get("max_step"),
                     "sim_s": res.sim_time_s, "wall_s": res.wall_s, "wall_per_sim_s": res.wall_s / res.sim_time_s,
                     "realtime_factor": res.realtime_factor, "cpu_realtime_factor": res.sim_time_s / res.cpu_s,
                     "steps": res.steps,
                     "us_per_step": 1e6 * res.wall_s / max(res.steps, 1),
                     "final_max_abs_v": float(np.max(np.abs(res.v[-1])))})
    return rows


def plant_only(name: str, duration: float) -> dict:
    """The discrete plant at the same stable step with no cable system: the floor the cables add to."""
    import time
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from diagrams.plant import build_plant
    m = catalog.load(name)
    op = home_rest_lengths(m)
    dt = stable_time_step(m, op.rest_lengths, op.bilateral)
    b = DiagramBuilder()
    build_plant(b, m, dt, visuals=False)
    sim = Simulator(b.Build())
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    steps = round(duration / dt)
    return {"structure": name, "plant": "discrete, plant only (no cables)", "step_s": dt, "steps": steps,
            "us_per_step": wall / steps * 1e6, "wall_per_sim_s": wall / duration,
            "realtime_factor": duration / wall, "cpu_realtime_factor": float("nan")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = run("s3-simplex", args.duration) + run("manipulator", args.duration) \
        + [plant_only("manipulator", args.duration)]
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'structure':12s} {'plant':38s} {'step s':>9s} {'steps':>7s} {'us/step':>8s} {'wall/sim':>9s} {'RTF':>6s} {'RTF(cpu)':>8s}")
    for r in rows:
        print(f"{r['structure']:12s} {r['plant']:38s} {r['step_s']:9.3g} {r['steps']:7d} {r['us_per_step']:8.1f} "
              f"{r['wall_per_sim_s']:9.3f} {r['realtime_factor']:6.2f} {r['cpu_realtime_factor']:8.2f}")


if __name__ == "__main__":
    main()
