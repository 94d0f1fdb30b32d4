"""Benchmark: the long soak (bench.soak): 12 runs of 10 s under junk CAN frames, gyro garbage and
bit flips, with a slow subscriber (50 ms a batch) in another process. Prints each run and the
resident-memory growth per run after the first (median), and whether every counter added up."""

from __future__ import annotations

import itertools
import statistics
import tempfile
from pathlib import Path

from bench.soak import soak

RUNS, RUN_S = 12, 10.0


def main() -> None:
    print(f"Soak: {RUNS} runs of {RUN_S:g} s, junk 200 frames/s, slow subscriber")

    def show(i: int, row: dict, rss: float) -> None:
        print(
            f"  run {i + 1:2d}: {row['ticks']} ticks in {row['wall_s']:.1f} s, late "
            f"{row['late_ticks']}, junk {row['junk']} = bad {row['bad_frames']}, record "
            f"{'complete' if row['record_complete'] else 'INCOMPLETE'}, rss {rss:.1f} MB",
            flush=True,
        )

    with tempfile.TemporaryDirectory() as tmp:
        r = soak(RUNS, RUN_S, Path(tmp), on_run=show)
    rss = r["rss_mb"]
    growth = [b - a for a, b in itertools.pairwise(rss[1:])]
    ok = all(
        x["late_ticks"] == 0
        and x["junk"] == x["bad_frames"]
        and x["recorded_from_board"] == x["from_board"]
        and x["recorded_samples"] == x["samples"]
        and x["record_complete"]
        for x in r["runs"]
    )
    pub = r["publisher"]
    print(
        f"  memory growth per run after the first: median {statistics.median(growth):+.2f} MB "
        f"(first run {rss[1] - rss[0]:+.1f} MB, all {rss[-1] - rss[0]:+.1f} MB)"
    )
    print(
        f"  telemetry: {pub['published']} batches published, {pub['dropped']} dropped from Zenoh "
        f"(never from the record); the slow subscriber got {r['subscriber_samples']} of "
        f"{pub['samples']} samples"
    )
    print(f"  every counter added up: {'yes' if ok else 'NO'}")


if __name__ == "__main__":
    main()
