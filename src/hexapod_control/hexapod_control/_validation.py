"""Small validation helpers shared by the parameter dataclasses (internal).

Every helper raises :class:`ValueError` whose message starts with the parameter's
name, so that a bad entry in ``config/controllers.yaml`` is found at once.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Magnitude to which every sensor input is clipped before use (a physical quantity of
#: this rig never comes near it: 1e9 Pa, 1e9 N, 1e9 m).  Keeps all arithmetic finite.
INPUT_CLIP = 1e9
#: Magnitude to which every internal estimator state is clipped.
STATE_CLIP = 1e12


def real(name: str, value: Any) -> float:
    """Return ``value`` as a finite float or raise ``ValueError`` naming ``name``."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def positive(name: str, value: Any) -> float:
    v = real(name, value)
    if not v > 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def nonnegative(name: str, value: Any) -> float:
    v = real(name, value)
    if not v >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def in_range(name: str, value: Any, lo: float, hi: float) -> float:
    v = real(name, value)
    if not lo <= v <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {value!r}")
    return v


def vector(name: str, value: Any, n: int) -> np.ndarray:
    """Return a read-only finite float array of shape ``(n,)``."""
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} real numbers, got {value!r}") from None
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {np.shape(value)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    a.setflags(write=False)
    return a


def choice(name: str, value: Any, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name} must be one of {options}, got {value!r}")
    return value


def boolean(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a bool, got {value!r}")
    return bool(value)


def below_nyquist(name: str, bandwidth_hz: float, sample_time_s: float) -> None:
    nyquist = 0.5 / sample_time_s
    if not bandwidth_hz < nyquist:
        raise ValueError(
            f"{name} = {bandwidth_hz} Hz must be below the Nyquist frequency "
            f"{nyquist} Hz of sample_time_s = {sample_time_s} s")


def legs(value: Any) -> np.ndarray:
    """Sensor/reference array of shape (6,), as float (finiteness NOT checked here)."""
    a = np.array(value, dtype=float).reshape(-1)
    if a.shape == (1,):
        a = np.repeat(a, 6)
    if a.shape != (6,):
        raise ValueError(f"expected 6 per-leg values, got shape {np.shape(value)}")
    a.setflags(write=False)
    return a


def legs_into(value: Any, buf: np.ndarray, row: int) -> None:
    """:func:`legs` of ``value`` written into row ``row`` of ``buf`` (n, 6) (one copy)."""
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.shape != (6,) and a.shape != (1,):
        raise ValueError(f"expected 6 per-leg values, got shape {np.shape(value)}")
    buf[row] = a


def bounded(x, lim: float = STATE_CLIP) -> np.ndarray:
    """Replace NaN by 0 and clip to ``[-lim, lim]`` (estimator states stay finite).

    Written with two ufuncs and one reduction (``np.nan_to_num`` is ~10x slower and this
    runs a few dozen times per 2 ms control step).
    """
    out = np.minimum(np.maximum(np.asarray(x, dtype=float), -lim), lim)
    if np.isnan(out).any():
        out = np.where(np.isnan(out), 0.0, out)
    return out
