"""Parse one line of ``candump`` output (can-utils) into a classic CAN frame. Pure, no I/O.

Accepted forms, optionally preceded by a ``(seconds.micro)`` timestamp:

* default: ``can0  02E   [8]  00 00 00 3F 00 00 00 00``; a remote frame is
  ``can0  02E   [8]  remote request`` (or ``R``); ``candump -x`` columns ``RX - -`` are skipped
  and a ``candump -a`` ASCII column (``'...'``) is ignored;
* log (``candump -l`` / ``-L``): ``can0 02E#0000003F00000000``, ``can0 02E#R`` or ``02E#R8`` for
  a remote frame; a trailing direction flag (``R`` / ``T``) is ignored.

Three hex digits mean an 11-bit id, eight a 29-bit id. CAN FD (``##`` or a two-digit ``[nn]``
length) is not classic CAN and is reported as an error.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

_TIMESTAMP = re.compile(r"\(\s*([0-9]+(?:\.[0-9]+)?)\s*\)")
_ID = re.compile(r"[0-9A-Fa-f]{3}|[0-9A-Fa-f]{8}")
_DLC = re.compile(r"\[([0-9])\]")
_BYTE = re.compile(r"[0-9A-Fa-f]{2}")
_HEX_PAIRS = re.compile(r"(?:[0-9A-Fa-f]{2})*")
_MAX_EXTENDED_ID = 0x1FFFFFFF


@dataclass(frozen=True, slots=True)
class CandumpFrame:
    """One frame read from a candump line; attribute names match ``can.Message``."""

    interface: str
    arbitration_id: int
    data: bytes
    is_extended_id: bool = False
    is_remote_frame: bool = False
    dlc: int = 0
    timestamp: float | None = None


@dataclass(frozen=True, slots=True)
class CandumpParseError:
    """A line that is not candump output, with why."""

    reason: str
    text: str


def _parse_id(token: str) -> tuple[int, bool] | str:
    if not _ID.fullmatch(token):
        return f"bad CAN id {token!r} (3 hex digits for 11-bit, 8 for 29-bit)"
    value = int(token, 16)
    extended = len(token) == 8
    if extended and value > _MAX_EXTENDED_ID:
        return f"CAN id {token} does not fit 29 bits"
    if not extended and value > 0x7FF:
        return f"CAN id {token} does not fit 11 bits"
    return value, extended


def parse_candump_line(line: str) -> CandumpFrame | CandumpParseError | None:
    """The frame on ``line``, a :class:`CandumpParseError`, or None for a blank line."""
    text = line.strip()
    if not text:
        return None
    tokens = text.split()
    timestamp: float | None = None
    if tokens[0].startswith("("):
        match = _TIMESTAMP.match(text)
        if match is None:
            return CandumpParseError("bad timestamp (expected '(seconds.fraction)')", line)
        timestamp = float(match.group(1))
        if timestamp == math.inf:  # 309 digits or more
            return CandumpParseError("timestamp out of the float range", line)
        tokens = text[match.end() :].split()
    if not tokens:
        return CandumpParseError("timestamp without a frame", line)
    interface, rest = tokens[0], tokens[1:]
    if not rest:
        return CandumpParseError("no frame after the interface name", line)
    if "#" in rest[0]:
        return _parse_log(interface, rest, timestamp, line)
    return _parse_default(interface, rest, timestamp, line)


def _parse_log(
    interface: str, rest: list[str], timestamp: float | None, line: str
) -> CandumpFrame | CandumpParseError:
    if len(rest) > 2 or (len(rest) == 2 and rest[1] not in ("R", "T")):
        return CandumpParseError(f"unexpected text after the frame: {' '.join(rest[1:])!r}", line)
    frame = rest[0]
    if "##" in frame:
        return CandumpParseError("CAN FD frame (##): only classic CAN is supported", line)
    id_text, _, payload = frame.partition("#")
    parsed = _parse_id(id_text)
    if isinstance(parsed, str):
        return CandumpParseError(parsed, line)
    arbitration_id, extended = parsed
    if payload[:1] in ("R", "r"):
        dlc_text = payload[1:]
        if dlc_text == "":
            dlc = 0
        elif len(dlc_text) == 1 and "0" <= dlc_text <= "8":
            dlc = int(dlc_text)
        else:
            return CandumpParseError(f"bad remote-frame length {dlc_text!r}", line)
        return CandumpFrame(interface, arbitration_id, b"", extended, True, dlc, timestamp)
    hex_text = payload.replace(".", "")
    if not _HEX_PAIRS.fullmatch(hex_text):
        return CandumpParseError(f"bad data {payload!r} (pairs of hex digits expected)", line)
    data = bytes.fromhex(hex_text)
    if len(data) > 8:
        return CandumpParseError(f"{len(data)} data bytes: classic CAN carries at most 8", line)
    return CandumpFrame(interface, arbitration_id, data, extended, False, len(data), timestamp)


def _parse_default(
    interface: str, rest: list[str], timestamp: float | None, line: str
) -> CandumpFrame | CandumpParseError:
    if len(rest) >= 3 and rest[0] in ("RX", "TX"):
        rest = rest[3:]
    if len(rest) < 2:
        return CandumpParseError("expected '<id> [<dlc>] <data>'", line)
    parsed = _parse_id(rest[0])
    if isinstance(parsed, str):
        return CandumpParseError(parsed, line)
    arbitration_id, extended = parsed
    dlc_match = _DLC.fullmatch(rest[1])
    if dlc_match is None:
        if re.fullmatch(r"\[[0-9][0-9]\]", rest[1]):
            return CandumpParseError("CAN FD length [nn]: only classic CAN is supported", line)
        return CandumpParseError(f"bad length {rest[1]!r} (expected '[0]'..'[8]')", line)
    dlc = int(dlc_match.group(1))
    if dlc > 8:
        return CandumpParseError(f"length [{dlc}]: classic CAN carries at most 8 bytes", line)
    body = rest[2:]
    ascii_start = next((i for i, token in enumerate(body) if token.startswith("'")), None)
    if ascii_start is not None:
        body = body[:ascii_start]
    if body in (["remote", "request"], ["R"]):
        return CandumpFrame(interface, arbitration_id, b"", extended, True, dlc, timestamp)
    if len(body) != dlc or not all(_BYTE.fullmatch(token) for token in body):
        return CandumpParseError(
            f"length [{dlc}] but data is {' '.join(body)!r} (expected {dlc} hex bytes)", line
        )
    data = bytes(int(token, 16) for token in body)
    return CandumpFrame(interface, arbitration_id, data, extended, False, dlc, timestamp)
