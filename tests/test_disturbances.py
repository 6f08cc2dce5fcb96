"""Disturbances (thesis ch. 8.3, Table 19): the noise's statistics through the step averaging, seeds, the
pulse, sine and chirp, the base filter, bad settings, and the two ways they reach the plant (the top
wrench, the driven base)."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.math import RollPitchYaw
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial
from scipy.signal import welch

from tensdrake import catalog
from tensdrake.diagrams.disturbances import apply_top_wrench, driven_base_plant, rates_to_velocities
from tensdrake.diagrams.equilibrium import home_rest_lengths
from tensdrake.diagrams.plant import add_cables, build_plant
from tensdrake.model import ModelError
from tensdrake.systems import disturbances as dist
from tensdrake.systems.disturbances import (
    BASE_COMMAND_PORT,
    BASE_POSE_PORT,
    BASE_STATE_PORT,
    BASE_VELOCITY_PORT,
    PRESETS,
    TOP_WRENCH_PORT,
    BaseMotion,
    Chirp,
    DisturbanceError,
    ForcePulse,
    Sine,
    TopWrench,
    WhiteNoise,
    _base_state_source,
    _held,
    add_base_motion,
    add_top_wrench,
    average_piecewise_constant,
    base_command,
    base_motion_samples,
    base_trajectory,
    chirp_phase,
    power_db,
    power_from_db,
    preset,
    simulink_noise,
    step_grid,
    thesis_base_noise,
    thesis_pulse,
    thesis_top_noise,
    top_wrench_samples,
    validate,
)

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

H = 1e-4   # a plant step; Ts / H = 0.16


def _after(t, w, t0):
    return w[t[:-1] >= t0]


# --------------------------------------------------------------------------------------------------
# Table 19's arithmetic
# --------------------------------------------------------------------------------------------------

def test_table19_signal_power_is_20_log10_of_the_noise_power():
    Ts = 1.6e-5
    P_top, P_base = power_from_db(-34.0), power_from_db(-240.0)
    assert P_top == pytest.approx(0.019953, rel=1e-4)
    assert power_db(2e-2) == pytest.approx(-33.98, abs=0.01)       # the Simulink files' 2e-2
    assert math.sqrt(P_top / Ts) == pytest.approx(35.3, abs=0.05)   # Table 19: 35 N RMS
    assert math.sqrt(P_base / Ts) == pytest.approx(0.25e-3, rel=1e-9)  # Table 19: 0.25 mm RMS
    # the other reading, 10 log10 P, would give 5 N: not the table's figure
    assert math.sqrt(10 ** (-3.4) / Ts) == pytest.approx(4.99, abs=0.01)


def test_raw_simulink_noise_has_variance_power_over_sample_time():
    noise = thesis_top_noise()
    edges, x = simulink_noise(noise, 1.0)
    assert edges[0] == pytest.approx(0.1) and np.allclose(np.diff(edges), 1.6e-5)
    n = len(x)
    # sample variance of n normal draws: relative standard error sqrt(2 / n) = 0.6 %; 4 of them
    assert np.all(np.abs(x.var(axis=0) / (2e-2 / 1.6e-5) - 1.0) < 4.0 * math.sqrt(2.0 / n))


# --------------------------------------------------------------------------------------------------
# The step average
# --------------------------------------------------------------------------------------------------

def test_average_of_piecewise_constant_matches_brute_force_overlaps():
    rng = np.random.default_rng(3)
    edges = np.sort(rng.uniform(0.05, 0.9, 41))
    values = rng.normal(size=(40, 2))
    breaks = np.linspace(0.0, 1.0, 27)
    avg = average_piecewise_constant(edges, values, breaks)
    ref = np.zeros_like(avg)
    for k in range(len(breaks) - 1):
        for i in range(len(edges) - 1):
            overlap = max(0.0, min(breaks[k + 1], edges[i + 1]) - max(breaks[k], edges[i]))
            ref[k] += overlap * values[i]
        ref[k] /= breaks[k + 1] - breaks[k]
    assert np.allclose(avg, ref, rtol=0, atol=1e-12)


def test_step_average_keeps_each_steps_impulse():
    cfg = TopWrench(noise=thesis_top_noise())
    t, w = top_wrench_samples(cfg, 0.3, H)
    edges, x = simulink_noise(cfg.noise, t[-1])
    # the impulse of the held signal over the run, from its own samples, against the steps' sum
    held = np.clip(np.minimum(edges[1:], t[-1]) - edges[:-1], 0.0, None)
    assert np.allclose(w.sum(axis=0) * H, held @ x, rtol=1e-10, atol=1e-12)
    # and per step, at a few steps, by brute force
    for k in (1001, 1002, 2500):
        overlap = np.clip(np.minimum(edges[1:], t[k + 1]) - np.maximum(edges[:-1], t[k]), 0.0, None)
        assert np.allclose(w[k] * H, overlap @ x, rtol=1e-10, atol=1e-14)


def _expected_variance_factor(t0: float, Ts: float, h: float, k: int = 400) -> float:
    """E[var of the step average] / (P / h) = (h / Ts) mean_k sum_j (overlap_jk / h)^2 (white samples)."""
    edges = t0 + np.arange(int(k * h / Ts) + 10) * Ts
    total = 0.0
    for a in t0 + np.arange(k) * h:
        overlap = np.clip(np.minimum(edges[1:], a + h) - np.maximum(edges[:-1], a), 0.0, None)
        total += np.sum((overlap / h) ** 2)
    return total / k * h / Ts


def test_step_averaged_noise_variance():
    t, w = top_wrench_samples(TopWrench(noise=thesis_top_noise()), 1.5, H)
    y = _after(t, w, 0.1)
    factor = _expected_variance_factor(0.1, 1.6e-5, H)
    assert factor == pytest.approx(0.95, abs=1e-9)          # 1 - Ts/(3h) + a correction: exactly 0.95 here
    expected = factor * 2e-2 / H
    n = y.size                                              # 6 independent channels pooled
    assert abs(y.var(axis=0).mean() / expected - 1.0) < 4.0 * math.sqrt(2.0 / n)   # 4 standard errors: 2 %
    assert abs(y.mean()) < 4.0 * math.sqrt(expected / n)


def test_step_averaged_noise_spectrum_is_the_simulink_height_below_the_steps_nyquist():
    P, Ts = 2e-2, 1.6e-5
    t, w = top_wrench_samples(TopWrench(noise=thesis_top_noise()), 1.5, H)
    y = _after(t, w, 0.1 + H)
    f, S = welch(y, fs=1.0 / H, nperseg=512, axis=0)     # one-sided: 2 x the two-sided PSD
    S = S.mean(axis=1)                                    # pooled over the 6 channels
    m = np.arange(-400, 401)
    g = f[:, None] - m[None, :] / H
    theory = 2.0 * P * np.sum(np.sinc(g * Ts) ** 2 * np.sinc(g * H) ** 2, axis=1)
    assert theory[0] == pytest.approx(2.0 * P, rel=1e-12)        # the Simulink height at low frequency
    assert theory[-1] == pytest.approx(0.893 * 2.0 * P, abs=0.01 * P)
    # bands of 32 bins x 6 channels x ~50 Welch segments: ~1.2 % standard error; 6 % = 5 of them
    for lo in range(1, 224, 32):
        band = slice(lo, lo + 32)
        assert S[band].mean() / theory[band].mean() == pytest.approx(1.0, abs=0.06), f"{f[band].mean():.0f} Hz"
    low = f < 0.1 / H
    assert S[low][1:].mean() / (2 * P) == pytest.approx(1.0, abs=0.06)


def test_noise_channels_are_independent_and_top_and_base_streams_differ():
    cfg = TopWrench(noise=thesis_top_noise(seed=5))
    t, w = top_wrench_samples(cfg, 1.5, H)
    y = _after(t, w, 0.1 + H)
    n = len(y)
    r = np.corrcoef(y.T)
    assert np.max(np.abs(r - np.eye(6))) < 4.0 / math.sqrt(n)          # 4 standard errors of a correlation
    # equal seed numbers for the top and the base give independent streams
    _, x_top = simulink_noise(WhiteNoise(seed=5), 1.0, stream=0)
    _, x_base = simulink_noise(WhiteNoise(seed=5), 1.0, stream=1)
    r = np.corrcoef(x_top[:, 0], x_base[:, 0])[0, 1]
    assert abs(r) < 4.0 / math.sqrt(len(x_top))


def test_noise_is_reproducible_by_seed_bit_for_bit():
    cfg = TopWrench(noise=thesis_top_noise(seed=11))
    _, a = top_wrench_samples(cfg, 0.5, H)
    _, b = top_wrench_samples(TopWrench(noise=thesis_top_noise(seed=11)), 0.5, H)
    _, c = top_wrench_samples(TopWrench(noise=thesis_top_noise(seed=12)), 0.5, H)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    _, longer = top_wrench_samples(cfg, 0.8, H)                         # a shorter run is a prefix
    assert np.array_equal(longer[:len(a) - 1], a[:-1])
    assert np.all(a[:int(0.1 / H) - 1] == 0.0)                           # silent before 0.1 s


def test_the_drake_source_plays_the_samples_at_the_plants_step_times():
    cfg = TopWrench(noise=thesis_top_noise(seed=2), pulse=thesis_pulse())
    duration = 0.6
    t, w = top_wrench_samples(cfg, duration, H)
    b = DiagramBuilder()
    port = add_top_wrench(b, cfg, duration, H)[TOP_WRENCH_PORT]
    hold = b.AddSystem(ZeroOrderHold(H, 6))       # samples its input at t_k like a discrete plant
    b.Connect(port, hold.get_input_port())
    log = LogVectorOutput(hold.get_output_port(), b, H)
    sim = Simulator(b.Build())
    sim.AdvanceTo(duration)
    data = log.FindLog(sim.get_context()).data().T
    # the hold's output on [t_k, t_k+1) is its input at t_(k-1); the log at t_k publishes after the update
    n = min(len(data) - 1, len(w))
    assert np.array_equal(data[1:n + 1], w[:n])


# --------------------------------------------------------------------------------------------------
# Pulse, sine, chirp
# --------------------------------------------------------------------------------------------------

def test_rectangular_pulse_timing_amplitude_and_direction():
    h = 1.0475e-4                          # a step that does not divide the pulse's edges
    t, w = top_wrench_samples(TopWrench(pulse=ForcePulse(148.0, 0.2365, 0.5, [0.0, 3.0, -4.0])), 1.0, h)
    fy, fz = w[:, 1], w[:, 2]
    assert np.all(w[:, [0, 3, 4, 5]] == 0.0)
    assert fy.sum() * h == pytest.approx(148.0 * 0.6 * 0.2365, rel=1e-12)      # the impulse, exactly
    assert fz.sum() * h == pytest.approx(-148.0 * 0.8 * 0.2365, rel=1e-12)
    full = (t[:-1] >= 0.5) & (t[1:] <= 0.7365)
    assert np.allclose(fy[full], 148.0 * 0.6, rtol=1e-12)
    off = (t[1:] <= 0.5) | (t[:-1] >= 0.7365)
    assert np.all(fy[off] == 0.0)
    first = np.argmax(t[1:] > 0.5)                  # the step holding the rising edge
    assert fy[first] == pytest.approx(148.0 * 0.6 * (t[first + 1] - 0.5) / h, rel=1e-9)
    assert thesis_pulse().direction == [1.0, 0.0, 0.0] and thesis_pulse().torque == [0.0, 0.0, 0.0]


def test_a_pulse_with_a_torque_acts_on_all_six_channels_at_once():
    """Simulink's scalar expansion of a one-channel pulse onto the six-channel wrench: 148 on each of
    Fx .. Tz over the same steps (the impulse per channel exact, as the force's above)."""
    h = 1.0475e-4
    p = ForcePulse(148.0 * np.sqrt(3.0), 0.2365, 0.5, [1.0, 1.0, 1.0], torque=[148.0, 148.0, 148.0])
    t, w = top_wrench_samples(TopWrench(pulse=p), 1.0, h)
    assert np.allclose(w.sum(axis=0) * h, 148.0 * 0.2365, rtol=1e-12)
    assert np.allclose(w, w[:, :1], rtol=1e-12, atol=0)          # the six channels equal, step by step


def test_sine_step_averages_match_the_closed_form():
    s = Sine(amplitude=[2.0, 0, 0, 0, 0, -1.0], frequency=370.0, phase=0.3, start=0.01, duration=0.05)
    t, w = top_wrench_samples(TopWrench(sine=s), 0.08, H)
    a, b = np.maximum(t[:-1], 0.01), np.minimum(t[1:], 0.06)
    om = 2 * np.pi * 370.0
    ref = np.where(b > a, (np.cos(om * (a - 0.01) + 0.3) - np.cos(om * (b - 0.01) + 0.3)) / (om * H), 0.0)
    assert np.allclose(w[:, 0], 2.0 * ref, rtol=0, atol=1e-12)
    assert np.allclose(w[:, 5], -ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("sweep", ["linear", "log"])
def test_chirp_frequency_sweep_and_step_averages(sweep):
    c = Chirp(amplitude=[1.0, 0, 0, 0, 0, 0], f_start=20.0, f_end=2000.0, sweep=sweep, start=0.02, duration=0.1)
    # instantaneous frequency (numerical derivative of the phase) from f_start to f_end
    tau = np.array([0.0, 0.05, 0.1])
    d = 1e-7
    f_inst = (chirp_phase(c, tau + d) - chirp_phase(c, tau - d)) / (2 * d) / (2 * np.pi)
    mid = 1010.0 if sweep == "linear" else 200.0
    assert np.allclose(f_inst, [20.0, mid, 2000.0], rtol=1e-6)
    t, w = top_wrench_samples(TopWrench(chirp=c), 0.15, H)
    # brute force: midpoint rule with 2000 points per step
    k = np.arange(len(t) - 1)
    fine = t[:-1, None] + (np.arange(2000) + 0.5)[None, :] * H / 2000
    inside = (fine >= 0.02) & (fine < 0.12)
    ref = np.where(inside, np.sin(chirp_phase(c, fine - 0.02)), 0.0).mean(axis=1)
    # the brute force's own error at the interval's ends: one fine cell of a unit signal
    assert np.allclose(w[k, 0], ref, rtol=0, atol=1e-3)
    assert np.allclose(w[(t[:-1] > 0.021) & (t[1:] < 0.119), 0], ref[(t[:-1] > 0.021) & (t[1:] < 0.119)],
                       rtol=0, atol=1e-6)


def test_sine_or_chirp_above_the_steps_nyquist_is_refused():
    with pytest.raises(DisturbanceError, match="Nyquist"):
        top_wrench_samples(TopWrench(chirp=Chirp(amplitude=[1.0] * 6, f_start=10.0, f_end=6000.0)), 0.1, H)
    with pytest.raises(DisturbanceError, match="Nyquist"):
        base_motion_samples(BaseMotion(sine=Sine(amplitude=[1e-6] * 6, frequency=5001.0)), 0.1, H)


# --------------------------------------------------------------------------------------------------
# Base motion through the base filter
# --------------------------------------------------------------------------------------------------

def test_base_filter_steady_state_of_a_sine_matches_its_transfer_function():
    tau, f, A = 1e-3, 80.0, 1e-5
    s = Sine(amplitude=[A, 0, 0, 0, 0, 0], frequency=f)
    S = base_motion_samples(BaseMotion(sine=s, filter_tau=tau), 0.1, H)
    om = 2 * np.pi * f
    Hj = 1.0 / (1j * om * tau + 1.0) ** 2                  # 1 / (tau s + 1)^2 at s = j omega
    late = S.t > 0.03                                      # 30 tau: the transient is gone
    ref = A * np.imag(Hj * np.exp(1j * om * S.t[late]))
    ref_v = A * np.imag(1j * om * Hj * np.exp(1j * om * S.t[late]))
    # the averaged, held input carries the sine to (pi f h)^2 / 6 = 1e-5 and its images far above the
    # filter's corner: 1e-3 of the amplitude is a generous bound
    assert np.max(np.abs(S.pose[late, 0] - ref)) < 1e-3 * A
    assert np.max(np.abs(S.velocity[late, 0] - ref_v)) < 1e-3 * A * om
    assert np.all(S.pose[:, 1:] == 0.0)


def test_base_noise_through_the_filter_moves_16_um_rms():
    S = base_motion_samples(BaseMotion(noise=thesis_base_noise()), 1.5, H)
    late = S.t > 0.12
    expected = 1e-12 / (4 * 1e-3)                          # P / (4 tau): P times the filter's two-sided bandwidth
    # ~1.4 s / (2 tau) ~ 700 correlation times per channel, 6 channels: ~2 % standard error; 10 %
    assert S.pose[late].var(axis=0).mean() / expected == pytest.approx(1.0, abs=0.10)
    assert np.all(S.pose[S.t <= 0.1] == 0.0)


def test_base_ports_are_the_samples_and_the_secant_command():
    cfg = BaseMotion(noise=thesis_base_noise(seed=4))
    duration = 0.2
    S = base_motion_samples(cfg, duration, H)
    b = DiagramBuilder()
    ports = add_base_motion(b, cfg, duration, H)
    logs = {k: LogVectorOutput(p, b, H) for k, p in ports.items()}
    sim = Simulator(b.Build())
    sim.AdvanceTo(duration)
    ctx = sim.get_context()
    t = logs[BASE_STATE_PORT].FindLog(ctx).sample_times()
    k = np.rint(t / H).astype(int)
    state = logs[BASE_STATE_PORT].FindLog(ctx).data().T
    assert np.allclose(state[:, :6], S.pose[k], rtol=0, atol=1e-12 * np.abs(S.pose).max())
    assert np.allclose(state[:, 6:], S.velocity[k], rtol=0, atol=1e-9 * np.abs(S.velocity).max())
    command = logs[BASE_COMMAND_PORT].FindLog(ctx).data().T[:-1]
    assert np.array_equal(command, base_command(S)[k[:-1]])
    # the secant rate carries the pose from one step time to the next
    assert np.allclose(command[:, :6] + H * command[:, 6:], S.pose[k[:-1] + 1], rtol=0, atol=1e-18)
    assert np.array_equal(logs[BASE_POSE_PORT].FindLog(ctx).data().T, state[:, :6])
    assert np.array_equal(logs[BASE_VELOCITY_PORT].FindLog(ctx).data().T, state[:, 6:])


# --------------------------------------------------------------------------------------------------
# Settings
# --------------------------------------------------------------------------------------------------

def test_configs_round_trip_through_drakes_typed_yaml():
    top = TopWrench(noise=thesis_top_noise(seed=7), pulse=thesis_pulse((0.0, 1.0, 0.0)),
                    sine=Sine(amplitude=[1, 2, 3, 4, 5, 6], frequency=12.5, duration=0.3),
                    chirp=Chirp(amplitude=[1, 0, 0, 0, 0, 0], sweep="log"))
    base = BaseMotion(noise=thesis_base_noise(), drive_frequency=2e4)
    for cfg in (top, base, TopWrench(), BaseMotion()):
        text = yaml_dump_typed(cfg)
        back = yaml_load_typed(schema=type(cfg), data=text)
        assert back == cfg
        validate(back)
    assert yaml_load_typed(schema=TopWrench, data="pulse: {direction: [0, 0, 1]}").pulse == \
        ForcePulse(direction=[0.0, 0.0, 1.0])


_T, _B = TopWrench, BaseMotion


@pytest.mark.parametrize("config, message", [
    (_T(noise=WhiteNoise(power=[-1.0] * 6)), r"top.noise.power\[Fx\] must be >= 0"),
    (_T(noise=WhiteNoise(power=[1.0] * 5)), "top.noise.power must have 6 entries"),
    (_T(noise=WhiteNoise(power=[float("nan")] * 6)), "must be finite"),
    (_T(noise=WhiteNoise(sample_time=0.0)), r"sample_time \(s\) must be > 0"),
    (_T(noise=WhiteNoise(sample_time=-1e-5)), r"sample_time \(s\) must be > 0"),
    (_T(noise=WhiteNoise(start=-0.1)), r"start \(s\) must be >= 0"),
    (_T(noise=WhiteNoise(seed=1.5)), "top.noise.seed must be an int"),
    (_T(noise=WhiteNoise(seed=True)), "seed must be an int"),
    (_T(noise=WhiteNoise(seed="7")), "seed must be an int"),
    (_T(noise=WhiteNoise(seed=-3)), "seed must be >= 0"),
    (_T(pulse=ForcePulse(duration=-0.1)), r"top.pulse.duration \(s\) must be > 0"),
    (_T(pulse=ForcePulse(duration=0.0)), r"pulse.duration \(s\) must be > 0"),
    (_T(pulse=ForcePulse(direction=[0, 0, 0])), "direction must not be zero"),
    (_T(pulse=ForcePulse(amplitude="big")), r"amplitude \(N\) must be a number"),
    (_T(chirp=Chirp(f_start=50.0, f_end=50.0)), "top.chirp: empty frequency range"),
    (_T(chirp=Chirp(f_start=-1.0)), r"f_start \(Hz\) must be > 0"),
    (_T(chirp=Chirp(sweep="cubic")), "sweep must be 'linear' or 'log'"),
    (_T(chirp=Chirp(duration=0.0)), r"chirp.duration \(s\) must be > 0"),
    (_T(sine=Sine(frequency=0.0)), r"frequency \(Hz\) must be > 0"),
    (_T(sine=Sine(duration=-1.0)), r"sine.duration \(s\) must be > 0"),
    (_T(noise=ForcePulse()), "top.noise must be a WhiteNoise"),
    (_B(filter_tau=0.0), r"base.filter_tau \(s\) must be > 0"),
    (_B(drive_frequency=-1.0), r"drive_frequency \(Hz\) must be > 0"),
    (_B(noise=WhiteNoise(power=[-1e-12] * 6)), r"base.noise.power\[x\] must be >= 0"),
])
def test_bad_settings_are_refused_with_one_line_naming_them(config, message):
    with pytest.raises(DisturbanceError, match=message) as info:
        validate(config, "top" if isinstance(config, TopWrench) else "base")
    assert "\n" not in str(info.value)


def test_presets_of_the_command_line():
    top, base = preset("noise")
    assert top == TopWrench(noise=thesis_top_noise()) and base == BaseMotion(noise=thesis_base_noise())
    assert top.noise.seed != base.noise.seed
    assert preset("noise-top")[1] is None and preset("base")[0] == TopWrench()
    assert preset("pulse")[0].pulse == ForcePulse(148.0, 0.2365, 0.5, [1.0, 0.0, 0.0])
    assert preset("none") == (TopWrench(), None) and set(PRESETS) == {"none", "noise", "noise-top", "pulse", "base"}
    with pytest.raises(DisturbanceError, match="disturbance must be one of none, noise"):
        preset("wind")


def test_bad_grid_is_refused():
    with pytest.raises(DisturbanceError, match="period"):
        step_grid(1.0, 0.0)
    with pytest.raises(DisturbanceError, match="duration"):
        top_wrench_samples(TopWrench(), -1.0, H)
    with pytest.raises(DisturbanceError, match="not a disturbance config"):
        validate(3.0)


# --------------------------------------------------------------------------------------------------
# Into the plant: the top wrench and the driven base, on the chapter-8 manipulator
# --------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def manipulator():
    m = catalog.load("manipulator")
    return m, home_rest_lengths(m)


def test_top_wrench_in_thesis_order_reaches_the_upper_platform(manipulator):
    m, op = manipulator
    w = np.array([3.0, -2.0, 5.0, 0.4, -0.7, 0.2])          # [Fx, Fy, Fz, Tx, Ty, Tz]

    def accelerations(wrench):
        b = DiagramBuilder()
        mp = build_plant(b, m, 0.0, visuals=False)
        cables = add_cables(b, mp, bilateral=op.bilateral, rest_lengths=op.rest_lengths, forces_to_plant=False)
        src = b.AddSystem(ConstantVectorSource(wrench))
        apply_top_wrench(b, mp, src.get_output_port(), "upper", [cables.GetOutputPort("spatial_forces")])
        d = b.Build()
        ctx = d.CreateDefaultContext()
        return mp, ctx, d.EvalTimeDerivatives(ctx).CopyToVector()[mp.plant.num_positions():]

    mp, ctx, a1 = accelerations(w)
    _, _, a0 = accelerations(np.zeros(6))
    plant = mp.plant
    pctx = plant.GetMyContextFromRoot(ctx)
    J = plant.CalcJacobianSpatialVelocity(pctx, JacobianWrtVariable.kV, mp.bodies["upper"].body_frame(),
                                          np.zeros(3), plant.world_frame(), plant.world_frame())
    expected = np.linalg.solve(plant.CalcMassMatrix(pctx), J.T @ np.concatenate([w[3:], w[:3]]))  # Drake: [tau; f]
    assert np.allclose(a1 - a0, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def _driven_run(m, op, base: BaseMotion | None, duration: float, h: float, top: TopWrench | None = None):
    """Plant + cables (+ driven base following ``base``; welded if None) (+ top wrench); logs at h."""
    b = DiagramBuilder()
    if base is None:
        mp, driven = build_plant(b, m, h, visuals=False), None
    else:
        driven = driven_base_plant(b, m, h, base, visuals=False)
        mp = driven.model_plant
        b.Connect(add_base_motion(b, base, duration, h)[BASE_COMMAND_PORT], driven.command)
    cables = add_cables(b, mp, bilateral=op.bilateral, rest_lengths=op.rest_lengths, forces_to_plant=top is None)
    if top is not None:
        apply_top_wrench(b, mp, add_top_wrench(b, top, duration, h)[TOP_WRENCH_PORT], "upper",
                         [cables.GetOutputPort("spatial_forces")])
    log = LogVectorOutput(mp.plant.get_state_output_port(), b, h)
    sim = Simulator(b.Build())
    sim.AdvanceTo(duration)
    X = log.FindLog(sim.get_context()).data()
    return mp, driven, log.FindLog(sim.get_context()).sample_times(), mp.q_from_plant(X[:mp.plant.num_positions()]), sim


def test_driven_base_follows_the_filtered_noise_on_the_manipulator(manipulator):
    m, op = manipulator
    h, duration = 1e-4, 0.12
    base = BaseMotion(noise=WhiteNoise(power=[1e-12] * 6, start=0.02, seed=9))
    mp, driven, t, q, sim = _driven_run(m, op, base, duration, h)
    S = base_motion_samples(base, duration, h)
    k = np.rint(t / h).astype(int)
    command = S.pose[k][:, [3, 4, 5, 0, 1, 2]]              # -> the joint's [roll, pitch, yaw, x, y, z]
    actual = q[driven.coordinates].T - driven.home
    late = t > 0.05
    rms = command[late].std(axis=0)
    error = (actual - command)[late]
    # measured 0.02 % (rotations) at the default servo over 0.3 s (benchmark); 0.2 % here
    assert np.all(np.sqrt((error ** 2).mean(axis=0)) < 0.002 * rms)
    assert np.all(actual[t < 0.02] == pytest.approx(0.0, abs=1e-12))   # at rest before the noise
    # the joint's coordinates are the body's world pose: rpy about the world axes and its position
    plant = mp.plant
    X = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(sim.get_context()), mp.bodies["lower"])
    qb = mp.positions(plant.GetMyContextFromRoot(sim.get_context()))[driven.coordinates]
    assert np.allclose(RollPitchYaw(X.rotation()).vector(), qb[:3], atol=1e-14)
    assert np.allclose(X.translation(), qb[3:], atol=1e-14)


def test_driven_base_at_rest_is_the_welded_base(manipulator):
    m, op = manipulator
    h, duration = 1e-4, 0.03
    top = TopWrench(pulse=ForcePulse(40.0, 0.01, 0.0, [1.0, 0.0, 1.0]))
    still = BaseMotion()                                     # no parts: the base is held at home
    mp_w, _, t_w, q_w, _ = _driven_run(m, op, None, duration, h, top)
    mp_d, driven, t_d, q_d, _ = _driven_run(m, op, still, duration, h, top)
    others = driven.welded_coordinates
    assert len(others) == m.dof and np.array_equal(np.sort(np.concatenate([others, driven.coordinates])),
                                                   np.arange(len(q_d)))
    motion = np.abs(q_w - q_w[:, :1]).max()
    assert motion > 1e-5                                       # the pulse moves the structure
    assert np.abs(q_d[others] - q_w).max() < 1e-4 * motion
    # the base gives way by reaction / (damping / h) only
    assert np.abs(q_d[driven.coordinates] - driven.home[:, None]).max() < 1e-4 * motion


def test_driven_base_settings_are_checked(manipulator):
    m, _ = manipulator
    with pytest.raises(ModelError, match="discrete plant"):
        driven_base_plant(DiagramBuilder(), m, 0.0)
    with pytest.raises(ModelError, match="exactly one body welded"):
        driven_base_plant(DiagramBuilder(), catalog.load("s3-simplex"), 1e-4)
    with pytest.raises(DisturbanceError, match="drive_frequency"):
        driven_base_plant(DiagramBuilder(), m, 1e-4, BaseMotion(drive_frequency=0.0))


def test_the_lean_sources_play_the_piecewise_polynomials_bit_for_bit():
    # the held signals (an order-1 B-spline) and the base state (its Hermite built a segment at a time)
    # against the PiecewisePolynomial and TrajectorySource they replace, on and beside every break
    duration = 0.05
    S = base_motion_samples(BaseMotion(noise=thesis_base_noise(seed=2), sine=Sine([1e-4] * 6, 30.0, start=0.0)),
                            duration, H)
    grid = np.arange(len(S.t)) * H
    times = np.concatenate([grid, np.nextafter(grid, -1.0), np.nextafter(grid, 1.0), 1e-3 * np.arange(60),
                            np.random.default_rng(0).uniform(-0.01, duration + 1.2, 2000), [duration + 1.0, 5.0]])
    cmd = base_command(S)
    t = np.append(S.t, S.t[-1] + 1.0)
    zoh = PiecewisePolynomial.ZeroOrderHold(t, np.vstack([cmd, np.zeros((2, 12))]).T)   # what _held was
    held = _held(S.t, cmd)
    lean, full = _base_state_source(S), TrajectorySource(base_trajectory(S), output_derivative_order=1)
    contexts = [(lean, lean.CreateDefaultContext()), (full, full.CreateDefaultContext())]
    for time in times:
        assert np.array_equal(held.value(time), zoh.value(time)), time
        for sys_, ctx in contexts:
            ctx.SetTime(time)
        (lean_, lctx), (full_, fctx) = contexts
        b = full_.get_output_port().Eval(fctx)
        assert np.array_equal(lean_.GetOutputPort("state").Eval(lctx), b), time
        assert np.array_equal(lean_.GetOutputPort("pose").Eval(lctx), b[:6]), time
        assert np.array_equal(lean_.GetOutputPort("velocity").Eval(lctx), b[6:]), time


@pytest.mark.parametrize("duration, period, block", [(1.5, 1e-4, 1 << 15), (0.7, 1e-4, 1000), (0.3, 7e-5, 37),
                                                     (0.4, 1e-4, 1)])
def test_blockwise_noise_averages_are_the_whole_signals_bit_for_bit(duration, period, block):
    """The per-step noise averages drawn and integrated a block at a time (what a long run uses, to keep
    the Ts-sampled signal out of memory) equal those of the whole held signal exactly, for blocks that
    split steps anywhere; before the noise starts they are zero."""
    noise = dist.thesis_top_noise(seed=5)
    breaks = dist.step_grid(duration, period)
    whole = dist.average_piecewise_constant(*dist.simulink_noise(noise, breaks[-1], 1), breaks)
    assert np.array_equal(dist.held_noise_averages(noise, breaks, 1, block), whole)
    assert not dist.held_noise_averages(noise, dist.step_grid(0.05, period), 1, block).any()


def test_a_filtered_top_wrench_is_the_base_filters_response():
    """TopWrench.filter_tau: the wrench through 1 / (tau s + 1)^2 (a reading of the author's input
    converters). Independent truth: the filter's analytic step response 1 - (1 + t/tau) exp(-t/tau) at
    each step's middle (the held samples are the means of the filter's exact values at the step's ends:
    within h^2/8 max|y''| = 1.25e-3 of the amplitude for tau = 1 ms, h = 1e-4 s), and the impulse through
    the filter is the pulse's (its DC gain is 1)."""
    h, tau = 1e-4, 1e-3
    p = ForcePulse(100.0, 0.2, 0.1, [1.0, 0.0, 0.0])
    t, raw = top_wrench_samples(TopWrench(pulse=p), 0.5, h)
    _, w = top_wrench_samples(TopWrench(pulse=p, filter_tau=tau), 0.5, h)
    assert w.sum(axis=0)[0] * h == pytest.approx(raw.sum(axis=0)[0] * h, rel=1e-6)
    mid = 0.5 * (t[:-1] + t[1:])
    rise = (mid > 0.1) & (mid < 0.1 + 10 * tau)
    x = (mid[rise] - 0.1) / tau
    y = 1.0 - (1.0 + x) * np.exp(-x)
    assert np.abs(w[rise, 0] - 100.0 * y).max() < 2e-3 * 100.0
    with pytest.raises(DisturbanceError, match="filter_tau"):
        top_wrench_samples(TopWrench(pulse=p, filter_tau=-1.0), 0.5, h)


def test_the_servo_maps_coordinate_rates_to_the_joints_velocities():
    """The driven base's servo commands its RpyFloatingJoint's angular velocity from the secant rpy rates
    through rates_to_velocities at home: Drake's own inverse map (rpy rates from the angular velocity,
    what the plant integrates) gives the rates back, at a tilted home too; identity at rpy = 0 (the
    catalog's bases); the translations pass through."""
    assert np.array_equal(rates_to_velocities([0.0, -0.0, 0.0]), np.eye(6))
    rpy = np.array([0.4, -0.3, 1.1])
    M = rates_to_velocities(rpy)
    rates = np.array([0.7, -1.3, 0.2])
    back = RollPitchYaw(rpy).CalcRpyDtFromAngularVelocityInParent(M[:3, :3] @ rates)
    assert np.allclose(back, rates, rtol=0, atol=1e-14)
    assert np.array_equal(M[3:, 3:], np.eye(3)) and not M[:3, 3:].any() and not M[3:, :3].any()
