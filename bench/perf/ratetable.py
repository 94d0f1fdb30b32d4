"""Benchmark: rate-table mode. How many frames a second the reader takes, against the bare stream
decoder on the same bytes, and the telemetry loss of live runs at 1 and 5 kHz.

1. Throughput (no I/O wait): the bytes of N frames are handed to the reader a serial read at a
   time (360 bytes, as a pty delivers them at 1 kHz), with the table rate looked up per frame
   from the demo profile, and with the telemetry publisher on a loopback Zenoh session with a
   subscriber. Headroom is against the unit's 5000 Hz top rate.
2. Loss: the emulated table and FOG stream in real time on a pty to the reader, which publishes
   every frame; a subscriber on another session counts the frame indices it gets (1 kHz, and
   2 kHz, near the 2560 frames/s that 921600 baud carries). Lost = frames
   sent − indices received; medians of the repeats.
"""

from __future__ import annotations

import statistics
import threading
import time

from bench.perf.timing import measure, print_table
from bench.ratetable import RateTableReader
from bench.table_emulator import EmulatedRateTable
from bench.table_profile import PROFILES_DIR, load_profile
from bench.telemetry_publisher import TelemetryPublisher
from bench.zenoh_link import free_tcp_port, open_session
from drivers.serial_link import PtyPair, open_serial
from protocols.keyspace import KeySpace
from protocols.kvh_frame import FormatAFrame, encode_frame
from protocols.kvh_stream import FormatAStreamDecoder
from protocols.telemetry import TelemetryBatch, decode

N = 5000
CHUNK = 360


class _Bytes:
    """A link whose reads hand out a fixed stream CHUNK bytes at a time."""

    def __init__(self, data: bytes) -> None:
        self.data, self.pos = data, 0

    @property
    def in_waiting(self) -> int:
        return min(CHUNK, len(self.data) - self.pos)

    def read(self, size: int = 1) -> bytes:
        out = self.data[self.pos : self.pos + size]
        self.pos += len(out)
        return out

    def write(self, data: bytes) -> int:
        return len(data)


def _sessions():
    port = free_tcp_port()
    a = open_session(listen_port=port)
    b = open_session(connect=[f"tcp/127.0.0.1:{port}"])
    return a, b


def throughput() -> None:
    demo = load_profile(PROFILES_DIR / "demo.toml").profile
    stream = b"".join(
        encode_frame(FormatAFrame((1e-3, -2e-3, 0.1 * (i % 50)), (0, 0, 1), sequence=i % 128))
        for i in range(N)
    )

    def decoder() -> int:
        dec = FormatAStreamDecoder()
        for off in range(0, len(stream), CHUNK):
            dec.feed(stream[off : off + CHUNK])
        return N

    def reader(profile=None, publish=None):
        def run() -> int:
            r = RateTableReader(_Bytes(stream), 1000, "z", profile, publish=publish)
            while r.poll(0.0):
                pass
            return r.frames

        return run

    pub_session, sub_session = _sessions()
    got = [0]
    sub = sub_session.declare_subscriber(
        KeySpace("perf").telemetry,
        lambda s: got.__setitem__(0, got[0] + len(decode(s.payload.to_bytes(), TelemetryBatch))),
    )
    pub = TelemetryPublisher(pub_session, "perf", clock="realtime")
    pub.wait_for_subscribers(5.0)
    base = measure("stream decoder alone (baseline)", decoder, repeats=5)
    rates = [
        measure("reader, no profile, no telemetry", reader(), repeats=5),
        measure("reader + samples with the table rate", reader(demo, lambda t, v: None), repeats=5),
        measure("reader + samples + Zenoh telemetry", reader(demo, pub.add), repeats=5),
    ]
    pub.close()
    sub.undeclare()
    pub_session.close()
    sub_session.close()
    print_table("Rate-table reader throughput", base, rates, "frames/s")
    print(f"  headroom at the 5000 Hz maximum data rate: {rates[-1].items_per_s / 5000:,.1f}×")


def live_loss(rate_hz: int, seconds: float, repeats: int = 3) -> None:
    demo = load_profile(PROFILES_DIR / "demo.toml").profile
    lost, rates = [], []
    for _ in range(repeats):
        pub_session, sub_session = _sessions()
        seen: set[int] = set()
        lock = threading.Lock()

        def on(sample, seen=seen, lock=lock) -> None:
            b = decode(sample.payload.to_bytes(), TelemetryBatch)
            with lock:
                seen.update(int(v) for v in b.channels["ratetable.frame_index"])

        sub = sub_session.declare_subscriber(KeySpace("perf").telemetry, on)
        pub = TelemetryPublisher(pub_session, "perf", clock="realtime")
        pub.wait_for_subscribers(5.0)
        pair = PtyPair()
        gyro = open_serial(pair.board_path, timeout=0.0, write_timeout=0.0)
        emu = EmulatedRateTable(gyro, demo, data_rate_hz=rate_hz)
        th = threading.Thread(target=emu.run, args=(seconds,), daemon=True)
        reader = RateTableReader(pair.bench, rate_hz, "z", demo, publish=pub.add)
        t0 = time.perf_counter()
        th.start()
        reader.run(seconds, idle_timeout_s=2.0)
        th.join(10)
        wall = time.perf_counter() - t0
        pub.flush()
        pub.drain(10.0)
        time.sleep(0.5)
        with lock:
            lost.append(emu.emulator.counters.frames_sent - len(seen))
        rates.append(reader.frames / wall)
        pub.close()
        sub.undeclare()
        gyro.close()
        pair.close()
        pub_session.close()
        sub_session.close()
    print(
        f"  {rate_hz:5d} Hz for {seconds:g} s, {repeats} runs: frames lost to the subscriber "
        f"median {statistics.median(lost):.0f} (max {max(lost)}), received "
        f"{statistics.median(rates):,.0f} frames/s of {rate_hz} sent"
    )


def main() -> None:
    throughput()
    print("Rate-table live telemetry (emulated table on a pty, in real time)")
    live_loss(1000, 10.0)
    live_loss(2000, 5.0)  # the top rate 921600 baud carries (2560 frames/s)


if __name__ == "__main__":
    main()
