"""The emulated board behind real wires: a pty for the gyro line, a python-can bus for CAN.

A minimal stand-in for the bench plays the gyro (frames on the pty) and the drives (heartbeats,
encoder estimates, obeying Set_Axis_State) so the board's start-up, control and fault reaction
can be watched from the bench's side of the wires: once with the board in a thread on a virtual
bus, once as its own process (`bench board`) reaching the bus through the SLCAN pty bridge.
"""

from __future__ import annotations

import csv
import json
import time

import can
import pytest

from bench.dut import REAL_TIME_LOOP_DELAY_MS, _gains, board_process, start_board_thread
from bench.errors import CliError
from controllers.board import TRACE_COLUMNS
from controllers.stabilizer import StabilizerGains
from drivers.can_link import send_raw
from drivers.serial_link import PtyPair
from protocols.board_messages import (
    BoardFault,
    BoardState,
    BoardStatus,
    decode_any_frame,
    encode_any,
)
from protocols.cansimple import EncoderEstimates, Heartbeat, SetAxisState, SetInputTorque
from protocols.kvh_commands import LineSplitter, SetConfigMode, parse_command
from protocols.kvh_frame import FormatAFrame, encode_frame
from protocols.odrive_enums import AxisState, ODriveError, ProcedureResult


class MiniBench:
    """Gyro frames out on the pty, drives answering on the bus; records what the board sends."""

    def __init__(self, pty: PtyPair, bus: can.BusABC) -> None:
        self.pty, self.bus = pty, bus
        self.state = [AxisState.IDLE] * 4
        self.torques: list[SetInputTorque] = []
        self.statuses: list[BoardStatus] = []
        self.commands: list = []
        self.seq = 0
        self.splitter = LineSplitter()
        # load the codecs now: a first decode builds the CAN database (100+ ms), a stall of the
        # gyro line that a board with a 30 ms gyro budget rightly faults on
        arb, data = encode_any(
            Heartbeat(0, ODriveError(0), AxisState.IDLE, ProcedureResult.SUCCESS, False)
        )
        decode_any_frame(can.Message(arbitration_id=arb, data=data, is_extended_id=False))
        decode_any_frame(can.Message(arbitration_id=0x00C, data=bytes(8), is_extended_id=False))
        encode_frame(FormatAFrame((0.0, 0.0, 0.0), (0, 0, -1.0)))

    def _send(self, msg) -> None:
        arb, data = encode_any(msg)
        send_raw(self.bus, arb, data)

    def cycle(self, k: int, gyro: bool = True) -> None:
        for line in self.splitter.feed(self.pty.bench.read(4096) or b""):
            self.commands.append(parse_command(line))
        while (m := self.bus.recv(timeout=0.0)) is not None:
            msg = decode_any_frame(m)
            if isinstance(msg, SetAxisState):
                self.state[msg.node] = msg.state
            elif isinstance(msg, SetInputTorque):
                self.torques.append(msg)
            elif isinstance(msg, BoardStatus):
                self.statuses.append(msg)
        for node in range(4):
            if k % 4 == 0:
                self._send(EncoderEstimates(node, 0.0, 0.0))
            if k % 20 == node:
                self._send(
                    Heartbeat(
                        node, ODriveError(0), self.state[node], ProcedureResult.SUCCESS, False
                    )
                )
        if gyro:
            self.pty.bench.write(
                encode_frame(FormatAFrame((0.0, 1e-3, -2e-3), (0, 0, -1.0), sequence=self.seq))
            )
            self.seq = (self.seq + 1) % 128

    def run(self, ticks: int, gyro: bool = True, period_s: float = 1e-3) -> None:
        t0 = time.monotonic()
        for k in range(ticks):
            self.cycle(k, gyro)
            time.sleep(max(0.0, t0 + (k + 1) * period_s - time.monotonic()))


def _check_lifecycle(bench: MiniBench) -> None:
    bench.run(600)
    assert SetConfigMode(True) in bench.commands and SetConfigMode(False) in bench.commands
    assert bench.state == [AxisState.CLOSED_LOOP_CONTROL] * 4, "the board armed every drive"
    n_running = len(bench.torques)
    assert n_running > 100, "torque commands flow while frames come"
    assert {t.node for t in bench.torques} == {0, 1, 2, 3}
    bench.run(100, gyro=False)
    assert bench.state == [AxisState.IDLE] * 4, "gyro silence: drives idled"
    faults = [s for s in bench.statuses if s.state is BoardState.FAULT]
    assert faults and BoardFault.GYRO_TIMEOUT in faults[0].faults
    assert [t.torque_nm for t in bench.torques[len(bench.torques) - 4 :]] == [0.0] * 4


def test_board_in_a_thread_over_a_pty_and_a_virtual_bus() -> None:
    with PtyPair(timeout=0) as pty:
        bench_bus = can.Bus(interface="virtual", channel="board-thread-test")
        # a 30 ms gyro budget: a test process on a loaded machine can stall past 5 ms, and the
        # 100 ms of silence below must still fault it
        runner = start_board_thread(
            pty.board_path, "virtual:board-thread-test", gyro_timeout_s=0.03
        )
        try:
            _check_lifecycle(MiniBench(pty, bench_bus))
            summary = runner.stats.summary()
            assert summary["ticks"] > 100 and summary["cycle_p50_us"] < 5000
        finally:
            runner.stop()
            runner.bus.shutdown()
            bench_bus.shutdown()


def test_board_as_its_own_process_over_slcan(tmp_path) -> None:
    trace = tmp_path / "trace.csv"
    with board_process(
        "board-proc-test", 3.5, "--gyro-timeout-ms", "30", "--trace", str(trace)
    ) as board:
        _check_lifecycle(MiniBench(board.pty, board.bus))
        out, err = board.finish(timeout_s=30)
        assert board.proc.returncode == 0, err
        report = json.loads(out.strip().splitlines()[-1])
        assert report["state"] == "FAULT" and "GYRO_TIMEOUT" in report["faults"]
        assert report["ticks"] > 100
        # the drives' estimates reach the firmware fresh: the SLCAN reader once let them lag
        # 21 ms behind four transmit acks per frame (drivers/slcan_bus.py)
        assert report["encoder_age_max_us"] < 20_000
    rows = list(csv.reader(trace.open()))
    assert tuple(rows[0]) == TRACE_COLUMNS
    assert 100 < len(rows) - 1 <= report["ticks"], "one row per control tick"
    ages = [float(r[TRACE_COLUMNS.index("enc_age_ie_s")]) for r in rows[1:]]
    assert max(ages) < 0.02


def test_board_gain_overrides_are_checked() -> None:
    base = StabilizerGains.for_loop_delay(REAL_TIME_LOOP_DELAY_MS / 1e3)
    g = _gains(REAL_TIME_LOOP_DELAY_MS, '{"outer_integral_ratio": 0.1}')
    assert g.outer_integral_ratio == 0.1 and g.rate_crossover_hz == base.rate_crossover_hz
    for bad, why in (
        ("[1]", "JSON object"),
        ('{"rate_crosover_hz": 30}', "unknown field 'rate_crosover_hz'"),
        ('{"friction_feedforward": 1}', "must be a bool"),
        ('{"outer_bandwidth_hz": "8"}', "must be a float"),
        ("{oops", "not JSON"),
    ):
        with pytest.raises(CliError, match=why):
            _gains(REAL_TIME_LOOP_DELAY_MS, bad)
