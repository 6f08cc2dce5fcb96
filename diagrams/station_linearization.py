"""The station linearised: central differences through the CTC (a Python system, double only) and the
P_2-like plants of the vibration loop with the trajectory control closed."""

from dataclasses import replace

import control
import numpy as np
from pydrake.multibody.plant import MultibodyPlantConfig

from tensdrake.model import Tensegrity
from tensdrake.systems import disturbances as dist

from .scenario import Scenario, ScenarioError, load_scenario
from .station import Station, build_station

# --------------------------------------------------------------------------------------------------
# Linearisation through the CTC (a Python system, double only: Drake's autodiff cannot pass it)
# --------------------------------------------------------------------------------------------------

def numeric_linearization(station: Station, t: float, inputs, outputs, q=None, v=None, loop_states=None,
                          rel_step: float = 1e-7):
    """(A, B, C, D) of a continuous station at time ``t`` by central differences of its time derivatives
    and outputs, over its continuous state and the named input ports (stacked in that order) to the named
    output ports. The plant at ``q``, ``v`` (model order; default the reference at ``t``, or the model's
    configuration at rest without one), the other states zero except the loop law's (``loop_states``).
    Steps: ``rel_step`` times max(1, |x|) for states, 1e-3 N / 1e-7 m for inputs (the inputs enter
    linearly or nearly: the truncation error is below the round-off). Checked against Drake's autodiff
    linearisation where both apply (tests/test_station_linearization.py).

    Args:
        station: a station with a continuous plant and CTC.
        t: the time, s.
        inputs: the input ports' names.
        outputs: the output ports' names.
        q: the coordinates, model order (None: the reference's at t, or the model configuration).
        v: the velocities, model order (None: the reference's, or at rest).
        loop_states: the loop law's continuous state, or None (zero).
        rel_step: the state step, relative to max(1, abs(x)).

    Returns:
        ``(A, B, C, D)`` over the diagram's continuous state.

    Raises:
        ScenarioError: a discrete plant or a sampled CTC.
    """
    if station.plant.time_step() != 0:
        raise ScenarioError("numeric_linearization needs a continuous plant (plant.time_step 0)")
    if station.ctc is not None and station.ctc.period > 0:
        raise ScenarioError("numeric_linearization needs a continuous CTC (ctc.sample_period 0)")
    d, mp = station.diagram, station.model_plant
    plant = mp.plant
    ctx = d.CreateDefaultContext()
    in_ports = [d.GetInputPort(n) for n in inputs]
    for i in range(d.num_input_ports()):
        p = d.get_input_port(i)
        p.FixValue(ctx, np.zeros(p.size()))
    ctx.SetTime(float(t))
    if q is None:
        if station.reference is not None:
            rctx = station.reference.GetMyContextFromRoot(ctx)
            q = station.reference.GetOutputPort("q_desired").Eval(rctx)
            v = station.reference.GetOutputPort("v_desired").Eval(rctx)
        else:
            q = mp.kinematics.q0
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    qp, vp = np.empty(plant.num_positions()), np.zeros(plant.num_velocities())
    qp[mp.q_index] = np.asarray(q, float)
    if v is not None:
        vp[mp.v_index] = np.asarray(v, float)
    plant.SetPositions(pctx, qp)
    plant.SetVelocities(pctx, vp)
    if loop_states is not None:
        station.loop_block.system.GetMyMutableContextFromRoot(ctx).SetContinuousState(np.asarray(loop_states, float))
    x0 = ctx.get_continuous_state_vector().CopyToVector()
    u0 = [np.zeros(p.size()) for p in in_ports]
    out_ports = [d.GetOutputPort(n) for n in outputs]

    def evaluate(x, us):
        ctx.SetContinuousState(x)
        for p, u in zip(in_ports, us):
            p.FixValue(ctx, u)
        f = d.EvalTimeDerivatives(ctx).CopyToVector()
        y = np.concatenate([p.Eval(ctx) for p in out_ports]) if out_ports else np.zeros(0)
        return f, y

    nx, nu = len(x0), sum(len(u) for u in u0)
    ny = sum(p.size() for p in out_ports)
    A, C = np.zeros((nx, nx)), np.zeros((ny, nx))
    B, D = np.zeros((nx, nu)), np.zeros((ny, nu))
    for k in range(nx):
        h = rel_step * max(1.0, abs(x0[k]))
        e = np.zeros(nx)
        e[k] = h
        (fp, yp), (fm, ym) = evaluate(x0 + e, u0), evaluate(x0 - e, u0)
        A[:, k], C[:, k] = (fp - fm) / (2 * h), (yp - ym) / (2 * h)
    col = 0
    for j, p in enumerate(in_ports):
        h = 1e-7 if p.get_name().endswith("strokes") else 1e-3
        for k in range(p.size()):
            up, um = [u.copy() for u in u0], [u.copy() for u in u0]
            up[j][k] += h
            um[j][k] -= h
            (fp, yp), (fm, ym) = evaluate(x0, up), evaluate(x0, um)
            B[:, col], D[:, col] = (fp - fm) / (2 * h), (yp - ym) / (2 * h)
            col += 1
    return A, B, C, D


def ctc_loop_scenario(base: Scenario | None = None) -> Scenario:
    """The station the CTC-closed plants are linearised on: ``base`` (default the thesis-ctc preset: the
    CTC in feedback on 12 cables) with a continuous plant and CTC, the loop opened (``open_loop``), the sensor without high-pass, noise or
    clip (the tuned law brings its own high-pass), no disturbance source, no stroke limit.

    Args:
        base: the scenario to start from, or None.

    Returns:
        The scenario to build with ``open_loop=True``.
    """
    s = base if base is not None else load_scenario("thesis-ctc")
    return replace(s, controller="ctc+iff" if s.controller in ("ctc+iff", "iff") else s.controller,
                   disturbance="none", top_wrench=dist.TopWrench(), base_motion=dist.BaseMotion(),
                   plant=MultibodyPlantConfig(time_step=0.0),
                   ctc=replace(s.ctc, sample_period=0.0, hold="value", replay=False),
                   sensor=replace(s.sensor, highpass_hz=0.0, noise_rms_N=0.0, range_N=0.0),
                   piezo=replace(s.piezo, half_range=0.0, bandwidth_hz=0.0))


def ctc_loop_plants(times, scenario: Scenario | None = None, model: Tensegrity | None = None):
    """P_2-like plants (inputs w1 top wrench [Fx Fy Fz Tx Ty Tz] and the strokes u_<cable>; outputs the
    platform's velocity z1 = v, z2 = w and the loop tensions y_<cable>) of the station with its CTC
    closed, at the reference state at each of ``times``: the vibration loop as it sits inside the
    trajectory control (the thesis tuned on the structure alone, rest lengths held). python-control
    StateSpace objects, named as ``tensdrake.diagrams.vibration_plants`` names them.

    Args:
        times: the reference times, s.
        scenario: the scenario to start from (see :func:`ctc_loop_scenario`), or None.
        model: the structure, or None (the scenario's).

    Returns:
        ``(plants, station)``: one ``control.StateSpace`` per time, and the station linearised.
    """
    s = ctc_loop_scenario(scenario)
    st = build_station(s, model=model, open_loop=True, fast=False)
    names = [st.model.cables[k - 1].name for k in st.loop_cables]
    out = []
    for t in times:
        A, B, C, D = numeric_linearization(st, t, [dist.TOP_WRENCH_PORT, "iff.strokes"],
                                           ["platform.velocity", "sensor.tensions"])
        order = np.r_[3:6, 0:3, 6:C.shape[0]]          # platform.velocity is [w, v]: z1 = v first
        out.append(control.ss(A, B, C[order], D[order], name=f"P_ctc_t{round(t * 1000)}ms",
                              inputs=[f"w1_{w}" for w in dist.WRENCH_NAMES] + [f"u_{n}" for n in names],
                              outputs=["z1_vx", "z1_vy", "z1_vz", "z2_wx", "z2_wy", "z2_wz"] + [f"y_{n}" for n in names]))
    return out, st
