"""The Zenoh key space: the one place that knows every key under ``losbench/<bench_id>/``.

Keys (``<id>`` is the bench id):

- ``losbench/<id>/telemetry``       batched samples (publication, `TelemetryBatch`)
- ``losbench/<id>/events``          events (publication, `Event`)
- ``losbench/<id>/status``          the bench's status (queryable, `Status`)
- ``losbench/<id>/control/<verb>``  commands (queryables, `ControlRequest` → `ControlReply`)
- ``losbench/<id>/alive``           liveliness token, present while the bench service runs

Pure string handling: no Zenoh import, no I/O.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum
from typing import NamedTuple

ROOT = "losbench"
"""First chunk of every key of the bench service."""

BENCH_ID_MAX_LEN = 64

BENCH_ID_PATTERN = rf"^[A-Za-z0-9][A-Za-z0-9._-]{{0,{BENCH_ID_MAX_LEN - 1}}}$"
"""ECMA-262 / JSON Schema form of a valid bench id (used in the exported JSON Schemas)."""

_BENCH_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_ALLOWED_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._-")
_ZENOH_SPECIAL = "*$#?"

CONTROL_VERBS: tuple[str, ...] = ("run", "abort", "fault", "result")
"""Verbs of the ``control/<verb>`` queryables: run a scenario, abort the run, inject a fault,
fetch a run's result."""

ANY_BENCH_ALIVE = f"{ROOT}/*/alive"
"""Liveliness key expression matching every bench, for discovery."""

ANY_BENCH_STATUS = f"{ROOT}/*/status"
"""Key expression to query the status of every bench at once."""


class Channel(StrEnum):
    """Second-level chunk under ``losbench/<bench_id>/``."""

    TELEMETRY = "telemetry"
    EVENTS = "events"
    STATUS = "status"
    CONTROL = "control"
    ALIVE = "alive"


class ParsedKey(NamedTuple):
    """A concrete key split into its parts; ``verb`` is set only for the ``control`` channel."""

    bench_id: str
    channel: Channel
    verb: str | None


def validate_bench_id(bench_id: str) -> str:
    """Return ``bench_id`` if it can be one Zenoh key chunk of the key space, else raise ValueError.

    A bench id is 1 to 64 ASCII letters, digits, ``-``, ``_`` or ``.``, starting with a letter or
    a digit, so that it is a single chunk with no Zenoh wildcard or special character in it.
    """
    if not isinstance(bench_id, str):
        raise ValueError(f"bench id must be a string, not {type(bench_id).__name__}")
    if not bench_id:
        raise ValueError("bench id is empty")
    if "/" in bench_id:
        raise ValueError(
            f"bench id {bench_id!r} contains '/': a bench id must be a single Zenoh key chunk"
        )
    for ch in _ZENOH_SPECIAL:
        if ch in bench_id:
            raise ValueError(
                f"bench id {bench_id!r} contains {ch!r}, a Zenoh special character "
                f"(none of {' '.join(_ZENOH_SPECIAL)} may appear in a bench id)"
            )
    if len(bench_id) > BENCH_ID_MAX_LEN:
        raise ValueError(
            f"bench id {bench_id[:16]!r}... is {len(bench_id)} characters long; "
            f"at most {BENCH_ID_MAX_LEN} are allowed"
        )
    bad = sorted({c for c in bench_id if c not in _ALLOWED_CHARS})
    if bad:
        raise ValueError(
            f"bench id {bench_id!r} contains {', '.join(repr(c) for c in bad)}; "
            "only ASCII letters, digits, '-', '_' and '.' are allowed"
        )
    if not _BENCH_ID_RE.fullmatch(bench_id):
        raise ValueError(f"bench id {bench_id!r} must start with an ASCII letter or a digit")
    return bench_id


def validate_verb(verb: str) -> str:
    """Return ``verb`` if it is one of `CONTROL_VERBS`, else raise ValueError."""
    if verb not in CONTROL_VERBS:
        raise ValueError(
            f"unknown control verb {verb!r}; expected one of {', '.join(CONTROL_VERBS)}"
        )
    return verb


@dataclass(frozen=True)
class KeySpace:
    """The keys of one bench. Construction validates the bench id."""

    bench_id: str

    def __post_init__(self) -> None:
        validate_bench_id(self.bench_id)

    @property
    def prefix(self) -> str:
        """``losbench/<bench_id>``: the bench's own subtree (no trailing slash)."""
        return f"{ROOT}/{self.bench_id}"

    @property
    def telemetry(self) -> str:
        return f"{self.prefix}/{Channel.TELEMETRY}"

    @property
    def events(self) -> str:
        return f"{self.prefix}/{Channel.EVENTS}"

    @property
    def status(self) -> str:
        return f"{self.prefix}/{Channel.STATUS}"

    @property
    def alive(self) -> str:
        return f"{self.prefix}/{Channel.ALIVE}"

    def control(self, verb: str) -> str:
        """Key of the queryable for ``verb`` (one of `CONTROL_VERBS`)."""
        return f"{self.prefix}/{Channel.CONTROL}/{validate_verb(verb)}"

    @property
    def control_any(self) -> str:
        """Key expression matching every control queryable of this bench."""
        return f"{self.prefix}/{Channel.CONTROL}/*"

    @property
    def all(self) -> str:
        """Key expression matching everything this bench publishes or serves."""
        return f"{self.prefix}/**"


def parse_key(key: str) -> ParsedKey:
    """Split a concrete key of the bench key space, e.g. a received sample's key.

    Raises ValueError, saying what is wrong, for keys outside the space, with wildcards, with an
    invalid bench id, an unknown channel or verb, or extra chunks. Accepts anything whose ``str()``
    is the key (a Zenoh ``KeyExpr``, for instance).
    """
    key = key if isinstance(key, str) else str(key)
    if any(ch in key for ch in _ZENOH_SPECIAL):
        raise ValueError(
            f"key {key!r} contains a Zenoh special character ({' '.join(_ZENOH_SPECIAL)}): "
            "it is a key expression, not a concrete key"
        )
    parts = key.split("/")
    if parts[0] != ROOT:
        raise ValueError(
            f"key {key!r} is outside the losbench key space: it must start with '{ROOT}/'"
        )
    if len(parts) < 3:
        raise ValueError(f"key {key!r} is too short: expected {ROOT}/<bench_id>/<channel>[/<verb>]")
    if any(not p for p in parts):
        raise ValueError(f"key {key!r} has an empty chunk (a leading, trailing or double '/')")
    try:
        bench_id = validate_bench_id(parts[1])
    except ValueError as exc:
        raise ValueError(f"key {key!r}: {exc}") from None
    try:
        channel = Channel(parts[2])
    except ValueError:
        raise ValueError(
            f"key {key!r}: unknown channel {parts[2]!r}; expected one of "
            f"{', '.join(c.value for c in Channel)}"
        ) from None
    rest = parts[3:]
    if channel is Channel.CONTROL:
        if not rest:
            raise ValueError(
                f"key {key!r}: the control channel needs a verb "
                f"({', '.join(CONTROL_VERBS)}): {ROOT}/<bench_id>/control/<verb>"
            )
        if len(rest) > 1:
            raise ValueError(
                f"key {key!r}: extra chunks after the verb: {ROOT}/<bench_id>/control/<verb>"
            )
        try:
            verb = validate_verb(rest[0])
        except ValueError as exc:
            raise ValueError(f"key {key!r}: {exc}") from None
        return ParsedKey(bench_id, channel, verb)
    if rest:
        raise ValueError(
            f"key {key!r}: extra chunks after the channel {channel.value!r}: "
            f"expected {ROOT}/<bench_id>/{channel.value}"
        )
    return ParsedKey(bench_id, channel, None)
