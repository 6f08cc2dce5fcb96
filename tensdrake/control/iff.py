"""Decentralised integral force feedback (IFF), thesis section 3.5.3 and ch. 8.2, written once.

Each active cable i feeds its own measured tension y_i (N) to its own piezo stroke u_i (m):

    u_i = C_i(s) y_i,   C_i(s) = g_i / (s k_i)                       (Table 17: C0 = g / (s k_s^c) I)

g_i in m/s and k_i the normaliser in N (the thesis: the cable's specific stiffness k_s = EA), so that
g / k_s is a strain rate per newton. Single gain: one g for every loop; multi-gain: one per loop.

**Sign (erratum).** In this package a positive stroke lengthens the transducer and *lowers* the
tension (tensdrake.cable_law), as in the thesis's eq. 3.28, y = K_a (b^T x - delta). With that output,
the thesis's law delta = -(g/s) y (eq. 3.30) feeds the tension back with the destabilising sign. The
dissipative law is u = +g/(s k) y: the stroke lengthens the cable while its tension rises, so the
power F d(delta)/dt that the actuator takes from the structure is positive on average (eq. 8.6 with
our sign). ``convention="thesis"`` reproduces eq. 3.30 as printed, for comparison.

Preumont's single-mode result (poles Omega with the active cable, zeros omega with it removed): the
loop 1 + (g/s)(s^2 + omega^2)/(s^2 + Omega^2) = 0 reaches its maximum damping

    xi_max = (Omega - omega) / (2 omega)   at   g = Omega sqrt(Omega / omega)

(exact for this cubic; ``tests/test_control_iff.py`` finds both numerically).
"""

from __future__ import annotations

import control
import numpy as np

from .. import checks
from ..errors import ControllerSettingError

CONVENTIONS = ("dissipative", "thesis")


def _gains(gains, n: int | None) -> np.ndarray:
    # >= 0: the sign of the law is fixed by its convention, not by the gain
    return checks.per_loop(gains, n, "IFF: gains (m/s)", ControllerSettingError)


def iff_controller(gains, normalisers, cables: list[str] | None = None,
                   convention: str = "dissipative") -> control.StateSpace:
    """The decentralised IFF controller as a named state space: inputs ``y_<cable>`` (N), outputs
    ``u_<cable>`` (m), one integrator state per loop (its value is the stroke). ``gains`` (m/s): one
    value or one per loop; ``normalisers`` (N): k_i per loop (the cables' specific stiffness k_s for the
    thesis's normalisation). Connect with positive feedback, u = C y.

    Args:
        gains: g, m/s, each >= 0: one value or one per loop.
        normalisers: k_i, N, each > 0, one per loop.
        cables: the loop cables' names (None: ``1``, ``2``, ...).
        convention: ``dissipative`` (u = +g/(s k) y, damps) or ``thesis`` (eq. 3.30 as printed, the
            opposite sign).

    Returns:
        The controller, a ``control.StateSpace`` named ``IFF``.

    Raises:
        ControllerSettingError: a gain or normaliser out of range, the wrong number of them or of cable
            names, or an unknown convention.
    """
    k = checks.per_loop(normalisers, None, "IFF: normalisers (stiffness, N)", ControllerSettingError, zero_ok=False)
    g = _gains(gains, k.size)
    if convention not in CONVENTIONS:
        raise ControllerSettingError(f"IFF: convention must be one of {CONVENTIONS} (got {convention!r})")
    sign = 1.0 if convention == "dissipative" else -1.0
    n = k.size
    names = cables or [str(i + 1) for i in range(n)]
    if len(names) != n:
        raise ControllerSettingError(f"IFF: {len(names)} cable names for {n} loops")
    # x_i = integral of (g_i / k_i) y_i, u_i = x_i: the integrator state is the stroke itself
    return control.ss(np.zeros((n, n)), np.diag(sign * g / k), np.eye(n), np.zeros((n, n)),
                      inputs=[f"y_{c}" for c in names], outputs=[f"u_{c}" for c in names],
                      states=[f"iff_{c}" for c in names], name="IFF")


def from_config(config, cables) -> control.StateSpace:
    """The station's IFF from its scenario settings (``registry.IffLoop``) on the loop ``cables``
    (``registry.LoopCables``): normalised by each cable's k_s, or by 1 N (normaliser none).

    Args:
        config: the scenario's IFF settings (:class:`tensdrake.control.registry.IffLoop`).
        cables: the loop cables (:class:`tensdrake.control.registry.LoopCables`).

    Returns:
        The controller (see :func:`iff_controller`).
    """
    k = cables.specific_stiffness if config.normaliser == "k_s" else np.ones(len(cables.names))
    return iff_controller(config.gains, k, list(cables.names), config.convention)


def power(tension, stroke_rate):
    """Power taken from the structure by the actuator, F_i d(delta_i)/dt (W), per loop (eq. 8.6 with
    this package's sign: positive when the stroke lengthens a cable under tension, i.e. dissipates).

    Args:
        tension: F_i, N.
        stroke_rate: d(delta_i)/dt, m/s (same shape as ``tension``).

    Returns:
        The power, W, elementwise.
    """
    return np.asarray(tension, float) * np.asarray(stroke_rate, float)


def preumont_max_damping(Omega, omega):
    """xi_max = (Omega - omega) / (2 omega): the largest damping IFF gives one mode (Omega: its frequency
    with the active cable, omega: with the active cable removed, omega < Omega).

    Args:
        Omega: the mode's frequency with the active cable, rad/s (or any unit shared with ``omega``).
        omega: its frequency with the active cable removed, same unit.

    Returns:
        xi_max (dimensionless), elementwise.

    Raises:
        ControllerSettingError: not 0 < omega <= Omega.
    """
    Omega, omega = np.asarray(Omega, float), np.asarray(omega, float)
    if np.any(omega <= 0) or np.any(Omega < omega):
        raise ControllerSettingError(f"Preumont's formula needs 0 < omega <= Omega (got Omega={Omega}, omega={omega})")
    return (Omega - omega) / (2.0 * omega)


def preumont_optimal_gain(Omega, omega):
    """g* = Omega sqrt(Omega / omega) (rad/s): the loop gain of 1 + (g/s)(s^2+omega^2)/(s^2+Omega^2) = 0
    that reaches xi_max. For a cable loop u = g/(s k) y with static loop gain k_c / k (k_c the cable's
    axial stiffness in N/m, k the normaliser), the controller gain is g* k / k_c.

    Args:
        Omega: the mode's frequency with the active cable, rad/s.
        omega: its frequency with the active cable removed, rad/s.

    Returns:
        g*, rad/s, elementwise.

    Raises:
        ControllerSettingError: not 0 < omega <= Omega.
    """
    preumont_max_damping(Omega, omega)
    Omega, omega = np.asarray(Omega, float), np.asarray(omega, float)
    return Omega * np.sqrt(Omega / omega)


def single_mode_force_plant(Omega: float, omega: float, k_a: float = 1.0) -> control.StateSpace:
    """The truth model of Preumont's result: a mass on a spring (omega) and an active cable of stiffness
    k_a (together Omega), stroke u in series: y/u = -k_a (s^2 + omega^2)/(s^2 + Omega^2) (a stroke
    lowers the tension). Input ``u_1`` (m), output ``y_1`` (N).

    Args:
        Omega: the frequency with the active cable, rad/s.
        omega: the frequency with the active cable removed, rad/s.
        k_a: the active cable's stiffness, N/m (the mass is 1 kg).

    Returns:
        The plant, a ``control.StateSpace`` named ``single_mode``.

    Raises:
        ControllerSettingError: not 0 < omega <= Omega.
    """
    preumont_max_damping(Omega, omega)
    # unit mass: x'' + Omega^2 x = (Omega^2 - omega^2) u, y = k_a (x - u)
    A = np.array([[0.0, 1.0], [-Omega ** 2, 0.0]])
    B = np.array([[0.0], [Omega ** 2 - omega ** 2]])
    return control.ss(A, B, [[k_a, 0.0]], [[-k_a]], inputs=["u_1"], outputs=["y_1"], name="single_mode")
