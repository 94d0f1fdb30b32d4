"""Rate-table profile files: what the table does, as TOML, for the emulated table or a lab's.

A profile is a list of segments played end to end (`plant_sim.rate_table.ProfileSequence`).
Rates are written in °/s, as lab rate tables are set, and converted to rad/s on load
(`protocols.units.RAD_PER_DEG`); times are in s, frequencies in Hz. Example::

    # IEEE Std 952 style scale-factor run, then a sweep
    description = "plateaus then a chirp"   # optional, free text
    axis = "z"                              # optional (default "z"): the sensor axis on the table

    [[segment]]
    kind = "plateaus"           # constant rates joined by linear ramps
    levels_deg_s = [0, 10, -10, 100, -100]
    dwell_s = 10                # time at each level
    ramp_s = 1                  # optional (default 0.5): time of each ramp between levels

    [[segment]]
    kind = "hold"               # one constant rate
    rate_deg_s = 0
    duration_s = 5

    [[segment]]
    kind = "sine"               # rate = A·sin(2π f t)
    amplitude_deg_s = 5
    frequency_hz = 2
    duration_s = 10

    [[segment]]
    kind = "chirp"              # rate = A·sin(phase), log sweep f0_hz → f1_hz
    amplitude_deg_s = 1
    f0_hz = 1
    f1_hz = 1000
    duration_s = 50

Every key but `ramp_s` is required for its kind; any other key is refused. Between segments
the rate steps if one does not end where the next begins (a sine or a chirp starts at 0): end
plateaus at 0 before a sweep for a table that cannot step. Everything is checked on load, and
an error names the file, the line and the key (``path:line: segment[i].key: reason``; the line
is left out when there is none, as for a missing file), so a profile can be fixed without
reading code.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.toml_doc import TomlDocError, leaf_key, parse_toml
from plant_sim.fog import FogModel
from plant_sim.rate_table import (
    AXES,
    ChirpRate,
    Hold,
    Plateaus,
    ProfileSequence,
    RateProfile,
    RateTable,
    SineRate,
)
from protocols.units import RAD_PER_DEG

PROFILES_DIR = Path(__file__).parent / "profiles"
"""Where the example profiles are (ieee952_plateaus.toml, thesis_chirp.toml, demo.toml)."""

_REQUIRED = object()

SEGMENT_KEYS: dict[str, dict[str, Any]] = {
    "plateaus": {"levels_deg_s": _REQUIRED, "dwell_s": _REQUIRED, "ramp_s": 0.5},
    "hold": {"rate_deg_s": _REQUIRED, "duration_s": _REQUIRED},
    "sine": {"amplitude_deg_s": _REQUIRED, "frequency_hz": _REQUIRED, "duration_s": _REQUIRED},
    "chirp": {
        "amplitude_deg_s": _REQUIRED,
        "f0_hz": _REQUIRED,
        "f1_hz": _REQUIRED,
        "duration_s": _REQUIRED,
    },
}
"""The keys of each kind of segment (besides `kind`), with their defaults."""

SEGMENT_KINDS = tuple(SEGMENT_KEYS)
TOP_LEVEL_KEYS = ("axis", "description", "segment")
MAX_DURATION_S = 86_400.0
MAX_FREQUENCY_HZ = 5_000.0
MAX_RATE_DEG_S = 100_000.0
"""Beyond any rate table (they top out near 10⁴ °/s) and any gyro's range; bounds every rate
so that a profile's angle stays finite over MAX_DURATION_S."""
"""The top data rate of a KVH DSP-1750 (5 kHz): a table rate above it is not measurable."""


class ProfileError(ValueError):
    """A profile that cannot be used: ``path:line: key: reason`` (key e.g. segment[2].dwell_s)."""

    def __init__(self, path: str | Path, line: int | None, key: str, reason: str) -> None:
        where = f"{path}:{line}" if line else str(path)
        super().__init__(f"{where}: {key}: {reason}")
        self.path, self.line, self.key, self.reason = Path(path), line, key, reason


@dataclass(frozen=True)
class TableProfile:
    profile: RateProfile
    """The table's rate about its axis (a ProfileSequence of the file's segments), rad/s."""
    axis: str
    """The sensor axis on the table: x, y or z."""
    source: str
    """The file it came from."""
    description: str = ""

    @property
    def levels_rad_s(self) -> tuple[float, ...]:
        """The distinct plateau and hold rates [rad/s], in the order they first come."""
        seen: list[float] = []
        for _, _, r in self.profile.plateau_windows(0.0):  # type: ignore[attr-defined]
            if r not in seen:
                seen.append(r)
        return tuple(seen)

    def rate_table(self, fog: FogModel, **kwargs: Any) -> RateTable:
        """The emulated table running this profile with `fog` on it (kwargs: earth rate)."""
        return RateTable(self.profile, fog, axis=self.axis, **kwargs)


class _Lines:
    """Finds the line of a key in the profile's text, to point errors at it. (bench.plan has
    the same for [[cases]]; it is private there and importing it drags in the scenario
    machinery, hence this one.)"""

    _HEADER = re.compile(r"^\s*\[\[\s*segment\s*\]\]")

    def __init__(self, text: str) -> None:
        self.lines = text.splitlines()
        self.starts = [i for i, ln in enumerate(self.lines) if self._HEADER.match(ln)]
        tables = [i for i, ln in enumerate(self.lines) if ln.lstrip().startswith("[")]
        self.top_end = tables[0] if tables else len(self.lines)

    def of(self, key: str, segment: int | None = None) -> int | None:
        """1-based line of `key` (top level, or in segment i); the segment's header if the key
        is not written there; None if nothing fits."""
        if segment is None:
            lo, hi = 0, self.top_end
        elif segment < len(self.starts):
            lo = self.starts[segment]
            hi = self.starts[segment + 1] if segment + 1 < len(self.starts) else len(self.lines)
        else:  # segments written as an inline array: point at `segment = [...]`
            return self.of("segment")
        k = re.escape(key)
        pat = re.compile(rf"""^\s*["']?{k}["']?\s*=|[{{,]\s*{k}\s*=""")
        for i in range(lo, hi):
            if not self.lines[i].lstrip().startswith("#") and pat.search(self.lines[i]):
                return i + 1
        if segment is not None:
            return lo + 1
        header = re.compile(rf"^\s*\[+\s*{k}\s*[.\]]")  # a top-level table, anywhere
        return next((i + 1 for i, ln in enumerate(self.lines) if header.match(ln)), None)


Err = Callable[[str, str], ProfileError]


def _number(raw: dict[str, Any], key: str, err: Err, positive: bool = False) -> float:
    v = raw[key]
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise err(key, f"must be a number, got {v!r}")
    if not math.isfinite(v):
        raise err(key, f"must be finite, got {v!r}")
    if positive and not v > 0:
        raise err(key, f"must be > 0, got {v!r}")
    if key.endswith("_deg_s") and abs(v) > MAX_RATE_DEG_S:
        raise err(key, f"at most {MAX_RATE_DEG_S:g} °/s in size, got {v!r}")
    return float(v)


def _duration(raw: dict[str, Any], key: str, err: Err) -> float:
    v = _number(raw, key, err, positive=True)
    if v > MAX_DURATION_S:
        raise err(key, f"at most {MAX_DURATION_S:g} s, got {v!r}")
    return v


def _frequency(raw: dict[str, Any], key: str, err: Err) -> float:
    v = _number(raw, key, err, positive=True)
    if v > MAX_FREQUENCY_HZ:
        raise err(key, f"at most {MAX_FREQUENCY_HZ:g} Hz, got {v!r}")
    return v


def _segment(i: int, raw: Any, lines: _Lines, path: str | Path) -> RateProfile:
    def err(key: str, reason: str) -> ProfileError:
        return ProfileError(path, lines.of(key, segment=i), f"segment[{i}].{key}", reason)

    if not isinstance(raw, dict):
        raise ProfileError(
            path, lines.of("segment"), f"segment[{i}]", "must be a table ([[segment]])"
        )
    if "kind" not in raw:
        raise err("kind", f"required: one of {', '.join(SEGMENT_KINDS)}")
    kind = raw["kind"]
    if not isinstance(kind, str) or kind not in SEGMENT_KEYS:
        raise err("kind", f"must be one of {', '.join(SEGMENT_KINDS)}; got {kind!r}")
    keys = SEGMENT_KEYS[kind]
    for key in raw:
        if key != "kind" and key not in keys:
            close = difflib.get_close_matches(key, keys, n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            raise err(key, f"not a key of a {kind} segment (keys: {', '.join(keys)}){hint}")
    for key, default in keys.items():
        if key not in raw and default is _REQUIRED:
            raise err(key, f"required for a {kind} segment")
    raw = {**{k: v for k, v in keys.items() if v is not _REQUIRED}, **raw}

    if kind == "plateaus":
        levels = raw["levels_deg_s"]
        if not isinstance(levels, list) or not levels:
            raise err("levels_deg_s", f"a non-empty list of rates in °/s, got {levels!r}")
        for j, v in enumerate(levels):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise err("levels_deg_s", f"element {j} must be a finite number, got {v!r}")
            if abs(v) > MAX_RATE_DEG_S:
                raise err("levels_deg_s", f"element {j}: at most {MAX_RATE_DEG_S:g} °/s, got {v!r}")
        ramp = _number(raw, "ramp_s", err)
        if ramp < 0 or ramp > MAX_DURATION_S:
            raise err("ramp_s", f"must be within [0, {MAX_DURATION_S:g}] s, got {ramp!r}")
        return Plateaus(
            [v * RAD_PER_DEG for v in levels], dwell_s=_duration(raw, "dwell_s", err), ramp_s=ramp
        )
    if kind == "hold":
        return Hold(
            _number(raw, "rate_deg_s", err) * RAD_PER_DEG, _duration(raw, "duration_s", err)
        )
    amplitude = _number(raw, "amplitude_deg_s", err, positive=True) * RAD_PER_DEG
    if kind == "sine":
        return SineRate(
            amplitude, _frequency(raw, "frequency_hz", err), _duration(raw, "duration_s", err)
        )
    f0, f1 = _frequency(raw, "f0_hz", err), _frequency(raw, "f1_hz", err)
    if not f1 > f0:
        raise err("f1_hz", f"must be above f0_hz ({f0:g} Hz), got {f1:g}")
    return ChirpRate(amplitude, f0, f1, _duration(raw, "duration_s", err))


def parse_profile(text: str, path: str | Path = "<profile>") -> TableProfile:
    """Check and build a profile from TOML text; `path` only names it in errors and `source`."""
    lines = _Lines(text)
    try:
        data = parse_toml(text)
    except TomlDocError as exc:
        line = exc.line
        if exc.key != "toml":
            m = re.match(r"segment\[(\d+)\]\.", exc.key)
            segment = int(m.group(1)) if m else None
            line = lines.of(leaf_key(exc.key), segment=segment)
        raise ProfileError(path, line, exc.key, exc.reason) from None
    for key in data:
        if key not in TOP_LEVEL_KEYS:
            close = difflib.get_close_matches(key, TOP_LEVEL_KEYS, n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            raise ProfileError(
                path,
                lines.of(key),
                key,
                f"not a key of a profile (keys: {', '.join(TOP_LEVEL_KEYS)}){hint}",
            )
    axis = data.get("axis", "z")
    if axis not in AXES:
        raise ProfileError(
            path, lines.of("axis"), "axis", f"the sensor axis on the table: x, y or z; got {axis!r}"
        )
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ProfileError(
            path, lines.of("description"), "description", f"must be a string, got {description!r}"
        )
    raw = data.get("segment")
    if not isinstance(raw, list) or not raw:
        raise ProfileError(
            path,
            lines.of("segment"),
            "segment",
            "a profile needs at least one [[segment]] table",
        )
    segments = [_segment(i, s, lines, path) for i, s in enumerate(raw)]
    with np.errstate(over="ignore", invalid="ignore"):
        profile = ProfileSequence(segments)
        ends = np.array([*profile.starts_s[1:], profile.duration_s])
        finite = np.isfinite(profile.angle(ends)) & np.isfinite(profile.rate(ends))
    if not finite.all():  # 1e308 °/s is finite, the angle it turns in a second is not
        i = int(np.argmin(finite))
        raise ProfileError(
            path,
            lines.of("kind", segment=i),
            f"segment[{i}]",
            "the rate or the angle turned overflows (rates or frequencies far beyond a table's)",
        )
    return TableProfile(profile, axis, str(path), description)


def load_profile(path: str | Path) -> TableProfile:
    """Read and check a profile file; ProfileError (path:line: key: reason) on anything wrong."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ProfileError(path, None, "file", f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ProfileError(path, None, "file", f"not UTF-8 text: {exc.reason}") from None
    return parse_profile(text, path)
