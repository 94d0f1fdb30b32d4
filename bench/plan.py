"""Acceptance plans: TOML files of test cases with limits on named measurements.

A plan names the bench (`target = "local"` starts one in-process; `"zenoh"` connects to
`connect` / `bench_id`), the board (the emulated one's `controller` and `clock`), and its
`[[cases]]`. Each case has a `kind` (step, stabilization, fault_reaction), its parameters and
`limits`: ``{ settling_time_s = "<= 0.1", overshoot_pct = "< 10" }``. Everything is checked
on load, and an error names the file, the line and the key, so a plan can be fixed without
reading code.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.scenario import AXES, CLOCKS, FAULT_KINDS, ScenarioError, parse_fault
from bench.toml_doc import TomlDocError, leaf_key, parse_toml
from plant_sim.profiles import DISTURBANCES
from protocols.keyspace import validate_bench_id

CASE_KINDS = ("step", "stabilization", "frequency_response", "fault_reaction")

MEASUREMENTS: dict[str, tuple[str, ...]] = {
    "step": (
        "rise_time_s",
        "settling_time_s",
        "settling_time_2pct_s",
        "overshoot_pct",
        "steady_state_error_rad",
    ),
    "stabilization": (
        *(
            f"los_{m}_{axis}_{unit}"
            for axis in ("pitch", "yaw")
            for m, unit in (("pp", "urad"), ("rms", "urad"), ("max", "urad"), ("iae", "urad_s"))
        ),
        "rejection_pitch_db",
        "rejection_yaw_db",
    ),
    "frequency_response": ("bandwidth_hz", "peak_db", "phase_margin_deg", "gain_margin_db"),
    "fault_reaction": (
        "torques_zero_ms",
        "drives_idle_ms",
        "fault_reported_ms",
        "board_faulted",
        "recovered_ms",
        "los_max_urad_during",
    ),
}
"""What each kind of case measures (the names limits may use); units are in the names."""

_OPS: dict[str, Callable[[float, float], bool]] = {
    "<=": operator.le,
    "<": operator.lt,
    ">=": operator.ge,
    ">": operator.gt,
    "==": operator.eq,
}
_LIMIT_RE = re.compile(
    r"\s*(<=|>=|==|<|>)\s*([-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)\s*", re.ASCII
)
"""An operator and a number. Matched with fullmatch; unambiguous, so that a long run of digits
costs linear time (`\\d+\\.?\\d*` took 0.5 s for 4000 digits, quadratic)."""


class PlanError(ValueError):
    """A plan that cannot run: `where` is ``file:line``, `key` the dotted key."""

    def __init__(self, path: Path, line: int | None, key: str, reason: str) -> None:
        where = f"{path}:{line}" if line else str(path)
        super().__init__(f"{where}: {key}: {reason}")
        self.path, self.line, self.key, self.reason = path, line, key, reason


@dataclass(frozen=True)
class Limit:
    measurement: str
    op: str
    value: float

    def check(self, measured: float) -> bool:
        return not math.isnan(measured) and _OPS[self.op](measured, self.value)

    def __str__(self) -> str:
        return f"{self.op} {self.value:g}"


@dataclass(frozen=True)
class Case:
    name: str
    kind: str
    params: dict[str, Any]
    limits: tuple[Limit, ...]
    line: int | None = None


@dataclass(frozen=True)
class Plan:
    path: Path
    name: str
    target: str = "local"
    connect: str = "tcp/127.0.0.1:7447"
    bench_id: str = "bench"
    controller: str = "stabilizer"
    clock: str = "lockstep"
    cases: tuple[Case, ...] = ()
    variant: str = "none"
    """The emulated board's deliberately broken variant ("none": the good board)."""
    comparisons: tuple[str, ...] = field(default_factory=tuple)
    """Other controllers to run the same cases with, for a side-by-side table."""
    fog_config: Path | None = None
    """`[bench] fog_config`: the gyro the local bench's plant carries (a FOG configuration
    file, relative to the plan), e.g. the one a rate-table run measured."""


class _Lines:
    """Finds the line of a key in the plan's text, to point errors at it."""

    def __init__(self, text: str) -> None:
        self.lines = text.splitlines()
        self.case_starts = [
            i + 1 for i, ln in enumerate(self.lines) if ln.strip().startswith("[[cases]]")
        ]

    def of(self, key: str, case: int | None = None, table: str | None = None) -> int | None:
        lo, hi = 0, len(self.lines)
        if case is not None and case < len(self.case_starts):
            lo = self.case_starts[case] - 1
            hi = self.case_starts[case + 1] - 1 if case + 1 < len(self.case_starts) else hi
        elif table is not None:
            for i, ln in enumerate(self.lines):
                if ln.strip() == f"[{table}]":
                    lo = i
                    break
        k = re.escape(key)
        pat = re.compile(rf"^\s*{k}\s*=|[{{,]\s*{k}\s*=|^\s*\[+\s*{k}\s*\]+")
        for i in range(lo, hi):
            if pat.search(self.lines[i]):
                return i + 1
        return lo + 1 if case is not None else None


def _limit(text: Any, name: str, kind: str, err: Callable[[str, str], PlanError]) -> Limit:
    key = f"limits.{name}"
    if name not in MEASUREMENTS[kind]:
        raise err(key, f"{kind} cases measure {', '.join(MEASUREMENTS[kind])}; not {name!r}")
    if isinstance(text, bool) or not isinstance(text, str):
        raise err(key, f'a limit is a string like "<= 0.1", got {text!r}')
    m = _LIMIT_RE.fullmatch(text)
    if not m:
        raise err(key, f"cannot read {text!r}: want an operator (<=, <, >=, >, ==) and a number")
    value = float(m.group(2))
    if not math.isfinite(value):  # "< 1e999" would pass everything
        raise err(key, f"{text!r}: the number is out of the float range")
    return Limit(name, m.group(1), value)


def _num(v: Any, key: str, err, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise err(key, f"must be a number, got {v!r}")
    if not lo <= v <= hi:
        raise err(key, f"must be within [{lo:g}, {hi:g}], got {v!r}")
    return float(v)


_CASE_KEYS: dict[str, dict[str, Any]] = {
    "step": {"axis": None, "amplitude_rad": None, "duration_s": 0.5},
    "stabilization": {"profile": None, "duration_s": 7.0, "window_start_s": 2.0, "window_s": 5.0},
    "frequency_response": {
        "axis": None,
        "amplitude_rad": 1e-3,
        "f0_hz": 0.5,
        "f1_hz": 40.0,
        "duration_s": 8.0,
    },
    "fault_reaction": {"profile": "still", "fault": None, "duration_s": 1.0, "rearm_at_s": ()},
}
"""Each kind's keys with their defaults: None is required, () is optional with no value."""


def _case(i: int, raw: Any, lines: _Lines, path: Path) -> Case:
    def err(key: str, reason: str) -> PlanError:
        return PlanError(path, lines.of(key.split(".")[0], case=i), f"cases[{i}].{key}", reason)

    if not isinstance(raw, dict):
        raise PlanError(path, None, f"cases[{i}]", "must be a table ([[cases]])")
    kind = raw.get("kind")
    if kind not in CASE_KINDS:
        raise err("kind", f"must be one of {', '.join(CASE_KINDS)}; got {kind!r}")
    allowed = {"name", "kind", "limits", *_CASE_KEYS[kind]}
    for key in raw:
        if key not in allowed:
            raise err(key, f"not a key of a {kind} case (keys: {', '.join(sorted(allowed))})")
    params: dict[str, Any] = {}
    for key, default in _CASE_KEYS[kind].items():
        if key not in raw and default is None:
            raise err(key, f"required for a {kind} case")
        params[key] = raw.get(key, None if default == () else default)
    if kind == "step":
        if params["axis"] not in AXES:
            raise err("axis", f"must be one of {', '.join(AXES)}; got {params['axis']!r}")
        params["amplitude_rad"] = _num(params["amplitude_rad"], "amplitude_rad", err, -0.7, 0.7)
        if params["amplitude_rad"] == 0:
            raise err("amplitude_rad", "a step needs a non-zero amplitude")
    if kind == "frequency_response":
        if params["axis"] not in ("pitch", "yaw"):
            raise err("axis", f"the LOS axis: pitch or yaw; got {params['axis']!r}")
        params["amplitude_rad"] = _num(params["amplitude_rad"], "amplitude_rad", err, 1e-6, 0.2)
        params["f0_hz"] = _num(params["f0_hz"], "f0_hz", err, 0.01, 100)
        params["f1_hz"] = _num(params["f1_hz"], "f1_hz", err, 0.01, 125)
        if not params["f1_hz"] > params["f0_hz"]:
            raise err("f1_hz", "must be above f0_hz")
    if "profile" in params and (
        not isinstance(params["profile"], str) or params["profile"] not in DISTURBANCES
    ):
        raise err(
            "profile",
            f"must be one of {', '.join(sorted(DISTURBANCES))}; got {params['profile']!r}",
        )
    params["duration_s"] = _num(params["duration_s"], "duration_s", err, 0.05, 3600)
    if kind == "stabilization":
        params["window_start_s"] = _num(params["window_start_s"], "window_start_s", err, 0, 3600)
        params["window_s"] = _num(params["window_s"], "window_s", err, 0.01, 3600)
        if params["window_start_s"] + params["window_s"] > params["duration_s"] + 1e-9:
            raise err("window_s", "the window ends after the case's duration_s")
    if kind == "fault_reaction":
        f = params["fault"]
        if (
            not isinstance(f, dict)
            or not isinstance(f.get("kind"), str)
            or f["kind"] not in FAULT_KINDS
        ):
            raise err("fault", f"an inline table with kind = one of {', '.join(FAULT_KINDS)}")
        try:
            parse_fault("fault", f, params["duration_s"])
        except ScenarioError as exc:
            raise err(exc.key, exc.reason) from None
        if params["rearm_at_s"] is not None:
            params["rearm_at_s"] = _num(
                params["rearm_at_s"], "rearm_at_s", err, 0.0, params["duration_s"]
            )
    limits_raw = raw.get("limits", {})
    if not isinstance(limits_raw, dict) or not limits_raw:
        raise err("limits", 'a case needs limits, e.g. { settling_time_s = "<= 0.1" }')
    limits = tuple(_limit(v, k, kind, err) for k, v in limits_raw.items())
    name = raw.get("name", f"{kind}-{i}")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}", name):
        raise err("name", f"1–64 letters, digits, . _ -; got {name!r}")
    return Case(name, kind, params, limits, lines.of("kind", case=i))


def load_plan(path: str | Path) -> Plan:
    """Read and check a plan; PlanError (file:line: key: reason) on anything wrong."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanError(path, None, "file", f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise PlanError(path, None, "file", f"not UTF-8 text: {exc.reason}") from None
    lines = _Lines(text)
    try:
        data = parse_toml(text)
    except TomlDocError as exc:
        line = exc.line if exc.key == "toml" else lines.of(leaf_key(exc.key))
        raise PlanError(path, line, exc.key, exc.reason) from None
    known = {"plan", "bench", "board", "cases"}
    for key in data:
        if key not in known:
            raise PlanError(
                path, lines.of(key), key, f"unknown table (known: {', '.join(sorted(known))})"
            )
    for table in ("plan", "bench", "board"):
        if not isinstance(data.get(table, {}), dict):
            raise PlanError(path, lines.of(table), table, f"must be a table ([{table}])")
    plan = data.get("plan", {})
    bench = data.get("bench", {})
    board = data.get("board", {})
    target = bench.get("target", "local")
    if target not in ("local", "zenoh"):
        raise PlanError(
            path,
            lines.of("target", table="bench"),
            "bench.target",
            f'"local" (start a bench here) or "zenoh" (connect); got {target!r}',
        )
    from bench.dut import CONTROLLERS, VARIANTS

    def board_choice(key: str, default: str, choices: tuple[str, ...]) -> str:
        value = board.get(key, default)
        if value not in choices:
            raise PlanError(
                path,
                lines.of(key, table="board"),
                f"board.{key}",
                f"must be one of {', '.join(choices)}; got {value!r}",
            )
        return value

    clock = board_choice("clock", "lockstep", CLOCKS)
    controller = board_choice("controller", "stabilizer", CONTROLLERS)
    variant = board_choice("variant", "none", VARIANTS)
    comparisons = board.get("compare_with", [])
    if not isinstance(comparisons, list):
        raise PlanError(
            path,
            lines.of("compare_with", table="board"),
            "board.compare_with",
            f"a list of controllers, got {comparisons!r}",
        )
    comparisons = tuple(comparisons)
    for c in comparisons:
        if c not in CONTROLLERS:
            raise PlanError(
                path,
                lines.of("compare_with", table="board"),
                "board.compare_with",
                f"{c!r} is not a controller ({', '.join(CONTROLLERS)})",
            )
    fog_config = None
    if "fog_config" in bench:
        from bench.fog_config import FogConfigError, load_fog_config

        where = lines.of("fog_config", table="bench")
        fog_config = path.parent / str(bench["fog_config"])
        if target != "local":
            raise PlanError(path, where, "bench.fog_config", "only a local bench takes one")
        try:
            load_fog_config(fog_config)
        except FogConfigError as exc:
            raise PlanError(path, where, "bench.fog_config", str(exc)) from None
    raw_cases = data.get("cases")
    if not isinstance(raw_cases, list) or not raw_cases:
        raise PlanError(path, None, "cases", "a plan needs at least one [[cases]] table")
    cases = tuple(_case(i, c, lines, path) for i, c in enumerate(raw_cases))
    names = [c.name for c in cases]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise PlanError(
                path, lines.of("name", case=i), f"cases[{i}].name", f"{n!r} is used twice"
            )

    def text(table: dict, name: str, key: str, default: str, empty: bool = False) -> str:
        v = table.get(key, default)
        if not isinstance(v, str) or not (v or empty):
            raise PlanError(
                path, lines.of(key, table=name), f"{name}.{key}", f"a non-empty string; got {v!r}"
            )
        return v

    bench_id = text(bench, "bench", "bench_id", "bench")
    try:
        validate_bench_id(bench_id)
    except ValueError as exc:
        where = lines.of("bench_id", table="bench")
        raise PlanError(path, where, "bench.bench_id", str(exc)) from None
    return Plan(
        path,
        text(plan, "plan", "name", path.stem, empty=True) or path.stem,
        target,
        text(bench, "bench", "connect", "tcp/127.0.0.1:7447"),
        bench_id,
        controller,
        clock,
        cases,
        variant,
        comparisons,
        fog_config,
    )
