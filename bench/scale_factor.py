"""Scale factor and bias of a gyro axis from rate-table plateaus (IEEE Std 952 style).

Pure analysis: the mean gyro output on each plateau against the table's rate, fitted by least
squares as output = K·ω + B. Reported: K and B with their standard errors, the scale factor
error (K − 1) in ppm, the nonlinearity (largest residual over the full-scale output, ppm) and
the asymmetry (K fitted on positive rates against K on negative ones, over the mean K, ppm).
Units: rad/s in, rad/s out; ppm = 1e-6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PPM = 1e-6


@dataclass(frozen=True)
class ScaleFactorFit:
    scale_factor: float
    scale_factor_sigma: float
    bias_rad_s: float
    bias_sigma_rad_s: float
    scale_factor_error_ppm: float
    nonlinearity_ppm: float
    asymmetry_ppm: float
    residuals_rad_s: tuple[float, ...]


def plateau_means(t, output, windows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(table rates, mean outputs, standard errors of those means) over each (start, end, rate)
    window [s, s, rad/s]."""
    t, output = np.asarray(t, float), np.asarray(output, float)
    rates, means, sems = [], [], []
    for start, end, rate in windows:
        sel = (t >= start) & (t < end)
        if sel.sum() < 2:
            raise ValueError(f"the plateau {start:g}–{end:g} s holds fewer than 2 samples")
        x = output[sel]
        rates.append(rate)
        means.append(float(x.mean()))
        sems.append(float(x.std(ddof=1) / math.sqrt(len(x))))
    return np.array(rates), np.array(means), np.array(sems)


def _fit(rates: np.ndarray, means: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.column_stack([rates, np.ones_like(rates)])
    coef, *_ = np.linalg.lstsq(a, means, rcond=None)
    resid = means - a @ coef
    dof = max(1, len(rates) - 2)
    cov = np.linalg.pinv(a.T @ a) * float(resid @ resid) / dof
    return coef, np.sqrt(np.diag(cov)), resid


def fit_scale_factor(rates, means) -> ScaleFactorFit:
    """The least-squares fit over the plateaus (at least three distinct rates)."""
    rates, means = np.asarray(rates, float), np.asarray(means, float)
    if len(np.unique(rates)) < 3:
        raise ValueError("a scale-factor fit needs plateaus at three or more distinct rates")
    (k, b), (sk, sb), resid = _fit(rates, means)
    full_scale = float(np.max(np.abs(means - b)))
    nonlin = float(np.max(np.abs(resid)) / full_scale / PPM) if full_scale else math.nan
    pos, neg = rates > 0, rates < 0
    asym = math.nan
    if pos.sum() >= 1 and neg.sum() >= 1:
        # each side's slope through the output at rest (the zero-rate plateau if there is one,
        # else the fitted bias): the joint fit would fold the asymmetry into its bias
        zero = rates == 0
        ref = float(means[zero].mean()) if zero.any() else float(b)
        kp = float(np.sum((means[pos] - ref) * rates[pos]) / np.sum(rates[pos] ** 2))
        kn = float(np.sum((means[neg] - ref) * rates[neg]) / np.sum(rates[neg] ** 2))
        asym = (kp - kn) / ((kp + kn) / 2) / PPM
    return ScaleFactorFit(
        float(k),
        float(sk),
        float(b),
        float(sb),
        (float(k) - 1.0) / PPM,
        nonlin,
        asym,
        tuple(float(r) for r in resid),
    )
