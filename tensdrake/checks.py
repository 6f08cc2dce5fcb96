"""Checks of a value where it enters: a number, finite, positive, one per loop, a list of cable numbers.

Each takes ``what`` (the setting's name, as the caller's user knows it) and ``error`` (the
:class:`~tensdrake.errors.TensdrakeError` subclass of the caller: a scenario raises ScenarioError, a law
LoopError, ...) and returns the value converted, so a check is one line at the place the value enters.
"""

from __future__ import annotations

import math
import re
from typing import Sequence

import numpy as np

from .errors import TensdrakeError


def number(value, what: str, error: type[TensdrakeError] = TensdrakeError) -> float:
    """``value`` as a float, finite.

    Args:
        value: the value.
        what: the setting's name, for the message.
        error: the error class raised.

    Returns:
        The float.

    Raises:
        TensdrakeError: (``error``) not a finite number.
    """
    if isinstance(value, bool):
        raise error(f"{what} must be a number (got {value!r})")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(f"{what} must be a number (got {value!r})") from None
    if not math.isfinite(v):
        raise error(f"{what} must be finite (got {value!r})")
    return v


def positive(value, what: str, error: type[TensdrakeError] = TensdrakeError, zero_ok: bool = False) -> float:
    """``value`` as a float, finite and > 0 (>= 0 with ``zero_ok``).

    Args:
        value: the value.
        what: the setting's name, for the message.
        error: the error class raised.
        zero_ok: accept 0.

    Returns:
        The float.

    Raises:
        TensdrakeError: (``error``) not a number, not finite, negative, or 0 without ``zero_ok``.
    """
    if isinstance(value, bool):
        raise error(f"{what} must be a number (got {value!r})")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(f"{what} must be a number (got {value!r})") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
        raise error(f"{what} must be {'>= 0' if zero_ok else 'positive'} and finite (got {value!r})")
    return v


def finite(values, what: str, error: type[TensdrakeError] = TensdrakeError) -> np.ndarray:
    """``values`` as a float array, every entry finite.

    Args:
        values: the values (any shape).
        what: the setting's name, for the message.
        error: the error class raised.

    Returns:
        The array.

    Raises:
        TensdrakeError: (``error``) not numbers, or one not finite.
    """
    try:
        v = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{what} must be numbers (got {values!r})") from None
    if not np.all(np.isfinite(v)):
        raise error(f"{what} must be finite (got {values!r}): NaN and inf are not allowed")
    return v


def per_loop(values, n: int | None, what: str, error: type[TensdrakeError] = TensdrakeError,
             zero_ok: bool = True, signed: bool = False) -> np.ndarray:
    """One value per loop: a single value is repeated ``n`` times, otherwise ``n`` values; every value
    finite and >= 0 (> 0 without ``zero_ok``; any sign with ``signed``). ``n`` None: any count.

    Args:
        values: one value or a sequence.
        n: the number of loops, or None.
        what: the setting's name, for the message.
        error: the error class raised.
        zero_ok: accept 0.
        signed: accept any sign.

    Returns:
        The values, (n,).

    Raises:
        TensdrakeError: (``error``) not numbers, another count, or a value out of range.
    """
    try:
        v = np.atleast_1d(np.asarray(values, dtype=float)).ravel()
    except (TypeError, ValueError):
        raise error(f"{what} must be numbers (got {values!r})") from None
    if n is not None and v.size == 1:
        v = np.full(n, v[0])
    if n is not None and v.size != n:
        raise error(f"{what}: {v.size} values given for {n} loops (give one, or one per loop)")
    if not np.all(np.isfinite(v)) or (not signed and np.any(v < 0 if zero_ok else v <= 0)):
        raise error(f"{what} must be finite{'' if signed else ' and >= 0' if zero_ok else ' and > 0'} "
                    f"(got {v.tolist()})")
    return v


def vector(values, size: int, what: str, error: type[TensdrakeError] = TensdrakeError, whose: str = "") -> np.ndarray:
    """``values`` as a float vector of ``size`` finite entries (``whose``: what has that many, for the
    message).

    Args:
        values: the values.
        size: the number of entries needed.
        what: the setting's name, for the message.
        error: the error class raised.
        whose: what has that many entries, for the message.

    Returns:
        The vector, (size,).

    Raises:
        TensdrakeError: (``error``) not numbers, another size, or an entry not finite.
    """
    try:
        x = np.asarray(values, float).ravel()
    except (TypeError, ValueError):
        raise error(f"{what} must be numbers") from None
    if x.shape != (size,):
        raise error(f"{what} has {x.size} entries, {whose or 'it needs'} has {size}" if whose else
                    f"{what} has {x.size} entries, it needs {size}")
    if not np.all(np.isfinite(x)):
        raise error(f"{what} must be finite")
    return x


def cable_numbers(items: Sequence, names: Sequence[str], what: str,
                  error: type[TensdrakeError] = TensdrakeError) -> list[int]:
    """1-based numbers of the cables ``items`` lists: integers 1..n, ranges ``"7-12"`` (both ends
    included) or the cables' ``names``; none twice. ``names``: every cable's name, in order.

    Args:
        items: the numbers, ranges or names.
        names: every cable's name, in order.
        what: the setting's name, for the message.
        error: the error class raised.

    Returns:
        The 1-based numbers, in the order given.

    Raises:
        TensdrakeError: (``error``) an item that is no cable, a bad range, or a cable twice.
    """
    if isinstance(items, str):      # a text would be read letter by letter
        raise error(f"{what} must be a list of cables such as [7, 8, 9], got the text {items!r} (a scenario file, "
                    f"Scenario.with_ and --set read ranges such as 7-12 in a list's place)")
    names, n = list(names), len(names)
    numbers = []
    for item in items:
        text = item.strip() if isinstance(item, str) else item
        span = re.fullmatch(r"(\d+)\s*-\s*(\d+)", text) if isinstance(text, str) else None
        if isinstance(text, str) and text in names:
            numbers.append(names.index(text) + 1)
            continue
        if span:
            if not 1 <= int(span[1]) <= int(span[2]) <= n:
                raise error(f"{what}: range {text!r} must run upwards within the cables (1..{n}), e.g. 7-12")
            numbers.extend(range(int(span[1]), int(span[2]) + 1))
            continue
        try:
            k = None if isinstance(text, bool) or (isinstance(text, str) and not text.isdigit()) else float(text)
        except (TypeError, ValueError):
            k = None
        if k is None or not k.is_integer() or not 1 <= k <= n:
            raise error(f"{what}: {text!r} is no cable (numbers 1..{n}, ranges such as 7-12, or names "
                        f"{', '.join(names)})")
        numbers.append(int(k))
    if len(set(numbers)) != len(numbers):
        twice = sorted({k for k in numbers if numbers.count(k) > 1})
        raise error(f"{what}: cable {', '.join(map(str, twice))} listed twice in {list(items)}")
    return numbers
