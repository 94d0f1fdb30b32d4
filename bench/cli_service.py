"""`bench serve`, `bench status` and `bench monitor`: the service and its terminal clients."""

from __future__ import annotations

import argparse
import json
import math
import signal
import threading
import time
from pathlib import Path
from typing import Any

from bench.errors import CliError

DEFAULT_PORT = 7447


def _session_args(p: argparse.ArgumentParser, serving: bool) -> None:
    if serving:
        p.add_argument(
            "--port",
            type=int,
            default=DEFAULT_PORT,
            help=f"listen on tcp/127.0.0.1:PORT, loopback only (default {DEFAULT_PORT})",
        )
    else:
        p.add_argument(
            "--connect",
            default=f"tcp/127.0.0.1:{DEFAULT_PORT}",
            metavar="ENDPOINT",
            help="the bench's Zenoh endpoint (default: the local bench)",
        )
    p.add_argument(
        "--zenoh-config",
        metavar="FILE",
        default=None,
        help="a Zenoh config file instead (lab networks: see deploy/ for TLS and access control)",
    )


def _open(args: argparse.Namespace, serving: bool) -> Any:
    from bench.zenoh_link import open_session

    if args.zenoh_config is not None:
        return open_session(config_file=args.zenoh_config)
    if serving:
        if not 1 <= args.port <= 65535:
            raise CliError(f"--port must be 1–65535, got {args.port}")
        return open_session(listen_port=args.port)
    return open_session(connect=[args.connect])


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        help="run the bench service (Zenoh: status, control, telemetry, events)",
        description="Serve a bench: scenarios requested over Zenoh run against the emulated "
        "board, in lockstep or real time, and every run is recorded under --record-dir.",
    )
    p.add_argument("--bench-id", default="bench", help="this bench's id in the key space")
    p.add_argument("--record-dir", default="runs", help="where each run's record goes")
    p.add_argument("--controller", default="stabilizer", help="the emulated board's control law")
    p.add_argument("--nav-hz", type=float, default=100.0, help="nav unit rate (0: none)")
    p.add_argument(
        "--fog-config",
        metavar="FILE",
        default=None,
        help="the gyro the plant carries (JSON, e.g. a rate-table run's fog_config.json)",
    )
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    _session_args(p, serving=True)
    p.set_defaults(func=run_serve)

    p = sub.add_parser("status", help="the status of a bench (or of every bench reachable)")
    p.add_argument("--bench-id", default=None, help="one bench (default: every bench)")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    _session_args(p, serving=False)
    p.set_defaults(func=run_status)

    p = sub.add_parser(
        "monitor",
        help="a live view of a bench's telemetry and events",
        description="One line per --interval: LOS error, gyro rates, torques, drive states, "
        "sample rate and lost batches; events as they come.",
    )
    p.add_argument("--bench-id", default="bench")
    p.add_argument("--interval", type=float, default=0.5, help="seconds per line (default 0.5)")
    p.add_argument("--count", type=int, default=None, help="stop after this many lines")
    _session_args(p, serving=False)
    p.set_defaults(func=run_monitor)


def run_serve(args: argparse.Namespace) -> int:
    from bench.dut import CONTROLLERS
    from bench.service import BenchService, ServiceConfig
    from protocols.keyspace import validate_bench_id

    try:
        validate_bench_id(args.bench_id)
    except ValueError as exc:
        raise CliError(f"--bench-id: {exc}") from None
    if args.controller not in CONTROLLERS:
        raise CliError(
            f"--controller: unknown {args.controller!r}; known: {', '.join(CONTROLLERS)}"
        )
    if not (args.nav_hz == 0 or 1 <= args.nav_hz <= 1000):
        raise CliError(f"--nav-hz must be 0 (none) or 1–1000, got {args.nav_hz}")
    fog = None
    if args.fog_config is not None:
        from bench.fog_config import FogConfigError, load_fog_config

        try:
            fog = load_fog_config(args.fog_config)
        except FogConfigError as exc:
            raise CliError(f"--fog-config: {exc}") from None
    session = _open(args, serving=True)
    config = ServiceConfig(
        bench_id=args.bench_id,
        record_dir=Path(args.record_dir),
        controller=args.controller,
        nav_hz=args.nav_hz,
        fog=fog,
    )
    service = BenchService(session, config).start()
    where = args.zenoh_config or f"tcp/127.0.0.1:{args.port}"
    print(f"bench {args.bench_id!r} serving on {where}; records in {args.record_dir}/", flush=True)
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        stop.wait(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        service.close()
        session.close()
    print(f"bench {args.bench_id!r} stopped", flush=True)
    return 0


def run_status(args: argparse.Namespace) -> int:
    from bench.client import BenchClient, BenchUnreachableError, all_statuses
    from bench.table import format_table

    session = _open(args, serving=False)
    try:
        if args.bench_id:
            try:
                statuses = [BenchClient(session, args.bench_id, timeout_s=5.0).status()]
            except BenchUnreachableError as exc:
                raise CliError(f"{exc} (is `bench serve` running at {args.connect}?)") from None
        else:
            statuses = all_statuses(session)
    finally:
        session.close()
    if not statuses:
        raise CliError(f"no bench answered at {args.connect} (is `bench serve` running?)")
    if args.json:
        print(json.dumps([s.to_json() for s in statuses], indent=2))
        return 0
    rows = [
        (
            s.bench_id,
            s.state,
            s.clock,
            s.scenario or "-",
            f"{s.sim_time:.3f}",
            " ".join(f"{k}={v}" for k, v in s.links.items()) or "-",
        )
        for s in statuses
    ]
    print(format_table(("bench", "state", "clock", "scenario", "sim s", "links"), rows))
    return 0


class _Monitor:
    """What the monitor has seen since its last line (fed from Zenoh's threads)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.samples = 0
        self.batches = 0
        self.lost = 0
        self.bad = 0
        self.next_seq: int | None = None
        self.last: dict[str, float] = {}
        self.t = math.nan
        self.lo = {"los.err_pitch": math.inf, "los.err_yaw": math.inf}
        self.hi = {"los.err_pitch": -math.inf, "los.err_yaw": -math.inf}
        self.events: list[str] = []

    def on_batch(self, b: Any) -> None:
        with self.lock:
            if self.next_seq is not None and b.seq > self.next_seq:
                self.lost += b.seq - self.next_seq
            self.next_seq = b.seq + 1
            self.batches += 1
            self.samples += len(b.t)
            self.t = b.t[-1]
            for name, col in b.channels.items():
                self.last[name] = col[-1]
                if name in self.lo:
                    finite = [v for v in col if not math.isnan(v)]
                    if finite:
                        self.lo[name] = min(self.lo[name], *finite)
                        self.hi[name] = max(self.hi[name], *finite)

    def on_event(self, e: Any) -> None:
        with self.lock:
            self.events.append(f"  event t={e.t:.3f} {e.severity} {e.kind}: {e.message}")

    def on_bad(self, why: str) -> None:
        with self.lock:
            self.bad += 1

    def line(self, dt: float) -> tuple[list[str], str]:
        with self.lock:
            g = self.last.get
            pp = {
                k: (self.hi[k] - self.lo[k]) * 1e6 if self.hi[k] >= self.lo[k] else math.nan
                for k in self.lo
            }
            rate = self.samples / dt if dt > 0 else 0.0
            if "ratetable.rate_x" in self.last:
                text = _ratetable_line(self.t, g, rate, self.lost, self.bad)
                events, self.events = self.events, []
                self.samples = 0
                return events, text
            torques = " ".join(
                f"{g(f'torque_applied.{j}', math.nan):6.1f}" for j in ("oa", "oe", "ie", "ia")
            )
            states = "".join(str(int(g(f"drive.{j}.state", 0))) for j in ("oa", "oe", "ie", "ia"))
            text = (
                f"t {self.t:8.3f} s  LOS {g('los.err_pitch', math.nan) * 1e6:8.1f} "
                f"{g('los.err_yaw', math.nan) * 1e6:8.1f} µrad  p-p {pp['los.err_pitch']:7.1f} "
                f"{pp['los.err_yaw']:7.1f}  torque {torques} N·m  drives {states}  "
                f"{rate:6.0f} samples/s  lost {self.lost}  bad {self.bad}"
            )
            events, self.events = self.events, []
            self.samples = 0
            for k in self.lo:
                self.lo[k], self.hi[k] = math.inf, -math.inf
        return events, text


def _ratetable_line(t: float, g: Any, rate: float, lost: int, bad: int) -> str:
    """The monitor's line for a bench in rate-table mode: the gyro against the table."""
    d, dh = 180.0 / math.pi, 180.0 / math.pi * 3600.0
    rates = " ".join(f"{g(f'ratetable.rate_{a}', math.nan) * d:9.4f}" for a in "xyz")
    sigma = " ".join(f"{g(f'ratetable.std_{a}', math.nan) * dh:6.1f}" for a in "xyz")
    counts = " ".join(
        f"{k} {int(g(f'ratetable.{k}', 0))}"
        for k in ("crc_errors", "seq_gaps", "frames_missing", "bytes_skipped")
    )
    return (
        f"t {t:8.2f} s  rate {rates} °/s  table {g('table.rate', math.nan) * d:9.4f} °/s  "
        f"error {g('ratetable.error', math.nan) * dh:8.1f} °/h  σ {sigma} °/h  "
        f"{g('ratetable.frame_rate', math.nan):5.0f} frames/s  {counts}  "
        f"{rate:5.0f} samples/s  lost {lost}  bad {bad}"
    )


def run_monitor(args: argparse.Namespace) -> int:
    from bench.client import BenchClient

    if not args.interval > 0:
        raise CliError(f"--interval must be positive, got {args.interval}")
    session = _open(args, serving=False)
    mon = _Monitor()
    client = BenchClient(session, args.bench_id)
    subs = client.subscribe(mon.on_batch, mon.on_event, mon.on_bad)
    print(f"monitoring bench {args.bench_id!r} at {args.connect} (Ctrl-C to stop)", flush=True)
    n, last = 0, time.monotonic()
    try:
        while args.count is None or n < args.count:
            time.sleep(args.interval)
            now = time.monotonic()
            events, text = mon.line(now - last)
            last = now
            for e in events:
                print(e)
            print(text, flush=True)
            n += 1
    except KeyboardInterrupt:
        pass
    finally:
        for s in subs:
            s.undeclare()
        session.close()
    return 0
