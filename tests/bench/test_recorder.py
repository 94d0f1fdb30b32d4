"""The run record: MCAP readable after a clean close, and after the recording process is killed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from bench.recorder import Recorder, read_record
from protocols.telemetry import Event, TelemetryBatch, decode, encode


def test_a_closed_record_has_everything(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with Recorder(path, "t1") as rec:
        for k in range(20):
            batch = TelemetryBatch(
                bench_id="t1",
                seq=k,
                clock="lockstep",
                t=((k + 1) * 0.05,),
                channels={"los.err_pitch": (1e-6 * k,)},
            )
            rec.telemetry(encode(batch), (k + 1) * 0.05)
        rec.event(
            encode(
                Event(
                    bench_id="t1",
                    seq=0,
                    t=0.5,
                    kind="fault.start",
                    severity="warning",
                    message="gyro dropout",
                    data={},
                )
            ),
            0.5,
        )
        rec.serial("bench_to_board", bytes.fromhex("fe81ff55"), 0.001)
        rec.can_frame("board_to_bench", 0x04E, bytes(8), 0.002, decoded="Axis2_Set_Input_Torque")
    got = read_record(path)
    assert got.complete and got.error is None
    assert len(got.messages["/telemetry"]) == 20
    assert got.messages["/telemetry"][7]["seq"] == 7
    batch = decode(json.dumps(got.messages["/telemetry"][7]).encode(), TelemetryBatch)
    assert batch.channels["los.err_pitch"] == (7e-6,)
    assert got.messages["/events"][0]["kind"] == "fault.start"
    assert got.messages["/serial/gyro"][0]["hex"] == "fe81ff55"
    assert got.messages["/can"][0]["id"] == 0x04E
    asc = path.with_suffix(".asc").read_text()
    assert "4E" in asc.upper()


WRITER = textwrap.dedent("""
    import sys, time
    from bench.recorder import Recorder
    rec = Recorder(sys.argv[1], "killed", flush_interval_s=0.05)
    k = 0
    while True:
        rec.serial("bench_to_board", bytes([k % 256]) * 36, k * 1e-3)
        k += 1
        if k == 200:
            print("200", flush=True)
        time.sleep(0.0005)
""")


def test_a_killed_run_leaves_a_readable_record(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "200"
        time.sleep(0.3)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    got = read_record(path)
    assert not got.complete and got.error
    frames = got.messages["/serial/gyro"]
    assert len(frames) >= 200, "everything flushed before the kill is there"
    assert [f["hex"][:2] for f in frames[:3]] == ["00", "01", "02"]


def test_background_writes_keep_every_frame_in_order_and_flush_as_they_go(tmp_path) -> None:
    from bench.recorder import Recorder, read_record

    path = tmp_path / "bg.mcap"
    rec = Recorder(path, "bg", flush_interval_s=0.05, background=True)
    for i in range(500):
        rec.serial("bench_to_board", bytes([i % 256]), i * 1e-3)
        rec.can_frame("board_to_bench", 0x2E, i.to_bytes(4, "little"), i * 1e-3, decoded="X")
    time.sleep(0.5)
    partial = read_record(path)  # as a killed run would leave it: no summary yet
    assert not partial.complete and len(partial.messages["/can"]) == 500
    rec.close()
    whole = read_record(path)
    assert whole.complete
    ids = [int.from_bytes(bytes.fromhex(m["hex"]), "little") for m in whole.messages["/can"]]
    assert ids == list(range(500))
    assert len(whole.messages["/serial/gyro"]) == 500
