"""A gyro axis's dynamics from a rate-table chirp or swept-sine run (issue 7), in SI (Hz, s, rad/s).

Pure analysis. The input is the table's rate, the output one gyro axis, both at the gyro's output
rate fs. Three read-offs:

- `measure_response`: the frequency response table rate → gyro (H1 over log bins, reusing
  `bench.metrics.frequency.closed_loop_response`), with its −3 dB `bandwidth_hz` and the
  low-frequency group delay `total_delay_s`. Both describe the whole chain, not the bandwidth
  filter alone: the chain's −3 dB point lies below the filter's (the latency's linear
  interpolation and the sensor's integration over each output interval roll off too), and its
  delay adds the filter's group delay and half an output interval to the latency.
- `fit_fog_dynamics`: the structure of `plant_sim.fog.FogModel` fitted to that response, giving
  the filter's bandwidth and order and the pure latency, convertible back to `FogParams`.
- `fit_arx`: a discrete ARX(na, nb, nk) model fitted in the time domain, as the thesis fitted an
  ARMAX model to a 1 Hz → 1 kHz chirp; ARX is the least-squares special case (white equation
  error), unbiased enough here because the gyro's noise is far below the table's excitation.

The chain model (`model_response`), per output sample at T = 1/fs:

    G(ω) = dc_gain · I(ω) · H(e^{jωT}) · ((1 − f) + f·e^{−jωT}) · e^{−jωmT}

with I(ω) = (1 − e^{−jωT})/(jωT) the mean over the output interval that the gyro senses of the
instantaneous rate the table reports (omitted when the input already is that mean), H the
discrete Butterworth of `design_bandwidth_filter`, and latency·fs = m + f split as the FOG model
splits it. The interpolation is kept rather than replaced by e^{−jωfT}: at fs = 5 kHz and the
default 1.3 ms (f = 0.5) it costs 0.33 dB at 440 Hz and has a zero at Nyquist, which a pure delay
would put into the fitted bandwidth instead.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq, least_squares
from scipy.signal import freqz, lfilter, windows

from bench.metrics.frequency import bandwidth_hz as _bandwidth_from_points
from bench.metrics.frequency import closed_loop_response
from plant_sim.fog import FogParams, design_bandwidth_filter, zoh_end_ba

HALF_POWER_DB: float = 10.0 * math.log10(0.5)
"""−3.01 dB: the point `design_bandwidth_filter` places at `bandwidth_hz`."""
_MIN_RELATIVE_EXCITATION = 1e-3


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """Response at frequencies `f_hz` [Hz]: linear `gain`, unwrapped `phase_rad`, complex `h`."""

    f_hz: np.ndarray
    gain: np.ndarray
    phase_rad: np.ndarray
    h: np.ndarray

    @classmethod
    def from_complex(cls, f_hz, h, delay_s: float = 0.0) -> FrequencyResponse:
        """Build from complex values. The phase is unwrapped after removing `delay_s` [s] of
        pure delay (then put back), so a delay that turns the phase by more than π between
        adjacent bins still unwraps correctly when `delay_s` is close to it."""
        f, h = np.asarray(f_hz, float), np.asarray(h, complex)
        w = 2.0 * math.pi * f
        phase = np.unwrap(np.angle(h * np.exp(1j * w * delay_s))) - w * delay_s
        return cls(f, np.abs(h), phase, h)


def _check_band(fs: float, f_lo: float, f_hi: float) -> None:
    if not (math.isfinite(fs) and fs > 0.0):
        raise ValueError(f"fs must be a finite rate > 0 Hz, got {fs!r}")
    if not (0.0 < f_lo < f_hi <= 0.5 * fs):
        raise ValueError(
            f"the band {f_lo:g}–{f_hi:g} Hz must satisfy 0 < f_lo < f_hi ≤ fs/2 = {0.5 * fs:g} Hz"
        )


def _binned_response(
    u: np.ndarray, y: np.ndarray, fs: float, f_lo: float, f_hi: float, bins_per_decade: int
) -> tuple[np.ndarray, np.ndarray]:
    # closed_loop_response keeps only lines within 10× of the band's strongest input line; a log
    # chirp's |U(f)| falls as f^(−1/2), so each call gets at most a decade (a 3.2× fall)
    n = max(1, math.ceil(math.log10(f_hi / f_lo) - 1e-9))
    edges = f_lo * (f_hi / f_lo) ** (np.arange(n + 1) / n)
    # closed_loop_response only refuses a band with no input at all; leakage from a sweep that
    # ends elsewhere would pass, so a part of the band far weaker than the rest fails (same window)
    spectrum = np.abs(np.fft.rfft((u - u.mean()) * windows.tukey(len(u), 0.05)))
    lines = np.fft.rfftfreq(len(u), 1.0 / fs)
    peaks = [
        float(np.max(spectrum[(lines >= lo) & (lines < hi)], initial=0.0))
        for lo, hi in itertools.pairwise(edges)
    ]
    freqs, hs = [], []
    for lo, hi, peak in zip(edges[:-1], edges[1:], peaks, strict=True):
        if peak < _MIN_RELATIVE_EXCITATION * max(peaks):
            raise ValueError(
                f"no excitation between {lo:g} and {hi:g} Hz (input {peak / max(peaks):.1e} of "
                f"its peak in the band): the sweep must cover {f_lo:g}–{f_hi:g} Hz"
            )
        try:
            f, h = closed_loop_response(u, y, fs, lo, hi, bins_per_decade)
        except ValueError as exc:
            raise ValueError(
                f"between {lo:g} and {hi:g} Hz: {exc} (the sweep must cover {f_lo:g}–{f_hi:g} Hz)"
            ) from exc
        freqs.append(f)
        hs.append(h)
    return np.concatenate(freqs), np.concatenate(hs)


def measure_response(
    table_rate,
    gyro_rate,
    fs: float,
    f_lo: float,
    f_hi: float,
    bins_per_decade: int = 20,
) -> FrequencyResponse:
    """Frequency response from the table rate [rad/s] to one gyro axis [rad/s] (1-D, same
    length, sampled together at fs [Hz]) between f_lo and f_hi [Hz].

    Each bin averages the complex response over its Fourier lines, so a delay τ that turns the
    phase across a bin shrinks the bin's gain (−2 dB at 2 kHz for τ = 1.7 ms at 20 bins per
    decade). The records are therefore measured twice: once to read the delay, then with the gyro
    record advanced by that delay in whole samples, which is put back exactly afterwards.
    """
    u, y = np.asarray(table_rate, float), np.asarray(gyro_rate, float)
    if u.ndim != 1 or y.ndim != 1:
        raise ValueError(
            f"table_rate and gyro_rate must be 1-D (one gyro axis, e.g. out[:, 2]); "
            f"got shapes {u.shape} and {y.shape}"
        )
    if len(u) != len(y):
        raise ValueError(f"table_rate and gyro_rate differ in length: {len(u)} vs {len(y)}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError("table_rate and gyro_rate must be finite")
    _check_band(fs, f_lo, f_hi)
    if len(u) < 256:
        raise ValueError(f"need at least 256 samples, got {len(u)}")
    if np.ptp(u) <= 1e-12 * max(1.0, float(np.max(np.abs(u)))):
        raise ValueError("the table rate is constant: no excitation (run a chirp or a sine)")
    f, h = _binned_response(u, y, fs, f_lo, f_hi, bins_per_decade)
    shift = round(total_delay_s(FrequencyResponse.from_complex(f, h)) * fs)
    if not 0 < shift < len(u) // 4:
        return FrequencyResponse.from_complex(f, h)
    f, h = _binned_response(u[:-shift], y[shift:], fs, f_lo, f_hi, bins_per_decade)
    return FrequencyResponse.from_complex(f, h * np.exp(-2j * math.pi * f * shift / fs), shift / fs)


def bandwidth_hz(resp: FrequencyResponse) -> float:
    """The whole chain's half-power (−3.01 dB) frequency [Hz] relative to the lowest bin; nan if
    the gain never falls that far in the measured band."""
    return _bandwidth_from_points(resp.f_hz, resp.h, drop_db=HALF_POWER_DB)


def total_delay_s(
    resp: FrequencyResponse, f_max_hz: float | None = None, flat_db: float = 0.5
) -> float:
    """Low-frequency group delay −dφ/dω [s] of the whole chain: pure latency plus the filter's
    group delay plus, for a gyro integrating over its output interval, half that interval.

    A straight line of phase against ω, fitted over the bins from the lowest one up to the first
    whose gain leaves ±flat_db of the lowest bin's (and up to f_max_hz [Hz] if given), where the
    filters' group delay is still close to its DC value: an order-2 filter's rises towards its
    corner, so at 0.5 dB the line reads up to ~2 % above the DC group delay (0.1 dB: ~0.6 %).
    """
    gain_db = 20.0 * np.log10(resp.gain / resp.gain[0])
    outside = np.abs(gain_db) > flat_db
    if f_max_hz is not None:
        outside |= resp.f_hz > f_max_hz
    n = int(np.argmax(outside)) if outside.any() else len(outside)
    if n < 3:
        raise ValueError(
            f"only {n} bin(s) within {flat_db:g} dB of the lowest one: measure from lower "
            f"frequencies to read the delay"
        )
    slope, _ = np.polyfit(2.0 * math.pi * resp.f_hz[:n], resp.phase_rad[:n], 1)
    return float(-slope)


def model_response(
    f_hz,
    fs: float,
    bandwidth_hz: float,
    order: int,
    latency_s: float,
    dc_gain: float = 1.0,
    integrating: bool = True,
) -> np.ndarray:
    """Complex response at f_hz [Hz] of the FOG model's chain at output rate fs [Hz] (see the
    module doc); `integrating`: the input is the instantaneous rate, not the interval mean."""
    f = np.asarray(f_hz, float)
    w = 2.0 * math.pi * f / fs
    b, a = design_bandwidth_filter(bandwidth_hz, order, fs)
    _, h = freqz(b, a, worN=w)
    samples = latency_s * fs
    whole = math.floor(samples + 1e-9)
    frac = max(samples - whole, 0.0)
    z1 = np.exp(-1j * w)
    h = dc_gain * h * ((1.0 - frac) + frac * z1) * np.exp(-1j * w * whole)
    if integrating:
        safe = np.where(w == 0.0, 1.0, w)
        h = h * np.where(w == 0.0, 1.0, (1.0 - z1) / (1j * safe))
    return h


@dataclass(frozen=True)
class DynamicsFit:
    """The FOG model's dynamics fitted to a measured response: filter `order` and −3 dB
    `bandwidth_hz` [Hz] at the output rate, pure `latency_s` [s], `dc_gain` (1 + the axis's
    scale-factor error; plateaus measure that better, see `bench.scale_factor`), and the rms
    misfit over the fitted bins in gain [dB] and phase [deg] of the `FogParams` it turns into."""

    order: int
    bandwidth_hz: float
    latency_s: float
    dc_gain: float
    rms_error_db: float
    rms_error_deg: float

    def to_fog_params(self, base: FogParams) -> FogParams:
        """`base` with this fit's bandwidth, filter order and latency."""
        return replace(
            base,
            bandwidth_hz=self.bandwidth_hz,
            filter_order=self.order,
            latency_s=self.latency_s,
        )


def _filter_delay_s(bandwidth: float, order: int, fs: float) -> float:
    b, a = design_bandwidth_filter(bandwidth, order, fs)
    w = 1e-4
    _, h = freqz(b, a, worN=[w])
    return float(-np.angle(h[0]) / w / fs)


def _corner_gain(order: int, corner_rad_s: float, fs: float, f_hz: float) -> float:
    b, a = zoh_end_ba(order, corner_rad_s, 1.0 / fs)
    _, h = freqz(b, a, worN=[2.0 * math.pi * f_hz / fs])
    return float(abs(h[0]))


def _bandwidth_of_corner(order: int, corner_rad_s: float, fs: float) -> float:
    """The `bandwidth_hz` for which `design_bandwidth_filter` yields this prototype corner."""
    nyquist = 0.5 * fs
    g_nyq = _corner_gain(order, corner_rad_s, fs, nyquist)
    if g_nyq >= 1.0:
        return math.inf
    if g_nyq >= math.sqrt(0.5):
        return nyquist / (1.0 / g_nyq**2 - 1.0) ** (1.0 / (2 * order))
    return brentq(
        lambda f: _corner_gain(order, corner_rad_s, fs, f) - math.sqrt(0.5),
        1e-9 * nyquist,
        nyquist,
        xtol=1e-12,
    )


def _fit_order(
    resp: FrequencyResponse, fs: float, order: int, integrating: bool, delay: float, bw0: float
) -> tuple[float, DynamicsFit]:
    f, h = resp.f_hz, resp.h
    w = 2.0 * math.pi * f / fs
    z1 = np.exp(-1j * w)
    sense = (1.0 - z1) / (1j * w) if integrating else np.ones_like(z1)

    # parametrized by the prototype corner, as design_bandwidth_filter solves for it (it costs
    # ~10 ms a call), then mapped back to bandwidth_hz
    def residual(x: np.ndarray) -> np.ndarray:
        b, a = zoh_end_ba(order, math.exp(x[0]), 1.0 / fs)
        _, hf = freqz(b, a, worN=w)
        samples = x[1] * fs
        whole = math.floor(samples + 1e-9)
        frac = max(samples - whole, 0.0)
        g = x[2] * sense * hf * ((1.0 - frac) + frac * z1) * np.exp(-1j * w * whole)
        e = g / h - 1.0
        return np.concatenate([e.real, e.imag])

    lat0 = delay - (0.5 / fs if integrating else 0.0) - _filter_delay_s(bw0, order, fs)
    gain0 = float(np.sign(h[0].real) * resp.gain[0])
    lo = [math.log(2.0 * math.pi * f[0] / 10.0), 0.0, -np.inf]
    hi = [math.log(2.0 * math.pi * 10.0 * fs), max(2.0 * delay, 10.0 / fs), np.inf]
    # one start, from the chain's −3 dB point (below the filter's) and delay: on the tests'
    # gyros, starts half a sample either side of it reached the same minimum
    x0 = [math.log(2.0 * math.pi * bw0), min(max(lat0, 0.0), 0.999 * hi[1]), gain0]
    best = least_squares(residual, x0, bounds=(lo, hi), x_scale="jac", xtol=1e-12)
    bw = _bandwidth_of_corner(order, math.exp(best.x[0]), fs)
    lat, gain = float(best.x[1]), float(best.x[2])
    ratio = model_response(f, fs, bw, order, lat, gain, integrating) / h
    fit = DynamicsFit(
        order,
        bw,
        lat,
        gain,
        float(np.sqrt(np.mean((20.0 * np.log10(np.abs(ratio))) ** 2))),
        float(np.degrees(np.sqrt(np.mean(np.angle(ratio) ** 2)))),
    )
    return float(best.cost), fit


def fit_fog_dynamics(
    resp: FrequencyResponse,
    fs: float,
    orders: Sequence[int] = (1, 2),
    integrating: bool = True,
) -> DynamicsFit:
    """Fit `model_response` (bandwidth, latency, DC gain) to every bin of `resp`, measured at the
    gyro's output rate fs [Hz], by least squares on the complex relative error G/H − 1, for each
    filter order in `orders`; return the order with the lower residual.

    The residuals compare like for like: every order has the same three free parameters and the
    Butterworth shape has no damping to tune, so neither order can absorb the other's shape and
    the lower sum of squares is the better structure, with no penalty term needed.
    `integrating`: the table rate is instantaneous (as `RateTable.run` reports it), not the mean
    over each output interval (as a differenced encoder angle would be).
    """
    if not (math.isfinite(fs) and fs > 0.0):
        raise ValueError(f"fs must be a finite rate > 0 Hz, got {fs!r}")
    if len(resp.f_hz) < 4:
        raise ValueError(f"need at least 4 bins to fit 3 parameters, got {len(resp.f_hz)}")
    if resp.f_hz[-1] > 0.5 * fs or resp.f_hz[0] <= 0.0:
        raise ValueError(
            f"the response spans {resp.f_hz[0]:g}–{resp.f_hz[-1]:g} Hz, outside (0, fs/2 = "
            f"{0.5 * fs:g} Hz]: was it measured at this output rate?"
        )
    if not orders or any(o not in (1, 2) for o in orders):
        raise ValueError(f"orders must be drawn from (1, 2), got {tuple(orders)!r}")
    delay = total_delay_s(resp)
    bw0 = bandwidth_hz(resp)
    bw0 = float(resp.f_hz[-1]) if math.isnan(bw0) else bw0
    fits = [_fit_order(resp, fs, o, integrating, delay, bw0) for o in orders]
    return min(fits, key=lambda cf: cf[0])[1]


@dataclass(frozen=True, eq=False)
class ArxFit:
    """A(q)·y = B(q)·u + c + e in the backward shift q⁻¹: `a` = [1, a1 … a_na], `b` = nk zeros
    then b1 … b_nb (both for `scipy.signal.lfilter`), `offset` the constant c that takes up the
    gyro's bias (c = bias·A(1)). The fit percentages are 100·(1 − ‖y − ŷ‖/‖y − ȳ‖) for the
    one-step prediction and for the free-run simulation from u alone (nan if A is unstable)."""

    a: np.ndarray
    b: np.ndarray
    offset: float
    one_step_fit_pct: float
    simulation_fit_pct: float

    def response(self, f_hz, fs: float) -> FrequencyResponse:
        """B/A at frequencies f_hz [Hz] for sampling rate fs [Hz]."""
        f = np.asarray(f_hz, float)
        _, h = freqz(self.b, self.a, worN=2.0 * math.pi * f / fs)
        return FrequencyResponse.from_complex(f, h)


def fit_arx(u, y, na: int, nb: int, nk: int) -> ArxFit:
    """Least-squares ARX(na, nb, nk) from input u to output y (1-D, same length, same sampling):
    y_t + a1·y_{t−1} + … + a_na·y_{t−na} = b1·u_{t−nk} + … + b_nb·u_{t−nk−nb+1} + c."""
    u, y = np.asarray(u, float), np.asarray(y, float)
    if u.ndim != 1 or u.shape != y.shape:
        raise ValueError(f"u and y must be 1-D and of one length, got {u.shape} and {y.shape}")
    if na < 0 or nb < 1 or nk < 0:
        raise ValueError(f"need na ≥ 0, nb ≥ 1, nk ≥ 0; got {na}, {nb}, {nk}")
    start = max(na, nk + nb - 1)
    if len(u) - start < 10 * (na + nb + 1):
        raise ValueError(f"{len(u)} samples are too few for ARX({na}, {nb}, {nk})")
    if np.ptp(u) == 0.0:
        raise ValueError("u is constant: no excitation to fit an ARX model to")
    n = len(y)
    cols = [-y[start - i : n - i] for i in range(1, na + 1)]
    cols += [u[start - nk - j : n - nk - j] for j in range(nb)]
    phi = np.column_stack([*cols, np.ones(n - start)])
    theta, *_ = np.linalg.lstsq(phi, y[start:], rcond=None)
    a = np.concatenate([[1.0], theta[:na]])
    b = np.concatenate([np.zeros(nk), theta[na:-1]])
    c = float(theta[-1])
    ref = y[start:]
    spread = np.linalg.norm(ref - ref.mean())

    def fit_pct(y_hat: np.ndarray) -> float:
        return float(100.0 * (1.0 - np.linalg.norm(ref - y_hat) / spread))

    sim = math.nan
    if na == 0 or bool(np.all(np.abs(np.roots(a)) < 1.0)):
        sim = fit_pct((lfilter(b, a, u) + lfilter([c], a, np.ones(n)))[start:])
    return ArxFit(a, b, c, fit_pct(phi @ theta), sim)


__all__ = [
    "HALF_POWER_DB",
    "ArxFit",
    "DynamicsFit",
    "FrequencyResponse",
    "bandwidth_hz",
    "fit_arx",
    "fit_fog_dynamics",
    "measure_response",
    "model_response",
    "total_delay_s",
]
