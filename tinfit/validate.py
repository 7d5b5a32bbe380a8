"""Checks of the values users pass: one-line ``TinfitError`` messages that name the keyword
(``tol: expected a positive number, got -1``). The command line translates keywords to its
flags; nothing here knows about flags."""

from __future__ import annotations

import math

import numpy as np

from tinfit.errors import TinfitError


def number(name: str, v: object) -> float:
    """``v`` as a float, or a TinfitError naming ``name``."""
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise TinfitError(f"{name}: expected a number, got {v!r}") from None


def finite(name: str, v: object) -> float:
    """A finite number."""
    f = number(name, v)
    if not math.isfinite(f):
        raise TinfitError(f"{name}: expected a finite number, got {v!r}")
    return f


def positive(name: str, v: object) -> float:
    """A positive finite number (a tolerance)."""
    f = number(name, v)
    if not (math.isfinite(f) and f > 0):
        raise TinfitError(f"{name}: expected a positive number, got {v!r}")
    return f


def nonnegative(name: str, v: object) -> float:
    """A finite number ≥ 0."""
    f = number(name, v)
    if not (math.isfinite(f) and f >= 0):
        raise TinfitError(f"{name}: expected a finite number ≥ 0, got {v!r}")
    return f


def positive_int(name: str, v: object) -> int:
    """A positive integer (a bool is not one)."""
    if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
        raise TinfitError(f"{name}: expected a positive integer, got {v!r}")
    return int(v)


def choice(name: str, v: object, allowed: tuple[str, ...]) -> str:
    """One of ``allowed`` (strings)."""
    if not isinstance(v, str) or v not in allowed:
        raise TinfitError(f"{name}: expected one of {', '.join(allowed)}, got {v!r}")
    return v
