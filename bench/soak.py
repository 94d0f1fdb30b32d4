"""A soak of the bench service: runs back to back under a noisy board and a slow subscriber.

Each run holds the LOS under the thesis's first disturbance while junk frames (unknown ids,
wrong lengths) arrive among the board's on CAN, garbage bursts and single bit flips hit the gyro
line, and a subscriber in another process takes 50 ms over each telemetry batch. What must
hold, and what `soak()` returns to check it:

- the loop keeps its timing (no lockstep tick late);
- memory stays flat: the service's resident set after the first run and after the last;
- counters add up: every junk frame the bench made is counted as a bad frame, every CAN frame
  from the board is in the record, every telemetry sample is in the record, and the batches
  published plus dropped (from Zenoh only, never from the record) are those queued;
- the record of every run is complete.

`make bench` runs it for minutes (`bench/perf/soak.py`); the suite runs a short one.
"""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

SLOW_SUBSCRIBER = textwrap.dedent(
    """
    import sys, time, threading
    from bench.client import BenchClient
    from bench.zenoh_link import open_session
    session = open_session(connect=[sys.argv[1]])
    got = [0]
    def on_batch(b):
        got[0] += len(b.t)
        time.sleep(float(sys.argv[3]))
    subs = BenchClient(session, sys.argv[2]).subscribe(on_batch)
    print("subscribed", flush=True)
    want = int(sys.stdin.readline())
    end = time.monotonic() + float(sys.argv[4])
    while got[0] < want and time.monotonic() < end:
        time.sleep(0.1)
    print(got[0], flush=True)
    import os; os._exit(0)
    """
)


_COUNT_RECORD = textwrap.dedent(
    """
    import json, sys
    from bench.recorder import read_record
    rec = read_record(sys.argv[1])
    m = rec.messages
    print(json.dumps({
        "from_board": sum(1 for f in m["/can"] if f["direction"] == "board_to_bench"),
        "samples": sum(len(b["t"]) for b in m["/telemetry"]),
        "complete": rec.complete,
    }))
    """
)


def _record_counts(path: str) -> dict[str, Any]:
    """A run's record read back in a process of its own (so that parsing tens of MB of JSON
    does not count as the service's memory)."""
    r = subprocess.run(
        [sys.executable, "-c", _COUNT_RECORD, path], capture_output=True, text=True, check=True
    )
    return json.loads(r.stdout)


def _rss_mb() -> float:
    with open(f"/proc/{os.getpid()}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _faults(run_s: float, junk_hz: float) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = [{"kind": "can.junk", "at_s": 0.0, "rate_hz": junk_hz}]
    k = 0.25
    while k < run_s - 0.1:
        out.append({"kind": "gyro.garbage", "at_s": round(k, 3), "nbytes": 40})
        out.append({"kind": "gyro.bit_flip", "at_s": round(k + 0.1, 3), "n": 1})
        k += 0.5
    return out


def soak(
    runs: int,
    run_s: float,
    record_dir: Path,
    junk_hz: float = 200.0,
    subscriber_delay_s: float = 0.05,
    on_run: Any = None,
    catch_up_s: float = 300.0,
) -> dict[str, Any]:
    """`runs` runs of `run_s` simulated seconds each; the figures (see the module doc)."""
    from bench.client import BenchClient
    from bench.service import BenchService, ServiceConfig
    from bench.zenoh_link import free_tcp_port, open_session

    port = free_tcp_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    server = open_session(listen_port=port)
    service = BenchService(server, ServiceConfig(bench_id="soak", record_dir=record_dir)).start()
    sub = subprocess.Popen(
        [sys.executable, "-c", SLOW_SUBSCRIBER, endpoint, "soak", str(subscriber_delay_s),
         str(catch_up_s)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    client_session = open_session(connect=[endpoint])
    out: dict[str, Any] = {"runs": [], "rss_mb": []}
    try:
        assert "subscribed" in sub.stdout.readline()
        client = BenchClient(client_session, "soak")
        for i in range(runs):
            w0 = time.perf_counter()
            rep = client.run(profile="thesis_1", duration_s=run_s, faults=_faults(run_s, junk_hz))
            if not rep.ok:
                raise RuntimeError(rep.message)
            res = client.wait_result(rep.data["run_id"], timeout_s=600.0)
            gc.collect()
            out["rss_mb"].append(_rss_mb())
            counts = _record_counts(res["record"])
            links = res["links"]
            row = {
                "outcome": res["outcome"],
                "board_state": res["board_state"],
                "ticks": res["ticks"],
                "late_ticks": res["late_ticks"],
                "wall_s": time.perf_counter() - w0,
                "junk": links["can_junk_frames"],
                "bad_frames": links["can_bad_frames"],
                "from_board": links["frames_from_board"],
                "recorded_from_board": counts["from_board"],
                "samples": res["telemetry_samples"],
                "recorded_samples": counts["samples"],
                "batches_dropped": res["telemetry_batches_dropped"],
                "record_complete": counts["complete"],
            }
            out["runs"].append(row)
            if on_run is not None:
                on_run(i, row, out["rss_mb"][-1])
        service.telemetry.drain(30.0)
        pub = service.telemetry.counters
        out["publisher"] = {
            "samples": pub.samples,
            "queued": pub.batches_queued,
            "published": pub.batches_published,
            "dropped": pub.batches_dropped,
        }
    finally:
        client_session.close()
        want = service.telemetry.counters.samples
        try:  # the slow one is still working through its backlog: wait for it to catch up
            got, _ = sub.communicate(f"{want}\n", timeout=catch_up_s + 30)
            out["subscriber_samples"] = int(got.split()[-1]) if got.split() else None
        except (subprocess.TimeoutExpired, ValueError):
            sub.kill()
            out["subscriber_samples"] = None
        service.close()
        server.close()
    return out
