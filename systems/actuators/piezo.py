"""The piezo stack actuators of the active cables, after the APA120ML (thesis Tables 7-10).

commanded stroke (m) -> saturation at mid +- half range (Drake ``Saturation``; the APA120ML's nominal
120 um stroke taken as +-60 um about mid-stroke; half range 0 = no limit) -> optional first-order lag
1 / (s / w + 1) (bandwidth in Hz; 0 = ideal) -> applied stroke (m), and its rate through the thesis's
derivative filter c s / (s + c) (``tensdrake.control.filters.stroke_rate``), which the cable damping
needs. Saturated samples are counted from the logged commanded strokes (samples at or beyond a limit).
"""


import math
from dataclasses import dataclass

import control
import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Saturation

from tensdrake.control.filters import STROKE_RATE_C, stroke_rate
from tensdrake.errors import ControllerSettingError

from ..linear import linear_block

HALF_RANGE = 60e-6


@dataclass
class PiezoConfig:
    """The piezo stacks of the loop cables (after the APA120ML: +-60 um about mid-stroke).

    Attributes:
        half_range: m, the stroke limit's distance from ``mid_stroke`` (0 = no saturation).
        mid_stroke: m, the middle of the stroke range.
        bandwidth_hz: Hz, the corner of a first-order lag between commanded and applied stroke (0 = an
            ideal actuator).
        stroke_rate_c: rad/s, the constant c of the derivative filter c s / (s + c) that gives the stroke
            rate the cable damping acts on (the thesis: 1e4 rad/s).
    """
    half_range: float = HALF_RANGE     # m about mid-stroke; 0 = no saturation
    mid_stroke: float = 0.0            # m
    bandwidth_hz: float = 0.0          # 0 = ideal actuator
    stroke_rate_c: float = STROKE_RATE_C

    def check(self) -> None:
        """Check every setting's range.

        Raises:
            ControllerSettingError: the first setting out of range, in one line.
        """
        for name in ("half_range", "bandwidth_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ControllerSettingError(f"piezo {name} = {v!r}: must be finite and >= 0 (0 = off)")
        if not math.isfinite(self.mid_stroke):
            raise ControllerSettingError(f"piezo mid_stroke = {self.mid_stroke!r}: must be finite")
        if not (math.isfinite(self.stroke_rate_c) and self.stroke_rate_c > 0):
            raise ControllerSettingError(f"piezo stroke_rate_c = {self.stroke_rate_c!r}: must be positive")

    def limits(self) -> tuple[float, float]:
        """The stroke limits.

        Returns:
            ``(lower, upper)``, m.
        """
        return self.mid_stroke - self.half_range, self.mid_stroke + self.half_range


def saturated_samples(commanded: np.ndarray, config: PiezoConfig) -> np.ndarray:
    """Per actuator, the number of samples (rows of ``commanded``) at or beyond a stroke limit.

    Args:
        commanded: the commanded strokes, (samples, actuators), m.
        config: the piezo settings (no limit: every count 0).

    Returns:
        The counts, one per actuator.
    """
    if config.half_range <= 0 or not len(commanded):
        return np.zeros(np.shape(commanded)[1] if np.ndim(commanded) == 2 else 0, dtype=int)
    lo, hi = config.limits()
    return np.sum((commanded <= lo) | (commanded >= hi), axis=0).astype(int)


def add_piezos(builder: DiagramBuilder, command_port, config: PiezoConfig, time_period: float = 0.0,
               name: str = "piezo"):
    """The piezo stacks on the ``command_port`` signals: saturation, optional lag, stroke-rate filter.

    Args:
        builder: the diagram builder.
        command_port: the commanded strokes, m.
        config: the piezo settings.
        time_period: s, the plant's step the filters are sampled at (0: continuous).
        name: the prefix of the systems added.

    Returns:
        ``(strokes, rates)``: the output ports of the applied strokes (m) and their rates (m/s).

    Raises:
        ControllerSettingError: a setting out of range.
    """
    config.check()
    n = command_port.size()
    port = command_port
    if config.half_range > 0:
        lo, hi = config.limits()
        sat = builder.AddSystem(Saturation(np.full(n, lo), np.full(n, hi)))
        sat.set_name(f"{name}_saturation")
        builder.Connect(port, sat.get_input_port())
        port = sat.get_output_port()
    if config.bandwidth_hz > 0:
        w = 2 * math.pi * config.bandwidth_hz
        lag = control.ss(-w * np.eye(n), w * np.eye(n), np.eye(n), np.zeros((n, n)), name=f"{name}_lag")
        blk = linear_block(lag, "command", "stroke", name=f"{name}_lag", time_period=time_period)
        builder.AddSystem(blk.system)
        builder.Connect(port, blk.input_port)
        port = blk.output_port
    rate = linear_block(stroke_rate(n, config.stroke_rate_c), "stroke", "rate", name=f"{name}_rate",
                        time_period=time_period)
    builder.AddSystem(rate.system)
    builder.Connect(port, rate.input_port)
    return port, rate.output_port
