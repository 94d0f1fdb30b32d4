"""`bench run` against the emulated board: the good board passes; each deliberately broken
variant fails, and the report names the case and the measurement that caught it."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from bench.cli import main

PLAN = """\
[plan]
name = "small"

[[cases]]
name = "step-oe"
kind = "step"
axis = "oe"
amplitude_rad = 0.3
duration_s = 0.4
limits = { settling_time_s = "<= 0.1", overshoot_pct = "< 10" }

[[cases]]
name = "hold-1"
kind = "stabilization"
profile = "thesis_1"
duration_s = 3.0
window_start_s = 2.0
window_s = 1.0
limits = { los_pp_pitch_urad = "<= 1000", los_pp_yaw_urad = "<= 1000" }

[[cases]]
name = "gyro-dropout"
kind = "fault_reaction"
fault = { kind = "gyro.silence", at_s = 0.3, duration_s = 0.2 }
limits = { torques_zero_ms = "<= 10", drives_idle_ms = "<= 20" }
"""


def _run(tmp_path: Path, *extra: str) -> tuple[int, dict, Path]:
    plan = tmp_path / "plan.toml"
    plan.write_text(PLAN)
    out = tmp_path / "out"
    code = main(["run", str(plan), "--out", str(out), *extra])
    return code, json.loads((out / "results.json").read_text()), out


def _case(results: dict, name: str) -> dict:
    return next(c for c in results["cases"] if c["case"] == name)


def test_the_good_board_passes_and_the_reports_are_written(tmp_path: Path, capsys) -> None:
    code, res, out = _run(tmp_path)
    printed = capsys.readouterr().out
    assert code == 0 and res["passed"], printed
    assert "3 of 3 cases passed" in printed
    assert res["simulated_s"] > 4.0 and res["wall_s"] > 0
    step = _case(res, "step-oe")
    settle = next(m for m in step["measurements"] if m["name"] == "settling_time_s")
    assert settle["passed"] and settle["value"] <= 0.1 and settle["limit"] == "<= 0.1"
    suite = ET.parse(out / "junit.xml").getroot()
    assert suite.get("tests") == "3" and suite.get("failures") == "0"
    assert len(list((out / "runs").glob("*/record.mcap"))) == 3
    report = (out / "report.html").read_text()
    assert report.count("<svg") == 3, "a plot per case"
    assert "3 of 3 cases passed" in report and "settling limit 0.1 s" in report
    for name in ("step-oe", "hold-1", "gyro-dropout"):
        assert f"<figure id='{name}'>" in report


@pytest.mark.parametrize(
    ("variant", "case", "measurement"),
    [
        ("wrong_sign", "hold-1", "los_pp_yaw_urad"),
        ("unstable", "step-oe", "overshoot_pct"),
        ("late", "hold-1", "los_pp_pitch_urad"),
        ("noisy", "hold-1", "los_pp_pitch_urad"),
    ],
)
def test_a_broken_board_fails_with_the_case_and_measurement(
    tmp_path: Path, capsys, variant: str, case: str, measurement: str
) -> None:
    code, res, out = _run(tmp_path, "--fault", variant)
    printed = capsys.readouterr().out
    assert code == 1 and not res["passed"]
    assert f"BROKEN VARIANT {variant}" in printed
    c = _case(res, case)
    assert c["verdict"] == "FAIL", c["why"]
    failed = [m["name"] for m in c["measurements"] if m["limit"] and not m["passed"]]
    assert measurement in failed and measurement in c["why"]
    suite = ET.parse(out / "junit.xml").getroot()
    assert int(suite.get("failures")) >= 1


def test_a_silent_board_fails_as_never_armed(tmp_path: Path, capsys) -> None:
    code, res, _ = _run(tmp_path, "--fault", "silent", "--select", "step-*")
    assert code == 1
    c = _case(res, "step-oe")
    assert c["verdict"] == "FAIL" and "never armed" in c["why"]


def test_a_bad_plan_is_refused_before_anything_runs(tmp_path: Path, capsys) -> None:
    plan = tmp_path / "bad.toml"
    plan.write_text(PLAN.replace('axis = "oe"', 'axis = "up"'))
    assert main(["run", str(plan), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{plan}:7: cases[0].axis: must be one of" in err
    assert not (tmp_path / "o").exists()


def test_jobs_run_cases_on_bench_processes_in_parallel(tmp_path: Path, capsys) -> None:
    code, res, out = _run(tmp_path, "--jobs", "2", "--repeat", "2", "--select", "step-*")
    assert code == 0, capsys.readouterr().out
    assert [c["case"] for c in res["cases"]] == ["step-oe#1", "step-oe#2"]
    assert all(c["verdict"] == "PASS" for c in res["cases"])
    assert len(list((out / "runs").glob("*/record.mcap"))) == 2


def test_a_frequency_response_case_measures_bandwidth_and_margin(tmp_path: Path, capsys) -> None:
    plan = tmp_path / "fr.toml"
    plan.write_text(
        '[plan]\nname = "fr"\n\n[[cases]]\nname = "fr-yaw"\nkind = "frequency_response"\n'
        'axis = "yaw"\namplitude_rad = 0.01\nf0_hz = 0.5\nf1_hz = 25.0\nduration_s = 6.0\n'
        'limits = { bandwidth_hz = ">= 5", phase_margin_deg = ">= 30" }\n'
    )
    out = tmp_path / "out"
    assert main(["run", str(plan), "--out", str(out)]) == 0, capsys.readouterr().out
    res = json.loads((out / "results.json").read_text())
    m = {x["name"]: x["value"] for x in res["cases"][0]["measurements"]}
    assert 8 < m["bandwidth_hz"] < 20 and 45 < m["phase_margin_deg"] < 90
    assert "LOS yaw command" in (out / "report.html").read_text(), "its Bode plot"
    # a board too slow for the limit fails on it
    assert main(["run", str(plan), "--out", str(tmp_path / "o2"), "--fault", "late"]) == 1


def test_the_comparison_puts_the_thesis_tables_next_to_ours(tmp_path: Path, capsys) -> None:
    plan = tmp_path / "cmp.toml"
    plan.write_text(
        PLAN.replace(
            '[plan]\nname = "small"\n', '[plan]\nname = "cmp"\n\n[board]\ncompare_with = ["smc"]\n'
        )
    )
    out = tmp_path / "out"
    main(["run", str(plan), "--out", str(out), "--select", "step-*", "--select", "hold-*"])
    printed = capsys.readouterr().out
    assert "comparison (same cases, other controllers)" in printed and "smc" in printed
    html = (out / "report.html").read_text()
    for table in ("Tables 5.3–5.6", "Table 5.6", "thesis auto PID"):
        assert table in html
    assert "0.038 / 0" in html, "the thesis's auto-PID OE step (Table 5.3)"
    assert "7000 / 300" in html, "the thesis's auto-PID disturbance-1 p-p (Table 5.5), µrad"
