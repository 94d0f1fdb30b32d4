"""A client of bench services over Zenoh: status, control, results, telemetry and events.

What `bench status`, `bench monitor` and the acceptance runner use; a plan can run against a
bench on another host by connecting to its Zenoh endpoint.
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable
from typing import Any

import zenoh

from protocols.keyspace import ANY_BENCH_ALIVE, ANY_BENCH_STATUS, KeySpace
from protocols.telemetry import (
    ControlReply,
    ControlRequest,
    Event,
    SchemaError,
    Status,
    TelemetryBatch,
    decode,
    encode,
)

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
"""Where `bench serve` listens by default, and where clients look for it."""

_ids = itertools.count()


class BenchUnreachableError(RuntimeError):
    """No bench answered (none running, wrong endpoint or bench id)."""


class BenchClient:
    """One bench, by id, on a session the caller opened (`bench.zenoh_link.open_session`)."""

    def __init__(self, session: zenoh.Session, bench_id: str, timeout_s: float = 10.0) -> None:
        self.session, self.keys, self.timeout_s = session, KeySpace(bench_id), timeout_s
        self.bench_id = bench_id
        self.client_id = f"client-{os.getpid()}"

    def _get(self, key: str, payload: bytes | None = None) -> bytes:
        for reply in self.session.get(key, payload=payload, timeout=self.timeout_s):
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
        raise BenchUnreachableError(f"no bench {self.bench_id!r} answered on {key}")

    def status(self) -> Status:
        return decode(self._get(self.keys.status), Status)

    def control(self, verb: str, **params: Any) -> ControlReply:
        req = ControlRequest(verb, f"{self.client_id}-{next(_ids)}", params)
        return decode(self._get(self.keys.control(verb), encode(req)), ControlReply)

    def run(self, **scenario: Any) -> ControlReply:
        scenario.setdefault("client", self.client_id)
        return self.control("run", **scenario)

    def result(self, run_id: str) -> dict[str, Any] | None:
        rep = self.control("result", run_id=run_id)
        return rep.data if rep.ok else None

    def wait_result(
        self,
        run_id: str,
        timeout_s: float = 3600.0,
        on_wait: Callable[[Status], None] | None = None,
        poll_s: float = 0.25,
    ) -> dict[str, Any]:
        """Poll until the run has a result; `on_wait(status)` between polls (progress bars)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            res = self.result(run_id)
            if res is not None:
                return res
            if on_wait is not None:
                on_wait(self.status())
            time.sleep(poll_s)
        raise TimeoutError(f"run {run_id} gave no result within {timeout_s:g} s")

    def subscribe(
        self,
        on_batch: Callable[[TelemetryBatch], None] | None = None,
        on_event: Callable[[Event], None] | None = None,
        on_bad: Callable[[str], None] | None = None,
    ) -> list[Any]:
        """Subscribers for telemetry and events; payloads that do not decode go to `on_bad`."""

        def wrap(kind: type, fn: Callable[[Any], None]) -> Callable[[zenoh.Sample], None]:
            def on(sample: zenoh.Sample) -> None:
                try:
                    fn(decode(sample.payload.to_bytes(), kind))
                except (SchemaError, ValueError) as exc:
                    if on_bad is not None:
                        on_bad(str(exc))

            return on

        subs = []
        if on_batch is not None:
            subs.append(
                self.session.declare_subscriber(self.keys.telemetry, wrap(TelemetryBatch, on_batch))
            )
        if on_event is not None:
            subs.append(self.session.declare_subscriber(self.keys.events, wrap(Event, on_event)))
        return subs


def all_statuses(session: zenoh.Session, timeout_s: float = 3.0) -> list[Status]:
    """The status of every bench that answers on this session's network."""
    out = []
    for reply in session.get(ANY_BENCH_STATUS, timeout=timeout_s):
        if reply.ok is not None:
            try:
                out.append(decode(reply.ok.payload.to_bytes(), Status))
            except (SchemaError, ValueError):
                continue
    return sorted(out, key=lambda s: s.bench_id)


def alive_benches(session: zenoh.Session, timeout_s: float = 3.0) -> list[str]:
    """Ids of the benches whose liveliness token is up."""
    ids = []
    for reply in session.liveliness().get(ANY_BENCH_ALIVE, timeout=timeout_s):
        if reply.ok is not None:
            ids.append(str(reply.ok.key_expr).split("/")[1])
    return sorted(ids)
