"""Telemetry out of the bench loop without ever slowing it: columnar batches, a sender thread.

The loop calls `add(t, values)` every tick; every `batch_size` samples the columns are queued. A
daemon thread builds each `TelemetryBatch` (checked), encodes it, hands it to the run's record
and puts it on Zenoh (reliable, blocking only itself): a batch of 50 ticks of 24 channels costs
a few ms to check and encode, which inside a 1 kHz real-time loop was a burst of overruns.

If the queue is full, because the network or a subscriber is slow, the oldest batch is dropped
from Zenoh and counted (never from the run's record): the loop's timing wins over completeness,
and the loss is visible (batch `seq` numbers have a gap and `dropped_batches` says how many).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from protocols.keyspace import KeySpace
from protocols.telemetry import TelemetryBatch, encode


@dataclass
class PublisherCounters:
    samples: int = 0
    batches_queued: int = 0
    batches_published: int = 0
    batches_dropped: int = 0
    bytes_published: int = 0
    put_errors: int = 0


class TelemetryPublisher:
    """Batches samples of named channels (see `protocols.telemetry_channels`) and publishes them
    on `losbench/<bench_id>/telemetry`."""

    def __init__(
        self,
        session: zenoh.Session,
        bench_id: str,
        clock: str = "lockstep",
        batch_size: int = 50,
        max_queued_batches: int = 400,
        sink: Callable[[bytes, float], None] | None = None,
    ) -> None:
        """`sink(payload, t_last)` also gets every encoded batch, in the loop's thread (the
        run's recorder), whether or not Zenoh takes it."""
        self.keys = KeySpace(bench_id)
        self.bench_id, self.clock, self.batch_size = bench_id, clock, batch_size
        self.counters = PublisherCounters()
        self._publisher = session.declare_publisher(
            self.keys.telemetry,
            congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE,
        )
        self._queue: deque[bytes] = deque()
        self._max = max_queued_batches
        self._cv = threading.Condition()
        self._closing = False
        self._t: list[float] = []
        self._cols: dict[str, list[float]] = {}
        self._seq = 0
        self.sink = sink
        self._sending = False
        self._thread = threading.Thread(target=self._send_loop, name="telemetry", daemon=True)
        self._thread.start()

    def wait_for_subscribers(self, timeout_s: float = 5.0) -> bool:
        """Block until at least one subscriber matches the telemetry key (True), or timeout."""
        deadline = time.monotonic() + timeout_s
        while not self._publisher.matching_status.matching:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.005)
        return True

    def add(self, t_s: float, values: dict[str, float]) -> None:
        """One sample at time t_s [s] (strictly increasing); missing channels become NaN."""
        n = len(self._t)
        for name in values.keys() - self._cols.keys():
            self._cols[name] = [math.nan] * n
        for name, col in self._cols.items():
            col.append(values.get(name, math.nan))
        self._t.append(t_s)
        self.counters.samples += 1
        if len(self._t) >= self.batch_size:
            self.flush()

    def flush(self) -> None:
        """Queue the partial batch now (end of a run). Cheap: the batch is checked, encoded,
        recorded and published by the sender thread, off the loop."""
        if not self._t:
            return
        raw = (self._seq, self.clock, self._t, self._cols, time.time(), self.sink)
        self._seq += 1
        self._t, self._cols = [], {}
        with self._cv:
            if len(self._queue) >= self._max:
                old = self._queue.popleft()
                self.counters.batches_dropped += 1
                self._record(old)  # dropped from Zenoh, never from the record
            self._queue.append(raw)
            self.counters.batches_queued += 1
            self._cv.notify()

    def _encode(self, raw: tuple) -> bytes:
        seq, clock, t, cols, wall, _ = raw
        return encode(
            TelemetryBatch(
                bench_id=self.bench_id,
                seq=seq,
                clock=clock,
                t=tuple(t),
                channels=cols,
                wall_time=wall,
            )
        )

    def _record(self, raw: tuple, data: bytes | None = None) -> bytes:
        data = data if data is not None else self._encode(raw)
        sink = raw[5]
        if sink is not None:
            sink(data, raw[2][-1])
        return data

    def drain(self, timeout_s: float = 5.0) -> bool:
        """Flush and wait until the sender has put every queued batch (True), or timeout."""
        self.flush()
        deadline = time.monotonic() + timeout_s
        while True:
            with self._cv:
                if not self._queue and not self._sending:
                    return True
            if time.monotonic() > deadline:
                return False
            time.sleep(0.002)

    def close(self, timeout_s: float = 5.0) -> None:
        """Flush, let the sender drain the queue (up to timeout_s), stop it."""
        self.flush()
        with self._cv:
            self._closing = True
            self._cv.notify()
        self._thread.join(timeout=timeout_s)
        self._publisher.undeclare()

    def _send_loop(self) -> None:
        while True:
            with self._cv:
                while not self._queue and not self._closing:
                    self._cv.wait()
                if not self._queue:
                    return
                raw = self._queue.popleft()
                self._sending = True
            try:
                data = self._record(raw)
                self._publisher.put(data)
                self.counters.batches_published += 1
                self.counters.bytes_published += len(data)
            except Exception:  # a put can fail when the session closes under it
                self.counters.put_errors += 1
            finally:
                with self._cv:
                    self._sending = False
