"""Step-response measurements: rise time, settling time, overshoot, steady-state error.

The response `y` [rad] to a step from `y0` to `target` at t[0]; times in s from the step.
"""

from __future__ import annotations

import math

import numpy as np


def _norm(t: np.ndarray, y: np.ndarray, target: float, y0: float) -> np.ndarray:
    t, y = np.asarray(t, float), np.asarray(y, float)
    if t.shape != y.shape or t.ndim != 1 or len(t) < 2:
        raise ValueError("t and y must be 1-D arrays of the same length (≥ 2)")
    if target == y0:
        raise ValueError("a step needs target != y0")
    return (y - y0) / (target - y0)


def rise_time(t, y, target: float, y0: float = 0.0, lo: float = 0.1, hi: float = 0.9) -> float:
    """Time from first reaching `lo` to first reaching `hi` of the step [s]; nan if never."""
    r = _norm(t, y, target, y0)
    t = np.asarray(t, float)
    i_lo = np.argmax(r >= lo) if np.any(r >= lo) else None
    i_hi = np.argmax(r >= hi) if np.any(r >= hi) else None
    if i_lo is None or i_hi is None:
        return math.nan
    return float(t[i_hi] - t[i_lo])


def settling_time(t, y, target: float, y0: float = 0.0, band: float = 0.05) -> float:
    """Time after which `y` stays within ±band·|step| of the target [s], from t[0]; nan if it
    is outside the band at the end (never settled within the record)."""
    r = _norm(t, y, target, y0)
    t = np.asarray(t, float)
    outside = np.nonzero(np.abs(r - 1.0) > band)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(r) - 1:
        return math.nan
    return float(t[last + 1] - t[0])


def overshoot_pct(t, y, target: float, y0: float = 0.0) -> float:
    """Peak beyond the target, in % of the step (0 if it never passes the target)."""
    r = _norm(t, y, target, y0)
    return float(max(0.0, (np.max(r) - 1.0) * 100.0))


def steady_state_error(t, y, target: float, tail_s: float = 0.05) -> float:
    """Mean of target − y over the last `tail_s` seconds of the record [rad]."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    tail = t >= t[-1] - tail_s
    return float(np.mean(target - y[tail]))
