"""Argument checks shared by the whole package: each returns the clean value or raises a
ValueError that names the argument and says what was expected."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["check_int", "check_interval", "check_nonnegative", "check_positive", "check_real",
           "check_vector"]


def check_real(x, name: str, what: str = "a real number") -> float:
    """`x` as a float (a ValueError naming `name` if it is not a real number)."""
    if isinstance(x, (str, bytes)) or np.ndim(x) != 0:
        raise ValueError(f"`{name}` must be {what}; got {x!r}.")
    try:
        return float(x)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be {what}; got {x!r}.") from None


def check_positive(x, name: str) -> float:
    """`x` as a positive finite float."""
    value = check_real(x, name, "a positive real number")
    if not value > 0.0:
        raise ValueError(f"`{name}` must be positive; got {value!r}.")
    if not math.isfinite(value):
        raise ValueError(f"`{name}` must be positive and finite; got {value!r}.")
    return value


def check_nonnegative(x, name: str) -> float:
    """`x` as a finite float >= 0."""
    value = check_real(x, name, "a real number >= 0")
    if not math.isfinite(value):
        raise ValueError(f"`{name}` must be finite; got {value!r}.")
    if value < 0.0:
        raise ValueError(f"`{name}` must be >= 0; got {value!r}.")
    return value


def check_interval(x, name: str, lo: float, hi: float) -> float:
    """`x` as a float in the closed interval [lo, hi]."""
    value = check_real(x, name, f"a real number in [{lo:g}, {hi:g}]")
    if not lo <= value <= hi:
        raise ValueError(f"`{name}` must lie in [{lo:g}, {hi:g}]; got {x!r}.")
    return value


def check_int(x, name: str, minimum: int) -> int:
    """`x` as an int >= `minimum` (integral floats accepted, bools not)."""
    ok = not isinstance(x, bool) and (isinstance(x, (int, np.integer)) or (
        isinstance(x, (float, np.floating)) and float(x).is_integer()))
    if not ok or int(x) < minimum:
        raise ValueError(f"`{name}` must be an integer >= {minimum}; got {x!r}.")
    return int(x)


def check_vector(x, name: str, n: int | None = None) -> np.ndarray:
    """`x` as a finite float array of shape (n,)."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be an array of real numbers; got {x!r}.") from None
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"`{name}` must have shape {want}; got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"`{name}` must be finite; got {arr[bad]} at index {bad}.")
    return arr
