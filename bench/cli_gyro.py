"""`bench gyro decode`: KVH Format A captures to JSON lines, with the decoder's counters."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO, TextIO

from bench.errors import CliError
from bench.jsonfmt import f32_json
from protocols.kvh_frame import FormatAFrame, RotationFormat, TemperatureUnits
from protocols.kvh_stream import FormatAStreamDecoder, StreamEvent

CHUNK = 4096
_HEX_NOISE = re.compile(r"0[xX]|[\s:,_-]")


def register(sub: argparse._SubParsersAction) -> None:
    gyro = sub.add_parser("gyro", help="KVH Format A gyro tools")
    gsub = gyro.add_subparsers(dest="gyro_command", required=True, metavar="ACTION")
    p = gsub.add_parser(
        "decode",
        help="decode a capture of Format A frames to JSON lines",
        description=(
            "Decode KVH Format A frames from a raw capture (or hex text) and print one JSON "
            "object per frame, one per anomaly (CRC errors, skipped bytes, sequence gaps) and "
            'a final {"summary": …} line with the decoder\'s counters. Non-finite floats '
            "print as null."
        ),
    )
    p.add_argument("file", nargs="?", default="-", help="capture file, or - for stdin (default)")
    p.add_argument(
        "--hex",
        nargs="?",
        const=True,
        default=None,
        metavar="HEX",
        help="the input is hex text: given here, or read from FILE/stdin when no value follows",
    )
    p.add_argument(
        "--rotfmt",
        choices=[f.value for f in RotationFormat],
        default="RATE",
        help="what the rotation fields carry, as set on the unit (default RATE)",
    )
    p.add_argument(
        "--tempunits",
        choices=[u.value for u in TemperatureUnits],
        default="C",
        help="temperature units set on the unit (default C)",
    )
    p.add_argument(
        "--data-rate",
        type=float,
        default=None,
        metavar="HZ",
        help="frame rate, to also print rates for DELTA frames (or deltas for RATE)",
    )
    p.add_argument(
        "--quiet-events",
        action="store_true",
        help="print frames and the summary, not one line per anomaly",
    )
    p.add_argument("--summary-only", action="store_true", help="print only the summary line")
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 if anything was wrong in the stream (CRC, gaps, garbage, tail)",
    )
    p.set_defaults(func=run_decode)
    _register_emulate(gsub)


DEFAULT_PROFILE = str(Path(__file__).parent / "profiles" / "demo.toml")


def _register_emulate(gsub: argparse._SubParsersAction) -> None:
    p = gsub.add_parser(
        "emulate",
        help="a FOG model on an emulated rate table, streaming Format A on a serial line",
        description=(
            "Play a KVH gyro sitting on a rate table: the table turns by a profile file, the "
            "FOG model samples it, and frames go out on the serial line in real time at the "
            "data rate. The unit answers its ASCII commands (=CONFIG, =DR, =ROTFMT...). "
            "For rate-table mode with no hardware (`bench ratetable --emulate` starts this)."
        ),
    )
    p.add_argument("--serial", required=True, metavar="PORT", help="the line (device or pty)")
    p.add_argument("--profile", default=DEFAULT_PROFILE, metavar="FILE", help="table profile")
    p.add_argument("--axis", choices=list("xyz"), default=None, help="gyro axis on the table")
    p.add_argument("--data-rate", type=int, default=1000, metavar="HZ", help="frames/s")
    p.add_argument("--fog-config", metavar="FILE", default=None, help="FOG model (JSON)")
    p.add_argument(
        "--faults",
        default="",
        metavar="SPEC",
        help="line faults: corrupt=N,drop=N,garbage=N[:BYTES],cut=N[:BYTES] (every N-th frame)",
    )
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S s")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run_emulate)


def run_emulate(args: argparse.Namespace) -> int:
    import signal
    import threading

    from bench.fog_config import FogConfigError, load_fog_config
    from bench.table_emulator import EmulatedRateTable, StreamFaults
    from bench.table_profile import ProfileError, load_profile
    from drivers.serial_link import LinkError, open_serial

    try:
        table = load_profile(args.profile)
        fog = load_fog_config(args.fog_config) if args.fog_config else None
        faults = StreamFaults.parse(args.faults)
    except (ProfileError, FogConfigError, ValueError) as exc:
        raise CliError(str(exc)) from None
    try:
        link = open_serial(args.serial, timeout=0.0, write_timeout=0.0)
    except LinkError as exc:
        raise CliError(str(exc)) from None
    try:
        emu = EmulatedRateTable(
            link,
            table.profile,
            args.axis or table.axis,
            fog,
            data_rate_hz=args.data_rate,
            faults=faults,
            seed=args.seed,
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        frames = emu.run(args.duration, should_stop=stop.is_set)
    except KeyboardInterrupt:
        frames = emu.frames
    finally:
        link.close()
    print(json.dumps({"frames": frames, **emu.emulator.counters.as_dict()}), file=sys.stderr)
    return 0


def _finite(values: tuple[float, ...]) -> list[float | None]:
    return [f32_json(v) for v in values]


def frame_record(offset: int, frame: FormatAFrame, data_rate_hz: float | None) -> dict:
    """The JSON object `bench gyro decode` prints for one good frame."""
    rec: dict = {
        "offset": offset,
        "sequence": frame.sequence,
        "crc_ok": True,
        "crc": f"0x{frame.crc:08x}" if frame.crc is not None else None,
        "rotation_format": frame.rotation_format.value,
    }
    if frame.rotation_format is RotationFormat.RATE:
        rec["rate_rad_s"] = _finite(frame.rotation)
        if data_rate_hz:
            rec["delta_rad"] = _finite(frame.delta_rad(data_rate_hz))
    else:
        rec["delta_rad"] = _finite(frame.rotation)
        if data_rate_hz:
            rec["rate_rad_s"] = _finite(frame.rate_rad_s(data_rate_hz))
    rec.update(
        accel_g=_finite(frame.accel_g),
        status=f"0x{frame.status.to_byte():02x}",
        gyro_valid=list(frame.status.gyro_valid),
        accel_valid=list(frame.status.accel_valid),
        temperature=frame.temperature,
        temperature_units=frame.temperature_units.value,
    )
    return rec


def event_record(event: StreamEvent) -> dict:
    rec: dict = {"offset": event.offset, "event": event.kind, "length": event.length}
    if event.kind == "crc_error":
        rec["crc_ok"] = False
    rec["message"] = event.message
    return rec


def parse_hex(text: str) -> bytes:
    """Hex text to bytes; spaces, colons, commas, dashes and 0x prefixes are ignored."""
    cleaned = _HEX_NOISE.sub("", text)
    bad = re.search(r"[^0-9a-fA-F]", cleaned)
    if bad:
        raise CliError(f"--hex input has a non-hex character {bad.group()!r}")
    if len(cleaned) % 2:
        raise CliError(f"--hex input has an odd number of hex digits ({len(cleaned)})")
    return bytes.fromhex(cleaned)


def _chunks(args: argparse.Namespace, stdin: BinaryIO) -> Iterator[bytes]:
    if isinstance(args.hex, str):
        if args.file != "-":
            raise CliError("give either hex data after --hex or a FILE, not both")
        try:
            data = parse_hex(args.hex)
        except CliError as exc:
            if os.path.exists(args.hex):
                raise CliError(
                    f"{exc} (to read hex text from the file, put it before the flag: "
                    f"bench gyro decode {args.hex} --hex)"
                ) from None
            raise
        yield data
        return
    if args.file == "-":
        src = stdin
        close = False
    else:
        try:
            src = open(args.file, "rb")  # noqa: SIM115
        except OSError as exc:
            raise CliError(f"cannot read {args.file}: {exc.strerror}") from None
        close = True
    try:
        if args.hex:
            yield parse_hex(src.read().decode("ascii", errors="replace"))
            return
        while chunk := src.read1(CHUNK) if hasattr(src, "read1") else src.read(CHUNK):
            yield chunk
    finally:
        if close:
            src.close()


def run_decode(
    args: argparse.Namespace, stdin: BinaryIO | None = None, out: TextIO | None = None
) -> int:
    out = out or sys.stdout
    stdin = stdin or sys.stdin.buffer
    show_frames = not args.summary_only
    show_events = show_frames and not args.quiet_events

    def write(rec: dict) -> None:
        out.write(json.dumps(rec, allow_nan=False) + "\n")

    events: list[StreamEvent] = []
    decoder = FormatAStreamDecoder(
        RotationFormat(args.rotfmt),
        TemperatureUnits(args.tempunits),
        on_event=events.append if show_events else None,
    )

    def flush(located: list[tuple[int, FormatAFrame]]) -> None:
        recs = [(e.offset, 0, event_record(e)) for e in events]
        if show_frames:
            recs += [(off, 1, frame_record(off, f, args.data_rate)) for off, f in located]
        for _, _, rec in sorted(recs, key=lambda r: (r[0], r[1])):
            write(rec)
        events.clear()
        out.flush()

    for chunk in _chunks(args, stdin):
        flush(decoder.feed_located(chunk))
    counters = decoder.finish()
    flush([])
    write({"summary": counters.as_dict()})
    out.flush()
    broken = (
        counters.crc_errors
        + counters.invalid_frames
        + counters.bytes_skipped
        + counters.sequence_gaps
        + counters.sequence_repeats
        + counters.truncated_tails
    )
    return 1 if args.strict and broken else 0
