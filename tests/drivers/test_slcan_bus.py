"""The buffered SLCAN reader (drivers.slcan_bus) on a real pty, against python-can's parsing."""

from __future__ import annotations

import time

import pytest

from drivers.can_link import open_bus
from drivers.serial_link import PtyPair
from drivers.slcan_bus import BufferedSlcanBus


@pytest.fixture
def link():
    with PtyPair(timeout=0) as pty:
        bus = open_bus(f"slcan:{pty.board_path}@1000000", sleep_after_open=0)
        time.sleep(0.02)
        pty.bench.read(4096)  # the bus's own bit-rate and open commands
        try:
            yield pty.bench, bus
        finally:
            bus.shutdown()


def test_open_bus_gives_the_buffered_reader(link) -> None:
    _, bus = link
    assert isinstance(bus, BufferedSlcanBus)


def test_many_frames_in_one_read_come_out_one_by_one_in_order(link) -> None:
    bench, bus = link
    bench.write(b"".join(f"t1238{i:02X}00000000000000\r".encode() for i in range(50)))
    time.sleep(0.02)
    got = [bus.recv(timeout=0.0) for _ in range(50)]
    assert [m.data[0] for m in got if m is not None] == list(range(50))
    assert bus.recv(timeout=0.0) is None


def test_a_line_split_across_writes_is_kept_until_it_ends(link) -> None:
    bench, bus = link
    bench.write(b"t0094AABB")
    time.sleep(0.01)
    assert bus.recv(timeout=0.0) is None
    bench.write(b"CCDD\rt00A10F\r")
    first, second = bus.recv(timeout=0.5), bus.recv(timeout=0.5)
    assert (first.arbitration_id, bytes(first.data)) == (0x009, b"\xaa\xbb\xcc\xdd")
    assert (second.arbitration_id, bytes(second.data)) == (0x00A, b"\x0f")


def test_recv_waits_for_a_frame_within_its_timeout(link) -> None:
    bench, bus = link
    assert bus.recv(timeout=0.05) is None
    bench.write(b"t12320102\r")
    msg = bus.recv(timeout=1.0)
    assert msg is not None and bytes(msg.data) == b"\x01\x02"


def test_recv_with_zero_timeout_does_not_block(link) -> None:
    """python-can 4.6.1's reader blocks for its 1 ms serial timeout on every empty poll, so 200
    polls take at least 200 ms; a polling board loses its frame budget to that."""
    _, bus = link
    t0 = time.monotonic()
    for _ in range(200):
        assert bus.recv(timeout=0.0) is None
    assert time.monotonic() - t0 < 0.1


def test_transmit_acknowledgements_do_not_hide_frames_behind_them(link) -> None:
    """The adapter acks each frame the board sends; python-can's reader returns None for such a
    line, so a board draining its bus until None stopped at every ack and fell tens of ms behind."""
    bench, bus = link
    bench.write(b"\r\rz\rt0091AA\rZ\r\rt00A1BB\r")
    time.sleep(0.02)
    got = [bus.recv(timeout=0.0), bus.recv(timeout=0.0)]
    assert [bytes(m.data) for m in got if m is not None] == [b"\xaa", b"\xbb"]
    assert bus.recv(timeout=0.0) is None
    assert bus.acks == 5
