"""A short soak (the long one is in `make bench`): runs back to back under junk CAN frames,
gyro garbage and bit flips, with a slow subscriber in another process."""

from __future__ import annotations

from bench.soak import soak


def test_the_bench_holds_its_timing_memory_and_counters_under_a_noisy_board(tmp_path) -> None:
    r = soak(3, 3.0, tmp_path)
    for run in r["runs"]:
        assert run["outcome"] == "completed" and run["board_state"] == "RUNNING", run
        assert run["late_ticks"] == 0, "a spoiled gyro frame is not a late board"
        assert run["junk"] > 300 and run["bad_frames"] == run["junk"]
        assert run["recorded_from_board"] == run["from_board"]
        assert run["recorded_samples"] == run["samples"] == run["ticks"]
        assert run["record_complete"]
    pub = r["publisher"]
    assert pub["queued"] == pub["published"] + pub["dropped"]
    assert r["subscriber_samples"] == pub["samples"] - 50 * pub["dropped"] > 0
    rss = r["rss_mb"]
    assert rss[-1] - rss[1] < 10.0, f"memory grows run after run: {rss} MB"
