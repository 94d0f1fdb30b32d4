"""losbench project CAN messages: navigation unit → board, board ↔ bench. Typed, in SI units.

The wire layout lives in ``losbench_project.dbc`` and is read by cantools; this module binds each
DBC message to a frozen dataclass, checks values, and merges the project messages with ODrive
CANSimple (``odrive_cansimple.dbc``, :mod:`protocols.cansimple`) behind one entry point,
:func:`decode_any`. No I/O.

Classic CAN, 11-bit ids in 0x100–0x1FF (ODrive nodes 0..7 use 0x000–0x0FF, so the project ids
cannot clash with them and always lose arbitration to drive traffic), little-endian, IEEE-754
float32, every message exactly 8 bytes, no remote frames. Bytes are offsets from 0.

=====  =================  ===========  ==========================================================
id     message            sender       layout (bytes)
=====  =================  ===========  ==========================================================
0x100  Board_Control      Bench        0 action u8 (1 CLEAR_FAULTS, 2 REARM, 3 GO_SAFE);
                                       1 action XOR 0xFF; 2 sequence u8; 3 reserved = 0;
                                       4–7 key u32 = 0x42534F4C ("LOSB" on the wire)
0x110  Board_Command      Bench        0 mode u8 (BoardMode); 1 axis u8 (0 OA, 1 OE, 2 IE, 3 IA);
                                       2 counter u8; 3 reserved = 0; 4–7 set point f32 [rad]
0x111  Board_Los_Command  Bench        0–3 LOS pitch f32 [rad]; 4–7 LOS yaw f32 [rad]
0x120  Nav_Attitude_A     NavUnit      0–3 roll f32 [rad]; 4–7 pitch f32 [rad]
0x121  Nav_Attitude_B     NavUnit      0–3 yaw f32 [rad]; 4 sample counter u8; 5 NavFlags u8;
                                       6–7 sample time u16 [µs mod 65536]
0x122  Nav_Rate_A         NavUnit      0–3 rate x f32 [rad/s]; 4–7 rate y f32 [rad/s]
0x123  Nav_Rate_B         NavUnit      0–3 rate z f32 [rad/s]; 4–7 as Nav_Attitude_B
0x130  Board_Status       Board        0 bits 0–3 BoardState, bits 4–7 BoardMode; 1 counter u8;
                                       2–3 BoardFault u16; 4–5 last cycle u16 [µs];
                                       6–7 max cycle since the previous status u16 [µs]
=====  =================  ===========  ==========================================================

Navigation: the base attitude is ZYX Euler (yaw, then pitch, then roll) from the inertial frame
to the base, roll and yaw within ±π, pitch within ±π/2; the rates are the base angular velocity
in the base frame, within ±100 rad/s. Resolution: float32 throughout, as the ODrive messages and
a board's FPU use — spacing 2⁻²² rad ≈ 0.24 µrad at |angle| near π (rounding ≤ 0.12 µrad) and
finer towards zero (7.5 nrad at 0.1 rad), 0.95 µrad/s at 10 rad/s, with no scale factor to agree
on or convert (an int32 at 1 nrad/LSB would not even span ±π). Six float32 need three frames and
a counter needs a fourth, so a sample is four frames: A frames carry two floats, B frames one
float and the sample's 4-byte tag (counter, flags, sample time), identical in Nav_Attitude_B and
Nav_Rate_B. A board pairs an A with the next B of its group (the unit sends A right before B,
and A's lower id also wins arbitration), drops a B with no A since the previous B, and joins the
attitude and rate halves on equal tags; :class:`NavAssembler` is that rule.

Commands: every float of Board_Command and Board_Los_Command must be finite and within its range
(set point ±π, LOS pitch ±π/2, LOS yaw ±π); reserved bytes must be 0. Board_Control is accepted
only with its key and check byte, so an all-zero, stray or corrupted frame does nothing; a board
acts on REARM / CLEAR_FAULTS once per sequence value (board state, not checked here).

``decode`` / ``decode_any`` never raise on wire data: a frame yields a typed message or a
:class:`protocols.cansimple.DecodeError` whose :class:`~protocols.cansimple.DecodeErrorReason` is
``WRONG_DLC`` (not exactly 8 bytes), ``REMOTE_NOT_ALLOWED``, ``NON_FINITE`` (NaN/inf in any float),
``BAD_VALUE`` (an unknown enumeration value, a value out of range, a bad key, check byte or
reserved byte) or ``UNKNOWN_ID``. Fault and nav flags pass unknown bits through (a newer
firmware's fault stays visible). ``encode`` raises ``ValueError`` naming the field.
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from dataclasses import fields as dataclass_fields
from enum import IntEnum, IntFlag
from pathlib import Path
from typing import Any

import cantools
from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage

from protocols.busload import BusMessage
from protocols.cansimple import (
    CODEC,
    CanDecodeCounters,
    CanSimpleCodec,
    DecodeError,
    DecodeErrorReason,
    DecodeResult,
    EncodableMessage,
    Frame,
    FrameLike,
    load_database,
)

PROJECT_DBC_PATH: Path = Path(__file__).with_name("losbench_project.dbc")
"""The packaged project DBC (merge it with the ODrive one via :func:`project_codec`)."""

PROJECT_ID_RANGE = range(0x100, 0x200)
"""Standard ids reserved for project messages (clear of ODrive nodes 0..7)."""

FRAME_LENGTH = 8
"""Every project message is exactly 8 bytes."""

CONTROL_KEY = 0x42534F4C
"""Board_Control key: the bytes ``b"LOSB"`` read as a little-endian u32."""

MAX_BASE_RATE_RAD_S = 100.0
"""Largest base angular rate a Nav_Rate frame may carry [rad/s]."""

HALF_PI = math.pi / 2.0
_F32_MAX = 3.4028234663852886e38


class MessageId(IntEnum):
    """Arbitration ids of the project messages (lower id = higher priority)."""

    BOARD_CONTROL = 0x100
    BOARD_COMMAND = 0x110
    BOARD_LOS_COMMAND = 0x111
    NAV_ATTITUDE_A = 0x120
    NAV_ATTITUDE_B = 0x121
    NAV_RATE_A = 0x122
    NAV_RATE_B = 0x123
    BOARD_STATUS = 0x130


class BoardState(IntEnum):
    """Board state machine (Board_Status bits 0–3)."""

    BOOT = 0
    CONFIG_GYRO = 1
    ARMING = 2
    RUNNING = 3
    FAULT = 4
    SAFE_IDLE = 5


class BoardMode(IntEnum):
    """Operating mode (Board_Command byte 0, Board_Status bits 4–7)."""

    IDLE = 0
    """Drives idle."""
    HOLD = 1
    """Stabilize the LOS at zero in the inertial frame."""
    STEP = 2
    """One axis to a joint angle (Board_Command axis and set point); the others hold."""
    FOLLOW = 3
    """Stabilize the LOS at the latest Board_Los_Command."""
    POSITION = 4
    """The thesis's scheme: per-axis position loops, set points from the base attitude."""


class GimbalAxis(IntEnum):
    """Gimbal axis, base outwards (Board_Command byte 1); equals the ODrive node id."""

    OA = 0
    OE = 1
    IE = 2
    IA = 3


class BoardFault(IntFlag):
    """Active board faults (Board_Status bytes 2–3); bits 12–15 reserved."""

    GYRO_TIMEOUT = 0x0001
    """No gyro frame within the timeout."""
    GYRO_CRC = 0x0002
    """Gyro frames with a bad CRC."""
    GYRO_INVALID = 0x0004
    """Gyro frames flagged invalid by the gyro."""
    DRIVE_ERROR = 0x0008
    """A drive reports an axis error."""
    DRIVE_IDLE = 0x0010
    """A drive left closed-loop control unasked."""
    HEARTBEAT_LOST = 0x0020
    """A drive heartbeat is missing."""
    NAV_TIMEOUT = 0x0040
    """No complete navigation sample within the timeout."""
    COMMAND_INVALID = 0x0080
    """A command frame was rejected."""
    OVERRUN = 0x0100
    """A control cycle overran its period."""
    ENCODER_TIMEOUT = 0x0200
    """Encoder estimates missing from a drive."""
    NAV_INVALID = 0x0400
    """Navigation samples flagged invalid, or halves that do not pair."""
    CAN_ERROR = 0x0800
    """CAN controller error passive, bus off or transmit overflow."""


NO_FAULTS = BoardFault(0)


class ControlAction(IntEnum):
    """Board_Control action (byte 0); 0 is deliberately not an action."""

    CLEAR_FAULTS = 1
    REARM = 2
    GO_SAFE = 3


class NavFlags(IntFlag):
    """Navigation sample flags (byte 5 of Nav_Attitude_B and Nav_Rate_B); bits 3–6 reserved."""

    ATTITUDE_VALID = 0x01
    RATES_VALID = 0x02
    DEGRADED = 0x04
    """The unit reports reduced accuracy (coasting, alignment)."""
    SIMULATED = 0x80
    """The sample comes from the bench's navigation model, not a real unit."""


# --- typed messages ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class NavAttitudeA:
    """Nav_Attitude_A (0x120), NavUnit → Board: base roll and pitch [rad], ZYX inertial → base."""

    roll_rad: float
    pitch_rad: float


@dataclass(frozen=True, slots=True)
class NavAttitudeB:
    """Nav_Attitude_B (0x121), NavUnit → Board: base yaw [rad] and the sample's tag."""

    yaw_rad: float
    counter: int
    flags: NavFlags = NavFlags.ATTITUDE_VALID | NavFlags.RATES_VALID
    sample_time_us: int = 0
    """Sample instant on the nav unit's clock [µs mod 65536]."""


@dataclass(frozen=True, slots=True)
class NavRateA:
    """Nav_Rate_A (0x122), NavUnit → Board: base angular rate about base x and y [rad/s]."""

    rate_x_rad_s: float
    rate_y_rad_s: float


@dataclass(frozen=True, slots=True)
class NavRateB:
    """Nav_Rate_B (0x123), NavUnit → Board: base rate about base z [rad/s] and the sample's tag."""

    rate_z_rad_s: float
    counter: int
    flags: NavFlags = NavFlags.ATTITUDE_VALID | NavFlags.RATES_VALID
    sample_time_us: int = 0
    """Sample instant on the nav unit's clock [µs mod 65536]."""


@dataclass(frozen=True, slots=True)
class BoardStatus:
    """Board_Status (0x130), Board → Bench: state, mode, faults, counter, loop timing [µs]."""

    state: BoardState
    mode: BoardMode
    counter: int
    faults: BoardFault = NO_FAULTS
    cycle_time_us: int = 0
    """Duration of the last control cycle [µs], saturating at 65535."""
    cycle_time_max_us: int = 0
    """Longest control cycle since the previous Board_Status [µs], saturating at 65535."""

    @property
    def cycle_time_s(self) -> float:
        """Last cycle time [s]."""
        return self.cycle_time_us * 1e-6

    @property
    def cycle_time_max_s(self) -> float:
        """Longest cycle time since the previous status [s]."""
        return self.cycle_time_max_us * 1e-6


@dataclass(frozen=True, slots=True)
class BoardCommand:
    """Board_Command (0x110), Bench → Board: mode; for STEP an axis and a joint angle [rad]."""

    mode: BoardMode
    axis: GimbalAxis = GimbalAxis.OA
    setpoint_rad: float = 0.0
    counter: int = 0


@dataclass(frozen=True, slots=True)
class BoardLosCommand:
    """Board_Los_Command (0x111), Bench → Board: LOS pitch and yaw command [rad], inertial."""

    los_pitch_rad: float
    los_yaw_rad: float


@dataclass(frozen=True, slots=True)
class BoardControl:
    """Board_Control (0x100), Bench → Board: an action; key and check byte are added on encode."""

    action: ControlAction
    sequence: int = 0


ProjectMessage = (
    NavAttitudeA
    | NavAttitudeB
    | NavRateA
    | NavRateB
    | BoardStatus
    | BoardCommand
    | BoardLosCommand
    | BoardControl
)
ProjectDecodeResult = ProjectMessage | DecodeError
AnyDecodeResult = ProjectMessage | DecodeResult
"""What :func:`decode_any` returns: a project message, an ODrive message, or an error."""


# --- navigation samples -----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class NavSample:
    """One navigation sample: base attitude [rad], base-frame rates [rad/s] and its tag."""

    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    rate_x_rad_s: float
    rate_y_rad_s: float
    rate_z_rad_s: float
    counter: int
    flags: NavFlags = NavFlags.ATTITUDE_VALID | NavFlags.RATES_VALID
    sample_time_us: int = 0


def nav_messages(sample: NavSample) -> tuple[NavAttitudeA, NavAttitudeB, NavRateA, NavRateB]:
    """The four frames of a sample, in the order a navigation unit sends them."""
    tag = (sample.counter, sample.flags, sample.sample_time_us)
    return (
        NavAttitudeA(sample.roll_rad, sample.pitch_rad),
        NavAttitudeB(sample.yaw_rad, *tag),
        NavRateA(sample.rate_x_rad_s, sample.rate_y_rad_s),
        NavRateB(sample.rate_z_rad_s, *tag),
    )


@dataclass
class NavAssembler:
    """Pairs Nav frames into :class:`NavSample` s (pure state, no I/O).

    An A frame waits for the next B of its group; a B with no A since the previous B is dropped,
    and an A replaced by a newer A is dropped. A completed half waits for the other half with
    the same tag (counter, flags, sample time); a half replaced by a newer one is dropped.
    ``missed`` counts counter values skipped between consecutive completed samples.
    """

    complete: int = 0
    dropped: int = 0
    missed: int = 0
    _att_a: NavAttitudeA | None = field(default=None, repr=False)
    _rate_a: NavRateA | None = field(default=None, repr=False)
    _att: tuple[NavAttitudeA, NavAttitudeB] | None = field(default=None, repr=False)
    _rate: tuple[NavRateA, NavRateB] | None = field(default=None, repr=False)
    _last_counter: int | None = field(default=None, repr=False)

    def feed(self, msg: object) -> NavSample | None:
        """Take one decoded message (others are ignored); the sample it completes, or None."""
        if isinstance(msg, NavAttitudeA):
            self.dropped += self._att_a is not None
            self._att_a = msg
        elif isinstance(msg, NavRateA):
            self.dropped += self._rate_a is not None
            self._rate_a = msg
        elif isinstance(msg, NavAttitudeB):
            if self._att_a is None:
                self.dropped += 1
                return None
            self.dropped += self._att is not None
            self._att, self._att_a = (self._att_a, msg), None
            return self._join(attitude_completed=True)
        elif isinstance(msg, NavRateB):
            if self._rate_a is None:
                self.dropped += 1
                return None
            self.dropped += self._rate is not None
            self._rate, self._rate_a = (self._rate_a, msg), None
            return self._join(attitude_completed=False)
        return None

    def _join(self, attitude_completed: bool) -> NavSample | None:
        if self._att is None or self._rate is None:
            return None
        (aa, ab), (ra, rb) = self._att, self._rate
        tag = (ab.counter, int(ab.flags), ab.sample_time_us)
        if tag != (rb.counter, int(rb.flags), rb.sample_time_us):
            # keep the half that just completed; the other one lost its partner
            self.dropped += 1
            if attitude_completed:
                self._rate = None
            else:
                self._att = None
            return None
        self._att = self._rate = None
        if self._last_counter is not None:
            self.missed += (ab.counter - self._last_counter - 1) % 256
        self._last_counter = ab.counter
        self.complete += 1
        return NavSample(
            aa.roll_rad,
            aa.pitch_rad,
            ab.yaw_rad,
            ra.rate_x_rad_s,
            ra.rate_y_rad_s,
            rb.rate_z_rad_s,
            ab.counter,
            ab.flags,
            ab.sample_time_us,
        )


# --- bindings: dataclass field <-> DBC signal -------------------------------------------------


class _Kind(IntEnum):
    F32 = 1
    UINT = 2
    ENUM = 3
    FLAGS = 4


@dataclass(frozen=True, slots=True)
class _Field:
    attr: str
    signal: str
    kind: _Kind
    enum: type[IntEnum] | type[IntFlag] | None = None
    limit: float | None = None
    """F32 only: |x| must not exceed the float32 nearest above ``limit`` (and x be finite)."""


@dataclass(frozen=True, slots=True)
class _Binding:
    message_id: MessageId
    name: str
    cls: type
    fields: tuple[_Field, ...]
    constants: tuple[tuple[str, int], ...] = ()
    """Signals with one allowed value (reserved bytes, the key)."""
    check_of: tuple[str, str] | None = None
    """(check signal, signal): the check signal holds ``signal XOR 0xFF``."""


_TAG_FIELDS = (
    _Field("counter", "Nav_Counter", _Kind.UINT),
    _Field("flags", "Nav_Flags", _Kind.FLAGS, NavFlags),
    _Field("sample_time_us", "Nav_Sample_Time", _Kind.UINT),
)

_BINDINGS: tuple[_Binding, ...] = (
    _Binding(
        MessageId.BOARD_CONTROL,
        "Board_Control",
        BoardControl,
        (
            _Field("action", "Control_Action", _Kind.ENUM, ControlAction),
            _Field("sequence", "Control_Sequence", _Kind.UINT),
        ),
        constants=(("Control_Reserved", 0), ("Control_Key", CONTROL_KEY)),
        check_of=("Control_Action_Check", "Control_Action"),
    ),
    _Binding(
        MessageId.BOARD_COMMAND,
        "Board_Command",
        BoardCommand,
        (
            _Field("mode", "Command_Mode", _Kind.ENUM, BoardMode),
            _Field("axis", "Command_Axis", _Kind.ENUM, GimbalAxis),
            _Field("setpoint_rad", "Setpoint", _Kind.F32, limit=math.pi),
            _Field("counter", "Command_Counter", _Kind.UINT),
        ),
        constants=(("Command_Reserved", 0),),
    ),
    _Binding(
        MessageId.BOARD_LOS_COMMAND,
        "Board_Los_Command",
        BoardLosCommand,
        (
            _Field("los_pitch_rad", "Los_Pitch", _Kind.F32, limit=HALF_PI),
            _Field("los_yaw_rad", "Los_Yaw", _Kind.F32, limit=math.pi),
        ),
    ),
    _Binding(
        MessageId.NAV_ATTITUDE_A,
        "Nav_Attitude_A",
        NavAttitudeA,
        (
            _Field("roll_rad", "Roll", _Kind.F32, limit=math.pi),
            _Field("pitch_rad", "Pitch", _Kind.F32, limit=HALF_PI),
        ),
    ),
    _Binding(
        MessageId.NAV_ATTITUDE_B,
        "Nav_Attitude_B",
        NavAttitudeB,
        (_Field("yaw_rad", "Yaw", _Kind.F32, limit=math.pi), *_TAG_FIELDS),
    ),
    _Binding(
        MessageId.NAV_RATE_A,
        "Nav_Rate_A",
        NavRateA,
        (
            _Field("rate_x_rad_s", "Rate_X", _Kind.F32, limit=MAX_BASE_RATE_RAD_S),
            _Field("rate_y_rad_s", "Rate_Y", _Kind.F32, limit=MAX_BASE_RATE_RAD_S),
        ),
    ),
    _Binding(
        MessageId.NAV_RATE_B,
        "Nav_Rate_B",
        NavRateB,
        (_Field("rate_z_rad_s", "Rate_Z", _Kind.F32, limit=MAX_BASE_RATE_RAD_S), *_TAG_FIELDS),
    ),
    _Binding(
        MessageId.BOARD_STATUS,
        "Board_Status",
        BoardStatus,
        (
            _Field("state", "Board_State", _Kind.ENUM, BoardState),
            _Field("mode", "Board_Mode", _Kind.ENUM, BoardMode),
            _Field("counter", "Status_Counter", _Kind.UINT),
            _Field("faults", "Faults", _Kind.FLAGS, BoardFault),
            _Field("cycle_time_us", "Cycle_Time", _Kind.UINT),
            _Field("cycle_time_max_us", "Cycle_Time_Max", _Kind.UINT),
        ),
    ),
)


class _RejectError(Exception):
    def __init__(self, reason: DecodeErrorReason, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason
        self.detail = detail


def _f32_limit(limit: float) -> float:
    """The smallest float32 >= ``limit``: the bound a decoded float32 is held to."""
    (f,) = struct.unpack("<f", struct.pack("<f", limit))
    if f < limit:
        (bits,) = struct.unpack("<I", struct.pack("<f", f))
        (f,) = struct.unpack("<f", struct.pack("<I", bits + 1))
    return f


def _decoder(name: str, f: _Field, signal: Any) -> Callable[[Any], Any]:
    where = f"{name}: {signal.name}"
    if f.kind is _Kind.F32:
        assert f.limit is not None
        bound = _f32_limit(f.limit)

        def decode_float(raw: Any) -> float:
            value = float(raw)
            if not math.isfinite(value):
                raise _RejectError(DecodeErrorReason.NON_FINITE, f"{where} is {value!r}")
            if abs(value) > bound:
                raise _RejectError(
                    DecodeErrorReason.BAD_VALUE, f"{where} = {value!r} is outside ±{bound:.9g}"
                )
            return value

        return decode_float
    if f.kind is _Kind.UINT:
        return int
    enum_cls = f.enum
    assert enum_cls is not None
    if f.kind is _Kind.FLAGS:
        return enum_cls

    def decode_enum(raw: Any) -> Any:
        try:
            return enum_cls(raw)
        except ValueError:
            raise _RejectError(
                DecodeErrorReason.BAD_VALUE, f"{where} {raw} is not a valid {enum_cls.__name__}"
            ) from None

    return decode_enum


def _to_wire(type_name: str, f: _Field, value: Any, signal: Any, bound: float) -> int | float:
    where = f"{type_name}.{f.attr}"
    if f.kind is _Kind.F32:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{where} must be a number, got {value!r}")
        try:
            value = float(value)
        except OverflowError:  # an int beyond ±1.8e308
            raise ValueError(
                f"{where}: a {value.bit_length()}-bit integer is out of the float range"
            ) from None
        if not math.isfinite(value):
            raise ValueError(f"{where} is {value!r}: it must be finite")
        if abs(value) > bound:
            raise ValueError(f"{where} = {value!r} is outside ±{bound:.9g} ({signal.name})")
        return value
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{where} must be an int, got {value!r}")
    if f.kind is _Kind.ENUM:
        assert f.enum is not None
        try:
            value = f.enum(value)
        except ValueError:
            raise ValueError(f"{where}: {value!r} is not a valid {f.enum.__name__}") from None
    hi = (1 << signal.length) - 1
    if not 0 <= int(value) <= hi:
        raise ValueError(
            f"{where} = {int(value)} does not fit {signal.name} ({signal.length}-bit, 0..{hi})"
        )
    return int(value)


class _Entry:
    """Everything encode and decode need for one message, precomputed."""

    __slots__ = ("binding", "check_of", "constants", "decoders", "encoders", "message")

    def __init__(self, binding: _Binding, message: DbcMessage) -> None:
        self.binding = binding
        self.message = message
        self.constants = binding.constants
        self.check_of = binding.check_of
        signals = {s.name: s for s in message.signals}
        self.decoders: tuple[tuple[str, Callable[[Any], Any]], ...] = tuple(
            (f.signal, _decoder(binding.name, f, signals[f.signal])) for f in binding.fields
        )
        self.encoders: tuple[tuple[_Field, Any, float], ...] = tuple(
            (f, signals[f.signal], _f32_limit(f.limit) if f.limit is not None else math.inf)
            for f in binding.fields
        )


def _check_binding(binding: _Binding, message: DbcMessage | None) -> DbcMessage:
    """Fail at import if the DBC and the bindings disagree."""
    where = f"{PROJECT_DBC_PATH.name}: {binding.name}"
    if message is None or message.name != binding.name or message.is_extended_frame:
        raise RuntimeError(f"{where}: no standard-id message 0x{binding.message_id:03X}")
    if message.length != FRAME_LENGTH or message.frame_id not in PROJECT_ID_RANGE:
        raise RuntimeError(f"{where}: must be 8 bytes with an id in 0x100..0x1FF")
    wanted = {f.signal for f in binding.fields} | {name for name, _ in binding.constants}
    if binding.check_of is not None:
        wanted.add(binding.check_of[0])
    signals = {s.name: s for s in message.signals}
    if set(signals) != wanted:
        raise RuntimeError(f"{where}: signals {sorted(signals)} != bound {sorted(wanted)}")
    for f in binding.fields:
        if signals[f.signal].is_float != (f.kind is _Kind.F32):
            raise RuntimeError(f"{where}: {f.signal} float declaration disagrees with the codec")
    attrs = tuple(f.name for f in dataclass_fields(binding.cls))
    if attrs != tuple(f.attr for f in binding.fields):
        raise RuntimeError(f"{where}: {binding.cls.__name__} fields {attrs} != bound fields")
    return message


def _load_entries() -> tuple[Database, dict[int, _Entry], dict[type, _Entry]]:
    database = cantools.database.load_file(PROJECT_DBC_PATH, database_format="dbc", strict=True)
    assert isinstance(database, Database)
    by_id = {m.frame_id: m for m in database.messages if not m.is_extended_frame}
    bound = {b.message_id for b in _BINDINGS}
    unbound = [m.name for m in database.messages if m.frame_id not in bound]
    if unbound or len(database.messages) != len(_BINDINGS):
        raise RuntimeError(f"{PROJECT_DBC_PATH.name}: messages without a binding: {unbound}")
    entries: dict[int, _Entry] = {}
    for binding in _BINDINGS:
        message = _check_binding(binding, by_id.get(binding.message_id))
        entries[binding.message_id] = _Entry(binding, message)
    return database, entries, {e.binding.cls: e for e in entries.values()}


PROJECT_DATABASE: Database
"""The project DBC alone, loaded once at import (strict)."""
PROJECT_DATABASE, _ENTRIES, _ENTRY_BY_CLASS = _load_entries()


def iter_project_messages() -> tuple[tuple[MessageId, str, type], ...]:
    """(id, DBC name, dataclass) of every project message, in id order."""
    return tuple((b.message_id, b.name, b.cls) for b in _BINDINGS)


# --- decode -----------------------------------------------------------------------------------


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _error(
    entry: _Entry, reason: DecodeErrorReason, detail: str, data: bytes, is_remote: bool
) -> DecodeError:
    return DecodeError(
        entry.message.frame_id,
        reason,
        detail,
        data,
        is_remote,
        False,
        None,
        None,
        entry.binding.name,
    )


def _unknown(arbitration_id: Any, data: Any, is_remote: bool, is_extended_id: bool) -> DecodeError:
    try:
        payload = b"" if is_remote else bytes(data)
    except (TypeError, ValueError):
        payload = b""
    if not _is_int(arbitration_id):
        detail = f"arbitration id {arbitration_id!r} is not an integer"
        arbitration_id = -1
    elif is_extended_id:
        detail = (
            f"extended id 0x{arbitration_id:08X} is not a project message (they use 11-bit ids)"
        )
    elif arbitration_id in PROJECT_ID_RANGE:
        detail = (
            f"id 0x{arbitration_id:03X} is in the project range 0x100-0x1FF but no project "
            "message uses it"
        )
    else:
        detail = f"id 0x{arbitration_id:X} is outside the project range 0x100-0x1FF"
    return DecodeError(
        arbitration_id,
        DecodeErrorReason.UNKNOWN_ID,
        detail,
        payload,
        bool(is_remote),
        bool(is_extended_id),
    )


def _decode(arbitration_id: Any, data: Any, is_remote: bool, is_extended_id: bool) -> Any:
    entry = None
    if _is_int(arbitration_id) and not is_extended_id:
        entry = _ENTRIES.get(arbitration_id)
    if entry is None:
        return _unknown(arbitration_id, data, is_remote, is_extended_id)
    name = entry.binding.name
    if is_remote:
        return _error(
            entry,
            DecodeErrorReason.REMOTE_NOT_ALLOWED,
            f"{name} is not sent on request (no remote frames for project messages)",
            b"",
            True,
        )
    data = bytes(data)
    if len(data) != FRAME_LENGTH:
        return _error(
            entry, DecodeErrorReason.WRONG_DLC, f"{name}: DLC {len(data)}, expected 8", data, False
        )
    raw = entry.message.decode_simple(data, decode_choices=False, scaling=True)
    for signal, value in entry.constants:
        if raw[signal] != value:
            return _error(
                entry,
                DecodeErrorReason.BAD_VALUE,
                f"{name}: {signal} is 0x{int(raw[signal]):X}, must be 0x{value:X}",
                data,
                False,
            )
    if entry.check_of is not None:
        check, of = entry.check_of
        if raw[check] != raw[of] ^ 0xFF:
            return _error(
                entry,
                DecodeErrorReason.BAD_VALUE,
                f"{name}: {check} 0x{int(raw[check]):02X} is not {of} XOR 0xFF "
                f"(0x{int(raw[of]) ^ 0xFF:02X})",
                data,
                False,
            )
    try:
        values = [convert(raw[signal]) for signal, convert in entry.decoders]
    except _RejectError as rejection:
        return _error(entry, rejection.reason, rejection.detail, data, False)
    return entry.binding.cls(*values)


def decode(
    arbitration_id: int,
    data: bytes | bytearray | memoryview = b"",
    is_remote: bool = False,
    *,
    is_extended_id: bool = False,
    counters: CanDecodeCounters | None = None,
) -> ProjectDecodeResult:
    """Decode one project frame; never raises. Any other id is ``UNKNOWN_ID``."""
    try:
        result = _decode(arbitration_id, data, is_remote, is_extended_id)
    except Exception as exc:  # wire data must not raise: any surprise is a defined outcome
        result = DecodeError(
            arbitration_id if _is_int(arbitration_id) else -1,
            DecodeErrorReason.UNDECODABLE,
            f"{type(exc).__name__}: {exc}",
            is_remote=bool(is_remote),
            is_extended_id=bool(is_extended_id),
        )
    if counters is not None:
        counters.record(result)
    return result


@functools.cache
def project_codec() -> CanSimpleCodec:
    """The ODrive CANSimple codec over the ODrive DBC merged with the project DBC (built once)."""
    return CanSimpleCodec(load_database(PROJECT_DBC_PATH))


def decode_any(
    arbitration_id: int,
    data: bytes | bytearray | memoryview = b"",
    is_remote: bool = False,
    *,
    is_extended_id: bool = False,
    counters: CanDecodeCounters | None = None,
    codec: CanSimpleCodec | None = None,
) -> AnyDecodeResult:
    """Decode any frame on the gimbal bus: a project message, an ODrive message, or an error.

    Project ids are decoded here; every other id by ``codec`` (default :func:`project_codec`),
    which also covers messages of any further DBC merged into it. Never raises on wire data.
    """
    odrive = codec if codec is not None else project_codec()
    result: AnyDecodeResult
    try:
        if not _is_int(arbitration_id):  # cansimple would read 288.0 or True as an id
            result = _unknown(arbitration_id, data, is_remote, is_extended_id)
        elif not is_extended_id and (
            arbitration_id in _ENTRIES
            or (arbitration_id in PROJECT_ID_RANGE and odrive.message_name(arbitration_id) is None)
        ):
            result = decode(arbitration_id, data, is_remote)
        else:
            result = odrive.decode(arbitration_id, data, is_remote, is_extended_id=is_extended_id)
    except Exception as exc:  # wire data must not raise
        result = DecodeError(
            arbitration_id if _is_int(arbitration_id) else -1,
            DecodeErrorReason.UNDECODABLE,
            f"{type(exc).__name__}: {exc}",
            is_remote=bool(is_remote),
            is_extended_id=bool(is_extended_id),
        )
    if counters is not None:
        counters.record(result)  # type: ignore[arg-type]
    return result


def decode_any_frame(
    frame: FrameLike,
    counters: CanDecodeCounters | None = None,
    *,
    codec: CanSimpleCodec | None = None,
) -> AnyDecodeResult:
    """:func:`decode_any` of a ``can.Message``-shaped object."""
    return decode_any(
        frame.arbitration_id,
        frame.data,
        frame.is_remote_frame,
        is_extended_id=frame.is_extended_id,
        counters=counters,
        codec=codec,
    )


# --- encode -----------------------------------------------------------------------------------


def encode_frame(msg: ProjectMessage) -> Frame:
    """The 8-byte frame of a project message; ValueError naming the field it cannot send."""
    entry = _ENTRY_BY_CLASS.get(type(msg))
    if entry is None:
        raise TypeError(f"cannot encode {type(msg).__name__}: not a project message type")
    type_name = type(msg).__name__
    signals: dict[str, int | float] = {
        f.signal: _to_wire(type_name, f, getattr(msg, f.attr), signal, bound)
        for f, signal, bound in entry.encoders
    }
    signals.update(entry.constants)
    if entry.check_of is not None:
        check, of = entry.check_of
        signals[check] = int(signals[of]) ^ 0xFF
    try:
        data = entry.message.encode(signals, scaling=True, padding=False, strict=True)
    except Exception as exc:
        raise ValueError(f"{type_name}: cannot encode {entry.binding.name}: {exc}") from exc
    return Frame(entry.message.frame_id, bytes(data), False, False, len(data))


def encode(msg: ProjectMessage) -> tuple[int, bytes]:
    """``(arbitration_id, data)`` of a project message; ValueError naming the bad field."""
    frame = encode_frame(msg)
    return frame.arbitration_id, frame.data


def encode_any(
    msg: ProjectMessage | EncodableMessage,
    *,
    codec: CanSimpleCodec | None = None,
    minimal_dlc: bool = False,
) -> tuple[int, bytes]:
    """Encode a project or an ODrive message (RemoteRequest: empty data, send it as RTR);
    `minimal_dlc` trims an ODrive message to the bytes its signals use."""
    if type(msg) in _ENTRY_BY_CLASS:
        return encode(msg)  # type: ignore[arg-type]
    # ODrive messages encode the same in the merged database; the default codec has the struct
    # fast path (3.6 µs a Set_Input_Torque, against 14 µs through the merged one)
    c = codec if codec is not None else CODEC
    return c.encode(msg, minimal_dlc=minimal_dlc)  # type: ignore[arg-type]


# --- databases and bus load -------------------------------------------------------------------


def _layout(message: DbcMessage) -> tuple[Any, ...]:
    return (
        message.name,
        message.length,
        message.is_extended_frame,
        tuple(
            sorted(
                (
                    s.name,
                    s.start,
                    s.length,
                    s.byte_order,
                    s.is_signed,
                    s.is_float,
                    s.scale,
                    s.offset,
                )
                for s in message.signals
            )
        ),
    )


def uses_project_layout(database: Database) -> bool:
    """True if ``database`` holds every project message with this module's id and layout."""
    by_id: Mapping[int, DbcMessage] = {
        m.frame_id: m for m in database.messages if not m.is_extended_frame
    }
    for message_id, entry in _ENTRIES.items():
        other = by_id.get(message_id)
        if other is None or _layout(other) != _layout(entry.message):
            return False
    return True


def _rate(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name} must be a number in Hz, got {value!r}")
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be >= 0 and finite, got {value!r}")
    return float(value)


def project_bus_messages(
    nav_rate_hz: float, status_rate_hz: float, *, los_command_rate_hz: float = 0.0
) -> list[BusMessage]:
    """The periodic project frames for :func:`protocols.busload.bus_load`.

    Four 8-byte Nav frames per navigation sample at ``nav_rate_hz``, Board_Status at
    ``status_rate_hz``, and Board_Los_Command at ``los_command_rate_hz`` if it is above 0
    (FOLLOW mode). Board_Command and Board_Control are sent on demand and not counted.
    """
    nav = _rate("nav_rate_hz", nav_rate_hz)
    status = _rate("status_rate_hz", status_rate_hz)
    los = _rate("los_command_rate_hz", los_command_rate_hz)
    messages = [
        BusMessage(name, FRAME_LENGTH, nav)
        for name in ("Nav_Attitude_A", "Nav_Attitude_B", "Nav_Rate_A", "Nav_Rate_B")
    ]
    messages.append(BusMessage("Board_Status", FRAME_LENGTH, status))
    if los > 0:
        messages.append(BusMessage("Board_Los_Command", FRAME_LENGTH, los))
    return messages
