"""The piezoelectric force sensor of the active cables, after the ICP 208C02 (thesis Tables 2-5, ch. 8.3).

true tension (N) -> second-order high-pass (no DC: 5 Hz, zeta = 1 in ch. 8.3; both settable, corner 0 =
off) -> + white noise (optional, N rms; the sensor's broadband resolution is 0.004 N rms) -> clip at
the measurement range (+-444.8 N: 889.6 N peak to peak; 0 = no clip) -> ``tensions`` (N). ``voltage``
(V) is the same signal times the sensitivity (11.241 mV/N). High-pass and clip are Drake primitives
(LinearSystem, Saturation), the noise a RandomSource held over its sample period.
"""


import math
from dataclasses import dataclass

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, Gain, MatrixGain, RandomSource, Saturation

from tensdrake.control.filters import highpass
from tensdrake.errors import ControllerSettingError

from ..linear import linear_block

SENSITIVITY_V_PER_N = 11.241e-3
RANGE_N = 444.8
SENSOR_STARTS = ("zero", "settled")


@dataclass
class ForceSensorConfig:
    """The force sensors of the loop cables (thesis ch. 8.3: a 5 Hz high-pass, zeta = 1).

    Attributes:
        highpass_hz: Hz, the high-pass's corner (0 = no high-pass: an ideal DC-coupled sensor).
        highpass_zeta: The high-pass's damping ratio (> 0).
        range_N: N, the symmetric measurement range the reading is clipped to (0 = no clip).
        noise_rms_N: N rms of white noise added to the reading (0 = no noise).
        noise_period: s, how long each noise sample is held.
        sensitivity_V_per_N: V/N, the voltage output's scale (the ICP 208C02: 11.241 mV/N).
        seed: Not read: the sensor noise draws from Drake's random sources, seeded by the scenario's
            ``seed``.
        start: The high-pass at t = 0: ``zero`` (empty: the static tension enters as a step, which an IFF
            integrates into a stroke) or ``settled`` (at steady state for the initial tensions).
    """
    highpass_hz: float = 5.0          # 0: no high-pass (an ideal DC-coupled sensor)
    highpass_zeta: float = 1.0
    range_N: float = RANGE_N          # symmetric clip; 0: no clip
    noise_rms_N: float = 0.0          # 0: no noise
    noise_period: float = 1e-4        # s: the noise is held over this period
    sensitivity_V_per_N: float = SENSITIVITY_V_PER_N
    seed: int = 1
    # the high-pass at t = 0: "zero" (empty: the static tension enters as a step, which the IFF integrates
    # into a stroke) or "settled" (at steady state for the initial tensions: a sensor powered long before)
    start: str = "zero"

    def check(self) -> None:
        """Check every setting's range.

        Raises:
            ControllerSettingError: the first setting out of range, in one line.
        """
        if self.start not in SENSOR_STARTS:
            raise ControllerSettingError(f"force sensor start {self.start!r}: use one of {SENSOR_STARTS}")
        for name in ("highpass_hz", "range_N", "noise_rms_N"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ControllerSettingError(f"force sensor {name} = {v!r}: must be finite and >= 0 (0 = off)")
        for name in ("highpass_zeta", "noise_period", "sensitivity_V_per_N"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ControllerSettingError(f"force sensor {name} = {v!r}: must be finite and positive")


def add_force_sensor(builder: DiagramBuilder, tensions_port, pick, config: ForceSensorConfig,
                     time_period: float = 0.0, name: str = "force_sensor"):
    """Sensors on the cables ``pick`` (0-based indices into the tension vector).

    Args:
        builder: the diagram builder.
        tensions_port: the true tensions of every cable, N.
        pick: 0-based indices of the sensed cables.
        config: the sensor's settings.
        time_period: s, the plant's step the filters are sampled at (0: continuous).
        name: the prefix of the systems added.

    Returns:
        ``(tensions, voltage)``: the output ports of the sensed tensions (N) and the voltage (V).

    Raises:
        ControllerSettingError: a setting out of range.
    """
    config.check()
    pick = np.asarray(pick, dtype=int)
    n_all, n = tensions_port.size(), len(pick)
    S = np.zeros((n, n_all))
    S[np.arange(n), pick] = 1.0
    sel = builder.AddSystem(MatrixGain(S))
    sel.set_name(f"{name}_pick")
    builder.Connect(tensions_port, sel.get_input_port())
    port = sel.get_output_port()
    if config.highpass_hz > 0:
        hp = linear_block(highpass(n, config.highpass_hz, config.highpass_zeta), "force", "filtered",
                          name=f"{name}_highpass", time_period=time_period)
        builder.AddSystem(hp.system)
        builder.Connect(port, hp.input_port)
        port = hp.output_port
    if config.noise_rms_N > 0:
        noise = builder.AddSystem(RandomSource(RandomDistribution.kGaussian, n, config.noise_period))
        noise.set_name(f"{name}_noise")
        scale = builder.AddSystem(Gain(config.noise_rms_N, n))
        add = builder.AddSystem(Adder(2, n))
        builder.Connect(noise.get_output_port(), scale.get_input_port())
        builder.Connect(port, add.get_input_port(0))
        builder.Connect(scale.get_output_port(), add.get_input_port(1))
        port = add.get_output_port()
    if config.range_N > 0:
        clip = builder.AddSystem(Saturation(np.full(n, -config.range_N), np.full(n, config.range_N)))
        clip.set_name(f"{name}_range")
        builder.Connect(port, clip.get_input_port())
        port = clip.get_output_port()
    volts = builder.AddSystem(Gain(config.sensitivity_V_per_N, n))
    volts.set_name(f"{name}_voltage")
    builder.Connect(port, volts.get_input_port())
    return port, volts.get_output_port()


def settle_force_sensor(diagram, root_context, tensions, pick, config: ForceSensorConfig,
                        name: str = "force_sensor") -> None:
    """Put the high-pass of the sensors added by :func:`add_force_sensor` (a subsystem of ``diagram``) at
    its steady state for constant ``tensions`` (all cables; ``pick`` as given there): its output is then
    zero at t = 0 (H(0) = 0) instead of the whole static tension. Nothing to do without a high-pass.

    Args:
        diagram: the diagram holding the sensors.
        root_context: its root context (changed).
        tensions: the constant tensions of every cable, N.
        pick: the sensed cables' 0-based indices, as given to :func:`add_force_sensor`.
        config: the sensor's settings.
        name: the prefix given to :func:`add_force_sensor`.
    """
    if config.highpass_hz <= 0:
        return
    lti = diagram.GetSubsystemByName(f"{name}_highpass").GetSubsystemByName(f"{name}_highpass_lti")
    A, B = lti.A(), lti.B()
    Bu = B @ np.asarray(tensions, float)[np.asarray(pick, dtype=int)]
    ctx = lti.GetMyMutableContextFromRoot(root_context)
    if lti.time_period() > 0:
        ctx.SetDiscreteState(np.linalg.solve(np.eye(A.shape[0]) - A, Bu))    # x = A x + B u
    else:
        ctx.SetContinuousState(np.linalg.solve(A, -Bu))                       # 0 = A x + B u
