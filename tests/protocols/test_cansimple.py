"""The CANSimple codec against the vectors in tests/vectors/cansimple.json, plus properties."""

from __future__ import annotations

import json
import math
import struct
import uuid
from enum import IntEnum, IntFlag
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocols import cansimple as cs
from protocols.cansimple import (
    CODEC,
    CanDecodeCounters,
    CanSimpleCodec,
    DecodeError,
    DecodeErrorReason,
    Frame,
    RemoteRequest,
    SignalsMessage,
    decode,
    decode_frame,
    encode,
    encode_frame,
    load_database,
    message_fields,
)
from protocols.odrive_enums import (
    AxisState,
    CommandId,
    ControlMode,
    InputMode,
    ODriveError,
    ProcedureResult,
    RebootAction,
)
from protocols.units import RAD_PER_TURN

VECTORS = json.loads(
    (Path(__file__).parents[1] / "vectors" / "cansimple.json").read_text(encoding="utf-8")
)
ENUM_FIELDS: dict[str, type[IntEnum]] = {
    "state": AxisState,
    "axis_state": AxisState,
    "procedure_result": ProcedureResult,
    "control_mode": ControlMode,
    "input_mode": InputMode,
    "action": RebootAction,
}
FLAG_FIELDS = {"axis_error", "active_errors", "disarm_reason"}
TYPES = {cls.__name__: cls for _, cls in cs.iter_bindings()}


def build(type_name: str, fields: dict[str, Any]) -> Any:
    """The typed message a vector describes, built without the decoder."""
    kwargs: dict[str, Any] = {}
    for name, value in fields.items():
        if name in ENUM_FIELDS:
            kwargs[name] = ENUM_FIELDS[name][value]
        elif name in FLAG_FIELDS:
            kwargs[name] = ODriveError(value)
        else:
            kwargs[name] = value
    return TYPES[type_name](**kwargs)


def assert_fields(msg: Any, fields: dict[str, Any]) -> None:
    assert msg.node == fields["node"]
    got = message_fields(msg)
    assert set(got) == set(fields) - {"node"}
    for name, want in fields.items():
        if name == "node":
            continue
        value = got[name]
        if name in ENUM_FIELDS:
            assert isinstance(value, ENUM_FIELDS[name])
            assert value.name == want, name
        elif name in FLAG_FIELDS:
            assert isinstance(value, ODriveError)
            assert int(value) == want, name
        elif isinstance(want, bool):
            assert value is want, name
        elif isinstance(want, float):
            assert isinstance(value, float)
            assert value == pytest.approx(want, rel=1e-12, abs=1e-12), name
        else:
            assert value == want, name


def by_name(section: str) -> list[Any]:
    return [pytest.param(v, id=v["name"]) for v in VECTORS[section]]


# --- vectors ---------------------------------------------------------------------------------


@pytest.mark.parametrize("vector", by_name("messages"))
def test_decode_vector(vector: dict[str, Any]) -> None:
    msg = decode(vector["id"], bytes.fromhex(vector["hex"]))
    assert type(msg).__name__ == vector["type"], msg
    assert_fields(msg, vector["fields"])


@pytest.mark.parametrize("vector", by_name("messages"))
def test_encode_vector_exact_bytes(vector: dict[str, Any]) -> None:
    msg = build(vector["type"], vector["fields"])
    assert encode(msg) == (vector["id"], bytes.fromhex(vector["hex"]))
    frame = encode_frame(msg)
    assert frame == Frame(vector["id"], bytes.fromhex(vector["hex"]), False, False, frame.dlc)
    assert frame.dlc == len(frame.data)


@pytest.mark.parametrize("vector", by_name("messages"))
def test_message_names_follow_axis_n_command(vector: dict[str, Any]) -> None:
    assert CODEC.message_name(vector["id"]) == vector["message"]


@pytest.mark.parametrize("vector", by_name("decode_only"))
def test_decode_only_vector(vector: dict[str, Any]) -> None:
    msg = decode(vector["id"], bytes.fromhex(vector["hex"]))
    assert type(msg).__name__ == vector["type"], msg
    assert_fields(msg, vector["fields"])


def test_payloadless_clear_errors_and_reboot_encode_to_the_current_form() -> None:
    assert encode(cs.ClearErrors(1)) == (0x038, b"\x00")
    assert encode(cs.Reboot(0)) == (0x016, b"\x00")


@pytest.mark.parametrize("vector", by_name("remote_requests"))
def test_remote_request_vector(vector: dict[str, Any]) -> None:
    command = CommandId[vector["command"]]
    assert command == vector["command_id"]
    expected = RemoteRequest(vector["node"], command, vector["remote"])
    assert decode(vector["id"], b"", vector["remote"]) == expected
    frame = encode_frame(expected)
    assert frame.arbitration_id == vector["id"]
    assert frame.data == b""
    assert frame.is_remote_frame is vector["remote"]
    assert frame.dlc == (8 if vector["remote"] else 0)


def test_remote_frame_ignores_any_data_given() -> None:
    assert decode(0x029, b"\x01\x02", True) == RemoteRequest(1, CommandId.GET_ENCODER_ESTIMATES)


@pytest.mark.parametrize("vector", by_name("bad_frames"))
def test_bad_frame_vector(vector: dict[str, Any]) -> None:
    counters = CanDecodeCounters()
    result = decode(
        vector["id"],
        bytes.fromhex(vector["hex"]),
        vector["remote"],
        is_extended_id=vector["extended"],
        counters=counters,
    )
    assert isinstance(result, DecodeError), result
    assert result.reason == DecodeErrorReason(vector["reason"])
    assert result.detail
    assert str(result).startswith(vector["reason"])
    assert result.arbitration_id == vector["id"]
    assert result.is_extended_id is vector["extended"]
    assert counters.ok == 0
    assert counters.errors[result.reason] == 1
    assert counters.total == 1


def test_decode_error_carries_node_command_and_name() -> None:
    result = decode(0x04E, bytes(3))
    assert isinstance(result, DecodeError)
    assert result.node == 2
    assert result.command is CommandId.SET_INPUT_TORQUE
    assert result.name == "Axis2_Set_Input_Torque"
    assert result.detail == "Axis2_Set_Input_Torque: DLC 3, expected 4..8"
    unknown = decode(0x085, bytes(8))
    assert isinstance(unknown, DecodeError)
    assert (unknown.node, unknown.command, unknown.name) == (4, 5, None)
    assert "node 4" in unknown.detail


def test_non_finite_rejection_names_the_signal() -> None:
    result = decode(0x04E, struct.pack("<f", math.nan) + bytes(4))
    assert isinstance(result, DecodeError)
    assert result.reason is DecodeErrorReason.NON_FINITE
    assert "Input_Torque" in result.detail


def test_non_finite_telemetry_is_passed_through() -> None:
    msg = decode(0x029, struct.pack("<ff", math.nan, math.inf))
    assert isinstance(msg, cs.EncoderEstimates)
    assert math.isnan(msg.pos_rad)
    assert msg.vel_rad_s == math.inf
    _, data = encode(cs.Temperature(0, 40.0, math.nan))
    assert data[:4] == struct.pack("<f", 40.0)
    assert math.isnan(struct.unpack("<f", data[4:])[0])


# --- encode errors ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("msg", "field"),
    [
        (cs.SetInputTorque(1, math.nan), "SetInputTorque.torque_nm"),
        (cs.SetInputTorque(1, math.inf), "SetInputTorque.torque_nm"),
        (cs.SetInputTorque(1, -math.inf), "SetInputTorque.torque_nm"),
        (cs.SetInputVel(1, math.nan), "SetInputVel.vel_rad_s"),
        (cs.SetInputVel(1, 0.0, math.inf), "SetInputVel.torque_ff_nm"),
        (cs.SetInputPos(1, math.nan), "SetInputPos.pos_rad"),
        (cs.SetInputPos(1, 0.0, math.nan), "SetInputPos.vel_ff_rad_s"),
        (cs.SetInputPos(1, 0.0, 0.0, math.inf), "SetInputPos.torque_ff_nm"),
        (cs.SetLimits(1, math.nan, 10.0), "SetLimits.vel_limit_rad_s"),
    ],
)
def test_encode_rejects_non_finite_commands(msg: Any, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field} is .*finite"):
        encode(msg)


@pytest.mark.parametrize(
    ("msg", "pattern"),
    [
        (cs.SetInputTorque(7, 0.5), r"SetInputTorque\.node: node 7 .*nodes 0, 1, 2, 3"),
        (cs.SetInputTorque(4, 0.5), r"SetInputTorque\.node: node 4"),
        (cs.SetInputTorque(-1, 0.5), r"SetInputTorque\.node: node -1"),
        (cs.SetInputTorque(1000, 0.5), r"SetInputTorque\.node: node 1000"),
        (cs.SetInputTorque("1", 0.5), r"SetInputTorque\.node must be an int"),  # type: ignore[arg-type]
        (cs.Heartbeat(True, 0, 1, 0, False), r"Heartbeat\.node must be an int"),  # type: ignore[arg-type]
        (cs.SetAxisState(0, 5), r"SetAxisState\.state: 5 is not a valid AxisState"),  # type: ignore[arg-type]
        (cs.SetAxisState(0, 99), r"SetAxisState\.state: 99"),  # type: ignore[arg-type]
        (cs.SetAxisState(0, "IDLE"), r"SetAxisState\.state must be an int"),  # type: ignore[arg-type]
        (cs.SetControllerMode(0, 9, 1), r"SetControllerMode\.control_mode: 9"),  # type: ignore[arg-type]
        (cs.SetControllerMode(0, 1, 9), r"SetControllerMode\.input_mode: 9"),  # type: ignore[arg-type]
        (cs.Reboot(0, 7), r"Reboot\.action: 7"),  # type: ignore[arg-type]
        (
            cs.Heartbeat(0, 1 << 32, AxisState.IDLE, ProcedureResult.SUCCESS, False),  # type: ignore[arg-type]
            r"Heartbeat\.axis_error = 4294967296 does not fit Axis_Error",
        ),
        (
            cs.Heartbeat(0, ODriveError.NONE, AxisState.IDLE, ProcedureResult.SUCCESS, 2),  # type: ignore[arg-type]
            r"Heartbeat\.trajectory_done must be a bool",
        ),
        (cs.ClearErrors(0, "yes"), r"ClearErrors\.identify must be a bool"),  # type: ignore[arg-type]
        (cs.Version(0, 256, 0, 0, 0, 0, 0, 0, 0), r"Version\.protocol_version = 256"),
        (cs.SetInputTorque(0, "1.0"), r"SetInputTorque\.torque_nm must be a number"),  # type: ignore[arg-type]
        (cs.SetInputTorque(0, 1e39), r"SetInputTorque\.torque_nm = 1e\+39 overflows float32"),
        (cs.EncoderEstimates(0, 1e40, 0.0), r"EncoderEstimates\.pos_rad = .* overflows float32"),
        (cs.SetInputPos(0, 0.0, 206.0), r"SetInputPos\.vel_ff_rad_s = 206.0 is outside"),
        (cs.SetInputPos(0, 0.0, 0.0, -32.8), r"SetInputPos\.torque_ff_nm = -32.8 is outside"),
        (
            RemoteRequest(0, CommandId.SET_INPUT_TORQUE),
            r"RemoteRequest\.command: SET_INPUT_TORQUE is not answered on request",
        ),
        (RemoteRequest(0, 8), r"RemoteRequest\.command: 8 is not a CommandId"),  # type: ignore[arg-type]
        (RemoteRequest(9, CommandId.HEARTBEAT), r"RemoteRequest\.node: node 9"),
        (RemoteRequest(0, CommandId.TX_SDO), r"RemoteRequest\.node: node 0 has no TX_SDO"),
    ],
)
def test_encode_rejects_with_the_field_named(msg: Any, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        encode(msg)


def test_encode_rejects_foreign_objects() -> None:
    with pytest.raises(TypeError, match="not a CANSimple message type"):
        encode(object())  # type: ignore[arg-type]


def test_encode_accepts_plain_ints_for_enums_and_flags() -> None:
    assert encode(cs.SetAxisState(0, 8)) == (0x007, bytes.fromhex("0800000000000000"))  # type: ignore[arg-type]
    hb = cs.Heartbeat(1, 0x01000000, 8, 0, True)  # type: ignore[arg-type]
    assert encode(hb) == (0x021, bytes.fromhex("0000000108000100"))


def test_feedforward_rounds_to_the_nearest_step() -> None:
    _, data = encode(cs.SetInputPos(0, 0.0, 0.00149 * RAD_PER_TURN, 0.0026))
    assert struct.unpack("<fhh", data) == (0.0, 1, 3)


def test_turns_conversion_uses_rad_per_turn() -> None:
    _, data = encode(cs.SetInputVel(0, RAD_PER_TURN))
    assert struct.unpack("<ff", data) == (1.0, 0.0)
    msg = decode(0x009, struct.pack("<ff", 0.5, -2.0))
    assert msg == cs.EncoderEstimates(0, 0.5 * RAD_PER_TURN, -2.0 * RAD_PER_TURN)


# --- decode never raises ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "kwargs", "reason"),
    [
        ((None, b""), {}, DecodeErrorReason.UNKNOWN_ID),
        (("0x21", bytes(8)), {}, DecodeErrorReason.UNKNOWN_ID),
        ((-1, bytes(8)), {}, DecodeErrorReason.UNKNOWN_ID),
        ((0x800, bytes(8)), {}, DecodeErrorReason.UNKNOWN_ID),
        ((0x20000000, bytes(8)), {"is_extended_id": True}, DecodeErrorReason.UNKNOWN_ID),
        ((0x021, None), {}, DecodeErrorReason.UNDECODABLE),
        ((0x021, "text"), {}, DecodeErrorReason.UNDECODABLE),
        ((0x021, bytes(64)), {}, DecodeErrorReason.WRONG_DLC),
    ],
)
def test_decode_odd_inputs_are_defined_outcomes(
    args: tuple[Any, ...], kwargs: dict[str, Any], reason: DecodeErrorReason
) -> None:
    result = decode(*args, **kwargs)
    assert isinstance(result, DecodeError)
    assert result.reason is reason


def test_decode_accepts_bytearray_and_memoryview() -> None:
    data = struct.pack("<ff", 1.0, 2.0)
    expected = decode(0x029, data)
    assert decode(0x029, bytearray(data)) == expected
    assert decode(0x029, memoryview(data)) == expected


def test_decode_does_not_search_the_database_per_frame(monkeypatch: pytest.MonkeyPatch) -> None:
    def forbidden(*_args: Any, **_kwargs: Any) -> Any:
        raise AssertionError("hot path must use the precomputed id table")

    monkeypatch.setattr(CODEC.database, "get_message_by_frame_id", forbidden)
    monkeypatch.setattr(CODEC.database, "get_message_by_name", forbidden)
    assert isinstance(decode(0x02E, bytes(8)), cs.SetInputTorque)
    assert isinstance(decode(0x7FF, bytes(8)), DecodeError)


def test_counters() -> None:
    counters = CanDecodeCounters()
    decode(0x02E, bytes(8), counters=counters)
    decode(0x029, b"", True, counters=counters)
    decode(0x02E, bytes(3), counters=counters)
    decode(0x7FF, bytes(8), counters=counters)
    decode(0x7FF, bytes(8), counters=counters)
    assert counters.as_dict() == {
        "total": 5,
        "ok": 2,
        "remote": 1,
        "errors": {
            "UNKNOWN_ID": 2,
            "WRONG_DLC": 1,
            "REMOTE_NOT_ALLOWED": 0,
            "NON_FINITE": 0,
            "BAD_VALUE": 0,
            "UNDECODABLE": 0,
        },
    }
    assert counters.error_total == 3
    assert counters.record(cs.Estop(0)) == cs.Estop(0)
    assert counters.ok == 3


@settings(max_examples=500, deadline=None)
@given(
    arbitration_id=st.one_of(
        st.integers(0, 0x7FF),
        st.integers(0, 0x7F),
        st.integers(-10, 0x3FFFFFFF),
    ),
    data=st.binary(min_size=0, max_size=12),
    is_remote=st.booleans(),
    is_extended_id=st.booleans(),
)
def test_decode_never_raises(
    arbitration_id: int, data: bytes, is_remote: bool, is_extended_id: bool
) -> None:
    counters = CanDecodeCounters()
    result = decode(
        arbitration_id, data, is_remote, is_extended_id=is_extended_id, counters=counters
    )
    assert counters.total == 1
    if isinstance(result, DecodeError):
        assert isinstance(result.reason, DecodeErrorReason)
        assert result.detail
    else:
        assert not is_extended_id
        assert 0 <= arbitration_id <= 0x7F
        assert result.node == arbitration_id >> 5


@settings(max_examples=300, deadline=None)
@given(
    node=st.sampled_from([0, 1, 2, 3]),
    command=st.sampled_from([c for c, _ in cs.iter_bindings()]),
    data=st.binary(min_size=8, max_size=8),
)
def test_random_payloads_of_known_messages(node: int, command: CommandId, data: bytes) -> None:
    arbitration_id = node << 5 | command
    length = CODEC.database.get_message_by_frame_id(arbitration_id).length
    result = decode(arbitration_id, data[:length])
    if isinstance(result, DecodeError):
        assert result.reason in (DecodeErrorReason.NON_FINITE, DecodeErrorReason.BAD_VALUE)
    else:
        assert result.node == node
        assert type(result) is TYPES[type(result).__name__]


# --- round trips ------------------------------------------------------------------------------

NODE = st.integers(0, 3)
FINITE = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, width=32)
ANY_F32 = st.floats(width=32, allow_nan=False)
FF_VEL = st.integers(-32768, 32767).map(lambda raw: raw * 0.001 * RAD_PER_TURN)
FF_TORQUE = st.integers(-32768, 32767).map(lambda raw: raw * 0.001)
U8 = st.integers(0, 255)
FLAGS = st.integers(0, 0xFFFFFFFF).map(ODriveError)

MESSAGES = st.one_of(
    st.builds(cs.Version, NODE, U8, U8, U8, U8, U8, U8, U8, U8),
    st.builds(
        cs.Heartbeat,
        NODE,
        FLAGS,
        st.sampled_from(AxisState),
        st.sampled_from(ProcedureResult),
        st.booleans(),
    ),
    st.builds(cs.Estop, NODE),
    st.builds(cs.GetError, NODE, FLAGS, FLAGS),
    st.builds(cs.SetAxisState, NODE, st.sampled_from(AxisState)),
    st.builds(cs.EncoderEstimates, NODE, ANY_F32, ANY_F32),
    st.builds(cs.SetControllerMode, NODE, st.sampled_from(ControlMode), st.sampled_from(InputMode)),
    st.builds(cs.SetInputPos, NODE, FINITE, FF_VEL, FF_TORQUE),
    st.builds(cs.SetInputVel, NODE, FINITE, FINITE),
    st.builds(cs.SetInputTorque, NODE, FINITE),
    st.builds(cs.SetLimits, NODE, FINITE, FINITE),
    st.builds(cs.Iq, NODE, ANY_F32, ANY_F32),
    st.builds(cs.Temperature, NODE, ANY_F32, ANY_F32),
    st.builds(cs.Reboot, NODE, st.sampled_from(RebootAction)),
    st.builds(cs.BusVoltageCurrent, NODE, ANY_F32, ANY_F32),
    st.builds(cs.ClearErrors, NODE, st.booleans()),
    st.builds(cs.Torques, NODE, ANY_F32, ANY_F32),
    st.builds(cs.Powers, NODE, ANY_F32, ANY_F32),
    st.builds(
        RemoteRequest,
        NODE,
        st.sampled_from(
            [
                CommandId.GET_VERSION,
                CommandId.HEARTBEAT,
                CommandId.GET_ERROR,
                CommandId.GET_ENCODER_ESTIMATES,
                CommandId.GET_IQ,
                CommandId.GET_TEMPERATURE,
                CommandId.GET_BUS_VOLTAGE_CURRENT,
                CommandId.GET_TORQUES,
                CommandId.GET_POWERS,
            ]
        ),
        st.booleans(),
    ),
)


def _close(a: Any, b: Any) -> bool:
    if isinstance(a, float):
        return a == pytest.approx(b, rel=1e-6, abs=1e-9)
    return a == b and type(a) is type(b)


@settings(max_examples=1000, deadline=None)
@given(MESSAGES)
def test_encode_decode_round_trip(msg: Any) -> None:
    frame = encode_frame(msg)
    back = decode(frame.arbitration_id, frame.data, frame.is_remote_frame)
    assert type(back) is type(msg)
    assert back.node == msg.node
    for name, value in message_fields(msg).items():
        got = message_fields(back)[name]
        if isinstance(value, IntFlag | IntEnum):
            assert got == value and type(got) is type(value), name
        else:
            assert _close(got, value), (name, got, value)
    assert encode_frame(back) == frame


@settings(max_examples=300, deadline=None)
@given(raw=st.binary(min_size=8, max_size=8), node=NODE)
def test_wire_bytes_survive_decode_encode(raw: bytes, node: int) -> None:
    t_pos, t_vel = struct.unpack("<ff", raw)
    if math.isnan(t_pos) or math.isnan(t_vel):
        return
    msg = decode(node << 5 | CommandId.GET_ENCODER_ESTIMATES, raw)
    assert encode(msg) == (node << 5 | CommandId.GET_ENCODER_ESTIMATES, raw)


# --- extra DBC files --------------------------------------------------------------------------

PROJECT_DBC = """VERSION ""

NS_ :

BS_:

BU_: Board NavUnit

BO_ 256 Nav_Base_Attitude: 8 NavUnit
 SG_ Roll : 0|16@1- (0.0001,0) [-3.2768|3.2767] "rad" Board
 SG_ Pitch : 16|16@1- (0.0001,0) [-3.2768|3.2767] "rad" Board
 SG_ Yaw : 32|16@1- (0.0001,0) [-3.2768|3.2767] "rad" Board
 SG_ Counter : 48|8@1+ (1,0) [0|255] "" Board

BO_ 2566848512 Board_Status_Ext: 2 Board
 SG_ Mode : 0|8@1+ (1,0) [0|255] "" NavUnit

CM_ BO_ 256 "Base attitude from the navigation unit.";
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="ascii")
    return path


def test_extra_dbc_merges_into_one_database(tmp_path: Path) -> None:
    codec = CanSimpleCodec.with_dbc_files(_write(tmp_path, "project.dbc", PROJECT_DBC))
    assert codec.nodes == (0, 1, 2, 3)
    assert len(codec.database.messages) == len(CODEC.database.messages) + 2
    data = struct.pack("<hhhB", 1000, -2000, 31415, 7) + b"\x00"
    msg = codec.decode(0x100, data)
    assert isinstance(msg, SignalsMessage)
    assert msg.name == "Nav_Base_Attitude"
    assert msg.signals["Roll"] == pytest.approx(0.1)
    assert msg.signals["Pitch"] == pytest.approx(-0.2)
    assert msg.signals["Counter"] == 7
    assert codec.encode(msg) == (0x100, data)
    ext = codec.decode(0x18FF0000, b"\x05\x00", is_extended_id=True)
    assert isinstance(ext, SignalsMessage)
    assert ext.signals["Mode"] == 5
    assert codec.encode_frame(ext).is_extended_id
    assert isinstance(codec.decode(0x02E, bytes(8)), cs.SetInputTorque)
    remote = codec.decode(0x100, b"", True)
    assert isinstance(remote, DecodeError)
    assert remote.reason is DecodeErrorReason.REMOTE_NOT_ALLOWED
    assert isinstance(CODEC.decode(0x100, data), DecodeError)


def test_extra_dbc_must_stay_out_of_the_odrive_range(tmp_path: Path) -> None:
    clash = PROJECT_DBC.replace("BO_ 256 ", "BO_ 33 ").replace("CM_ BO_ 256 ", "CM_ BO_ 33 ")
    with pytest.raises(ValueError, match="0x021, inside 0x000-0x07F"):
        load_database(_write(tmp_path, "clash.dbc", clash))


def test_extra_dbc_must_not_reuse_ids_or_names(tmp_path: Path) -> None:
    first = _write(tmp_path, "a.dbc", PROJECT_DBC)
    with pytest.raises(ValueError, match="reuses id 0x100"):
        load_database(first, first)
    renamed = PROJECT_DBC.replace("BO_ 256 Nav_Base_Attitude", "BO_ 257 Nav_Base_Attitude")
    renamed = renamed.replace("BO_ 2566848512 ", "BO_ 2566848513 ")
    with pytest.raises(ValueError, match="name Nav_Base_Attitude is already defined"):
        load_database(first, _write(tmp_path, "b.dbc", renamed))


def test_signals_message_encode_checks_name_and_id(tmp_path: Path) -> None:
    codec = CanSimpleCodec.with_dbc_files(_write(tmp_path, "project.dbc", PROJECT_DBC))
    with pytest.raises(ValueError, match=r"SignalsMessage\.name"):
        codec.encode(SignalsMessage(0x100, "Nope", {}))
    with pytest.raises(ValueError, match=r"SignalsMessage\.arbitration_id"):
        codec.encode(SignalsMessage(0x101, "Nav_Base_Attitude", {}))


# --- python-can ------------------------------------------------------------------------------


def test_round_trip_over_a_python_can_virtual_bus() -> None:
    can = pytest.importorskip("can")
    channel = f"losbench-{uuid.uuid4().hex}"
    sent = [
        cs.SetInputTorque(2, 0.25),
        cs.SetAxisState(0, AxisState.CLOSED_LOOP_CONTROL),
        cs.SetControllerMode(1, ControlMode.TORQUE_CONTROL, InputMode.PASSTHROUGH),
        cs.Heartbeat(3, ODriveError.WATCHDOG_TIMER_EXPIRED, AxisState.IDLE, ProcedureResult(0), 1),
        cs.EncoderEstimates(1, 0.5 * RAD_PER_TURN, -0.25 * RAD_PER_TURN),
        cs.Estop(1),
        cs.ClearErrors(2, True),
        RemoteRequest(1, CommandId.GET_ENCODER_ESTIMATES),
    ]
    with (
        can.Bus(interface="virtual", channel=channel, receive_own_messages=False) as tx,
        can.Bus(interface="virtual", channel=channel, receive_own_messages=False) as rx,
    ):
        for msg in sent:
            frame = encode_frame(msg)
            tx.send(
                can.Message(
                    arbitration_id=frame.arbitration_id,
                    data=frame.data,
                    is_extended_id=frame.is_extended_id,
                    is_remote_frame=frame.is_remote_frame,
                    dlc=frame.dlc,
                )
            )
        received = []
        for _ in sent:
            message = rx.recv(timeout=2.0)
            assert message is not None, "frame lost on the virtual bus"
            received.append(decode_frame(message))
    expected = [decode(*encode(m)) if not isinstance(m, RemoteRequest) else m for m in sent]
    assert received == expected
    assert received[3] == cs.Heartbeat(
        3, ODriveError.WATCHDOG_TIMER_EXPIRED, AxisState.IDLE, ProcedureResult.SUCCESS, True
    )


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_struct_fast_path_packs_exactly_as_cantools(data) -> None:
    """The packer derived from the DBC gives cantools' bytes for every message that has one."""
    from protocols.cansimple import CODEC

    entries = [e for e in CODEC._entries.values() if e.packer is not None]
    assert len(entries) >= 4 * 8, "every command of every node has a fast path"
    entry = data.draw(st.sampled_from(entries))
    layout, names = entry.packer
    raw = {}
    for sig in entry.message.signals:
        if sig.is_float:
            raw[sig.name] = data.draw(st.floats(width=32, allow_nan=False, allow_infinity=False))
        else:
            lo = -(1 << (sig.length - 1)) if sig.is_signed else 0
            hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
            raw[sig.name] = data.draw(st.integers(lo, hi))
    want = entry.message.encode(raw, scaling=False, padding=False, strict=False)
    assert layout.pack(*(raw[n] for n in names)) == bytes(want)


def test_only_integer_ids_decode() -> None:
    """A float or bool id is not an id, even where it equals one (288.0 == 0x120, True == 1)."""
    import numpy as np

    data = struct.pack("<f", 0.5) + bytes(4)
    for bad in (78.0, True, "0x04E", None):
        result = decode(bad, data)
        assert isinstance(result, DecodeError), bad
        assert result.reason is DecodeErrorReason.UNKNOWN_ID, bad
    good = decode(np.int64(0x04E), data)
    assert type(good).__name__ == "SetInputTorque" and good.torque_nm == 0.5


def test_minimal_dlc_sends_only_the_bytes_the_signals_use() -> None:
    from protocols.cansimple import SetAxisState, SetInputTorque, decode, encode
    from protocols.odrive_enums import AxisState

    arb, data = encode(SetInputTorque(2, 1.25), minimal_dlc=True)
    assert len(data) == 4 and data == encode(SetInputTorque(2, 1.25))[1][:4]
    got = decode(arb, data)
    assert isinstance(got, SetInputTorque) and got.torque_nm == 1.25
    assert len(encode(SetAxisState(1, AxisState.CLOSED_LOOP_CONTROL), minimal_dlc=True)[1]) == 4
