"""The vibration plants with the motion control in the loop: the station (continuous plant, continuous CTC)
opened at the IFF strokes, linearised along its own closed-loop trajectory.

``diagrams.vibration_plants`` linearises the structure with every rest length held (Table 15's P_2).
In the nonlinear run the CTC moves the spool cables' rest lengths as the structure moves, a feedback
those plants do not have. Here the station with ``controller = ctc+iff`` and the loop opened
(``open_loop``: ``iff.strokes`` an input) is simulated without disturbance to each operating time, and
its state there is the operating point; A, B, C, D of

    [top wrench (6), strokes (6)] -> [platform velocity v, w (6), loop-cable tensions (6)]

come from central differences of the diagram's time derivatives and outputs (the CTC is a float-only
LeafSystem: Drake's AutoDiff linearisation cannot pass through it). Signals are named as
``vibration_plant``'s P_2 (w1_*, u_C*, z1_*, z2_*, y_C*), so ``tensdrake.control.tuning`` tunes on
them unchanged. The sensor's high-pass is left out of the station (the law adds it), the piezo is ideal.
"""

from __future__ import annotations

from dataclasses import replace

import control
import numpy as np

WRENCH = ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]


def ctc_station(preset: str = "thesis"):
    """The preset's station for linearisation: continuous plant and CTC (rest lengths held between
    evaluations), no sensor filter, ideal piezo, IFF loop opened."""
    from pydrake.multibody.plant import MultibodyPlantConfig
    from diagrams.station import build_station, load_scenario
    s = load_scenario(preset)
    s = replace(s, controller="ctc+iff", disturbance="none", plant=MultibodyPlantConfig(time_step=0.0),
                ctc=replace(s.ctc, sample_period=0.0, hold="value"), sensor=replace(s.sensor, highpass_hz=0.0,
                                                                                   range_N=0.0, noise_rms_N=0.0),
                piezo=replace(s.piezo, half_range=0.0, bandwidth_hz=0.0))
    return build_station(s, open_loop=True)


def _fixed(diagram, ctx, name, value):
    diagram.GetInputPort(name).FixValue(ctx, np.asarray(value, float))


def states_along(station, times, accuracy: float = 1e-6, max_step: float = 1e-3):
    """The station's continuous state at each of ``times`` (s, ascending), simulated from its initial
    state without disturbance and with zero strokes (RK3, error-controlled)."""
    from pydrake.systems.analysis import Simulator
    d = station.diagram
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    _fixed(d, ctx, "disturbance.top_wrench", np.zeros(6))
    _fixed(d, ctx, "iff.strokes", np.zeros(6))
    integ = sim.get_mutable_integrator()
    integ.set_target_accuracy(accuracy)
    integ.set_maximum_step_size(max_step)
    sim.Initialize()
    out = []
    for t in times:
        sim.AdvanceTo(float(t))
        out.append(ctx.get_continuous_state_vector().CopyToVector())
    return out


def linearise(station, t: float, x: np.ndarray, loop_cables=(7, 8, 9, 10, 11, 12), name: str = "P_ctc",
              h_x: float = 1e-7, h_w: float = 1e-3, h_u: float = 1e-9) -> control.StateSpace:
    """The named P_2-like plant of the station at time t and continuous state x (central differences)."""
    d = station.diagram
    ctx = d.CreateDefaultContext()
    ctx.SetTime(float(t))
    n = len(x)
    loop = [c - 1 for c in loop_cables]
    names = [station.model.cables[i].name for i in loop]

    def f(xx, w, u):
        ctx.SetContinuousState(xx)
        _fixed(d, ctx, "disturbance.top_wrench", w)
        _fixed(d, ctx, "iff.strokes", u)
        xdot = d.EvalTimeDerivatives(ctx).CopyToVector()
        vel = d.GetOutputPort("platform.velocity").Eval(ctx)
        ten = d.GetOutputPort("cable.tensions").Eval(ctx)[loop]
        return xdot, np.concatenate([vel[3:6], vel[0:3], ten])       # z1 = v, z2 = w, y

    w0, u0 = np.zeros(6), np.zeros(6)
    cols_x = [(f(x + h_x * e, w0, u0), f(x - h_x * e, w0, u0)) for e in np.eye(n)]
    A = np.array([(p[0] - m[0]) / (2 * h_x) for p, m in cols_x]).T
    C = np.array([(p[1] - m[1]) / (2 * h_x) for p, m in cols_x]).T
    cols_w = [(f(x, w0 + h_w * e, u0), f(x, w0 - h_w * e, u0)) for e in np.eye(6)]
    cols_u = [(f(x, w0, u0 + h_u * e), f(x, w0, u0 - h_u * e)) for e in np.eye(6)]
    B = np.hstack([np.array([(p[0] - m[0]) / (2 * h_w) for p, m in cols_w]).T,
                   np.array([(p[0] - m[0]) / (2 * h_u) for p, m in cols_u]).T])
    D = np.hstack([np.array([(p[1] - m[1]) / (2 * h_w) for p, m in cols_w]).T,
                   np.array([(p[1] - m[1]) / (2 * h_u) for p, m in cols_u]).T])
    inputs = [f"w1_{c}" for c in WRENCH] + [f"u_{c}" for c in names]
    outputs = ["z1_vx", "z1_vy", "z1_vz", "z2_wx", "z2_wy", "z2_wz"] + [f"y_{c}" for c in names]
    return control.ss(A, B, C, D, inputs=inputs, outputs=outputs, name=f"{name}_t{round(t * 1000)}ms")


def ctc_plants(times, preset: str = "thesis"):
    """P_2 with the CTC closed at each operating time: (plants, station)."""
    st = ctc_station(preset)
    xs = states_along(st, times)
    return [linearise(st, t, x, tuple(st.scenario.loop.cables)) for t, x in zip(times, xs)], st
