"""Faults of the chapter-8 station as Drake primitives: a cable snaps, a force sensor fails, a piezo dies.

The settings are typed-YAML dataclasses (:class:`Faults`, part of ``tensdrake.diagrams.station.Scenario``); each
fault acts from its ``time`` (s) on, and the simulation goes on:

``CableSnap``    the cable's force is exactly zero from then on: its passive stiffness and damping are
                 multiplied by the cable system's ``intact`` input (``tensdrake.systems.cables``), which a
                 ``TrajectorySource`` (zero-order hold) switches from 1 to 0. Inside the force path, so the
                 plant, the tension port, the sensors and the CTC's measurement all see the snap.
``SensorFault``  a loop cable's force sensor (after its high-pass, noise and range: what the law reads)
                 ``stuck`` at its last reading, reading ``zero``, or ``noisy`` (white noise of
                 ``noise_rms_N`` added, held ``noise_period``).
``PiezoFault``   a loop cable's piezo ``dead`` (its stroke frozen where it was) or ``saturated`` (stuck
                 at a stroke limit, ``limit`` upper or lower: the preset's mid +- half range, or the
                 APA120ML's +-60 um when the scenario has no stroke limit). It acts on the piezo's
                 command, before the stroke limit and the stroke-rate filter, so the applied stroke and
                 its rate stay consistent (exactly frozen when the piezo has no lag, as in both presets).

A sensor or piezo fault block is ONE ``TrajectoryAffineSystem`` (C++): y = C(t) x + D(t) u + y0(t) with
piecewise-constant matrices switched at the fault times, and a discrete state x (the plant's step)
that tracks the input until a hold fault freezes it (x_{k+1} = A(t) x_k + B(t) u_k). A noisy sensor's
noise is a ``RandomSource`` seeded, like every random source, from the scenario's seed. Nothing here
runs Python in the step loop.
"""


import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Multiplexer, RandomSource, TrajectoryAffineSystem, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from tensdrake.errors import ControllerSettingError

from .actuators.piezo import HALF_RANGE, PiezoConfig

SENSOR_MODES = ("stuck", "zero", "noisy")
PIEZO_MODES = ("dead", "saturated")
PIEZO_LIMITS = ("upper", "lower")


@dataclass
class CableSnap:
    """Cable ``cable`` (1-based) snaps at ``time`` s: its force is zero from then on.

    Attributes:
        cable: The cable that snaps, 1-based (one snap per cable).
        time: s, when it snaps.
    """
    cable: int = 1
    time: float = 0.0


@dataclass
class SensorFault:
    """The force sensor of loop cable ``cable`` fails at ``time``: ``stuck`` (holds its last reading),
    ``zero`` (reads 0 N) or ``noisy`` (reads + white noise of ``noise_rms_N``, held ``noise_period``).

    Attributes:
        cable: The loop cable whose sensor fails, 1-based.
        time: s, when it fails.
        mode: ``stuck`` (holds its last reading), ``zero`` (reads 0 N) or ``noisy`` (reading plus noise).
        noise_rms_N: N rms of the added noise (``noisy`` only).
        noise_period: s, how long each noise sample is held (``noisy`` only).
    """
    cable: int = 7
    time: float = 0.0
    mode: str = "stuck"
    noise_rms_N: float = 1.0
    noise_period: float = 1e-4


@dataclass
class PiezoFault:
    """The piezo of loop cable ``cable`` fails at ``time``: ``dead`` (stroke frozen) or ``saturated``
    (stuck at the ``upper`` or ``lower`` stroke limit).

    Attributes:
        cable: The loop cable whose piezo fails, 1-based.
        time: s, when it fails.
        mode: ``dead`` (the stroke frozen at its value then) or ``saturated`` (stuck at a stroke limit).
        limit: ``upper`` or ``lower``: the limit a ``saturated`` piezo sticks at.
    """
    cable: int = 7
    time: float = 0.0
    mode: str = "dead"
    limit: str = "upper"


@dataclass
class Faults:
    """The faults of a run, each from its own time on.

    Attributes:
        cable_snaps: Cables that snap (:class:`CableSnap`), at most one per cable.
        sensors: Force sensors that fail (:class:`SensorFault`), loop cables only.
        piezos: Piezo stacks that fail (:class:`PiezoFault`), loop cables only.
    """
    cable_snaps: list[CableSnap] = field(default_factory=list)
    sensors: list[SensorFault] = field(default_factory=list)
    piezos: list[PiezoFault] = field(default_factory=list)

    def any(self) -> bool:
        """Whether any fault is given.

        Returns:
            True if there is at least one fault.
        """
        return bool(self.cable_snaps or self.sensors or self.piezos)

    def describe(self) -> list[str]:
        """One line per fault, e.g. 'cable 7 snaps at 0.3 s'.

        Returns:
            The lines.
        """
        out = [f"cable {f.cable} snaps at {f.time:g} s" for f in self.cable_snaps]
        for f in self.sensors:
            extra = f" ({f.noise_rms_N:g} N rms)" if f.mode == "noisy" else ""
            out.append(f"sensor of cable {f.cable} {f.mode}{extra} from {f.time:g} s")
        for f in self.piezos:
            what = "dead (stroke frozen)" if f.mode == "dead" else f"saturated at its {f.limit} limit"
            out.append(f"piezo of cable {f.cable} {what} from {f.time:g} s")
        return out


def _time(value, what: str) -> float:
    try:
        t = float(value)
    except (TypeError, ValueError):
        raise ControllerSettingError(f"{what}: time {value!r} must be a number of seconds") from None
    if not (math.isfinite(t) and t >= 0):
        raise ControllerSettingError(f"{what}: time {value!r} must be finite and >= 0 s")
    return t


def _cable(value, n: int, what: str) -> int:
    if isinstance(value, bool) or not float(value).is_integer() or not 1 <= int(value) <= n:
        raise ControllerSettingError(f"{what}: cable {value!r} must be an integer 1..{n}")
    return int(value)


def check_faults(faults: Faults, n_cables: int, loop_cables: list[int], time_step: float) -> None:
    """One line naming the first bad fault setting (ControllerSettingError), before anything is built.

    Args:
        faults: the faults.
        n_cables: the structure's cable count.
        loop_cables: the loop cables, 1-based (sensor and piezo faults only on these).
        time_step: the plant's step, s (device faults need a discrete plant).

    Raises:
        ControllerSettingError: the first bad setting.
    """
    seen = set()
    for f in faults.cable_snaps:
        _cable(f.cable, n_cables, "cable snap")
        _time(f.time, f"cable {f.cable} snap")
        if f.cable in seen:
            raise ControllerSettingError(f"cable {f.cable} snaps twice: give one snap per cable")
        seen.add(f.cable)
    for kind, items, modes in (("sensor", faults.sensors, SENSOR_MODES), ("piezo", faults.piezos, PIEZO_MODES)):
        seen = set()
        for f in items:
            what = f"{kind} fault on cable {f.cable}"
            _cable(f.cable, n_cables, f"{kind} fault")
            _time(f.time, what)
            if f.mode not in modes:
                raise ControllerSettingError(f"{what}: mode {f.mode!r}: use one of {', '.join(modes)}")
            if not loop_cables:
                raise ControllerSettingError(f"{what}: the scenario has no loop law, so no {kind}s "
                                             f"(controller ctc+iff, iff, ...)")
            if f.cable not in loop_cables:
                raise ControllerSettingError(f"{what}: cable {f.cable} has no {kind} (the loop cables are "
                                             f"{loop_cables})")
            if f.cable in seen:
                raise ControllerSettingError(f"{kind} of cable {f.cable} fails twice: give one fault per {kind}")
            seen.add(f.cable)
            if kind == "sensor" and f.mode == "noisy":
                for name in ("noise_rms_N", "noise_period"):
                    v = getattr(f, name)
                    if not (math.isfinite(v) and v > 0):
                        raise ControllerSettingError(f"{what}: {name} = {v!r} must be positive and finite")
            if kind == "piezo" and f.mode == "saturated" and f.limit not in PIEZO_LIMITS:
                raise ControllerSettingError(f"{what}: limit {f.limit!r}: use 'upper' or 'lower'")
    if (faults.sensors or faults.piezos) and not time_step > 0:
        raise ControllerSettingError("sensor and piezo faults are switched on the discrete plant's step grid: "
                                     "give plant.time_step > 0")


def _zoh(times, matrices) -> PiecewisePolynomial:
    """Piecewise-constant matrices: matrices[k] on [times[k], times[k + 1]), the last one held after."""
    times = list(times) + [times[-1] + 1.0]
    matrices = list(matrices) + [matrices[-1]]
    return PiecewisePolynomial.ZeroOrderHold(times, [np.asarray(m, float) for m in matrices])


def _switch_times(fault_times) -> list[float]:
    """The segment starts: 0 and every fault time after it."""
    return sorted({0.0} | {float(t) for t in fault_times})


def add_cable_snaps(builder: DiagramBuilder, intact_port, snaps: list[CableSnap], n_cables: int):
    """Drive the cable system's ``intact`` input: 1 for each cable until its snap time, 0 from then on.

    Args:
        builder: the diagram builder.
        intact_port: the cable system's ``intact`` input port.
        snaps: the snaps.
        n_cables: the structure's cable count.

    Returns:
        The TrajectorySource added.
    """
    times = _switch_times(f.time for f in snaps)
    rows = [np.array([[0.0 if any(f.cable == k + 1 and f.time <= t for f in snaps) else 1.0] for k in range(n_cables)])
            for t in times]
    src = builder.AddSystem(TrajectorySource(_zoh(times, rows)))
    src.set_name("fault_cable_snaps")
    builder.Connect(src.get_output_port(), intact_port)
    return src


def _channel_block(builder: DiagramBuilder, port, events: list[tuple[int, float, str, float]], period: float,
                   name: str, noise=None):
    """y = the input, each channel i switched at its time to: 'hold' (its value one step before), 'zero',
    'constant' (value), or 'noise' (input + value x the i-th noise input). ``events``: (channel, time,
    kind, value). ``noise``: the output port of n noise samples (unit variance), or None."""
    n = port.size()
    m = n + (n if noise is not None else 0)
    times = _switch_times(t for _, t, _, _ in events)
    A, B, C, D, y0 = [], [], [], [], []
    for t in times:
        a, c, y = np.zeros(n), np.zeros(n), np.zeros((n, 1))
        d = np.zeros((n, m))
        d[:, :n] = np.eye(n)
        for i, t_i, kind, value in events:
            if t_i > t:
                continue
            if kind == "hold":
                a[i], c[i], d[i, i] = 1.0, 1.0, 0.0
            elif kind == "zero":
                d[i, i] = 0.0
            elif kind == "constant":
                d[i, i], y[i, 0] = 0.0, value
            elif kind == "noise":
                d[i, n + i] = value
        # the state samples the input while its channel is healthy, and keeps itself once held
        b = np.zeros((n, m))
        b[:, :n] = np.diag(1.0 - a)
        A.append(np.diag(a)), B.append(b), C.append(np.diag(c)), D.append(d), y0.append(y)
    sys_ = builder.AddSystem(TrajectoryAffineSystem(_zoh(times, A), _zoh(times, B), _zoh(times, [np.zeros((n, 1))] * len(times)),
                                                    _zoh(times, C), _zoh(times, D), _zoh(times, y0), period))
    sys_.set_name(name)
    if noise is None:
        builder.Connect(port, sys_.get_input_port())
    else:
        mux = builder.AddSystem(Multiplexer([n, n]))
        mux.set_name(f"{name}_inputs")
        builder.Connect(port, mux.get_input_port(0))
        builder.Connect(noise, mux.get_input_port(1))
        builder.Connect(mux.get_output_port(), sys_.get_input_port())
    return sys_.get_output_port()


def add_sensor_faults(builder: DiagramBuilder, sensed_port, loop_cables: list[int], faults: list[SensorFault],
                      period: float):
    """The sensed tensions of ``loop_cables`` with the sensor faults applied (the port itself if none).

    Args:
        builder: the diagram builder.
        sensed_port: the sensed tensions of the loop cables, N.
        loop_cables: the loop cables, 1-based, in the port's order.
        faults: the sensor faults.
        period: s, the plant's step (the fault block's sampling period).

    Returns:
        The output port of the faulty readings, N.
    """
    if not faults:
        return sensed_port
    idx = {c: i for i, c in enumerate(loop_cables)}
    kinds = {"stuck": "hold", "zero": "zero", "noisy": "noise"}
    events = [(idx[f.cable], float(f.time), kinds[f.mode], float(f.noise_rms_N)) for f in faults]
    noise = None
    noisy = [f for f in faults if f.mode == "noisy"]
    if noisy:
        # one source for all channels, held at the shortest period asked for (the others are resampled)
        src = builder.AddSystem(RandomSource(RandomDistribution.kGaussian, len(loop_cables),
                                             min(f.noise_period for f in noisy)))
        src.set_name("fault_sensor_noise")
        noise = src.get_output_port()
    return _channel_block(builder, sensed_port, events, period, "fault_sensors", noise)


def stroke_limit(config: PiezoConfig, limit: str) -> float:
    """The stroke a saturated piezo is stuck at: the scenario's limit, or the APA120ML's +-60 um about
    mid-stroke when the scenario has none.

    Args:
        config: the piezo settings.
        limit: ``upper`` or ``lower``.

    Returns:
        The stroke, m.
    """
    half = config.half_range if config.half_range > 0 else HALF_RANGE
    return config.mid_stroke + (half if limit == "upper" else -half)


def add_piezo_faults(builder: DiagramBuilder, command_port, loop_cables: list[int], faults: list[PiezoFault],
                     config: PiezoConfig, period: float):
    """The piezo commands of ``loop_cables`` with the piezo faults applied (the port itself if none).

    Args:
        builder: the diagram builder.
        command_port: the commanded strokes of the loop cables, m.
        loop_cables: the loop cables, 1-based, in the port's order.
        faults: the piezo faults.
        config: the piezo settings (the limits a saturated piezo sticks at).
        period: s, the plant's step.

    Returns:
        The output port of the faulty commands, m.
    """
    if not faults:
        return command_port
    idx = {c: i for i, c in enumerate(loop_cables)}
    events = [(idx[f.cable], float(f.time), "hold" if f.mode == "dead" else "constant",
               stroke_limit(config, f.limit) if f.mode == "saturated" else 0.0) for f in faults]
    return _channel_block(builder, command_port, events, period, "fault_piezos")
