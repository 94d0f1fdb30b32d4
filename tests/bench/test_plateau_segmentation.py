"""Plateaus found in FOG output on the emulated table, with the profile unknown to the finder."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.plateau_segmentation import Plateau, find_plateaus, match_levels, nominal_levels
from bench.scale_factor import PPM, fit_scale_factor, plateau_means
from bench.table_profile import PROFILES_DIR, load_profile
from plant_sim.fog import FogModel, FogParams
from plant_sim.rate_table import Hold, Plateaus, RateTable
from protocols.units import RAD_PER_DEG

FS = 1000.0


def _run(profile, seed: int = 0, params: FogParams | None = None):
    t, _, out = RateTable(profile, FogModel(params or FogParams(), FS, seed=seed), axis="z").run()
    return t, out[:, 2]


@pytest.fixture(scope="module")
def ieee952():
    tp = load_profile(PROFILES_DIR / "ieee952_plateaus.toml")
    t, z = _run(tp.profile)
    return tp, t, z, find_plateaus(t, z)


def test_every_plateau_of_the_ieee952_profile_is_found_within_the_ramp_time(ieee952) -> None:
    tp, _, _, found = ieee952
    (segment,) = tp.profile.segments
    truth = tp.profile.plateau_windows(0.0)
    assert len(found) == len(truth) == 10
    params = FogParams()
    for p, (s, e, level) in zip(found, truth, strict=True):
        assert abs(p.start - s) <= segment.ramp_s and abs(p.end - e) <= segment.ramp_s
        # the gyro reads the level with its scale factor and bias; the noise averages down
        expected = level * (1 + params.scale_factor_error[2]) + params.bias_rad_s[2]
        assert p.mean == pytest.approx(expected, abs=5 * p.std / math.sqrt(p.n) + 1e-6)
        assert p.n == pytest.approx(FS * p.duration_s, abs=1)
    # block boundaries: the finder is within a block (0.1 s) of the table's dwell here
    assert max(abs(p.start - s) for p, (s, _, _) in zip(found, truth, strict=True)) < 0.11
    assert max(abs(p.end - e) for p, (_, e, _) in zip(found, truth, strict=True)) < 0.11


def test_the_scale_factor_from_found_plateaus_is_the_one_from_the_known_windows(ieee952) -> None:
    tp, t, z, found = ieee952
    known = tp.profile.plateau_windows(0.5)
    by_list = match_levels(found, tp.levels_rad_s, margin_s=0.5)
    by_step = nominal_levels(found, RAD_PER_DEG, margin_s=0.5)
    assert [w[2] for w in by_list] == [w[2] for w in known]
    assert [w[2] for w in by_step] == pytest.approx([w[2] for w in known], abs=1e-15)
    fits = [fit_scale_factor(*plateau_means(t, z, w)[:2]) for w in (known, by_list, by_step)]
    k_known = fits[0].scale_factor
    assert fits[0].scale_factor_error_ppm == pytest.approx(40.0, abs=10)
    for fit in fits[1:]:
        assert abs(fit.scale_factor - k_known) / PPM < 1.0
        assert fit.bias_rad_s == pytest.approx(fits[0].bias_rad_s, abs=3 * fits[0].bias_sigma_rad_s)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noise_alone_is_one_plateau(seed: int) -> None:
    t, z = _run(Hold(0.0, 60.0), seed=seed)
    (p,) = find_plateaus(t, z)
    assert (p.start, p.end, p.n) == (t[0], pytest.approx(t[-1] + 1 / FS), len(t))
    assert abs(p.mean - FogParams().bias_rad_s[2]) < 5 * p.std / math.sqrt(p.n)


def test_a_noiseless_gyro_on_a_hold_is_one_plateau() -> None:
    t, z = _run(Hold(0.3, 5.0), params=FogParams.ideal())
    assert [(p.start, p.n) for p in find_plateaus(t, z)] == [(t[0], len(t))]


def test_a_ramp_is_not_a_plateau() -> None:
    # the table accelerating at 1 °/s² from 0 to 20 °/s, with no dwell worth the name
    t, z = _run(Plateaus([0.0, 20 * RAD_PER_DEG], dwell_s=0.05, ramp_s=20.0))
    assert find_plateaus(t, z) == []
    # between two plateaus the ramp is left out (to within a block of its ends)
    t, z = _run(Plateaus([0.0, 10 * RAD_PER_DEG], dwell_s=5.0, ramp_s=10.0))
    first, second = find_plateaus(t, z)
    assert first.start == t[0] and 4.9 <= first.end <= 5.11
    assert 14.9 <= second.start <= 15.11 and second.end == pytest.approx(t[-1] + 1 / FS)


def test_a_ramp_changing_by_more_than_tol_over_the_dwell_is_not_a_plateau() -> None:
    tol = 1e-4
    for accel in (3 * tol / 2.0, 30 * tol / 2.0):  # 3 and 30 tol over min_dwell_s = 2 s
        prof = Plateaus([0.0, accel * 60.0], dwell_s=0.05, ramp_s=60.0)
        t, z = _run(prof, params=FogParams(arw_rad_sqrt_s=0.0, bias_instability_rad_s=0.0))
        assert find_plateaus(t, z, tol=tol) == [], accel
    # slower than tol per min_dwell_s it is constant by the definition: cut into plateaus,
    # none of which changes by more than tol between its first and last blocks' centres
    accel = tol / 8.0
    prof = Plateaus([0.0, accel * 60.0], dwell_s=0.05, ramp_s=60.0)
    t, z = _run(prof, params=FogParams(arw_rad_sqrt_s=0.0, bias_instability_rad_s=0.0))
    pieces = find_plateaus(t, z, tol=tol)
    assert len(pieces) >= 5
    assert all((p.duration_s - 0.1) * accel <= tol * (1 + 1e-9) for p in pieces)
    # a lab-table ramp, not slow: the finder's own tol
    t, z = _run(Plateaus([0.0, 1 * RAD_PER_DEG], dwell_s=5.0, ramp_s=200.0))
    assert [round(p.mean / RAD_PER_DEG, 3) for p in find_plateaus(t, z)] == [0.0, 1.0]


def test_a_sweep_is_not_a_plateau() -> None:
    tp = load_profile(PROFILES_DIR / "demo.toml")
    t, z = _run(tp.profile)
    found = find_plateaus(t, z)
    chirp_start = tp.profile.starts_s[2]
    # the rest and the first 0 °/s plateau are one stretch of constant rate: 6 plateaus of 7
    assert len(found) == 6 and found[-1].end <= chirp_start + 0.11
    assert found[0].end == pytest.approx(tp.profile.starts_s[1] + 3.0, abs=0.11)
    windows = match_levels(found, tp.levels_rad_s)
    levels = [w[2] for w in tp.profile.plateau_windows(0.0)]
    assert [w[2] for w in windows] == levels[1:]
    # a sweep alone has no quiet blocks to learn the noise from: the gyro's own noise then
    chirp = load_profile(PROFILES_DIR / "thesis_chirp.toml")
    t, z = _run(chirp.profile)
    noise = FogParams().arw_rad_sqrt_s * math.sqrt(FS)
    assert find_plateaus(t, z, noise_rad_s=noise) == []


def _plateau(mean: float, start: float = 0.0) -> Plateau:
    return Plateau(start, start + 10.0, mean, 1e-4, 10_000)


def test_levels_are_matched_only_when_the_match_is_clear() -> None:
    levels = [0.0, 0.1, -0.1, 1.0]
    got = match_levels([_plateau(0.1001), _plateau(-0.0999, 12.0), _plateau(2e-5, 24.0)], levels)
    assert got == [(0.0, 10.0, 0.1), (12.0, 22.0, -0.1), (24.0, 34.0, 0.0)]
    assert match_levels([_plateau(1.0)], levels, margin_s=1.0) == [(1.0, 9.0, 1.0)]
    with pytest.raises(ValueError, match=r"0\.000–10\.000 s .* near no commanded level"):
        match_levels([_plateau(0.5)], levels)
    with pytest.raises(ValueError, match=r"ambiguous: it lies between the levels 0 and 0\.001"):
        match_levels([_plateau(0.0004)], [0.0, 0.001], abs_tol_rad_s=0.01)
    with pytest.raises(ValueError, match="leaves nothing of the plateau"):
        match_levels([_plateau(0.1)], levels, margin_s=5.0)
    with pytest.raises(ValueError, match="one or more finite rates"):
        match_levels([_plateau(0.1)], [])


def test_nominal_levels_round_to_whole_steps() -> None:
    step = RAD_PER_DEG
    got = nominal_levels([_plateau(10.0004 * step), _plateau(-299.99 * step)], step)
    assert [w[2] for w in got] == pytest.approx([10 * step, -300 * step])
    with pytest.raises(ValueError, match=r"9\.500 steps"):
        nominal_levels([_plateau(9.5 * step)], step)
    with pytest.raises(ValueError, match="step_rad_s"):
        nominal_levels([_plateau(0.0)], 0.0)


def test_bad_records_are_refused() -> None:
    t = np.arange(1, 101) / FS
    with pytest.raises(ValueError, match="one length"):
        find_plateaus(t, np.zeros(99))
    with pytest.raises(ValueError, match="increase"):
        find_plateaus(t[::-1], np.zeros(100))
    with pytest.raises(ValueError, match="finite"):
        find_plateaus(t, np.full(100, np.nan))
    with pytest.raises(ValueError, match="tol"):
        find_plateaus(t, np.zeros(100), tol=0.0)
    assert find_plateaus(t, np.zeros(100)) == [], "0.1 s of record: shorter than min_dwell_s"
