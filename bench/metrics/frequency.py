"""Frequency-response measurements from a swept-sine (chirp) run.

`u` is the command and `y` the response, sampled at `fs` Hz. The closed-loop response T(f) is
the H1 estimate ΣY·U*/Σ|U|² over log-spaced bins of the records' Fourier transforms, where
the sweep excites the frequency. The loop's margins come from the open loop it implies,
L = T/(1 − T), as python-control reads them off frequency-response data.
"""

from __future__ import annotations

import itertools
import math

import control
import numpy as np
from scipy import signal


def closed_loop_response(
    u, y, fs: float, f_lo: float, f_hi: float, bins_per_decade: int = 20
) -> tuple[np.ndarray, np.ndarray]:
    """(f [Hz], T(f) complex) between f_lo and f_hi: the ratio of the Fourier transforms of the
    whole records (Tukey window), where the sweep excites the frequency, averaged over
    log-spaced bins (a sweep visits each frequency once, so Welch segments would see it in one
    segment only)."""
    u, y = np.asarray(u, float), np.asarray(y, float)
    if u.shape != y.shape or u.ndim != 1 or len(u) < 256:
        raise ValueError("u and y must be 1-D and of the same length (≥ 256 samples)")
    w = signal.windows.tukey(len(u), 0.05)
    uf = np.fft.rfft((u - u.mean()) * w)
    yf = np.fft.rfft((y - y.mean()) * w)
    f = np.fft.rfftfreq(len(u), 1.0 / fs)
    band = (f >= f_lo) & (f <= f_hi)
    if not band.any() or np.max(np.abs(uf[band])) == 0.0:
        raise ValueError("no excitation in the band: no response to measure")
    keep = band & (np.abs(uf) >= 0.1 * np.max(np.abs(uf[band])))
    edges = np.logspace(
        math.log10(f_lo), math.log10(f_hi), int(bins_per_decade * math.log10(f_hi / f_lo)) + 1
    )
    fo, to = [], []
    for lo, hi in itertools.pairwise(edges):
        sel = keep & (f >= lo) & (f < hi)
        if sel.any():
            # cross- over auto-spectrum within the bin: the H1 estimate
            fo.append(float(np.exp(np.mean(np.log(f[sel])))))
            to.append(np.sum(yf[sel] * np.conj(uf[sel])) / np.sum(np.abs(uf[sel]) ** 2))
    if len(fo) < 3:
        raise ValueError("too few excited frequencies in the band: no response to measure")
    return np.array(fo), np.array(to)


def bandwidth_hz(f: np.ndarray, t: np.ndarray, drop_db: float = -3.0) -> float:
    """First frequency where |T| falls drop_db below its low-frequency gain (nan if never)."""
    mag = 20 * np.log10(np.abs(t))
    ref = mag[0]
    below = np.nonzero(mag < ref + drop_db)[0]
    if len(below) == 0:
        return math.nan
    i = below[0]
    if i == 0:
        return float(f[0])
    # interpolate in log-frequency between the bracketing points
    m0, m1 = mag[i - 1] - ref, mag[i] - ref
    x = (drop_db - m0) / (m1 - m0)
    return float(10 ** (math.log10(f[i - 1]) + x * (math.log10(f[i]) - math.log10(f[i - 1]))))


def peak_db(t: np.ndarray) -> float:
    """The resonance peak of |T| above its low-frequency gain [dB]."""
    mag = 20 * np.log10(np.abs(t))
    return float(np.max(mag) - mag[0])


def margins(f: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    """(gain margin [dB], phase margin [deg]) of the loop L = T/(1 − T); inf where none."""
    loop = t / (1.0 - t)
    frd = control.frd(loop, 2 * np.pi * np.asarray(f))
    gm, pm, _, _ = control.stability_margins(frd)[:4]
    gm_db = 20 * math.log10(gm) if gm and math.isfinite(gm) and gm > 0 else math.inf
    return gm_db, float(pm) if pm is not None and math.isfinite(pm) else math.inf
