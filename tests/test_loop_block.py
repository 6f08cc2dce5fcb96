"""The fused sampled loop (tensdrake.systems.controllers.loop) against the block chain it replaces."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, LogVectorOutput, MatrixGain, Sine, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from tensdrake import catalog
from tensdrake.systems.actuators.piezo import PiezoConfig, add_piezos
from tensdrake.systems.controllers.iff import controller_block, iff_law
from tensdrake.systems.controllers.loop import add_fused_loop
from tensdrake.systems.sensors.force import ForceSensorConfig, add_force_sensor

DT = 1e-4
LOOP = [7, 8, 9, 10, 11, 12]


def _tensions(n=18, duration=0.05):
    """Cable tensions that swing the loop into the piezo's saturation: a static part and two tones."""
    t = np.arange(0.0, duration + DT, DT)
    rng = np.random.default_rng(0)
    amp, f = rng.uniform(50.0, 400.0, (n, 1)), rng.uniform(20.0, 300.0, (n, 1))
    y = 200.0 + amp * np.sin(2 * np.pi * f * t) + 0.3 * amp * np.sin(2 * np.pi * 3.1 * f * t + 1.0)
    return TrajectorySource(PiecewisePolynomial.ZeroOrderHold(t, y))


def _run(fused: bool, piezo: PiezoConfig, sensor: ForceSensorConfig):
    model = catalog.load("manipulator")
    law = iff_law(model, LOOP, [70.0])
    b = DiagramBuilder()
    src = b.AddSystem(_tensions())
    tensions, pick, n, na = src.get_output_port(), np.array(LOOP) - 1, 18, len(LOOP)
    if fused:
        p = add_fused_loop(b, tensions, pick, sensor, law, piezo, DT)
        ports = (p.sensed, p.command, p.applied, p.rates, p.strokes_full, p.rates_full)
    else:
        sensed, _ = add_force_sensor(b, tensions, pick, sensor, time_period=DT)
        blk = controller_block(law, time_period=DT)
        b.AddSystem(blk.system)
        b.Connect(sensed, blk.input_port)
        applied, rates = add_piezos(b, blk.output_port, piezo, time_period=DT)
        S = np.zeros((n, na))
        S[pick, np.arange(na)] = 1.0
        full = []
        for port in (applied, rates):
            g = b.AddSystem(MatrixGain(S))
            b.Connect(port, g.get_input_port())
            full.append(g.get_output_port())
        ports = (sensed, blk.output_port, applied, rates, *full)
    logs = [LogVectorOutput(port, b, DT) for port in ports]
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(0.05)
    ctx = sim.get_context()
    return [np.array(lg.FindLog(ctx).data()) for lg in logs]


@pytest.mark.parametrize("piezo", [PiezoConfig(half_range=6e-6), PiezoConfig(half_range=0.0),
                                   PiezoConfig(half_range=6e-6, bandwidth_hz=800.0)])
@pytest.mark.parametrize("sensor", [ForceSensorConfig(range_N=0.0), ForceSensorConfig(highpass_hz=0.0, range_N=0.0)])
def test_fused_loop_is_the_block_chain(piezo, sensor):
    """Sensed tensions, commanded and applied strokes, rates and their scatter onto every cable of the two
    fused LinearSystems vs the chain of sampled blocks (pick, high-pass, IFF law, saturation, lag,
    stroke-rate filter, scatter) on tensions that drive the strokes into the +-6 um limit: 1e-12 of each
    signal's largest value (the matrices multiplied out once: round-off)."""
    ref, got = _run(False, piezo, sensor), _run(True, piezo, sensor)
    for r, g in zip(ref, got):
        assert r.shape == g.shape and np.abs(r).max() > 0
        assert np.abs(g - r).max() <= 1e-12 * np.abs(r).max()
    if piezo.half_range:
        assert np.abs(ref[1]).max() > piezo.half_range       # the saturation was active


def test_spools_in_the_piezo_block_are_the_ramp():
    """With ``spools`` the piezo's block also integrates the CTC's held spool rates: its rest lengths are
    the standalone ramp's (rest0 + the sum of rate x dt, an AffineSystem of its own before), bit for
    bit, and its strokes and rates are the block's without spools, bit for bit."""
    model = catalog.load("manipulator")
    law = iff_law(model, LOOP, [70.0])
    piezo, sensor = PiezoConfig(half_range=6e-6), ForceSensorConfig(range_N=0.0)
    rest0 = np.linspace(0.3, 0.5, 18)
    outs = {}
    for spools in (False, True):
        b = DiagramBuilder()
        tensions = b.AddSystem(_tensions()).get_output_port()
        rates = b.AddSystem(Sine(np.linspace(1e-3, 2e-3, 18), np.linspace(5.0, 40.0, 18),
                                 np.linspace(0.0, 1.0, 18))).get_output_port(0)
        p = add_fused_loop(b, tensions, np.array(LOOP) - 1, sensor, law, piezo, DT, spools=rest0 if spools else None)
        if spools:
            b.Connect(rates, p.spool_rates)
            rest = p.rest_lengths
        else:
            eye = np.eye(18)
            ramp = b.AddSystem(AffineSystem(eye, DT * eye, np.zeros(18), eye, np.zeros((18, 18)), rest0, DT))
            b.Connect(rates, ramp.get_input_port())
            rest = ramp.get_output_port()
        logs = [LogVectorOutput(port, b, DT) for port in (rest, p.strokes_full, p.rates_full)]
        sim = Simulator(b.Build())
        sim.AdvanceTo(0.05)
        outs[spools] = [np.array(lg.FindLog(sim.get_context()).data()) for lg in logs]
    for r, g in zip(outs[False], outs[True]):
        assert np.abs(r).max() > 0 and np.array_equal(r, g)
    assert np.abs(outs[True][0] - rest0[:, None]).max() > 1e-6       # the ramp moved
