"""Every fault of the catalogue, scripted into a run of the bench service against the emulated
board in lockstep, does what it says at the wire or in the plant, and is marked in the record."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from bench.client import BenchClient
from bench.recorder import read_record
from bench.scenario import FAULT_KINDS, ScenarioError, parse_fault
from bench.service import BenchService, ServiceConfig
from bench.zenoh_link import free_tcp_port, open_session
from protocols.kvh_stream import FormatAStreamDecoder

AT, FOR = 0.3, 0.3


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    port = free_tcp_port()
    server = open_session(listen_port=port)
    service = BenchService(
        server, ServiceConfig(bench_id="faults", record_dir=tmp_path_factory.mktemp("runs"))
    ).start()
    session = open_session(connect=[f"tcp/127.0.0.1:{port}"])
    time.sleep(0.3)
    client = BenchClient(session, "faults")

    def run(profile: str = "still", run_s: float = 1.0, **fault) -> tuple[dict, dict]:
        faults = [{"at_s": AT, **fault}] if fault else []
        rep = client.run(profile=profile, duration_s=run_s, faults=faults)
        assert rep.ok, rep.message
        res = client.wait_result(rep.data["run_id"])
        assert res["outcome"] == "completed", res
        return res, read_record(res["record"]).messages

    yield run
    session.close()
    service.close()
    server.close()


def _series(msgs: dict, name: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.concatenate([b["t"] for b in msgs["/telemetry"]])
    v = np.concatenate(
        [[math.nan if x is None else x for x in b["channels"][name]] for b in msgs["/telemetry"]]
    )
    return t, v


def _los_max_after(res: dict, msgs: dict) -> float:
    t, p = _series(msgs, "los.err_pitch")
    _, y = _series(msgs, "los.err_yaw")
    sel = t >= res["t_mode_s"] + AT
    return float(np.max(np.maximum(np.abs(p[sel]), np.abs(y[sel]))))


def _gyro_frames(msgs: dict):
    dec = FormatAStreamDecoder()
    frames = []
    for m in msgs["/serial/gyro"]:
        if m["direction"] == "bench_to_board":
            frames += dec.feed(bytes.fromhex(m["hex"]))
    return frames, dec.counters


def test_every_fault_kind_is_documented_and_checked() -> None:
    for kind, spec in FAULT_KINDS.items():
        raw = {"kind": kind, "at_s": 0.1}
        if spec:
            with pytest.raises(ScenarioError, match="required"):
                parse_fault("f", raw, 1.0)
        for p, ps in spec.items():
            raw[p] = ps.choices[0] if ps.choices else ps.lo if ps.lo > 0 else ps.hi / 2
        parse_fault("f", raw, 1.0)
    with pytest.raises(ScenarioError, match=r"f\.delay_ms: must be a whole number of ms"):
        parse_fault("f", {"kind": "gyro.latency", "delay_ms": 2.5}, 1.0)
    with pytest.raises(ScenarioError, match=r"f\.about: must be one of roll, pitch, yaw"):
        parse_fault("f", {"kind": "plant.base_shock", "about": "x", "rate_rad_s": 1.0}, 1.0)


def test_the_start_and_end_of_a_fault_are_events_and_telemetry(bench) -> None:
    res, msgs = bench(kind="gyro.noise_burst", sigma_rad_s=1e-3)
    ev = [e for e in msgs["/events"] if e["kind"] in ("fault.start", "fault.end")]
    assert [e["kind"] for e in ev] == ["fault.start"]  # no duration: to the end of the run
    assert ev[0]["t"] == pytest.approx(res["t_mode_s"] + AT, abs=1.5e-3)
    t, active = _series(msgs, "fault.active")
    assert np.all(active[t > ev[0]["t"] + 2e-3] == 1) and np.all(active[t < ev[0]["t"]] == 0)


def test_gyro_bit_flips_break_the_crc_of_exactly_those_frames(bench) -> None:
    _, msgs = bench(kind="gyro.bit_flip", n=7)
    _, counters = _gyro_frames(msgs)
    assert counters.crc_errors == 7


def test_gyro_latency_delays_the_frames_on_the_wire(bench) -> None:
    res, msgs = bench("thesis_1", kind="gyro.latency", delay_ms=5, duration_s=FOR)
    frames, _ = _gyro_frames(msgs)
    wire = np.array([f.rotation[2] for f in frames])
    t, plant = _series(msgs, "gyro.rate_z")
    n = min(len(wire), len(plant))
    wire, plant, t = wire[-n:], plant[-n:], t[-n:]
    t0 = res["t_mode_s"] + AT

    def lag(sel: np.ndarray) -> int:
        err = [np.max(np.abs(wire[sel] - np.roll(plant, k)[sel])) for k in range(12)]
        assert min(err) < 1e-5, err  # float32 on the wire
        return int(np.argmin(err))

    before = lag((t > t0 - 0.25) & (t < t0 - 0.01))
    during = lag((t > t0 + 0.05) & (t < t0 + FOR - 0.05))
    after = lag(t > t0 + FOR + 0.05)
    assert during - before == 5 and after == before


@pytest.mark.parametrize(
    ("fault", "profile", "min_los_rad"),
    [
        ({"kind": "gyro.bias_step", "bias_rad_s": 0.02, "duration_s": FOR}, "still", 3e-3),
        ({"kind": "plant.base_shock", "about": "yaw", "rate_rad_s": 0.5}, "still", 1e-3),
        ({"kind": "plant.imbalance", "axis": "oe", "torque_nm": 20.0, "duration_s": FOR},
         "still", 1e-3),
        ({"kind": "plant.torque_loss", "axis": "ia", "duration_s": FOR}, "thesis_1", 1e-2),
    ],
)  # fmt: skip
def test_signal_and_plant_faults_disturb_the_los(bench, fault, profile, min_los_rad) -> None:
    res, msgs = bench(profile, **fault)
    assert _los_max_after(res, msgs) > min_los_rad
    assert res["board_state"] == "RUNNING", "a disturbance, not a fault the board trips on"


def test_more_friction_holds_the_los_worse(bench) -> None:
    base, m0 = bench("thesis_1")
    res, m1 = bench("thesis_1", kind="plant.friction", axis="ia", factor=8.0, duration_s=FOR)
    assert _los_max_after(res, m1) > 2 * _los_max_after(base, m0)


def test_a_drive_going_idle_trips_the_board(bench) -> None:
    res, _ = bench(kind="drive.idle", axis="ie")
    assert res["board_state"] == "FAULT" and "DRIVE_IDLE" in res["board_faults"]


def test_delayed_commands_reach_the_drives_late(bench) -> None:
    res, _ = bench(kind="can.delay_commands", delay_ms=3, duration_s=FOR)
    assert res["links"]["board_commands_delayed"] >= 4 * FOR * 1000 * 0.9


def test_bus_off_trips_the_drive_watchdogs_and_the_board(bench) -> None:
    res, _ = bench(kind="can.bus_off", duration_s=FOR)
    assert res["links"]["drive_watchdog_trips"] >= 1
    assert res["board_state"] == "FAULT"
    assert {"ENCODER_TIMEOUT", "HEARTBEAT_LOST"} & set(res["board_faults"])
