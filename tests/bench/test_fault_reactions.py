"""The default plan's fault-reaction cases: the emulated board passes every one, and each
deliberately broken variant fails one, with the measurement that caught it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.cli import main

DEFAULT = Path(__file__).resolve().parents[2] / "bench" / "plans" / "default.toml"


def _run(tmp_path: Path, *extra: str) -> tuple[int, dict]:
    out = tmp_path / "out"
    code = main(["run", str(DEFAULT), "--no-compare", "--out", str(out), *extra])
    return code, json.loads((out / "results.json").read_text())


def _value(case: dict, name: str) -> float:
    return next(m["value"] for m in case["measurements"] if m["name"] == name)


def test_the_good_board_passes_every_fault_reaction(tmp_path: Path, capsys) -> None:
    code, res = _run(tmp_path, "--select", "fault-*", "--jobs", "2")
    printed = capsys.readouterr().out
    cases = {c["case"]: c for c in res["cases"]}
    assert code == 0 and res["passed"], printed
    assert len(cases) >= 11 and all(c["kind"] == "fault_reaction" for c in cases.values())
    rec = cases["fault-gyro-recovery"]
    assert 0 < _value(rec, "recovered_ms") <= 300 and _value(rec, "fault_reported_ms") <= 20
    assert _value(cases["fault-gyro-frame-lost"], "board_faulted") == 0
    assert _value(cases["fault-drive-idle"], "board_faulted") == 1
    cycle = cases["fault-board-power-cycle"]
    assert 0 < _value(cycle, "recovered_ms") <= 1000 and _value(cycle, "drives_idle_ms") <= 150


@pytest.mark.parametrize(
    ("variant", "case", "measurement"),
    [
        ("wrong_sign", "fault-base-shock", "los_max_urad_during"),
        ("unstable", "fault-gyro-frame-lost", "los_max_urad_during"),
        ("late", "fault-base-shock", "los_max_urad_during"),
        ("noisy", "fault-gyro-noise-burst", "los_max_urad_during"),
    ],
)
def test_each_broken_variant_fails_a_fault_reaction(
    tmp_path: Path, capsys, variant: str, case: str, measurement: str
) -> None:
    code, res = _run(tmp_path, "--select", case, "--fault", variant)
    capsys.readouterr()
    (c,) = res["cases"]
    assert code == 1 and c["verdict"] == "FAIL"
    assert measurement in c["why"]


def test_a_silent_board_fails_the_fault_reactions_as_never_armed(tmp_path: Path, capsys) -> None:
    code, res = _run(tmp_path, "--select", "fault-drive-idle", "--fault", "silent")
    capsys.readouterr()
    assert code == 1 and "never armed" in res["cases"][0]["why"]
