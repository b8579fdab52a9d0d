"""Input checks shared by every block: a bad value raises ValueError naming the field and range.

Each parameter dataclass calls these from its ``validate()`` so that a wrong YAML entry fails
at build time with a message such as ``gait.t_ssp = -0.6 s: must be > 0``, never as a NaN or a
hang deep inside a simulation.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def _fmt(value) -> str:
    return np.array2string(np.asarray(value), precision=6) if np.ndim(value) else f"{value:g}"


def require_finite(name: str, value) -> None:
    """Raise unless every entry of ``value`` is a finite number."""
    if type(value) is float:  # the common scalar case, without numpy's overhead
        if math.isfinite(value):
            return
    else:
        arr = np.asarray(value, dtype=float)
        # a finite sum means every entry is finite; an overflowing sum gets the exact test
        if math.isfinite(sum(arr.ravel().tolist())) or np.isfinite(arr).all():
            return
    raise ValueError(f"{name} = {_fmt(value)}: must be finite (no NaN or inf)")


def require_positive(name: str, value, *, unit: str = "") -> None:
    """Raise unless every entry of ``value`` is finite and > 0."""
    require_finite(name, value)
    if np.any(np.asarray(value, dtype=float) <= 0.0):
        raise ValueError(f"{name} = {_fmt(value)} {unit}: must be > 0".replace("  ", " "))


def require_nonnegative(name: str, value, *, unit: str = "") -> None:
    """Raise unless every entry of ``value`` is finite and >= 0."""
    require_finite(name, value)
    if np.any(np.asarray(value, dtype=float) < 0.0):
        raise ValueError(f"{name} = {_fmt(value)} {unit}: must be >= 0".replace("  ", " "))


def require_in_range(
    name: str,
    value,
    low: float,
    high: float,
    *,
    unit: str = "",
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Raise unless every entry of ``value`` lies in [low, high] (or the open variants)."""
    require_finite(name, value)
    arr = np.asarray(value, dtype=float)
    bad_low = np.any(arr <= low) if low_open else np.any(arr < low)
    bad_high = np.any(arr >= high) if high_open else np.any(arr > high)
    if bad_low or bad_high:
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ValueError(
            f"{name} = {_fmt(value)} {unit}: must lie in {lb}{low:g}, {high:g}{hb}".replace(
                "  ", " "
            )
        )


def require_length(name: str, value: Iterable, length: int) -> None:
    """Raise unless ``value`` has exactly ``length`` entries."""
    n = len(value) if hasattr(value, "__len__") else len(list(value))
    if n != length:
        raise ValueError(f"{name} has {n} entries: must have exactly {length}")


def require_sized_finite(prefix: str, inputs) -> None:
    """``require_length`` and ``require_all_finite`` for (name, value, length) triples, each
    name reported as ``prefix.name``; the common case (right-sized 1-D arrays) costs one sum."""
    for name, value, n in inputs:
        if np.shape(value) != (n,):
            require_length(f"{prefix}.{name}", np.ravel(value), n)
    require_all_finite([(f"{prefix}.{name}", value) for name, value, _ in inputs])


def require_ordered(name_low: str, low: float, name_high: str, high: float) -> None:
    """Raise unless low <= high (both finite)."""
    require_finite(name_low, low)
    require_finite(name_high, high)
    if not low <= high:
        raise ValueError(f"{name_low} = {low:g} must be <= {name_high} = {high:g}")


def require_choice(name: str, value: str, choices: Iterable[str]) -> None:
    """Raise unless ``value`` is one of ``choices``."""
    choices = list(choices)
    if value not in choices:
        raise ValueError(f"{name} = {value!r}: must be one of {choices}")


def require_whole_multiple(name: str, value: float, unit_value: float, unit_name: str) -> None:
    """Raise unless ``value`` is a whole number (>= 1) of ``unit_value`` (relative 1e-9)."""
    require_positive(name, value, unit="s")
    n = round(value / unit_value)
    if n < 1 or abs(value - n * unit_value) > 1e-9 * max(value, unit_value):
        raise ValueError(
            f"{name} = {value:g} s: must be a whole number of {unit_name} ({unit_value:g} s)"
        )


def require_all_finite(named) -> None:
    """``require_finite`` for several (name, value) pairs at the cost of one sum; names the
    first bad one."""
    total = 0.0
    for _, value in named:
        if type(value) is float:
            total += value
        elif type(value) is np.ndarray and value.ndim == 1:
            total += sum(value.tolist())
        else:
            total += sum(np.ravel(value).tolist())
    if not math.isfinite(total):
        for name, value in named:
            require_finite(name, value)
