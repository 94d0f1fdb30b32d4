"""Plans: the default one loads; a wrong one is refused with file, line and key."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from bench.plan import PlanError, load_plan

DEFAULT = Path(__file__).resolve().parents[2] / "bench" / "plans" / "default.toml"

GOOD = """\
[plan]
name = "t"

[[cases]]
name = "s1"
kind = "step"
axis = "oe"
amplitude_rad = 0.3
limits = { settling_time_s = "<= 0.1", overshoot_pct = "< 10" }

[[cases]]
name = "h1"
kind = "stabilization"
profile = "thesis_1"
duration_s = 3.0
window_start_s = 2.0
window_s = 1.0
limits = { los_pp_pitch_urad = "<= 1000" }
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "plan.toml"
    p.write_text(textwrap.dedent(text))
    return p


def test_the_default_plan_has_the_thesis_experiments() -> None:
    plan = load_plan(DEFAULT)
    kinds = [c.kind for c in plan.cases]
    assert kinds.count("step") == 8 and kinds.count("stabilization") == 5
    assert kinds.count("fault_reaction") >= 4 and kinds.count("frequency_response") == 2
    steps = {(c.params["axis"], c.params["amplitude_rad"]) for c in plan.cases if c.kind == "step"}
    assert steps == {(a, x) for a in ("oa", "oe", "ie", "ia") for x in (0.3, 0.5)}


def test_a_good_plan_loads(tmp_path: Path) -> None:
    plan = load_plan(_write(tmp_path, GOOD))
    assert [c.name for c in plan.cases] == ["s1", "h1"]
    s1 = plan.cases[0]
    assert s1.line == 6 and str(s1.limits[0]) == "<= 0.1"
    assert s1.limits[0].check(0.08) and not s1.limits[0].check(0.12)


@pytest.mark.parametrize(
    ("old", "new", "line", "key", "words"),
    [
        ('axis = "oe"', 'axis = "ee"', 7, "cases[0].axis", "must be one of oa, oe, ie, ia"),
        ('axis = "oe"', 'axis = "oe"\nspeed = 3', 8, "cases[0].speed", "not a key of a step case"),
        ('"<= 0.1"', '"about 0.1"', 9, "cases[0].limits.settling_time_s", "cannot read"),
        ("settling_time_s", "settle_s", 9, "cases[0].limits.settle_s", "step cases measure"),
        ("amplitude_rad = 0.3\n", "", None, "cases[0].amplitude_rad", "required"),
        ('profile = "thesis_1"', 'profile = "thesis_7"', 14, "cases[1].profile", "must be one of"),
        ("window_s = 1.0", "window_s = 2.0", 17, "cases[1].window_s", "ends after"),
        ('name = "h1"', 'name = "s1"', 12, "cases[1].name", "used twice"),
        ("[plan]", "[plans]", 1, "plans", "unknown table"),
        ('name = "t"', 'name = "t', 2, "toml", ""),
    ],
)
def test_errors_name_the_file_line_and_key(tmp_path, old, new, line, key, words) -> None:
    path = _write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(PlanError) as info:
        load_plan(path)
    err = info.value
    assert err.key == key, str(err)
    assert words in err.reason, str(err)
    if line is not None:
        assert err.line == line, str(err)
        assert str(err).startswith(f"{path}:{line}: {key}: ")


def test_a_missing_file_is_a_plan_error(tmp_path: Path) -> None:
    with pytest.raises(PlanError, match="cannot read"):
        load_plan(tmp_path / "nope.toml")


def test_a_measured_gyro_is_named_and_checked_by_the_plan(tmp_path: Path) -> None:
    from bench.fog_config import save_fog_config
    from plant_sim.fog import FogParams

    save_fog_config(tmp_path / "fog.json", FogParams.ideal())
    text = GOOD.replace(
        '[plan]\nname = "t"\n', '[plan]\nname = "t"\n\n[bench]\nfog_config = "fog.json"\n'
    )
    plan = load_plan(_write(tmp_path, text))
    assert plan.fog_config == tmp_path / "fog.json"
    (tmp_path / "fog.json").write_text('{"schema": "losbench.fog_config", "version": 1, '
                                       '"params": {"filter_order": 5}}')  # fmt: skip
    with pytest.raises(PlanError) as info:
        load_plan(_write(tmp_path, text))
    assert info.value.key == "bench.fog_config" and info.value.line == 5
    assert "filter_order must be 1 or 2" in info.value.reason


@pytest.mark.parametrize(
    ("table", "value", "key"),
    [
        ("[bench]\nbench_id = [1]\n", None, "bench.bench_id"),
        ('[bench]\nbench_id = "a/b"\n', None, "bench.bench_id"),
        ("[bench]\nconnect = 7447\n", None, "bench.connect"),
    ],
)
def test_bench_names_must_be_strings(tmp_path: Path, table, value, key) -> None:
    text = GOOD.replace('[plan]\nname = "t"\n', f'[plan]\nname = "t"\n\n{table}')
    with pytest.raises(PlanError) as info:
        load_plan(_write(tmp_path, text))
    assert info.value.key == key and info.value.line == 5
