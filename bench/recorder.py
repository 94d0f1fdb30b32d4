"""The record of a run: telemetry, events and every raw frame, in MCAP, flushed as it goes.

MCAP with JSON schemas opens in Foxglove. The file is written unchunked, so every message is on
disk as soon as the periodic flush runs (`flush_interval_s`): a killed run keeps what it had,
and `read_record` reads such a truncated file up to its last whole record. CAN traffic also goes
to a python-can ASC log next to it, for the CAN tools a lab already has.

Channels (topics): /telemetry (losbench.telemetry batches), /events (losbench.event),
/serial/gyro (raw bytes on the gyro line, both directions), /can (every CAN frame, both
directions, with the bench's decoding of it when it had one). Times are nanoseconds of the run's
clock (simulated time in lockstep, the bench's monotonic time in real time).
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.reader import StreamReader
from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

from protocols.telemetry import json_schema

SERIAL_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "losbench.serial",
    "type": "object",
    "properties": {
        "direction": {
            "enum": ["bench_to_board", "board_to_bench", "gyro_to_bench", "bench_to_gyro"]
        },
        "hex": {"type": "string", "description": "the bytes, as lowercase hex"},
        "length": {"type": "integer"},
    },
    "required": ["direction", "hex", "length"],
}
CAN_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "losbench.can_frame",
    "type": "object",
    "properties": {
        "direction": {"enum": ["bench_to_board", "board_to_bench"]},
        "id": {"type": "integer"},
        "extended": {"type": "boolean"},
        "remote": {"type": "boolean"},
        "hex": {"type": "string"},
        "decoded": {"type": ["string", "null"], "description": "the bench's reading of it"},
    },
    "required": ["direction", "id", "extended", "remote", "hex"],
}


def _ns(t_s: float) -> int:
    return max(0, round(t_s * 1e9))


class Recorder:
    """Writes one run's record; `close()` adds the MCAP summary (a killed run has none)."""

    def __init__(
        self,
        path: str | Path,
        bench_id: str,
        flush_interval_s: float = 0.1,
        can_log: bool = True,
        background: bool = False,
    ) -> None:
        """`background`: raw frames (gyro bytes, CAN) are formatted and written by a thread of
        the recorder's own, so a real-time loop pays only a queue append per frame."""
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file, use_chunking=False, compression=CompressionType.NONE)
        self._writer.start(profile="", library="losbench")
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self._last_flush = time.monotonic()
        self._flush_interval = flush_interval_s
        self.counts: dict[str, int] = {}
        for topic, schema_name, schema in (
            ("/telemetry", "losbench.telemetry", json_schema("telemetry")),
            ("/events", "losbench.event", json_schema("event")),
            ("/serial/gyro", "losbench.serial", SERIAL_SCHEMA),
            ("/can", "losbench.can_frame", CAN_SCHEMA),
        ):
            sid = self._writer.register_schema(
                schema_name, "jsonschema", json.dumps(schema).encode()
            )
            self._channels[topic] = self._writer.register_channel(
                topic, "json", sid, metadata={"bench_id": bench_id}
            )
            self._seq[topic] = 0
            self.counts[topic] = 0
        self._asc = None
        if can_log:
            import can

            self._asc = can.ASCWriter(str(self.path.with_suffix(".asc")))
        self._closed = False
        self._lock = threading.Lock()
        self._cv = threading.Condition()
        self._pending: list[tuple[Any, tuple, dict]] = []
        self._stopping = False
        self._thread: threading.Thread | None = None
        if background:
            self._thread = threading.Thread(target=self._write_loop, name="recorder", daemon=True)
            self._thread.start()

    def telemetry(self, payload: bytes, t_s: float) -> None:
        """One encoded `protocols.telemetry` batch (JSON bytes), stamped with its last sample."""
        self._write("/telemetry", payload, t_s)

    def event(self, payload: bytes, t_s: float) -> None:
        self._write("/events", payload, t_s)

    def _serial_now(self, direction: str, data: bytes, t_s: float) -> None:
        rec = {"direction": direction, "hex": data.hex(), "length": len(data)}
        self._write("/serial/gyro", json.dumps(rec).encode(), t_s)

    def _can_frame_now(
        self,
        direction: str,
        arbitration_id: int,
        data: bytes,
        t_s: float,
        *,
        remote: bool = False,
        extended: bool = False,
        decoded: str | None = None,
    ) -> None:
        rec = {
            "direction": direction,
            "id": arbitration_id,
            "extended": extended,
            "remote": remote,
            "hex": data.hex(),
            "decoded": decoded,
        }
        self._write("/can", json.dumps(rec).encode(), t_s)
        if self._asc is not None:
            import can

            with self._lock:
                if self._closed:
                    return
                self._asc.on_message_received(
                    can.Message(
                        timestamp=t_s,
                        arbitration_id=arbitration_id,
                        data=data,
                        is_remote_frame=remote,
                        is_extended_id=extended,
                        is_rx=direction == "board_to_bench",
                    )
                )

    def serial(self, direction: str, data: bytes, t_s: float) -> None:
        """Bytes on the gyro line; with `background`, written by the recorder's thread."""
        self._submit(self._serial_now, (direction, data, t_s), {})

    def can_frame(
        self,
        direction: str,
        arbitration_id: int,
        data: bytes,
        t_s: float,
        *,
        remote: bool = False,
        extended: bool = False,
        decoded: str | None = None,
    ) -> None:
        """One CAN frame, both to the MCAP and the ASC log."""
        kw = {"remote": remote, "extended": extended, "decoded": decoded}
        self._submit(self._can_frame_now, (direction, arbitration_id, data, t_s), kw)

    def _submit(self, fn: Any, args: tuple, kw: dict) -> None:
        if self._thread is None:
            fn(*args, **kw)
            return
        with self._cv:
            self._pending.append((fn, args, kw))
            self._cv.notify()

    def _write_loop(self) -> None:
        while True:
            with self._cv:
                if not self._pending and not self._stopping:
                    self._cv.wait(self._flush_interval)
                jobs, self._pending = self._pending, []
                stopping = self._stopping
            for fn, args, kw in jobs:
                fn(*args, **kw)
            with self._lock:
                if not self._closed and time.monotonic() - self._last_flush >= self._flush_interval:
                    self.flush()
            if stopping and not jobs:
                return

    def flush(self) -> None:
        self._file.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if self._thread is not None:
            with self._cv:
                self._stopping = True
                self._cv.notify()
            self._thread.join(10.0)
            self._thread = None
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            self._file.close()
            if self._asc is not None:
                self._asc.stop()

    def _write(self, topic: str, data: bytes, t_s: float) -> None:
        """Thread-safe (the CAN tap writes from its own thread); a write after close is dropped."""
        with self._lock:
            if self._closed:
                return
            self._write_locked(topic, data, t_s)

    def _write_locked(self, topic: str, data: bytes, t_s: float) -> None:
        ns = _ns(t_s)
        self._writer.add_message(
            self._channels[topic],
            log_time=ns,
            data=data,
            publish_time=ns,
            sequence=self._seq[topic],
        )
        self._seq[topic] += 1
        self.counts[topic] += 1
        if time.monotonic() - self._last_flush >= self._flush_interval:
            self.flush()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class RecordContents:
    """What `read_record` found: messages per topic (decoded JSON) and whether it was whole."""

    messages: dict[str, list[dict]] = field(default_factory=dict)
    complete: bool = False
    """True if the file ends with its footer (the run closed its record)."""
    error: str | None = None
    """Why reading stopped early, for a truncated (killed) record."""


def read_record(path: str | Path) -> RecordContents:
    """Every message of a record, reading past a missing summary; never raises on truncation."""
    out = RecordContents()
    channels: dict[int, str] = {}
    with Path(path).open("rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                    out.messages.setdefault(record.topic, [])
                elif isinstance(record, Message):
                    out.messages[channels[record.channel_id]].append(json.loads(record.data))
                elif isinstance(record, Schema):
                    continue
            out.complete = True
        except Exception as exc:  # a killed run ends mid-record
            out.error = f"{type(exc).__name__}: {exc}"
    return out
