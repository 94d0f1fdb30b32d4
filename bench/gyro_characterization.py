"""A gyro characterized from one rate-table run: the numbers, the fitted FOG model, the files.

`characterize` takes what the run measured (`bench.ratetable.RateTableData`) and the table's
profile when it is known, and runs each analysis where the run gives it data:

- scale factor, bias, nonlinearity and asymmetry of the table axis over the plateaus
  (`bench.scale_factor`; windows from the profile, or found in the data by
  `bench.plateau_segmentation` with rates rounded to the table's setting step), and the
  cross-axis sensitivity of the two other axes (the misalignment column of the table axis);
- bias of each axis at rest (the zero-rate plateaus);
- noise: Allan deviation of each axis over the longest plateau, with ARW, bias instability and
  rate random walk read off (`bench.allan`);
- dynamics: over the profile's chirp or sine segments, the frequency response table → gyro,
  bandwidth and delay, the FOG model's structure fitted to it and an ARX model
  (`bench.gyro_dynamics`).

Its `fog_params()` are `plant_sim.fog.FogParams` with every measured term replaced, so the bench
can simulate the gyro that was measured; `provenance` says which terms were measured and which
are the class defaults. `write_outputs` writes results.json, fog_config.json and report.html.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench import allan, gyro_dynamics
from bench.ratetable import RateTableData, data_from_frames
from bench.scale_factor import PPM, ScaleFactorFit, fit_scale_factor, plateau_means
from plant_sim.fog import (
    FogParams,
    arw_to_deg_per_sqrt_h,
    rate_to_deg_per_h,
    rrw_to_deg_per_h_sqrt_h,
)
from plant_sim.rate_table import AXES, ChirpRate, ProfileSequence, RateProfile, SineRate

PLATEAU_MARGIN_S = 0.5
"""Seconds left out at each end of a plateau (the table settling, the gyro's filter)."""
MIN_ALLAN_S = 10.0
"""Shortest plateau worth an Allan deviation (τ up to a tenth of it)."""


@dataclass
class AxisNoise:
    taus_s: list[float]
    adev_rad_s: list[float]
    arw_rad_sqrt_s: float | None
    bias_instability_rad_s: float | None
    rrw_rad_s_sqrt_s: float | None
    window_s: tuple[float, float]


@dataclass
class Dynamics:
    segment_s: tuple[float, float]
    f_lo_hz: float
    f_hi_hz: float
    f_hz: list[float]
    gain: list[float]
    phase_rad: list[float]
    bandwidth_hz: float
    total_delay_s: float
    fit: gyro_dynamics.DynamicsFit
    arx_a: list[float]
    arx_b: list[float]
    arx_simulation_fit_pct: float


@dataclass
class Characterization:
    axis: str
    data_rate_hz: float
    duration_s: float
    frames: int
    plateau_source: str = "none"
    plateaus: list[dict[str, float]] = field(default_factory=list)
    scale_factor: ScaleFactorFit | None = None
    cross_axis: dict[str, float] = field(default_factory=dict)
    """Other axis → its output per unit table rate (rad/s per rad/s): misalignment M[i][axis]."""
    bias_rad_s: dict[str, float] = field(default_factory=dict)
    bias_sigma_rad_s: dict[str, float] = field(default_factory=dict)
    noise: dict[str, AxisNoise] = field(default_factory=dict)
    dynamics: Dynamics | None = None
    notes: list[str] = field(default_factory=list)
    stream: dict[str, int] = field(default_factory=dict)

    def fog_params(self, base: FogParams | None = None) -> tuple[FogParams, dict[str, str]]:
        """The measured gyro as a FOG model, and where each term came from."""
        p = base or FogParams()
        src: dict[str, str] = {}
        i = AXES.index(self.axis)
        if self.bias_rad_s:
            bias = list(p.bias_rad_s)
            for a, v in self.bias_rad_s.items():
                bias[AXES.index(a)] = v
            p = dataclasses.replace(p, bias_rad_s=tuple(bias))
            src["bias_rad_s"] = "measured on " + ", ".join(sorted(self.bias_rad_s))
        if self.scale_factor is not None:
            sf = list(p.scale_factor_error)
            sf[i] = self.scale_factor.scale_factor - 1.0
            p = dataclasses.replace(p, scale_factor_error=tuple(sf))
            src["scale_factor_error"] = f"measured on {self.axis}"
            m = [list(r) for r in p.misalignment_rad]
            for a, v in self.cross_axis.items():
                m[AXES.index(a)][i] = v
            p = dataclasses.replace(p, misalignment_rad=tuple(tuple(r) for r in m))
            src["misalignment_rad"] = f"column {self.axis} measured"
        n = self.noise.get(self.axis)
        if n is not None:
            kw: dict[str, float] = {}
            if n.arw_rad_sqrt_s is not None:
                kw["arw_rad_sqrt_s"] = n.arw_rad_sqrt_s
            if n.bias_instability_rad_s is not None:
                kw["bias_instability_rad_s"] = n.bias_instability_rad_s
            if n.rrw_rad_s_sqrt_s is not None:
                kw["rrw_rad_s_sqrt_s"] = n.rrw_rad_s_sqrt_s
            p = dataclasses.replace(p, **kw)
            src.update({k: f"Allan deviation of {self.axis}" for k in kw})
        if self.dynamics is not None:
            p = self.dynamics.fit.to_fog_params(p)
            src.update({k: "chirp fit" for k in ("bandwidth_hz", "filter_order", "latency_s")})
        for f in dataclasses.fields(FogParams):
            src.setdefault(f.name, "class default (not measured)")
        return p, src

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "axis": self.axis,
            "data_rate_hz": self.data_rate_hz,
            "duration_s": self.duration_s,
            "frames": self.frames,
            "stream": self.stream,
            "plateau_source": self.plateau_source,
            "plateaus": self.plateaus,
            "notes": self.notes,
        }
        if self.scale_factor is not None:
            sf = dataclasses.asdict(self.scale_factor)
            sf["scale_factor_sigma_ppm"] = self.scale_factor.scale_factor_sigma / PPM
            sf["bias_deg_h"] = rate_to_deg_per_h(self.scale_factor.bias_rad_s)
            sf["bias_sigma_deg_h"] = rate_to_deg_per_h(self.scale_factor.bias_sigma_rad_s)
            d["scale_factor"] = sf
        d["cross_axis"] = self.cross_axis
        d["bias"] = {
            a: {
                "rad_s": v,
                "deg_h": rate_to_deg_per_h(v),
                "sigma_deg_h": rate_to_deg_per_h(self.bias_sigma_rad_s[a]),
            }
            for a, v in self.bias_rad_s.items()
        }
        d["noise"] = {
            a: {
                **dataclasses.asdict(n),
                "arw_deg_sqrt_h": _maybe(arw_to_deg_per_sqrt_h, n.arw_rad_sqrt_s),
                "bias_instability_deg_h": _maybe(rate_to_deg_per_h, n.bias_instability_rad_s),
                "rrw_deg_h_sqrt_h": _maybe(rrw_to_deg_per_h_sqrt_h, n.rrw_rad_s_sqrt_s),
            }
            for a, n in self.noise.items()
        }
        if self.dynamics is not None:
            d["dynamics"] = dataclasses.asdict(self.dynamics)
        return _finite(d)


def _maybe(fn, v: float | None) -> float | None:
    return None if v is None else fn(v)


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


# ------------------------------------------------------------------------------ the analyses


def _windows(data: RateTableData, profile: RateProfile | None, step: float, offset: float):
    """(source, [(start, end, table rate)]) of the run's plateaus, on the frame clock."""
    if profile is not None:
        get = getattr(profile, "plateau_windows", None)
        m = PLATEAU_MARGIN_S
        full = [(s + offset, e + offset, r) for s, e, r in (get(0.0) if get else [])]
        first = data.t[0] - 1.0 / data.data_rate_hz - 1e-9 if len(data.t) else 0.0
        end = data.t[-1] if len(data.t) else 0.0
        windows = [
            (s + m, e - m, r) for s, e, r in full if e - s > 2 * m + 0.5 and first <= s and e <= end
        ]
        return "profile", windows
    from bench.plateau_segmentation import find_plateaus, nominal_levels

    found = find_plateaus(data.t, data.table_axis_rate)
    return "segmentation", nominal_levels(found, step, margin_s=PLATEAU_MARGIN_S)


def _mean_on(data: RateTableData, start: float, end: float) -> tuple[np.ndarray, np.ndarray]:
    sel = (data.t >= start) & (data.t < end)
    x = data.rates[sel]
    return x.mean(axis=0), x.std(axis=0, ddof=1) / math.sqrt(max(1, len(x)))


def _scale_factor(c: Characterization, data: RateTableData, windows) -> None:
    i = AXES.index(c.axis)
    rates, means, sems = plateau_means(data.t, data.table_axis_rate, windows)
    for (s, e, r), m, sem in zip(windows, means, sems, strict=True):
        c.plateaus.append(
            {"start_s": s, "end_s": e, "rate_rad_s": r, "mean_rad_s": m, "sem_rad_s": sem}
        )
    if len(np.unique(rates)) >= 3:
        c.scale_factor = fit_scale_factor(rates, means)
        for j, a in enumerate(AXES):
            if j == i:
                continue
            _, m, _ = plateau_means(data.t, data.rates[:, j], windows)
            c.cross_axis[a] = float(np.polyfit(rates, m, 1)[0])
    else:
        c.notes.append(
            f"{len(np.unique(rates))} distinct plateau rate(s): no scale-factor fit (needs 3)"
        )
    rest = [w for w in windows if w[2] == 0.0]
    if rest:
        sums = np.zeros(3)
        weights = np.zeros(3)
        for s, e, _ in rest:
            m, sem = _mean_on(data, s, e)
            w = 1.0 / np.maximum(sem, 1e-300) ** 2
            sums += w * m
            weights += w
        for j, a in enumerate(AXES):
            c.bias_rad_s[a] = float(sums[j] / weights[j])
            c.bias_sigma_rad_s[a] = float(1.0 / math.sqrt(weights[j]))
    elif c.scale_factor is not None:
        c.bias_rad_s[c.axis] = c.scale_factor.bias_rad_s
        c.bias_sigma_rad_s[c.axis] = c.scale_factor.bias_sigma_rad_s


def _noise(c: Characterization, data: RateTableData, windows) -> None:
    if not windows:
        return
    s, e, _ = max(windows, key=lambda w: w[1] - w[0])
    if e - s < MIN_ALLAN_S:
        c.notes.append(f"longest plateau {e - s:.1f} s < {MIN_ALLAN_S:g} s: no Allan deviation")
        return
    sel = (data.t >= s) & (data.t < e)
    x = data.rates[sel]
    x = x - x.mean(axis=0)
    taus, adev = allan.allan_deviation(x, data.data_rate_hz)
    ok = taus <= (e - s) / 10.0
    for j, a in enumerate(AXES):
        col = adev[:, j]
        bi = _floor(taus[ok], col[ok], e - s)
        if bi is None and a == c.axis and ok.sum() >= 2:
            bound = float(np.min(col[ok]) / allan.BI_FLOOR_FACTOR)
            c.notes.append(
                f"the Allan deviation of {a} is still falling at τ = {taus[ok][-1]:.3g} s (a "
                f"tenth of the {e - s:.0f} s plateau): no bias-instability floor, B < "
                f"{rate_to_deg_per_h(bound):.3g} °/h; a longer static run gives it"
            )
        c.noise[a] = AxisNoise(
            [float(v) for v in taus],
            [float(v) for v in col],
            _try(allan.read_arw, taus, col),
            bi,
            _try(allan.read_rate_random_walk, taus[ok], col[ok]) if ok.sum() >= 2 else None,
            (float(s), float(e)),
        )


def _floor(taus: np.ndarray, adev: np.ndarray, record_s: float) -> float | None:
    """The bias instability B [rad/s] if its floor is reached within the taus: the fitted
    floor 0.664·B lies above the ARW line N/√τ at the longest tau. Otherwise None: the minimum,
    and the fitted constant, are still mostly white noise."""
    try:
        n, b, _ = allan.fit_noise_terms(taus, adev, record_s)
    except ValueError:
        return None
    return b if b > 0 and allan.BI_FLOOR_FACTOR * b >= n / math.sqrt(taus[-1]) else None


def _try(fn, *a) -> float | None:
    try:
        return float(fn(*a))
    except ValueError:
        return None


def _dynamic_segments(profile: RateProfile | None) -> list[tuple[float, float, float, float]]:
    """(start, end, f_lo, f_hi) of the profile's chirp and sine segments."""
    if profile is None:
        return []
    parts = (
        list(zip(profile.starts_s, profile.segments, strict=True))
        if isinstance(profile, ProfileSequence)
        else [(0.0, profile)]
    )
    out = []
    for start, seg in parts:
        if isinstance(seg, ChirpRate):
            out.append((start, start + seg.duration_s, seg.f0_hz, seg.f1_hz))
        elif isinstance(seg, SineRate):
            out.append((start, start + seg.duration_s, seg.frequency_hz, seg.frequency_hz))
    return out


def _dynamics(
    c: Characterization, data: RateTableData, profile: RateProfile | None, offset: float
) -> None:
    segs = [
        (s + offset, e + offset, f0, f1) for s, e, f0, f1 in _dynamic_segments(profile) if f1 > f0
    ]
    if not segs:
        return
    start, end, f0, f1 = max(segs, key=lambda s: s[1] - s[0])
    sel = (data.t > start) & (data.t <= end)
    if sel.sum() < 256:
        c.notes.append("the chirp segment holds too few frames for a frequency response")
        return
    fs = data.data_rate_hz
    u, y = data.table_rate[sel], data.table_axis_rate[sel]
    f_hi = min(f1, 0.45 * fs)
    f_lo = max(f0, 2.0 / (end - start))
    resp = gyro_dynamics.measure_response(u, y, fs, f_lo, f_hi)
    bandwidth = gyro_dynamics.bandwidth_hz(resp)
    if not math.isfinite(bandwidth):
        gain_db = 20 * math.log10(resp.gain[-1] / resp.gain[0])
        c.notes.append(
            f"the chirp ({f0:g}–{f1:g} Hz) does not reach the gyro's bandwidth (gain "
            f"{gain_db:+.2f} dB at {resp.f_hz[-1]:.0f} Hz): low-frequency delay "
            f"{gyro_dynamics.total_delay_s(resp) * 1e3:.3f} ms, no bandwidth or model fit; "
            f"sweep past the bandwidth (e.g. 1 Hz → 0.4 × the data rate) for those"
        )
        return
    fit = gyro_dynamics.fit_fog_dynamics(resp, fs, integrating=False)
    arx = gyro_dynamics.fit_arx(u, y, 2, 4, max(1, math.floor(fit.latency_s * fs)))
    c.dynamics = Dynamics(
        (float(start), float(end)),
        float(f_lo),
        float(f_hi),
        [float(v) for v in resp.f_hz],
        [float(v) for v in resp.gain],
        [float(v) for v in resp.phase_rad],
        bandwidth,
        gyro_dynamics.total_delay_s(resp),
        fit,
        [float(v) for v in arx.a],
        [float(v) for v in arx.b],
        float(arx.simulation_fit_pct),
    )


def characterize(
    data: RateTableData,
    profile: RateProfile | None = None,
    level_step_rad_s: float = math.radians(1.0),
    profile_offset_s: float = 0.0,
) -> Characterization:
    """Every analysis the run has data for (see the module doc). ValueError if it has none.
    `profile_offset_s`: the profile starts that long after the frame clock's 0 (the table rate
    in `data` must already be shifted by it)."""
    if len(data.t) < 2:
        raise ValueError("the run holds fewer than 2 frames")
    c = Characterization(data.axis, data.data_rate_hz, float(data.t[-1] - data.t[0]), len(data.t))
    source, windows = _windows(data, profile, level_step_rad_s, profile_offset_s)
    c.plateau_source = source
    if windows:
        _scale_factor(c, data, windows)
        _noise(c, data, windows)
    else:
        c.notes.append("no plateaus in the run: no scale factor, bias or noise figures")
    try:
        _dynamics(c, data, profile, profile_offset_s)
    except ValueError as exc:
        c.notes.append(f"dynamics: {exc}")
    if c.scale_factor is None and not c.noise and c.dynamics is None and not c.bias_rad_s:
        raise ValueError("nothing to characterize: " + "; ".join(c.notes))
    return c


# ------------------------------------------------------------------------------ records, files


def data_from_record(
    path: str | Path,
    data_rate_hz: float,
    axis: str = "z",
    profile: RateProfile | None = None,
    profile_offset_s: float = 0.0,
) -> tuple[RateTableData, dict[str, int]]:
    """The run's data rebuilt from the raw gyro bytes of its record (a killed run included)."""
    from bench.recorder import read_record
    from protocols.kvh_stream import FormatAStreamDecoder

    rec = read_record(path)
    msgs = rec.messages.get("/serial/gyro")
    if not msgs:
        raise ValueError("the record holds no gyro bytes")
    dec = FormatAStreamDecoder()
    frames = []
    for m in msgs:
        if m["direction"] == "gyro_to_bench":
            frames += dec.feed(bytes.fromhex(m["hex"]))
    counters = dec.finish().as_dict()
    if not frames:
        raise ValueError("the record's gyro bytes hold no good frame")
    return data_from_frames(frames, data_rate_hz, axis, profile, profile_offset_s), counters


def write_outputs(c: Characterization, data: RateTableData, out: str | Path) -> list[Path]:
    """results.json, fog_config.json and report.html in `out`."""
    from bench.fog_config import save_fog_config
    from bench.ratetable_report import write_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.json"
    results.write_text(json.dumps(c.to_json(), indent=1) + "\n")
    params, src = c.fog_params()
    fog = save_fog_config(
        out / "fog_config.json", params, {"source": "rate-table run", "terms": src}
    )
    report = write_report(c, data, out / "report.html")
    return [results, fog, report]


def summary_rows(c: Characterization) -> list[tuple[str, str, str]]:
    """(quantity, value, uncertainty) rows for the terminal table."""
    rows: list[tuple[str, str, str]] = []
    sf = c.scale_factor
    if sf is not None:
        rows += [
            ("scale factor", f"{sf.scale_factor:.7f}", f"± {sf.scale_factor_sigma / PPM:.2f} ppm"),
            ("scale-factor error", f"{sf.scale_factor_error_ppm:.1f} ppm", ""),
            ("nonlinearity", f"{sf.nonlinearity_ppm:.1f} ppm", ""),
            ("asymmetry", f"{sf.asymmetry_ppm:.1f} ppm", ""),
        ]
        for a, v in c.cross_axis.items():
            rows.append((f"cross-axis {a}/{c.axis}", f"{v * 1e3:.3f} mrad", ""))
    for a, v in c.bias_rad_s.items():
        rows.append(
            (
                f"bias {a}",
                f"{rate_to_deg_per_h(v):.3f} °/h",
                f"± {rate_to_deg_per_h(c.bias_sigma_rad_s[a]):.3f} °/h",
            )
        )
    for a, n in c.noise.items():
        if n.arw_rad_sqrt_s is not None:
            rows.append((f"ARW {a}", f"{arw_to_deg_per_sqrt_h(n.arw_rad_sqrt_s):.4f} °/√h", ""))
        if n.bias_instability_rad_s is not None:
            rows.append(
                (
                    f"bias instability {a}",
                    f"{rate_to_deg_per_h(n.bias_instability_rad_s):.4f} °/h",
                    "",
                )
            )
    d = c.dynamics
    if d is not None:
        rows += [
            ("bandwidth (−3 dB, chain)", f"{d.bandwidth_hz:.1f} Hz", ""),
            ("delay (low-frequency)", f"{d.total_delay_s * 1e3:.3f} ms", ""),
            (
                "fitted model",
                f"order {d.fit.order}, {d.fit.bandwidth_hz:.1f} Hz, {d.fit.latency_s * 1e3:.3f} ms",
                f"rms {d.fit.rms_error_db:.2f} dB / {d.fit.rms_error_deg:.2f}°",
            ),
            ("ARX(2,4) simulation fit", f"{d.arx_simulation_fit_pct:.2f} %", ""),
        ]
    return rows


def print_summary(c: Characterization) -> None:
    from bench.table import format_table

    print(format_table(("gyro " + c.axis, "value", "uncertainty"), summary_rows(c)))
    for n in c.notes:
        print(f"note: {n}")
