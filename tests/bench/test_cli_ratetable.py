"""`bench ratetable --emulate` as a lab runs it: the emulated table and FOG in one process, the
bench in another, and a Zenoh subscriber, `bench status` and `bench monitor` in others."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from bench.gyro_characterization import data_from_record
from bench.recorder import read_record
from bench.table_profile import PROFILES_DIR, load_profile
from bench.zenoh_link import free_tcp_port

SUBSCRIBER = textwrap.dedent(
    """
    import json, sys, threading
    from bench.client import BenchClient
    from bench.zenoh_link import open_session

    session = open_session(connect=[sys.argv[1]])
    seen, seqs, done = [], [], threading.Event()

    def on_batch(b):
        seqs.append(b.seq)
        seen.extend(int(v) for v in b.channels["ratetable.frame_index"])

    def on_event(e):
        if e.kind == "scenario.end":
            done.set()

    subs = BenchClient(session, sys.argv[2]).subscribe(on_batch, on_event)
    print("subscribed", flush=True)
    done.wait(float(sys.argv[3]))
    import time; time.sleep(1.0)
    print(json.dumps({"indices": seen, "seqs": seqs, "ended": done.is_set()}), flush=True)
    import os; os._exit(0)
    """
)


def _bench(*args: str) -> list[str]:
    return [sys.executable, "-m", "bench.cli", *args]


def _wait_line(proc: subprocess.Popen, word: str) -> str:
    line = proc.stdout.readline()
    assert word in line, line + proc.stderr.read()
    return line


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """One 60 s run at 1000 Hz with a subscriber in another process, as the issue asks."""
    out = tmp_path_factory.mktemp("rt")
    port = free_tcp_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    bench = subprocess.Popen(
        _bench("ratetable", "--emulate", "--duration", "60", "--port", str(port),
               "--bench-id", "rt-live", "--out", str(out), "--wait-subscriber", "30"),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    sub = subprocess.Popen(
        [sys.executable, "-c", SUBSCRIBER, endpoint, "rt-live", "120"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _wait_line(sub, "subscribed")
    _wait_line(bench, "rate table: reading the emulated table")
    time.sleep(5.0)
    status = subprocess.run(
        _bench("status", "--connect", endpoint, "--json"), capture_output=True, text=True,
        timeout=60,
    )  # fmt: skip
    monitor = subprocess.run(
        _bench("monitor", "--bench-id", "rt-live", "--connect", endpoint, "--interval", "1",
               "--count", "3"),
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    bench_out, bench_err = bench.communicate(timeout=150)
    sub_out, sub_err = sub.communicate(timeout=60)
    return {
        "out": out,
        "bench": (bench.returncode, bench_out, bench_err),
        "sub": json.loads(sub_out.splitlines()[-1]) if sub_out.strip() else sub_err,
        "status": status,
        "monitor": monitor,
    }


def test_every_frame_reaches_a_subscriber_in_another_process_for_60_s(live_run) -> None:
    rc, out, err = live_run["bench"]
    assert rc == 0, err
    sub = live_run["sub"]
    assert isinstance(sub, dict), sub
    assert sub["ended"]
    assert sub["indices"] == list(range(60_000))
    assert sub["seqs"] == list(range(len(sub["seqs"])))
    assert "frames_ok          60000" in out and "frames_missing     0" in out


def test_the_run_is_seen_live_by_status_and_monitor(live_run) -> None:
    st = live_run["status"]
    assert st.returncode == 0, st.stderr
    (status,) = [s for s in json.loads(st.stdout) if s["bench_id"] == "rt-live"]
    assert status["state"] == "running" and status["scenario"] == "ratetable"
    assert status["links"]["gyro.frames_ok"] > 1000 and status["links"]["gyro.crc_errors"] == 0
    mon = live_run["monitor"]
    assert mon.returncode == 0, mon.stderr
    lines = [ln for ln in mon.stdout.splitlines() if ln.startswith("t ")]
    assert len(lines) == 3
    assert all("frames/s" in ln and "table" in ln and "crc_errors 0" in ln for ln in lines)
    assert all(" 1000 frames/s" in ln or " 999 frames/s" in ln or " 998 frames/s" in ln
               for ln in lines[1:])  # fmt: skip


def test_the_record_and_the_results_are_complete(live_run) -> None:
    out: Path = live_run["out"]
    rec = read_record(out / "record.mcap")
    assert rec.complete
    kinds = [m["kind"] for m in rec.messages["/events"]]
    assert kinds[0] == "scenario.start" and kinds[-1] == "scenario.end"
    samples = sum(len(m["t"]) for m in rec.messages["/telemetry"])
    assert samples == 60_000
    table = load_profile(PROFILES_DIR / "demo.toml")
    data, counters = data_from_record(out / "record.mcap", 1000, "z", table.profile)
    assert counters["frames_ok"] == 60_000 and len(data.t) == 60_000
    assert np.array_equal(data.index, np.arange(60_000))
    results = json.loads((out / "results.json").read_text())
    assert abs(results["scale_factor"]["scale_factor_error_ppm"] - 40.0) < 10.0
    assert results["dynamics"]["fit"]["latency_s"] == pytest.approx(1.3e-3, abs=1e-4)
    assert (out / "report.html").read_text().count("<svg") == 4
    assert json.loads((out / "fog_config.json").read_text())["schema"] == "losbench.fog_config"
    # the same characterization from the record alone
    again = subprocess.run(
        _bench("ratetable", "--analyze", str(out), "--profile", str(PROFILES_DIR / "demo.toml")),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    redo = json.loads((out / "results.json").read_text())
    assert redo["scale_factor"] == results["scale_factor"]


def test_a_bad_stream_is_counted_shown_and_recorded(tmp_path) -> None:
    prof = tmp_path / "short.toml"
    prof.write_text('[[segment]]\nkind = "plateaus"\nlevels_deg_s = [0, 5, -5]\ndwell_s = 3\n')
    port = free_tcp_port()
    r = subprocess.run(
        _bench("ratetable", "--emulate", "--profile", str(prof), "--port", str(port),
               "--out", str(tmp_path / "run"), "--faults",
               "corrupt=97,drop=211,garbage=301:40,cut=401:7"),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    counts = dict(
        (ln.split()[0], int(ln.split()[1]))
        for ln in r.stdout.splitlines()
        if ln.split() and ln.split()[0] in ("crc_errors", "frames_missing", "bytes_skipped")
    )
    assert counts["crc_errors"] > 0 and counts["frames_missing"] > 0
    assert counts["bytes_skipped"] > 0
    assert "scale factor" in r.stdout
    rec = read_record(tmp_path / "run" / "record.mcap")
    errors = [m for m in rec.messages["/events"] if m["kind"] == "link.error"]
    assert errors and all(m["severity"] == "warning" for m in errors)
    assert {m["data"]["anomaly"] for m in errors} >= {"crc_error", "sequence_gap"}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--emulate", "--profile", "nope.toml"], "nope.toml"),
        (["--serial", "/dev/does-not-exist"], "/dev/does-not-exist"),
        (["--serial", "/dev/null", "--faults", "corrupt=3"], "--emulate only"),
        (["--emulate", "--faults", "corrupt=x"], "stream fault 'corrupt=x'"),
        (["--emulate", "--bench-id", "a/b"], "--bench-id"),
    ],
)
def test_bad_arguments_are_refused_with_what_is_wrong(tmp_path, args, message) -> None:
    r = subprocess.run(
        _bench("ratetable", *args, "--out", str(tmp_path), "--no-zenoh"),
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert message in r.stderr and "Traceback" not in r.stderr
