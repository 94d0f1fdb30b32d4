"""Stabilization measurements: the LOS error in the inertial frame over a window.

`e` [rad] is the camera's LOS error (pitch or yaw) in the inertial frame; the thesis's metrics
are its peak-to-peak and its integral over a 5 s window (Tables 5.5 and 5.6).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import trapezoid


def window(t, *series, start_s: float, length_s: float | None = None):
    """The samples with start_s ≤ t < start_s + length_s (to the end if None)."""
    t = np.asarray(t, float)
    keep = t >= start_s
    if length_s is not None:
        keep &= t < start_s + length_s
    if not np.any(keep):
        raise ValueError(f"no samples in the window from {start_s} s")
    return (t[keep], *(np.asarray(s, float)[keep] for s in series))


def peak_to_peak(e) -> float:
    return float(np.ptp(np.asarray(e, float)))


def rms(e) -> float:
    e = np.asarray(e, float)
    return float(np.sqrt(np.mean(e * e)))


def max_abs(e) -> float:
    return float(np.max(np.abs(np.asarray(e, float))))


def integral_abs(t, e) -> float:
    """∫|e| dt over the samples [rad·s] (trapezoidal)."""
    return float(trapezoid(np.abs(np.asarray(e, float)), np.asarray(t, float)))


def rejection_db(base, e) -> float:
    """How much smaller the LOS motion is than the base motion that caused it: 20·log10 of the
    ratio of their RMS about their means [dB] (positive: rejected)."""
    b, x = np.asarray(base, float), np.asarray(e, float)
    rb, rx = np.std(b), np.std(x)
    if rx == 0.0:
        return float("inf")
    return float(20.0 * np.log10(rb / rx))
