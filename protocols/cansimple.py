"""ODrive CANSimple (firmware 0.6.x) codec: typed messages in SI units over the packaged DBC.

The wire layout lives in ``odrive_cansimple.dbc`` and is read by cantools (database/codec split:
this module never interprets DBC text). Each DBC message ``Axis<n>_<Command>`` is bound to a frozen
dataclass whose fields are in SI units: positions in rad, velocities in rad/s, torques in N·m,
currents in A, voltages in V, powers in W, temperatures in °C. Turns are converted to radians at
the wire with :data:`protocols.units.RAD_PER_TURN`.

``decode`` never raises for wire data: every frame yields a typed message, a
:class:`RemoteRequest`, a :class:`SignalsMessage` (a message of an extra project DBC that has no
typed binding), or a :class:`DecodeError` with a :class:`DecodeErrorReason`. A float *command*
(host → drive) holding NaN or ±inf is rejected as ``NON_FINITE`` so that a drive never applies it;
floats a drive reports are passed through as they are. ``encode`` raises ``ValueError`` naming the
field for anything it cannot put on the wire faithfully.

DLC policy: a data frame may be shorter than the DBC length as long as it holds every signal
(ODrive's own examples send Set_Axis_State and Set_Input_Torque as 4 bytes, and the firmware reads
them); a frame too short for its signals, or longer than the DBC length, is WRONG_DLC. Clear_Errors
and Reboot may also come with no payload (their form in older firmware, before the Identify /
Action byte), read as ``identify=False`` / ``REBOOT``. As the ODrive documentation allows, a
drive → host message is also requested by a data frame with DLC 0, decoded as
``RemoteRequest(remote=False)``. Reserved bits (Heartbeat bits 49..63, unused bytes of
Set_Input_Torque) are ignored.

Extra DBC files (project messages such as a navigation unit's attitude or a board status) are
merged with :func:`load_database`; their ids must lie outside 0x000–0x07F, which nodes 0..3 use.
"""

from __future__ import annotations

import math
import numbers
import os
import struct
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields
from enum import IntEnum, IntFlag, StrEnum
from pathlib import Path
from typing import Any, Protocol

import cantools
from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage

from protocols.odrive_enums import (
    CMD_ID_BITS,
    MAX_CMD_ID,
    MAX_STANDARD_ID,
    AxisState,
    CommandId,
    ControlMode,
    InputMode,
    ODriveError,
    ProcedureResult,
    RebootAction,
)
from protocols.units import RAD_PER_TURN

DBC_PATH: Path = Path(__file__).with_name("odrive_cansimple.dbc")
"""The packaged ODrive CANSimple DBC (nodes 0..3)."""

ODRIVE_ID_RANGE = range(0x000, 0x080)
"""Standard ids used by nodes 0..3; extra DBC files must keep out of it."""

MAX_EXTENDED_ID = 0x1FFFFFFF
BOARD_NODE = "Board"
_F32_OVERFLOW = 2.0**128 - 2.0**103
_NO_PAYLOAD_ALLOWED = frozenset({CommandId.CLEAR_ERRORS, CommandId.REBOOT})


# --- typed messages ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Version:
    """Get_Version (0x00), drive → host: protocol, hardware and firmware versions."""

    node: int
    protocol_version: int
    hw_version_major: int
    hw_version_minor: int
    hw_version_variant: int
    fw_version_major: int
    fw_version_minor: int
    fw_version_revision: int
    fw_version_unreleased: int


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """Heartbeat (0x01), drive → host: error flags, axis state, last procedure result."""

    node: int
    axis_error: ODriveError
    axis_state: AxisState
    procedure_result: ProcedureResult
    trajectory_done: bool


@dataclass(frozen=True, slots=True)
class Estop:
    """Estop (0x02), host → drive: disarm now."""

    node: int


@dataclass(frozen=True, slots=True)
class GetError:
    """Get_Error (0x03), drive → host: active error flags and the flags of the last disarm."""

    node: int
    active_errors: ODriveError
    disarm_reason: ODriveError


@dataclass(frozen=True, slots=True)
class SetAxisState:
    """Set_Axis_State (0x07), host → drive: request an axis state."""

    node: int
    state: AxisState


@dataclass(frozen=True, slots=True)
class EncoderEstimates:
    """Get_Encoder_Estimates (0x09), drive → host: position [rad] and velocity [rad/s]."""

    node: int
    pos_rad: float
    vel_rad_s: float


@dataclass(frozen=True, slots=True)
class SetControllerMode:
    """Set_Controller_Mode (0x0B), host → drive: control mode and input mode."""

    node: int
    control_mode: ControlMode
    input_mode: InputMode


@dataclass(frozen=True, slots=True)
class SetInputPos:
    """Set_Input_Pos (0x0C), host → drive: position setpoint with feed-forwards.

    The feed-forwards travel as int16 × 0.001 (rev/s, N·m): ±205.9 rad/s and ±32.767 N·m,
    rounded to the nearest step.
    """

    node: int
    pos_rad: float
    vel_ff_rad_s: float = 0.0
    torque_ff_nm: float = 0.0


@dataclass(frozen=True, slots=True)
class SetInputVel:
    """Set_Input_Vel (0x0D), host → drive: velocity setpoint [rad/s] with torque feed-forward."""

    node: int
    vel_rad_s: float
    torque_ff_nm: float = 0.0


@dataclass(frozen=True, slots=True)
class SetInputTorque:
    """Set_Input_Torque (0x0E), host → drive: torque setpoint [N·m]."""

    node: int
    torque_nm: float


@dataclass(frozen=True, slots=True)
class SetLimits:
    """Set_Limits (0x0F), host → drive: velocity limit [rad/s] and current limit [A]."""

    node: int
    vel_limit_rad_s: float
    current_limit_a: float


@dataclass(frozen=True, slots=True)
class Iq:
    """Get_Iq (0x14), drive → host: quadrature current setpoint and measurement [A]."""

    node: int
    iq_setpoint_a: float
    iq_measured_a: float


@dataclass(frozen=True, slots=True)
class Temperature:
    """Get_Temperature (0x15), drive → host: FET and motor temperatures [°C]."""

    node: int
    fet_temperature_c: float
    motor_temperature_c: float


@dataclass(frozen=True, slots=True)
class Reboot:
    """Reboot (0x16), host → drive: reboot, optionally saving or erasing the configuration."""

    node: int
    action: RebootAction = RebootAction.REBOOT


@dataclass(frozen=True, slots=True)
class BusVoltageCurrent:
    """Get_Bus_Voltage_Current (0x17), drive → host: DC bus voltage [V] and current [A]."""

    node: int
    bus_voltage_v: float
    bus_current_a: float


@dataclass(frozen=True, slots=True)
class ClearErrors:
    """Clear_Errors (0x18), host → drive: clear errors; ``identify`` also blinks the LED."""

    node: int
    identify: bool = False


@dataclass(frozen=True, slots=True)
class Torques:
    """Get_Torques (0x1C), drive → host: torque target and estimate [N·m]."""

    node: int
    torque_target_nm: float
    torque_estimate_nm: float


@dataclass(frozen=True, slots=True)
class Powers:
    """Get_Powers (0x1D), drive → host: electrical and mechanical power [W]."""

    node: int
    electrical_power_w: float
    mechanical_power_w: float


@dataclass(frozen=True, slots=True)
class RemoteRequest:
    """A request for a drive → host message: an RTR frame, or (``remote=False``) a DLC-0 frame."""

    node: int
    command: CommandId
    remote: bool = True


@dataclass(frozen=True, slots=True)
class SignalsMessage:
    """A message of an extra DBC with no typed binding; ``signals`` are in the DBC's units."""

    arbitration_id: int
    name: str
    signals: Mapping[str, float | int]
    is_extended_id: bool = False


class DecodeErrorReason(StrEnum):
    """Why a frame did not decode to a message."""

    UNKNOWN_ID = "UNKNOWN_ID"
    WRONG_DLC = "WRONG_DLC"
    REMOTE_NOT_ALLOWED = "REMOTE_NOT_ALLOWED"
    NON_FINITE = "NON_FINITE"
    BAD_VALUE = "BAD_VALUE"
    UNDECODABLE = "UNDECODABLE"


@dataclass(frozen=True, slots=True)
class DecodeError:
    """A frame that did not decode: the reason, a human-readable ``detail`` and the frame.

    ``node`` and ``command`` are the CANSimple reading of a standard id (None otherwise);
    ``name`` is the DBC message name when the id is in the database.
    """

    arbitration_id: int
    reason: DecodeErrorReason
    detail: str
    data: bytes = b""
    is_remote: bool = False
    is_extended_id: bool = False
    node: int | None = None
    command: int | None = None
    name: str | None = None

    def __str__(self) -> str:
        return f"{self.reason}: {self.detail}"


CanSimpleMessage = (
    Version
    | Heartbeat
    | Estop
    | GetError
    | SetAxisState
    | EncoderEstimates
    | SetControllerMode
    | SetInputPos
    | SetInputVel
    | SetInputTorque
    | SetLimits
    | Iq
    | Temperature
    | Reboot
    | BusVoltageCurrent
    | ClearErrors
    | Torques
    | Powers
)
EncodableMessage = CanSimpleMessage | RemoteRequest | SignalsMessage
DecodeResult = CanSimpleMessage | RemoteRequest | SignalsMessage | DecodeError


@dataclass(frozen=True, slots=True)
class Frame:
    """A classic CAN frame as the codec produces it; attribute names match ``can.Message``."""

    arbitration_id: int
    data: bytes
    is_remote_frame: bool = False
    is_extended_id: bool = False
    dlc: int = 0


class FrameLike(Protocol):
    """Anything shaped like a CAN frame (``can.Message``, a parsed candump line, :class:`Frame`)."""

    arbitration_id: int
    data: bytes | bytearray
    is_remote_frame: bool
    is_extended_id: bool


@dataclass
class CanDecodeCounters:
    """Running counts of decode outcomes: ``ok`` (including remote requests) and each reason."""

    ok: int = 0
    remote: int = 0
    errors: Counter[DecodeErrorReason] = field(default_factory=Counter)

    def record(self, result: DecodeResult) -> DecodeResult:
        """Count one outcome and hand it back (so it can wrap a decode call)."""
        if isinstance(result, DecodeError):
            self.errors[result.reason] += 1
        else:
            self.ok += 1
            if isinstance(result, RemoteRequest):
                self.remote += 1
        return result

    @property
    def error_total(self) -> int:
        return sum(self.errors.values())

    @property
    def total(self) -> int:
        return self.ok + self.error_total

    def as_dict(self) -> dict[str, Any]:
        """Plain-data view with every reason present (stable keys for reports)."""
        return {
            "total": self.total,
            "ok": self.ok,
            "remote": self.remote,
            "errors": {reason.value: self.errors.get(reason, 0) for reason in DecodeErrorReason},
        }


# --- bindings: dataclass field <-> DBC signal -------------------------------------------------


class _RejectError(Exception):
    def __init__(self, reason: DecodeErrorReason, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason
        self.detail = detail


class _Kind(IntEnum):
    TURNS = 1
    FLOAT = 2
    UINT = 3
    BOOL = 4
    ENUM = 5
    FLAGS = 6


@dataclass(frozen=True, slots=True)
class _Field:
    attr: str
    signal: str
    kind: _Kind
    enum: type[IntEnum] | type[IntFlag] | None = None


@dataclass(frozen=True, slots=True)
class _Binding:
    command: CommandId
    cls: type
    fields: tuple[_Field, ...]


def _f(
    attr: str, signal: str, kind: _Kind, enum: type[IntEnum] | type[IntFlag] | None = None
) -> _Field:
    return _Field(attr, signal, kind, enum)


_T, _FL, _U, _B, _E, _X = (
    _Kind.TURNS,
    _Kind.FLOAT,
    _Kind.UINT,
    _Kind.BOOL,
    _Kind.ENUM,
    _Kind.FLAGS,
)

_BINDINGS: tuple[_Binding, ...] = (
    _Binding(
        CommandId.GET_VERSION,
        Version,
        (
            _f("protocol_version", "Protocol_Version", _U),
            _f("hw_version_major", "Hw_Version_Major", _U),
            _f("hw_version_minor", "Hw_Version_Minor", _U),
            _f("hw_version_variant", "Hw_Version_Variant", _U),
            _f("fw_version_major", "Fw_Version_Major", _U),
            _f("fw_version_minor", "Fw_Version_Minor", _U),
            _f("fw_version_revision", "Fw_Version_Revision", _U),
            _f("fw_version_unreleased", "Fw_Version_Unreleased", _U),
        ),
    ),
    _Binding(
        CommandId.HEARTBEAT,
        Heartbeat,
        (
            _f("axis_error", "Axis_Error", _X, ODriveError),
            _f("axis_state", "Axis_State", _E, AxisState),
            _f("procedure_result", "Procedure_Result", _E, ProcedureResult),
            _f("trajectory_done", "Trajectory_Done_Flag", _B),
        ),
    ),
    _Binding(CommandId.ESTOP, Estop, ()),
    _Binding(
        CommandId.GET_ERROR,
        GetError,
        (
            _f("active_errors", "Active_Errors", _X, ODriveError),
            _f("disarm_reason", "Disarm_Reason", _X, ODriveError),
        ),
    ),
    _Binding(
        CommandId.SET_AXIS_STATE,
        SetAxisState,
        (_f("state", "Axis_Requested_State", _E, AxisState),),
    ),
    _Binding(
        CommandId.GET_ENCODER_ESTIMATES,
        EncoderEstimates,
        (_f("pos_rad", "Pos_Estimate", _T), _f("vel_rad_s", "Vel_Estimate", _T)),
    ),
    _Binding(
        CommandId.SET_CONTROLLER_MODE,
        SetControllerMode,
        (
            _f("control_mode", "Control_Mode", _E, ControlMode),
            _f("input_mode", "Input_Mode", _E, InputMode),
        ),
    ),
    _Binding(
        CommandId.SET_INPUT_POS,
        SetInputPos,
        (
            _f("pos_rad", "Input_Pos", _T),
            _f("vel_ff_rad_s", "Vel_FF", _T),
            _f("torque_ff_nm", "Torque_FF", _FL),
        ),
    ),
    _Binding(
        CommandId.SET_INPUT_VEL,
        SetInputVel,
        (_f("vel_rad_s", "Input_Vel", _T), _f("torque_ff_nm", "Input_Torque_FF", _FL)),
    ),
    _Binding(CommandId.SET_INPUT_TORQUE, SetInputTorque, (_f("torque_nm", "Input_Torque", _FL),)),
    _Binding(
        CommandId.SET_LIMITS,
        SetLimits,
        (
            _f("vel_limit_rad_s", "Velocity_Limit", _T),
            _f("current_limit_a", "Current_Limit", _FL),
        ),
    ),
    _Binding(
        CommandId.GET_IQ,
        Iq,
        (_f("iq_setpoint_a", "Iq_Setpoint", _FL), _f("iq_measured_a", "Iq_Measured", _FL)),
    ),
    _Binding(
        CommandId.GET_TEMPERATURE,
        Temperature,
        (
            _f("fet_temperature_c", "FET_Temperature", _FL),
            _f("motor_temperature_c", "Motor_Temperature", _FL),
        ),
    ),
    _Binding(CommandId.REBOOT, Reboot, (_f("action", "Action", _E, RebootAction),)),
    _Binding(
        CommandId.GET_BUS_VOLTAGE_CURRENT,
        BusVoltageCurrent,
        (_f("bus_voltage_v", "Bus_Voltage", _FL), _f("bus_current_a", "Bus_Current", _FL)),
    ),
    _Binding(CommandId.CLEAR_ERRORS, ClearErrors, (_f("identify", "Identify", _B),)),
    _Binding(
        CommandId.GET_TORQUES,
        Torques,
        (
            _f("torque_target_nm", "Torque_Target", _FL),
            _f("torque_estimate_nm", "Torque_Estimate", _FL),
        ),
    ),
    _Binding(
        CommandId.GET_POWERS,
        Powers,
        (
            _f("electrical_power_w", "Electrical_Power", _FL),
            _f("mechanical_power_w", "Mechanical_Power", _FL),
        ),
    ),
)

_BINDING_BY_COMMAND: dict[int, _Binding] = {b.command: b for b in _BINDINGS}
_BINDING_BY_CLASS: dict[type, _Binding] = {b.cls: b for b in _BINDINGS}


def _raw_range(signal: Any) -> tuple[int, int]:
    if signal.is_signed:
        return -(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1
    return 0, (1 << signal.length) - 1


def _decoder(f: _Field, signal: Any, is_command: bool) -> Callable[[Any], Any]:
    name = signal.name
    if f.kind in (_Kind.TURNS, _Kind.FLOAT):
        factor = RAD_PER_TURN if f.kind is _Kind.TURNS else 1.0
        check_finite = is_command and signal.is_float

        def decode_float(raw: Any) -> float:
            if check_finite and not math.isfinite(raw):
                raise _RejectError(DecodeErrorReason.NON_FINITE, f"{name} is {raw!r} in a command")
            return float(raw) * factor

        return decode_float
    if f.kind is _Kind.UINT:
        return int
    if f.kind is _Kind.BOOL:
        return bool
    enum_cls = f.enum
    assert enum_cls is not None
    if f.kind is _Kind.FLAGS:
        return enum_cls

    def decode_enum(raw: Any) -> Any:
        try:
            return enum_cls(raw)
        except ValueError:
            raise _RejectError(
                DecodeErrorReason.BAD_VALUE, f"{name} {raw} is not a valid {enum_cls.__name__}"
            ) from None

    return decode_enum


def _bytes_used(message: DbcMessage) -> int:
    """Fewest payload bytes that hold every signal of `message` (its full length if any is
    big-endian). ODrive's own examples send Set_Axis_State as 4 bytes, and the firmware reads it."""
    if not message.signals or any(sig.byte_order != "little_endian" for sig in message.signals):
        return message.length
    return max((sig.start + sig.length + 7) // 8 for sig in message.signals)


def _describe_dlcs(dlcs: frozenset[int]) -> str:
    """{0, 1} -> "0 or 1"; {4, 5, 6, 7, 8} -> "4..8"; {0, 1, 2} -> "0..2"."""
    lo, hi = min(dlcs), max(dlcs)
    if len(dlcs) == hi - lo + 1 and len(dlcs) > 2:
        return f"{lo}..{hi}"
    return " or ".join(str(n) for n in sorted(dlcs))


_STRUCT_CODES = {
    (8, False): "B",
    (16, False): "H",
    (32, False): "I",
    (8, True): "b",
    (16, True): "h",
    (32, True): "i",
}


def _packer(message: DbcMessage) -> tuple[struct.Struct, tuple[str, ...]] | None:
    """A struct layout equal to the DBC's for a message whose signals are all byte-aligned
    little-endian integers or float32 (every CANSimple command), derived from the DBC itself;
    None for any other layout (cantools encodes those)."""
    fmt, names, pos = "<", [], 0
    for sig in sorted(message.signals, key=lambda x: x.start):
        if sig.byte_order != "little_endian" or sig.start % 8 or sig.start < pos * 8:
            return None
        if sig.is_float:
            if sig.length != 32:
                return None
            code = "f"
        else:
            code = _STRUCT_CODES.get((sig.length, bool(sig.is_signed)))
            if code is None:
                return None
        fmt += "x" * (sig.start // 8 - pos) + code
        pos = sig.start // 8 + sig.length // 8
        names.append(sig.name)
    if pos > message.length:
        return None
    fmt += "x" * (message.length - pos)
    return struct.Struct(fmt), tuple(names)


class _Entry:
    """Everything decode and encode need for one arbitration id, precomputed."""

    __slots__ = (
        "binding",
        "decoders",
        "dlcs",
        "is_command",
        "length",
        "message",
        "node",
        "packer",
        "requestable",
        "used",
    )

    def __init__(self, message: DbcMessage, binding: _Binding | None, node: int | None) -> None:
        self.message = message
        self.binding = binding
        self.node = node
        self.length = message.length
        senders = set(message.senders)
        self.is_command = BOARD_NODE in senders
        self.requestable = binding is not None and not self.is_command and message.length > 0
        self.used = _bytes_used(message)
        self.dlcs = frozenset(range(self.used, message.length + 1))
        if binding is not None and binding.command in _NO_PAYLOAD_ALLOWED:
            self.dlcs = self.dlcs | {0}
        self.packer = _packer(message)
        self.decoders: tuple[tuple[str, Callable[[Any], Any]], ...] = ()
        if binding is not None:
            self.decoders = tuple(
                (
                    f.signal,
                    _decoder(f, message.get_signal_by_name(f.signal), self.is_command),
                )
                for f in binding.fields
            )


# --- database ---------------------------------------------------------------------------------


def load_database(*extra_dbc_files: str | os.PathLike[str]) -> Database:
    """The packaged ODrive DBC merged with extra (project) DBC files, in order.

    ValueError if an extra file defines an id inside 0x000–0x07F (nodes 0..3), an id already
    defined, or a message name already defined.
    """
    database = cantools.database.load_file(DBC_PATH, database_format="dbc", strict=True)
    assert isinstance(database, Database)
    for path in extra_dbc_files:
        extra = cantools.database.load_file(path, database_format="dbc", strict=True)
        assert isinstance(extra, Database)
        ids = {(m.frame_id, m.is_extended_frame) for m in database.messages}
        names = {m.name for m in database.messages}
        for m in extra.messages:
            if not m.is_extended_frame and m.frame_id in ODRIVE_ID_RANGE:
                raise ValueError(
                    f"{os.fspath(path)}: message {m.name} uses id 0x{m.frame_id:03X}, inside "
                    "0x000-0x07F reserved for ODrive nodes 0..3"
                )
            if (m.frame_id, m.is_extended_frame) in ids:
                raise ValueError(
                    f"{os.fspath(path)}: message {m.name} reuses id 0x{m.frame_id:X}, "
                    "already defined"
                )
            if m.name in names:
                raise ValueError(f"{os.fspath(path)}: message name {m.name} is already defined")
        database.add_dbc_file(path)
    return database


def _describe_standard_id(arbitration_id: int) -> str:
    node, cmd = arbitration_id >> CMD_ID_BITS, arbitration_id & MAX_CMD_ID
    try:
        cmd_name = f" {CommandId(cmd).name}"
    except ValueError:
        cmd_name = ""
    return f"CANSimple node {node}, cmd 0x{cmd:02X}{cmd_name}"


class CanSimpleCodec:
    """Encoder/decoder over one cantools database (the ODrive DBC plus any extra DBCs)."""

    def __init__(self, database: Database | None = None) -> None:
        self.database: Database = database if database is not None else load_database()
        self._entries: dict[tuple[int, bool], _Entry] = {}
        self._by_name: dict[str, DbcMessage] = {}
        nodes: set[int] = set()
        for message in self.database.messages:
            binding: _Binding | None = None
            node: int | None = None
            if not message.is_extended_frame and message.frame_id in ODRIVE_ID_RANGE:
                node, cmd = message.frame_id >> CMD_ID_BITS, message.frame_id & MAX_CMD_ID
                binding = _BINDING_BY_COMMAND.get(cmd)
                if binding is not None:
                    expected = f"Axis{node}_"
                    if not message.name.startswith(expected):
                        raise ValueError(f"DBC message {message.name} should be named {expected}*")
                    nodes.add(node)
            self._entries[(message.frame_id, message.is_extended_frame)] = _Entry(
                message, binding, node
            )
            self._by_name[message.name] = message
        self.nodes: tuple[int, ...] = tuple(sorted(nodes))

    @classmethod
    def with_dbc_files(cls, *extra_dbc_files: str | os.PathLike[str]) -> CanSimpleCodec:
        """A codec over the ODrive DBC plus extra project DBC files."""
        return cls(load_database(*extra_dbc_files))

    def message_name(self, arbitration_id: int, is_extended_id: bool = False) -> str | None:
        """DBC name of the message with this id, or None."""
        entry = self._entries.get((arbitration_id, is_extended_id))
        return entry.message.name if entry is not None else None

    # --- decode ---

    def decode(
        self,
        arbitration_id: int,
        data: bytes | bytearray | memoryview = b"",
        is_remote: bool = False,
        *,
        is_extended_id: bool = False,
        counters: CanDecodeCounters | None = None,
    ) -> DecodeResult:
        """Decode one frame; never raises. Optionally count the outcome in ``counters``."""
        try:
            result = self._decode(arbitration_id, data, is_remote, is_extended_id)
        except Exception as exc:  # wire data must not raise: any surprise is a defined outcome
            result = DecodeError(
                arbitration_id if isinstance(arbitration_id, int) else -1,
                DecodeErrorReason.UNDECODABLE,
                f"{type(exc).__name__}: {exc}",
                is_remote=bool(is_remote),
                is_extended_id=bool(is_extended_id),
            )
        if counters is not None:
            counters.record(result)
        return result

    def decode_frame(
        self, frame: FrameLike, counters: CanDecodeCounters | None = None
    ) -> DecodeResult:
        """Decode a ``can.Message``-shaped object (arbitration_id, data, RTR and IDE flags)."""
        return self.decode(
            frame.arbitration_id,
            frame.data,
            frame.is_remote_frame,
            is_extended_id=frame.is_extended_id,
            counters=counters,
        )

    def _decode(
        self, arbitration_id: int, data: Any, is_remote: bool, is_extended_id: bool
    ) -> DecodeResult:
        integral = isinstance(arbitration_id, numbers.Integral) and not isinstance(
            arbitration_id, bool
        )  # 288.0 or True must not pass for 0x120 or 0x001
        entry = self._entries.get((int(arbitration_id), bool(is_extended_id))) if integral else None
        if entry is None:
            return self._unknown(arbitration_id, data, is_remote, is_extended_id)
        data = bytes(data) if not is_remote else b""
        binding = entry.binding
        if is_remote or (not data and entry.requestable):
            if entry.requestable:
                assert binding is not None and entry.node is not None
                return RemoteRequest(entry.node, binding.command, bool(is_remote))
            return self._error(
                entry,
                DecodeErrorReason.REMOTE_NOT_ALLOWED,
                f"{entry.message.name} is not a message a drive answers on request",
                data,
                is_remote,
            )
        if len(data) not in entry.dlcs:
            expected = _describe_dlcs(entry.dlcs)
            return self._error(
                entry,
                DecodeErrorReason.WRONG_DLC,
                f"{entry.message.name}: DLC {len(data)}, expected {expected}",
                data,
                is_remote,
            )
        padding = entry.length - len(data)
        data_full = data + bytes(padding) if padding > 0 else data
        try:
            raw = entry.message.decode_simple(data_full, decode_choices=False, scaling=True)
        except Exception as exc:
            return self._error(
                entry, DecodeErrorReason.UNDECODABLE, f"{entry.message.name}: {exc}", data, False
            )
        if binding is None:
            return SignalsMessage(arbitration_id, entry.message.name, raw, is_extended_id)
        try:
            values = [convert(raw[signal]) for signal, convert in entry.decoders]
        except _RejectError as rejection:
            return self._error(
                entry, rejection.reason, f"{entry.message.name}: {rejection.detail}", data, False
            )
        return binding.cls(entry.node, *values)

    def _error(
        self,
        entry: _Entry,
        reason: DecodeErrorReason,
        detail: str,
        data: bytes,
        is_remote: bool,
    ) -> DecodeError:
        message = entry.message
        command = entry.binding.command if entry.binding is not None else None
        return DecodeError(
            message.frame_id,
            reason,
            detail,
            data,
            bool(is_remote),
            message.is_extended_frame,
            entry.node,
            command,
            message.name,
        )

    def _unknown(
        self, arbitration_id: Any, data: Any, is_remote: bool, is_extended_id: bool
    ) -> DecodeError:
        try:
            payload = b"" if is_remote else bytes(data)
        except (TypeError, ValueError):
            payload = b""
        node = cmd = None
        if not isinstance(arbitration_id, int) or isinstance(arbitration_id, bool):
            detail = f"arbitration id {arbitration_id!r} is not an integer"
            arbitration_id = -1
        elif is_extended_id:
            if 0 <= arbitration_id <= MAX_EXTENDED_ID:
                detail = (
                    f"extended id 0x{arbitration_id:08X} is not in the database "
                    "(CANSimple uses 11-bit ids)"
                )
            else:
                detail = f"id 0x{arbitration_id:X} does not fit 29 bits"
        elif 0 <= arbitration_id <= MAX_STANDARD_ID:
            node, cmd = arbitration_id >> CMD_ID_BITS, arbitration_id & MAX_CMD_ID
            detail = (
                f"id 0x{arbitration_id:03X} ({_describe_standard_id(arbitration_id)}) "
                "is not in the database"
            )
        else:
            detail = f"id 0x{arbitration_id:X} does not fit 11 bits (not flagged extended)"
        return DecodeError(
            arbitration_id,
            DecodeErrorReason.UNKNOWN_ID,
            detail,
            payload,
            bool(is_remote),
            bool(is_extended_id),
            node,
            cmd,
        )

    # --- encode ---

    def encode(self, msg: EncodableMessage, *, minimal_dlc: bool = False) -> tuple[int, bytes]:
        """``(arbitration_id, data)`` of a message; a RemoteRequest gives empty data (send RTR)."""
        frame = self.encode_frame(msg, minimal_dlc=minimal_dlc)
        return frame.arbitration_id, frame.data

    def encode_frame(self, msg: EncodableMessage, *, minimal_dlc: bool = False) -> Frame:
        """The full frame (RTR flag and DLC included); ValueError naming the bad field.

        `minimal_dlc`: only the bytes that hold the message's signals (Set_Input_Torque: 4 of
        the DBC's 8). ODrive reads the signals from the first bytes and does not require the
        padding; its own guide sends Set_Axis_State as 4 bytes, and our decoder accepts them."""
        if isinstance(msg, RemoteRequest):
            return self._encode_request(msg)
        if isinstance(msg, SignalsMessage):
            return self._encode_signals(msg)
        binding = _BINDING_BY_CLASS.get(type(msg))
        if binding is None:
            raise TypeError(f"cannot encode {type(msg).__name__}: not a CANSimple message type")
        entry = self._entry_for(type(msg).__name__, msg.node, binding.command)
        message = entry.message
        signals: dict[str, Any] = {}
        for f in binding.fields:
            signals[f.signal] = self._to_wire(
                type(msg).__name__,
                f,
                getattr(msg, f.attr),
                message.get_signal_by_name(f.signal),
                entry.is_command,
            )
        try:
            if entry.packer is not None:
                layout, names = entry.packer
                data = layout.pack(*(signals[n] for n in names))
            else:
                data = message.encode(signals, scaling=False, padding=False, strict=True)
        except Exception as exc:
            raise ValueError(f"{type(msg).__name__}: cannot encode {message.name}: {exc}") from exc
        if minimal_dlc:
            data = data[: entry.used]
        return Frame(message.frame_id, bytes(data), False, False, len(data))

    def _entry_for(self, type_name: str, node: Any, command: CommandId) -> _Entry:
        if isinstance(node, bool) or not isinstance(node, int):
            raise ValueError(f"{type_name}.node must be an int, got {node!r}")
        entry = None
        if node >= 0 and node << CMD_ID_BITS | command <= MAX_STANDARD_ID:
            entry = self._entries.get((node << CMD_ID_BITS | command, False))
        if entry is None or entry.binding is None:
            known = ", ".join(str(n) for n in self.nodes)
            raise ValueError(
                f"{type_name}.node: node {node} has no {command.name} message in the database "
                f"(nodes {known})"
            )
        return entry

    def _encode_request(self, msg: RemoteRequest) -> Frame:
        try:
            command = CommandId(msg.command)
        except ValueError:
            raise ValueError(f"RemoteRequest.command: {msg.command!r} is not a CommandId") from None
        entry = self._entry_for("RemoteRequest", msg.node, command)
        if not entry.requestable:
            raise ValueError(
                f"RemoteRequest.command: {command.name} is not answered on request "
                "(only drive -> host messages are)"
            )
        dlc = entry.length if msg.remote else 0
        return Frame(entry.message.frame_id, b"", bool(msg.remote), False, dlc)

    def _encode_signals(self, msg: SignalsMessage) -> Frame:
        message = self._by_name.get(msg.name)
        if message is None:
            raise ValueError(f"SignalsMessage.name: no message {msg.name!r} in the database")
        if message.frame_id != msg.arbitration_id or message.is_extended_frame != bool(
            msg.is_extended_id
        ):
            raise ValueError(
                f"SignalsMessage.arbitration_id: 0x{msg.arbitration_id:X} is not the id of "
                f"{msg.name} (0x{message.frame_id:X})"
            )
        try:
            data = message.encode(dict(msg.signals), scaling=True, padding=False, strict=True)
        except Exception as exc:
            raise ValueError(f"SignalsMessage.signals: cannot encode {msg.name}: {exc}") from exc
        return Frame(message.frame_id, bytes(data), False, message.is_extended_frame, len(data))

    @staticmethod
    def _to_wire(type_name: str, f: _Field, value: Any, signal: Any, is_command: bool) -> Any:
        where = f"{type_name}.{f.attr}"
        kind = f.kind
        if kind in (_Kind.TURNS, _Kind.FLOAT):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{where} must be a number, got {value!r}")
            try:
                value = float(value)
            except OverflowError:  # an int beyond ±1.8e308
                raise ValueError(
                    f"{where}: a {value.bit_length()}-bit integer is out of the float range"
                ) from None
            if not math.isfinite(value):
                if is_command:
                    raise ValueError(
                        f"{where} is {value!r}: a command must be finite (a drive must never "
                        "apply NaN or inf)"
                    )
                if not signal.is_float:
                    raise ValueError(f"{where} is {value!r}: {signal.name} has no non-finite form")
            wire = value / RAD_PER_TURN if kind is _Kind.TURNS else value
            if signal.is_float:
                if math.isfinite(wire) and abs(wire) >= _F32_OVERFLOW:
                    raise ValueError(f"{where} = {value!r} overflows float32 on the wire")
                return wire
            raw = round((wire - signal.offset) / signal.scale)
            lo, hi = _raw_range(signal)
            if not lo <= raw <= hi:
                factor = RAD_PER_TURN if kind is _Kind.TURNS else 1.0
                lo_si = (lo * signal.scale + signal.offset) * factor
                hi_si = (hi * signal.scale + signal.offset) * factor
                unit = f" {signal.unit}" if signal.unit else ""
                raise ValueError(
                    f"{where} = {value!r} is outside the wire range {lo_si:.6g}..{hi_si:.6g} "
                    f"({signal.name}: {signal.length}-bit x {signal.scale}{unit})"
                )
            return raw
        if kind is _Kind.BOOL:
            if value not in (0, 1) or not isinstance(value, bool | int):
                raise ValueError(f"{where} must be a bool, got {value!r}")
            return int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where} must be an int, got {value!r}")
        lo, hi = _raw_range(signal)
        if kind is _Kind.ENUM:
            enum_cls = f.enum
            assert enum_cls is not None
            try:
                value = enum_cls(value)
            except ValueError:
                raise ValueError(f"{where}: {value!r} is not a valid {enum_cls.__name__}") from None
        if not lo <= int(value) <= hi:
            raise ValueError(
                f"{where} = {int(value)} does not fit {signal.name} "
                f"({signal.length}-bit, {lo}..{hi})"
            )
        return int(value)


def message_fields(msg: DecodeResult) -> dict[str, Any]:
    """Field name → value of a decoded message (without ``node``), for logs and reports."""
    if isinstance(msg, SignalsMessage):
        return dict(msg.signals)
    return {f.name: getattr(msg, f.name) for f in fields(msg) if f.name != "node"}


def iter_bindings() -> Iterable[tuple[CommandId, type]]:
    """(command, dataclass) pairs the codec knows, in command order."""
    return ((b.command, b.cls) for b in _BINDINGS)


CODEC: CanSimpleCodec = CanSimpleCodec()
"""The codec over the packaged DBC alone (loaded once, at import)."""


def encode(msg: EncodableMessage, *, minimal_dlc: bool = False) -> tuple[int, bytes]:
    """``(arbitration_id, data)`` with the default codec; see :meth:`CanSimpleCodec.encode`."""
    return CODEC.encode(msg, minimal_dlc=minimal_dlc)


def encode_frame(msg: EncodableMessage) -> Frame:
    """The frame with the default codec; see :meth:`CanSimpleCodec.encode_frame`."""
    return CODEC.encode_frame(msg)


def decode(
    arbitration_id: int,
    data: bytes | bytearray | memoryview = b"",
    is_remote: bool = False,
    *,
    is_extended_id: bool = False,
    counters: CanDecodeCounters | None = None,
) -> DecodeResult:
    """Decode with the default codec; never raises. See :meth:`CanSimpleCodec.decode`."""
    return CODEC.decode(
        arbitration_id, data, is_remote, is_extended_id=is_extended_id, counters=counters
    )


def decode_frame(frame: FrameLike, counters: CanDecodeCounters | None = None) -> DecodeResult:
    """Decode a ``can.Message``-shaped object with the default codec."""
    return CODEC.decode_frame(frame, counters)
