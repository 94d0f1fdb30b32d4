"""Fuzzing the bench's file and request parsers (issue 8): each raises only its documented error.

Targets: acceptance plans (`load_plan`: PlanError), rate-table profiles (`parse_profile`:
ProfileError), FOG configurations (`load_fog_config`: FogConfigError) and scenarios
(`parse_scenario` / `parse_fault`: ScenarioError). Inputs are random text and bytes, and
structured documents: a valid document built by hypothesis, then one mutation (a value replaced
by any TOML / JSON value, huge integers, inf and NaN included; a key deleted; an unknown key
added), written out as TOML or JSON. What is accepted must also be sound (names that match the
documented pattern, finite limits, a profile whose rate and angle are finite). The bench.*
entries of tests/vectors/fuzz_regressions.json are replayed here.

``LOSBENCH_FUZZ_SCALE=20 pytest tests/bench/test_fuzz_parsers.py`` fuzzes 20 times longer.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import os
import re
import tempfile
import time
from collections.abc import Callable, Iterator
from datetime import timedelta
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bench.fog_config import FogConfigError, load_fog_config, params_to_dict
from bench.plan import MEASUREMENTS, Plan, PlanError, load_plan
from bench.scenario import AXES, FAULT_KINDS, ScenarioError, parse_fault, parse_scenario
from bench.table_profile import ProfileError, TableProfile, parse_profile
from controllers.board import CONTROLLERS, VARIANTS
from plant_sim.fog import FogParams
from plant_sim.profiles import DISTURBANCES

SCALE = max(1, int(os.environ.get("LOSBENCH_FUZZ_SCALE", "1")))
NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
"""What plans and scenarios document for case, scenario and client names."""


def fuzz(examples: int) -> settings:
    return settings(
        max_examples=examples * SCALE,
        deadline=timedelta(seconds=1),
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


def within(seconds: float, fn: Callable[..., Any], *args: Any) -> Any:
    start = time.perf_counter()
    result = fn(*args)
    took = time.perf_counter() - start
    assert took < seconds, f"{getattr(fn, '__name__', fn)} took {took:.2f} s"
    return result


@pytest.fixture(scope="module")
def workdir() -> Iterator[Path]:
    """A directory with a good and a bad FOG configuration for plans to point at."""
    with tempfile.TemporaryDirectory(prefix="fuzz_parsers_") as d:
        path = Path(d)
        (path / "fog.json").write_text(
            json.dumps({"schema": "losbench.fog_config", "version": 1, "params": {}})
        )
        (path / "bad.json").write_text('{"schema": "losbench.fog_config", "version": 2}')
        yield path


# --- writing TOML -----------------------------------------------------------------------------


def _toml_string(text: str) -> str:
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_string(key)


class HugeHex:
    """0xfff...f with `digits` digits in TOML: an integer str() and repr() refuse (> 4300 decimal
    digits), which hypothesis cannot print either, hence this stand-in."""

    def __init__(self, digits: int) -> None:
        self.digits = digits

    def __repr__(self) -> str:
        return f"HugeHex({self.digits})"


def toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, HugeHex):
        return "0x" + "f" * value.digits
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, dt.datetime | dt.date | dt.time):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def toml_document(doc: dict[str, Any]) -> str:
    """TOML text of `doc`: top-level values, then [tables], then [[arrays of tables]]."""

    def is_table_array(v: Any) -> bool:
        return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)

    lines = [
        f"{_toml_key(k)} = {toml_value(v)}"
        for k, v in doc.items()
        if not isinstance(v, dict) and not is_table_array(v)
    ]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{_toml_key(k)}]")
            lines += [f"{_toml_key(kk)} = {toml_value(vv)}" for kk, vv in v.items()]
        elif is_table_array(v):
            for item in v:
                lines.append(f"[[{_toml_key(k)}]]")
                lines += [f"{_toml_key(kk)} = {toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


toml_scalars = st.one_of(
    st.booleans(),
    st.integers(),
    st.integers(-(2**63), 2**63 - 1),
    st.sampled_from([2**63, -(2**63) - 1, 2**64, 10**400, -(10**400), 0, -1]),
    st.just(HugeHex(5000)),
    st.floats(),
    st.sampled_from([math.inf, -math.inf, math.nan, 5e-324, 1e308, -0.0]),
    st.text(max_size=12),
    st.sampled_from(["", "\n", "oa", "pitch", "still", "step", "<= 1", "< 1e999", "x\n"]),
    st.datetimes(),
)
toml_values = st.recursive(
    toml_scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner),
    max_leaves=8,
)
json_values = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(),
        st.sampled_from([10**400, -(10**400), 2**64]),
        st.floats(),
        st.text(max_size=10),
    ),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner),
    max_leaves=8,
)


@st.composite
def mutated(draw: st.DrawFn, doc: dict[str, Any], values: st.SearchStrategy) -> dict[str, Any]:
    """`doc` with one change somewhere in it: a value replaced, a key deleted or added."""
    doc = json.loads(json.dumps(doc, default=str))  # a deep copy
    node: Any = doc
    while True:
        children = list(node.items()) if isinstance(node, dict) else list(enumerate(node))
        nested = [(k, v) for k, v in children if isinstance(v, dict | list) and v]
        if not nested or draw(st.integers(0, 2)) == 0:
            break
        node = draw(st.sampled_from(nested))[1]
    action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
    if isinstance(node, dict):
        keys = list(node)
        if action == "add" or not keys:
            node[draw(st.sampled_from(["extra", "name", "kind", "1", "é"]))] = draw(values)
        elif action == "delete":
            del node[draw(st.sampled_from(keys))]
        else:
            node[draw(st.sampled_from(keys))] = draw(values)
    elif node:
        at = draw(st.integers(0, len(node) - 1))
        if action == "delete":
            del node[at]
        else:
            node[at] = draw(values)
    return doc


# --- plans ------------------------------------------------------------------------------------

limit_ops = st.sampled_from(["<=", "<", ">=", ">", "=="])


@st.composite
def limits(draw: st.DrawFn, kind: str) -> dict[str, str]:
    names = draw(st.lists(st.sampled_from(MEASUREMENTS[kind]), min_size=1, max_size=3, unique=True))
    return {n: f"{draw(limit_ops)} {draw(st.floats(-1e6, 1e6)):g}" for n in names}


@st.composite
def plan_cases(draw: st.DrawFn) -> dict[str, Any]:
    kind = draw(st.sampled_from(["step", "stabilization", "frequency_response", "fault_reaction"]))
    case: dict[str, Any] = {"kind": kind}
    if draw(st.booleans()):
        case["name"] = draw(st.from_regex(NAME_RE, fullmatch=True))
    if kind == "step":
        case["axis"] = draw(st.sampled_from(AXES))
        case["amplitude_rad"] = draw(st.sampled_from([0.1, -0.2, 0.7]))
    elif kind == "stabilization":
        case["profile"] = draw(st.sampled_from(sorted(DISTURBANCES)))
    elif kind == "frequency_response":
        case["axis"] = draw(st.sampled_from(["pitch", "yaw"]))
    else:
        case["fault"] = draw(
            st.sampled_from(
                [
                    {"kind": "gyro.silence", "at_s": 0.2, "duration_s": 0.3},
                    {"kind": "gyro.drop", "at_s": 0.1, "n": 5},
                    {"kind": "drive.error", "axis": "oe"},
                ]
            )
        )
    case["limits"] = draw(limits(kind))
    return case


@st.composite
def plan_documents(draw: st.DrawFn) -> dict[str, Any]:
    doc: dict[str, Any] = {"plan": {"name": draw(st.text(max_size=10))}}
    bench: dict[str, Any] = {"target": "local"}
    if draw(st.booleans()):
        bench["fog_config"] = draw(st.sampled_from(["fog.json", "bad.json", "none.json", "."]))
    doc["bench"] = bench
    doc["board"] = {
        "controller": draw(st.sampled_from(CONTROLLERS)),
        "clock": draw(st.sampled_from(["lockstep", "realtime"])),
        "variant": draw(st.sampled_from(VARIANTS)),
        "compare_with": draw(st.lists(st.sampled_from(CONTROLLERS), max_size=2)),
    }
    cases = draw(st.lists(plan_cases(), min_size=1, max_size=3))
    for i, case in enumerate(cases):
        case.setdefault("name", f"case-{i}")
        case["name"] = f"{case['name'][:50]}-{i}"
    doc["cases"] = cases
    return doc


def _load_plan(dir_: Path, data: str | bytes) -> Plan | None:
    path = dir_ / "plan.toml"
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8")
    try:
        plan = within(1.0, load_plan, path)
    except PlanError as exc:
        assert str(exc).startswith(str(path)), str(exc)
        return None
    for case in plan.cases:
        assert NAME_RE.fullmatch(case.name), case.name
        assert case.limits and all(math.isfinite(lim.value) for lim in case.limits), case
        assert math.isfinite(case.params["duration_s"])
    assert len({c.name for c in plan.cases}) == len(plan.cases)
    return plan


@fuzz(150)
@given(plan_documents())
def test_valid_plans_load(workdir: Path, doc: dict[str, Any]) -> None:
    ok = doc["bench"].get("fog_config", "fog.json") == "fog.json"
    assert (_load_plan(workdir, toml_document(doc)) is not None) == ok


@fuzz(400)
@given(plan_documents().flatmap(lambda d: mutated(d, toml_values)))
def test_mutated_plans_raise_only_plan_error(workdir: Path, doc: dict[str, Any]) -> None:
    _load_plan(workdir, toml_document(doc))


plan_lines = st.sampled_from(
    [
        "[plan]",
        "[bench]",
        "[board]",
        "[[cases]]",
        'name = "x"',
        'kind = "step"',
        'axis = "oa"',
        "amplitude_rad = 0.1",
        'limits = { rise_time_s = "< 1" }',
        "bench = 5",
        "cases = []",
        "[cases]",
        'fog_config = "fog.json"',
        "a = [[[[[[[[[[[[1]]]]]]]]]]]]",
        "x = 1979-05-27T07:32:00Z",
        "x = " + "9" * 5000,
        "x = 0x" + "f" * 5000,
    ]
)


@fuzz(300)
@given(
    st.one_of(
        st.text(max_size=200),
        st.lists(plan_lines | st.text(max_size=20), max_size=12).map("\n".join),
        st.binary(max_size=100),
    )
)
def test_any_plan_text_raises_only_plan_error(workdir: Path, data: str | bytes) -> None:
    _load_plan(workdir, data)


# --- rate-table profiles ----------------------------------------------------------------------

positive = st.floats(1e-3, 1e3)


@st.composite
def profile_segments(draw: st.DrawFn) -> dict[str, Any]:
    kind = draw(st.sampled_from(["plateaus", "hold", "sine", "chirp"]))
    if kind == "plateaus":
        seg = {
            "kind": kind,
            "levels_deg_s": draw(st.lists(st.floats(-500, 500), min_size=1, max_size=5)),
            "dwell_s": draw(positive),
        }
        if draw(st.booleans()):
            seg["ramp_s"] = draw(st.floats(0, 10))
        return seg
    if kind == "hold":
        return {
            "kind": kind,
            "rate_deg_s": draw(st.floats(-500, 500)),
            "duration_s": draw(positive),
        }
    if kind == "sine":
        return {
            "kind": kind,
            "amplitude_deg_s": draw(positive),
            "frequency_hz": draw(st.floats(1e-3, 5000)),
            "duration_s": draw(positive),
        }
    f0 = draw(st.floats(1e-3, 100))
    return {
        "kind": kind,
        "amplitude_deg_s": draw(positive),
        "f0_hz": f0,
        "f1_hz": f0 * draw(st.floats(1.5, 40)),
        "duration_s": draw(positive),
    }


@st.composite
def profile_documents(draw: st.DrawFn) -> dict[str, Any]:
    doc: dict[str, Any] = {}
    if draw(st.booleans()):
        doc["axis"] = draw(st.sampled_from(["x", "y", "z"]))
    if draw(st.booleans()):
        doc["description"] = draw(st.text(max_size=20))
    doc["segment"] = draw(st.lists(profile_segments(), min_size=1, max_size=3))
    return doc


def _parse_profile(text: str) -> TableProfile | None:
    try:
        profile = within(1.0, parse_profile, text, "fuzz.toml")
    except ProfileError as exc:
        assert str(exc).startswith("fuzz.toml"), str(exc)
        return None
    p = profile.profile
    assert math.isfinite(p.duration_s) and p.duration_s > 0
    t = np.linspace(0.0, p.duration_s, 7)
    with np.errstate(over="ignore"):  # angle() computes both sides of an np.where
        assert np.all(np.isfinite(p.rate(t))) and np.all(np.isfinite(p.angle(t))), text
    return profile


@fuzz(150)
@given(profile_documents())
def test_valid_profiles_parse(doc: dict[str, Any]) -> None:
    assert _parse_profile(toml_document(doc)) is not None


profile_values = toml_values | st.sampled_from(
    [1e308, -1e308, 1e-320, 5e-324, 86_400.0, 5_000.0, [1e308, -1e308], [10**400]]
)


@fuzz(400)
@given(profile_documents().flatmap(lambda d: mutated(d, profile_values)))
def test_mutated_profiles_raise_only_profile_error(doc: dict[str, Any]) -> None:
    _parse_profile(toml_document(doc))


profile_lines = st.sampled_from(
    [
        "[[segment]]",
        'kind = "hold"',
        'kind = "chirp"',
        "rate_deg_s = 1",
        "duration_s = 1",
        "amplitude_deg_s = 1",
        "f0_hz = 1",
        "f1_hz = 10",
        "levels_deg_s = [1, 2]",
        "dwell_s = 1",
        'axis = "z"',
        "segment = [1]",
        "segment = [{kind = 'hold'}]",
        "[segment]",
        "rate_deg_s = " + "9" * 5000,
        "dwell_s = 0x" + "f" * 5000,
    ]
)


@fuzz(300)
@given(
    st.one_of(
        st.text(max_size=200),
        st.lists(profile_lines | st.text(max_size=20), max_size=12).map("\n".join),
    )
)
def test_any_profile_text_raises_only_profile_error(text: str) -> None:
    _parse_profile(text)


# --- FOG configurations -----------------------------------------------------------------------


def _load_fog(dir_: Path, data: str | bytes) -> FogParams | None:
    path = dir_ / "fuzz_fog.json"
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8")
    try:
        params = within(1.0, load_fog_config, path)
    except FogConfigError as exc:
        assert str(exc).startswith(str(path)), str(exc)
        return None
    assert isinstance(params, FogParams)
    temp = params.temperature
    for v in (temp.start_c, temp.rise_c, temp.time_constant_s):
        assert not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
    for v in (params.bi_processes_per_decade, params.filter_order):
        assert not isinstance(v, bool) and isinstance(v, int)
    return params


@st.composite
def fog_documents(draw: st.DrawFn) -> dict[str, Any]:
    base = draw(st.sampled_from([FogParams(), FogParams.ideal()]))
    params = params_to_dict(base)
    params["temperature"] = dict(params["temperature"])
    keep = draw(st.lists(st.sampled_from(sorted(params)), unique=True))
    return {
        "schema": "losbench.fog_config",
        "version": 1,
        "params": {k: params[k] for k in keep},
        "provenance": {"run": draw(st.text(max_size=8))},
    }


@fuzz(100)
@given(fog_documents())
def test_valid_fog_configurations_load(workdir: Path, doc: dict[str, Any]) -> None:
    assert _load_fog(workdir, json.dumps(doc)) is not None


@fuzz(400)
@given(fog_documents().flatmap(lambda d: mutated(d, json_values)))
def test_mutated_fog_configurations_raise_only_fog_config_error(
    workdir: Path, doc: dict[str, Any]
) -> None:
    _load_fog(workdir, json.dumps(doc))


@fuzz(200)
@given(
    st.one_of(
        st.binary(max_size=100),
        st.text(max_size=100),
        json_values.map(json.dumps),
    )
)
def test_any_fog_configuration_bytes_raise_only_fog_config_error(
    workdir: Path, data: str | bytes
) -> None:
    _load_fog(workdir, data)


def test_fog_configuration_paths_that_are_not_files(workdir: Path) -> None:
    for path in (workdir, workdir / "a\0b", workdir / ("x" * 300), workdir / "none.json"):
        with pytest.raises(FogConfigError):
            load_fog_config(path)


# --- scenarios --------------------------------------------------------------------------------


@st.composite
def faults(draw: st.DrawFn) -> dict[str, Any]:
    kind = draw(st.sampled_from(sorted(FAULT_KINDS)))
    fault: dict[str, Any] = {"kind": kind, "at_s": draw(st.floats(0, 1))}
    if draw(st.booleans()):
        fault["duration_s"] = draw(st.floats(0, 10))
    for name, spec in FAULT_KINDS[kind].items():
        if spec.choices:
            fault[name] = draw(st.sampled_from(spec.choices))
        elif spec.integer:
            fault[name] = draw(st.integers(int(spec.lo), int(spec.hi)))
        else:
            fault[name] = draw(st.floats(spec.lo, spec.hi))
    return fault


@st.composite
def scenario_params(draw: st.DrawFn) -> dict[str, Any]:
    mode = draw(st.sampled_from(["hold", "step", "follow", "position"]))
    params: dict[str, Any] = {
        "name": draw(st.from_regex(NAME_RE, fullmatch=True)),
        "profile": draw(st.sampled_from(sorted(DISTURBANCES))),
        "duration_s": draw(st.floats(1.0, 3600)),
        "mode": mode,
        "clock": draw(st.sampled_from(["lockstep", "realtime"])),
        "controller": draw(st.sampled_from(CONTROLLERS)),
        "variant": draw(st.sampled_from(VARIANTS)),
        "faults": draw(st.lists(faults(), max_size=3)),
        "setpoint_rad": draw(st.floats(-3, 3)),
        "los_cmd_rad": [draw(st.floats(-1, 1)), draw(st.floats(-1, 1))],
    }
    if mode == "step":
        params["axis"] = draw(st.sampled_from(AXES))
    if mode == "follow" and draw(st.booleans()):
        params["los_sweep"] = {"axis": "pitch", "amplitude_rad": 1e-3, "f0_hz": 0.5, "f1_hz": 40}
    return params


def _parse_scenario(params: Any) -> None:
    try:
        scenario = within(1.0, parse_scenario, params, CONTROLLERS, VARIANTS)
    except ScenarioError:
        return
    assert NAME_RE.fullmatch(scenario.name) and NAME_RE.fullmatch(scenario.client)
    assert math.isfinite(scenario.duration_s)
    for fault in scenario.faults:
        assert 0 <= fault.at_s <= scenario.duration_s and math.isfinite(fault.duration_s)


@fuzz(150)
@given(scenario_params())
def test_valid_scenarios_parse(params: dict[str, Any]) -> None:
    """Valid in lockstep (some faults, e.g. board.power_off, are refused in real time)."""
    parse_scenario({**params, "clock": "lockstep"}, CONTROLLERS, VARIANTS)
    _parse_scenario({**params, "clock": "realtime"})


@fuzz(400)
@given(scenario_params().flatmap(lambda d: mutated(d, json_values)))
def test_mutated_scenarios_raise_only_scenario_error(params: dict[str, Any]) -> None:
    _parse_scenario(params)


@fuzz(200)
@given(json_values)
def test_any_scenario_request_raises_only_scenario_error(params: Any) -> None:
    _parse_scenario(params)


@fuzz(300)
@given(
    faults().flatmap(lambda f: mutated(f, json_values)) | json_values,
    st.sampled_from([0.0, 1.0, 3600.0, math.inf]),
)
def test_any_fault_raises_only_scenario_error(raw: Any, duration_s: float) -> None:
    try:
        fault = parse_fault("fault", raw, duration_s)
    except ScenarioError:
        return
    assert fault.kind in FAULT_KINDS and 0 <= fault.at_s <= duration_s


# --- regression vectors -----------------------------------------------------------------------

REGRESSIONS_PATH = Path(__file__).parents[1] / "vectors" / "fuzz_regressions.json"
REGRESSIONS: list[dict[str, Any]] = json.loads(REGRESSIONS_PATH.read_text(encoding="utf-8"))


def _entry_input(entry: dict[str, Any]) -> bytes:
    """The entry's bytes; "expand": [{"marker", "with", "times"}...] spells out a big input."""
    if "input_hex" in entry:
        return bytes.fromhex(entry["input_hex"])
    text = entry["input_text"]
    for e in entry.get("expand", ()):
        text = text.replace(e["marker"], e["with"] * e["times"])
    return text.encode("utf-8", "surrogatepass")


def _outcome(fn: Callable[[], Any]) -> str:
    try:
        result = fn()
    except Exception as exc:
        return type(exc).__name__
    return type(result).__name__


def _file_outcome(dir_: Path, name: str, data: bytes, load: Callable[[Path], Any]) -> str:
    path = dir_ / name
    path.write_bytes(data)
    return _outcome(lambda: load(path))


def _replay(entry: dict[str, Any], dir_: Path) -> str:
    data = _entry_input(entry)
    target = entry["target"]
    if target == "bench.plan.load_plan":
        return _file_outcome(dir_, "plan.toml", data, load_plan)
    if target == "bench.table_profile.parse_profile":
        return _outcome(lambda: parse_profile(data.decode("utf-8")))
    if target == "bench.fog_config.load_fog_config":
        return _file_outcome(dir_, "fog_regression.json", data, load_fog_config)
    if target == "bench.fog_config.load_fog_config[path]":  # the input is a path in `dir_`
        return _outcome(lambda: load_fog_config(dir_ / data.decode("utf-8")))
    if target == "bench.scenario.parse_scenario":
        params = json.loads(data)
        return _outcome(lambda: parse_scenario(params, CONTROLLERS, VARIANTS))
    if target == "bench.scenario.parse_fault":
        raw = json.loads(data)
        return _outcome(lambda: parse_fault("fault", raw, 10.0))
    raise AssertionError(f"no replay for target {target!r}")


BENCH_ENTRIES = [e for e in REGRESSIONS if e["target"].startswith("bench.")]


@pytest.mark.parametrize("entry", BENCH_ENTRIES, ids=lambda e: f"{e['target']}:{e['found'][:40]}")
def test_regression_vector(workdir: Path, entry: dict[str, Any]) -> None:
    big = sum(e["times"] for e in entry.get("expand", ())) > 1_000_000
    limit = 3.0 if big else 1.0  # a 10 MB document takes ~0.8 s to parse alone
    assert within(limit, _replay, entry, workdir) == entry["expect"]
