"""The emulated board's I/O edge: `BoardFirmware` on a real serial port and a real CAN bus.

The runner reads whatever arrived on the gyro line and the bus, hands it to the firmware with the
time, and writes what the firmware answers. It measures the board's own cycle: from the moment a
gyro frame's bytes were read to the moment its torque commands were on the bus. It runs in its own
process (`bench board`) or in a thread of the bench; either way the bench reaches it only
through the wire.
"""

from __future__ import annotations

import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from controllers.board import BoardFirmware, Outbox
from drivers.can_link import send_raw
from drivers.serial_link import SerialLike, read_available
from protocols.board_messages import decode_any_frame, encode_any
from protocols.cansimple import CanDecodeCounters

POLL_S = 0.0002
"""Longest the loop waits on the serial line before it drains the bus and polls timeouts."""


@dataclass
class RunnerStats:
    """What the runner counted and measured (cycle times in s)."""

    loops: int = 0
    serial_bytes_in: int = 0
    serial_bytes_out: int = 0
    can_in: int = 0
    can_out: int = 0
    can_send_errors: int = 0
    cycles_s: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, float]:
        c = sorted(self.cycles_s)
        if not c:
            return {"ticks": 0}
        return {
            "ticks": len(c),
            "cycle_p50_us": 1e6 * statistics.median(c),
            "cycle_p99_us": 1e6 * c[min(len(c) - 1, int(0.99 * len(c)))],
            "cycle_max_us": 1e6 * c[-1],
        }


class BoardRunner:
    """Runs one firmware on one serial port and one python-can bus (`drivers.can_link.open_bus`)
    until stopped."""

    def __init__(
        self,
        firmware: BoardFirmware,
        serial: SerialLike,
        bus: Any,
        clock: Callable[[], float] = time.monotonic,
        keep_cycles: int = 200_000,
        timer: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.firmware = firmware
        self.serial = serial
        self.bus = bus
        self.clock = clock
        self.timer = timer
        """Wall-time source of the cycle measurement (the clock may be simulated time)."""
        self.stats = RunnerStats()
        self.counters = CanDecodeCounters()
        self._keep = keep_cycles
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def start_thread(self) -> None:
        """Run in a daemon thread (the bench's in-process DUT)."""
        self._thread = threading.Thread(target=self.run, name="emulated-board", daemon=True)
        self._thread.start()

    def run(self, duration_s: float | None = None) -> RunnerStats:
        """Loop until `stop()` (or for `duration_s`); returns the statistics."""
        t_end = None if duration_s is None else self.clock() + duration_s
        self.begin()
        while not self._stop.is_set():
            now = self.clock()
            if t_end is not None and now >= t_end:
                break
            self.pump(POLL_S)
        return self.stats

    def begin(self) -> None:
        """Power-up: the firmware's start-up messages (gyro configuration) go out."""
        self._send(self.firmware.start(self.clock()))

    def pump(self, wait_s: float = 0.0) -> None:
        """One pass of the loop: gyro bytes (waiting up to `wait_s` for them), CAN, timers.

        `run` calls it forever; a lockstep bench may call it itself, on its own thread, right
        after it has written the tick's frames — the bytes still cross the real pty and bus,
        without a thread handoff per tick."""
        fw = self.firmware
        self.stats.loops += 1
        data = read_available(self.serial, timeout=wait_s)
        if data:
            w_in = self.timer()
            t_in = self.clock()
            self.stats.serial_bytes_in += len(data)
            self._drain_can(t_in)
            ticks = fw.counters["frames"]
            out = fw.on_serial(data, t_in)
            self._send(out)
            if fw.counters["frames"] > ticks:
                cycle = self.timer() - w_in
                fw.timing.record(cycle)
                if len(self.stats.cycles_s) < self._keep:
                    self.stats.cycles_s.append(cycle)
        self._drain_can(self.clock())
        self._send(fw.poll(self.clock()))

    def _drain_can(self, t: float) -> None:
        while True:
            msg = self.bus.recv(timeout=0.0)
            if msg is None:
                return
            self.stats.can_in += 1
            self._send(self.firmware.on_can(decode_any_frame(msg, self.counters), t))

    def _send(self, out: Outbox) -> None:
        for data in out.serial:
            self.serial.write(data)
            self.stats.serial_bytes_out += len(data)
        minimal = self.firmware.config.minimal_dlc
        for msg in out.can:
            arb, data = encode_any(msg, minimal_dlc=minimal)  # type: ignore[arg-type]
            if send_raw(self.bus, arb, data):
                self.stats.can_out += 1
            else:
                self.stats.can_send_errors += 1
