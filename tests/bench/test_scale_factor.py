"""Scale factor and bias from plateaus: analytic cases, then the emulated table and FOG model."""

from __future__ import annotations

import numpy as np
import pytest

from bench.scale_factor import PPM, fit_scale_factor, plateau_means
from plant_sim.fog import FogModel, FogParams
from plant_sim.rate_table import Plateaus, RateTable

RATES = np.array([-1.0, -0.5, -0.1, 0.0, 0.1, 0.5, 1.0])


def test_a_linear_gyro_gives_its_scale_factor_and_bias() -> None:
    fit = fit_scale_factor(RATES, (1 + 30 * PPM) * RATES + 2e-6)
    assert fit.scale_factor_error_ppm == pytest.approx(30.0, abs=1e-6)
    assert fit.bias_rad_s == pytest.approx(2e-6, abs=1e-12)
    assert fit.nonlinearity_ppm < 1e-6 and abs(fit.asymmetry_ppm) < 1e-6


def test_asymmetry_and_nonlinearity_are_read_off() -> None:
    k = np.where(RATES > 0, 1 + 50 * PPM, 1 - 50 * PPM)
    fit = fit_scale_factor(RATES, k * RATES)
    assert fit.asymmetry_ppm == pytest.approx(100.0, rel=1e-3)
    bent = RATES + 20 * PPM * RATES**2 / np.max(np.abs(RATES))
    assert fit_scale_factor(RATES, bent).nonlinearity_ppm > 5


def test_too_few_plateaus_are_refused() -> None:
    with pytest.raises(ValueError, match="three or more distinct rates"):
        fit_scale_factor([0.0, 1.0, 1.0], [0.0, 1.0, 1.0])


def test_the_emulated_table_and_fog_recover_the_configured_scale_factor() -> None:
    params = FogParams(bias_instability_rad_s=0.0)
    table = Plateaus(list(RATES), dwell_s=4.0, ramp_s=0.5)
    t, _, out = RateTable(table, FogModel(params, 1000.0, seed=7), axis="y").run()
    rates, means, _ = plateau_means(t, out[:, 1], table.plateau_windows(0.5))
    fit = fit_scale_factor(rates, means)
    assert fit.scale_factor_error_ppm == pytest.approx(params.scale_factor_error[1] / PPM, abs=10)
    assert fit.bias_rad_s == pytest.approx(
        params.bias_rad_s[1], abs=3 * fit.bias_sigma_rad_s + 1e-7
    )
