"""The active-cable force law of thesis appendix B (eqs. 9.19-9.39), written once.

An active cable is a passive segment (specific stiffness k_s, specific damping b_s, rest length
l_c0 = L0 - l_a0) in series with a transducer (piezo stack: stiffness k_a, rest length
l_a0 = l_a00 + delta). A spool cable has no transducer: k_a = inf and l_a00 = 0, and every formula
below reduces to the plain cable k_s (L - L0) / L0 + b_s dL/dt / L0.

Sign convention (one, for the whole package): a positive stroke ``delta`` lengthens the transducer's
rest length (eq. 9.21), so it *slackens* the cable: F = k (L - L0 - delta) (eq. 9.27).

The transducer enters through its compliance ``c_a = 1 / k_a`` (0 for a spool cable), so the same
arithmetic serves both kinds. Functions use only arithmetic and comparisons, so they work elementwise
on numpy arrays of float or of Drake AutoDiffXd / Expression.
"""

from __future__ import annotations

import numpy as np


def series_stiffness(L0, k_s, l_a00=0.0, c_a=0.0):
    """Composite stiffness k of cable and transducer in series (eq. 9.28), N/m.

    k = k_s k_a / (k_s + k_a (L0 - l_a00)) = k_s / ((L0 - l_a00) + k_s c_a).

    Args:
        L0: the whole active cable's rest length, m (transducer included).
        k_s: the specific stiffness (EA), N.
        l_a00: the transducer's short-circuit rest length, m (0 for a spool cable).
        c_a: the transducer's compliance 1 / k_a, m/N (0 for a spool cable).

    Returns:
        k, N/m.
    """
    return k_s / ((L0 - l_a00) + k_s * c_a)


def elastic_force(L, L0, delta, k):
    """Elastic force (eq. 9.29): k (L - L0 - delta).

    Args:
        L: the cable's length (node to node), m.
        L0: its rest length, m.
        delta: the transducer's stroke, m (positive slackens).
        k: the series stiffness (:func:`series_stiffness`), N/m.

    Returns:
        The force, N (positive pulls).
    """
    return k * (L - L0 - delta)


def damping_force(L_dot, delta_dot, L0, b_s, l_a00=0.0):
    """Damping of the passive segment only (eq. 9.39): b_s (dL/dt - d delta/dt) / (L0 - l_a00).

    Args:
        L_dot: the cable's length rate, m/s.
        delta_dot: the stroke rate, m/s.
        L0: the rest length, m.
        b_s: the specific damping, N s.
        l_a00: the transducer's short-circuit rest length, m.

    Returns:
        The force, N (positive pulls).
    """
    return b_s * (L_dot - delta_dot) / (L0 - l_a00)


def tension(L, L_dot, L0, delta, delta_dot, k_s, b_s, l_a00=0.0, c_a=0.0, bilateral=False):
    """Cable tension (positive pulls the two ends together).

    Bilateral (the thesis's model): elastic + damping force, of either sign. Tension-only (default):
    a slack cable (L < L0 + delta) carries exactly zero, and a taut one never pushes (damping cannot
    make the total negative).

    Args:
        L: the cable's length (node to node), m.
        L_dot: its length rate, m/s.
        L0: its rest length, m (transducer included).
        delta: the transducer's stroke, m (positive slackens).
        delta_dot: the stroke rate, m/s.
        k_s: the specific stiffness (EA), N.
        b_s: the specific damping, N s.
        l_a00: the transducer's short-circuit rest length, m (0 for a spool cable).
        c_a: the transducer's compliance 1 / k_a, m/N (0 for a spool cable).
        bilateral: True for the thesis's bilateral law (the force may push).

    Returns:
        The tension, N, of the inputs' type and shape.
    """
    k = series_stiffness(L0, k_s, l_a00, c_a)
    f = elastic_force(L, L0, delta, k) + damping_force(L_dot, delta_dot, L0, b_s, l_a00)
    if bilateral:
        return f
    stretch = L - L0 - delta
    zero = f - f  # a zero of f's type (derivatives 0 for AutoDiffXd); unlike 0.0 * f never -0.0
    return np.where(stretch > 0.0, np.where(f > 0.0, f, zero), zero)


def rest_length_for_tension(F, L, k_s, l_a00=0.0, c_a=0.0, delta=0.0):
    """The rest length L0 that gives elastic tension F at length L and stroke delta (eq. 9.30).

    From F = k (L - L0 - delta) with eq. 9.28:
    L0 = (k_s (L - delta) + F (l_a00 - k_s c_a)) / (F + k_s). With delta = 0 this is eq. 9.30.

    Args:
        F: the elastic tension, N.
        L: the cable's length, m.
        k_s: the specific stiffness (EA), N.
        l_a00: the transducer's short-circuit rest length, m.
        c_a: the transducer's compliance 1 / k_a, m/N.
        delta: the stroke, m.

    Returns:
        L0, m.
    """
    return (k_s * (L - delta) + F * (l_a00 - k_s * c_a)) / (F + k_s)


def rest_length_for_moving_tension(F, L, L_dot, k_s, b_s, l_a00=0.0, c_a=0.0, delta=0.0, delta_dot=0.0,
                                   tol=1e-15, max_iter=50):
    """The rest length L0 that gives the total (elastic + damping) tension F of a cable moving at dL/dt.

    The damping force b_s (dL/dt - d delta/dt) / (L0 - l_a00) depends only weakly on L0, so eq. 9.30 is
    applied to F minus the damping force in a fixed point.

    Args:
        F: the total tension, N.
        L: the cable's length, m.
        L_dot: its length rate, m/s.
        k_s: the specific stiffness (EA), N.
        b_s: the specific damping, N s.
        l_a00: the transducer's short-circuit rest length, m.
        c_a: the transducer's compliance 1 / k_a, m/N.
        delta: the stroke, m.
        delta_dot: the stroke rate, m/s.
        tol: the fixed point's relative tolerance on L0 (absolute below 1 m).
        max_iter: the most fixed-point iterations.

    Returns:
        L0, m.

    Raises:
        ValueError: the fixed point did not converge in ``max_iter`` iterations.
    """
    L0 = rest_length_for_tension(F, L, k_s, l_a00, c_a, delta)
    for _ in range(max_iter):
        new = rest_length_for_tension(F - damping_force(L_dot, delta_dot, L0, b_s, l_a00), L, k_s, l_a00, c_a, delta)
        if np.all(np.abs(new - L0) <= tol * np.maximum(1.0, np.abs(L0))):
            return new
        L0 = new
    raise ValueError(f"rest_length_for_moving_tension: no convergence in {max_iter} iterations "
                     f"(largest change {np.max(np.abs(new - L0)):.3g} m)")


def rest_length_for_tension_simplified(F, L, k_s):
    """Eq. 9.31: L0 = k_s L / (F + k_s), valid for k_a >> k_s and L >> F l_a00 / k_s (eq. 9.32).

    Args:
        F: the tension, N.
        L: the cable's length, m.
        k_s: the specific stiffness (EA), N.

    Returns:
        L0, m.
    """
    return k_s * L / (F + k_s)


def cable_parameters(model):
    """Per-cable arrays (k_s, b_s, l_a00, c_a) of a :class:`~tensdrake.model.Tensegrity`, in cable order.

    Args:
        model: the structure.

    Returns:
        ``(k_s, b_s, l_a00, c_a)``, each shape (n_cables,): N, N s, m, m/N (0 for the last two on cables
        without a piezo stack).
    """
    k_s = np.array([c.specific_stiffness for c in model.cables], dtype=float)
    b_s = np.array([c.specific_damping for c in model.cables], dtype=float)
    l_a00 = np.array([c.piezo.rest_length if c.piezo else 0.0 for c in model.cables], dtype=float)
    c_a = np.array([1.0 / c.piezo.stiffness if c.piezo else 0.0 for c in model.cables], dtype=float)
    return k_s, b_s, l_a00, c_a
