"""The emulated rate table: exact mean rates into the FOG model, and what comes out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant_sim.fog import FogModel, FogParams
from plant_sim.rate_table import (
    ChirpRate,
    Hold,
    Plateaus,
    ProfileSequence,
    RateTable,
    SineRate,
)


@pytest.mark.parametrize(
    "profile",
    [
        Plateaus([0.0, 0.5, -0.5, 1.0], dwell_s=1.0, ramp_s=0.2),
        SineRate(0.3, 2.0, 3.0),
        ChirpRate(0.2, 1.0, 50.0, 2.0),
        Hold(-0.3, 1.5),
        ProfileSequence(  # the rate is continuous, so the trapezoids are exact to the grid
            [
                Plateaus([0.0, 0.5, 0.2], dwell_s=1.0, ramp_s=0.2),
                Hold(0.2, 0.5),
                Plateaus([0.2, 0.0], dwell_s=0.3, ramp_s=0.2),
                SineRate(0.3, 2.0, 0.5),
                ChirpRate(0.2, 1.0, 50.0, 1.0),
            ]
        ),
    ],
    ids=["plateaus", "sine", "chirp", "hold", "sequence"],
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
    for axis in ("", "xy"):  # substrings of "xyz" once passed, and turned x
        with pytest.raises(ValueError, match="axis"):
            RateTable(SineRate(0.1, 1.0), FogModel(FogParams(), 1000.0), axis=axis)
    with pytest.raises(ValueError, match="at least one level"):
        Plateaus([])


def test_a_sequence_plays_its_segments_end_to_end_with_a_continuous_angle() -> None:
    plateaus = Plateaus([0.0, 0.5, -0.5], dwell_s=1.0, ramp_s=0.2)
    sine = SineRate(0.3, 2.0, 0.75)
    seq = ProfileSequence([plateaus, sine, Hold(0.2, 0.5), plateaus])
    assert seq.duration_s == pytest.approx(3.4 + 0.75 + 0.5 + 3.4)
    assert seq.starts_s == pytest.approx((0.0, 3.4, 4.15, 4.65))
    # inside each segment: its own rate at its own time, its angle offset by what came before
    t = np.array([0.5, 3.4 + 0.1, 4.15 + 0.25, 4.65 + 2.5])
    local = np.array([0.5, 0.1, 0.25, 2.5])
    assert seq.rate(t) == pytest.approx([0.0, *sine.rate(local[1:2]), 0.2, -0.5])
    a_sine_end = float(plateaus.angle(np.array([3.4]))[0]) + float(sine.angle(np.array([0.75]))[0])
    assert seq.angle(np.array([4.15]))[0] == pytest.approx(a_sine_end, abs=1e-12)
    assert seq.angle(np.array([4.65]))[0] == pytest.approx(a_sine_end + 0.1, abs=1e-12)
    end = seq.duration_s
    a_end = a_sine_end + 0.1 + float(plateaus.angle(np.array([3.4]))[0])
    assert seq.angle(np.array([end]))[0] == pytest.approx(a_end, abs=1e-12)
    # past the end the last rate holds and the angle goes on with it; before 0 likewise
    assert seq.rate(np.array([end + 1.0]))[0] == pytest.approx(-0.5)
    assert seq.angle(np.array([end + 1.0]))[0] == pytest.approx(a_end - 0.5, abs=1e-12)
    assert seq.angle(np.array([-1.0]))[0] == pytest.approx(0.0)
    assert seq.angle(np.float64(1.0)).shape == ()


def test_a_sequence_gives_the_plateaus_of_its_segments_in_its_own_time() -> None:
    plateaus = Plateaus([0.1, -0.2], dwell_s=2.0, ramp_s=0.5)
    seq = ProfileSequence([Hold(0.0, 3.0), SineRate(0.1, 1.0, 2.0), plateaus, Hold(0.3, 1.0)])
    windows = seq.plateau_windows(0.25)
    shifted = [(5.0 + s, 5.0 + e, r) for s, e, r in plateaus.plateau_windows(0.25)]
    expected = [(0.25, 2.75, 0.0), *shifted, (9.75, 10.25, 0.3)]
    assert np.array(windows) == pytest.approx(np.array(expected))
    for s, e, r in windows:
        assert seq.rate(np.linspace(s, e, 50)) == pytest.approx(np.full(50, r))
    with pytest.raises(ValueError, match="leaves nothing of a plateau"):
        seq.plateau_windows(0.5)
    with pytest.raises(ValueError, match="at least one segment"):
        ProfileSequence([])
    with pytest.raises(ValueError, match="duration_s"):
        Hold(0.1, 0.0)


def test_a_fog_on_a_sequence_reads_each_hold() -> None:
    params = FogParams(arw_rad_sqrt_s=0.0, bias_instability_rad_s=0.0)
    seq = ProfileSequence([Hold(0.0, 1.0), Hold(1.0, 1.0), SineRate(0.5, 3.0, 1.0)])
    t, rate, out = RateTable(seq, FogModel(params, 1000.0, seed=3), axis="x").run()
    assert len(t) == 3000 and rate[1500] == pytest.approx(1.0)
    (s0, e0, _), (s1, e1, _) = seq.plateau_windows(0.1)
    sf = out[(t > s1) & (t < e1), 0].mean() - out[(t > s0) & (t < e0), 0].mean()
    assert sf == pytest.approx(1.0 + params.scale_factor_error[0], abs=2e-6)
