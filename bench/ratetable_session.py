"""A rate-table run on Zenoh and on disk: the reader's telemetry, events, status and record.

While it runs, the bench is visible as any bench is (`bench status`, `bench monitor`): a
liveliness token, a status queryable (state, frame clock, the stream's counters), telemetry
batches and events on `losbench/<bench_id>/...`. Every byte from the gyro, every command to it,
every telemetry batch and every event also go to `record.mcap` as they happen, so an
interrupted run keeps what it had. Stream anomalies become `link.error` events, at most
`max_events_per_s` a second (the counters carry the rest).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from bench.ratetable import RateTableReader
from bench.recorder import Recorder
from bench.telemetry_publisher import TelemetryPublisher
from protocols.keyspace import KeySpace
from protocols.kvh_stream import StreamEvent
from protocols.telemetry import Event, Status, encode


class RateTableSession:
    """Wires a `RateTableReader` to a Zenoh session and a record; `close()` ends the run."""

    def __init__(
        self,
        session: zenoh.Session | None,
        bench_id: str,
        record_path: str | Path | None,
        max_events_per_s: float = 10.0,
    ) -> None:
        self.bench_id = bench_id
        self.keys = KeySpace(bench_id)
        self.session = session
        self.recorder = (
            Recorder(record_path, bench_id, can_log=False) if record_path is not None else None
        )
        self.publisher: TelemetryPublisher | None = None
        self._events = None
        self._declared: list[Any] = []
        self._event_seq = 0
        self._lock = threading.Lock()
        self._budget_t = time.monotonic()
        self._budget = max_events_per_s
        self._max_events = max_events_per_s
        self.anomalies_reported = 0
        self.anomalies_suppressed = 0
        self.reader: RateTableReader | None = None
        self.state = "idle"
        if session is not None:
            sink = self.recorder.telemetry if self.recorder is not None else None
            self.publisher = TelemetryPublisher(session, bench_id, clock="realtime", sink=sink)
            self._events = session.declare_publisher(
                self.keys.events,
                congestion_control=zenoh.CongestionControl.BLOCK,
                reliability=zenoh.Reliability.RELIABLE,
            )
            self._declared.append(session.declare_queryable(self.keys.status, self._on_status))
            self._declared.append(session.liveliness().declare_token(self.keys.alive))

    def attach(self, reader: RateTableReader) -> RateTableReader:
        """Route the reader's samples, bytes and anomalies here."""
        self.reader = reader
        if self.publisher is not None:
            reader.publish = self.publisher.add
        if self.recorder is not None:
            rec = self.recorder
            reader.on_bytes = lambda direction, data, t: rec.serial(direction, data, t)
            reader.link = _TapLink(reader.link, rec, reader)
            reader.port.link = reader.link
        reader.on_anomaly = self._on_anomaly
        self.state = "running"
        return reader

    # events ------------------------------------------------------------------------------

    def event(self, kind: str, t: float, message: str, severity: str = "info", **data: Any):
        with self._lock:
            ev = Event(self.bench_id, self._event_seq, t, kind, severity, message, data)
            self._event_seq += 1
        payload = encode(ev)
        if self.recorder is not None:
            self.recorder.event(payload, t)
        if self._events is not None:
            self._events.put(payload)
        return ev

    def _on_anomaly(self, e: StreamEvent, t: float) -> None:
        now = time.monotonic()
        self._budget = min(
            self._max_events, self._budget + (now - self._budget_t) * self._max_events
        )
        self._budget_t = now
        if self._budget < 1.0:
            self.anomalies_suppressed += 1
            return
        self._budget -= 1.0
        self.anomalies_reported += 1
        self.event(
            "link.error",
            t,
            f"gyro stream: {e.message}",
            "warning",
            anomaly=e.kind,
            offset=e.offset,
            length=e.length,
        )

    # status ------------------------------------------------------------------------------

    def status(self) -> Status:
        r = self.reader
        return Status(
            self.bench_id,
            self.state,
            "realtime",
            "ratetable",
            r.t_s if r is not None else 0.0,
            time.time(),
            links={f"gyro.{k}": v for k, v in (r.counters() if r else {}).items()},
        )

    def _on_status(self, query: zenoh.Query) -> None:
        query.reply(self.keys.status, encode(self.status()))

    # end ---------------------------------------------------------------------------------

    def close(self) -> None:
        self.state = "idle"
        if self.publisher is not None:
            self.publisher.flush()
            self.publisher.close()
        for d in self._declared:
            d.undeclare()
        self._declared.clear()
        if self._events is not None:
            self._events.undeclare()
            self._events = None
        if self.recorder is not None:
            self.recorder.close()


class _TapLink:
    """The gyro line with its writes (commands to the unit) recorded."""

    def __init__(self, link: Any, rec: Recorder, reader: RateTableReader) -> None:
        self._link, self._rec, self._reader = link, rec, reader

    def write(self, data: bytes) -> int | None:
        self._rec.serial("bench_to_gyro", bytes(data), self._reader.t_s)
        return self._link.write(data)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._link, name)
