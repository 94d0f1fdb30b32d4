"""The bench service survives what a lab throws at it: two clients starting runs at the same
moment, a subscriber that dies mid-run, and (rate-table mode) the serial port closing under it."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading
import time

import pytest

from bench.client import BenchClient
from bench.ratetable import RateTableReader
from bench.recorder import read_record
from bench.service import BenchService, ServiceConfig
from bench.table_emulator import EmulatedRateTable
from bench.zenoh_link import free_tcp_port, open_session
from drivers.serial_link import PtyPair, open_serial
from plant_sim.rate_table import Hold


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    port = free_tcp_port()
    server = open_session(listen_port=port)
    service = BenchService(
        server, ServiceConfig(bench_id="survive", record_dir=tmp_path_factory.mktemp("runs"))
    ).start()
    sessions = [open_session(connect=[f"tcp/127.0.0.1:{port}"]) for _ in range(2)]
    time.sleep(0.3)
    yield port, [BenchClient(s, "survive") for s in sessions]
    for s in sessions:
        s.close()
    service.close()
    server.close()


def test_two_clients_starting_at_once_get_one_run_and_one_clear_refusal(served) -> None:
    _, (a, b) = served
    go = threading.Barrier(2)
    replies = {}

    def start(name: str, client: BenchClient) -> None:
        go.wait()
        replies[name] = client.run(profile="still", duration_s=0.5, client=name)

    threads = [threading.Thread(target=start, args=(n, c)) for n, c in (("alice", a), ("bob", b))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    ok = [n for n, r in replies.items() if r.ok]
    refused = [r for r in replies.values() if not r.ok]
    assert len(ok) == 1 and len(refused) == 1
    assert "busy" in refused[0].message and ok[0] in refused[0].message
    res = (a if ok[0] == "alice" else b).wait_result(replies[ok[0]].data["run_id"])
    assert res["outcome"] == "completed"
    again = b.run(profile="still", duration_s=0.2, client="bob")
    assert again.ok, again.message
    assert b.wait_result(again.data["run_id"])["outcome"] == "completed"


DYING = textwrap.dedent(
    """
    import sys, time
    from bench.client import BenchClient
    from bench.zenoh_link import open_session
    s = open_session(connect=[sys.argv[1]])
    BenchClient(s, "survive").subscribe(lambda b: None)
    print("subscribed", flush=True)
    time.sleep(60)
    """
)


def test_a_subscriber_killed_mid_run_costs_nothing(served) -> None:
    port, (a, _) = served
    sub = subprocess.Popen(
        [sys.executable, "-c", DYING, f"tcp/127.0.0.1:{port}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert "subscribed" in sub.stdout.readline()
    rep = a.run(profile="thesis_1", duration_s=3.0, client="alice")
    time.sleep(1.0)
    sub.kill()
    sub.wait(10)
    res = a.wait_result(rep.data["run_id"])
    assert res["outcome"] == "completed" and res["late_ticks"] == 0
    assert res["telemetry_batches_dropped"] == 0
    record = read_record(res["record"])
    assert (
        record.complete
        and sum(len(b["t"]) for b in record.messages["/telemetry"]) == (res["ticks"])
    )
    assert a.status().state == "idle"


def _table_on_a_pty():
    """The emulated table streaming on a pty (30 s at rest) to a reader: its parts, started."""
    pair = PtyPair()
    gyro = open_serial(pair.board_path, timeout=0.0, write_timeout=0.0)
    emu = EmulatedRateTable(gyro, Hold(0.0, 30.0))
    stop = threading.Event()
    th = threading.Thread(target=emu.run, kwargs={"should_stop": stop.is_set}, daemon=True)
    reader = RateTableReader(pair.bench, 1000, "z")
    th.start()
    return pair, gyro, emu, stop, th, reader


def test_the_gyro_port_closing_under_the_reader_ends_the_run_and_keeps_the_data() -> None:
    pair, gyro, emu, stop, th, reader = _table_on_a_pty()
    threading.Timer(1.0, lambda: (stop.set(), gyro.close())).start()
    t0 = time.monotonic()
    reader.run(None, idle_timeout_s=0.5)
    th.join(5)
    pair.close()
    assert time.monotonic() - t0 < 5.0, "the reader noticed the line went quiet"
    assert 800 < reader.frames <= emu.frames
    assert len(reader.data().t) == reader.frames
    assert emu.line_error is None or "not open" in emu.line_error


def test_the_benchs_own_port_closing_under_the_reader_is_reported_not_raised() -> None:
    pair, gyro, _, stop, th, reader = _table_on_a_pty()
    threading.Timer(1.0, pair.bench.close).start()
    reader.run(None, idle_timeout_s=5.0)
    stop.set()
    th.join(5)
    gyro.close()
    pair.close()
    assert reader.link_error is not None and reader.frames > 800
    assert len(reader.data().t) == reader.frames


def test_the_board_losing_power_and_coming_back(served) -> None:
    """Off, the board says nothing and the drives' watchdogs idle them; on again, it boots,
    sets the gyro up, arms the drives, and the bench sends it its mode again."""
    _, (a, _) = served
    rep = a.run(
        profile="still",
        duration_s=2.5,
        client="alice",
        faults=[{"kind": "board.power_off", "at_s": 0.3, "duration_s": 0.4}],
    )
    assert rep.ok, rep.message
    res = a.wait_result(rep.data["run_id"])
    assert res["outcome"] == "completed", res
    assert res["board_power_cycles"] == 1 and res["board_state"] == "RUNNING"
    assert res["links"]["drive_watchdog_trips"] == 4
    kinds = [e["kind"] for e in read_record(res["record"]).messages["/events"]]
    assert kinds.index("fault.start") < kinds.index("fault.end") < kinds.index("board.rebooted")


def test_a_board_process_losing_power_in_real_time_and_coming_back(served) -> None:
    """Real time: the board's process is killed (power lost) and a fresh one started on the same
    pty and SLCAN pty; it boots, arms, and the bench sends the mode again."""
    _, (a, _) = served
    rep = a.run(
        profile="still",
        duration_s=5.0,
        clock="realtime",
        client="alice",
        faults=[{"kind": "board.power_off", "at_s": 0.5, "duration_s": 0.5}],
    )
    assert rep.ok, rep.message
    res = a.wait_result(rep.data["run_id"], 120.0)
    assert res["outcome"] == "completed", res
    assert res["board_power_cycles"] == 1
    record = read_record(res["record"]).messages
    sent = b"".join(
        bytes.fromhex(m["hex"])
        for m in record["/serial/gyro"]
        if m["direction"] == "board_to_bench"
    )
    arms = [m for m in record["/can"] if (m["decoded"] or "") == "SetAxisState"]
    assert sent.count(b"=CONFIG,1") == 2, "both boots set the gyro up"
    assert len(arms) >= 8, "both boots armed the four drives"
    if not res["timing_valid"]:
        pytest.skip(
            f"the board came back; its end state is not judged: {res['timing_invalid_why']}"
        )
    assert res["board_state"] == "RUNNING", res
    events = record["/events"]
    (end,) = [e for e in events if e["kind"] == "fault.end"]
    (back,) = [e for e in events if e["kind"] == "board.rebooted"]
    assert back["t"] - end["t"] > 0.3, "a new process boots: the first status is its own"
