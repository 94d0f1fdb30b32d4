"""`bench ratetable`: a gyro on a rate table, live on Zenoh and recorded, characterized at the end.

With `--serial PORT` it reads a real KVH unit (`--configure` sets it up with its ASCII commands
first); with `--emulate` it starts the emulated table and FOG model as a process of their own on
a pty (`bench gyro emulate`), so the whole mode runs with no hardware. `--analyze DIR` redoes the
characterization of an earlier run from its record.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from bench.cli_gyro import DEFAULT_PROFILE
from bench.cli_service import _open, _session_args
from bench.errors import CliError

RAD_TO_DEG = 180.0 / math.pi


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "ratetable",
        help="rate-table mode: live gyro telemetry, record, characterization",
        description=(
            "Read a KVH-format gyro on a rate table (--serial), or the emulated table and FOG "
            "(--emulate): publish every frame as telemetry on Zenoh (rates, table rate, error, "
            "per-axis statistics, frame rate, CRC failures, sequence gaps), record everything "
            "to OUT/record.mcap, and at the end characterize the gyro (bias, scale factor, "
            "noise, dynamics) into OUT/results.json, OUT/report.html and OUT/fog_config.json."
        ),
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--serial", metavar="PORT", help="the gyro's serial port (or pyserial URL)")
    src.add_argument("--emulate", action="store_true", help="the emulated table and FOG")
    src.add_argument("--analyze", metavar="DIR", help="characterize an earlier run's record")
    p.add_argument(
        "--profile",
        metavar="FILE",
        default=None,
        help=f"the table's profile (TOML); --emulate defaults to {DEFAULT_PROFILE}. Without "
        "one, plateaus are found in the data",
    )
    p.add_argument(
        "--profile-offset",
        type=float,
        default=0.0,
        metavar="S",
        help="the profile starts S s after the first frame (real tables)",
    )
    p.add_argument("--axis", choices=list("xyz"), default=None, help="gyro axis on the table")
    p.add_argument("--data-rate", type=int, default=1000, metavar="HZ", help="frames/s (1000)")
    p.add_argument(
        "--configure",
        action="store_true",
        help="set the unit up first: =CONFIG,1 =DR =ROTFMT,RATE =TEMPUNITS,C =CONFIG,0",
    )
    p.add_argument(
        "--level-step",
        type=float,
        default=1.0,
        metavar="DEG_S",
        help="without a profile: plateau rates are whole multiples of this (1 °/s)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="stop after S s of frames (default: the profile's length, or Ctrl-C)",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="where the record and results go (default runs/ratetable-<time>)",
    )
    p.add_argument("--bench-id", default="ratetable", help="bench id on Zenoh (ratetable)")
    p.add_argument("--no-zenoh", action="store_true", help="no telemetry; record only")
    p.add_argument(
        "--wait-subscriber",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S s for a telemetry subscriber before starting",
    )
    p.add_argument(
        "--fog-config",
        metavar="FILE",
        default=None,
        help="--emulate: the FOG model (JSON, as OUT/fog_config.json)",
    )
    p.add_argument(
        "--faults",
        default="",
        metavar="SPEC",
        help="--emulate: line faults corrupt=N,drop=N,garbage=N[:B],cut=N[:B]",
    )
    p.add_argument("--seed", type=int, default=0, help="--emulate: noise seed")
    p.add_argument("--no-analysis", action="store_true", help="record only, no characterization")
    _session_args(p, serving=True)
    p.set_defaults(func=run_ratetable)


def _offset(text: str) -> float | str:
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"want seconds or 'auto', got {text!r}") from None


def _fixed_offset(args: argparse.Namespace) -> float:
    return 0.0 if args.profile_offset == "auto" else float(args.profile_offset)


def _load_profile(path: str | None):
    if path is None:
        return None
    from bench.table_profile import ProfileError, load_profile

    try:
        return load_profile(path)
    except ProfileError as exc:
        raise CliError(str(exc)) from None


def _spawn_emulator(args: argparse.Namespace, board_path: str, profile_path: str):
    cmd = [
        sys.executable, "-m", "bench.cli", "gyro", "emulate",
        "--serial", board_path, "--profile", profile_path,
        "--data-rate", str(args.data_rate), "--seed", str(args.seed),
    ]  # fmt: skip
    if args.axis:
        cmd += ["--axis", args.axis]
    if args.fog_config:
        cmd += ["--fog-config", args.fog_config]
    if args.faults:
        cmd += ["--faults", args.faults]
    if args.duration is not None:
        cmd += ["--duration", str(args.duration)]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _line(reader: Any) -> str:
    s = reader._stats
    c = reader.port.counters
    mean = " ".join(f"{s.get(f'ratetable.mean_{a}', math.nan) * RAD_TO_DEG:9.4f}" for a in "xyz")
    std = " ".join(
        f"{s.get(f'ratetable.std_{a}', math.nan) * RAD_TO_DEG * 3600:7.1f}" for a in "xyz"
    )
    table = ""
    if reader.profile is not None:
        tp = reader.t_s - reader.profile_offset_s
        table = f"  table {float(reader.profile.rate(tp)) * RAD_TO_DEG:9.4f} °/s"
    return (
        f"t {reader.t_s:8.2f} s  {reader.frame_rate_hz:6.0f} frames/s  mean {mean} °/s{table}"
        f"  σ {std} °/h  CRC {c.crc_errors}  gaps {c.sequence_gaps} (missing "
        f"{c.frames_missing})  skipped {c.bytes_skipped} B"
    )


def run_ratetable(args: argparse.Namespace) -> int:
    if args.analyze:
        return _analyze_only(args)
    from bench.ratetable import RateTableReader
    from bench.ratetable_session import RateTableSession
    from drivers.serial_link import LinkError, open_serial
    from protocols.keyspace import validate_bench_id
    from protocols.kvh_frame import RotationFormat, TemperatureUnits

    try:
        validate_bench_id(args.bench_id)
    except ValueError as exc:
        raise CliError(f"--bench-id: {exc}") from None
    if not args.emulate and (args.fog_config or args.faults):
        raise CliError("--fog-config and --faults apply to --emulate only")
    if args.faults:
        from bench.table_emulator import StreamFaults

        try:
            StreamFaults.parse(args.faults)
        except ValueError as exc:
            raise CliError(f"--faults: {exc}") from None
    profile_path = args.profile or (DEFAULT_PROFILE if args.emulate else None)
    table = _load_profile(profile_path)
    axis = args.axis or (table.axis if table else "z")
    out = Path(args.out or f"runs/ratetable-{time.strftime('%Y%m%d-%H%M%S')}")
    duration = args.duration
    if duration is None and table is not None:
        duration = table.profile.duration_s + _fixed_offset(args)
    try:
        link = open_serial("pty:" if args.emulate else args.serial, timeout=0.0)
    except LinkError as exc:
        raise CliError(str(exc)) from None
    session = None if args.no_zenoh else _open(args, serving=True)
    run = RateTableSession(session, args.bench_id, out / "record.mcap")
    reader = run.attach(
        RateTableReader(
            link,
            args.data_rate,
            axis,
            table.profile if table else None,
            _fixed_offset(args),
        )
    )
    pub = run.publisher
    if (
        args.wait_subscriber > 0
        and pub is not None
        and not pub.wait_for_subscribers(args.wait_subscriber)
    ):
        print("bench: no telemetry subscriber yet; going on", file=sys.stderr)
    emulator = None
    if args.emulate:
        emulator = _spawn_emulator(args, link.board_path, profile_path)
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
    where = "the emulated table" if args.emulate else args.serial
    print(
        f"rate table: reading {where} at {args.data_rate} Hz, gyro axis {axis} on the table; "
        f"record in {out}/ (Ctrl-C to stop)",
        flush=True,
    )
    run.event("scenario.start", 0.0, "rate-table run", profile=profile_path or "", axis=axis)
    interrupted = False
    try:
        if args.configure:
            replies = reader.configure(
                args.data_rate, RotationFormat.RATE, TemperatureUnits.CELSIUS
            )
            print(f"configured: {' | '.join(replies) or 'no reply'}", flush=True)
        last = [time.monotonic()]

        def tick(r: Any) -> None:
            now = time.monotonic()
            if now - last[0] >= 1.0 and r.frames:
                last[0] = now
                print(_line(r), flush=True)
            if emulator is not None and emulator.poll() is not None and not r.port.link.in_waiting:
                time.sleep(0.05)
                if not r.poll(0.05):
                    stop.set()

        reader.run(
            duration, stop.is_set, idle_timeout_s=None if args.emulate else 5.0, on_tick=tick
        )
    except KeyboardInterrupt:
        interrupted = True
    finally:
        counters = reader.counters()
        run.event("scenario.end", reader.t_s, "interrupted" if interrupted else "done", **counters)
        run.close()
        if emulator is not None:
            emulator.terminate()
            try:
                _, err = emulator.communicate(timeout=5)
            except subprocess.TimeoutExpired:
                emulator.kill()
                _, err = emulator.communicate()
            if emulator.returncode not in (0, -signal.SIGTERM):
                print(f"bench: the emulated table failed:\n{err}", file=sys.stderr)
        link.close()
        if session is not None:
            session.close()
    _print_counters(counters, args.data_rate)
    if reader.link_error is not None:
        print(
            f"bench: the gyro line went away after {reader.t_s:.3f} s ({reader.link_error}); "
            f"what came before is in {out}/record.mcap",
            file=sys.stderr,
        )
    if args.no_analysis or reader.frames == 0:
        return 0 if reader.frames else 1
    return _characterize(reader.data(), table, args, out, counters)


def _print_counters(c: dict[str, int], rate: int) -> None:
    from bench.table import format_table

    rows = [(k, v) for k, v in c.items()]
    rows.append(("seconds of frames", f"{c['frame_slots'] / rate:.3f}"))
    print(format_table(("gyro stream", "count"), rows))


def _characterize(data: Any, table: Any, args: argparse.Namespace, out: Path, counters) -> int:
    from bench.gyro_characterization import characterize, print_summary, write_outputs

    offset = _fixed_offset(args)
    if table is not None and args.profile_offset == "auto":
        import dataclasses

        from bench.profile_alignment import estimate_profile_offset

        try:
            offset = estimate_profile_offset(
                data.t - data.t[0] + 1.0 / data.data_rate_hz,
                data.table_axis_rate,
                table.profile,
                data.data_rate_hz,
            )
        except ValueError as exc:
            raise CliError(f"--profile-offset auto: {exc}") from None
        dt = 1.0 / data.data_rate_hz
        data = dataclasses.replace(
            data, table_rate=table.profile.mean_rate(data.t - offset - dt, data.t - offset)
        )
        print(f"profile offset (cross-correlation): {offset:.3f} s")
    try:
        result = characterize(
            data,
            table.profile if table else None,
            level_step_rad_s=args.level_step / RAD_TO_DEG,
            profile_offset_s=offset,
        )
    except ValueError as exc:
        print(
            f"bench: characterization: {exc} (the record is kept: {out}/record.mcap)",
            file=sys.stderr,
        )
        return 1
    result.stream = counters
    if args.profile_offset == "auto":
        result.notes.append(
            f"profile offset {offset:.3f} s estimated by cross-correlation (good to a frame: "
            "the latency from a chirp carries that uncertainty)"
        )
    paths = write_outputs(result, data, out)
    print_summary(result)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _analyze_only(args: argparse.Namespace) -> int:
    from bench.gyro_characterization import data_from_record

    rec = Path(args.analyze)
    path = rec / "record.mcap" if rec.is_dir() else rec
    table = _load_profile(args.profile)
    try:
        data, counters = data_from_record(
            path,
            args.data_rate,
            args.axis or (table.axis if table else "z"),
            table.profile if table else None,
            args.profile_offset,
        )
    except (OSError, ValueError) as exc:
        raise CliError(f"{path}: {exc}") from None
    print(json.dumps(counters))
    return _characterize(data, table, args, path.parent, counters)
