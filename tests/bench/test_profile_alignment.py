"""Finding where a table's profile starts in a record the bench did not start it for."""

from __future__ import annotations

import numpy as np
import pytest

from bench.gyro_characterization import characterize
from bench.profile_alignment import estimate_profile_offset
from bench.ratetable import RateTableData
from bench.table_profile import PROFILES_DIR, load_profile
from plant_sim.fog import FogModel, FogParams
from plant_sim.rate_table import Hold, ProfileSequence, RateTable

FS = 1000.0


@pytest.mark.parametrize("late_s", [0.0, 3.217, 11.5])
def test_the_offset_is_found_to_a_frame_and_the_characterization_uses_it(late_s) -> None:
    demo = load_profile(PROFILES_DIR / "demo.toml").profile
    played = ProfileSequence([Hold(0.0, late_s), demo]) if late_s else demo
    t, _, out = RateTable(played, FogModel(FogParams(), FS, seed=2)).run()
    offset = estimate_profile_offset(t, out[:, 2], demo, FS)
    assert offset == pytest.approx(late_s, abs=1.0 / FS + 1e-9)
    table = demo.mean_rate(t - offset - 1 / FS, t - offset)
    data = RateTableData(t, out, table, np.arange(len(t)), FS, "z")
    c = characterize(data, demo, profile_offset_s=offset)
    assert abs(c.scale_factor.scale_factor_error_ppm - 40.0) < 10.0
    assert c.plateaus[0]["start_s"] == pytest.approx(late_s + 0.5, abs=1.0 / FS + 1e-9)


def test_a_record_without_motion_cannot_be_aligned() -> None:
    demo = load_profile(PROFILES_DIR / "demo.toml").profile
    t = np.arange(1, 5001) / FS
    with pytest.raises(ValueError, match="no motion"):
        estimate_profile_offset(t, np.zeros_like(t), demo, FS)
