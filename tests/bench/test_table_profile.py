"""Rate-table profile files: the examples load, rates arrive in rad/s, and every mistake is
named by file, line and key."""

from __future__ import annotations

import re

import numpy as np
import pytest

import bench.table_profile as table_profile
from bench.table_profile import PROFILES_DIR, ProfileError, load_profile, parse_profile
from plant_sim.fog import FogModel, FogParams
from plant_sim.rate_table import ChirpRate, Hold, Plateaus, ProfileSequence, SineRate
from protocols.units import RAD_PER_DEG

GOOD = """\
# a comment line
axis = "y"

[[segment]]
kind = "plateaus"
levels_deg_s = [0, 10, -10]
dwell_s = 4

[[segment]]
kind = "hold"
rate_deg_s = 5
duration_s = 2

[[segment]]
kind = "sine"
amplitude_deg_s = 3
frequency_hz = 2
duration_s = 1.5

[[segment]]
kind = "chirp"
amplitude_deg_s = 1
f0_hz = 1
f1_hz = 50
duration_s = 3
"""


def test_a_profile_becomes_a_sequence_in_rad_s() -> None:
    tp = parse_profile(GOOD, "good.toml")
    assert tp.axis == "y" and tp.source == "good.toml"
    seq = tp.profile
    assert isinstance(seq, ProfileSequence)
    p, h, s, c = seq.segments
    assert p == Plateaus([0.0, 10 * RAD_PER_DEG, -10 * RAD_PER_DEG], dwell_s=4.0, ramp_s=0.5)
    assert h == Hold(5 * RAD_PER_DEG, 2.0)
    assert s == SineRate(3 * RAD_PER_DEG, 2.0, 1.5)
    assert c == ChirpRate(RAD_PER_DEG, 1.0, 50.0, 3.0)
    assert seq.duration_s == pytest.approx(13.0 + 2.0 + 1.5 + 3.0)
    assert tp.levels_rad_s == pytest.approx(
        (0.0, 10 * RAD_PER_DEG, -10 * RAD_PER_DEG, 5 * RAD_PER_DEG)
    )
    assert seq.plateau_windows(0.5)[-1] == pytest.approx((13.5, 14.5, 5 * RAD_PER_DEG))


def test_the_module_doc_example_loads() -> None:
    doc = table_profile.__doc__
    example = doc.split("Example::\n", 1)[1].split("\n\n", 1)[1].split("\nEvery key", 1)[0]
    tp = parse_profile("\n".join(ln[4:] for ln in example.splitlines()), "doc")
    assert [type(s) for s in tp.profile.segments] == [Plateaus, Hold, SineRate, ChirpRate]
    assert tp.axis == "z"


def test_the_example_profiles_load() -> None:
    ieee = load_profile(PROFILES_DIR / "ieee952_plateaus.toml")
    assert ieee.axis == "z" and ieee.description
    levels = np.array(ieee.levels_rad_s) / RAD_PER_DEG
    assert sorted(levels) == pytest.approx([-300, -100, -10, -1, 0, 1, 10, 100, 300])
    (plateaus,) = ieee.profile.segments
    assert plateaus.dwell_s == 10.0 and len(ieee.profile.plateau_windows(0.5)) == 10
    chirp = load_profile(PROFILES_DIR / "thesis_chirp.toml")
    assert chirp.profile.segments == (ChirpRate(RAD_PER_DEG, 1.0, 1000.0, 50.0),)
    demo = load_profile(PROFILES_DIR / "demo.toml")
    assert demo.profile.duration_s < 60 and len(demo.profile.segments) == 3
    t, _, out = demo.rate_table(FogModel(FogParams(), 1000.0)).run(2.0)
    assert len(t) == 2000 and out.shape == (2000, 3)


def _segments(*bodies: str) -> str:
    return "".join(f"\n[[segment]]\n{b}" for b in bodies)


HOLD = 'kind = "hold"\nrate_deg_s = 1\nduration_s = 2\n'

# (text, line, key, words of the reason)
ERRORS = [
    (_segments(HOLD, 'kind = "ramp"\nduration_s = 1\n'), 8, "segment[1].kind", "must be one of"),
    (_segments(HOLD, "duration_s = 1\n"), 7, "segment[1].kind", "required"),
    (_segments(HOLD + "dwell = 3\n"), 6, "segment[0].dwell", "not a key of a hold segment"),
    (
        _segments('kind = "plateaus"\nlevels_deg_s = [0]\ndwel_s = 3\n'),
        5,
        "segment[0].dwel_s",
        "did you mean dwell_s",
    ),
    (
        _segments('kind = "sine"\namplitude_deg_s = 1\nduration_s = 1\n'),
        2,
        "segment[0].frequency_hz",
        "required for a sine segment",
    ),
    (
        _segments(HOLD, 'kind = "hold"\nrate_deg_s = "fast"\nduration_s = 1\n'),
        9,
        "segment[1].rate_deg_s",
        "must be a number",
    ),
    (
        _segments('kind = "hold"\nrate_deg_s = true\nduration_s = 1\n'),
        4,
        "segment[0].rate_deg_s",
        "must be a number",
    ),
    (
        _segments('kind = "plateaus"\nlevels_deg_s = [0, "x"]\ndwell_s = 1\n'),
        4,
        "segment[0].levels_deg_s",
        "element 1",
    ),
    (
        _segments('kind = "plateaus"\nlevels_deg_s = 5\ndwell_s = 1\n'),
        4,
        "segment[0].levels_deg_s",
        "non-empty list",
    ),
    (
        _segments('kind = "plateaus"\nlevels_deg_s = [0, 1]\ndwell_s = 0\n'),
        5,
        "segment[0].dwell_s",
        "must be > 0",
    ),
    (
        _segments('kind = "plateaus"\nlevels_deg_s = [0, 1]\ndwell_s = 1\nramp_s = -1\n'),
        6,
        "segment[0].ramp_s",
        "within [0",
    ),
    (
        _segments(HOLD, HOLD, 'kind = "hold"\nrate_deg_s = 0\nduration_s = -2\n'),
        15,
        "segment[2].duration_s",
        "must be > 0",
    ),
    (
        _segments('kind = "hold"\nrate_deg_s = nan\nduration_s = 1\n'),
        4,
        "segment[0].rate_deg_s",
        "finite",
    ),
    (
        _segments('kind = "chirp"\namplitude_deg_s = 1\nf0_hz = 10\nf1_hz = 10\nduration_s = 5\n'),
        6,
        "segment[0].f1_hz",
        "above f0_hz",
    ),
    (
        _segments('kind = "chirp"\namplitude_deg_s = 0\nf0_hz = 1\nf1_hz = 10\nduration_s = 5\n'),
        4,
        "segment[0].amplitude_deg_s",
        "> 0",
    ),
    (
        _segments('kind = "sine"\namplitude_deg_s = 1\nfrequency_hz = 1e6\nduration_s = 1\n'),
        5,
        "segment[0].frequency_hz",
        "at most",
    ),
    ('axis = "w"\n' + _segments(HOLD), 1, "axis", "x, y or z"),
    ('axis = "xy"\n' + _segments(HOLD), 1, "axis", "x, y or z"),
    ('# note\naxes = "z"\n' + _segments(HOLD), 2, "axes", "did you mean axis"),
    ("description = 3\n" + _segments(HOLD), 1, "description", "must be a string"),
    (_segments(HOLD) + "\n[extra]\nx = 1\n", 7, "extra", "not a key of a profile"),
    ('axis = "z"\n', None, "segment", "at least one [[segment]]"),
    ("segment = [1, 2]\n", 1, "segment[0]", "must be a table"),
    ('segment = [{ kind = "hold", rate_deg_s = 1 }]\n', 1, "segment[0].duration_s", "required"),
    (_segments(HOLD) + "duration_s = 3\n", 6, "toml", "line 6"),
    ('axis = "z\n', 1, "toml", "line 1"),
]


@pytest.mark.parametrize(("text", "line", "key", "words"), ERRORS)
def test_every_mistake_names_its_line_and_key(text: str, line, key: str, words: str) -> None:
    with pytest.raises(ProfileError) as info:
        parse_profile(text, "p.toml")
    where = f"p.toml:{line}" if line else "p.toml"
    assert str(info.value).startswith(f"{where}: {key}: "), str(info.value)
    assert words in info.value.reason, str(info.value)
    assert (info.value.line, info.value.key) == (line, key)
    assert isinstance(info.value, ValueError)


def test_files_that_cannot_be_read_are_named(tmp_path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ProfileError, match=rf"^{re.escape(str(missing))}: file: cannot read: No "):
        load_profile(missing)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ProfileError, match=rf"^{re.escape(str(binary))}: file: not UTF-8"):
        load_profile(binary)
    bad = tmp_path / "bad.toml"
    bad.write_text(_segments(HOLD, 'kind = "hold"\nrate_deg_s = 1\nduration_s = 0\n'))
    where = re.escape(f"{bad}:10: segment[1].duration_s: must be > 0")
    with pytest.raises(ProfileError, match=rf"^{where}"):
        load_profile(bad)
