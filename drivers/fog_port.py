"""Both ends of the RS-422 gyro line: the bench's FOG port and the board's gyro port.

:class:`FogPort` is what the bench's FOG emulator (or a rate-table capture tool replaying frames)
drives: it writes KVH Format A frames and reads the ASCII command lines a board sends back.
:class:`GyroPort` is the board's end: it cuts the byte stream into frames with
:class:`~protocols.kvh_stream.FormatAStreamDecoder` and sends commands. Neither raises on wire
data: garbage is counted, not thrown. Pacing frames to the data rate is the caller's job.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass

from drivers.serial_link import SerialLike, read_available
from protocols.kvh_commands import (
    MAX_LINE_LEN,
    Command,
    CommandError,
    LineSplitter,
    format_command,
    parse_command,
)
from protocols.kvh_frame import FormatAFrame, RotationFormat, TemperatureUnits, encode_frame
from protocols.kvh_stream import EventListener, FormatAStreamDecoder, StreamCounters


@dataclass
class FogPortCounters:
    """What the bench's FOG port has written and heard."""

    frames_sent: int = 0
    bytes_sent: int = 0
    bytes_dropped: int = 0
    """Bytes a non-blocking link did not take (its buffer was full): a broken line."""
    bytes_in: int = 0
    lines: int = 0
    commands: int = 0
    command_errors: int = 0
    overlong_lines: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


@dataclass(frozen=True)
class ReceivedCommand:
    """One command line from the board: parsed, or refused with the parser's reason."""

    line: bytes
    command: Command | None
    error: CommandError | None
    received_at: float
    """time.monotonic() when the line was read."""

    @property
    def ok(self) -> bool:
        return self.command is not None


class FogPort:
    """Bench side of the gyro line: frames out, ASCII commands in."""

    def __init__(self, link: SerialLike, max_line_len: int = MAX_LINE_LEN) -> None:
        self.link = link
        self.counters = FogPortCounters()
        self._splitter = LineSplitter(max_line_len)
        self.tap: Callable[[str, bytes], None] | None = None
        """Called with ("bench_to_board" | "board_to_bench", bytes) for every write and read,
        for the run's record."""

    def send_frame(self, frame: FormatAFrame) -> bool:
        """Encode and write one frame; False if the link took only part of it."""
        ok = self.send_bytes(encode_frame(frame))
        self.counters.frames_sent += 1
        return ok

    def send_frames(self, frames: Iterable[FormatAFrame]) -> bool:
        """Write several frames in one write (a burst, or catching up after a late tick)."""
        encoded = [encode_frame(f) for f in frames]
        ok = self.send_bytes(b"".join(encoded))
        self.counters.frames_sent += len(encoded)
        return ok

    def send_bytes(self, data: bytes) -> bool:
        """Write raw bytes (command replies, injected faults); False if some were not taken."""
        written = self.link.write(data)
        n = len(data) if written is None else written
        if self.tap is not None and n:
            self.tap("bench_to_board", bytes(data[:n]))
        self.counters.bytes_sent += n
        self.counters.bytes_dropped += len(data) - n
        return n == len(data)

    def send_reply(self, text: str) -> bool:
        """Write an ASCII reply line (CR LF terminated), as a unit answers ``?BIT`` or ``?DR``."""
        return self.send_bytes(text.encode("ascii") + b"\r\n")

    def poll_commands(self) -> list[ReceivedCommand]:
        """Commands already received, without waiting."""
        return self.read_commands(0.0)

    def read_commands(self, timeout: float) -> list[ReceivedCommand]:
        """Commands received within ``timeout`` s: returns as soon as at least one line is in."""
        deadline = time.monotonic() + timeout
        out: list[ReceivedCommand] = []
        while True:
            data = read_available(self.link, max(0.0, deadline - time.monotonic()))
            if data:
                out += self._feed(data)
            if out or time.monotonic() >= deadline:
                return out

    def _feed(self, data: bytes) -> list[ReceivedCommand]:
        c = self.counters
        c.bytes_in += len(data)
        if self.tap is not None:
            self.tap("board_to_bench", bytes(data))
        before = self._splitter.overlong_lines
        lines = self._splitter.feed(data)
        c.overlong_lines += self._splitter.overlong_lines - before
        now = time.monotonic()
        out = []
        for line in lines:
            c.lines += 1
            try:
                command: Command | None = parse_command(line)
                error = None
                c.commands += 1
            except CommandError as exc:
                command, error = None, exc
                c.command_errors += 1
            out.append(ReceivedCommand(line, command, error, now))
        return out

    def close(self) -> None:
        self.link.close()

    def __enter__(self) -> FogPort:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class GyroPort:
    """Board side of the gyro line: the byte stream in as frames, commands out.

    Bytes that are not frames (a unit's ASCII replies, line noise) are counted by the decoder as
    skipped. After sending ``=ROTFMT`` or ``=TEMPUNITS`` the caller sets :attr:`rotation_format`
    or :attr:`temperature_units` so that later frames are read in the new units.
    """

    def __init__(
        self,
        link: SerialLike,
        rotation_format: RotationFormat = RotationFormat.RATE,
        temperature_units: TemperatureUnits = TemperatureUnits.CELSIUS,
        on_event: EventListener | None = None,
    ) -> None:
        self.link = link
        self.decoder = FormatAStreamDecoder(rotation_format, temperature_units, on_event)
        self.commands_sent = 0

    @property
    def counters(self) -> StreamCounters:
        return self.decoder.counters

    @property
    def rotation_format(self) -> RotationFormat:
        return self.decoder.rotation_format

    @rotation_format.setter
    def rotation_format(self, value: RotationFormat) -> None:
        self.decoder.rotation_format = value

    @property
    def temperature_units(self) -> TemperatureUnits:
        return self.decoder.temperature_units

    @temperature_units.setter
    def temperature_units(self, value: TemperatureUnits) -> None:
        self.decoder.temperature_units = value

    def poll(self) -> list[FormatAFrame]:
        """Frames completed by the bytes already received, without waiting."""
        return self.decoder.feed(read_available(self.link, 0.0))

    def read_frames(self, timeout: float, min_frames: int = 1) -> list[FormatAFrame]:
        """Frames received within ``timeout`` s; returns once ``min_frames`` are in."""
        deadline = time.monotonic() + timeout
        frames: list[FormatAFrame] = []
        while True:
            left = deadline - time.monotonic()
            data = read_available(self.link, max(0.0, left))
            if data:
                frames += self.decoder.feed(data)
            if len(frames) >= min_frames or time.monotonic() >= deadline:
                return frames

    def send_command(self, command: Command) -> None:
        """Write one command line (CR LF terminated)."""
        self.link.write(format_command(command))
        self.commands_sent += 1

    def close(self) -> None:
        self.link.close()

    def __enter__(self) -> GyroPort:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
