"""The computed-torque controller's cost per sample, piece by piece (printed, never a timed test).

    .venv/bin/python benchmarks/bench_ctc.py [--at 0.6] [--repeat 5] [--number 200] [--json FILE]

For the presets ``thesis-ctc`` (12 spool cables, bilateral: least squares) and ``physical`` (23 cables,
tension-only, t >= 10 N: the QP over 5 self-stress states), without disturbances: the station is
advanced to ``--at`` seconds, then one CTC sample (the discrete update the simulator calls at 1 kHz,
with the held spool rate: a prediction one period ahead and the law there) is timed on that context,
with the upstream caches invalidated before each call as a new sample does; then the law's pieces
alone (a sample calls the commanded acceleration twice, the reference twice, the rest once). Every
figure is the fastest of ``--repeat`` rounds of ``--number`` calls, in CPU us.
"""

from __future__ import annotations

import argparse
import json
import time
import timeit
from dataclasses import replace

import numpy as np
from pydrake.systems.analysis import Simulator

from tensdrake import cable_law
from tensdrake.allocation import allocate
from tensdrake.diagrams import scenario, station


def _best(f, number: int, repeat: int) -> float:
    """CPU us per call (process time: on a shared machine it moves less than wall time), fastest round."""
    f()
    return min(timeit.repeat(f, number=number, repeat=repeat, timer=time.process_time)) / number * 1e6


def sample_costs(preset: str, at: float, number: int, repeat: int) -> dict:
    s = replace(scenario.with_disturbance(scenario.load_scenario(preset), "none"), duration=at)
    st = station.build_station(s)
    sim = Simulator(st.diagram)
    root = sim.get_mutable_context()
    for i in range(st.diagram.num_input_ports()):
        port = st.diagram.get_input_port(i)
        if not port.HasValue(root):
            port.FixValue(root, np.zeros(port.size()))
    sim.Initialize()
    sim.AdvanceTo(at)
    c = st.ctc
    ctx = c.GetMyContextFromRoot(root)
    ds = c.AllocateDiscreteVariables()
    update = c._update_rate if c.hold == "rate" else c._update
    t = root.get_time()

    def new_sample(f):
        def run():
            root.SetTime(t)      # invalidates what depends on time, as a new sample does
            f()
        return run

    out = {"preset": preset, "at_s": at, "hold": c.hold, "cables_driven": len(c.d), "bilateral": c.bilateral,
           "plant_steps_per_sample": round(c.period / s.plant.time_step) if c.period > 0 else 1}
    out["sample_us"] = _best(new_sample(lambda: update(ctx, ds)), number, repeat)
    x = np.array(c._state.Eval(ctx))
    qd, vd, ad = (np.array(p.Eval(ctx)) for p in (c._qd, c._vd, c._ad))
    z, integral = np.zeros(c.n), np.zeros(c.nv)
    pieces = {"input port Evals (state, held rest lengths)": new_sample(
        lambda: [p.Eval(ctx) for p in (c._state, c._held if c.hold == "rate" else c._qd)])}
    if c.reference is not None:
        pieces["reference at one time (tables)"] = lambda: c.reference(t + c.period)
    pieces["law at one state (below: its pieces)"] = lambda: c.law(x, qd, vd, ad, z, z, integral)
    pieces["commanded acceleration (compiled)"] = lambda: c.commanded_acceleration(x, qd, vd, ad, integral)
    vdot = c.commanded_acceleration(x, qd, vd, ad, integral)[0].copy()

    def inverse_dynamics():
        c.plant.SetPositionsAndVelocities(c._ctx, x)
        c.plant.CalcForceElementsContribution(c._ctx, c._forces)
        return c.plant.CalcInverseDynamics(c._ctx, vdot, c._forces)
    pieces["inverse dynamics (Drake, three calls)"] = inverse_dynamics
    pieces["ID + kinematics, tension solve, inversion (one compiled call)"] = lambda: c._rest_lengths_at(
        x, vdot, qd, vd, z, z)
    L, L_dot, Jv = (np.array(a) for a in c.jac.at(x))
    tau = inverse_dynamics()
    k_s, b_s, l_a00, c_a = c.params
    u, d, r = c.u, c.d, c.rows
    t_u = cable_law.tension(L[u], L_dot[u], c.rest0[u], z[u], z[u], k_s[u], b_s[u], l_a00[u], c_a[u],
                            bilateral=c.bilateral)
    A, Q = Jv[d].T, -tau - Jv[u].T @ t_u
    if r is not None:
        A, Q = A[r], Q[r]
    pieces["tension allocation alone (allocate, with its report)"] = lambda: allocate(
        A, Q, t_min=c.t_min, t_max=c.t_max, bilateral=c.bilateral)
    al = allocate(A, Q, t_min=c.t_min, t_max=c.t_max, bilateral=c.bilateral)
    out["allocation"] = {"method": al.method, "self_stress_states": al.self_stress_states,
                         "rows_x_cables": list(A.shape)}
    out["pieces_us"] = {k: _best(f, number, repeat) for k, f in pieces.items()}
    out["per_plant_step_us"] = out["sample_us"] / out["plant_steps_per_sample"]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--at", type=float, default=0.6, help="simulated time of the timed sample, s")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--number", type=int, default=200)
    ap.add_argument("--presets", nargs="*", default=["thesis-ctc", "physical"])
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args(argv)
    results = [sample_costs(p, args.at, args.number, args.repeat) for p in args.presets]
    for res in results:
        a = res["allocation"]
        print(f"\n{res['preset']}: one CTC sample (hold {res['hold']}, {res['cables_driven']} cables, "
              f"{'bilateral' if res['bilateral'] else 'tension-only'}; allocation {a['method']}, "
              f"{a['rows_x_cables'][0]} x {a['rows_x_cables'][1]}, {a['self_stress_states']} self-stress "
              f"states) at t = {res['at_s']:g} s")
        print(f"  {'sample (discrete update)':44s} {res['sample_us']:8.1f} us "
              f"= {res['per_plant_step_us']:.1f} us per plant step")
        for k, v in res["pieces_us"].items():
            print(f"  {k:44s} {v:8.1f} us")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
