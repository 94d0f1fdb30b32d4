"""ASCII configuration commands of a KVH DSP-1750-class gyro, parsed into typed commands.

A unit takes one command per line (terminated by CR, LF or CR LF): `=CONFIG,1` enters configuration
mode, `=CONFIG,0` leaves it, `=DR,n` sets the data rate in Hz, `=ROTFMT,RATE|DELTA` the rotation
format, `=TEMPUNITS,C|F` the temperature units, `=BAUD,n` the line rate; `?BIT` asks for the
built-in test, and `?DR`, `?ROTFMT`, `?TEMPUNITS`, `?BAUD`, `?CONFIG` query a setting. Anything else
is refused with a `CommandError` that says why. No I/O here.
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass

from protocols.kvh_frame import RotationFormat, TemperatureUnits, max_data_rate_hz

MIN_DATA_RATE_HZ: int = 1
MAX_DATA_RATE_HZ: int = 5000
DEFAULT_DATA_RATE_HZ: int = 1000
DEFAULT_BAUD: int = 921600
SUPPORTED_BAUDS: tuple[int, ...] = (
    9600,
    19200,
    38400,
    57600,
    115200,
    230400,
    460800,
    921600,
    1843200,
    3686400,
    4147200,
)
MAX_LINE_LEN: int = 64
"""Longest command line accepted; a longer run of bytes without a terminator is garbage."""


class CommandError(ValueError):
    """A line that is not a valid command; the message says what is wrong with it."""


@dataclass(frozen=True)
class SetConfigMode:
    """`=CONFIG,1` (enter configuration mode) or `=CONFIG,0` (leave it, resume normal output)."""

    enabled: bool


@dataclass(frozen=True)
class SetDataRate:
    """`=DR,n`: frames per second."""

    rate_hz: int


@dataclass(frozen=True)
class SetRotationFormat:
    """`=ROTFMT,RATE|DELTA`."""

    rotation_format: RotationFormat


@dataclass(frozen=True)
class SetTemperatureUnits:
    """`=TEMPUNITS,C|F`."""

    units: TemperatureUnits


@dataclass(frozen=True)
class SetBaud:
    """`=BAUD,n`: line rate in bit/s."""

    baud: int


@dataclass(frozen=True)
class QueryBit:
    """`?BIT`: run and report the built-in test."""


class Setting(enum.Enum):
    CONFIG = "CONFIG"
    DR = "DR"
    ROTFMT = "ROTFMT"
    TEMPUNITS = "TEMPUNITS"
    BAUD = "BAUD"


@dataclass(frozen=True)
class QuerySetting:
    """`?DR`, `?ROTFMT`, …: report the current value of one setting."""

    setting: Setting


Command = (
    SetConfigMode
    | SetDataRate
    | SetRotationFormat
    | SetTemperatureUnits
    | SetBaud
    | QueryBit
    | QuerySetting
)


def _parse_int(name: str, text: str) -> int:
    # ASCII digits only: int() also takes "1_000" (and, from a str, other scripts' digits),
    # which a unit refuses
    if not _INT_RE.fullmatch(text):
        raise CommandError(f"{name} takes a whole number, got {text!r}")
    return int(text, 10)


_INT_RE = re.compile(r"[+-]?[0-9]+")


def _one_arg(name: str, args: list[str], usage: str) -> str:
    if len(args) != 1 or not args[0]:
        raise CommandError(f"{name} takes exactly one argument: {usage}")
    return args[0]


def parse_command(line: str | bytes) -> Command:
    """Parse one command line (terminator optional, case-insensitive). Raises CommandError."""
    if isinstance(line, bytes | bytearray):
        try:
            line = bytes(line).decode("ascii")
        except UnicodeDecodeError:
            raise CommandError("command line is not ASCII") from None
    if not line.isascii():  # a str line too: "=conﬁg,1" (U+FB01) upper-cases to =CONFIG,1
        raise CommandError("command line is not ASCII")
    text = line.strip("\r\n").strip()
    if not text:
        raise CommandError("empty command line")
    if len(text) > MAX_LINE_LEN:
        raise CommandError(f"command line longer than {MAX_LINE_LEN} characters")
    if not text.isprintable():
        raise CommandError(f"command line has non-printable characters: {text!r}")
    upper = text.upper()
    if upper.startswith("?"):
        name = upper[1:]
        if name == "BIT":
            return QueryBit()
        try:
            return QuerySetting(Setting(name))
        except ValueError:
            known = ", ".join(["?BIT", *(f"?{s.value}" for s in Setting)])
            raise CommandError(f"unknown query {text!r}; known: {known}") from None
    if not upper.startswith("="):
        raise CommandError(f"a command starts with '=' (set) or '?' (query), got {text!r}")
    name, *args = upper[1:].split(",")
    args = [a.strip() for a in args]
    if name == "CONFIG":
        arg = _one_arg("=CONFIG", args, "=CONFIG,1 or =CONFIG,0")
        if arg not in ("0", "1"):
            raise CommandError(f"=CONFIG takes 1 or 0, got {arg!r}")
        return SetConfigMode(arg == "1")
    if name == "DR":
        rate = _parse_int("=DR", _one_arg("=DR", args, "=DR,<Hz>"))
        if not MIN_DATA_RATE_HZ <= rate <= MAX_DATA_RATE_HZ:
            raise CommandError(f"=DR must be {MIN_DATA_RATE_HZ}..{MAX_DATA_RATE_HZ} Hz, got {rate}")
        return SetDataRate(rate)
    if name == "ROTFMT":
        arg = _one_arg("=ROTFMT", args, "=ROTFMT,RATE or =ROTFMT,DELTA")
        try:
            return SetRotationFormat(RotationFormat(arg))
        except ValueError:
            raise CommandError(f"=ROTFMT takes RATE or DELTA, got {arg!r}") from None
    if name == "TEMPUNITS":
        arg = _one_arg("=TEMPUNITS", args, "=TEMPUNITS,C or =TEMPUNITS,F")
        try:
            return SetTemperatureUnits(TemperatureUnits(arg))
        except ValueError:
            raise CommandError(f"=TEMPUNITS takes C or F, got {arg!r}") from None
    if name == "BAUD":
        baud = _parse_int("=BAUD", _one_arg("=BAUD", args, "=BAUD,<bit/s>"))
        if baud not in SUPPORTED_BAUDS:
            raise CommandError(f"=BAUD must be one of {', '.join(map(str, SUPPORTED_BAUDS))}")
        return SetBaud(baud)
    known = "=CONFIG, =DR, =ROTFMT, =TEMPUNITS, =BAUD, ?BIT, " + ", ".join(
        f"?{s.value}" for s in Setting
    )
    raise CommandError(f"unknown command {text!r}; known: {known}")


def format_command(command: Command) -> bytes:
    """The wire bytes of `command`, CR LF terminated (what a board sends to the unit)."""
    match command:
        case SetConfigMode(enabled):
            text = f"=CONFIG,{int(enabled)}"
        case SetDataRate(rate):
            text = f"=DR,{rate}"
        case SetRotationFormat(fmt):
            text = f"=ROTFMT,{fmt.value}"
        case SetTemperatureUnits(units):
            text = f"=TEMPUNITS,{units.value}"
        case SetBaud(baud):
            text = f"=BAUD,{baud}"
        case QueryBit():
            text = "?BIT"
        case QuerySetting(setting):
            text = f"?{setting.value}"
        case _:
            raise TypeError(f"not a KVH command: {command!r}")
    return text.encode("ascii") + b"\r\n"


def check_rate_fits_line(rate_hz: int, baud: int) -> None:
    """Raise CommandError when `rate_hz` frames per second do not fit an 8N1 line at `baud`."""
    limit = max_data_rate_hz(baud)
    if rate_hz > limit:
        raise CommandError(
            f"{rate_hz} Hz needs {rate_hz * 360} bit/s; {baud} baud carries at most "
            f"{int(limit)} frames/s (36 bytes × 10 bits each)"
        )


class LineSplitter:
    """Splits a command byte stream into lines, bounded so garbage cannot grow memory."""

    def __init__(self, max_line_len: int = MAX_LINE_LEN) -> None:
        self._max = max_line_len
        self._buf = bytearray()
        self._overlong = False
        self.overlong_lines = 0

    def feed(self, data: bytes) -> list[bytes]:
        """Complete lines (without terminator, empty ones dropped) found in this chunk."""
        lines: list[bytes] = []
        for byte in data:
            if byte in (0x0D, 0x0A):
                if self._buf and not self._overlong:
                    lines.append(bytes(self._buf))
                self._buf.clear()
                self._overlong = False
            elif not self._overlong:
                self._buf.append(byte)
                if len(self._buf) > self._max:
                    self._overlong = True
                    self.overlong_lines += 1
                    self._buf.clear()
        return lines
