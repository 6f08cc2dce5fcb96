"""The linear filters around the controllers, each written once (transfer functions as named
python-control state spaces; ``systems`` realises them as Drake ``LinearSystem`` blocks).

* Force high-pass: a piezoelectric force sensor (ICP 208C02, thesis ch. 5.1) does not pass DC; the
  thesis's nonlinear runs filter the measured tension by a second-order high-pass with a 5 Hz corner
  (ch. 8.3), s^2 / (s^2 + 2 zeta w_c s + w_c^2), zeta = 1 there.
* Stroke-rate derivative: c s / (s + c) (the thesis's "linderiv", c = 1e4 rad/s), since cable damping
  acts on dL/dt - d delta/dt and a stroke has no rate of its own in a block diagram.
* Base filter: the kinematic base excitation enters through a critically damped second-order filter
  with time constant tau (1 ms), 1 / (tau s + 1)^2, so that the base acceleration exists.
* Weights of the thesis's synthesis: first-order high-passes s / (s + a) on the measured tensions (F0,
  a = 1 rad/s) and on the performance outputs (F1, a = 1e-3 rad/s) (``tensdrake.control.tuning``).
"""

from __future__ import annotations

import control
import numpy as np

from .. import checks
from ..errors import ControllerSettingError

FORCE_HIGHPASS_HZ = 5.0
FORCE_HIGHPASS_ZETA = 1.0
STROKE_RATE_C = 1e4       # rad/s
BASE_FILTER_TAU = 1e-3    # s


def _positive(value, what: str) -> float:
    return checks.positive(value, what, ControllerSettingError)


def _channels(n: int, names: list[str] | None, prefix: str) -> list[str]:
    if names is None:
        return [f"{prefix}{i + 1}" for i in range(n)]
    if len(names) != n:
        raise ControllerSettingError(f"{len(names)} channel names for {n} channels")
    return list(names)


def _diagonal(A1, B1, C1, D1, n: int) -> tuple[np.ndarray, ...]:
    """n independent copies of a SISO realisation, as one MIMO (A, B, C, D)."""
    eye = np.eye(n)
    return tuple(np.kron(eye, np.atleast_2d(M)) for M in (A1, B1, C1, D1))


def highpass(n: int = 1, corner_hz: float = FORCE_HIGHPASS_HZ, zeta: float = FORCE_HIGHPASS_ZETA,
             inputs: list[str] | None = None, outputs: list[str] | None = None,
             name: str = "force_highpass") -> control.StateSpace:
    """n decoupled second-order high-passes s^2 / (s^2 + 2 zeta w s + w^2), w = 2 pi corner_hz.

    Args:
        n: the number of channels.
        corner_hz: the corner frequency, Hz (> 0).
        zeta: the damping ratio (> 0).
        inputs: the channels' input names (None: ``in1``, ...).
        outputs: their output names (None: ``out1``, ...).
        name: the system's name.

    Returns:
        The filter, a ``control.StateSpace`` (two states per channel), output in the input's unit.

    Raises:
        ControllerSettingError: a setting not positive, or the wrong number of names.
    """
    w = 2.0 * np.pi * _positive(corner_hz, "high-pass corner frequency (Hz)")
    z = _positive(zeta, "high-pass damping ratio zeta")
    # controllable canonical form of s^2/(s^2 + a1 s + a0) = 1 - (a1 s + a0)/(s^2 + a1 s + a0)
    a1, a0 = 2.0 * z * w, w * w
    A, B, C, D = _diagonal([[0.0, 1.0], [-a0, -a1]], [[0.0], [1.0]], [[-a0, -a1]], [[1.0]], n)
    ins, outs = _channels(n, inputs, "in"), _channels(n, outputs, "out")
    return control.ss(A, B, C, D, inputs=ins, outputs=outs,
                      states=[f"{name}_{c}_{k}" for c in ins for k in (0, 1)], name=name)


def weight_highpass(n: int = 1, corner_rad_s: float = 1.0, inputs: list[str] | None = None,
                    outputs: list[str] | None = None, name: str = "weight") -> control.StateSpace:
    """n decoupled first-order high-passes s / (s + a) (= 1 - a / (s + a)): the weights F0 and F1 of the
    thesis's synthesis structure.

    Args:
        n: Number of channels.
        corner_rad_s: The corner a (rad/s).
        inputs: Input names (default ``in_1`` ...).
        outputs: Output names (default ``out_1`` ...).
        name: The system's name, and its states' prefix.

    Returns:
        The filter as a python-control StateSpace (n states).

    Raises:
        ControllerSettingError: A corner that is not a positive finite number.
    """
    a = _positive(corner_rad_s, "weight corner frequency (rad/s)")
    A, B, C, D = _diagonal([[-a]], [[1.0]], [[-a]], [[1.0]], n)
    ins, outs = _channels(n, inputs, "in"), _channels(n, outputs, "out")
    return control.ss(A, B, C, D, inputs=ins, outputs=outs, states=[f"{name}_{c}" for c in ins], name=name)


def stroke_rate(n: int = 1, c: float = STROKE_RATE_C, inputs: list[str] | None = None,
                outputs: list[str] | None = None, name: str = "stroke_rate") -> control.StateSpace:
    """n filtered derivatives c s / (s + c): x' = c (u - x), y = c (u - x).

    Args:
        n: the number of channels.
        c: the filter constant, rad/s (> 0).
        inputs: the channels' input names (None: ``in1``, ...).
        outputs: their output names (None: ``out1``, ...).
        name: the system's name.

    Returns:
        The filter, a ``control.StateSpace`` (one state per channel), output the input's unit per second.

    Raises:
        ControllerSettingError: c not positive, or the wrong number of names.
    """
    c = _positive(c, "derivative filter constant c (rad/s)")
    A, B, C, D = _diagonal([[-c]], [[c]], [[-c]], [[c]], n)
    ins = _channels(n, inputs, "in")
    return control.ss(A, B, C, D, inputs=ins, outputs=_channels(n, outputs, "out"),
                      states=[f"{name}_{s}" for s in ins], name=name)


def base_filter(n: int = 6, tau: float = BASE_FILTER_TAU, inputs: list[str] | None = None,
                outputs: list[str] | None = None, name: str = "base_filter") -> control.StateSpace:
    """n critically damped second-order low-passes 1 / (tau s + 1)^2; states per channel are the
    filtered displacement and its rate (outputs: the displacement).

    Args:
        n: the number of channels.
        tau: the time constant, s (> 0).
        inputs: the channels' input names (None: ``in1``, ...).
        outputs: their output names (None: ``out1``, ...).
        name: the system's name.

    Returns:
        The filter, a ``control.StateSpace`` (two states per channel).

    Raises:
        ControllerSettingError: tau not positive, or the wrong number of names.
    """
    tau = _positive(tau, "base filter time constant tau (s)")
    A, B, C, D = _diagonal([[0.0, 1.0], [-1.0 / tau ** 2, -2.0 / tau]], [[0.0], [1.0 / tau ** 2]],
                           [[1.0, 0.0]], [[0.0]], n)
    ins = _channels(n, inputs, "in")
    return control.ss(A, B, C, D, inputs=ins, outputs=_channels(n, outputs, "out"),
                      states=[f"{name}_{s}_{k}" for s in ins for k in ("p", "v")], name=name)
