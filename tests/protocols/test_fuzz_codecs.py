"""Fuzzing the wire decoders (issue 8): no input makes one raise an undocumented error or hang.

Targets: the KVH Format A frame and stream decoders, the KVH command parser and line splitter
(and the FOG / gyro ports over an in-memory link), the CANSimple and project CAN codecs, the
candump line parser and the telemetry JSON decoder. Inputs are built with hypothesis from valid
messages and their mutations (bit flips, truncations, insertions, deletions, concatenation with
garbage and with each other), not only random bytes, so that every branch past the framing is
reached. Every bug found is a vector in tests/vectors/fuzz_regressions.json, replayed below
(the bench.* targets of that file are replayed by tests/bench/test_fuzz_parsers.py).

Each example must finish within `DEADLINE` (a hang shows as a deadline error); the decoders'
loops are bounded by their input (every pass of the stream decoder advances by at least a byte).
``LOSBENCH_FUZZ_SCALE=20 pytest tests/protocols/test_fuzz_codecs.py`` fuzzes 20 times longer.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import struct
import time
from collections.abc import Callable
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivers.fog_port import FogPort, GyroPort
from protocols import board_messages as bm
from protocols import cansimple as cs
from protocols import telemetry as tm
from protocols.candump import CandumpFrame, CandumpParseError, parse_candump_line
from protocols.crc import crc32_mpeg2
from protocols.kvh_commands import (
    MAX_LINE_LEN,
    SUPPORTED_BAUDS,
    CommandError,
    LineSplitter,
    QueryBit,
    QuerySetting,
    SetBaud,
    SetConfigMode,
    SetDataRate,
    SetRotationFormat,
    SetTemperatureUnits,
    Setting,
    format_command,
    parse_command,
)
from protocols.kvh_frame import (
    CRC,
    FRAME_LEN,
    HEADER,
    FormatAFrame,
    FrameError,
    RotationFormat,
    Status,
    TemperatureUnits,
    decode_frame,
    encode_frame,
)
from protocols.kvh_stream import FormatAStreamDecoder, StreamEvent
from protocols.telemetry_channels import CHANNELS

SCALE = max(1, int(os.environ.get("LOSBENCH_FUZZ_SCALE", "1")))
DEADLINE = timedelta(seconds=1)


def fuzz(examples: int) -> settings:
    """Settings of one fuzz test: `examples` × LOSBENCH_FUZZ_SCALE examples, 1 s each at most."""
    return settings(
        max_examples=examples * SCALE,
        deadline=DEADLINE,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


def within(seconds: float, fn: Callable[..., Any], *args: Any) -> Any:
    """fn(*args), asserting it returned within `seconds` (a hang guard for one big input)."""
    start = time.perf_counter()
    result = fn(*args)
    took = time.perf_counter() - start
    assert took < seconds, f"{getattr(fn, '__name__', fn)} took {took:.2f} s"
    return result


# --- KVH Format A: frames ------------------------------------------------------------------

f32 = st.floats(width=32)
bools3 = st.tuples(st.booleans(), st.booleans(), st.booleans())
statuses = st.builds(Status, bools3, bools3)
frames = st.builds(
    FormatAFrame,
    rotation=st.tuples(f32, f32, f32),
    accel_g=st.tuples(f32, f32, f32),
    status=statuses,
    sequence=st.integers(0, 127),
    temperature=st.integers(-32768, 32767),
    rotation_format=st.sampled_from(RotationFormat),
    temperature_units=st.sampled_from(TemperatureUnits),
)


def _sealed(body: bytes) -> bytes:
    """32 bytes plus their CRC: a frame whose checksum is right, whatever its content."""
    return body + CRC.pack(crc32_mpeg2(body))


def _same_float(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


@fuzz(300)
@given(frames)
def test_frame_round_trip_for_any_valid_values(frame: FormatAFrame) -> None:
    wire = encode_frame(frame)
    back = decode_frame(wire, frame.rotation_format, frame.temperature_units)
    assert len(wire) == FRAME_LEN and wire.startswith(HEADER)
    assert all(map(_same_float, back.rotation, frame.rotation))
    assert all(map(_same_float, back.accel_g, frame.accel_g))
    assert (back.status, back.sequence, back.temperature) == (
        frame.status,
        frame.sequence,
        frame.temperature,
    )
    assert back.crc == crc32_mpeg2(wire[:32])


@fuzz(300)
@given(
    st.one_of(
        st.binary(max_size=80),
        st.binary(min_size=32, max_size=32).map(lambda b: HEADER + b),
        st.binary(min_size=28, max_size=28).map(lambda b: _sealed(HEADER + b)),
        st.binary(min_size=32, max_size=32).map(_sealed),
    ),
    st.sampled_from([bytes, bytearray, memoryview]),
)
def test_decode_frame_raises_only_frame_error(data: bytes, kind: type) -> None:
    try:
        frame = decode_frame(kind(data))
    except FrameError as exc:
        assert exc.reason is not None
        return
    assert len(data) == FRAME_LEN and data.startswith(HEADER)
    assert frame.crc == crc32_mpeg2(data[:32]) and 0 <= frame.sequence < 128


# --- KVH Format A: the stream decoder -------------------------------------------------------


@st.composite
def stream_pieces(draw: st.DrawFn) -> tuple[bytes, bool]:
    """One piece of a stream: (bytes, is it an intact good frame the decoder must find)."""
    wire = encode_frame(draw(frames))
    kind = draw(
        st.sampled_from(
            [
                "frame",
                "frame",
                "garbage",
                "header",
                "truncated",
                "bit_flip",
                "insert",
                "delete",
                "header_in_crc",
                "header_in_payload",
                "reserved_bits",
                "bad_sequence",
            ]
        )
    )
    if kind == "frame":
        return wire, True
    if kind == "garbage":
        return draw(st.binary(min_size=1, max_size=60)), False
    if kind == "header":
        return HEADER[: draw(st.integers(1, 4))], False
    if kind == "truncated":
        return wire[: draw(st.integers(1, FRAME_LEN - 1))], False
    if kind == "bit_flip":
        bit = draw(st.integers(0, 8 * FRAME_LEN - 1))
        flipped = bytearray(wire)
        flipped[bit // 8] ^= 1 << (bit % 8)
        return bytes(flipped), False
    if kind == "insert":
        at = draw(st.integers(1, FRAME_LEN - 1))
        return wire[:at] + draw(st.binary(min_size=1, max_size=8)) + wire[at:], False
    if kind == "delete":
        at = draw(st.integers(0, FRAME_LEN - 1))
        n = draw(st.integers(1, 8))
        return wire[:at] + wire[at + n :], False
    if kind == "header_in_crc":
        return wire[:32] + HEADER, False
    if kind == "header_in_payload":
        at = draw(st.integers(4, 24))
        body = bytearray(wire[:32])
        body[at : at + 4] = HEADER
        return _sealed(bytes(body)), True
    body = bytearray(wire[:32])
    if kind == "reserved_bits":
        body[28] |= draw(st.sampled_from([0x08, 0x80, 0x88]))
    else:
        body[29] = draw(st.integers(128, 255))
    return _sealed(bytes(body)), False


@st.composite
def streams(draw: st.DrawFn) -> tuple[bytes, list[int], list[int]]:
    """(stream, offsets of its intact good frames, cut points splitting it into chunks)."""
    pieces = draw(st.lists(stream_pieces(), max_size=12))
    stream, intact = b"", []
    for data, good in pieces:
        if good:
            intact.append(len(stream))
        stream += data
    cuts = draw(st.lists(st.integers(0, len(stream)), max_size=8).map(sorted))
    return stream, intact, cuts


def _run(
    chunks: list[bytes],
) -> tuple[list[tuple[int, FormatAFrame]], dict[str, int], int, list[StreamEvent]]:
    events: list[StreamEvent] = []
    dec = FormatAStreamDecoder(on_event=events.append)
    located: list[tuple[int, FormatAFrame]] = []
    fed = 0
    for chunk in chunks:
        located += dec.feed_located(chunk)
        fed += len(chunk)
        c = dec.counters
        assert c.bytes_in == fed
        assert c.bytes_in == FRAME_LEN * c.frames_ok + c.bytes_skipped + dec.bytes_pending
        assert 0 <= dec.bytes_pending < FRAME_LEN
    pending = dec.bytes_pending
    counters = dec.finish().as_dict()
    return located, counters, pending, events


def _split(stream: bytes, cuts: list[int]) -> list[bytes]:
    bounds = [0, *cuts, len(stream)]
    return [stream[a:b] for a, b in itertools.pairwise(bounds)]


@fuzz(400)
@given(streams())
def test_stream_decoder_gives_the_same_result_however_the_stream_is_cut(
    case: tuple[bytes, list[int], list[int]],
) -> None:
    stream, intact, cuts = case
    located, counters, pending, events = _run([stream])
    split = _run(_split(stream, cuts))
    assert [o for o, _ in split[0]] == [o for o, _ in located]
    assert [f.crc for _, f in split[0]] == [f.crc for _, f in located]
    assert split[1] == counters
    assert split[2] == pending
    assert split[3] == events

    # counters add up, and say what the frames say
    c = counters
    assert c["bytes_in"] == len(stream)
    assert c["bytes_in"] == FRAME_LEN * c["frames_ok"] + c["bytes_skipped"]
    assert c["frames_ok"] == len(located)
    assert c["truncated_tails"] == (1 if pending else 0)
    seqs = [f.sequence for _, f in located]
    pairs = list(itertools.pairwise(seqs))
    assert c["sequence_repeats"] == sum(a == b for a, b in pairs)
    assert c["sequence_gaps"] == sum(a != b and (b - a - 1) % 128 != 0 for a, b in pairs)
    assert c["frames_missing"] == sum((b - a - 1) % 128 for a, b in pairs if a != b)
    assert c["status_invalid"] == sum(not f.status.all_valid for _, f in located)
    assert c["resyncs"] == sum(e.kind == "skipped" for e in events)
    assert c["crc_errors"] == sum(e.kind == "crc_error" for e in events)
    assert c["invalid_frames"] == sum(e.kind == "invalid_frame" for e in events)

    # every frame is where the decoder says, and every intact good frame is found
    offsets = [o for o, _ in located]
    assert offsets == sorted(set(offsets))
    for offset, frame in located:
        assert decode_frame(stream[offset : offset + FRAME_LEN]).crc == frame.crc
    assert set(intact) <= set(offsets)


@fuzz(100)
@given(st.binary(max_size=600), st.integers(1, 40))
def test_stream_decoder_byte_soup_in_small_chunks(data: bytes, size: int) -> None:
    whole = _run([data])
    chunked = _run([data[i : i + size] for i in range(0, len(data), size)])
    assert chunked[1] == whole[1] and chunked[3] == whole[3]


def test_stream_decoder_worst_cases_are_fast() -> None:
    """A line of nothing but headers (each a failed candidate), or of header prefixes."""
    for data in (HEADER * 25_000, HEADER[:3] * 33_000, bytes(100_000), b"\xfe" * 100_000):
        dec = FormatAStreamDecoder()
        within(1.0, dec.feed, data)
        c = dec.finish()
        assert c.bytes_in == len(data) == c.bytes_skipped and c.frames_ok == 0


# --- KVH commands and the FOG port ------------------------------------------------------------

commands = st.one_of(
    st.builds(SetConfigMode, st.booleans()),
    st.builds(SetDataRate, st.integers(1, 5000)),
    st.builds(SetRotationFormat, st.sampled_from(RotationFormat)),
    st.builds(SetTemperatureUnits, st.sampled_from(TemperatureUnits)),
    st.builds(SetBaud, st.sampled_from(SUPPORTED_BAUDS)),
    st.just(QueryBit()),
    st.builds(QuerySetting, st.sampled_from(Setting)),
)


@st.composite
def command_lines(draw: st.DrawFn) -> str | bytes:
    """Command lines: valid ones (any case, spaces), their mutations, and random text/bytes."""
    kind = draw(st.sampled_from(["valid", "mutated", "lookalike", "text", "bytes", "long"]))
    line = format_command(draw(commands)).decode("ascii").rstrip("\r\n")
    if kind == "valid":
        return draw(st.sampled_from([line, line.lower(), f"  {line}  \r\n", line + "\n"]))
    if kind == "lookalike":  # what Python's int() and str.upper() take but a unit does not
        at = draw(st.integers(1, len(line)))
        odd = draw(st.sampled_from(["_", "\u0661", "\ufb01", "\u0131", "\u00df", " "]))
        return line[:at] + odd + line[at:]
    if kind == "mutated":
        at = draw(st.integers(0, len(line)))
        cut = draw(st.integers(0, 3))
        return line[:at] + draw(st.text(max_size=4)) + line[at + cut :]
    if kind == "text":
        return draw(st.text(max_size=80))
    if kind == "bytes":
        return draw(st.binary(max_size=80))
    return line + "0" * draw(st.integers(0, 200))


@fuzz(500)
@given(command_lines())
def test_parse_command_raises_only_command_error(line: str | bytes) -> None:
    try:
        command = parse_command(line)
    except CommandError:
        return
    # what parses is plain ASCII with decimal numbers, a command the unit takes back canonically
    text = line if isinstance(line, str) else line.decode("ascii")
    assert text.isascii() and "_" not in text, text
    assert parse_command(format_command(command)) == command


@fuzz(100)
@given(commands)
def test_command_round_trip(command: Any) -> None:
    wire = format_command(command)
    assert wire.endswith(b"\r\n") and len(wire) <= MAX_LINE_LEN + 2
    assert parse_command(wire) == command


def _reference_lines(data: bytes, max_len: int) -> tuple[list[bytes], int]:
    """What a line splitter must give for the whole of `data`: (complete lines, overlong)."""
    parts = data.replace(b"\r", b"\n").split(b"\n")
    lines = [p for p in parts[:-1] if 0 < len(p) <= max_len]
    overlong = sum(len(p) > max_len for p in parts)
    return lines, overlong


line_soup = st.lists(
    st.one_of(
        st.sampled_from([b"\r", b"\n", b"\r\n", b"=DR,100", b"?BIT", b"x" * 70]),
        st.binary(max_size=20),
    ),
    max_size=20,
).map(b"".join)


@fuzz(300)
@given(line_soup, st.lists(st.integers(0, 400), max_size=6), st.integers(1, 80))
def test_line_splitter_is_bounded_and_cut_independent(
    data: bytes, cuts: list[int], max_len: int
) -> None:
    splitter = LineSplitter(max_len)
    lines: list[bytes] = []
    for chunk in _split(data, sorted(min(c, len(data)) for c in cuts)):
        lines += splitter.feed(chunk)
        assert len(splitter._buf) <= max_len
    assert (lines, splitter.overlong_lines) == _reference_lines(data, max_len)
    assert all(line and b"\r" not in line and b"\n" not in line for line in lines)


class MemoryLink:
    """A SerialLike over a byte buffer: reads drain `incoming`, writes go to `written`."""

    timeout = 0.0

    def __init__(self, incoming: bytes = b"") -> None:
        self.incoming = bytearray(incoming)
        self.written = bytearray()

    @property
    def in_waiting(self) -> int:
        return len(self.incoming)

    def read(self, size: int = 1) -> bytes:
        out = bytes(self.incoming[:size])
        del self.incoming[:size]
        return out

    def write(self, data: bytes) -> int:
        self.written += data
        return len(data)

    def close(self) -> None:
        pass


@fuzz(200)
@given(line_soup)
def test_fog_port_takes_any_bytes_from_the_board(data: bytes) -> None:
    port = FogPort(MemoryLink(data))
    received = []
    while port.link.in_waiting:
        received += port.poll_commands()
    c = port.counters
    lines, overlong = _reference_lines(data, MAX_LINE_LEN)
    assert [r.line for r in received] == lines and c.overlong_lines == overlong
    assert c.bytes_in == len(data) and c.lines == len(lines) == c.commands + c.command_errors
    assert all((r.command is None) != (r.error is None) for r in received)


@fuzz(100)
@given(streams())
def test_gyro_port_takes_any_bytes_from_the_unit(case: tuple[bytes, list[int], list[int]]) -> None:
    stream, intact, _ = case
    port = GyroPort(MemoryLink(stream))
    got = []
    while port.link.in_waiting:
        got += port.poll()
    assert len(got) == port.counters.frames_ok >= len(intact)
    assert port.counters.bytes_in == len(stream)


# --- CAN: CANSimple and the project messages -------------------------------------------------

PROJECT = bm.project_codec()
KNOWN_IDS = sorted({m.frame_id for m in PROJECT.database.messages if not m.is_extended_frame})
standard_ids = st.one_of(st.integers(0, 0x7FF), st.sampled_from(KNOWN_IDS))
payloads = st.binary(max_size=8)


def _message_equal(a: Any, b: Any) -> bool:
    if type(a) is not type(b):
        return False
    if not dataclasses.is_dataclass(a):
        return a == b
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, float) and isinstance(y, float):
            if not _same_float(x, y):
                return False
        elif x != y:
            return False
    return True


def _check_can_result(
    result: Any, arbitration_id: int, data: bytes, remote: bool, codec: cs.CanSimpleCodec
) -> None:
    """A decode result is typed, or an error with a reason that fits the frame; never a crash
    in disguise (UNDECODABLE is what the decoders give for an internal exception)."""
    if isinstance(result, cs.DecodeError):
        assert result.reason is not cs.DecodeErrorReason.UNDECODABLE, result.detail
        if codec.message_name(arbitration_id) is None:
            assert result.reason is cs.DecodeErrorReason.UNKNOWN_ID
        return
    assert codec.message_name(arbitration_id) is not None
    if isinstance(result, cs.RemoteRequest):
        assert remote or not data
        return
    # anything decoded encodes back to itself
    if isinstance(result, cs.SignalsMessage):
        return
    again_id, again = bm.encode_any(result, codec=codec)
    assert again_id == arbitration_id
    back = bm.decode_any(again_id, again, codec=codec)
    assert _message_equal(back, result), (result, back)


@st.composite
def can_frames(draw: st.DrawFn) -> tuple[int, bytes, bool]:
    """(id, data, remote): random frames, and valid frames of known ids with mutations."""
    arbitration_id = draw(standard_ids)
    data = draw(payloads)
    if draw(st.booleans()):
        data = draw(st.binary(min_size=8, max_size=8))
        mutation = draw(st.sampled_from(["none", "truncate", "flip", "extend"]))
        if mutation == "truncate":
            data = data[: draw(st.integers(0, 7))]
        elif mutation == "flip":
            bit = draw(st.integers(0, 63))
            data = bytes(b ^ (1 << bit % 8) if i == bit // 8 else b for i, b in enumerate(data))
        elif mutation == "extend":
            data = data + draw(st.binary(min_size=1, max_size=4))
    return arbitration_id, data, draw(st.booleans()) and draw(st.booleans())


@fuzz(600)
@given(can_frames())
def test_can_decoders_never_crash_on_any_frame(frame: tuple[int, bytes, bool]) -> None:
    arbitration_id, data, remote = frame
    counters = cs.CanDecodeCounters()
    odrive = cs.decode(arbitration_id, data, remote, counters=counters)
    _check_can_result(odrive, arbitration_id, data, remote, cs.CODEC)
    project = bm.decode(arbitration_id, data, remote, counters=counters)
    assert isinstance(project, bm.ProjectMessage | cs.DecodeError)
    if isinstance(project, cs.DecodeError):
        assert project.reason is not cs.DecodeErrorReason.UNDECODABLE, project.detail
    either = bm.decode_any(arbitration_id, data, remote, counters=counters)
    _check_can_result(either, arbitration_id, data, remote, PROJECT)
    assert counters.total == 3
    if len(data) > 8 and arbitration_id in KNOWN_IDS and not remote:
        assert isinstance(either, cs.DecodeError)
        assert either.reason is cs.DecodeErrorReason.WRONG_DLC


@fuzz(200)
@given(st.integers(0, 0x1FFFFFFF), payloads, st.booleans())
def test_can_decoders_take_any_extended_id(arbitration_id: int, data: bytes, remote: bool) -> None:
    for result in (
        cs.decode(arbitration_id, data, remote, is_extended_id=True),
        bm.decode(arbitration_id, data, remote, is_extended_id=True),
        bm.decode_any(arbitration_id, data, remote, is_extended_id=True),
    ):
        assert isinstance(result, cs.DecodeError)
        assert result.reason is cs.DecodeErrorReason.UNKNOWN_ID


wild_values = st.one_of(
    st.floats(),
    st.integers(),
    st.integers(-(2**70), 2**70),
    st.sampled_from([2**64, 2**1024, -(2**1100)]),
    st.booleans(),
    st.none(),
    st.text(max_size=3),
)


@fuzz(300)
@given(st.sampled_from(KNOWN_IDS), st.binary(min_size=8, max_size=8), st.data())
def test_encoding_any_field_value_round_trips_or_names_the_field(
    arbitration_id: int, data: bytes, draw: st.DataObject
) -> None:
    """Take a decoded message, set one field to anything: encode refuses it with ValueError
    naming the field, or sends something that decodes back to (nearly) that value."""
    msg = bm.decode_any(arbitration_id, data)
    if isinstance(msg, cs.DecodeError | cs.RemoteRequest | cs.SignalsMessage):
        return
    names = [f.name for f in dataclasses.fields(msg) if f.name != "node"]
    if not names:
        return
    name = draw.draw(st.sampled_from(names))
    value = draw.draw(wild_values)
    try:
        changed = dataclasses.replace(msg, **{name: value})
    except (TypeError, ValueError):
        return
    try:
        wire_id, wire = bm.encode_any(changed, codec=PROJECT)
    except ValueError as exc:
        assert name in str(exc), (name, str(exc))
        return
    back = bm.decode_any(wire_id, wire, codec=PROJECT)
    assert not isinstance(back, cs.DecodeError), (changed, back)
    got = getattr(back, name)
    if isinstance(got, float):
        sent = float(value)
        if math.isfinite(sent):
            assert math.isclose(got, sent, rel_tol=1e-6, abs_tol=3.2e-3), (name, value, got)
        else:
            assert _same_float(got, sent)
    else:
        assert got == value


# --- candump lines ----------------------------------------------------------------------------


def _candump_line(frame: CandumpFrame, log: bool) -> str:
    width = 8 if frame.is_extended_id else 3
    ident = f"{frame.arbitration_id:0{width}X}"
    stamp = f"({frame.timestamp:.6f}) " if frame.timestamp is not None else ""
    if log:
        body = f"R{frame.dlc}" if frame.is_remote_frame else frame.data.hex().upper()
        return f"{stamp}{frame.interface} {ident}#{body}"
    body = "remote request" if frame.is_remote_frame else " ".join(f"{b:02X}" for b in frame.data)
    return f"{stamp}{frame.interface}  {ident}   [{frame.dlc}]  {body}"


@st.composite
def candump_frames(draw: st.DrawFn) -> CandumpFrame:
    extended = draw(st.booleans())
    ident = draw(st.integers(0, 0x1FFFFFFF if extended else 0x7FF))
    remote = draw(st.booleans())
    data = b"" if remote else draw(payloads)
    dlc = draw(st.integers(0, 8)) if remote else len(data)
    stamp = draw(st.none() | st.integers(0, 10**12).map(lambda us: us / 1e6))
    iface = draw(st.sampled_from(["can0", "vcan1", "slcan0"]))
    return CandumpFrame(iface, ident, data, extended, remote, dlc, stamp)


@st.composite
def candump_lines(draw: st.DrawFn) -> tuple[str, bool]:
    """(line, whether a number on it has a non-ASCII digit): valid lines, mutated, random."""
    line = _candump_line(draw(candump_frames()), draw(st.booleans()))
    kind = draw(st.sampled_from(["valid", "mutated", "text", "digits"]))
    if kind == "valid":
        return line, False
    if kind == "mutated":
        at = draw(st.integers(0, len(line)))
        return line[:at] + draw(st.text(max_size=3)) + line[at + draw(st.integers(0, 3)) :], False
    if kind == "digits":  # a non-ASCII digit (superscript, Arabic-Indic...) in a number
        digit = draw(st.sampled_from(["\u00b2", "\u0663", "\uff13", "\u2463", "\u09e9"]))
        spot = draw(st.sampled_from(["#R", "[", "("]))
        at = line.find(spot)
        if at >= 0:
            return line[: at + len(spot)] + digit + line[at + len(spot) + 1 :], True
        return line, False
    return draw(st.text(max_size=60)), False


@fuzz(500)
@given(candump_lines())
def test_candump_parser_never_raises(case: tuple[str, bool]) -> None:
    line, non_ascii_number = case
    result = parse_candump_line(line)
    assert result is None or isinstance(result, CandumpFrame | CandumpParseError)
    if isinstance(result, CandumpFrame):
        assert not non_ascii_number, "candump writes ASCII digits only"
        assert 0 <= result.dlc <= 8 and len(result.data) <= 8
        assert result.is_remote_frame or result.dlc == len(result.data)
        again = parse_candump_line(_candump_line(result, "#" in line))
        assert isinstance(again, CandumpFrame)
        assert dataclasses.replace(again, timestamp=None) == dataclasses.replace(
            result, timestamp=None
        )


@fuzz(200)
@given(candump_frames(), st.booleans())
def test_candump_round_trip(frame: CandumpFrame, log: bool) -> None:
    got = parse_candump_line(_candump_line(frame, log))
    assert isinstance(got, CandumpFrame)
    assert dataclasses.replace(got, timestamp=None) == dataclasses.replace(frame, timestamp=None)
    if frame.timestamp is not None:
        assert got.timestamp == pytest.approx(frame.timestamp, abs=1e-6)


# --- telemetry JSON ---------------------------------------------------------------------------

json_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.integers(-(2**64), 2**64),
    st.floats(),
    st.text(max_size=12),
)
json_values = st.recursive(
    json_scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner),
    max_leaves=12,
)
bench_ids = st.from_regex(r"[A-Za-z0-9][A-Za-z0-9._-]{0,20}", fullmatch=True)
event_kinds = st.from_regex(r"[a-z][a-z0-9_]{0,6}(\.[a-z][a-z0-9_]{0,6}){0,2}", fullmatch=True)
finite = st.floats(allow_nan=False, allow_infinity=False)
free_objects = st.dictionaries(
    st.text(max_size=8),
    st.recursive(
        json_scalars.filter(lambda v: not isinstance(v, float) or math.isfinite(v)),
        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner),
        max_leaves=8,
    ),
    max_size=4,
)


@st.composite
def telemetry_batches(draw: st.DrawFn) -> tm.TelemetryBatch:
    n = draw(st.integers(0, 6))
    t = sorted(set(draw(st.lists(finite, min_size=n, max_size=n))))
    names = draw(st.lists(st.sampled_from(list(CHANNELS)), unique=True, max_size=4))
    samples = st.lists(st.floats(allow_infinity=False), min_size=len(t), max_size=len(t))
    channels = {name: tuple(draw(samples)) for name in names}
    return tm.TelemetryBatch(
        draw(bench_ids),
        draw(st.integers(0, tm.MAX_SAFE_INT)),
        draw(st.sampled_from(tm.CLOCKS)),
        tuple(t),
        channels,
        draw(st.none() | finite),
    )


request_ids = st.text(min_size=1, max_size=20)
payload_objects = st.one_of(
    telemetry_batches(),
    st.builds(
        tm.Event,
        bench_ids,
        st.integers(0, tm.MAX_SAFE_INT),
        finite,
        event_kinds,
        st.sampled_from(tm.SEVERITIES),
        st.text(max_size=20),
        free_objects,
    ),
    st.builds(
        tm.Status,
        bench_ids,
        st.sampled_from(tm.BENCH_STATES),
        st.sampled_from(tm.CLOCKS),
        st.none() | st.text(max_size=20),
        finite,
        finite,
        st.dictionaries(st.text(max_size=8), st.integers(0, tm.MAX_SAFE_INT), max_size=3),
        st.dictionaries(st.text(max_size=8), st.text(max_size=10), max_size=3),
    ),
    st.builds(tm.ControlRequest, st.sampled_from(tm.CONTROL_VERBS), request_ids, free_objects),
    st.builds(
        tm.ControlReply,
        st.sampled_from(tm.CONTROL_VERBS),
        request_ids,
        st.booleans(),
        st.text(max_size=20),
        free_objects,
    ),
)


def _decode_or_schema_error(data: bytes) -> Any:
    try:
        payload = tm.decode(data)
    except tm.SchemaError as exc:
        assert str(exc).startswith(("payload", "losbench.")), str(exc)
        return None
    assert tm.decode(tm.encode(payload)) == payload
    return payload


@fuzz(300)
@given(
    st.one_of(
        st.binary(max_size=200),
        json_values.map(lambda v: json.dumps(v).encode()),
        json_values.map(lambda v: json.dumps(v, ensure_ascii=False).encode("utf-8", "replace")),
    )
)
def test_telemetry_decode_raises_only_schema_error(data: bytes) -> None:
    _decode_or_schema_error(data)


@fuzz(200)
@given(payload_objects)
def test_telemetry_round_trip(payload: Any) -> None:
    assert tm.decode(tm.encode(payload), type(payload)) == payload


@fuzz(400)
@given(payload_objects, st.data())
def test_telemetry_mutated_payloads_raise_only_schema_error(
    payload: Any, draw: st.DataObject
) -> None:
    doc = payload.to_json()
    key = draw.draw(st.sampled_from([*doc, "extra"]))
    action = draw.draw(st.sampled_from(["replace", "delete", "nest", "text"]))
    if action == "delete":
        doc.pop(key, None)
    elif action == "replace":
        doc[key] = draw.draw(json_values)
    elif action == "nest":
        doc[key] = "@nest@"
    data = json.dumps(doc).encode()
    if action == "nest":
        depth = draw.draw(st.sampled_from([31, 32, 33, 200, 5000]))
        data = data.replace(b'"@nest@"', b"[" * depth + b"]" * depth)
    if action == "text":
        at = draw.draw(st.integers(0, len(data)))
        data = (
            data[:at] + draw.draw(st.binary(max_size=4)) + data[at + draw.draw(st.integers(0, 3)) :]
        )
    _decode_or_schema_error(data)


def test_telemetry_deep_and_huge_inputs_are_refused_quickly() -> None:
    for data in (
        b"[" * 200_000,
        b'{"a":' * 100_000,
        b"1" * 5000,
        b'{"schema":"losbench.event","version":1' + b',"x":1' * 50_000 + b"}",
    ):
        with pytest.raises(tm.SchemaError):
            within(1.0, tm.decode, data)


# --- regression vectors -----------------------------------------------------------------------

REGRESSIONS_PATH = Path(__file__).parents[1] / "vectors" / "fuzz_regressions.json"
REGRESSIONS: list[dict[str, Any]] = json.loads(REGRESSIONS_PATH.read_text(encoding="utf-8"))
KEYS = ("target", "expect", "found", "expand")
OTHER_FILE_PREFIX = "bench."
"""Targets replayed by tests/bench/test_fuzz_parsers.py."""


def _entry_input(entry: dict[str, Any]) -> bytes:
    """The entry's bytes; "expand": [{"marker", "with", "times"}...] spells out a big input."""
    if "input_hex" in entry:
        return bytes.fromhex(entry["input_hex"])
    text = entry["input_text"]
    for e in entry.get("expand", ()):
        text = text.replace(e["marker"], e["with"] * e["times"])
    return text.encode("utf-8", "surrogatepass")


def _stream_outcome(data: bytes) -> str:
    dec = FormatAStreamDecoder()
    dec.feed(data)
    c = dec.finish()
    return (
        f"frames_ok={c.frames_ok} crc_errors={c.crc_errors} invalid_frames={c.invalid_frames} "
        f"bytes_skipped={c.bytes_skipped} truncated_tails={c.truncated_tails}"
    )


def _outcome(fn: Callable[[], Any]) -> str:
    """What a call gave: the exception's class name, or the result's (a DecodeError with its
    reason: DecodeError:WRONG_DLC)."""
    try:
        result = fn()
    except Exception as exc:
        return type(exc).__name__
    if isinstance(result, cs.DecodeError):
        return f"DecodeError:{result.reason.value}"
    return type(result).__name__


def _can(data: bytes, decode: Callable[..., Any]) -> str:
    """CAN entries: 2 bytes big-endian id (bit 15 = remote), then the payload."""
    (word,) = struct.unpack(">H", data[:2])
    return _outcome(lambda: decode(word & 0x7FF, data[2:], bool(word & 0x8000)))


def _text(data: bytes) -> str:
    return data.decode("utf-8", "surrogatepass")


MESSAGE_TYPES: dict[str, type] = {
    **{cls.__name__: cls for _, cls in cs.iter_bindings()},
    **{cls.__name__: cls for _, _, cls in bm.iter_project_messages()},
}


def _encode(data: bytes, encode: Callable[[Any], Any]) -> str:
    """Encode entries: a JSON object, "message" the class name, the other members its fields."""
    fields = json.loads(data)
    cls = MESSAGE_TYPES[fields.pop("message")]
    return _outcome(lambda: encode(cls(**fields)))


REPLAY: dict[str, Callable[[bytes], str]] = {
    "protocols.kvh_stream.FormatAStreamDecoder": _stream_outcome,
    "protocols.kvh_frame.decode_frame": lambda d: _outcome(lambda: decode_frame(d)),
    "protocols.kvh_commands.parse_command": lambda d: _outcome(lambda: parse_command(d)),
    "protocols.kvh_commands.parse_command[text]": lambda d: _outcome(
        lambda: parse_command(_text(d))
    ),
    "protocols.cansimple.decode": lambda d: _can(d, cs.decode),
    "protocols.board_messages.decode": lambda d: _can(d, bm.decode),
    "protocols.board_messages.decode_any": lambda d: _can(d, bm.decode_any),
    "protocols.cansimple.encode": lambda d: _encode(d, cs.encode),
    "protocols.board_messages.encode": lambda d: _encode(d, bm.encode),
    "protocols.candump.parse_candump_line": lambda d: _outcome(
        lambda: parse_candump_line(_text(d))
    ),
    "protocols.telemetry.decode": lambda d: _outcome(lambda: tm.decode(d)),
}


def test_regression_file_names_only_known_targets() -> None:
    assert REGRESSIONS, "the regression file is empty"
    for entry in REGRESSIONS:
        assert {"target", "expect", "found"} <= set(entry) <= {*KEYS, "input_hex", "input_text"}
        assert ("input_hex" in entry) != ("input_text" in entry), entry
        assert entry["target"] in REPLAY or entry["target"].startswith(OTHER_FILE_PREFIX), entry


@pytest.mark.parametrize(
    "entry",
    [e for e in REGRESSIONS if not e["target"].startswith(OTHER_FILE_PREFIX)],
    ids=lambda e: f"{e['target']}:{e['found'][:40]}",
)
def test_regression_vector(entry: dict[str, Any]) -> None:
    assert within(1.0, REPLAY[entry["target"]], _entry_input(entry)) == entry["expect"]
