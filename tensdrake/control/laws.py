"""The control laws compared with IFF (thesis ch. 3.4-3.5, 8.2), each written once as a named state space.

Every law here has the signals and the feedback convention of :func:`tensdrake.control.iff.iff_controller`
(``tensdrake/control/__init__.py``): inputs ``y_<cable>`` (measured tension, N), outputs ``u_<cable>``
(piezo stroke, m, positive lengthens the transducer and lowers the tension), connected with positive
feedback u = C(s) y. ``systems`` realises them as Drake blocks from these state spaces; the signs below
are the ones that damp in that connection (checked on the single-mode truth model in tests/test_laws.py).

* **DVF, direct velocity feedback** (ch. 3.5.1, Preumont's sky-hook in the active member): the stroke
  makes the active cable act as a viscous damper of coefficient g (N s/m) in parallel with itself. The
  cable's elongation e is not measured, but the collocated force sensor and the known stroke give it:
  y = k (e - u), so e = y/k + u. A stroke changes the tension by -k u; asking -k u = g de/dt gives

      C(s) = -(g / k^2) s / (1 + (g / k) s) * 1 / (1 + s / w_b)

  with k the active cable's axial stiffness (N/m) and a first-order roll-off w_b (the estimate of de/dt
  cannot be differentiated beyond a bandwidth; without it the loop is algebraically singular at
  infinite frequency, where the plant's own stroke-to-tension gain is exactly -k). On one mode the
  closed loop is s^2 + (g/k)(Omega^2 - omega^2) s + Omega^2 (w_b -> inf): damping without bound.
* **PPF, positive position feedback** (eq. 3.31): a second-order filter on the same elongation
  estimate, its output an equivalent force f = k u = g k w_f^2 / (s^2 + 2 xi_f w_f s + w_f^2) e fed back
  positively. Solved for u:

      C(s) = (g w_f^2 / k) / (s^2 + 2 xi_f w_f s + (1 - g) w_f^2),

  g dimensionless, 0 <= g < 1 (above 1 the filter itself is unstable). Eq. 3.31 writes the filter as
  -g/(s^2 + 2 xi_f w_f s + w_f^2) in the negative-feedback convention u = -H y of eq. 3.10: the same
  positive feedback. One mode: (s^2 + 2 xi_f w_f s + w_f^2)(s^2 + Omega^2) = g w_f^2 (Omega^2 - omega^2),
  stable for g < Omega^2 / (Omega^2 - omega^2).
* **Centralised static output feedback** (eqs. 3.2-3.7): a full gain matrix on the same signals as the
  decentralised IFF, C(s) = G / (s k) with G (m/s) any 6 x 6 matrix: the static output feedback
  u_dot = G y / k of the plant augmented by the stroke integrators. Decentralised IFF is the diagonal
  case (Table 17). Its LQ synthesis (eqs. 3.5-3.7) is :func:`tensdrake.control.tuning.central_lq`.

:func:`with_highpass` puts the force sensor's high-pass in front of any law and removes the modes it
cancels (an integrator behind a high-pass has a pole at 0 that no signal reaches).
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg

from .. import checks
from ..errors import ControllerSettingError
from .filters import FORCE_HIGHPASS_HZ, FORCE_HIGHPASS_ZETA, highpass

DVF_BANDWIDTH_HZ = 1000.0     # roll-off of the elongation-rate estimate (above the first modes, below 1e4 rad/s)
PPF_DAMPING = 0.5             # xi_f: a broad filter, as Preumont recommends for a filter that must cover a band


def _names(cables, n: int) -> list[str]:
    names = list(cables) if cables is not None else [str(i + 1) for i in range(n)]
    if len(names) != n:
        raise ControllerSettingError(f"{len(names)} cable names for {n} loops")
    return names


def _per_loop(values, n: int | None, what: str, allow_zero: bool = True) -> np.ndarray:
    return checks.per_loop(values, n, what, ControllerSettingError, zero_ok=allow_zero)


def _stack(sisos: list[tuple], names: list[str], prefix: str, name: str) -> control.StateSpace:
    """Block-diagonal MIMO law from one SISO (A, B, C, D) per loop."""
    A = scipy.linalg.block_diag(*[np.atleast_2d(s[0]) for s in sisos])
    B = scipy.linalg.block_diag(*[np.atleast_2d(s[1]) for s in sisos])
    C = scipy.linalg.block_diag(*[np.atleast_2d(s[2]) for s in sisos])
    D = np.diag([float(np.asarray(s[3]).ravel()[0]) for s in sisos])
    counts = [np.atleast_2d(s[0]).shape[0] for s in sisos]
    states = [f"{prefix}_{c}_{k}" for c, m in zip(names, counts) for k in range(m)]
    return control.ss(A, B, C, D, inputs=[f"y_{c}" for c in names], outputs=[f"u_{c}" for c in names],
                      states=states, name=name)


def dvf_controller(gains, stiffness, cables: list[str] | None = None,
                   bandwidth_hz: float = DVF_BANDWIDTH_HZ) -> control.StateSpace:
    """Direct velocity feedback through the force sensor (module docstring): ``gains`` g (N s/m) of the
    virtual damper in each active cable, ``stiffness`` k (N/m) its axial stiffness, ``bandwidth_hz`` the
    roll-off of the elongation-rate estimate. Positive feedback, u = C y.

    Args:
        gains: g, N s/m, each >= 0: one value or one per loop.
        stiffness: k, N/m, each > 0, one per loop (one value is repeated when ``cables`` is given).
        cables: the loop cables' names (None: ``1``, ``2``, ...).
        bandwidth_hz: the roll-off w_b / (2 pi), Hz.

    Returns:
        The controller, a ``control.StateSpace`` named ``DVF`` (two states per loop with a nonzero gain).

    Raises:
        ControllerSettingError: a value out of range or the wrong number of them.
    """
    k = _per_loop(stiffness, None if cables is None else len(cables), "DVF: stiffness (N/m)", allow_zero=False)
    g = _per_loop(gains, k.size, "DVF: gains (N s/m)")
    wb = 2 * np.pi * float(bandwidth_hz)
    if not (np.isfinite(wb) and wb > 0):
        raise ControllerSettingError(f"DVF: bandwidth must be finite and positive (got {bandwidth_hz!r} Hz)")
    names = _names(cables, k.size)
    sisos = []
    for gi, ki in zip(g, k):
        # -(g/k^2) s / ((1 + (g/k) s)(1 + s/wb)) = num / den, den = (g/(k wb)) s^2 + (g/k + 1/wb) s + 1
        num = [-(gi / ki ** 2), 0.0]
        den = [gi / (ki * wb), gi / ki + 1.0 / wb, 1.0]
        if gi == 0.0:
            sisos.append((np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1))))
            continue
        s = control.tf2ss(num, den)
        sisos.append((np.asarray(s.A), np.asarray(s.B), np.asarray(s.C), np.asarray(s.D)))
    return _stack(sisos, names, "dvf", "DVF")


def ppf_controller(gains, stiffness, frequency_hz, cables: list[str] | None = None,
                   damping: float = PPF_DAMPING) -> control.StateSpace:
    """Positive position feedback (eq. 3.31) on the elongation estimate (module docstring): ``gains``
    g (dimensionless, < 1), ``stiffness`` k (N/m) of each active cable, filter ``frequency_hz`` (one or
    per loop; tune it to the mode to damp) and ``damping`` xi_f. Positive feedback, u = C y.

    Args:
        gains: g, dimensionless, 0 <= g < 1: one value or one per loop.
        stiffness: k, N/m, each > 0, one per loop (one value is repeated when ``cables`` is given).
        frequency_hz: the filter's frequency w_f / (2 pi), Hz: one value or one per loop.
        cables: the loop cables' names (None: ``1``, ``2``, ...).
        damping: xi_f, > 0: one value or one per loop.

    Returns:
        The controller, a ``control.StateSpace`` named ``PPF`` (two states per loop).

    Raises:
        ControllerSettingError: a gain >= 1, another value out of range, or the wrong number of them.
    """
    k = _per_loop(stiffness, None if cables is None else len(cables), "PPF: stiffness (N/m)", allow_zero=False)
    g = _per_loop(gains, k.size, "PPF: gains")
    wf = 2 * np.pi * _per_loop(frequency_hz, k.size, "PPF: filter frequency (Hz)", allow_zero=False)
    xi = _per_loop(damping, k.size, "PPF: filter damping xi_f", allow_zero=False)
    if np.any(g >= 1.0):
        raise ControllerSettingError(f"PPF: gains must be below 1 (got {g.tolist()}): at g >= 1 the filter itself is unstable "
                         f"(its static term (1 - g) w_f^2 is not positive)")
    names = _names(cables, k.size)
    sisos = []
    for gi, ki, w, z in zip(g, k, wf, xi):
        # x1' = x2, x2' = -(1 - g) w^2 x1 - 2 xi w x2 + y ; u = (g w^2 / k) x1
        A = np.array([[0.0, 1.0], [-(1.0 - gi) * w * w, -2.0 * z * w]])
        sisos.append((A, np.array([[0.0], [1.0]]), np.array([[gi * w * w / ki, 0.0]]), np.zeros((1, 1))))
    return _stack(sisos, names, "ppf", "PPF")


def central_controller(G, normaliser, cables: list[str] | None = None) -> control.StateSpace:
    """Centralised IFF: u = G y / (s k), G (m/s) a full square matrix, k (N) the normaliser (the cables'
    specific stiffness k_s as in Table 17). The diagonal G = diag(g) is
    :func:`tensdrake.control.iff.iff_controller`'s law.

    Args:
        G: the gain matrix, m/s, (n, n): row i drives loop i's stroke.
        normaliser: k, N, each > 0: one value or one per loop (row i of G is divided by k_i).
        cables: the loop cables' names (None: ``1``, ``2``, ...).

    Returns:
        The controller, a ``control.StateSpace`` named ``central`` (one integrator per loop).

    Raises:
        ControllerSettingError: G not finite and square, or a normaliser out of range.
    """
    G = np.atleast_2d(np.asarray(G, dtype=float))
    if G.shape[0] != G.shape[1] or not np.all(np.isfinite(G)):
        raise ControllerSettingError(f"central law: G must be a finite square matrix (got shape {G.shape})")
    n = G.shape[0]
    k = _per_loop(normaliser, n, "central law: normalisers (N)", allow_zero=False)
    names = _names(cables, n)
    # x' = (G / k_row) y, u = x : the integrator states are the strokes
    return control.ss(np.zeros((n, n)), G / k[:, None], np.eye(n), np.zeros((n, n)),
                      inputs=[f"y_{c}" for c in names], outputs=[f"u_{c}" for c in names],
                      states=[f"central_{c}" for c in names], name="central")


def dvf_from_config(config, cables) -> control.StateSpace:
    """The station's DVF from its scenario settings (``registry.DvfLoop``), on the loop cables' axial
    stiffness at rest.

    Args:
        config: the scenario's DVF settings (:class:`tensdrake.control.registry.DvfLoop`).
        cables: the loop cables (:class:`tensdrake.control.registry.LoopCables`).

    Returns:
        The controller (see :func:`dvf_controller`).
    """
    kw = {"bandwidth_hz": config.bandwidth_hz} if config.bandwidth_hz > 0 else {}
    return dvf_controller(np.atleast_1d(np.asarray(config.gains, float)), cables.axial_stiffness, list(cables.names), **kw)


def ppf_from_config(config, cables) -> control.StateSpace:
    """The station's PPF from its scenario settings (``registry.PpfLoop``), on the loop cables' axial
    stiffness at rest.

    Args:
        config: the scenario's PPF settings (:class:`tensdrake.control.registry.PpfLoop`).
        cables: the loop cables (:class:`tensdrake.control.registry.LoopCables`).

    Returns:
        The controller (see :func:`ppf_controller`).
    """
    kw = {"damping": config.damping} if config.damping > 0 else {}
    return ppf_controller(np.atleast_1d(np.asarray(config.gains, float)), cables.axial_stiffness, config.frequency_hz,
                          list(cables.names), **kw)


def central_from_config(config, cables) -> control.StateSpace:
    """The station's centralised IFF from its scenario settings (``registry.CentralLoop``): its gain
    matrix, or diag(gains).

    Args:
        config: the scenario's settings (:class:`tensdrake.control.registry.CentralLoop`).
        cables: the loop cables (:class:`tensdrake.control.registry.LoopCables`); normalised by their k_s.

    Returns:
        The controller (see :func:`central_controller`).
    """
    n = len(cables.names)
    g = np.atleast_1d(np.asarray(config.gains, float))
    G = np.asarray(config.gain_matrix, float) if config.gain_matrix else np.diag(np.broadcast_to(g, n))
    return central_controller(G, cables.specific_stiffness, list(cables.names))


def minimal(K: control.StateSpace, expected_removed: int | None = None) -> control.StateSpace:
    """K without its uncontrollable or unobservable modes (python-control's minreal), names kept.
    ``expected_removed``: how many states must go (a check that only the intended modes went).

    Args:
        K: the state space.
        expected_removed: the number of states that must be removed, or None (no check).

    Returns:
        The minimal realisation, with K's input and output names and name.

    Raises:
        ControllerSettingError: another number of states was removed than expected.
    """
    R = control.minreal(K, verbose=False)
    removed = K.nstates - R.nstates
    if expected_removed is not None and removed != expected_removed:
        raise ControllerSettingError(f"{K.name}: minimal realisation removed {removed} states, expected {expected_removed}")
    return control.ss(R.A, R.B, R.C, R.D, inputs=list(K.input_labels), outputs=list(K.output_labels),
                      name=K.name)


def with_highpass(K: control.StateSpace, corner_hz: float = FORCE_HIGHPASS_HZ,
                  zeta: float = FORCE_HIGHPASS_ZETA) -> control.StateSpace:
    """The law K behind the force sensor's high-pass s^2 / (s^2 + 2 zeta w s + w^2) (filters.highpass) in
    every loop, as one state space with K's signal names. The high-pass's double zero at s = 0
    cancels K's integrators (IFF, central): those poles, reached by no signal, are removed.

    Args:
        K: the law, inputs ``y_<cable>`` and outputs ``u_<cable>``.
        corner_hz: the high-pass's corner w / (2 pi), Hz.
        zeta: its damping ratio.

    Returns:
        The filtered law, a ``control.StateSpace`` named ``<K's name>+highpass``.

    Raises:
        ControllerSettingError: a filter setting is not positive, or the cancellation removed another
            number of states than K has integrators.
    """
    y = [str(n) for n in K.input_labels]
    H = highpass(len(y), corner_hz, zeta, inputs=y, outputs=[f"{n}_hp" for n in y])
    Kin = control.ss(K.A, K.B, K.C, K.D, inputs=[f"{n}_hp" for n in y], outputs=list(K.output_labels))
    series = control.interconnect([H, Kin], inplist=y, outlist=list(K.output_labels), inputs=y,
                                  outputs=list(K.output_labels), name=f"{K.name}+highpass")
    A = np.asarray(K.A)
    integrators = int(np.sum(np.abs(np.linalg.eigvals(A)) < 1e-12)) if A.size else 0
    return minimal(series, expected_removed=integrators)
