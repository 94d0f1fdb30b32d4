"""Plateaus found in measured gyro output, for when the table's profile is not known.

`find_plateaus` splits a record into stretches of constant rate. The samples are averaged in
blocks (`block_s`, a twentieth of `min_dwell_s` by default). A plateau is a run of blocks at
least `min_dwell_s` long in which

- every block is quiet: its samples scatter no more than three times the noise (a ramp's
  start, or a fast sine whose mean over a block is near 0, is not quiet);
- every block mean lies within `tol` of the run's mean;
- the straight line fitted through the block means changes by no more than `tol` from end to
  end.

Runs grow from the left while each new block lies within `tol` of the mean so far; a run that
fails the checks loses blocks from its worse end until it passes or is too short. Boundaries
are good to a block. A ramp is not a plateau unless it changes by less than `tol` over
`min_dwell_s`: then it is constant by this definition, and a long one is cut into plateaus
(with the defaults and the FOG model's noise that takes an acceleration below about
0.002 °/s², far below any rate table's).

The noise: `noise_rad_s` (per sample) if given, else the spread within the quietest fifth of
the blocks, so that ramps and sweeps do not inflate it. A record with less than a fifth of it
at constant rate (a sweep alone) fools that estimate, since within a block a fast sine looks
like noise: give `noise_rad_s` then. By default `tol` is six times the standard error of a
block mean, with 1.5 times headroom for the correlation of the gyro's filtered noise.

`match_levels` names each plateau by the commanded rate it is nearest, refusing one that is
not clearly nearer one level than the next, or near none; `nominal_levels` does the same
without a list, rounding to a multiple of a step (a lab sets its table in whole °/s). Both give
the (start, end, rate) windows of `bench.scale_factor.plateau_means`. Units: s, rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocols.units import RAD_PER_DEG

TOL_SIGMAS = 6.0
"""Default `tol`: this many standard errors of a block mean."""
QUIET_SIGMAS = 3.0
"""A block whose samples scatter more than this many times the noise is not on a plateau."""
_HEADROOM = 1.5
_QUIET_QUANTILE = 0.2


@dataclass(frozen=True)
class Plateau:
    """A constant-rate stretch: the samples with start ≤ t < end (`end` is the time of the
    sample after the last one, or one sample period past the record)."""

    start: float
    end: float
    mean: float
    std: float
    n: int

    @property
    def duration_s(self) -> float:
        return self.end - self.start

    def window(self, rate: float, margin_s: float = 0.0) -> tuple[float, float, float]:
        """(start, end, rate) with `margin_s` taken off each end."""
        s, e = self.start + margin_s, self.end - margin_s
        if not e > s:
            raise ValueError(
                f"a margin of {margin_s:g} s leaves nothing of the plateau at "
                f"{self.start:.3f}–{self.end:.3f} s"
            )
        return (s, e, rate)


def _blocks(x: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(first sample index, count, mean, std) of consecutive blocks of `size` samples; the
    last block takes the remainder."""
    n = len(x)
    starts = np.arange(0, n, size)
    if len(starts) > 1 and n - starts[-1] < size:
        starts = starts[:-1]  # a short tail joins the block before it
    counts = np.diff(np.append(starts, n))
    means = np.add.reduceat(x, starts) / counts
    dev = x - np.repeat(means, counts)
    var = np.add.reduceat(dev * dev, starts) / np.maximum(counts - 1, 1)
    return starts, counts, means, np.sqrt(var)


def _sample_noise(x: np.ndarray, size: int, stds: np.ndarray) -> float:
    """The noise of one sample [rad/s], from the quietest blocks."""
    if size >= 4:
        return float(np.quantile(stds, _QUIET_QUANTILE))
    # blocks too small for their own spread: successive differences, robustly
    return 1.4826 * float(np.median(np.abs(np.diff(x)))) / math.sqrt(2.0)


def _passes(m: np.ndarray, c: np.ndarray, tc: np.ndarray, tol: float) -> tuple[bool, np.ndarray]:
    """Whether blocks (means m, counts c, centre times tc) form a plateau; their deviations."""
    mean = float(np.sum(c * m) / np.sum(c))
    dev = np.abs(m - mean)
    if dev.max() > tol:
        return False, dev
    if len(m) >= 3:
        w = c / np.sum(c)
        tm = float(np.sum(w * tc))
        sxx = float(np.sum(w * (tc - tm) ** 2))
        slope = float(np.sum(w * (tc - tm) * (m - mean)) / sxx) if sxx > 0 else 0.0
        if abs(slope) * (tc[-1] - tc[0]) > tol:
            return False, dev
    return True, dev


def find_plateaus(
    t,
    rate,
    min_dwell_s: float = 2.0,
    tol: float | None = None,
    *,
    block_s: float | None = None,
    noise_rad_s: float | None = None,
) -> list[Plateau]:
    """The constant-rate stretches of a record: times t [s] (increasing), rates [rad/s], one
    axis. `tol` [rad/s]: how far a block mean may stray from its plateau; by default
    TOL_SIGMAS standard errors of a block mean, from `noise_rad_s` (the gyro's noise per
    sample, e.g. its ARW × √rate_hz) if given, else estimated from the record, which needs a
    fifth of it at constant rate (see the module doc). `block_s`: the averaging block
    (min_dwell_s / 20 by default)."""
    t, x = np.asarray(t, float), np.asarray(rate, float)
    if t.ndim != 1 or x.shape != t.shape:
        raise ValueError(f"t and rate must be 1-D and of one length; got {t.shape}, {x.shape}")
    if len(t) < 2:
        raise ValueError("a record needs at least two samples")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ValueError("t and rate must be finite")
    dt_all = np.diff(t)
    if np.any(dt_all <= 0):
        raise ValueError("t must increase")
    if not min_dwell_s > 0:
        raise ValueError(f"min_dwell_s must be > 0, got {min_dwell_s!r}")
    dt = float(np.median(dt_all))
    block_s = min_dwell_s / 20.0 if block_s is None else block_s
    if not block_s > 0:
        raise ValueError(f"block_s must be > 0, got {block_s!r}")
    size = max(1, round(block_s / dt))
    starts, counts, means, stds = _blocks(x, size)
    if noise_rad_s is None:
        noise_rad_s = _sample_noise(x, size, stds)
    elif not (math.isfinite(noise_rad_s) and noise_rad_s > 0):
        raise ValueError(f"noise_rad_s must be > 0, got {noise_rad_s!r}")
    if tol is None:
        tol = TOL_SIGMAS * _HEADROOM * noise_rad_s / math.sqrt(size)
    elif not tol > 0:
        raise ValueError(f"tol must be > 0, got {tol!r}")
    floor = 1e-12 * max(1.0, float(np.max(np.abs(means))))  # exact data: rounding only
    tol = max(tol, floor)
    # a block scattered well beyond the noise is moving (a ramp's start, a fast sine whose
    # mean over the block is ~0): never part of a plateau
    quiet = stds <= QUIET_SIGMAS * noise_rad_s + floor if size >= 2 else np.ones(len(stds), bool)
    ends = np.append(starts[1:], len(x))
    centres = 0.5 * (t[starts] + t[ends - 1])
    n_blocks = len(starts)

    def t_end(b: int) -> float:
        """End time of a run whose last block is b - 1."""
        return float(t[ends[b - 1]]) if ends[b - 1] < len(x) else float(t[-1] + dt)

    out: list[Plateau] = []
    k = 0
    while k < n_blocks:
        if not quiet[k]:
            k += 1
            continue
        # grow: each new block quiet and within tol of the mean so far
        sw, sm, j = float(counts[k]), float(counts[k] * means[k]), k + 1
        while j < n_blocks and quiet[j] and abs(means[j] - sm / sw) <= tol:
            sw += counts[j]
            sm += counts[j] * means[j]
            j += 1
        a, b = k, j
        accepted = False
        while t_end(b) - float(t[starts[a]]) >= min_dwell_s:
            ok, dev = _passes(means[a:b], counts[a:b], centres[a:b], tol)
            if ok:
                accepted = True
                break
            # drop the end that strays most (a few blocks at a time on a long run)
            step = max(1, (b - a) // 50)
            if dev[:step].max() >= dev[-step:].max():
                a += step
            else:
                b -= step
        if accepted:
            i0, i1 = int(starts[a]), int(ends[b - 1])
            seg = x[i0:i1]
            out.append(
                Plateau(float(t[i0]), t_end(b), float(seg.mean()), float(seg.std(ddof=1)), i1 - i0)
            )
            k = b  # blocks trimmed off the end may start the next plateau
        else:
            k = j
    return out


def _describe(p: Plateau) -> str:
    return (
        f"the plateau at {p.start:.3f}–{p.end:.3f} s (mean {p.mean:.6g} rad/s, "
        f"{p.mean / RAD_PER_DEG:.6g} °/s)"
    )


def match_levels(
    plateaus: list[Plateau],
    levels_rad_s,
    *,
    margin_s: float = 0.0,
    rel_tol: float = 0.01,
    abs_tol_rad_s: float = 1e-3,
) -> list[tuple[float, float, float]]:
    """(start, end, level) windows [s, s, rad/s]: each plateau named by the commanded level
    nearest its mean. Refused (ValueError) if a plateau is farther than rel_tol·|level| +
    abs_tol_rad_s from its nearest level, or is not clearly nearer it than the next one
    (within a quarter of the gap between them). `margin_s` is taken off each window's ends."""
    levels = np.unique(np.asarray(levels_rad_s, float))
    if levels.ndim != 1 or len(levels) == 0 or not np.all(np.isfinite(levels)):
        raise ValueError("levels_rad_s must be one or more finite rates")
    out = []
    for p in plateaus:
        d = np.abs(levels - p.mean)
        order = np.argsort(d)
        near = float(levels[order[0]])
        d1 = float(d[order[0]])
        allowed = rel_tol * abs(near) + abs_tol_rad_s
        if d1 > allowed:
            raise ValueError(
                f"{_describe(p)} is near no commanded level: the nearest, {near:.6g} rad/s, is "
                f"{d1:.3g} rad/s away (allowed {allowed:.3g})"
            )
        if len(levels) > 1:
            nxt = float(levels[order[1]])
            if float(d[order[1]]) < 3.0 * d1:
                raise ValueError(
                    f"{_describe(p)} is ambiguous: it lies between the levels {near:.6g} and "
                    f"{nxt:.6g} rad/s, not within a quarter of the gap of either"
                )
        out.append(p.window(near, margin_s))
    return out


def nominal_levels(
    plateaus: list[Plateau],
    step_rad_s: float,
    *,
    margin_s: float = 0.0,
    max_fraction: float = 0.25,
) -> list[tuple[float, float, float]]:
    """(start, end, level) windows [s, s, rad/s] with no list of levels: each plateau's mean
    rounded to the nearest multiple of `step_rad_s` (RAD_PER_DEG: whole °/s). Refused if a mean
    is more than `max_fraction` of a step from every multiple."""
    if not (math.isfinite(step_rad_s) and step_rad_s > 0):
        raise ValueError(f"step_rad_s must be > 0, got {step_rad_s!r}")
    if not 0 < max_fraction < 0.5:
        raise ValueError(f"max_fraction must be within (0, 0.5), got {max_fraction!r}")
    out = []
    for p in plateaus:
        steps = p.mean / step_rad_s
        whole = round(steps)
        if abs(steps - whole) > max_fraction:
            raise ValueError(
                f"{_describe(p)} is {steps:.3f} steps of {step_rad_s:.6g} rad/s: not within "
                f"{max_fraction:g} of a whole number of them"
            )
        out.append(p.window(whole * step_rad_s, margin_s))
    return out
