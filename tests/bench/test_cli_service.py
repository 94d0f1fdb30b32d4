"""`bench serve`, `bench status` and `bench monitor` as a user runs them: separate processes."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench.client import BenchClient
from bench.zenoh_link import free_tcp_port, open_session


def _bench(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bench.cli", *args], capture_output=True, text=True, timeout=timeout
    )


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    port = free_tcp_port()
    records = tmp_path_factory.mktemp("served")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bench.cli",
            "serve",
            "--bench-id",
            "cli-b",
            "--port",
            str(port),
            "--record-dir",
            str(records),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert "serving on" in proc.stdout.readline()
    yield port, proc
    proc.terminate()
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "stopped" in out


def test_status_lists_the_bench(served) -> None:
    port, _ = served
    r = _bench("status", "--connect", f"tcp/127.0.0.1:{port}")
    assert r.returncode == 0, r.stderr
    assert "cli-b" in r.stdout and "idle" in r.stdout
    js = json.loads(_bench("status", "--connect", f"tcp/127.0.0.1:{port}", "--json").stdout)
    assert js[0]["bench_id"] == "cli-b" and js[0]["schema"] == "losbench.status"


def test_monitor_shows_a_run_live(served) -> None:
    port, _ = served
    mon = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bench.cli",
            "monitor",
            "--bench-id",
            "cli-b",
            "--connect",
            f"tcp/127.0.0.1:{port}",
            "--interval",
            "0.5",
            "--count",
            "8",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert "monitoring" in mon.stdout.readline()
    time.sleep(0.5)
    session = open_session(connect=[f"tcp/127.0.0.1:{port}"])
    try:
        client = BenchClient(session, "cli-b")
        rep = client.run(profile="thesis_1", duration_s=1.5)
        assert rep.ok, rep.message
        client.wait_result(rep.data["run_id"], 60)
    finally:
        session.close()
    out, err = mon.communicate(timeout=30)
    assert mon.returncode == 0, err
    assert "scenario.start" in out and "scenario.end" in out
    lines = [ln for ln in out.splitlines() if ln.startswith("t ")]
    assert len(lines) == 8
    assert any("drives 8888" in ln and "samples/s" in ln for ln in lines)
    assert all("lost 0" in ln and "bad 0" in ln for ln in lines)


def test_status_without_a_bench_says_so() -> None:
    r = _bench("status", "--connect", f"tcp/127.0.0.1:{free_tcp_port()}", "--bench-id", "none")
    assert r.returncode == 2 and "no bench 'none' answered" in r.stderr


def test_serve_refuses_a_bad_bench_id() -> None:
    r = _bench("serve", "--bench-id", "a/b", "--port", str(free_tcp_port()), "--duration", "1")
    assert r.returncode == 2 and "--bench-id" in r.stderr and "'/'" in r.stderr


def test_the_lab_zenoh_config_loads() -> None:
    import zenoh

    from bench.cli_service import DEFAULT_PORT

    lab = Path(__file__).resolve().parents[2] / "deploy" / "zenoh" / "lab.json5"
    config = zenoh.Config.from_file(str(lab))
    assert json.loads(config.get_json("listen/endpoints")) == [f"tcp/0.0.0.0:{DEFAULT_PORT}"]
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False
