"""Error models of the camera-body inertial sensor: a 3-axis fiber-optic gyro (FOG), its
accelerometer triad and its temperature reading. SI units throughout (rad, rad/s, s, m/s², °C);
datasheet units (°/√h, °/h, ppm, mrad, µrad, mg, µg/√Hz) appear only in the `from_*` converters
and `from_datasheet` constructors. No I/O; every random number comes from a seeded PCG64.

Gyro chain, per output sample k at `rate_hz` (dt = 1/rate_hz), sensor frame:

    ω_k   mean true inertial rate over (t_{k-1}, t_k]  (the plant adds Earth rate if it wants it:
          `earth_rate_ned` / `earth_rate_enu` give it in a local-level frame)
    u_k = diag(1 + s) · (I + M) · ω_k                  scale-factor error s, misalignment M
    v_k = u_k + b + β_k + w_k + r_k                    bias, bias instability, ARW, RRW
    y_k = H(z) v_k                                     bandwidth filter
    p_k = (1 - f) y_k + f y_{k-1}                      fractional part f of the latency
    c_k = ⌊(Σ p·dt) / q⌋,  o_k = (c_k - c_{k-1})·q/dt  angle quantization with residual carry
    out_k = o_{k-m}                                    integer part m of the latency (zeros first)

Bias instability (IEEE Std 952 "flicker" floor). A single first-order Gauss–Markov (GM) process
has an Allan-deviation hump, not a floor. Equal-variance GM processes whose correlation times
T_i are log-spaced with ratio r sum to a one-sided PSD ≈ s²/(f·ln r) between 1/(2π T_max) and
1/(2π T_min), i.e. flicker rate noise. IEEE 952 writes that floor as σ = B·√(2 ln 2/π) = 0.664 B
(one-sided PSD B²/(π f)), hence each process gets

    s² = κ · B² · ln(r) / π

The calibration constant κ makes the analytic Allan deviation of the finite sum equal 0.664 B
(geometric mean over the two decades around √(T_min·T_max)); it is computed at construction and
is 1.002 for the defaults (T = 1 s … 10⁶ s, two per decade, 13 processes), whose floor is flat
within 0.3 % from 100 s to 10⁴ s and within 1.2 % from 30 s to 10⁵ s. Below ~T_min the floor
falls off as √τ (hidden under ARW in any real unit), above ~T_max as 1/√τ. Each process starts
from its stationary distribution, so the slow ones also act as a random turn-on bias.

Bandwidth filter. A continuous Butterworth prototype (order 1 or 2) is discretized exactly
(zero-order hold on the mean rate, state read at the end of the interval, i.e. poles at e^{sT});
its corner is solved so that the DISCRETE response at the output rate is −3 dB at `bandwidth_hz`.
Near Nyquist that corner lies below `bandwidth_hz` (276 Hz for order 1 at 1 kHz); at rates ≫ the
bandwidth it tends to it. If `bandwidth_hz` ≥ rate_hz/2 the discrete gain at Nyquist is matched to
the prototype's instead, so the filter varies continuously with the output rate.

Latency is applied as a linear interpolation for the fractional part (exact for a piecewise-
constant rate) before the quantizer and as a sample delay after it, so outputs stay multiples of
q/dt. Quantum: KVH does not publish one; the default q = 0.1 µrad of accumulated angle keeps the
quantization noise (0.41·q/dt rms = 4·10⁻⁵ rad/s at 1 kHz) below the ARW noise per sample
(N·√fs = 1.1·10⁻⁴ rad/s). Counts are exact up to 2⁵³ quanta (9·10⁸ rad at the default q).

Noise is pre-drawn 512 samples at a time (one refill costs ≈0.5 ms at the defaults, ≈1 µs per
sample amortized), so a single `sample()` call is a few µs with a refill spike every 512 calls.
`FogModel.sample` and `sample_block` give bit-identical results: the noise is drawn in fixed
blocks independent of the call pattern, and both paths do the same IEEE operations in the same
order (the block path's filter is `scipy.signal.lfilter`, whose direct-form-II-transposed order
the per-sample path reproduces).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq
from scipy.signal import lfilter

from protocols.units import RAD_PER_DEG, SECONDS_PER_HOUR, STANDARD_GRAVITY

PPM: float = 1e-6
"""Parts per million, dimensionless (datasheet scale-factor errors)."""
MRAD: float = 1e-3
"""mrad → rad (datasheet misalignments)."""
URAD: float = 1e-6
"""µrad → rad (angle quanta)."""
EARTH_RATE_RAD_S: float = 7.2921150e-5
"""WGS-84 Earth rotation rate, rad/s (inertial frame)."""

_SQRT_SECONDS_PER_HOUR = math.sqrt(SECONDS_PER_HOUR)
_BI_FLOOR = math.sqrt(2.0 * math.log(2.0) / math.pi)
_BLOCK = 512

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


def arw_from_deg_per_sqrt_h(value: float) -> float:
    """Angle random walk °/√h → rad/√s."""
    return value * RAD_PER_DEG / _SQRT_SECONDS_PER_HOUR


def arw_to_deg_per_sqrt_h(value: float) -> float:
    """Angle random walk rad/√s → °/√h."""
    return value / RAD_PER_DEG * _SQRT_SECONDS_PER_HOUR


def rate_from_deg_per_h(value: float) -> float:
    """Rate (bias, bias instability) °/h → rad/s."""
    return value * RAD_PER_DEG / SECONDS_PER_HOUR


def rate_to_deg_per_h(value: float) -> float:
    """Rate (bias, bias instability) rad/s → °/h."""
    return value / RAD_PER_DEG * SECONDS_PER_HOUR


def rrw_from_deg_per_h_sqrt_h(value: float) -> float:
    """Rate random walk °/h/√h → rad/s/√s."""
    return value * RAD_PER_DEG / (SECONDS_PER_HOUR * _SQRT_SECONDS_PER_HOUR)


def rrw_to_deg_per_h_sqrt_h(value: float) -> float:
    """Rate random walk rad/s/√s → °/h/√h."""
    return value / RAD_PER_DEG * (SECONDS_PER_HOUR * _SQRT_SECONDS_PER_HOUR)


def earth_rate_ned(latitude_rad: float) -> np.ndarray:
    """Earth rate (3,) in rad/s in a local North-East-Down frame at geodetic latitude (rad)."""
    return EARTH_RATE_RAD_S * np.array([math.cos(latitude_rad), 0.0, -math.sin(latitude_rad)])


def earth_rate_enu(latitude_rad: float) -> np.ndarray:
    """Earth rate (3,) in rad/s in a local East-North-Up frame at geodetic latitude (rad)."""
    return EARTH_RATE_RAD_S * np.array([0.0, math.cos(latitude_rad), math.sin(latitude_rad)])


@dataclass(frozen=True)
class TemperatureParams:
    """Reported sensor temperature: `start_c` at power-on, rising by `rise_c` (°C) with a
    first-order warm-up of time constant `time_constant_s` (s). rise_c = 0 keeps it constant."""

    start_c: float = 25.0
    rise_c: float = 0.0
    time_constant_s: float = 1800.0

    def __post_init__(self) -> None:
        for name in ("start_c", "rise_c", "time_constant_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"temperature.{name} must be a finite number, got {v!r}")
        if not self.time_constant_s > 0.0:
            raise ValueError(f"temperature.time_constant_s must be > 0, got {self.time_constant_s}")

    def at(self, t_s: float) -> float:
        """Temperature in °C at t_s seconds after power-on."""
        if self.rise_c == 0.0:
            return self.start_c
        return self.start_c + self.rise_c * -math.expm1(-t_s / self.time_constant_s)


def _vec3(value: object, name: str) -> Vec3:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _mat3(value: object, name: str) -> Mat3:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite 3×3 matrix, got {value!r}")
    return (_vec3(arr[0], name), _vec3(arr[1], name), _vec3(arr[2], name))


_DSP1750_MISALIGNMENT_MRAD: Mat3 = (
    (0.0, 0.08, -0.12),
    (-0.05, 0.0, 0.10),
    (0.11, -0.07, 0.0),
)


@dataclass(frozen=True)
class FogParams:
    """Gyro error terms in SI, per sensor axis. Defaults: a tactical FOG of the KVH DSP-1750 class
    (ARW 0.012 °/√h, bias instability 0.05 °/h, 440 Hz bandwidth, 1.3 ms latency); bias, scale
    factor and misalignment are plausible per-unit values within its class, not a datasheet.

    Every term has an "off" value: 0 (or zeros) for the noise, bias, scale-factor, misalignment
    and latency terms, None for `bandwidth_hz` and `quantum_rad`. `ideal()` sets them all.
    """

    arw_rad_sqrt_s: float = arw_from_deg_per_sqrt_h(0.012)
    """Angle random walk N, rad/√s: white rate noise of σ = N·√rate_hz per sample."""
    bias_instability_rad_s: float = rate_from_deg_per_h(0.05)
    """IEEE 952 bias instability B, rad/s: the Allan floor is 0.664·B."""
    bi_correlation_times_s: tuple[float, float] = (1.0, 1.0e6)
    """Shortest and longest Gauss–Markov correlation time of the flicker approximation, s."""
    bi_processes_per_decade: int = 2
    rrw_rad_s_sqrt_s: float = 0.0
    """Rate random walk K, rad/s/√s (Allan slope +1/2, σ(3 s) = K). Not specified for the class."""
    bias_rad_s: Vec3 = (
        rate_from_deg_per_h(0.5),
        rate_from_deg_per_h(-0.4),
        rate_from_deg_per_h(0.3),
    )
    """Constant (turn-on) bias per axis, rad/s."""
    scale_factor_error: Vec3 = (30.0 * PPM, -25.0 * PPM, 40.0 * PPM)
    """Scale-factor error per axis, dimensionless (output = (1 + s)·input)."""
    misalignment_rad: Mat3 = tuple(  # type: ignore[assignment]
        tuple(v * MRAD for v in row) for row in _DSP1750_MISALIGNMENT_MRAD
    )
    """Small-angle misalignment M (zero diagonal), rad: axis i senses ω_i + Σ_j M_ij ω_j."""
    bandwidth_hz: float | None = 440.0
    """−3 dB frequency of the bandwidth filter at the output rate, Hz; None: no filter."""
    filter_order: int = 1
    quantum_rad: float | None = 0.1 * URAD
    """Quantum of the accumulated angle, rad; None: no quantization."""
    quantization_carry: bool = True
    """False quantizes each sample's increment on its own (for comparison: it drifts)."""
    latency_s: float = 1.3e-3
    """Output delay, s (integer + fractional samples at the output rate)."""
    temperature: TemperatureParams = field(default_factory=TemperatureParams)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "bias_rad_s", _vec3(self.bias_rad_s, "bias_rad_s"))
        set_(self, "scale_factor_error", _vec3(self.scale_factor_error, "scale_factor_error"))
        set_(self, "misalignment_rad", _mat3(self.misalignment_rad, "misalignment_rad"))
        if any(self.misalignment_rad[i][i] != 0.0 for i in range(3)):
            raise ValueError("misalignment_rad must have a zero diagonal (scale factor is apart)")
        for name in ("arw_rad_sqrt_s", "bias_instability_rad_s", "rrw_rad_s_sqrt_s", "latency_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and ≥ 0, got {value!r}")
        t_min, t_max = self.bi_correlation_times_s
        if not (t_min > 0.0 and t_max / t_min >= 100.0):
            raise ValueError("bi_correlation_times_s must be (T_min > 0, T_max ≥ 100·T_min)")
        if not 1 <= self.bi_processes_per_decade <= 20:
            raise ValueError("bi_processes_per_decade must be 1…20 (one GM process each)")
        if self.bandwidth_hz is not None and not self.bandwidth_hz > 0.0:
            raise ValueError(f"bandwidth_hz must be > 0 or None, got {self.bandwidth_hz!r}")
        if self.filter_order not in (1, 2):
            raise ValueError(f"filter_order must be 1 or 2, got {self.filter_order!r}")
        if self.quantum_rad is not None and not self.quantum_rad > 0.0:
            raise ValueError(f"quantum_rad must be > 0 or None, got {self.quantum_rad!r}")

    @classmethod
    def ideal(cls) -> FogParams:
        """Every error term off: the model's output equals its input, sample by sample."""
        return cls(
            arw_rad_sqrt_s=0.0,
            bias_instability_rad_s=0.0,
            rrw_rad_s_sqrt_s=0.0,
            bias_rad_s=(0.0, 0.0, 0.0),
            scale_factor_error=(0.0, 0.0, 0.0),
            misalignment_rad=((0.0,) * 3,) * 3,  # type: ignore[arg-type]
            bandwidth_hz=None,
            quantum_rad=None,
            latency_s=0.0,
        )

    @classmethod
    def from_datasheet(
        cls,
        *,
        arw_deg_sqrt_h: float,
        bias_instability_deg_h: float,
        rrw_deg_h_sqrt_h: float = 0.0,
        bias_deg_h: Vec3 = (0.0, 0.0, 0.0),
        scale_factor_ppm: Vec3 = (0.0, 0.0, 0.0),
        misalignment_mrad: Mat3 = ((0.0,) * 3,) * 3,  # type: ignore[assignment]
        bandwidth_hz: float | None = 440.0,
        filter_order: int = 1,
        quantum_urad: float | None = 0.1,
        latency_s: float = 1.3e-3,
    ) -> FogParams:
        """Build from datasheet units: °/√h, °/h, °/h/√h, ppm, mrad, µrad (others SI)."""
        return cls(
            arw_rad_sqrt_s=arw_from_deg_per_sqrt_h(arw_deg_sqrt_h),
            bias_instability_rad_s=rate_from_deg_per_h(bias_instability_deg_h),
            rrw_rad_s_sqrt_s=rrw_from_deg_per_h_sqrt_h(rrw_deg_h_sqrt_h),
            bias_rad_s=tuple(rate_from_deg_per_h(v) for v in bias_deg_h),  # type: ignore[arg-type]
            scale_factor_error=tuple(v * PPM for v in scale_factor_ppm),  # type: ignore[arg-type]
            misalignment_rad=np.asarray(misalignment_mrad, dtype=float) * MRAD,  # type: ignore[arg-type]
            bandwidth_hz=bandwidth_hz,
            filter_order=filter_order,
            quantum_rad=None if quantum_urad is None else quantum_urad * URAD,
            latency_s=latency_s,
        )

    def sensor_matrix(self) -> np.ndarray:
        """(3, 3) matrix diag(1 + s)·(I + M) from true rate to sensed rate (sensor frame)."""
        return np.diag(1.0 + np.array(self.scale_factor_error)) @ (
            np.eye(3) + np.array(self.misalignment_rad)
        )


def zoh_end_ba(order: int, corner_rad_s: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    if order == 1:
        a = math.exp(-corner_rad_s * dt)
        return np.array([1.0 - a, 0.0]), np.array([1.0, -a])
    w = corner_rad_s
    a_c = np.array([[0.0, 1.0], [-w * w, -math.sqrt(2.0) * w]])
    aug = np.zeros((3, 3))
    aug[:2, :2] = a_c * dt
    aug[1, 2] = w * w * dt
    e = expm(aug)
    ad, bd = e[:2, :2], e[:2, 2]
    # y_k = C s_k, s_k = Ad s_{k-1} + Bd v_k, C = [1, 0]  →  H(z) = C (I - Ad z⁻¹)⁻¹ Bd
    den = np.array([1.0, -np.trace(ad), np.linalg.det(ad)])
    num = np.array([bd[0], ad[0, 1] * bd[1] - ad[1, 1] * bd[0], 0.0])
    return num, den


def _gain(b: np.ndarray, a: np.ndarray, omega: float) -> float:
    z = np.exp(-1j * omega * np.arange(len(a)))
    return float(abs(np.dot(b, z[: len(b)]) / np.dot(a, z)))


def design_bandwidth_filter(
    bandwidth_hz: float, order: int, rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """Discrete low-pass (b, a) at `rate_hz` whose gain is −3 dB at `bandwidth_hz` (Hz).

    Exact zero-order-hold discretization of a Butterworth prototype of `order` 1 or 2 whose corner
    is solved for that discrete −3 dB point; above Nyquist the Nyquist gain of the prototype at
    `bandwidth_hz` is matched instead. DC gain is 1. b, a suit `scipy.signal.lfilter`.
    """
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order!r}")
    dt = 1.0 / rate_hz
    nyquist = 0.5 * rate_hz
    f_match = min(bandwidth_hz, nyquist)
    ratio = f_match / bandwidth_hz
    target = 1.0 / math.sqrt(1.0 + ratio ** (2 * order))
    omega = 2.0 * math.pi * f_match * dt

    def err(log_corner: float) -> float:
        b, a = zoh_end_ba(order, math.exp(log_corner), dt)
        return _gain(b, a, omega) - target

    # The order-2 gain is not monotonic in the corner near Nyquist: take the largest root (the
    # least filtering, no peaking), found by scanning down from a corner far above the band.
    w0 = 2.0 * math.pi * bandwidth_hz
    grid = np.linspace(math.log(w0 * 1e3), math.log(w0 * 1e-3), 241)
    errs = [err(g) for g in grid]
    for hi, lo, e_hi, e_lo in zip(grid[:-1], grid[1:], errs[:-1], errs[1:], strict=True):
        if e_hi >= 0.0 > e_lo:
            log_corner = brentq(err, lo, hi, xtol=1e-14, rtol=1e-15)
            return zoh_end_ba(order, math.exp(log_corner), dt)
    raise AssertionError("no corner gives the requested discrete −3 dB point")


def _unit_gm_adev(taus: np.ndarray, corr_times: np.ndarray) -> np.ndarray:
    x = taus[:, None] / corr_times[None, :]
    avar = (2.0 * corr_times / taus[:, None]) * (
        1.0 - (3.0 - 4.0 * np.exp(-x) + np.exp(-2.0 * x)) / (2.0 * x)
    )
    return np.sqrt(avar.sum(axis=1))


def bias_instability_processes(
    bias_instability_rad_s: float, corr_times_s: tuple[float, float], per_decade: int
) -> tuple[np.ndarray, np.ndarray]:
    """Correlation times (s) and stationary standard deviations (rad/s) of the Gauss–Markov
    processes whose sum has an IEEE 952 Allan floor of 0.664·`bias_instability_rad_s`."""
    t_min, t_max = corr_times_s
    decades = math.log10(t_max / t_min)
    n = max(2, round(decades * per_decade) + 1)
    corr_times = np.logspace(math.log10(t_min), math.log10(t_max), n)
    centre = math.sqrt(t_min * t_max)
    taus = np.logspace(math.log10(centre) - 1.0, math.log10(centre) + 1.0, 201)
    unit = float(np.exp(np.mean(np.log(_unit_gm_adev(taus, corr_times)))))
    sigma = bias_instability_rad_s * _BI_FLOOR / unit
    return corr_times, np.full(n, sigma)


def bias_instability_kappa(corr_times_s: tuple[float, float], per_decade: int) -> float:
    """Calibration constant κ in s² = κ·B²·ln(r)/π of `bias_instability_processes` (≈ 1)."""
    corr_times, sigma = bias_instability_processes(1.0, corr_times_s, per_decade)
    ratio = corr_times[1] / corr_times[0]
    return float(sigma[0] ** 2 / (math.log(ratio) / math.pi))


class _NoiseSource:
    """Additive rate noise (bias + bias instability + ARW + RRW), rad/s, in fixed blocks."""

    def __init__(self, params: FogParams, rate_hz: float, seed: int | None) -> None:
        self._params = params
        self._dt = 1.0 / rate_hz
        self._rate_hz = rate_hz
        self._seed = seed
        self.active = bool(
            any(params.bias_rad_s)
            or params.arw_rad_sqrt_s
            or params.bias_instability_rad_s
            or params.rrw_rad_s_sqrt_s
        )
        p = params
        if p.bias_instability_rad_s > 0.0:
            tcs, sig = bias_instability_processes(
                p.bias_instability_rad_s, p.bi_correlation_times_s, p.bi_processes_per_decade
            )
            self._phi = np.exp(-self._dt / tcs)
            self._gm_gain = sig * np.sqrt(-np.expm1(-2.0 * self._dt / tcs))
            self._gm_sigma = sig
        else:
            self._phi = np.zeros(0)
        self.reset()

    def reset(self) -> None:
        arw, bi, rrw, init = np.random.SeedSequence(self._seed).spawn(4)
        self._rng_arw = np.random.Generator(np.random.PCG64(arw))
        self._rng_bi = np.random.Generator(np.random.PCG64(bi))
        self._rng_rrw = np.random.Generator(np.random.PCG64(rrw))
        rng_init = np.random.Generator(np.random.PCG64(init))
        n = len(self._phi)
        self._gm_state = (
            self._phi[:, None] * self._gm_sigma[:, None] * rng_init.standard_normal((n, 3))
            if n
            else np.zeros((0, 3))
        )
        self._rrw_state = np.zeros(3)

    def block(self) -> np.ndarray:
        p = self._params
        out = np.empty((_BLOCK, 3))
        out[:] = np.array(p.bias_rad_s)
        if len(self._phi):
            w = self._rng_bi.standard_normal((len(self._phi), _BLOCK, 3))
            for i, phi in enumerate(self._phi):
                y, zf = lfilter(
                    [self._gm_gain[i]], [1.0, -phi], w[i], axis=0, zi=self._gm_state[i][None, :]
                )
                self._gm_state[i] = zf[0]
                out += y
        if p.arw_rad_sqrt_s > 0.0:
            sigma = p.arw_rad_sqrt_s * math.sqrt(self._rate_hz)
            out += sigma * self._rng_arw.standard_normal((_BLOCK, 3))
        if p.rrw_rad_s_sqrt_s > 0.0:
            step = p.rrw_rad_s_sqrt_s * math.sqrt(self._dt)
            walk = np.cumsum(step * self._rng_rrw.standard_normal((_BLOCK, 3)), axis=0)
            walk += self._rrw_state
            self._rrw_state = walk[-1].copy()
            out += walk
        return out


class FogModel:
    """Stateful 3-axis FOG at a fixed output rate `rate_hz` (Hz), seeded for repeatable runs.

    `sample` takes the mean true inertial rate over the last output interval (rad/s, sensor
    frame, (3,)) and returns the gyro's rate output (rad/s, (3,)); `sample_block` does the same for
    (N, 3) and is bit-identical to N calls of `sample`. Chain and design: see the module doc.
    """

    def __init__(self, params: FogParams, rate_hz: float, seed: int | None = 0) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
        self.params = params
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self._noise = _NoiseSource(params, self.rate_hz, seed)

        k = params.sensor_matrix()
        self._use_matrix = not np.array_equal(k, np.eye(3))
        self._k = k.tolist()
        self._kcols = [k[:, j].copy() for j in range(3)]

        if params.bandwidth_hz is not None:
            b, a = design_bandwidth_filter(params.bandwidth_hz, params.filter_order, self.rate_hz)
            self.filter_ba: tuple[np.ndarray, np.ndarray] | None = (b, a)
            self._b = b.tolist()
            self._a = a.tolist()
        else:
            self.filter_ba = None

        samples = params.latency_s * self.rate_hz
        whole = math.floor(samples + 1e-9)
        frac = samples - whole
        if abs(frac) < 1e-9:
            frac = 0.0
        self.latency_samples: tuple[int, float] = (whole, frac)
        self._m = whole
        self._f = frac
        self._omf = 1.0 - frac

        self._q = params.quantum_rad
        self._rq = None if self._q is None else self._q * self.rate_hz
        self._carry = params.quantization_carry
        self.reset()

    def reset(self) -> None:
        """Back to power-on: same seed, same noise, filter and delay lines at rest."""
        self._noise.reset()
        self._noise_arr = np.zeros((0, 3))
        self._noise_list: list[list[float]] | None = None
        self._pos = 0
        self._n = 0
        order = 0 if self.filter_ba is None else len(self.filter_ba[1]) - 1
        self._z = [[0.0] * 3 for _ in range(order)]
        self._yprev = [0.0, 0.0, 0.0]
        self._acc = [0.0, 0.0, 0.0]
        self._cnt = [0.0, 0.0, 0.0]
        self._line: deque[list[float]] = deque([0.0, 0.0, 0.0] for _ in range(self._m))

    @property
    def time_s(self) -> float:
        """Time of the last output sample since power-on, s."""
        return self._n * self.dt

    @property
    def temperature_c(self) -> float:
        """Sensor temperature at the last output sample, °C."""
        return self.params.temperature.at(self.time_s)

    def _next_noise(self) -> None:
        self._noise_arr = self._noise.block()
        self._noise_list = None
        self._pos = 0

    def sample(self, true_rate_rad_s: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """One output sample (3,) in rad/s from the mean true inertial rate (3,) in rad/s over
        the last output interval, sensor frame (Earth rate included if the plant models it).

        If `out` (a float64 array of shape (3,)) is given it is filled and returned.
        """
        x = (
            true_rate_rad_s.tolist()
            if isinstance(true_rate_rad_s, np.ndarray)
            else list(map(float, true_rate_rad_s))
        )
        self._n += 1
        if self._use_matrix:
            k0, k1, k2 = self._k
            x0, x1, x2 = x
            x = [
                k0[0] * x0 + k0[1] * x1 + k0[2] * x2,
                k1[0] * x0 + k1[1] * x1 + k1[2] * x2,
                k2[0] * x0 + k2[1] * x1 + k2[2] * x2,
            ]
        if self._noise.active:
            if self._pos >= len(self._noise_arr):
                self._next_noise()
            if self._noise_list is None:
                self._noise_list = self._noise_arr.tolist()
            nz = self._noise_list[self._pos]
            self._pos += 1
            x = [x[0] + nz[0], x[1] + nz[1], x[2] + nz[2]]
        if self.filter_ba is not None:
            b, a, z = self._b, self._a, self._z
            if len(z) == 1:
                b0, b1 = b
                a1 = a[1]
                z0 = z[0]
                for i in range(3):
                    v = x[i]
                    y = z0[i] + b0 * v
                    z0[i] = v * b1 - y * a1
                    x[i] = y
            else:
                b0, b1, b2 = b
                a1, a2 = a[1], a[2]
                z0, z1 = z
                for i in range(3):
                    v = x[i]
                    y = z0[i] + b0 * v
                    z0[i] = z1[i] + v * b1 - y * a1
                    z1[i] = v * b2 - y * a2
                    x[i] = y
        if self._f:
            f, omf, yp = self._f, self._omf, self._yprev
            cur = x
            x = [omf * cur[0] + f * yp[0], omf * cur[1] + f * yp[1], omf * cur[2] + f * yp[2]]
            self._yprev = cur
        q = self._q
        if q is not None:
            dt, rq = self.dt, self._rq
            if self._carry:
                acc, cnt = self._acc, self._cnt
                for i in range(3):
                    acc[i] = acc[i] + x[i] * dt
                    c = math.floor(acc[i] / q)
                    x[i] = (c - cnt[i]) * rq
                    cnt[i] = c
            else:
                x = [
                    round(x[0] * dt / q) * rq,
                    round(x[1] * dt / q) * rq,
                    round(x[2] * dt / q) * rq,
                ]
        if self._m:
            line = self._line
            line.append(x)
            x = line.popleft()
        if out is None:
            return np.array(x, dtype=float)
        out[0], out[1], out[2] = x
        return out

    def sample_block(self, true_rates: np.ndarray) -> np.ndarray:
        """(N, 3) output samples in rad/s from N mean true rates (N, 3) in rad/s, sensor frame;
        bit-identical to N calls of `sample`."""
        x = np.array(true_rates, dtype=float)
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"true_rates must have shape (N, 3), got {x.shape}")
        n = len(x)
        if n == 0:
            return x
        self._n += n
        if self._use_matrix:
            c0, c1, c2 = self._kcols
            x = x[:, 0:1] * c0 + x[:, 1:2] * c1 + x[:, 2:3] * c2
        if self._noise.active:
            x += self._take_noise(n)
        if self.filter_ba is not None:
            b, a = self.filter_ba
            x, zf = lfilter(b, a, x, axis=0, zi=np.array(self._z))
            self._z = zf.tolist()
        if self._f:
            prev = np.vstack([np.array(self._yprev)[None, :], x[:-1]])
            self._yprev = x[-1].tolist()
            x = self._omf * x + self._f * prev
        q = self._q
        if q is not None:
            if self._carry:
                inc = np.vstack([np.array(self._acc)[None, :], x * self.dt])
                acc = np.add.accumulate(inc, axis=0)
                cnt = np.floor(acc[1:] / q)
                x = np.diff(np.vstack([np.array(self._cnt)[None, :], cnt]), axis=0) * self._rq
                self._acc = acc[-1].tolist()
                self._cnt = cnt[-1].tolist()
            else:
                x = np.rint(x * self.dt / q) * self._rq
        if self._m:
            full = np.vstack([np.array(self._line, dtype=float).reshape(self._m, 3), x])
            x = full[:n]
            self._line = deque(full[n:].tolist())
        return x

    def _take_noise(self, n: int) -> np.ndarray:
        parts = []
        need = n
        while need:
            if self._pos >= len(self._noise_arr):
                self._next_noise()
            take = min(need, len(self._noise_arr) - self._pos)
            parts.append(self._noise_arr[self._pos : self._pos + take])
            self._pos += take
            need -= take
        return parts[0] if len(parts) == 1 else np.concatenate(parts)


@dataclass(frozen=True)
class AccelParams:
    """Accelerometer triad errors in SI: constant bias per axis (m/s²) and white noise density
    (m/s²/√Hz, σ = density·√rate_hz per sample, the ARW convention). Defaults are an assumption
    of the order of a tactical MEMS triad (≈1 mg bias, 0.1 mg/√Hz)."""

    bias_mps2: Vec3 = (
        0.8e-3 * STANDARD_GRAVITY,
        -0.5e-3 * STANDARD_GRAVITY,
        1.2e-3 * STANDARD_GRAVITY,
    )
    noise_density_mps2_sqrt_hz: float = 0.1e-3 * STANDARD_GRAVITY

    def __post_init__(self) -> None:
        object.__setattr__(self, "bias_mps2", _vec3(self.bias_mps2, "bias_mps2"))
        d = self.noise_density_mps2_sqrt_hz
        if not (math.isfinite(d) and d >= 0.0):
            raise ValueError(f"noise_density_mps2_sqrt_hz must be finite and ≥ 0, got {d!r}")

    @classmethod
    def ideal(cls) -> AccelParams:
        """No bias, no noise: output equals the true specific force."""
        return cls(bias_mps2=(0.0, 0.0, 0.0), noise_density_mps2_sqrt_hz=0.0)

    @classmethod
    def from_datasheet(cls, *, bias_mg: Vec3, noise_ug_sqrt_hz: float) -> AccelParams:
        """Build from datasheet units: bias in mg, noise density in µg/√Hz."""
        return cls(
            bias_mps2=tuple(v * 1e-3 * STANDARD_GRAVITY for v in bias_mg),  # type: ignore[arg-type]
            noise_density_mps2_sqrt_hz=noise_ug_sqrt_hz * 1e-6 * STANDARD_GRAVITY,
        )


class AccelModel:
    """Accelerometer triad at `rate_hz` (Hz): true specific force (m/s², sensor frame) + bias +
    white noise. `sample_block` is bit-identical to repeated `sample` with the same seed."""

    def __init__(self, params: AccelParams, rate_hz: float, seed: int | None = 0) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
        self.params = params
        self.rate_hz = float(rate_hz)
        self._seed = seed
        self._sigma = params.noise_density_mps2_sqrt_hz * math.sqrt(self.rate_hz)
        self._bias = np.array(params.bias_mps2)
        self.reset()

    def reset(self) -> None:
        """Back to power-on (same seed, same noise)."""
        self._rng = np.random.Generator(np.random.PCG64(self._seed))
        self._arr = np.zeros((0, 3))
        self._list: list[list[float]] | None = None
        self._pos = 0

    def _block(self) -> None:
        arr = np.empty((_BLOCK, 3))
        arr[:] = self._bias
        if self._sigma:
            arr += self._sigma * self._rng.standard_normal((_BLOCK, 3))
        self._arr, self._list, self._pos = arr, None, 0

    def sample(self, specific_force_mps2: np.ndarray) -> np.ndarray:
        """Measured specific force (3,) in m/s² from the true one (3,), sensor frame."""
        if self._pos >= len(self._arr):
            self._block()
        if self._list is None:
            self._list = self._arr.tolist()
        nz = self._list[self._pos]
        self._pos += 1
        f = np.asarray(specific_force_mps2, dtype=float)
        return np.array([f[0] + nz[0], f[1] + nz[1], f[2] + nz[2]])

    def sample_block(self, specific_forces_mps2: np.ndarray) -> np.ndarray:
        """(N, 3) measured specific forces in m/s² from (N, 3) true ones, sensor frame."""
        f = np.array(specific_forces_mps2, dtype=float)
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"specific_forces_mps2 must have shape (N, 3), got {f.shape}")
        parts, need = [], len(f)
        while need:
            if self._pos >= len(self._arr):
                self._block()
            take = min(need, len(self._arr) - self._pos)
            parts.append(self._arr[self._pos : self._pos + take])
            self._pos += take
            need -= take
        return f + np.concatenate(parts) if parts else f


__all__ = [
    "EARTH_RATE_RAD_S",
    "MRAD",
    "PPM",
    "URAD",
    "AccelModel",
    "AccelParams",
    "FogModel",
    "FogParams",
    "TemperatureParams",
    "arw_from_deg_per_sqrt_h",
    "arw_to_deg_per_sqrt_h",
    "bias_instability_kappa",
    "bias_instability_processes",
    "design_bandwidth_filter",
    "earth_rate_enu",
    "earth_rate_ned",
    "rate_from_deg_per_h",
    "rate_to_deg_per_h",
    "rrw_from_deg_per_h_sqrt_h",
    "rrw_to_deg_per_h_sqrt_h",
]
