"""SLCAN pty bridge against a real separate process running python-can's ``slcan`` interface."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator

import can
import pytest
import serial

from drivers.slcan_bridge import SlcanPtyBridge, format_frame, parse_frame

CHILD = r"""
import sys, time, can
mode, path, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
GARBAGE = [
    b"hello\r", b"t12\r", b"t1234GG\r", b"t8000\r", b"t1239" + b"00" * 9 + b"\r",
    b"\xff\xfe\x00\r", b"x" * 500 + b"\r", b"t1232AB\r", b"T2000000000\r", b"r1238FF\r",
]
bus = can.Bus(interface="slcan", channel=path, bitrate=1000000, sleep_after_open=0)
deadline = time.monotonic() + 30
try:
    if mode == "echo":
        while time.monotonic() < deadline:
            msg = bus.recv(timeout=0.2)
            if msg is None:
                continue
            if msg.arbitration_id == 0x7FF and not msg.is_extended_id:
                break
            bus.send(can.Message(
                arbitration_id=msg.arbitration_id + 1, is_extended_id=msg.is_extended_id,
                is_remote_frame=msg.is_remote_frame, dlc=msg.dlc,
                data=None if msg.is_remote_frame else msg.data))
    else:
        if mode == "garbage":
            for line in GARBAGE:
                bus.serialPortOrig.write(line)
        for i in range(n):
            bus.send(can.Message(arbitration_id=0x100 + i % 16, data=i.to_bytes(4, "little"),
                                 is_extended_id=False))
            if mode == "garbage" and i % 100 == 50:
                bus.serialPortOrig.write(GARBAGE[i // 100 % len(GARBAGE)])
finally:
    bus.shutdown()
print("done", flush=True)
"""
GARBAGE_LINES = 10
STOP = can.Message(arbitration_id=0x7FF, is_extended_id=False)


class Rig:
    """A bridge on a virtual bus, the bench's own bus on the same channel, and board processes."""

    def __init__(self, **bridge_kwargs: object) -> None:
        channel = f"slcan-test-{uuid.uuid4().hex}"
        self.peer = can.Bus(interface="virtual", channel=channel)
        self.bridge = SlcanPtyBridge(
            can.Bus(interface="virtual", channel=channel), owns_bus=True, **bridge_kwargs
        )
        self.children: list[subprocess.Popen[str]] = []

    def spawn(self, mode: str, n: int = 0) -> subprocess.Popen[str]:
        child = subprocess.Popen(
            [sys.executable, "-c", CHILD, mode, self.bridge.board_path, str(n)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.children.append(child)
        if not self.bridge.wait_open(10.0):
            _, err = _finish(child)
            pytest.fail(f"the board process never opened the channel:\n{err}")
        return child

    def close(self) -> None:
        for child in self.children:
            _finish(child)
        self.bridge.close()
        self.peer.shutdown()


def _finish(child: subprocess.Popen[str], timeout: float = 5.0) -> tuple[str, str]:
    try:
        return child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        child.kill()
        return child.communicate()


def _open_fds() -> set[tuple[str, str]]:
    """(fd, what it points to) of every open descriptor: a reused number is a new one."""
    out = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            out.add((fd, os.readlink(f"/proc/self/fd/{fd}")))
        except OSError:  # the listing's own descriptor, gone already
            continue
    return out


def _bridge_threads() -> list[str]:
    return [t.name for t in threading.enumerate() if t.name.startswith("slcan-bridge")]


@pytest.fixture
def rig() -> Iterator[Rig]:
    fds = _open_fds()
    r = Rig()
    yield r
    r.close()
    assert _bridge_threads() == []
    # new descriptors still open are a leak; others may close meanwhile (a Zenoh session of an
    # earlier test winds its sockets down in its own threads)
    assert _open_fds() - fds == set(), "file descriptors leaked"


def _recv(bus: can.BusABC, n: int, timeout: float) -> list[can.Message]:
    got: list[can.Message] = []
    deadline = time.monotonic() + timeout
    while len(got) < n and (left := deadline - time.monotonic()) > 0:
        msg = bus.recv(timeout=min(left, 0.5))
        if msg is not None:
            got.append(msg)
    return got


def _seq(msg: can.Message) -> int:
    return int.from_bytes(msg.data, "little")


def test_echo_10000_frames_each_way_lossless_and_in_order(rig: Rig) -> None:
    child = rig.spawn("echo")
    n = 10_000
    t0 = time.perf_counter()
    for i in range(n):
        rig.peer.send(
            can.Message(
                arbitration_id=0x10 + i % 16, data=i.to_bytes(4, "little"), is_extended_id=False
            )
        )
    got = _recv(rig.peer, n, timeout=30.0)
    dt = time.perf_counter() - t0
    assert len(got) == n, f"{len(got)} of {n} echoes came back"
    assert [_seq(m) for m in got] == list(range(n))
    assert [m.arbitration_id for m in got] == [0x11 + i % 16 for i in range(n)]
    assert not any(m.is_extended_id or m.is_remote_frame for m in got)
    rig.peer.send(STOP)
    _, err = _finish(child)
    assert child.returncode == 0, err
    assert rig.bridge.wait_closed(2.0), "python-can's shutdown sends C"
    c = rig.bridge.counters
    assert c.frames_to_board == n + 1 and c.frames_to_bus == n
    assert c.malformed_lines == 0 and c.refused == 0
    assert c.dropped_overflow == c.dropped_closed == 0
    print(f"slcan echo: {n / dt:,.0f} frames/s each way")


def test_board_sends_10000_frames_lossless_in_order_then_reconnects(rig: Rig) -> None:
    n = 10_000
    child = rig.spawn("send", n)
    got = _recv(rig.peer, n, timeout=30.0)
    _, err = _finish(child)
    assert child.returncode == 0, err
    assert len(got) == n
    assert [_seq(m) for m in got] == list(range(n))
    assert [m.arbitration_id for m in got] == [0x100 + i % 16 for i in range(n)]
    assert rig.bridge.wait_closed(2.0)
    again = rig.spawn("send", 50)
    assert [_seq(m) for m in _recv(rig.peer, 50, timeout=10.0)] == list(range(50))
    _finish(again)
    assert rig.bridge.counters.frames_to_bus == n + 50


def test_remote_and_extended_frames_round_trip(rig: Rig) -> None:
    child = rig.spawn("echo")
    sent = [
        can.Message(arbitration_id=0x020, data=b"", is_extended_id=False),
        can.Message(arbitration_id=0x029, is_remote_frame=True, dlc=8, is_extended_id=False),
        can.Message(arbitration_id=0x03C, is_remote_frame=True, dlc=0, is_extended_id=False),
        can.Message(arbitration_id=0x7FD, data=bytes(range(8)), is_extended_id=False),
        can.Message(arbitration_id=0x1FFFFFFE, data=b"\xde\xad\xbe\xef", is_extended_id=True),
        can.Message(arbitration_id=0x12345678, is_remote_frame=True, dlc=4, is_extended_id=True),
        can.Message(arbitration_id=0x00000001, data=b"\x00", is_extended_id=True),
    ] * 100
    for msg in sent:
        rig.peer.send(msg)
    got = _recv(rig.peer, len(sent), timeout=20.0)
    assert len(got) == len(sent)
    for s, g in zip(sent, got, strict=True):
        assert g.arbitration_id == s.arbitration_id + 1
        assert (g.is_extended_id, g.is_remote_frame, g.dlc) == (
            s.is_extended_id,
            s.is_remote_frame,
            s.dlc,
        )
        if not s.is_remote_frame:
            assert bytes(g.data) == bytes(s.data)
    rig.peer.send(STOP)
    _, err = _finish(child)
    assert child.returncode == 0, err


def test_garbage_from_the_board_process_is_counted_and_skipped(rig: Rig) -> None:
    n = 1000
    child = rig.spawn("garbage", n)
    got = _recv(rig.peer, n, timeout=20.0)
    _, err = _finish(child)
    assert child.returncode == 0, err
    assert [_seq(m) for m in got] == list(range(n))
    assert rig.peer.recv(timeout=0.05) is None, "a garbage line became a frame"
    assert rig.bridge.counters.malformed_lines == GARBAGE_LINES + n // 100
    assert rig.bridge.counters.frames_to_bus == n


def _expect(port: serial.Serial, data: bytes, reply: bytes) -> None:
    port.write(data)
    assert port.read(len(reply)) == reply, f"reply to {data!r}"


@pytest.fixture
def raw_board(rig: Rig) -> Iterator[serial.Serial]:
    """The board end opened as a plain serial port, to speak SLCAN by hand."""
    port = serial.Serial(rig.bridge.board_path, 115200, timeout=1.0)
    yield port
    port.close()


def test_adapter_commands_and_refusals(rig: Rig, raw_board: serial.Serial) -> None:
    bridge = rig.bridge
    _expect(raw_board, b"V\r", b"V1013\r")
    _expect(raw_board, b"N\r", b"NLB01\r")
    _expect(raw_board, b"F\r", b"\a")
    _expect(raw_board, b"t1000\r", b"\a")
    rig.peer.send(can.Message(arbitration_id=0x42, data=b"\x01", is_extended_id=False))
    deadline = time.monotonic() + 2
    while bridge.counters.dropped_closed < 1 and time.monotonic() < deadline:
        time.sleep(0.005)
    assert bridge.counters.dropped_closed == 1
    _expect(raw_board, b"S6\r", b"\r")
    assert bridge.bitrate == 500_000
    _expect(raw_board, b"s0314\r", b"\r")
    assert bridge.bitrate is None
    _expect(raw_board, b"\r", b"\r")
    _expect(raw_board, b"O\r", b"\r")
    assert bridge.is_open
    _expect(raw_board, b"S8\r", b"\a")
    _expect(raw_board, b"F\r", b"F00\r")
    _expect(raw_board, b"Z0\r", b"\r")
    _expect(raw_board, b"Z1\r", b"\a")
    _expect(raw_board, b"d1231AA\r", b"\a")
    _expect(raw_board, b"t1000\r\nt7FF1ab\r", b"\r\r")
    got = _recv(rig.peer, 2, timeout=2.0)
    assert [(m.arbitration_id, bytes(m.data)) for m in got] == [(0x100, b""), (0x7FF, b"\xab")]
    _expect(raw_board, b"C\r", b"\r")
    assert not bridge.is_open
    _expect(raw_board, b"L\r", b"\r")
    _expect(raw_board, b"t1000\r", b"\a")
    rig.peer.send(can.Message(arbitration_id=0x1ABCDEF0, data=b"\x01\x02", is_extended_id=True))
    assert raw_board.read(len(b"T1ABCDEF020102\r")) == b"T1ABCDEF020102\r"
    c = bridge.counters
    assert c.refused == 6 and c.malformed_lines == 0 and c.frames_to_bus == 2
    assert c.frames_to_board == 1


def test_garbage_lines_on_the_pty_get_bel_and_resync(rig: Rig, raw_board: serial.Serial) -> None:
    _expect(raw_board, b"O\r", b"\r")
    garbage = [b"hello", b"t12", b"t1234GG", b"t8000", b"t12390000", b"\xff\xfe", b"r1238FF"]
    for line in garbage:
        _expect(raw_board, line + b"\r", b"\a")
    raw_board.write(b"y" * 5000)
    _expect(raw_board, b"still garbage\r", b"\a")
    _expect(raw_board, b"t1232ABCD\r", b"\r")
    got = _recv(rig.peer, 2, timeout=0.2)
    assert [(m.arbitration_id, bytes(m.data)) for m in got] == [(0x123, b"\xab\xcd")]
    assert rig.bridge.counters.malformed_lines == len(garbage) + 1


def test_a_board_that_does_not_read_overruns_and_f_reports_it() -> None:
    fds = _open_fds()
    rig = Rig(max_backlog_bytes=2048)
    port = serial.Serial(rig.bridge.board_path, 115200, timeout=1.0)
    try:
        _expect(port, b"O\r", b"\r")
        n = 10_000
        for i in range(n):
            rig.peer.send(
                can.Message(arbitration_id=0x10, data=i.to_bytes(4, "little"), is_extended_id=False)
            )
        c = rig.bridge.counters
        deadline = time.monotonic() + 10
        while c.frames_to_board + c.dropped_overflow < n and time.monotonic() < deadline:
            time.sleep(0.01)
        assert c.frames_to_board + c.dropped_overflow == n
        assert c.dropped_overflow > 0
        port.write(b"F\r")
        seen = bytearray()
        deadline = time.monotonic() + 5
        while b"F08\r" not in seen and time.monotonic() < deadline:
            seen += port.read(max(1, port.in_waiting))
        assert b"F08\r" in seen
        assert seen.startswith(b"t0104"), "the frames that fitted arrive whole"
        while port.read(max(1, port.in_waiting)):
            pass
        _expect(port, b"F\r", b"F00\r")
    finally:
        port.close()
        rig.close()
    assert _open_fds() - fds == set()


@pytest.mark.parametrize(
    "msg",
    [
        can.Message(arbitration_id=0x123, data=b"\x01\x02", is_extended_id=False),
        can.Message(arbitration_id=0x1FFFFFFF, data=bytes(8), is_extended_id=True),
        can.Message(arbitration_id=0x7FF, is_remote_frame=True, dlc=3, is_extended_id=False),
        can.Message(arbitration_id=0x0, is_remote_frame=True, dlc=0, is_extended_id=True),
    ],
)
def test_format_and_parse_are_inverse(msg: can.Message) -> None:
    line = format_frame(msg)
    assert line is not None and line.endswith(b"\r")
    back = parse_frame(line[:-1])
    assert back.equals(msg, timestamp_delta=None)


def test_frames_slcan_cannot_carry_are_not_formatted() -> None:
    assert format_frame(can.Message(is_error_frame=True)) is None
    assert format_frame(can.Message(arbitration_id=1, is_fd=True, data=bytes(12))) is None


def test_bridge_close_is_idempotent_and_stops_its_threads() -> None:
    bus = can.Bus(interface="virtual", channel=f"slcan-test-{uuid.uuid4().hex}")
    try:
        with SlcanPtyBridge(bus) as bridge:
            assert len(_bridge_threads()) == 2
            assert bridge.board_path.startswith("/dev/pts/")
        bridge.close()
        assert _bridge_threads() == []
        bus.send(can.Message(arbitration_id=1, is_extended_id=False))
    finally:
        bus.shutdown()
