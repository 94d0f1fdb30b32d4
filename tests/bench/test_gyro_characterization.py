"""Characterization recovers a FOG model of known parameters from runs on the emulated table.

The issue's bounds: scale factor within 10 ppm, bias within 0.05 °/h on a long run, ARW and bias
instability within 10 %, bandwidth within 5 %. The runs are the FOG model on the emulated table,
vectorized (no wire here: the wire is tests/bench/test_ratetable.py).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from bench.fog_config import load_fog_config
from bench.gyro_characterization import characterize, write_outputs
from bench.ratetable import RateTableData
from plant_sim.fog import FogModel, FogParams, rate_to_deg_per_h
from plant_sim.rate_table import ChirpRate, Hold, Plateaus, ProfileSequence, RateTable

D2R = math.pi / 180.0
LEVELS = [0, 1, -1, 10, -10, 100, -100, 300, -300]


def _run(profile, fog: FogParams, fs: float, seed: int = 0, axis: str = "z") -> RateTableData:
    t, _, out = RateTable(profile, FogModel(fog, fs, seed=seed), axis).run()
    table = profile.mean_rate(t - 1.0 / fs, t)
    return RateTableData(t, out, table, np.arange(len(t)), fs, axis)


def test_scale_factor_nonlinearity_and_cross_axis_are_recovered() -> None:
    fog = FogParams()
    prof = Plateaus([v * D2R for v in LEVELS], dwell_s=5.0, ramp_s=1.0)
    c = characterize(_run(prof, fog, 1000.0), prof)
    sf = c.scale_factor
    assert sf is not None and c.plateau_source == "profile"
    assert abs(sf.scale_factor_error_ppm - fog.scale_factor_error[2] / 1e-6) < 10.0
    assert sf.scale_factor_sigma / 1e-6 < 1.0
    assert abs(sf.nonlinearity_ppm) < 5.0 and abs(sf.asymmetry_ppm) < 5.0
    # the misalignment column of the table axis: M[x][z], M[y][z]
    assert c.cross_axis["x"] == pytest.approx(fog.misalignment_rad[0][2], abs=5e-6)
    assert c.cross_axis["y"] == pytest.approx(fog.misalignment_rad[1][2], abs=5e-6)


def test_bias_within_0_05_deg_per_h_on_an_hour_at_rest() -> None:
    """Bias instability off here: its slow terms are a random turn-on bias of about 2·B
    (the model draws them from their stationary distribution), which no run can tell from the
    constant bias; ARW alone leaves σ = N/√T = 0.012 °/h after an hour."""
    fog = dataclasses.replace(FogParams(), bias_instability_rad_s=0.0)
    prof = Hold(0.0, 3600.0)
    c = characterize(_run(prof, fog, 100.0, seed=4), prof)
    for i, a in enumerate("xyz"):
        err = rate_to_deg_per_h(c.bias_rad_s[a] - fog.bias_rad_s[i])
        assert abs(err) < 0.05, (a, err)
        assert rate_to_deg_per_h(c.bias_sigma_rad_s[a]) == pytest.approx(0.012, rel=0.15)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_arw_and_bias_instability_within_10_percent_on_a_long_run(seed: int) -> None:
    """11.6 days at rest at 2 Hz: the model's flicker floor is flat from 30 s to 10⁵ s and the
    ARW line falls under it only past 10³ s, so a day is not enough to read B to 10 %."""
    fog = FogParams()
    prof = Hold(0.0, 1.0e6)
    c = characterize(_run(prof, fog, 2.0, seed=seed), prof)
    n = c.noise["z"]
    assert n.arw_rad_sqrt_s == pytest.approx(fog.arw_rad_sqrt_s, rel=0.10)
    assert n.bias_instability_rad_s == pytest.approx(fog.bias_instability_rad_s, rel=0.10)


def test_a_short_static_run_gives_no_bias_instability_and_says_why() -> None:
    prof = Hold(0.0, 120.0)
    c = characterize(_run(prof, FogParams(), 1000.0), prof)
    assert c.noise["z"].bias_instability_rad_s is None
    assert any("no bias-instability floor" in n for n in c.notes)
    assert c.noise["z"].arw_rad_sqrt_s == pytest.approx(FogParams().arw_rad_sqrt_s, rel=0.10)


@pytest.mark.parametrize("order", [1, 2])
def test_bandwidth_latency_and_order_from_a_chirp(order: int) -> None:
    """The thesis's test at the unit's top rate: a log chirp to 2 kHz at 5 kHz output."""
    fog = dataclasses.replace(FogParams(), filter_order=order)
    prof = ProfileSequence([Hold(0.0, 1.0), ChirpRate(0.1, 1.0, 2400.0, 20.0)])
    c = characterize(_run(prof, fog, 5000.0), prof)
    d = c.dynamics
    assert d is not None
    assert d.fit.order == order
    assert d.fit.bandwidth_hz == pytest.approx(fog.bandwidth_hz, rel=0.05)
    assert d.fit.latency_s == pytest.approx(fog.latency_s, abs=1e-4)
    assert d.arx_simulation_fit_pct > 95.0


def test_the_fitted_model_simulates_the_measured_gyro(tmp_path) -> None:
    """Measure a gyro unlike the default, write it as a FOG config, simulate that config on the
    same table: the second characterization reads the same gyro."""
    fog = FogParams.from_datasheet(
        arw_deg_sqrt_h=0.02,
        bias_instability_deg_h=0.0,
        bias_deg_h=(2.0, -1.0, 3.0),
        scale_factor_ppm=(0.0, 0.0, 150.0),
        misalignment_mrad=((0, 0, 0.4), (0, 0, -0.3), (0, 0, 0)),
        bandwidth_hz=300.0,
        filter_order=2,
        latency_s=2.0e-3,
    )
    prof = ProfileSequence(
        [Plateaus([v * D2R for v in LEVELS], dwell_s=3.0, ramp_s=0.5),
         ChirpRate(0.1, 1.0, 2400.0, 10.0)]
    )  # fmt: skip
    data = _run(prof, fog, 5000.0)
    c = characterize(data, prof)
    paths = write_outputs(c, data, tmp_path)
    assert [p.name for p in paths] == ["results.json", "fog_config.json", "report.html"]
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["scale_factor"]["scale_factor_error_ppm"] == pytest.approx(150.0, abs=10.0)
    measured = load_fog_config(tmp_path / "fog_config.json")
    assert measured.filter_order == 2
    assert measured.bandwidth_hz == pytest.approx(300.0, rel=0.05)
    assert measured.scale_factor_error[2] == pytest.approx(150e-6, abs=10e-6)
    assert measured.misalignment_rad[0][2] == pytest.approx(0.4e-3, abs=10e-6)
    assert rate_to_deg_per_h(measured.bias_rad_s[2]) == pytest.approx(3.0, abs=0.5)
    again = characterize(_run(prof, measured, 5000.0, seed=9), prof)
    assert again.scale_factor.scale_factor == pytest.approx(c.scale_factor.scale_factor, abs=1e-5)
    assert again.dynamics.fit.bandwidth_hz == pytest.approx(c.dynamics.fit.bandwidth_hz, rel=0.02)
    html = (tmp_path / "report.html").read_text()
    assert html.count("<svg") == 3  # rates, residuals, Bode (no plateau long enough for Allan)
    assert "Scale-factor residuals" in html and "fitted FOG model" in html


def test_nothing_to_characterize_is_refused_with_the_reason() -> None:
    data = RateTableData(
        np.arange(1, 3) / 1000, np.zeros((2, 3)), np.full(2, np.nan), np.arange(2), 1000.0, "z"
    )
    with pytest.raises(ValueError, match=r"nothing to characterize: no plateaus"):
        characterize(data, ChirpRate(0.1, 1.0, 10.0, 1.0))
    with pytest.raises(ValueError, match=r"fewer than 2 frames"):
        characterize(dataclasses.replace(data, t=data.t[:1], rates=data.rates[:1]))
