"""Stroke-limited IFF: integral force feedback that knows its piezo saturates, written once.

Plain IFF integrates the sensed tension into the commanded stroke, u = (g / k) integral(y). A piezo
stack clips the stroke at mid +- half range; the integrator keeps integrating past the limit (wind-up),
so the stroke leaves the limit late and in the wrong phase, and over a run the stroke drifts to a limit
and stays there. Two changes, each with its own corner, make the law aware of the clip:

* **leak** (corner w_l, rad/s): the integrator becomes a first-order lag, u = (g / k) y / (s + w_l). The
  stroke returns to mid-stroke instead of remembering the whole tension history, and the slow tension
  changes of the motion (which the force sensor's high-pass lets through, and which the loop turns into
  stroke against the phase that dissipates) are cut by w_l / w below the corner;
* **back-calculation** (tracking corner w_t, rad/s): the difference between the applied (saturated)
  stroke s and the commanded one is fed back into the integrator,

      x' = (g / k) y - w_l x + w_t (s - x),   u = x,

  so while the stack is saturated the command is pulled to the limit at the rate w_t instead of winding
  up; unsaturated s = x and the term vanishes.

Unsaturated and without leak (w_l = 0) the law is plain IFF, ``tensdrake.control.iff.iff_controller``
(tests/test_antiwindup.py holds the two equal, and checks the energy a saturated 1-DOF stack takes out
against a hand calculation). Signals and signs are IFF's: inputs ``y_<cable>`` (N), outputs
``u_<cable>`` (m), positive feedback u = C y; the applied strokes come in as ``s_<cable>`` (m).

**Why no law behind the sensor's second-order high-pass dissipates at every frequency.** A stroke
u = H(jw) y takes the mean power -|y|^2 w Im H(jw) / 2 from the structure: dissipative where the phase
of H lies in (-180, 0) deg. IFF (-90 deg) behind s^2 / (s^2 + 2 w_c s + w_c^2) (+180 deg at DC, 0 at
high frequency) has the phase 90 - 2 atan(w / w_c): dissipative above the corner only. Below it (the
motion's band) the loop puts energy in; a leak turns that band's phase towards 180 deg (no mean power)
and cuts its gain, but cannot remove it: reaching (-180, 0) deg at DC would take integral action on the
static tension again.
"""

from __future__ import annotations

import control
import numpy as np

from .. import checks
from ..errors import ControllerSettingError
from . import tuning as _tuning
from .iff import _gains


def _corner(value_hz, what: str) -> float:
    return 2.0 * np.pi * checks.positive(value_hz, f"stroke-limited IFF: {what} (Hz)", ControllerSettingError,
                                         zero_ok=True)


def _normalisers(normalisers) -> np.ndarray:
    return checks.per_loop(normalisers, None, "stroke-limited IFF: normalisers (N)", ControllerSettingError,
                           zero_ok=False)


def _names(cables, n: int) -> list[str]:
    names = list(cables) if cables is not None else [str(i + 1) for i in range(n)]
    if len(names) != n:
        raise ControllerSettingError(f"stroke-limited IFF: {len(names)} cable names for {n} loops")
    return names


def leaky_iff_controller(gains, normalisers, leak_hz: float = 0.0, cables: list[str] | None = None
                         ) -> control.StateSpace:
    """The law's linear part without saturation: u_i = (g_i / k_i) y_i / (s + w_l) (one state per loop,
    its value the stroke); ``leak_hz`` 0 is plain IFF. Inputs ``y_<cable>``, outputs ``u_<cable>``.

    Args:
        gains: g, m/s, each >= 0: one value or one per loop.
        normalisers: k_i, N, each > 0, one per loop.
        leak_hz: the leak corner w_l / (2 pi), Hz (0: a plain integrator).
        cables: the loop cables' names (None: ``1``, ``2``, ...).

    Returns:
        The law, a ``control.StateSpace`` named ``leaky_IFF``.

    Raises:
        ControllerSettingError: a value out of range, or the wrong number of them.
    """
    k = _normalisers(normalisers)
    g = _gains(gains, k.size)
    wl = _corner(leak_hz, "the leak corner")
    names = _names(cables, k.size)
    n = k.size
    return control.ss(-wl * np.eye(n), np.diag(g / k), np.eye(n), np.zeros((n, n)),
                      inputs=[f"y_{c}" for c in names], outputs=[f"u_{c}" for c in names],
                      states=[f"iff_{c}" for c in names], name="leaky_IFF")


def stroke_limited_controller(gains, normalisers, leak_hz: float = 0.0, tracking_hz: float = 0.0,
                              cables: list[str] | None = None) -> control.StateSpace:
    """The law with back-calculation (module docstring) as a linear system of two inputs per loop:
    ``y_<cable>`` (sensed tension, N) and ``s_<cable>`` (applied, saturated stroke, m); output
    ``u_<cable>`` (commanded stroke, m). x' = (g / k) y - (w_l + w_t) x + w_t s, u = x. Closed around a
    saturation s = sat(u) it is the stroke-limited IFF; with s = u it is :func:`leaky_iff_controller`.

    Args:
        gains: g, m/s, each >= 0: one value or one per loop.
        normalisers: k_i, N, each > 0, one per loop.
        leak_hz: the leak corner w_l / (2 pi), Hz (0: none).
        tracking_hz: the back-calculation corner w_t / (2 pi), Hz (0: none).
        cables: the loop cables' names (None: ``1``, ``2``, ...).

    Returns:
        The law, a ``control.StateSpace`` named ``stroke_limited_IFF``.

    Raises:
        ControllerSettingError: a value out of range, or the wrong number of them.
    """
    k = _normalisers(normalisers)
    g = _gains(gains, k.size)
    wl, wt = _corner(leak_hz, "the leak corner"), _corner(tracking_hz, "the tracking corner")
    names = _names(cables, k.size)
    n = k.size
    return control.ss(-(wl + wt) * np.eye(n), np.hstack([np.diag(g / k), wt * np.eye(n)]), np.eye(n),
                      np.zeros((n, 2 * n)), inputs=[f"y_{c}" for c in names] + [f"s_{c}" for c in names],
                      outputs=[f"u_{c}" for c in names], states=[f"iff_{c}" for c in names],
                      name="stroke_limited_IFF")


def mean_power(H, omega: float, amplitude: float = 1.0) -> float:
    """The mean power (W) a stroke u = H(j w) y takes from the structure when the tension oscillates as
    y = amplitude sin(w t): -amplitude^2 w Im H / 2 (module docstring; > 0 dissipates).

    Args:
        H: the law's frequency response at omega, m/N (complex).
        omega: rad/s.
        amplitude: the tension's amplitude, N.

    Returns:
        The mean power, W.
    """
    return float(-0.5 * amplitude ** 2 * omega * np.imag(H))


def from_config(config, cables) -> control.StateSpace:
    """The station's stroke-limited IFF from its scenario settings (``registry.SiffLoop``) on the loop
    ``cables`` (``registry.LoopCables``): with back-calculation (inputs ``y_*`` and the applied strokes
    ``s_*``) when ``tracking_hz`` > 0, else the leaky law alone (inputs ``y_*``).

    Args:
        config: the scenario's settings (:class:`tensdrake.control.registry.SiffLoop`).
        cables: the loop cables (:class:`tensdrake.control.registry.LoopCables`).

    Returns:
        The law.
    """
    k = cables.specific_stiffness if config.normaliser == "k_s" else np.ones(len(cables.names))
    if config.tracking_hz > 0:
        return stroke_limited_controller(config.gains, k, config.leak_hz, config.tracking_hz, list(cables.names))
    return leaky_iff_controller(config.gains, k, config.leak_hz, list(cables.names))


def reads_applied_strokes(law: control.StateSpace) -> bool:
    """Whether a loop law takes the applied strokes ``s_<cable>`` besides the tensions (back-calculation).

    Args:
        law: the law's state space.

    Returns:
        True if it reads them.
    """
    return any(str(n).startswith("s_") for n in law.input_labels)


class StrokeLimitedIFF(_tuning.Law):
    """The tuner's family of the stroke-limited IFF: one gain g (m/s) for every loop, the law unsaturated
    (the leaky integrator C0 = g / (k_s (s + w_l)), ``leak_hz`` of the class; 0: the single-gain IFF)."""
    name, units, n_params = "siff", "m/s", 1
    leak_hz = 0.0

    def _law(self, p):
        return leaky_iff_controller(float(p[0]), [self.problem.normaliser] * len(self.cables), self.leak_hz,
                                    self.cables)
