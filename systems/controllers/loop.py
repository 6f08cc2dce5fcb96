"""The sampled vibration loop as two Drake LinearSystems around the piezo's Saturation (one without it).

With a discrete plant every linear block of the loop is sampled at the plant's step (zero-order hold,
:func:`tensdrake.systems.linear.linear_block`), and a cascade of sampled blocks is itself one sampled
linear system. So the chain force sensor pick -> high-pass -> loop law (any StateSpace with inputs
``y_*`` and outputs ``u_*`` and no feedthrough: IFF, DVF, PPF, the centralised law) becomes ONE
LinearSystem from the cable tensions to the commanded strokes, and the piezo's optional lag and its
stroke-rate filter, with the scatter onto the plant's cables, a second one from the saturated strokes
to the cable system's stroke and stroke-rate inputs. The same numbers as the block chain to round-off
(the matrices are multiplied out once; a test holds the two equal), in two discrete updates per step
instead of three and five systems on the step's path instead of about fifteen: each update is a change
event whose notifications run through the cables into the plant. Without a stroke limit nothing
nonlinear is left between the two, and they are one LinearSystem (one update per step; the same numbers,
bit for bit, on the thesis's replay set-up).

What the chain has between the blocks (sensor noise, the sensor's range clip, sensor or piezo faults)
keeps the chain: :func:`fusable` says when the loop can be one block.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from pydrake.systems.primitives import (
    Adder,
    AffineSystem,
    Demultiplexer,
    Gain,
    LinearSystem,
    MatrixGain,
    Multiplexer,
    Saturation,
)

from tensdrake.control.filters import highpass, stroke_rate


@dataclass
class LoopPorts:
    """Output ports of the fused loop (loop-sized unless said) and what settles the high-pass.

    Args:
        sensed: the high-passed tensions the law reads, N.
        volts: the same times the sensitivity, V.
        command: the commanded strokes, m.
        applied: the applied strokes, m, after the saturation (and the lag).
        rates: their rates, m/s.
        strokes_full: the applied strokes on every cable (the cable system's input), m.
        rates_full: their rates on every cable, m/s.
        sensor_law: the LinearSystem of high-pass and law (state [high-pass; law]; without a stroke
            limit the one LinearSystem of the loop, state [high-pass; law; piezo]).
        highpass_states: the number of high-pass states (the first of ``sensor_law``'s).
        highpass_AB: (A, B S) of the sampled high-pass on the cable tensions (None without one).
        spool_rates: with ``spools``: the input port of the CTC's held spool rates (every cable), m/s.
        rest_lengths: with ``spools``: the spools' rest lengths (every cable), m.
    """
    sensed: object           # the high-passed tensions the law reads (N)
    volts: object            # the same times the sensitivity (V)
    command: object          # commanded strokes (m)
    applied: object          # applied strokes (m), after the saturation (and the lag)
    rates: object            # their rates (m/s)
    strokes_full: object     # applied strokes scattered onto every cable (the cable system's input)
    rates_full: object
    sensor_law: LinearSystem            # state [high-pass; law] (+ [piezo] without a stroke limit)
    highpass_states: int                # the first states of sensor_law
    highpass_AB: tuple | None           # (A, B S) of the sampled high-pass on the cable tensions
    spool_rates: object = None          # with spools: input port of the held spool rates (every cable)
    rest_lengths: object = None         # with spools: the spools' rest lengths (every cable)


def _sampled(ss, dt: float) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of the StateSpace sampled at dt with a zero-order hold (what linear_block realises)."""
    if ss.nstates:
        ss = control.sample_system(ss, dt, method="zoh")
    return tuple(np.atleast_2d(np.asarray(M, float)).reshape(r, c) for M, (r, c) in
                 zip((ss.A, ss.B, ss.C, ss.D), ((ss.nstates,) * 2, (ss.nstates, ss.ninputs),
                                                (ss.noutputs, ss.nstates), (ss.noutputs, ss.ninputs))))


def fusable(law, sensor, faults, dt: float, open_loop: bool) -> bool:
    """Whether the loop can be the two fused blocks: a discrete plant, a closed loop, no sensor noise, range
    clip or fault between the high-pass and the law, no piezo fault, a law without feedthrough that reads
    the tensions only (not the applied strokes).

    Args:
        law: the loop law's StateSpace.
        sensor: the force sensor's settings.
        faults: the scenario's faults.
        dt: the plant's step, s.
        open_loop: the law's strokes are not applied (a measurement run).

    Returns:
        Whether :func:`add_fused_loop` can build it.
    """
    return (dt > 0 and not open_loop and sensor.noise_rms_N == 0 and sensor.range_N == 0 and not faults.sensors
            and not faults.piezos and not np.any(np.asarray(law.D, float)) and law.ninputs == law.noutputs)


def add_fused_loop(builder, tensions_port, pick, sensor, law, piezo, dt: float, name: str = "loop",
                   spools=None) -> LoopPorts:
    """The loop on the cables ``pick`` (0-based) of ``tensions_port``, sampled at ``dt``: see the module
    docstring. ``sensor``: ForceSensorConfig (high-pass, sensitivity), ``law``: the loop law's continuous
    StateSpace, ``piezo``: PiezoConfig (saturation, lag, stroke-rate filter).

    ``spools`` = the rest lengths (m, every cable) at the start of a CTC that holds its spool speed between
    samples: the spools' ramp (rest lengths = start + the sum of rate x dt) joins the piezo's block, which
    then also reads the rates (``spool_rates``) and gives the rest lengths (``rest_lengths``): one discrete
    update per step fewer, the same numbers (the ramp's rows are its own; with a stroke limit only).

    Args:
        builder: the diagram builder.
        tensions_port: the true tensions of every cable, N.
        pick: the loop cables' 0-based indices.
        sensor: the force sensor's settings.
        law: the loop law's continuous StateSpace.
        piezo: the piezo settings.
        dt: the plant's step, s (> 0).
        name: the prefix of the systems added.
        spools: the spools' rest lengths at the start, m, every cable; or None.

    Returns:
        The :class:`LoopPorts`.
    """
    pick = np.asarray(pick, int)
    n, na = tensions_port.size(), len(pick)
    S = np.zeros((na, n))
    S[np.arange(na), pick] = 1.0
    Al, Bl, Cl, _ = _sampled(law, dt)
    nl = Al.shape[0]
    if sensor.highpass_hz > 0:
        Ah, Bh, Ch, Dh = _sampled(highpass(na, sensor.highpass_hz, sensor.highpass_zeta), dt)
    else:
        Ah, Bh, Ch, Dh = np.zeros((0, 0)), np.zeros((0, na)), np.zeros((na, 0)), np.eye(na)
    nh = Ah.shape[0]
    # x = [x_h; x_l]: x_h' = A_h x_h + B_h S u; x_l' = A_l x_l + B_l (C_h x_h + D_h S u); out [C_l x_l; C_h x_h]
    A = np.block([[Ah, np.zeros((nh, nl))], [Bl @ Ch, Al]])
    B = np.vstack([Bh @ S, Bl @ Dh @ S])
    C = np.block([[np.zeros((na, nh)), Cl], [Ch, np.zeros((na, nl))]])
    A2, B2, C2, D2 = _piezo_matrices(piezo, na, S, dt)
    if piezo.half_range <= 0:
        return _one_block(builder, tensions_port, (A, B, C), (A2, B2, C2, D2), (Ah, Bh, Dh, nh), S, sensor, dt, name)
    sensor_law = builder.AddSystem(LinearSystem(A, B, C, np.zeros((2 * na, n)), dt))
    sensor_law.set_name(f"{name}_sensor_law")
    builder.Connect(tensions_port, sensor_law.get_input_port())
    split = builder.AddSystem(Demultiplexer([na, na]))
    split.set_name(f"{name}_split")
    builder.Connect(sensor_law.get_output_port(), split.get_input_port())
    command = split.get_output_port(0)
    lo, hi = piezo.limits()
    sat = builder.AddSystem(Saturation(np.full(na, lo), np.full(na, hi)))
    sat.set_name(f"{name}_piezo_saturation")
    builder.Connect(command, sat.get_input_port())
    sizes, spool_rates = [n, n, na, na], None
    if spools is None:
        piezo_block = builder.AddSystem(LinearSystem(A2, B2, C2, D2, dt))
        builder.Connect(sat.get_output_port(), piezo_block.get_input_port())
    else:
        # x = [x_piezo; x_spool]: x_spool' = x_spool + dt rate; rest lengths = x_spool + start
        rest0 = np.asarray(spools, float)
        m2 = A2.shape[0]
        A = np.block([[A2, np.zeros((m2, n))], [np.zeros((n, m2)), np.eye(n)]])
        B = np.block([[B2, np.zeros((m2, n))], [np.zeros((n, na)), dt * np.eye(n)]])
        C = np.block([[C2, np.zeros((C2.shape[0], n))], [np.zeros((n, m2)), np.eye(n)]])
        D = np.block([[D2, np.zeros((D2.shape[0], n))], [np.zeros((n, na + n))]])
        piezo_block = builder.AddSystem(AffineSystem(A, B, np.zeros(m2 + n), C, D,
                                                     np.concatenate([np.zeros(C2.shape[0]), rest0]), dt))
        inputs = builder.AddSystem(Multiplexer([na, n]))
        inputs.set_name(f"{name}_actuator_inputs")
        builder.Connect(sat.get_output_port(), inputs.get_input_port(0))
        builder.Connect(inputs.get_output_port(), piezo_block.get_input_port())
        spool_rates, sizes = inputs.get_input_port(1), sizes + [n]
    piezo_block.set_name(f"{name}_piezo")
    out = builder.AddSystem(Demultiplexer(sizes))
    out.set_name(f"{name}_piezo_split")
    builder.Connect(piezo_block.get_output_port(), out.get_input_port())
    sensed, volts = _sensed(builder, tensions_port, split.get_output_port(1), Dh @ S, sensor, name)
    return LoopPorts(sensed, volts, command, out.get_output_port(2), out.get_output_port(3), out.get_output_port(0),
                     out.get_output_port(1), sensor_law, nh, (Ah, Bh @ S) if nh else None, spool_rates,
                     out.get_output_port(4) if spools is not None else None)


def _piezo_matrices(piezo, na: int, S: np.ndarray, dt: float) -> tuple[np.ndarray, ...]:
    """(A2, B2, C2, D2): the piezo's optional lag and its stroke-rate filter, sampled, from the applied
    (saturated) commands to [strokes on every cable; their rates; applied strokes; their rates]."""
    Ar, Br, Cr, Dr = _sampled(stroke_rate(na, piezo.stroke_rate_c), dt)
    nr = Ar.shape[0]
    if piezo.bandwidth_hz > 0:
        w = 2 * np.pi * piezo.bandwidth_hz
        Ag, Bg, Cg, _ = _sampled(control.ss(-w * np.eye(na), w * np.eye(na), np.eye(na), np.zeros((na, na))), dt)
        # x = [x_g; x_r]: applied = C_g x_g, x_r' = A_r x_r + B_r applied, rate = C_r x_r + D_r applied
        A2 = np.block([[Ag, np.zeros((na, nr))], [Br @ Cg, Ar]])
        B2 = np.vstack([Bg, np.zeros((nr, na))])
        Capp, Dapp = np.hstack([Cg, np.zeros((na, nr))]), np.zeros((na, na))
        Crate, Drate = np.hstack([Dr @ Cg, Cr]), np.zeros((na, na))
    else:
        A2, B2, Capp, Dapp, Crate, Drate = Ar, Br, np.zeros((na, nr)), np.eye(na), Cr, Dr
    C2 = np.vstack([S.T @ Capp, S.T @ Crate, Capp, Crate])
    D2 = np.vstack([S.T @ Dapp, S.T @ Drate, Dapp, Drate])
    return A2, B2, C2, D2


def _sensed(builder, tensions_port, highpassed, direct_gain, sensor, name: str):
    """The sensed tensions C_h x_h + D_h S u (read by loggers only) and their voltage."""
    direct = builder.AddSystem(MatrixGain(direct_gain))
    builder.Connect(tensions_port, direct.get_input_port())
    sensed = builder.AddSystem(Adder(2, direct_gain.shape[0]))
    sensed.set_name(f"{name}_sensed")
    builder.Connect(highpassed, sensed.get_input_port(0))
    builder.Connect(direct.get_output_port(), sensed.get_input_port(1))
    volts = builder.AddSystem(Gain(sensor.sensitivity_V_per_N, direct_gain.shape[0]))
    builder.Connect(sensed.get_output_port(), volts.get_input_port())
    return sensed.get_output_port(), volts.get_output_port()


def _one_block(builder, tensions_port, first, second, highpass, S, sensor, dt: float, name: str) -> LoopPorts:
    """Without a stroke limit nothing nonlinear sits between the two blocks: one LinearSystem, the piezo's
    states after the sensor's and the law's, fed by the law's commands (C1 x1; no feedthrough). One
    discrete update per step instead of two, each a change event whose notifications run through the
    cables into the plant."""
    (A1, B1, C1), (A2, B2, C2, D2) = first, second
    Ah, Bh, Dh, nh = highpass
    n, na = S.shape[1], S.shape[0]
    n1, n2 = A1.shape[0], A2.shape[0]
    Cu = C1[:na]                        # the law's commands
    A = np.block([[A1, np.zeros((n1, n2))], [B2 @ Cu, A2]])
    B = np.vstack([B1, np.zeros((n2, n))])
    # outputs: [strokes on every cable; rates; applied; their rates; commands; C_h x_h]
    C = np.block([[D2 @ Cu, C2], [C1, np.zeros((2 * na, n2))]])
    block = builder.AddSystem(LinearSystem(A, B, C, np.zeros((C.shape[0], n)), dt))
    block.set_name(f"{name}_loop")
    builder.Connect(tensions_port, block.get_input_port())
    out = builder.AddSystem(Demultiplexer([n, n, na, na, na, na]))
    out.set_name(f"{name}_split")
    builder.Connect(block.get_output_port(), out.get_input_port())
    sensed, volts = _sensed(builder, tensions_port, out.get_output_port(5), Dh @ S, sensor, name)
    return LoopPorts(sensed, volts, out.get_output_port(4), out.get_output_port(2), out.get_output_port(3),
                     out.get_output_port(0), out.get_output_port(1), block, nh, (Ah, Bh @ S) if nh else None)


def settle_fused_highpass(loop: LoopPorts, root_context, tensions) -> None:
    """The fused loop's high-pass at its steady state for constant ``tensions`` (all cables): x = A x + B u
    (what :func:`tensdrake.systems.sensors.force.settle_force_sensor` does for the block chain).

    Args:
        loop: the fused loop.
        root_context: the diagram's root context (changed).
        tensions: the constant tensions of every cable, N.
    """
    if loop.highpass_AB is None:
        return
    A, BS = loop.highpass_AB
    ctx = loop.sensor_law.GetMyMutableContextFromRoot(root_context)
    x = np.array(ctx.get_discrete_state_vector().CopyToVector())
    x[:loop.highpass_states] = np.linalg.solve(np.eye(A.shape[0]) - A, BS @ np.asarray(tensions, float))
    ctx.SetDiscreteState(x)
