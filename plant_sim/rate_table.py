"""An emulated single-axis rate table driving the FOG model, for rate-table mode with no hardware.

Labs calibrate a gyro on a rate table: plateaus of constant rate (IEEE Std 952 scale-factor and
bias tests), sines and chirps (dynamics; the thesis used a 1 Hz → 1 kHz chirp over 50 s). Here
the table's angular rate about its axis [rad/s] is a profile with an analytic angle, so that the
FOG gets the exact mean rate over each output interval, as a real gyro integrates it. The table
axis is one of the sensor's x, y, z; other axes see only `earth_rate_rad_s` (sensor frame).

A run made of several parts (plateaus, then a chirp, ...) is a `ProfileSequence` of segments
played end to end; a `Hold` is one constant rate. Profiles with plateaus (`Plateaus`, `Hold`,
a sequence) give their constant-rate stretches as (start, end, rate) windows, the input of
`bench.scale_factor.plateau_means`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.special import sici

from plant_sim.fog import FogModel

AXES: tuple[str, ...] = ("x", "y", "z")
"""The sensor axes a table can turn (a tuple: with the string "xyz", "" and "xy" were `in` it)."""


class RateProfile(ABC):
    """The table's angle [rad] and rate [rad/s] about its axis, as functions of time [s]."""

    duration_s: float

    @abstractmethod
    def angle(self, t: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def rate(self, t: np.ndarray) -> np.ndarray: ...

    def mean_rate(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """Mean rate over each [t0, t1] [rad/s]: the angle travelled over the interval."""
        return (self.angle(t1) - self.angle(t0)) / (t1 - t0)


@dataclass(frozen=True)
class Plateaus(RateProfile):
    """Constant rates held for `dwell_s` each, joined by ramps of `ramp_s` (the table's
    acceleration is finite); starts and ends at the first and last level."""

    levels_rad_s: Sequence[float]
    dwell_s: float = 10.0
    ramp_s: float = 0.5

    def __post_init__(self) -> None:
        if len(self.levels_rad_s) < 1:
            raise ValueError("Plateaus needs at least one level")
        if not self.dwell_s > 0 or self.ramp_s < 0:
            raise ValueError("dwell_s must be > 0 and ramp_s ≥ 0")
        object.__setattr__(self, "levels_rad_s", tuple(float(x) for x in self.levels_rad_s))

    @property
    def duration_s(self) -> float:  # type: ignore[override]
        n = len(self.levels_rad_s)
        return n * self.dwell_s + (n - 1) * self.ramp_s

    def _period(self) -> float:
        return self.dwell_s + self.ramp_s

    def rate(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, float)
        lv = np.array(self.levels_rad_s)
        k = np.clip(np.floor(t / self._period()).astype(int), 0, len(lv) - 1)
        into = t - k * self._period()
        nxt = lv[np.minimum(k + 1, len(lv) - 1)]
        ramping = (into > self.dwell_s) & (k < len(lv) - 1) & (self.ramp_s > 0)
        frac = np.where(ramping, (into - self.dwell_s) / max(self.ramp_s, 1e-12), 0.0)
        return lv[k] + (nxt - lv[k]) * frac

    def angle(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, float)
        lv = np.array(self.levels_rad_s)
        per = self._period()
        # angle at the start of each period: dwell at level k, then the ramp to k + 1
        seg = lv[:-1] * self.dwell_s + 0.5 * (lv[:-1] + lv[1:]) * self.ramp_s
        start = np.concatenate([[0.0], np.cumsum(seg)])
        k = np.clip(np.floor(t / per).astype(int), 0, len(lv) - 1)
        into = t - k * per
        nxt = lv[np.minimum(k + 1, len(lv) - 1)]
        dwell = np.minimum(into, self.dwell_s)
        r = np.clip(into - self.dwell_s, 0.0, self.ramp_s)
        r = np.where(k < len(lv) - 1, r, 0.0)
        extra = np.where(k == len(lv) - 1, np.maximum(into - self.dwell_s, 0.0), 0.0)
        slope = (nxt - lv[k]) / max(self.ramp_s, 1e-12)
        return start[k] + lv[k] * (dwell + extra) + lv[k] * r + 0.5 * slope * r * r

    def plateau_windows(self, margin_s: float = 0.5) -> list[tuple[float, float, float]]:
        """(start, end, rate) of each constant-rate stretch, `margin_s` in from its ends."""
        per = self._period()
        return [
            (k * per + margin_s, k * per + self.dwell_s - margin_s, lv)
            for k, lv in enumerate(self.levels_rad_s)
        ]


@dataclass(frozen=True)
class SineRate(RateProfile):
    """rate = A·sin(2πft) [rad/s] for `duration_s`."""

    amplitude_rad_s: float
    frequency_hz: float
    duration_s: float = 10.0

    def rate(self, t: np.ndarray) -> np.ndarray:
        w = 2 * math.pi * self.frequency_hz
        return self.amplitude_rad_s * np.sin(w * np.asarray(t, float))

    def angle(self, t: np.ndarray) -> np.ndarray:
        w = 2 * math.pi * self.frequency_hz
        return self.amplitude_rad_s * (1.0 - np.cos(w * np.asarray(t, float))) / w


@dataclass(frozen=True)
class ChirpRate(RateProfile):
    """A logarithmic chirp of the rate, f0 → f1 over `duration_s` (the thesis: 1 Hz → 1 kHz in
    50 s). Its angle is exact, in closed form: with k = f1/f0, u = k^(t/L) and c = 2π·f0·L/ln k
    the phase is c·(u − 1), and ∫ sin(c(u − 1)) dt = L/ln k · [cos c·Si(cu) − sin c·Ci(cu)]
    (scipy's sine and cosine integrals), so any stretch of a long chirp costs the same."""

    amplitude_rad_s: float
    f0_hz: float
    f1_hz: float
    duration_s: float = 50.0

    def _c(self) -> tuple[float, float]:
        log_k = math.log(self.f1_hz / self.f0_hz)
        return log_k, 2 * math.pi * self.f0_hz * self.duration_s / log_k

    def _phase(self, t: np.ndarray) -> np.ndarray:
        log_k, c = self._c()
        return c * np.expm1(log_k * np.asarray(t, float) / self.duration_s)

    def rate(self, t: np.ndarray) -> np.ndarray:
        return self.amplitude_rad_s * np.sin(self._phase(t))

    def angle(self, t: np.ndarray) -> np.ndarray:
        """The angle from t = 0 [rad]; held outside [0, duration] like the rate's integral."""
        log_k, c = self._c()
        t = np.clip(np.asarray(t, float), 0.0, self.duration_s)
        si, ci = sici(c * np.exp(log_k * t / self.duration_s))
        si0, ci0 = sici(c)
        scale = self.amplitude_rad_s * self.duration_s / log_k
        return scale * (math.cos(c) * (si - si0) - math.sin(c) * (ci - ci0))


@dataclass(frozen=True)
class Hold(RateProfile):
    """One constant rate [rad/s] for `duration_s` (a table set to a rate and left there)."""

    rate_rad_s: float
    duration_s: float = 10.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_rad_s) and math.isfinite(self.duration_s)):
            raise ValueError("Hold needs a finite rate and duration")
        if not self.duration_s > 0:
            raise ValueError("duration_s must be > 0")

    def rate(self, t: np.ndarray) -> np.ndarray:
        return np.full_like(np.asarray(t, float), self.rate_rad_s)

    def angle(self, t: np.ndarray) -> np.ndarray:
        return self.rate_rad_s * np.asarray(t, float)

    def plateau_windows(self, margin_s: float = 0.5) -> list[tuple[float, float, float]]:
        """The one (start, end, rate) window, `margin_s` in from the ends."""
        return [(margin_s, self.duration_s - margin_s, self.rate_rad_s)]


@dataclass(frozen=True)
class ProfileSequence(RateProfile):
    """Segments played end to end: segment i runs from the sum of the durations before it, with
    its own time starting at 0 there and its angle offset by the angle travelled so far (the
    angle is continuous; the rate steps if one segment does not end at the next one's first
    rate). Before 0 the rate holds the first segment's starting rate, after the end the last
    segment's final rate."""

    segments: Sequence[RateProfile]
    _starts: np.ndarray = field(init=False, repr=False, compare=False)
    _offsets: np.ndarray = field(init=False, repr=False, compare=False)
    _angle0: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        segs = tuple(self.segments)
        if not segs:
            raise ValueError("ProfileSequence needs at least one segment")
        for s in segs:
            if not isinstance(s, RateProfile):
                raise ValueError(f"a segment must be a RateProfile, got {s!r}")
            if not s.duration_s > 0:
                raise ValueError(f"a segment must last > 0 s, got {s!r}")
        durations = np.array([s.duration_s for s in segs], float)
        ends = [s.angle(np.array([0.0, s.duration_s])) for s in segs]
        travelled = np.array([a1 - a0 for a0, a1 in ends])
        object.__setattr__(self, "segments", segs)
        object.__setattr__(self, "_starts", np.concatenate([[0.0], np.cumsum(durations)[:-1]]))
        object.__setattr__(self, "_offsets", np.concatenate([[0.0], np.cumsum(travelled)[:-1]]))
        object.__setattr__(self, "_angle0", np.array([a0 for a0, _ in ends]))

    @property
    def duration_s(self) -> float:  # type: ignore[override]
        return float(self._starts[-1] + self.segments[-1].duration_s)

    @property
    def starts_s(self) -> tuple[float, ...]:
        """Where each segment starts [s]."""
        return tuple(float(s) for s in self._starts)

    def _each(self, t: np.ndarray, fn) -> np.ndarray:
        """fn(i, segment, local time clipped to the segment) evaluated where t falls in it."""
        t = np.asarray(t, float)
        flat = t.ravel()
        out = np.empty_like(flat)
        idx = np.clip(np.searchsorted(self._starts, flat, side="right") - 1, 0, None)
        for i, seg in enumerate(self.segments):
            sel = idx == i
            if sel.any():
                local = np.clip(flat[sel] - self._starts[i], 0.0, seg.duration_s)
                out[sel] = fn(i, seg, local)
        return out.reshape(t.shape)

    def rate(self, t: np.ndarray) -> np.ndarray:
        return self._each(t, lambda _i, seg, local: seg.rate(local))

    def angle(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, float)
        inside = self._each(
            t, lambda i, seg, local: self._offsets[i] + seg.angle(local) - self._angle0[i]
        )
        # outside [0, duration] the rate holds (see rate()): the angle goes on linearly
        first, last, end = self.segments[0], self.segments[-1], self.duration_s
        r0 = float(first.rate(np.array([0.0]))[0])
        r1 = float(last.rate(np.array([last.duration_s]))[0])
        return inside + np.where(t < 0, r0 * t, 0.0) + np.where(t > end, r1 * (t - end), 0.0)

    def plateau_windows(self, margin_s: float = 0.5) -> list[tuple[float, float, float]]:
        """(start, end, rate) of every constant-rate stretch of the segments that have them
        (`Plateaus`, `Hold`, nested sequences), in the sequence's time, `margin_s` in from
        their ends. Two segments holding the same rate back to back give two windows."""
        out = []
        for start, seg in zip(self._starts, self.segments, strict=True):
            windows = getattr(seg, "plateau_windows", None)
            if windows is None:
                continue
            for s, e, r in windows(margin_s):
                if not e > s:
                    raise ValueError(
                        f"a margin of {margin_s:g} s leaves nothing of a plateau at {r:g} rad/s"
                    )
                out.append((float(start + s), float(start + e), r))
        return out


class RateTable:
    """A FOG on a rate table: `run()` gives the table's rate and the FOG's output, per sample."""

    def __init__(
        self,
        profile: RateProfile,
        fog: FogModel,
        axis: str = "z",
        earth_rate_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        if axis not in AXES:
            raise ValueError(f"axis must be one of x, y, z; got {axis!r}")
        self.profile, self.fog, self.axis = profile, fog, AXES.index(axis)
        self.earth = np.asarray(earth_rate_rad_s, float)

    def run(self, seconds: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t [s] at the end of each output interval, table rate [rad/s] at t, FOG output (N, 3)
        [rad/s], sensor frame) over `seconds` (the profile's duration by default)."""
        dt = 1.0 / self.fog.rate_hz
        n = round((seconds if seconds is not None else self.profile.duration_s) / dt)
        t1 = np.arange(1, n + 1) * dt
        mean = self.profile.mean_rate(t1 - dt, t1)
        true = np.tile(self.earth, (n, 1))
        true[:, self.axis] += mean
        return t1, self.profile.rate(t1), self.fog.sample_block(true)
