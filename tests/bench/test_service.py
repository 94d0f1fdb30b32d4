"""The bench service over a real Zenoh session on loopback, with the emulated board in lockstep:
status, liveliness, runs and their records, no hijack, bad requests, faults, and a subscriber in
another process that counts every telemetry sample of a run."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from bench.recorder import read_record
from bench.service import BenchService, ServiceConfig
from bench.zenoh_link import free_tcp_port, open_session
from protocols.keyspace import ANY_BENCH_ALIVE, KeySpace
from protocols.telemetry import ControlReply, ControlRequest, Event, Status, decode, encode

BENCH = "svc-test"
KEYS = KeySpace(BENCH)


class Client:
    """A test engineer's side: its own session, queries and an events subscriber."""

    def __init__(self, endpoint: str) -> None:
        self.session = open_session(connect=[endpoint])
        self.events: list[Event] = []
        self._sub = self.session.declare_subscriber(
            KEYS.events, lambda s: self.events.append(decode(s.payload.to_bytes(), Event))
        )

    def get(self, key: str, payload: bytes | None = None) -> bytes:
        for reply in self.session.get(key, payload=payload, timeout=10.0):
            return reply.ok.payload.to_bytes()
        raise AssertionError(f"no reply on {key}")

    def status(self) -> Status:
        return decode(self.get(KEYS.status), Status)

    def control(self, verb: str, **params) -> ControlReply:
        req = ControlRequest(verb, f"{verb}-{time.monotonic_ns()}", params)
        return decode(self.get(KEYS.control(verb), encode(req)), ControlReply)

    def wait_result(self, run_id: str, timeout_s: float = 120.0) -> dict:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            rep = self.control("result", run_id=run_id)
            if rep.ok:
                return rep.data
            time.sleep(0.2)
        raise AssertionError(f"run {run_id} did not finish in {timeout_s} s")


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    port = free_tcp_port()
    session = open_session(listen_port=port)
    records = tmp_path_factory.mktemp("runs")
    service = BenchService(session, ServiceConfig(bench_id=BENCH, record_dir=records)).start()
    client = Client(f"tcp/127.0.0.1:{port}")
    time.sleep(0.3)
    yield service, client, port
    client.session.close()
    service.close()
    session.close()


def test_status_and_liveliness(bench) -> None:
    _, client, _ = bench
    st = client.status()
    assert st.bench_id == BENCH and st.state == "idle" and st.scenario is None
    assert st.versions["mujoco"] != "not installed"
    alive = [str(r.ok.key_expr) for r in client.session.liveliness().get(ANY_BENCH_ALIVE)]
    assert KEYS.alive in alive


def test_a_run_holds_the_los_and_records_everything(bench) -> None:
    _, client, _ = bench
    rep = client.control("run", profile="thesis_1", duration_s=2.5, client="tester")
    assert rep.ok, rep.message
    run_id = rep.data["run_id"]
    busy = client.control("run", profile="still", client="intruder")
    assert not busy.ok and f"busy: run {run_id}" in busy.message and "tester" in busy.message
    res = client.wait_result(run_id)
    assert res["outcome"] == "completed" and res["board_state"] == "RUNNING", res
    assert res["late_ticks"] == 0
    assert res["los_pp_pitch_rad"] < 0.28 / 50 and res["los_pp_yaw_rad"] < 0.36 / 50
    assert res["telemetry_samples"] == res["ticks"] and res["telemetry_batches_dropped"] == 0
    record = read_record(res["record"])
    assert record.complete
    samples = sum(len(b["t"]) for b in record.messages["/telemetry"])
    assert samples == res["ticks"]
    kinds = [e["kind"] for e in record.messages["/events"]]
    assert kinds[0] == "scenario.start" and kinds[-1] == "scenario.end"
    assert len(record.messages["/serial/gyro"]) >= res["ticks"] - 5, "every gyro frame"
    can = record.messages["/can"]
    torques = [m for m in can if "SetInputTorque" in (m["decoded"] or "")]
    assert torques and all(m["direction"] == "board_to_bench" for m in torques)
    assert any("EncoderEstimates" in (m["decoded"] or "") for m in can)
    assert Path(res["record"]).with_suffix(".asc").stat().st_size > 0
    ends = [e for e in client.events if e.kind == "scenario.end" and e.data["run_id"] == run_id]
    assert ends and ends[0].data["outcome"] == "completed"


def test_only_the_runs_owner_can_abort_it_and_the_record_is_kept(bench) -> None:
    _, client, _ = bench
    rep = client.control("run", profile="thesis_2", duration_s=60.0, client="owner")
    assert rep.ok, rep.message
    run_id = rep.data["run_id"]
    time.sleep(1.0)
    st = client.status()
    assert st.state == "running" and st.scenario == "hold-thesis_2" and st.sim_time > 0
    for bad in ({}, {"run_id": "0123456789ab"}):
        no = client.control("abort", **bad)
        assert not no.ok and "only the client that started a run" in no.message
        assert client.status().state == "running"
    assert client.control("abort", run_id=run_id).ok
    res = client.wait_result(run_id, 30.0)
    assert res["outcome"] == "aborted"
    record = read_record(res["record"])
    assert record.complete and sum(len(b["t"]) for b in record.messages["/telemetry"]) > 100


@pytest.mark.parametrize(
    ("params", "key", "words"),
    [
        ({"profile": "thesis_9"}, "profile", "must be one of"),
        ({"duration_s": -1}, "duration_s", "within"),
        ({"mode": "step"}, "axis", "required for mode step"),
        ({"faults": [{"kind": "gyro.melt", "at_s": 0.1}]}, "faults[0].kind", "must be one of"),
        ({"faults": [{"kind": "drive.error", "at_s": 0.1}]}, "faults[0].axis", "required"),
        ({"durations": 3}, "durations", "unknown key"),
    ],
)
def test_a_bad_scenario_is_refused_with_the_key_and_the_bench_stays_up(
    bench, params, key, words
) -> None:
    _, client, _ = bench
    rep = client.control("run", **params)
    assert not rep.ok and rep.data.get("key") == key and words in rep.message, rep.message
    assert client.status().state == "idle"


def test_malformed_requests_get_a_clear_reply(bench) -> None:
    _, client, _ = bench
    for payload in (b"", b"\xff\x00garbage", b'{"kind": "control_request"}'):
        rep = decode(client.get(KEYS.control("run"), payload), ControlReply)
        assert not rep.ok and rep.message.startswith("malformed control request")
    req = ControlRequest("abort", "x1", {})
    rep = decode(client.get(KEYS.control("run"), encode(req)), ControlReply)
    assert not rep.ok and "sent to control/run" in rep.message
    assert client.status().state == "idle"


def test_a_scripted_gyro_dropout_faults_the_board_and_is_in_the_record(bench) -> None:
    _, client, _ = bench
    fault = {"kind": "gyro.silence", "at_s": 0.5, "duration_s": 0.2}
    rep = client.control("run", profile="still", duration_s=1.0, faults=[fault])
    assert rep.ok, rep.message
    res = client.wait_result(rep.data["run_id"])
    assert res["board_state"] == "FAULT" and "GYRO_TIMEOUT" in res["board_faults"], res
    events = read_record(res["record"]).messages["/events"]
    start = [e for e in events if e["kind"] == "fault.start"]
    end = [e for e in events if e["kind"] == "fault.end"]
    assert start and end and start[0]["data"]["fault"] == "gyro.silence"
    assert end[0]["t"] - start[0]["t"] == pytest.approx(0.2, abs=2e-3)


SUBSCRIBER = textwrap.dedent("""
    import json, sys, time, zenoh
    from protocols.telemetry import Event, TelemetryBatch, decode
    endpoint, bench = sys.argv[1], sys.argv[2]
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps("peer"))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps([]))
    c.insert_json5("connect/endpoints", json.dumps([endpoint]))
    s = zenoh.open(c)
    got = {"samples": 0, "end": None}
    def on_t(sample):
        got["samples"] += len(decode(sample.payload.to_bytes(), TelemetryBatch).t)
    def on_e(sample):
        ev = decode(sample.payload.to_bytes(), Event)
        if ev.kind == "scenario.end":
            got["end"] = ev.data
    subs = [s.declare_subscriber(f"losbench/{bench}/telemetry", on_t),
            s.declare_subscriber(f"losbench/{bench}/events", on_e)]
    print("ready", flush=True)
    end = time.monotonic() + 120
    while got["end"] is None and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(0.5)
    print(json.dumps(got), flush=True)
    s.close()
""")


def test_a_subscriber_in_another_process_counts_every_sample_of_a_run(bench) -> None:
    service, client, port = bench
    proc = subprocess.Popen(
        [sys.executable, "-c", SUBSCRIBER, f"tcp/127.0.0.1:{port}", BENCH],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "ready"
        assert service.telemetry.wait_for_subscribers(10.0)
        time.sleep(0.5)  # the events subscription too
        rep = client.control("run", profile="thesis_3", duration_s=3.0)
        assert rep.ok, rep.message
        res = client.wait_result(rep.data["run_id"])
        out, err = proc.communicate(timeout=60)
        got = json.loads(out.strip().splitlines()[-1])
        assert got["end"] is not None and got["end"]["run_id"] == rep.data["run_id"], err
        assert got["samples"] == res["telemetry_samples"] == res["ticks"]
    finally:
        proc.kill()


def test_a_real_time_run_against_the_board_process(bench) -> None:
    """clock=realtime: the emulated board as its own process behind an SLCAN pty, on the wall
    clock; the result carries the run's timing and its validity."""
    _, client, _ = bench
    rep = client.control("run", profile="still", duration_s=1.5, clock="realtime")
    assert rep.ok, rep.message
    res = client.wait_result(rep.data["run_id"])
    assert res["outcome"] == "completed" and res["clock"] == "realtime", res
    assert res["armed"], res
    if not res["timing_valid"]:
        pytest.skip(f"run invalid on this loaded machine: {res['timing_invalid_why']}")
    assert res["board_state"] == "RUNNING", (res["board_faults"], res)
    assert "jitter_p99_us" in res and "latency_p50_us" in res and "timing_valid" in res
    assert res["telemetry_samples"] == res["ticks"]
    assert res["los_pp_pitch_rad"] < 1e-3
