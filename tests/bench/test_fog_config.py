"""FOG configurations on disk: round trip, and every bad file refused with file and field."""

from __future__ import annotations

import json

import pytest

from bench.fog_config import FogConfigError, load_fog_config, save_fog_config
from plant_sim.fog import FogParams


def test_a_configuration_round_trips_every_field(tmp_path) -> None:
    p = FogParams.from_datasheet(
        arw_deg_sqrt_h=0.02, bias_instability_deg_h=0.1, bias_deg_h=(1, 2, 3),
        scale_factor_ppm=(10, 20, 30), misalignment_mrad=((0, 0.1, 0.2), (0.3, 0, 0.4),
        (0.5, 0.6, 0)), bandwidth_hz=300.0, filter_order=2, latency_s=2e-3,
    )  # fmt: skip
    path = save_fog_config(tmp_path / "fog.json", p, {"run": "x"})
    assert load_fog_config(path) == p
    doc = json.loads(path.read_text())
    assert doc["schema"] == "losbench.fog_config" and doc["provenance"] == {"run": "x"}


def _write(tmp_path, doc) -> str:
    path = tmp_path / "fog.json"
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return str(path)


GOOD = {"schema": "losbench.fog_config", "version": 1, "params": {}}


@pytest.mark.parametrize(
    ("doc", "words"),
    [
        ("{not json", "not JSON"),
        ({**GOOD, "schema": "other"}, "schema"),
        ({**GOOD, "version": 2}, "version: want 1"),
        ({**GOOD, "extra": 1}, "extra: unknown member"),
        ({**GOOD, "params": {"arw": 1}}, "params.arw: unknown FOG parameter"),
        ({**GOOD, "params": {"filter_order": 3}}, "filter_order must be 1 or 2"),
        ({**GOOD, "params": {"latency_s": -1}}, "latency_s must be finite and ≥ 0"),
        ({**GOOD, "params": {"bandwidth_hz": True}}, "bandwidth_hz: must be a number"),
        ({**GOOD, "params": {"temperature": 3}}, "temperature: must be an object"),
        ({**GOOD, "params": []}, "params: must be an object"),
    ],
)
def test_bad_configurations_are_refused_naming_the_field(tmp_path, doc, words) -> None:
    path = _write(tmp_path, doc)
    with pytest.raises(FogConfigError) as err:
        load_fog_config(path)
    assert str(err.value).startswith(path) and words in str(err.value)


def test_a_missing_file_is_named(tmp_path) -> None:
    with pytest.raises(FogConfigError, match="no such file"):
        load_fog_config(tmp_path / "none.json")
