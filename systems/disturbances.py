"""Disturbances of the chapter-8 runs (thesis ch. 8.3, Table 19): precomputed signals played by Drake.

What this module gives (``diagrams/station.py`` embeds the configs in its Scenario)
-----------------------------------------------------------------------------------
Configs: plain dataclasses with typed fields and defaults, saved and loaded with Drake's typed YAML
(``yaml_dump_typed`` / ``yaml_load_typed``); ``validate(config)`` checks any of them (the YAML loader
sets fields one by one, so nothing is checked on construction) and raises :class:`DisturbanceError`
(a ``ValueError``) with one line naming the setting.

* :class:`WhiteNoise` ``(power, sample_time, start, seed)``: Simulink's "Band-Limited White Noise".
* :class:`ForcePulse` ``(amplitude, duration, start, direction)``: the rectangular force pulse.
* :class:`Sine` ``(amplitude, frequency, phase, start, duration)`` and :class:`Chirp` ``(amplitude,
  f_start, f_end, sweep, start, duration)``.
* :class:`TopWrench` ``(noise, pulse, sine, chirp)``: what acts on the top platform, the sum of the
  parts given (``None`` = absent). :class:`BaseMotion` ``(noise, sine, chirp, filter_tau,
  drive_frequency)``: the prescribed motion of the base platform.
* Presets after Table 19 and the thesis's Simulink files: :func:`thesis_top_noise`,
  :func:`thesis_base_noise`, :func:`thesis_pulse`, and :func:`preset` ``(name)`` -> (TopWrench,
  BaseMotion or None) for the command line's ``none | noise | noise-top | pulse | base`` (None: keep
  the welded base).

Diagram functions (each adds TrajectorySources to a DiagramBuilder and returns {port name: OutputPort};
the station exports them under these names):

* :func:`add_top_wrench` ``(builder, config, duration, period)`` -> ``{"disturbance.top_wrench"}``: a
  6-vector in the thesis's w1 order [Fx, Fy, Fz, Tx, Ty, Tz] (N, N m; world frame, at the top
  platform's frame origin). Feed it to :class:`tensdrake.systems.platform_io.BodyWrench` (the one place where
  this order becomes Drake's SpatialForce(tau, f); ``tensdrake.diagrams.disturbances.apply_top_wrench`` wires
  that and merges the cable forces).
* :func:`add_base_motion` ``(builder, config, duration, period)`` -> ``{"base.pose", "base.velocity",
  "base.state", "base.command"}``: the filtered displacement of the base platform from its home pose
  in the order [x, y, z, rx, ry, rz] (m, rad; roll, pitch, yaw about the world axes), its rate, both
  stacked (12), and the command of ``tensdrake.diagrams.disturbances.driven_base_plant`` (the plant whose base
  follows it): [pose at t_k; (pose(t_k+1) - pose(t_k)) / h] held on [t_k, t_k+1).
* :func:`top_wrench_samples` / :func:`base_motion_samples`: the same numbers without a diagram (for
  the records, the tests and the linear analyses).

``period`` is the plant's discrete step h (or, for a continuous plant, the hold period you choose);
``duration`` the run's length. Every signal is piecewise constant on the grid t_k = k h, exactly the
times at which a discrete plant samples its inputs (breaks are computed as k * h like Drake's periodic
events), and zero after the grid's end.

Semantics
---------
Band-limited white noise (Simulink): a new normal sample every Ts, held, with variance P / Ts per
channel; P is the noise power, the height of the two-sided power spectral density (unit^2/Hz). Table
19 writes "signal power (dB)" as 20 log10 P: the top platform's -34 dB is P = 0.0200 (the Simulink
files: 2e-2), which with Ts = 1.6e-5 s gives sqrt(P / Ts) = 35.3 N RMS, the 35 N of the table (10 log10
would give 5.0 N); the base's -240 dB is P = 1e-12, 0.25 mm RMS as the table says. The noise starts at
``start`` (0.1 s): its first sample is drawn there.

Ts = 1.6e-5 s is shorter than the plant step (~1e-4 s). Each step receives the noise's exact average
over that step (the integral of the held Simulink signal over [t_k, t_k+1] divided by h): the impulse
a step transmits is exact, and the averaged sequence keeps the spectrum's height P below the step's
Nyquist frequency 1 / (2 h): its two-sided PSD is P sum_m sinc^2((f - m/h) Ts) sinc^2((f - m/h) h),
P at low frequency, 0.89 P at 1 / (2 h) for Ts / h = 0.16. Its variance is about P / h (exactly
0.95 P / h for h = 1e-4 s: 13.8 N RMS): the rest of the 35 N lies above 1 / (2 h), where a step-h plant
cannot respond anyway. The pulse is averaged the same way (exactly: its edges at 0.5 and 0.7365 s fall
inside steps), sines and chirps by 5-point Gauss-Legendre quadrature on the part of each step inside
their interval.

Seeds: each noise has an int seed, stored in the config (so in the scenario file); the stream is
numpy's PCG64 from SeedSequence([seed, stream]) with stream 0 for the top and 1 for the base, so the two
are independent even with equal seeds, and a shorter run is a prefix of a longer one. The Simulink
realisation itself cannot be reproduced (another generator): only its statistics.

Base motion: the sum of its parts (noise, sine, chirp), averaged per step as above, passes through the
thesis's critically damped second-order filter 1 / (tau s + 1)^2 (``tensdrake.control.filters.
base_filter``, tau = 1 ms), discretised exactly for the piecewise-constant input (zero-order hold at h),
so pose and rate are exact at every t_k for the averaged input. (Against the response to the held
Ts signal itself this is another realisation of the same process: they differ by about h / (tau
sqrt 12) = 3 % RMS of the motion, their variances by h^2 / (12 tau^2) = 0.08 %.) The played trajectory
is the cubic Hermite through the (pose, rate) pairs at t_k, so ``base.velocity`` is its derivative and
equals the filter's rate at t_k. With the thesis's noise the filtered base moves sqrt(P / (4 tau)) =
16 um RMS per channel (the filter's noise bandwidth is 1 / (8 tau) = 125 Hz one-sided): Table 19's
0.25 mm is the raw noise before the filter.
"""

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import BsplineBasis
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial
from scipy.linalg import expm
from scipy.signal import lfilter, ss2tf

from tensdrake.control.filters import BASE_FILTER_TAU, base_filter
from tensdrake.errors import DisturbanceError

TOP_WRENCH_PORT = "disturbance.top_wrench"
BASE_POSE_PORT, BASE_VELOCITY_PORT, BASE_STATE_PORT = "base.pose", "base.velocity", "base.state"
BASE_COMMAND_PORT = "base.command"
WRENCH_NAMES = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")   # the thesis's w1 (Table 15), N and N m
BASE_NAMES = ("x", "y", "z", "rx", "ry", "rz")       # the thesis's w2, m and rad

TABLE19_SAMPLE_TIME = 1.6e-5   # s: T_sd = 1 / (10 f_max), eq. 8.3
TABLE19_TOP_POWER = 2e-2       # the Simulink files' value; Table 19: -34 dB = 10**(-34/20) = 0.01995
TABLE19_BASE_POWER = 1e-12     # Table 19: -240 dB
NOISE_START = 0.1              # s: the noise is active after 0.1 s
TOP_STREAM, BASE_STREAM = 0, 1
DEFAULT_TOP_SEED, DEFAULT_BASE_SEED = 23341, 23342   # 23341: Simulink's default seed (a label only)
BASE_DRIVE_FREQUENCY = 5e6     # Hz: the base's velocity servo (implicit damping 2 m (2 pi f); see BaseMotion)


def power_from_db(db: float) -> float:
    """Noise power P from Table 19's "signal power (dB)" = 20 log10 P.

    Args:
        db: the signal power, dB.

    Returns:
        P, unit^2/Hz.
    """
    return 10.0 ** (float(db) / 20.0)


def power_db(power: float) -> float:
    """Table 19's "signal power (dB)" of a noise power P: 20 log10 P.

    Args:
        power: P, unit^2/Hz (> 0).

    Returns:
        The signal power, dB.
    """
    return 20.0 * math.log10(power)


# --------------------------------------------------------------------------------------------------
# Configs
# --------------------------------------------------------------------------------------------------

@dataclass
class WhiteNoise:
    """Band-limited white noise on six channels: variance power[i] / sample_time, held sample_time,
    from ``start`` on. ``power`` per channel (unit^2/Hz; 0 switches a channel off).

    Attributes:
        power: The noise power P of each of the six channels (the two-sided spectral density), unit^2/Hz:
            N^2/Hz and (N m)^2/Hz on the top platform, m^2/Hz and rad^2/Hz on the base; 0 = channel off.
        sample_time: s, how long each random sample is held (Ts; Table 19: 1.6e-5 s).
        start: s, when the first sample is drawn (the noise is zero before).
        seed: The noise's own random seed (the top and the base draw independent streams even with equal
            seeds; a shorter run is a prefix of a longer one).
    """
    power: list[float] = field(default_factory=lambda: [TABLE19_TOP_POWER] * 6)
    sample_time: float = TABLE19_SAMPLE_TIME
    start: float = NOISE_START
    seed: int = DEFAULT_TOP_SEED


@dataclass
class ForcePulse:
    """A rectangular force of ``amplitude`` N along ``direction`` (a 3-vector, normalised; world frame),
    with the torque ``torque`` (N m, world frame), on [start, start + duration).

    The thesis (ch. 8.3) sizes it from the top noise: amplitude half its peak-to-peak (296 N / 2), and
    t_I = 0.236 T so that "its RMS over T equals the noise's". That holds for its mean over T = 1 s,
    148 x 0.2365 = 35 N; its RMS is 148 sqrt(0.2365) = 72 N. The numbers are kept as the thesis's.

    Attributes:
        amplitude: N, the force while the pulse lasts.
        duration: s, how long it lasts.
        start: s, when it begins.
        direction: The force's direction [x, y, z], world frame (normalised when the signal is built).
        torque: N m, the torque [Tx, Ty, Tz] (world frame) while the pulse acts.
    """
    amplitude: float = 148.0
    duration: float = 0.2365
    start: float = 0.5
    direction: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])
    torque: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])   # N m [Tx Ty Tz] while it acts


@dataclass
class Sine:
    """amplitude[i] sin(2 pi frequency (t - start) + phase) on [start, start + duration) (duration None:
    to the end of the run); amplitude per channel (N, N m on the top; m, rad on the base).

    Attributes:
        amplitude: The amplitude of each of the six channels (N, N m on the top platform; m, rad on the base).
        frequency: Hz.
        phase: rad, at ``start``.
        start: s, when the sine begins (zero before).
        duration: s, how long it lasts (absent: to the end of the run).
    """
    amplitude: list[float] = field(default_factory=lambda: [0.0] * 6)
    frequency: float = 10.0
    phase: float = 0.0
    start: float = 0.0
    duration: float | None = None


@dataclass
class Chirp:
    """amplitude[i] sin(phi(t - start)) on [start, start + duration), the instantaneous frequency going
    from f_start to f_end (Hz) linearly or geometrically (``sweep``: "linear" or "log").

    Attributes:
        amplitude: The amplitude of each of the six channels (N, N m on the top platform; m, rad on the base).
        f_start: Hz, the instantaneous frequency at ``start``.
        f_end: Hz, the instantaneous frequency at ``start + duration``.
        sweep: ``linear`` or ``log`` (geometric) change of the frequency.
        start: s, when the chirp begins (zero before).
        duration: s, how long it lasts.
    """
    amplitude: list[float] = field(default_factory=lambda: [0.0] * 6)
    f_start: float = 1.0
    f_end: float = 100.0
    sweep: str = "linear"
    start: float = 0.0
    duration: float = 1.0


@dataclass
class TopWrench:
    """The wrench on the top platform: the sum of the parts given (None: absent), in the order
    [Fx, Fy, Fz, Tx, Ty, Tz] (N, N m; world frame, at the platform's frame origin), through the input
    filter 1 / (filter_tau s + 1)^2 when ``filter_tau`` > 0.

    Attributes:
        noise: Band-limited white noise (:class:`WhiteNoise`; Table 19's top noise: ``thesis_top_noise``).
        pulse: A rectangular force pulse (:class:`ForcePulse`).
        sine: A sine per channel (:class:`Sine`).
        chirp: A swept sine per channel (:class:`Chirp`).
        filter_tau: The input filter's time constant (s); 0, the default: unfiltered (a reading of the
            author's model, whose Simscape input converters may filter the force as they do the base
            motion).
    """
    noise: WhiteNoise | None = None
    pulse: ForcePulse | None = None
    sine: Sine | None = None
    chirp: Chirp | None = None
    filter_tau: float = 0.0


@dataclass
class BaseMotion:
    """The prescribed motion of the base platform: the sum of the parts given, through the base filter
    1 / (filter_tau s + 1)^2. The plant's base follows it by a velocity servo: an implicit joint damping
    2 m (2 pi drive_frequency) per base coordinate, m the mass it moves (see
    ``tensdrake.diagrams.disturbances.driven_base_plant``).

    The channels are the base platform's displacement from its home pose, [x, y, z, rx, ry, rz] (m, rad;
    rotations about the world axes).

    Attributes:
        noise: Band-limited white noise (:class:`WhiteNoise`, m^2/Hz and rad^2/Hz; Table 19's:
            ``thesis_base_noise``).
        sine: A sine per channel (:class:`Sine`, m and rad).
        chirp: A swept sine per channel (:class:`Chirp`, m and rad).
        filter_tau: s, the time constant tau of the base filter 1 / (tau s + 1)^2 (the thesis: 1 ms).
        drive_frequency: Hz, the bandwidth of the velocity servo that makes the plant's base follow the
            filtered motion (an implicit damping 2 m (2 pi f) per base coordinate).
    """
    noise: WhiteNoise | None = None
    sine: Sine | None = None
    chirp: Chirp | None = None
    filter_tau: float = BASE_FILTER_TAU
    drive_frequency: float = BASE_DRIVE_FREQUENCY


PRESETS = ("none", "noise", "noise-top", "pulse", "base")


def preset(name: str) -> tuple[TopWrench, BaseMotion | None]:
    """The command line's ``--disturbance`` choices as (top wrench, base motion or None = welded base):
    ``noise`` Table 19 on the top and the base, ``noise-top`` the top's alone, ``base`` the base's
    alone, ``pulse`` the ch. 8.3 force pulse, ``none`` nothing.

    Args:
        name: ``none``, ``noise``, ``noise-top``, ``pulse`` or ``base``.

    Returns:
        ``(top_wrench, base_motion)``; base_motion None keeps the welded base.

    Raises:
        DisturbanceError: an unknown name.
    """
    table = {"none": (TopWrench(), None),
             "noise": (TopWrench(noise=thesis_top_noise()), BaseMotion(noise=thesis_base_noise())),
             "noise-top": (TopWrench(noise=thesis_top_noise()), None),
             "pulse": (TopWrench(pulse=thesis_pulse()), None),
             "base": (TopWrench(), BaseMotion(noise=thesis_base_noise()))}
    if name not in table:
        raise DisturbanceError(f"disturbance must be one of {', '.join(PRESETS)} (got {name!r})")
    return table[name]


def thesis_top_noise(seed: int = DEFAULT_TOP_SEED) -> WhiteNoise:
    """Table 19, top platform: P = 2e-2 (-34 dB) on Fx..Tz, Ts = 1.6e-5 s, from 0.1 s.

    Args:
        seed: the noise's seed.

    Returns:
        The :class:`WhiteNoise`.
    """
    return WhiteNoise([TABLE19_TOP_POWER] * 6, TABLE19_SAMPLE_TIME, NOISE_START, seed)


def thesis_base_noise(seed: int = DEFAULT_BASE_SEED) -> WhiteNoise:
    """Table 19, bottom platform: P = 1e-12 (-240 dB) on x..rz, Ts = 1.6e-5 s, from 0.1 s.

    Args:
        seed: the noise's seed.

    Returns:
        The :class:`WhiteNoise`.
    """
    return WhiteNoise([TABLE19_BASE_POWER] * 6, TABLE19_SAMPLE_TIME, NOISE_START, seed)


def thesis_pulse(direction=(1.0, 0.0, 0.0)) -> ForcePulse:
    """Ch. 8.3: 148 N for 0.2365 s from 0.5 s (the direction is not stated in the thesis; default +x).

    Args:
        direction: the force's direction [x, y, z], world frame.

    Returns:
        The :class:`ForcePulse`.
    """
    return ForcePulse(148.0, 0.2365, 0.5, [float(d) for d in direction])


# --------------------------------------------------------------------------------------------------
# Validation: one line naming the setting
# --------------------------------------------------------------------------------------------------

def _number(value, what: str, minimum: float | None = None, strict: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise DisturbanceError(f"{what} must be a number (got {value!r})")
    v = float(value)
    if not math.isfinite(v):
        raise DisturbanceError(f"{what} must be finite (got {value!r})")
    if minimum is not None and (v < minimum or (strict and v == minimum)):
        raise DisturbanceError(f"{what} must be {'>' if strict else '>='} {minimum:g} (got {value!r})")
    return v


def _vector(values, what: str, n: int, names=None, minimum: float | None = None) -> np.ndarray:
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise DisturbanceError(f"{what} must be a list of {n} numbers (got {values!r})")
    if len(values) != n:
        raise DisturbanceError(f"{what} must have {n} entries{' (' + ', '.join(names) + ')' if names else ''}, "
                               f"got {len(values)}")
    return np.array([_number(v, f"{what}[{names[i] if names else i}]", minimum) for i, v in enumerate(values)])


def _seed(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise DisturbanceError(f"{what} must be an int (got {value!r})")
    if value < 0:
        raise DisturbanceError(f"{what} must be >= 0 (got {value})")
    return int(value)


def _check_type(config, cls, what: str):
    if not isinstance(config, cls):
        raise DisturbanceError(f"{what} must be a {cls.__name__} (got {type(config).__name__})")


def validate(config, what: str | None = None, channels=WRENCH_NAMES) -> None:
    """Check any config of this module (and its parts); raise DisturbanceError naming the bad setting.

    Args:
        config: a :class:`WhiteNoise`, :class:`ForcePulse`, :class:`Sine`, :class:`Chirp`,
            :class:`TopWrench` or :class:`BaseMotion`.
        what: the name used in the message (None: the class's).
        channels: the six channels' names (for the message).

    Raises:
        DisturbanceError: the first bad setting, in one line.
    """
    what = what or type(config).__name__
    if isinstance(config, WhiteNoise):
        _vector(config.power, f"{what}.power", 6, channels, minimum=0.0)
        _number(config.sample_time, f"{what}.sample_time (s)", 0.0, strict=True)
        _number(config.start, f"{what}.start (s)", 0.0)
        _seed(config.seed, f"{what}.seed")
    elif isinstance(config, ForcePulse):
        _number(config.amplitude, f"{what}.amplitude (N)")
        _number(config.duration, f"{what}.duration (s)", 0.0, strict=True)
        _number(config.start, f"{what}.start (s)", 0.0)
        d = _vector(config.direction, f"{what}.direction", 3, ("x", "y", "z"))
        if not np.any(d):
            raise DisturbanceError(f"{what}.direction must not be zero")
        _vector(config.torque, f"{what}.torque (N m)", 3, ("x", "y", "z"))
    elif isinstance(config, Sine):
        _vector(config.amplitude, f"{what}.amplitude", 6, channels)
        _number(config.frequency, f"{what}.frequency (Hz)", 0.0, strict=True)
        _number(config.phase, f"{what}.phase (rad)")
        _number(config.start, f"{what}.start (s)", 0.0)
        if config.duration is not None:
            _number(config.duration, f"{what}.duration (s)", 0.0, strict=True)
    elif isinstance(config, Chirp):
        _vector(config.amplitude, f"{what}.amplitude", 6, channels)
        f0 = _number(config.f_start, f"{what}.f_start (Hz)", 0.0, strict=True)
        f1 = _number(config.f_end, f"{what}.f_end (Hz)", 0.0, strict=True)
        if f0 == f1:
            raise DisturbanceError(f"{what}: empty frequency range (f_start = f_end = {f0:g} Hz; for one "
                                   f"frequency use a Sine)")
        if config.sweep not in ("linear", "log"):
            raise DisturbanceError(f"{what}.sweep must be 'linear' or 'log' (got {config.sweep!r})")
        _number(config.start, f"{what}.start (s)", 0.0)
        _number(config.duration, f"{what}.duration (s)", 0.0, strict=True)
    elif isinstance(config, TopWrench):
        for name, cls in (("noise", WhiteNoise), ("pulse", ForcePulse), ("sine", Sine), ("chirp", Chirp)):
            part = getattr(config, name)
            if part is not None:
                _check_type(part, cls, f"{what}.{name}")
                validate(part, f"{what}.{name}", WRENCH_NAMES)
        _number(config.filter_tau, f"{what}.filter_tau (s)", 0.0)
    elif isinstance(config, BaseMotion):
        for name, cls in (("noise", WhiteNoise), ("sine", Sine), ("chirp", Chirp)):
            part = getattr(config, name)
            if part is not None:
                _check_type(part, cls, f"{what}.{name}")
                validate(part, f"{what}.{name}", BASE_NAMES)
        _number(config.filter_tau, f"{what}.filter_tau (s)", 0.0, strict=True)
        _number(config.drive_frequency, f"{what}.drive_frequency (Hz)", 0.0, strict=True)
    else:
        raise DisturbanceError(f"{what}: not a disturbance config (got {type(config).__name__})")


def _check_grid(duration, period) -> tuple[float, float]:
    return (_number(duration, "disturbance duration (s)", 0.0, strict=True),
            _number(period, "disturbance period (s): the plant step", 0.0, strict=True))


# --------------------------------------------------------------------------------------------------
# Signals on the step grid t_k = k h (arrays: rows are steps, columns channels)
# --------------------------------------------------------------------------------------------------

def step_grid(duration: float, period: float) -> np.ndarray:
    """Breaks t_k = k h, k = 0..n, n = ceil(duration / h): n steps covering [0, duration]. Computed as
    k * h, the same product as Drake's periodic event times, so a discrete plant samples at them exactly.

    Args:
        duration: s, the run's length (> 0).
        period: s, the step h of the grid (> 0).

    Returns:
        The breaks, (n + 1,), s.

    Raises:
        DisturbanceError: a duration or period not positive.
    """
    duration, period = _check_grid(duration, period)
    n = max(1, math.ceil(duration / period - 1e-9))
    return np.arange(n + 1) * period


def _rng(seed: int, stream: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), int(stream)])))


def simulink_noise(noise: WhiteNoise, t_end: float, stream: int = TOP_STREAM) -> tuple[np.ndarray, np.ndarray]:
    """The held Simulink signal up to t_end: (edges (m + 1,), values (m, 6)); sample i holds on
    [start + i Ts, start + (i + 1) Ts) with variance power / Ts. Rows are drawn in time order, so a
    shorter run is a prefix of a longer one.

    Args:
        noise: the noise.
        t_end: s, the end of the signal.
        stream: the random stream (0 the top, 1 the base).

    Returns:
        ``(edges, values)``: (m + 1,) s and (m, 6).
    """
    validate(noise, "noise")
    Ts, start = float(noise.sample_time), float(noise.start)
    m = max(0, math.ceil((float(t_end) - start) / Ts))
    z = _rng(noise.seed, stream).standard_normal((m, 6))
    return start + np.arange(m + 1) * Ts, z * np.sqrt(np.asarray(noise.power, float) / Ts)


def average_piecewise_constant(edges: np.ndarray, values: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """Exact averages over [breaks[k], breaks[k+1]] of the signal equal to values[i] on [edges[i],
    edges[i+1]) and zero outside: differences of its (piecewise-linear) running integral.

    Args:
        edges: the signal's edges, (m + 1,), s.
        values: its values, (m, c).
        breaks: the averaging grid, (n + 1,), s.

    Returns:
        The averages, (n, c).
    """
    values = np.asarray(values, float).reshape(len(edges) - 1, -1)
    running = np.vstack([np.zeros((1, values.shape[1])), np.cumsum(values * np.diff(edges)[:, None], axis=0)])
    at = np.column_stack([np.interp(breaks, edges, running[:, c]) for c in range(values.shape[1])])
    return np.diff(at, axis=0) / np.diff(breaks)[:, None]


NOISE_BLOCK = 1 << 15   # Ts samples drawn and integrated at a time (a 10 s run has 618 750 of them per stream)


def held_noise_averages(noise: WhiteNoise, breaks: np.ndarray, stream: int = TOP_STREAM,
                        block: int = NOISE_BLOCK) -> np.ndarray:
    """``average_piecewise_constant(*simulink_noise(noise, breaks[-1], stream), breaks)``, the noise drawn
    and integrated ``block`` samples at a time: the same draws in the same order and the same sequential
    running integral, so the same numbers bit for bit (a test holds them so), without the whole
    Ts-sampled signal and its integral in memory at once (~30 MB each per stream for 10 s).

    Args:
        noise: the noise.
        breaks: the averaging grid, (n + 1,), s.
        stream: the random stream (0 the top, 1 the base).
        block: the samples drawn and integrated at a time.

    Returns:
        The averages, (n, 6).
    """
    validate(noise, "noise")
    Ts, start = float(noise.sample_time), float(noise.start)
    m = max(0, math.ceil((float(breaks[-1]) - start) / Ts))
    at = np.zeros((len(breaks), 6))          # the running integral at the breaks (0 before the first edge)
    rng, sigma = _rng(noise.seed, stream), np.sqrt(np.asarray(noise.power, float) / Ts)
    running = np.zeros((1, 6))
    done = breaks < start                    # breaks before the noise: integral 0
    for a in range(0, m, block):
        b = min(a + block, m)
        edges = start + np.arange(a, b + 1) * Ts
        values = rng.standard_normal((b - a, 6)) * sigma
        running = np.cumsum(np.vstack([running[-1:], values * np.diff(edges)[:, None]]), axis=0)
        inside = ~done & (breaks <= edges[-1])
        for c in range(6):
            at[inside, c] = np.interp(breaks[inside], edges, running[:, c])
        done |= inside
    at[~done] = running[-1]                  # after the last edge: the whole integral
    return np.diff(at, axis=0) / np.diff(breaks)[:, None]


_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)


def _average_smooth(f, start: float, stop: float, breaks: np.ndarray) -> np.ndarray:
    """Averages over each step of f(tau) (tau = t - start) restricted to [start, stop), 5-point
    Gauss-Legendre on the part of the step inside; f maps (k, 5) times to (k, 5) values."""
    a, b = np.maximum(breaks[:-1], start), np.minimum(breaks[1:], stop)
    inside = np.maximum(b - a, 0.0)
    mid, half = 0.5 * (a + b), 0.5 * inside
    tau = mid[:, None] + half[:, None] * _GL_X[None, :] - start
    return np.where(inside > 0, (f(tau) @ _GL_W) * half / np.diff(breaks), 0.0)


def _sine_average(s: Sine, breaks: np.ndarray) -> np.ndarray:
    stop = math.inf if s.duration is None else s.start + s.duration
    unit = _average_smooth(lambda tau: np.sin(2 * np.pi * s.frequency * tau + s.phase), s.start, stop, breaks)
    return unit[:, None] * np.asarray(s.amplitude, float)[None, :]


def chirp_phase(c: Chirp, tau: np.ndarray) -> np.ndarray:
    """phi(tau) = 2 pi int_0^tau f: f = f0 + (f1 - f0) tau / T (linear) or f0 (f1 / f0)^(tau / T) (log).

    Args:
        c: the chirp.
        tau: times since its start, s.

    Returns:
        phi, rad, of tau's shape.
    """
    f0, f1, T = float(c.f_start), float(c.f_end), float(c.duration)
    if c.sweep == "linear":
        return 2 * np.pi * (f0 * tau + 0.5 * (f1 - f0) * tau ** 2 / T)
    r = math.log(f1 / f0)
    return 2 * np.pi * f0 * T / r * np.expm1(r * tau / T)


def _chirp_average(c: Chirp, breaks: np.ndarray) -> np.ndarray:
    unit = _average_smooth(lambda tau: np.sin(chirp_phase(c, tau)), c.start, c.start + c.duration, breaks)
    return unit[:, None] * np.asarray(c.amplitude, float)[None, :]


def _pulse_average(p: ForcePulse, breaks: np.ndarray) -> np.ndarray:
    a, b = np.maximum(breaks[:-1], p.start), np.minimum(breaks[1:], p.start + p.duration)
    frac = np.maximum(b - a, 0.0) / np.diff(breaks)
    d = np.asarray(p.direction, float)
    w = np.zeros(6)
    w[:3] = p.amplitude * d / np.linalg.norm(d)
    w[3:] = np.asarray(p.torque, float)
    return frac[:, None] * w[None, :]


def _check_nyquist(part, what: str, period: float) -> None:
    f = part.frequency if isinstance(part, Sine) else max(part.f_start, part.f_end)
    if f > 0.5 / period:
        raise DisturbanceError(f"{what}: {f:g} Hz is above the step's Nyquist frequency {0.5 / period:g} Hz "
                               f"(step {period:g} s): the averaged signal would not carry it")


def _sum_of_parts(config, breaks: np.ndarray, stream: int, what: str) -> np.ndarray:
    h = float(breaks[1] - breaks[0])
    total = np.zeros((len(breaks) - 1, 6))
    if config.noise is not None:
        total += held_noise_averages(config.noise, breaks, stream)
    if getattr(config, "pulse", None) is not None:
        total += _pulse_average(config.pulse, breaks)
    if config.sine is not None:
        _check_nyquist(config.sine, f"{what}.sine", h)
        total += _sine_average(config.sine, breaks)
    if config.chirp is not None:
        _check_nyquist(config.chirp, f"{what}.chirp", h)
        total += _chirp_average(config.chirp, breaks)
    return total


def top_wrench_samples(config: TopWrench, duration: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(breaks (n + 1,), wrench (n, 6)): the top wrench [Fx..Tz] held on each step [t_k, t_k+1).

    Args:
        config: the top wrench.
        duration: s, the run's length (> 0).
        period: s, the step h of the grid (> 0).

    Returns:
        ``(breaks, wrench)``: s, and N / N m.

    Raises:
        DisturbanceError: a bad setting, or a sine or chirp above the step's Nyquist frequency.
    """
    _check_type(config, TopWrench, "top wrench")
    validate(config, "top wrench")
    breaks = step_grid(duration, period)
    w = _sum_of_parts(config, breaks, TOP_STREAM, "top wrench")
    if config.filter_tau > 0:      # the filter's exact output at t_k; each step holds the mean of its ends
        p, _ = _filter_states(w, config.filter_tau, float(breaks[1] - breaks[0]))
        w = 0.5 * (p[:-1] + p[1:])
    return breaks, w


@dataclass
class BaseSamples:
    """The base motion on the grid (rows k = 0..n at t_k, columns x..rz): ``input`` is the filter's
    piecewise-constant input on [t_k, t_k+1) (n rows), pose / velocity / acceleration the filter's
    exact output, rate and right-hand second derivative at t_k (n + 1 rows).

    Args:
        t: the grid t_k, s.
        input: the filter's input on each step (n rows; m, rad).
        pose: the filtered displacement at t_k (m, rad).
        velocity: its rate (m/s, rad/s).
        acceleration: its right-hand second derivative (m/s^2, rad/s^2).
    """
    t: np.ndarray
    input: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def base_motion_samples(config: BaseMotion, duration: float, period: float) -> BaseSamples:
    """The base filter's response to the sum of the parts, exact at t_k (zero-order-hold discretisation
    of ``tensdrake.control.filters.base_filter``, exact for the piecewise-constant input).

    Args:
        config: the base motion.
        duration: s, the run's length (> 0).
        period: s, the step h of the grid (> 0).

    Returns:
        The :class:`BaseSamples`.

    Raises:
        DisturbanceError: a bad setting, or a sine or chirp above the step's Nyquist frequency.
    """
    _check_type(config, BaseMotion, "base motion")
    validate(config, "base motion")
    breaks = step_grid(duration, period)
    u = _sum_of_parts(config, breaks, BASE_STREAM, "base motion")
    p, v = _filter_states(u, config.filter_tau, float(breaks[1] - breaks[0]))
    # base_filter's states per channel are (displacement, rate); the acceleration is the rate's derivative
    filt = base_filter(1, config.filter_tau)
    A, B = np.asarray(filt.A), np.asarray(filt.B)
    acc = A[1, 0] * p + A[1, 1] * v + B[1, 0] * np.vstack([u, np.zeros((1, 6))])
    return BaseSamples(breaks, u, p, v, acc)


def _filter_states(u: np.ndarray, tau: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The states (displacement, rate) at t_k, k = 0..n, of 1 / (tau s + 1)^2 driven by u held on each step."""
    # base_filter(n) is n copies of one SISO filter: discretise that one (zero-order hold, exact for
    # the piecewise-constant input) and run its two states over all channels with lfilter
    filt = base_filter(1, tau)
    A, B = np.asarray(filt.A), np.asarray(filt.B)
    E = expm(np.block([[A, B], [np.zeros((1, 3))]]) * h)   # [[Ad, Bd], [0, 1]]
    Ad, Bd = E[:2, :2], E[:2, 2:]
    u_right = np.vstack([u, np.zeros((1, u.shape[1]))])    # u on [t_k, t_k+1); zero after the grid
    p, v = (lfilter(num[0], den, u_right, axis=0)           # state i at t_k, from u[0..k-1] (strictly proper)
            for num, den in (ss2tf(Ad, Bd, np.eye(2)[i:i + 1], np.zeros((1, 1))) for i in (0, 1)))
    return p, v


# --------------------------------------------------------------------------------------------------
# Drake sources
# --------------------------------------------------------------------------------------------------

def _held(breaks: np.ndarray, values: np.ndarray):
    """Zero-order hold of values (n, c) on [t_k, t_k+1), then zero (a last zero segment of length 1 s), as
    an order-1 B-spline on the breaks: the same numbers as ``PiecewisePolynomial.ZeroOrderHold`` at every
    time (the same right-continuous segment search; its constant returned as stored; a test holds the two
    equal) in 8 bytes per value instead of a Polynomial object each (~300 B: 225 MB for the base command
    of a 10 s run at 1e-4 s, 2 MB here)."""
    t = np.append(breaks, breaks[-1] + 1.0)
    y = np.vstack([values, np.zeros((1, values.shape[1]))])   # the last control point holds after the end
    return BsplineTrajectory(BsplineBasis(1, t), [row.reshape(-1, 1) for row in y])


def add_top_wrench(builder, config: TopWrench, duration: float, period: float) -> dict:
    """A TrajectorySource playing :func:`top_wrench_samples`.

    Args:
        builder: the diagram builder.
        config: the top wrench.
        duration: s, the run's length (> 0).
        period: s, the step h of the grid (> 0).

    Returns:
        ``{TOP_WRENCH_PORT: its output port}``.
    """
    breaks, w = top_wrench_samples(config, duration, period)
    src = builder.AddSystem(TrajectorySource(_held(breaks, w)))
    src.set_name(TOP_WRENCH_PORT)
    return {TOP_WRENCH_PORT: src.get_output_port()}


def _hermite_knots(samples: BaseSamples) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(breaks, poses, rates) of :func:`base_trajectory`: the grid plus one second settling to the last pose."""
    t = np.append(samples.t, samples.t[-1] + 1.0)
    return t, np.vstack([samples.pose, samples.pose[-1]]).T, np.vstack([samples.velocity, np.zeros((1, 6))]).T


def base_trajectory(samples: BaseSamples):
    """The cubic Hermite through the exact (pose, rate) pairs at t_k (after the grid: settling to the
    last pose).

    Args:
        samples: the base samples.

    Returns:
        The Drake PiecewisePolynomial (6 channels).
    """
    return PiecewisePolynomial.CubicHermite(*_hermite_knots(samples))


def _base_state_source(samples: BaseSamples):
    """A source of the pose (6), the rate (6) and both stacked (12) of :func:`base_trajectory` at the
    context's time, what ``TrajectorySource(base_trajectory(samples), output_derivative_order=1)`` gives
    (bit for bit: a test holds them equal), without the whole trajectory: a Drake PiecewisePolynomial
    keeps ~600 B per channel and segment (420 MB with its derivative for a 10 s run at 1e-4 s). Drake's
    CubicHermite computes each segment from its two end knots alone, so the segment the time falls in
    (Drake's segment search: right-continuous, clamped to the ends) is built when it is asked for, the
    last one kept (a function of the segment only, so contexts may share it); read at the loggers'
    period, not per step (~25 us per evaluation), each port computing only what it gives."""

    t, pose, rate = _hermite_knots(samples)
    breaks = t.tolist()
    # knots as rows: a segment's (6, 2) slices are then column-major views, which Drake takes without copies
    pose_rows, rate_rows = np.ascontiguousarray(pose.T), np.ascontiguousarray(rate.T)
    zeros = np.zeros(6)

    class BaseState(LeafSystem):
        def __init__(self):
            super().__init__()
            self._segment = (-1, None)
            for name, size, calc in (("state", 12, self._calc_state), ("pose", 6, self._calc_pose),
                                     ("velocity", 6, self._calc_velocity)):
                self.DeclareVectorOutputPort(name, size, calc, prerequisites_of_calc={self.time_ticket()})

        def _at(self, time: float):
            k = min(max(bisect.bisect_right(breaks, min(max(time, breaks[0]), breaks[-1])) - 1, 0), len(breaks) - 2)
            if self._segment[0] != k:
                self._segment = (k, PiecewisePolynomial.CubicHermite(t[k:k + 2], pose_rows[k:k + 2].T,
                                                                     rate_rows[k:k + 2].T))
            return self._segment[1]

        def _pose(self, time: float) -> np.ndarray:
            return self._at(time).value(time)[:, 0]

        def _rate(self, time: float) -> np.ndarray:
            # TrajectorySource's zero_derivatives_beyond_limits
            return self._at(time).EvalDerivative(time, 1)[:, 0] if breaks[0] <= time <= breaks[-1] else zeros

        def _calc_state(self, context, output):
            time = context.get_time()
            output.SetFromVector(np.concatenate([self._pose(time), self._rate(time)]))

        def _calc_pose(self, context, output):
            output.SetFromVector(self._pose(context.get_time()))

        def _calc_velocity(self, context, output):
            output.SetFromVector(self._rate(context.get_time()))

    return BaseState()


def base_command(samples: BaseSamples) -> np.ndarray:
    """(n, 12): [pose(t_k); (pose(t_k+1) - pose(t_k)) / h] for step k. A discrete plant that moves the
    base at that (secant) velocity during the step lands on pose(t_k+1) exactly.

    Args:
        samples: the base samples.

    Returns:
        The command, (n, 12).
    """
    return np.hstack([samples.pose[:-1], np.diff(samples.pose, axis=0) / np.diff(samples.t)[:, None]])


def add_base_motion(builder, config: BaseMotion, duration: float, period: float) -> dict:
    """Sources playing :func:`base_motion_samples`. Returns {BASE_STATE_PORT: [pose; velocity] (12) at t
    (the Hermite of :func:`base_trajectory` and its derivative), BASE_POSE_PORT: pose (6),
    BASE_VELOCITY_PORT: velocity (6), BASE_COMMAND_PORT: :func:`base_command` held on each step (a
    TrajectorySource), for the driven base}.

    Args:
        builder: the diagram builder.
        config: the base motion.
        duration: s, the run's length (> 0).
        period: s, the step h of the grid (> 0).

    Returns:
        Port name -> output port.
    """
    samples = base_motion_samples(config, duration, period)
    state = builder.AddSystem(_base_state_source(samples))
    state.set_name(BASE_STATE_PORT)
    command = builder.AddSystem(TrajectorySource(_held(samples.t, base_command(samples))))
    command.set_name(BASE_COMMAND_PORT)
    return {BASE_STATE_PORT: state.GetOutputPort("state"), BASE_POSE_PORT: state.GetOutputPort("pose"),
            BASE_VELOCITY_PORT: state.GetOutputPort("velocity"), BASE_COMMAND_PORT: command.get_output_port()}
