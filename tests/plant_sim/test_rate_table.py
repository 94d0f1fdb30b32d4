"""The emulated rate table: exact mean rates into the FOG model, and what comes out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant_sim.fog import FogModel, FogParams
from plant_sim.rate_table import ChirpRate, Plateaus, RateTable, SineRate


@pytest.mark.parametrize(
    "profile",
    [
        Plateaus([0.0, 0.5, -0.5, 1.0], dwell_s=1.0, ramp_s=0.2),
        SineRate(0.3, 2.0, 3.0),
        ChirpRate(0.2, 1.0, 50.0, 2.0),
    ],
    ids=["plateaus", "sine", "chirp"],
)
def test_the_angle_is_the_integral_of_the_rate(profile) -> None:
    t = np.linspace(0.0, profile.duration_s, 200_001)
    r = profile.rate(t)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(t))])
    assert np.max(np.abs(profile.angle(t) - integral)) < 1e-6


def test_plateaus_hold_their_levels() -> None:
    p = Plateaus([0.1, -0.2], dwell_s=2.0, ramp_s=0.5)
    assert p.duration_s == pytest.approx(4.5)
    assert p.rate(np.array([1.0, 2.25, 3.0]))[[0, 2]] == pytest.approx([0.1, -0.2])
    assert p.rate(np.array([2.25]))[0] == pytest.approx(-0.05)
    (s0, e0, r0), (s1, e1, r1) = p.plateau_windows(0.25)
    assert (s0, e0, r0) == (0.25, 1.75, 0.1) and (s1, e1, r1) == (2.75, 4.25, -0.2)


def test_a_fog_on_the_table_reads_the_rate_with_its_scale_factor_and_bias() -> None:
    params = FogParams(arw_rad_sqrt_s=0.0, bias_instability_rad_s=0.0)
    fog = FogModel(params, 1000.0, seed=3)
    table = RateTable(Plateaus([0.0, 1.0], dwell_s=2.0, ramp_s=0.5), fog, axis="z")
    t, rate, out = table.run()
    (s0, e0, _), (s1, e1, _) = table.profile.plateau_windows(0.5)
    at0 = out[(t > s0) & (t < e0), 2].mean()
    at1 = out[(t > s1) & (t < e1), 2].mean()
    sf = at1 - at0
    assert sf == pytest.approx(1.0 + params.scale_factor_error[2], abs=2e-6)
    assert at0 == pytest.approx(params.bias_rad_s[2], abs=1e-6)
    x0 = out[(t > s0) & (t < e0), 0].mean()
    x1 = out[(t > s1) & (t < e1), 0].mean()
    assert x0 == pytest.approx(params.bias_rad_s[0], abs=1e-6), "x at rest: its bias"
    assert x1 - x0 == pytest.approx(params.misalignment_rad[0][2], abs=2e-6), "z couples in"
    assert math.isclose(rate[-1], 1.0)


def test_bad_tables_are_refused() -> None:
    with pytest.raises(ValueError, match="axis"):
        RateTable(SineRate(0.1, 1.0), FogModel(FogParams(), 1000.0), axis="w")
    with pytest.raises(ValueError, match="at least one level"):
        Plateaus([])
