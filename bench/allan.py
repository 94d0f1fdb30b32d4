"""Allan-deviation analysis of gyro rate records and IEEE Std 952 read-offs, in SI.

The deviation itself is allantools' overlapping ADEV (no hand-written Allan loops here). The
read-offs follow IEEE Std 952-1997 Annex C:

- angle random walk N (rad/√s): the slope −1/2 line σ = N/√τ, read at τ = 1 s;
- bias instability B (rad/s): the flat floor, B = σ_min / √(2 ln 2 / π) = σ_min / 0.664;
- rate random walk K (rad/s/√s): the slope +1/2 line σ = K·√(τ/3), read at τ = 3 s.

A line of fixed slope is fitted in log–log to the points whose local slope is within `slope_tol`
of it, weighted by 1/τ (an ADEV estimate's relative variance grows about linearly with τ), so the
well-averaged short-τ points dominate and the noisy long-τ tail cannot drag the fit.
"""

from __future__ import annotations

import math

import allantools
import numpy as np

from plant_sim.fog import (
    arw_to_deg_per_sqrt_h,
    rate_to_deg_per_h,
    rrw_to_deg_per_h_sqrt_h,
)

BI_FLOOR_FACTOR: float = math.sqrt(2.0 * math.log(2.0) / math.pi)
"""IEEE 952: the flicker floor of the Allan deviation is 0.664 × the bias instability."""

__all__ = [
    "BI_FLOOR_FACTOR",
    "allan_deviation",
    "arw_to_deg_per_sqrt_h",
    "fit_noise_terms",
    "rate_to_deg_per_h",
    "read_arw",
    "read_bias_instability",
    "read_rate_random_walk",
    "rrw_to_deg_per_h_sqrt_h",
]


def allan_deviation(
    rate_rad_s: np.ndarray, rate_hz: float, taus: str | np.ndarray = "octave"
) -> tuple[np.ndarray, np.ndarray]:
    """Overlapping Allan deviation of a rate record sampled at `rate_hz` (Hz).

    `rate_rad_s` is (N,) or (N, axes) in rad/s. Returns taus (s) and the deviation in rad/s, (T,)
    for 1-D input or (T, axes) per axis. `taus` is an allantools keyword or an array in s.
    """
    data = np.asarray(rate_rad_s, dtype=float)
    if data.ndim == 1:
        t, ad, _, _ = allantools.oadev(data, rate=rate_hz, data_type="freq", taus=taus)
        return np.asarray(t), np.asarray(ad)
    if data.ndim != 2:
        raise ValueError(f"rate_rad_s must be (N,) or (N, axes), got shape {data.shape}")
    columns = []
    t_ref = None
    for axis in range(data.shape[1]):
        t, ad, _, _ = allantools.oadev(data[:, axis], rate=rate_hz, data_type="freq", taus=taus)
        if t_ref is not None and not np.array_equal(t_ref, t):
            raise AssertionError("allantools returned different taus for equal-length axes")
        t_ref = np.asarray(t)
        columns.append(np.asarray(ad))
    assert t_ref is not None
    return t_ref, np.column_stack(columns)


def _check(taus: np.ndarray, adev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(taus, dtype=float)
    a = np.asarray(adev, dtype=float)
    if t.ndim != 1 or a.shape != t.shape or len(t) < 2:
        raise ValueError("taus and adev must be 1-D of the same length ≥ 2 (one axis at a time)")
    keep = (t > 0) & (a > 0) & np.isfinite(a)
    return t[keep], a[keep]


def _slope_runs(t: np.ndarray, a: np.ndarray, slope: float, tol: float) -> list[np.ndarray]:
    local = np.gradient(np.log(a), np.log(t))
    ok = np.abs(local - slope) <= tol
    runs: list[np.ndarray] = []
    start = None
    for i, flag in enumerate([*ok.tolist(), False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            runs.append(np.arange(start, i))
            start = None
    return runs


def _fixed_slope_fit(t: np.ndarray, a: np.ndarray, slope: float, tau_read: float) -> float:
    w = 1.0 / t
    log_c = np.sum(w * (np.log(a) - slope * np.log(t))) / np.sum(w)
    return float(math.exp(log_c) * tau_read**slope)


def read_arw(taus: np.ndarray, adev: np.ndarray, slope_tol: float = 0.1) -> float:
    """Angle random walk N in rad/√s: the −1/2-slope line of the Allan deviation at τ = 1 s.

    Fitted over the run of points with local slope −1/2 ± `slope_tol` nearest to τ = 1 s, and
    within it over 0.1 s … 10 s if the run reaches that range: the shortest taus of a fast record
    still carry the sensor's bandwidth filter and quantization, which would bias the 1/τ-weighted
    fit. `taus` in s, `adev` in rad/s (one axis). Raises ValueError if there is no such run.
    """
    t, a = _check(taus, adev)
    runs = _slope_runs(t, a, -0.5, slope_tol)
    if not runs:
        raise ValueError("no region of slope −1/2 in the Allan deviation: no ARW to read")
    best = min(runs, key=lambda r: float(np.min(np.abs(np.log(t[r])))))
    near = best[(t[best] >= 0.1) & (t[best] <= 10.0)]
    if len(near):
        best = near
    return _fixed_slope_fit(t[best], a[best], -0.5, 1.0)


def read_bias_instability(
    taus: np.ndarray, adev: np.ndarray, max_tau_s: float | None = None
) -> float:
    """Bias instability B in rad/s: minimum of the Allan deviation / 0.664 (IEEE 952 floor).

    `max_tau_s` drops longer taus (their estimates rest on few clusters and scatter low).
    `taus` in s, `adev` in rad/s (one axis).
    """
    t, a = _check(taus, adev)
    if max_tau_s is not None:
        a = a[t <= max_tau_s]
        if len(a) == 0:
            raise ValueError(f"no tau ≤ max_tau_s = {max_tau_s} s")
    return float(np.min(a) / BI_FLOOR_FACTOR)


def read_rate_random_walk(taus: np.ndarray, adev: np.ndarray, slope_tol: float = 0.05) -> float:
    """Rate random walk K in rad/s/√s: the +1/2-slope line of the Allan deviation at τ = 3 s.

    Fitted over the best-determined run (largest Σ 1/τ) of points with local slope +1/2 ±
    `slope_tol`. The tolerance is tighter than for ARW because here the neighbouring term sits at
    the short-τ end of the run, where the weights are largest. `taus` in s, `adev` in rad/s (one
    axis). Raises ValueError if there is no such run.
    """
    t, a = _check(taus, adev)
    runs = _slope_runs(t, a, 0.5, slope_tol)
    if not runs:
        raise ValueError("no region of slope +1/2 in the Allan deviation: no RRW to read")
    best = max(runs, key=lambda r: float(np.sum(1.0 / t[r])))
    return _fixed_slope_fit(t[best], a[best], 0.5, 3.0)


def fit_noise_terms(
    taus: np.ndarray,
    adev: np.ndarray,
    record_s: float,
    tau_min_s: float = 10.0,
    with_rrw: bool = False,
) -> tuple[float, float, float]:
    """(N [rad/√s], B [rad/s], K [rad/s/√s]) from the Allan variance as a sum of its terms,

        σ²(τ) = N²/τ + (0.664·B)² + K²·τ/3,

    by non-negative least squares (scipy's NNLS) over τ ≥ `tau_min_s` (below it the flicker
    floor of a real gyro, and of the model's Gauss–Markov sum, is not flat yet), each point
    weighted by its relative uncertainty, ∝ √(τ / record_s). Reading B off the minimum needs the
    ARW line to have fallen well below the floor (τ ~ 10⁴ s for a tactical FOG); the sum does not.
    `with_rrw` adds the K term (off by default: fitted where there is no rate random walk, K
    takes some of the floor). `taus` in s, `adev` in rad/s (one axis)."""
    from scipy.optimize import nnls

    t, a = _check(taus, adev)
    sel = t >= tau_min_s
    if sel.sum() < 3:
        raise ValueError(f"fewer than 3 taus ≥ {tau_min_s:g} s: the record is too short")
    t, a = t[sel], a[sel]
    cols = [1.0 / t, np.ones_like(t)] + ([t / 3.0] if with_rrw else [])
    basis = np.column_stack(cols)
    w = 1.0 / (a**2 * np.sqrt(t / record_s))
    x, _ = nnls(basis * w[:, None], a**2 * w)
    k = math.sqrt(x[2]) if with_rrw else 0.0
    return math.sqrt(x[0]), math.sqrt(x[1]) / BI_FLOOR_FACTOR, k
