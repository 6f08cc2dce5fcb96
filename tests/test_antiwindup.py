"""The stroke-limited IFF (tensdrake.control.antiwindup, its Drake block) against independent truths:
plain IFF when unsaturated, and the energy a 1-DOF cable with a saturating stack takes out, by hand
(linear) and by a separate ODE integration (saturated)."""

from dataclasses import replace as rep

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, LogVectorOutput, MatrixGain, Multiplexer, Saturation, Sine
from scipy.integrate import solve_ivp

from tensdrake.control import antiwindup, filters
from tensdrake.control.iff import iff_controller
from tensdrake.control.registry import SiffLoop
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import load_scenario, with_disturbance
from tensdrake.diagrams.station import build_station
from tensdrake.systems.controllers.iff import controller_block
from tensdrake.systems.linear import linear_block

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def stroke_limited_block(gains, normalisers, cables, limits, leak_hz=0.0, tracking_hz=0.0):
    """The law's block as the station makes it (controller_block): with back-calculation its input is
    [y; s], s the applied stroke; the caller wires s (see _one_dof)."""
    if limits is None or tracking_hz == 0:
        law = antiwindup.leaky_iff_controller(gains, normalisers, leak_hz, cables)
    else:
        law = antiwindup.stroke_limited_controller(gains, normalisers, leak_hz, tracking_hz, cables)
    return controller_block(law)

K_CABLE = 6.0e5      # N/m: a loop cable of the manipulator (179 kN over 0.3 m)
K_S = 179e3          # N: the normaliser
F0 = 300.0           # N: its static tension
X = 20e-6            # m: the prescribed elongation's amplitude


def test_unsaturated_law_is_plain_iff():
    g, k = [40.0, 70.0], [K_S, K_S]
    a = antiwindup.leaky_iff_controller(g, k, 0.0, ["C7", "C8"])
    b = iff_controller(g, k, ["C7", "C8"])
    for M in ("A", "B", "C", "D"):
        assert np.array_equal(np.asarray(getattr(a, M)), np.asarray(getattr(b, M)))
    # with back-calculation and the applied stroke equal to the command, the same law again
    s = antiwindup.stroke_limited_controller(g, k, 3.0, 50.0, ["C7", "C8"])
    closed = np.asarray(s.A) + np.asarray(s.B)[:, 2:] @ np.asarray(s.C)
    assert np.allclose(closed, np.asarray(antiwindup.leaky_iff_controller(g, k, 3.0).A), rtol=0, atol=1e-12)


def _settle_s(g, leak_hz) -> float:
    """10 time constants of the unsaturated loop's slowest pole (1 + k (g / k_s) HP(s) / (s + w_l) = 0;
    without leak the root at 0 is the integrator the high-pass cancels, reached by no signal)."""
    w, wl = 2 * np.pi * 5.0, 2 * np.pi * leak_hz
    p = np.roots(np.polyadd(np.polymul([1, 2 * w, w * w], [1, wl]), [K_CABLE * g / K_S, 0, 0]))
    return 10.0 / np.min(np.abs(p.real[np.abs(p) > 1e-9]))


def _one_dof(law_block, omega: float, limit: float | None, settle_s: float):
    """A cable whose length is prescribed, x(t) = X sin(omega t), tension F = F0 + k (x - s) with s the
    applied (clipped) stroke, sensed through the 5 Hz second-order high-pass into the law. Returns the
    energy F ds/dt integrated over the last two periods, per period (J), and the applied stroke's log."""
    b = DiagramBuilder()
    x = b.AddSystem(Sine(np.array([X]), np.array([omega]), np.array([0.0])))
    hp = linear_block(filters.highpass(1, 5.0, 1.0), "force", "filtered", name="hp")
    b.AddSystem(hp.system)
    b.AddSystem(law_block.system)
    applied = law_block.output_port
    if limit is not None:
        sat = b.AddSystem(Saturation(np.array([-limit]), np.array([limit])))
        b.Connect(law_block.output_port, sat.get_input_port())
        applied = sat.get_output_port()
    law_in = law_block.input_port
    if law_block.input_port.size() == 2:            # back-calculation: the law reads the applied stroke
        ys = b.AddSystem(Multiplexer([1, 1]))
        b.Connect(applied, ys.get_input_port(1))
        b.Connect(ys.get_output_port(), law_block.input_port)
        law_in = ys.get_input_port(0)
    # F = F0 + k x - k s
    xs = b.AddSystem(Multiplexer([1, 1]))
    b.Connect(x.get_output_port(0), xs.get_input_port(0))
    b.Connect(applied, xs.get_input_port(1))
    lin = b.AddSystem(MatrixGain(np.array([[K_CABLE, -K_CABLE]])))
    b.Connect(xs.get_output_port(), lin.get_input_port())
    f0 = b.AddSystem(ConstantVectorSource(np.array([F0])))
    F = b.AddSystem(Adder(2, 1))
    b.Connect(lin.get_output_port(), F.get_input_port(0))
    b.Connect(f0.get_output_port(), F.get_input_port(1))
    b.Connect(F.get_output_port(), hp.input_port)
    b.Connect(hp.output_port, law_in)
    # energy: integral of F ds/dt, with ds/dt the law's rate where the stack follows it, 0 where clipped
    log_s = LogVectorOutput(applied, b, 1e-4)
    log_F = LogVectorOutput(F.get_output_port(), b, 1e-4)
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    # the high-pass at steady state for F0 (a sensor powered long before): its output starts at 0
    hp_ctx = hp.system.GetMyMutableContextFromRoot(ctx)
    lti = hp.system.GetSubsystemByName("hp_lti")
    lti.GetMyMutableContextFromRoot(ctx).SetContinuousState(np.linalg.solve(lti.A(), -lti.B() @ [F0]))
    del hp_ctx
    sim.get_mutable_integrator().set_target_accuracy(1e-8)
    T = 2 * np.pi / omega
    periods = max(4, int(np.ceil(settle_s / T)) + 2)        # the loop's slowest pole has settled
    sim.AdvanceTo(periods * T)
    t = log_s.FindLog(ctx).sample_times()
    s = log_s.FindLog(ctx).data()[0]
    Fv = log_F.FindLog(ctx).data()[0]
    last = (t >= (periods - 2) * T - 1e-9) & (t <= periods * T + 1e-9)   # exactly two periods (T on the log grid)
    # energy = integral F ds over the last two periods (trapezoid on ds: F between samples)
    ds = np.diff(s[last])
    Fm = 0.5 * (Fv[last][1:] + Fv[last][:-1])
    return float(np.sum(Fm * ds)) / 2.0, s


def _loop_response(C, omega):
    """T(j w) = L / (1 + L), L = k HP C: the stroke per prescribed elongation, unsaturated."""
    w = 2 * np.pi * 5.0
    s = 1j * omega
    hp = s * s / (s * s + 2 * w * s + w * w)
    L = K_CABLE * hp * C(s)
    return L / (1 + L)


@pytest.mark.parametrize("freq_hz, leak_hz", [(40.0, 0.0), (1.25, 0.0), (1.25, 10.0), (40.0, 10.0)])
def test_unsaturated_energy_per_cycle_is_the_hand_formula(freq_hz, leak_hz):
    """By hand: with x = X sin(w t) and s = Im(T X e^{j w t}), one period of F ds is
    integral (F0 + k (x - s)) ds = k integral x ds = -pi k X^2 Im T(j w) (the F0 and s terms close).
    Tolerance 2e-3: the trapezoid on the 0.1 ms log and the integrator's 1e-9 accuracy."""
    g = 40.0
    omega = 2 * np.pi * freq_hz
    block = stroke_limited_block([g], [K_S], ["C1"], None, leak_hz=leak_hz)
    energy, _ = _one_dof(block, omega, None, _settle_s(g, leak_hz))
    wl = 2 * np.pi * leak_hz
    T = _loop_response(lambda s: (g / K_S) / (s + wl), omega)
    hand = -np.pi * K_CABLE * X ** 2 * T.imag
    assert energy == pytest.approx(hand, rel=2e-3)
    if freq_hz < 5.0 and leak_hz == 0:
        assert hand < 0          # below the high-pass corner plain IFF puts energy in
    if freq_hz > 5.0:
        assert hand > 0


def _saturated_truth(g, leak_hz, tracking_hz, limit, omega, settle_s):
    """The same 1-DOF with back-calculation, integrated by scipy (states: the high-pass's two, the law's)."""
    w = 2 * np.pi * 5.0
    a1, a0 = 2 * w, w * w
    wl, wt = 2 * np.pi * leak_hz, 2 * np.pi * tracking_hz

    def rhs(t, z):
        h1, h2, xi, energy = z
        s = np.clip(xi, -limit, limit)
        F = F0 + K_CABLE * (X * np.sin(omega * t) - s)
        yhp = F - a0 * h1 - a1 * h2
        dxi = (g / K_S) * yhp - (wl + wt) * xi + wt * s
        ds = dxi if -limit < xi < limit else 0.0
        return [h2, -a0 * h1 - a1 * h2 + F, dxi, F * ds]

    T = 2 * np.pi / omega
    periods = max(4, int(np.ceil(settle_s / T)) + 2)
    z0 = [F0 / a0, 0.0, 0.0, 0.0]
    r = solve_ivp(rhs, (0, periods * T), z0, method="LSODA", rtol=1e-9, atol=1e-14, dense_output=True,
                  max_step=T / 100)
    e = r.sol(np.array([(periods - 2) * T, periods * T]))[3]
    return float(e[1] - e[0]) / 2.0


def test_saturated_energy_matches_an_independent_integration_and_dissipates():
    """At 40 Hz the unsaturated stroke (g = 200 m/s, 10 Hz leak) is ~14 um; clipped at 5 um the Drake
    block with back-calculation takes out per period what a scipy integration of the same equations
    gives (tolerance 1e-2: the log's 0.1 ms trapezoid at a kink), a positive energy."""
    g, limit, omega = 200.0, 5e-6, 2 * np.pi * 40.0
    block = stroke_limited_block([g], [K_S], ["C1"], (-limit, limit), leak_hz=10.0, tracking_hz=200.0)
    settle = _settle_s(g, 10.0)
    energy, s = _one_dof(block, omega, limit, settle)
    truth = _saturated_truth(g, 10.0, 200.0, limit, omega, settle)
    assert np.max(np.abs(s)) == pytest.approx(limit)         # it did saturate
    assert energy == pytest.approx(truth, rel=1e-2)
    assert energy > 0


def test_station_stroke_limited_law_without_leak_or_tracking_is_iff():
    """ctc+siff with no leak and no back-calculation is the preset's ctc+iff in the station: the same
    commanded strokes under a short pulse (physical preset, the pulse moved to 10 ms, 60 ms run); with
    them the law reads the applied strokes and commands others."""
    s = with_disturbance(load_scenario("physical"), "pulse")
    s = rep(s, duration=0.06, top_wrench=rep(s.top_wrench, pulse=rep(s.top_wrench.pulse, start=0.01, duration=0.02)))
    a = run(build_station(s), progress=False)
    siff = rep(s, controller="ctc+siff", loop=SiffLoop(gains=list(s.loop.gains), cables=list(s.loop.cables),
                                                       tracking_hz=0.0))
    b = run(build_station(siff), progress=False)
    assert np.abs(a.series["commanded_strokes"]).max() > 1e-7          # the loop did act
    assert np.array_equal(a.series["commanded_strokes"], b.series["commanded_strokes"])
    c = run(build_station(rep(siff, loop=rep(siff.loop, leak_hz=5.0, tracking_hz=200.0))), progress=False)
    assert not np.allclose(c.series["commanded_strokes"], a.series["commanded_strokes"])
