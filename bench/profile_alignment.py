"""Where a known table profile starts in a gyro record, when the table was not started by the bench.

A lab starts the table's program by hand, some seconds after the gyro began streaming; the
profile file says what the table did, not when. The offset is the lag that best lines up the
gyro's rate about the table axis with the profile's rate on the frame clock: the peak of their
cross-correlation (scipy, by FFT), mean-removed so that the bias does not pull it. The result is
good to one frame; a chirp's latency read-off needs better (the table's own sync line), and says
so when the offset was estimated.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from plant_sim.rate_table import RateProfile


def estimate_profile_offset(
    t: np.ndarray,
    gyro_rate: np.ndarray,
    profile: RateProfile,
    data_rate_hz: float,
    max_offset_s: float | None = None,
) -> float:
    """The lag [s] to subtract from the frame clock so that the profile lines up with the data
    (the profile starts `offset` s after the first frame's interval began). Searched over
    ±`max_offset_s` (default: the record's length). ValueError if the record is flat."""
    t, y = np.asarray(t, float), np.asarray(gyro_rate, float)
    if len(t) < 16 or len(t) != len(y):
        raise ValueError("the record is too short, or t and the rate differ in length")
    dt = 1.0 / data_rate_hz
    n = len(t)
    grid = t[0] + np.arange(n) * dt
    y_even = np.interp(grid, t, y)
    p = profile.mean_rate(grid - dt, grid)
    y_even, p = y_even - y_even.mean(), p - p.mean()
    if not np.any(p) or not np.any(y_even):
        raise ValueError("the profile or the record holds no motion to align on")
    corr = signal.correlate(y_even, p, mode="full", method="fft")
    lags = signal.correlation_lags(n, n, mode="full") * dt
    limit = max_offset_s if max_offset_s is not None else n * dt
    keep = np.abs(lags) <= limit
    return float(lags[keep][np.argmax(corr[keep])])
