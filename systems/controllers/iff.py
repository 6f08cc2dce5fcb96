"""Decentralised IFF (and any linear law with the same signals) as Drake primitives.

The law itself is :func:`tensdrake.control.iff.iff_controller` (u = C y, positive feedback, the
dissipative sign; ``convention="thesis"`` is eq. 3.30 as printed). Here it becomes a ``LinearSystem``
(:func:`tensdrake.systems.linear.linear_block`) with input ``tensions`` (N, the sensed tensions of the loop
cables in the order given) and outputs ``strokes`` (m) and ``stroke_rates`` (m/s, the exact rate of the
law's output). The same wiring takes DVF, PPF or a centralised law from ``tensdrake.control.laws``:
any StateSpace with inputs ``y_<cable>`` and outputs ``u_<cable>``.
"""

from __future__ import annotations

import math

import numpy as np

from tensdrake import checks
from tensdrake.control.iff import iff_controller
from tensdrake.errors import ControllerSettingError
from tensdrake.model import Tensegrity

from ..linear import LinearBlock, linear_block

NORMALISERS = ("k_s", "none")


def piezo_cables(model: Tensegrity, cables) -> list[int]:
    """1-based cable numbers, each a piezo cable of ``model`` (a stroke needs a transducer), no repeats.

    Args:
        model: the structure.
        cables: 1-based cable numbers.

    Returns:
        The checked numbers.

    Raises:
        ControllerSettingError: a number out of range or repeated, a cable without a piezo, or none.
    """
    out = checks.cable_numbers(cables, [c.name for c in model.cables], f"loop cables of {model.name}",
                               ControllerSettingError)
    for k in out:
        if model.cables[k - 1].actuation != "piezo":
            piezos = [i + 1 for i, c in enumerate(model.cables) if c.actuation == "piezo"]
            raise ControllerSettingError(f"cable {k} of {model.name} is not a piezo cable (piezo cables: {piezos})")
    if not out:
        raise ControllerSettingError("no loop cables given")
    return out


def iff_law(model: Tensegrity, cables, gains, normaliser: str = "k_s", convention: str = "dissipative"):
    """The IFF StateSpace for ``cables`` of ``model``: single gain (one value) or one per loop, normalised
    by each cable's specific stiffness k_s (Table 17: C0 = g / (s k_s)) or not (``normaliser="none"``).

    Args:
        model: the structure.
        cables: the loop cables, 1-based (piezo cables).
        gains: g, m/s: one, or one per loop.
        normaliser: ``k_s`` or ``none``.
        convention: ``dissipative`` or ``thesis``.

    Returns:
        The law (see :func:`tensdrake.control.iff.iff_controller`).

    Raises:
        ControllerSettingError: bad cables, gains, normaliser or convention.
    """
    cables = piezo_cables(model, cables)
    if normaliser not in NORMALISERS:
        raise ControllerSettingError(f"IFF normaliser {normaliser!r}: use one of {NORMALISERS}")
    k = np.array([model.cables[c - 1].specific_stiffness if normaliser == "k_s" else 1.0 for c in cables])
    return iff_controller(gains, k, [model.cables[c - 1].name for c in cables], convention)


def controller_block(law, time_period: float = 0.0, name: str = "iff") -> LinearBlock:
    """A decentralised or centralised linear law (inputs y_*, outputs u_*, D = 0) as a Drake block. A law
    that also reads the applied strokes (inputs y_* then s_*, one per loop: back-calculation) gets one
    input port ``tensions_applied_strokes`` = [y; s].

    Args:
        law: the law's continuous StateSpace (inputs ``y_<cable>``, outputs ``u_<cable>``).
        time_period: s, the plant's step it is sampled at (0: continuous).
        name: the block's name.

    Returns:
        The :class:`~tensdrake.systems.linear.LinearBlock`, outputs ``strokes`` (m) and ``stroke_rates``
        (m/s).

    Raises:
        ControllerSettingError: a bad period, or signals that are not a loop law's.
    """
    if not (math.isfinite(time_period) and time_period >= 0):
        raise ControllerSettingError(f"{name}: time period {time_period!r} must be >= 0")
    ins = [str(s) for s in law.input_labels]
    y, applied = [s for s in ins if s.startswith("y_")], [s for s in ins if s.startswith("s_")]
    if ins != y + applied or any(not s.startswith("u_") for s in law.output_labels):
        raise ControllerSettingError(f"{name}: a loop law takes y_<cable> inputs (then s_<cable>, the applied strokes, "
                                     f"if it reads them) and gives u_<cable> outputs (got {law.input_labels} -> "
                                     f"{law.output_labels})")
    if len(y) != law.noutputs or (applied and [s[2:] for s in applied] != [s[2:] for s in y]):
        raise ControllerSettingError(f"{name}: {len(y)} sensed tensions and {len(applied)} applied strokes for "
                                     f"{law.noutputs} strokes")
    return linear_block(law, "tensions_applied_strokes" if applied else "tensions", "strokes", name=name,
                        time_period=time_period, rate_output="stroke_rates")
