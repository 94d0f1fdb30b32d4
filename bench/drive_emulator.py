"""Emulation of the four ODrive drives (nodes 0..3 = OA, OE, IE, IA) as a board sees them on CAN.

Pure state, no I/O: :class:`DriveNode` is one drive's ODrive 0.6 axis state machine as far as
CANSimple shows it; :class:`DriveBank` routes frames to the nodes, collects what they send, and
reports the bus load of its configuration. The caller moves frames (python-can, lockstep harness)
and feeds the plant with :attr:`DriveBank.torques`.

State machine of one node (what a board can observe of a 0.6.x axis):

* Boot: IDLE, no errors, procedure result SUCCESS, control mode POSITION_CONTROL + PASSTHROUGH
  (ODrive's default), stored torque 0.
* Set_Axis_State(CLOSED_LOOP_CONTROL): from IDLE with no error latched → CLOSED_LOOP_CONTROL,
  procedure result BUSY (a 0.6 drive reports the closed-loop "procedure" as running), watchdog
  started. With an error latched the drive disarms at once: it stays IDLE, procedure result
  DISARMED (the board must send Clear_Errors first). Already in closed loop: no change.
* Set_Axis_State(IDLE): → IDLE; procedure result CANCELLED if it left closed loop.
* Set_Axis_State(UNDEFINED or STARTUP_SEQUENCE): ignored (UNDEFINED means "no request" in the
  firmware; the startup sequence has already run), counted ``ignored_states``.
* Set_Axis_State(any calibration, homing, lock-in, ...): the emulated drive is calibrated and
  has no motor to spin; the request is refused, the axis state is unchanged and the procedure
  result becomes INVALID_STATE; counted ``refused_states``.
* Set_Controller_Mode: stored at once (also in closed loop). Torque input applies only with
  TORQUE_CONTROL + PASSTHROUGH.
* Set_Input_Torque: stored, clamped to ±torque_limit (over-limit commands counted ``over_limit``,
  the drive raises no error, as ODrive's torque limit); feeds the watchdog. A torque received
  while the drive would not apply it (not closed loop, or not torque + passthrough) is stored
  and counted ``torque_not_applied``. NaN/inf arrive from the codec as DecodeError(NON_FINITE):
  ignored (they neither change the setpoint nor feed the watchdog), counted ``non_finite``.
* Watchdog: in closed loop, no Set_Input_Torque for more than ``watchdog_s`` → IDLE with
  WATCHDOG_TIMER_EXPIRED latched (heartbeat axis_error), procedure result DISARMED.
  ``watchdog_s=None`` disables it (ODrive's ``enable_watchdog = False``).
* Estop: → IDLE with ESTOP_REQUESTED latched, procedure result DISARMED.
* Clear_Errors: clears the active errors and the disarm reason (state unchanged).
* Any disarm zeroes the stored torque, so a re-arm never applies a stale setpoint.
* Remote requests (RTR, or DLC-0 data frames) for Heartbeat, Get_Encoder_Estimates, Get_Error,
  Get_Iq, Get_Torques, Get_Bus_Voltage_Current, Get_Temperature, Get_Powers and Get_Version are
  answered at once with the current values (encoder values are those of the last tick).
* Other commands (Set_Input_Pos/Vel, Set_Limits, Reboot) are not emulated: ignored, counted
  ``unsupported``; drive → host messages heard from the bus are ignored, counted ``foreign``.

The heartbeat's axis_error is ``active_errors | disarm_reason`` as in 0.6. Fault hooks:
:meth:`DriveNode.inject_error` (latched, the axis disarms), :meth:`DriveNode.go_idle`, and the
``drop_encoder`` / ``drop_heartbeat`` / ``silenced`` flags, which stop the cyclic messages (the
first two) or everything the node sends (the last one); remote requests are still answered
unless the node is silenced.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from protocols.board_messages import decode_any_frame
from protocols.busload import BusLoad, BusMessage, bus_load
from protocols.cansimple import (
    CODEC,
    BusVoltageCurrent,
    CanSimpleMessage,
    ClearErrors,
    DecodeError,
    DecodeErrorReason,
    EncoderEstimates,
    Estop,
    Frame,
    FrameLike,
    GetError,
    Heartbeat,
    Iq,
    Powers,
    RemoteRequest,
    SetAxisState,
    SetControllerMode,
    SetInputTorque,
    Temperature,
    Torques,
    Version,
    encode_frame,
)
from protocols.odrive_enums import (
    AxisState,
    CommandId,
    ControlMode,
    InputMode,
    ODriveError,
    ProcedureResult,
    arbitration_id,
)

NODE_NAMES = ("OA", "OE", "IE", "IA")
"""Gimbal axis of each node id."""

_IGNORED_STATES = frozenset({AxisState.UNDEFINED, AxisState.STARTUP_SEQUENCE})
_EPS = 1e-9
_DRIVE_REPORTS = (
    Heartbeat,
    EncoderEstimates,
    GetError,
    Iq,
    Torques,
    Version,
    BusVoltageCurrent,
    Temperature,
    Powers,
)


@dataclass
class DriveCounters:
    """What one node heard and sent (stable keys for reports via :meth:`as_dict`)."""

    messages: int = 0
    torque_commands: int = 0
    over_limit: int = 0
    non_finite: int = 0
    bad_frames: int = 0
    torque_not_applied: int = 0
    refused_states: int = 0
    ignored_states: int = 0
    unsupported: int = 0
    foreign: int = 0
    remote_requests: int = 0
    watchdog_trips: int = 0
    estops: int = 0
    heartbeats_sent: int = 0
    encoders_sent: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class _Periodic:
    """Due times ``t0 + k / rate_hz`` from the first tick on, without drift; one send per tick."""

    def __init__(self, rate_hz: float) -> None:
        self.period = 1.0 / rate_hz if rate_hz > 0 else math.inf
        self._t0: float | None = None
        self._k = 0

    def due(self, t: float) -> bool:
        if math.isinf(self.period):
            return False
        if self._t0 is None:
            self._t0 = t
        if t - (self._t0 + self._k * self.period) < -_EPS * max(1.0, self.period):
            return False
        # the next due instant after t (skips missed periods after a long gap)
        self._k = math.floor((t - self._t0) / self.period + 1e-6) + 1
        return True


def _check_rate(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number in Hz, got {value!r}")
    if value < 0:
        raise ValueError(f"{name} must be >= 0 Hz, got {value!r}")
    return float(value)


class DriveNode:
    """One emulated ODrive axis on CANSimple node ``node`` (see the module docstring).

    ``torque_limit_nm`` clamps commands [N·m]; ``watchdog_s`` [s] (None: off); heartbeat and
    encoder-estimate rates [Hz] (0: not sent); ``torque_constant_nm_per_a`` [N·m/A] for Get_Iq;
    ``bus_voltage_v`` [V] for Get_Bus_Voltage_Current (bus current = mechanical power / voltage).
    """

    def __init__(
        self,
        node: int,
        torque_limit_nm: float,
        watchdog_s: float | None = 0.1,
        heartbeat_hz: float = 10,
        encoder_hz: float = 250,
        *,
        torque_constant_nm_per_a: float = 1.0,
        bus_voltage_v: float = 24.0,
        temperature_c: float = 25.0,
    ) -> None:
        arbitration_id(node, 0)  # ValueError for a node outside 0..63
        if not (math.isfinite(torque_limit_nm) and torque_limit_nm >= 0):
            raise ValueError(f"torque_limit_nm must be >= 0 and finite, got {torque_limit_nm!r}")
        if watchdog_s is not None and not (math.isfinite(watchdog_s) and watchdog_s > 0):
            raise ValueError(f"watchdog_s must be > 0 s or None, got {watchdog_s!r}")
        if not (math.isfinite(torque_constant_nm_per_a) and torque_constant_nm_per_a > 0):
            raise ValueError("torque_constant_nm_per_a must be > 0")
        self.node = node
        self.torque_limit_nm = float(torque_limit_nm)
        self.watchdog_s = watchdog_s
        self.heartbeat_hz = _check_rate("heartbeat_hz", heartbeat_hz)
        self.encoder_hz = _check_rate("encoder_hz", encoder_hz)
        self.torque_constant_nm_per_a = float(torque_constant_nm_per_a)
        self.bus_voltage_v = float(bus_voltage_v)
        self.temperature_c = float(temperature_c)
        self.state = AxisState.IDLE
        self.procedure_result = ProcedureResult.SUCCESS
        self.active_errors = ODriveError.NONE
        self.disarm_reason = ODriveError.NONE
        self.control_mode = ControlMode.POSITION_CONTROL
        self.input_mode = InputMode.PASSTHROUGH
        self.input_torque_nm = 0.0
        """Stored torque setpoint after the clamp [N·m]."""
        self.pos_rad = 0.0
        self.vel_rad_s = 0.0
        self.drop_encoder = False
        self.drop_heartbeat = False
        self.silenced = False
        self.counters = DriveCounters()
        self._last_torque_t = 0.0
        self._heartbeat = _Periodic(self.heartbeat_hz)
        self._encoder = _Periodic(self.encoder_hz)

    # --- what the plant and the board see ------------------------------------------------------

    @property
    def errors(self) -> ODriveError:
        """Errors the heartbeat reports: active errors | disarm reason."""
        return self.active_errors | self.disarm_reason

    @property
    def torque_mode(self) -> bool:
        return (
            self.control_mode is ControlMode.TORQUE_CONTROL
            and self.input_mode is InputMode.PASSTHROUGH
        )

    @property
    def torque_nm(self) -> float:
        """Torque the motor applies [N·m]: the setpoint in closed loop + torque mode, else 0."""
        if self.state is AxisState.CLOSED_LOOP_CONTROL and self.torque_mode:
            return self.input_torque_nm
        return 0.0

    def heartbeat(self) -> Heartbeat:
        return Heartbeat(self.node, self.errors, self.state, self.procedure_result, True)

    def encoder_estimates(self) -> EncoderEstimates:
        return EncoderEstimates(self.node, self.pos_rad, self.vel_rad_s)

    # --- input --------------------------------------------------------------------------------

    def on_message(self, msg: object, t: float) -> list[CanSimpleMessage]:
        """React to one decoded message addressed to this node at time ``t`` [s]; the replies."""
        self.counters.messages += 1
        self._check_watchdog(t)
        if isinstance(msg, DecodeError):
            if msg.reason is DecodeErrorReason.NON_FINITE:
                self.counters.non_finite += 1
            else:
                self.counters.bad_frames += 1
            return []
        if isinstance(msg, RemoteRequest):
            self.counters.remote_requests += 1
            reply = self._answer(msg.command)
            if reply is None:
                self.counters.unsupported += 1
                return []
            return [] if self.silenced else [reply]
        if isinstance(msg, SetInputTorque):
            self._set_torque(msg.torque_nm, t)
        elif isinstance(msg, SetAxisState):
            self._request_state(msg.state, t)
        elif isinstance(msg, SetControllerMode):
            self.control_mode, self.input_mode = msg.control_mode, msg.input_mode
        elif isinstance(msg, Estop):
            self.counters.estops += 1
            self._disarm(ODriveError.ESTOP_REQUESTED)
        elif isinstance(msg, ClearErrors):
            self.active_errors = self.disarm_reason = ODriveError.NONE
        elif isinstance(msg, _DRIVE_REPORTS):
            self.counters.foreign += 1
        else:
            self.counters.unsupported += 1
        return []

    def _set_torque(self, torque_nm: float, t: float) -> None:
        self.counters.torque_commands += 1
        if not math.isfinite(torque_nm):  # the codec rejects these; a hand-made message may not
            self.counters.non_finite += 1
            return
        limit = self.torque_limit_nm
        if abs(torque_nm) > limit:
            self.counters.over_limit += 1
            torque_nm = math.copysign(limit, torque_nm)
        self.input_torque_nm = float(torque_nm)
        self._last_torque_t = t
        if not (self.state is AxisState.CLOSED_LOOP_CONTROL and self.torque_mode):
            self.counters.torque_not_applied += 1

    def _request_state(self, state: AxisState, t: float) -> None:
        if state is AxisState.IDLE:
            if self.state is AxisState.CLOSED_LOOP_CONTROL:
                self.procedure_result = ProcedureResult.CANCELLED
            self._enter_idle()
        elif state is AxisState.CLOSED_LOOP_CONTROL:
            if self.errors:
                self.procedure_result = ProcedureResult.DISARMED
                self.counters.refused_states += 1
            elif self.state is not AxisState.CLOSED_LOOP_CONTROL:
                self.state = AxisState.CLOSED_LOOP_CONTROL
                self.procedure_result = ProcedureResult.BUSY
                self._last_torque_t = t
        elif state in _IGNORED_STATES:
            self.counters.ignored_states += 1
        else:
            self.procedure_result = ProcedureResult.INVALID_STATE
            self.counters.refused_states += 1

    def _answer(self, command: CommandId) -> CanSimpleMessage | None:
        n = self.node
        applied = self.torque_nm
        mech_w = applied * self.vel_rad_s
        if command is CommandId.HEARTBEAT:
            return self.heartbeat()
        if command is CommandId.GET_ENCODER_ESTIMATES:
            return self.encoder_estimates()
        if command is CommandId.GET_ERROR:
            return GetError(n, self.active_errors, self.disarm_reason)
        if command is CommandId.GET_IQ:
            kt = self.torque_constant_nm_per_a
            return Iq(n, applied / kt, applied / kt)
        if command is CommandId.GET_TORQUES:
            return Torques(n, applied, applied)
        if command is CommandId.GET_BUS_VOLTAGE_CURRENT:
            return BusVoltageCurrent(n, self.bus_voltage_v, mech_w / self.bus_voltage_v)
        if command is CommandId.GET_TEMPERATURE:
            return Temperature(n, self.temperature_c, self.temperature_c)
        if command is CommandId.GET_POWERS:
            return Powers(n, mech_w, mech_w)
        if command is CommandId.GET_VERSION:
            return Version(n, 2, 4, 4, 58, 0, 6, 10, 0)
        return None

    # --- time ---------------------------------------------------------------------------------

    def tick(self, t: float, pos_rad: float, vel_rad_s: float) -> list[CanSimpleMessage]:
        """Advance to ``t`` [s] with the plant's encoder angle [rad] and joint rate [rad/s].

        Runs the watchdog, then returns the heartbeat and encoder estimates that are due.
        """
        self.pos_rad, self.vel_rad_s = float(pos_rad), float(vel_rad_s)
        self._check_watchdog(t)
        out: list[CanSimpleMessage] = []
        if self._heartbeat.due(t) and not (self.drop_heartbeat or self.silenced):
            out.append(self.heartbeat())
            self.counters.heartbeats_sent += 1
        if self._encoder.due(t) and not (self.drop_encoder or self.silenced):
            out.append(self.encoder_estimates())
            self.counters.encoders_sent += 1
        return out

    def _check_watchdog(self, t: float) -> None:
        if (
            self.watchdog_s is not None
            and self.state is AxisState.CLOSED_LOOP_CONTROL
            and t - self._last_torque_t > self.watchdog_s + _EPS
        ):
            self.counters.watchdog_trips += 1
            self._disarm(ODriveError.WATCHDOG_TIMER_EXPIRED)

    # --- faults -------------------------------------------------------------------------------

    def _enter_idle(self) -> None:
        self.state = AxisState.IDLE
        self.input_torque_nm = 0.0

    def _disarm(self, error: ODriveError) -> None:
        self.active_errors |= error
        self.disarm_reason = error
        if self.state is not AxisState.IDLE:
            self.procedure_result = ProcedureResult.DISARMED
        self._enter_idle()

    def inject_error(self, error: ODriveError) -> None:
        """Latch ``error`` (reported in heartbeats until Clear_Errors) and disarm to IDLE."""
        if not isinstance(error, ODriveError) or not error:
            raise ValueError(f"inject_error needs a non-zero ODriveError, got {error!r}")
        self._disarm(error)

    def go_idle(self) -> None:
        """Leave closed loop unasked, without an error (procedure result CANCELLED)."""
        if self.state is not AxisState.IDLE:
            self.procedure_result = ProcedureResult.CANCELLED
        self._enter_idle()

    def bus_messages(self) -> list[BusMessage]:
        """This node's periodic frames (heartbeat, encoder estimates) for bus-load figures."""
        return [
            BusMessage(_name(self.node, CommandId.HEARTBEAT), 8, self.heartbeat_hz),
            BusMessage(_name(self.node, CommandId.GET_ENCODER_ESTIMATES), 8, self.encoder_hz),
        ]


def _name(node: int, command: CommandId) -> str:
    return CODEC.message_name(arbitration_id(node, command)) or f"node{node}_{command.name}"


@dataclass
class BankCounters:
    """Frames the bank heard: routed to a node, or ignored as another node's (a standard id
    whose CANSimple node is not in the bank), a project message, or an unknown (extended) id."""

    frames: int = 0
    routed: int = 0
    other_nodes: int = 0
    project: int = 0
    unknown: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class DriveBank:
    """The drives of the gimbal, nodes ``0 .. len(torque_limits) - 1`` (OA, OE, IE, IA).

    ``torque_limits`` [N·m] per node; ``per_node_options`` are :class:`DriveNode` keyword
    arguments, each either one value for every node or a sequence with one value per node.
    """

    def __init__(self, torque_limits: Sequence[float], **per_node_options: Any) -> None:
        limits = [float(x) for x in torque_limits]
        if not 1 <= len(limits) <= len(CODEC.nodes):
            raise ValueError(f"torque_limits: need 1..{len(CODEC.nodes)} nodes, got {len(limits)}")
        n = len(limits)
        per_node: list[dict[str, Any]] = [{} for _ in range(n)]
        for key, value in per_node_options.items():
            if isinstance(value, list | tuple | np.ndarray):
                if len(value) != n:
                    raise ValueError(f"{key}: {len(value)} values for {n} nodes")
                for i in range(n):
                    per_node[i][key] = value[i]
            else:
                for i in range(n):
                    per_node[i][key] = value
        self.nodes: tuple[DriveNode, ...] = tuple(
            DriveNode(i, limits[i], **per_node[i]) for i in range(n)
        )
        self.counters = BankCounters()

    def __getitem__(self, node: int) -> DriveNode:
        return self.nodes[node]

    def __len__(self) -> int:
        return len(self.nodes)

    # --- wire ---------------------------------------------------------------------------------

    def on_frame(self, frame: FrameLike, t: float) -> list[CanSimpleMessage]:
        """Decode one frame heard at ``t`` [s] and route it to its node; the replies to send."""
        self.counters.frames += 1
        msg = decode_any_frame(frame)
        node = self._node_of(msg)
        if node is None:
            return []
        self.counters.routed += 1
        return self.nodes[node].on_message(msg, t)

    def on_message(self, msg: object, t: float) -> list[CanSimpleMessage]:
        """Route an already decoded message (lockstep harness without frames); the replies."""
        self.counters.frames += 1
        node = self._node_of(msg)
        if node is None:
            return []
        self.counters.routed += 1
        return self.nodes[node].on_message(msg, t)

    def _node_of(self, msg: object) -> int | None:
        if isinstance(msg, DecodeError):
            if msg.node is None:  # extended or malformed id
                self.counters.unknown += 1
                return None
            node = msg.node  # a frame of ours that did not decode: the node counts it
        else:
            node = getattr(msg, "node", None)
            if not isinstance(node, int):
                self.counters.project += 1
                return None
        if not 0 <= node < len(self.nodes):
            self.counters.other_nodes += 1
            return None
        return node

    def tick(
        self, t: float, positions: Sequence[float], velocities: Sequence[float]
    ) -> list[CanSimpleMessage]:
        """Advance every node to ``t`` [s] with encoder angles [rad] and joint rates [rad/s]."""
        if len(positions) != len(self.nodes) or len(velocities) != len(self.nodes):
            raise ValueError(f"tick needs {len(self.nodes)} positions and velocities")
        out: list[CanSimpleMessage] = []
        for node, pos, vel in zip(self.nodes, positions, velocities, strict=True):
            out.extend(node.tick(t, pos, vel))
        return out

    @property
    def torques(self) -> np.ndarray:
        """Torque each motor applies [N·m], shape (n,)."""
        return np.array([node.torque_nm for node in self.nodes])

    @property
    def states(self) -> tuple[AxisState, ...]:
        return tuple(node.state for node in self.nodes)

    # --- faults -------------------------------------------------------------------------------

    def inject_error(self, node: int, error: ODriveError) -> None:
        """Node ``node`` latches ``error`` and disarms (see :meth:`DriveNode.inject_error`)."""
        self.nodes[node].inject_error(error)

    def go_idle(self, node: int) -> None:
        self.nodes[node].go_idle()

    def drop_encoder(self, node: int, on: bool = True) -> None:
        """Stop (or resume) node ``node``'s cyclic encoder estimates."""
        self.nodes[node].drop_encoder = bool(on)

    def drop_heartbeat(self, node: int, on: bool = True) -> None:
        """Stop (or resume) node ``node``'s heartbeats."""
        self.nodes[node].drop_heartbeat = bool(on)

    def silence(self, on: bool = True) -> None:
        """Every node stops (or resumes) sending anything, replies included."""
        for node in self.nodes:
            node.silenced = bool(on)

    # --- bus load -----------------------------------------------------------------------------

    def bus_messages(self, board_torque_hz: float = 1000, torque_dlc: int = 8) -> list[BusMessage]:
        """Periodic frames of this configuration: drive messages plus the board's torques
        (`torque_dlc` 4 for a board that sends only the torque's bytes)."""
        rate = _check_rate("board_torque_hz", board_torque_hz)
        out: list[BusMessage] = []
        for node in self.nodes:
            out.extend(node.bus_messages())
            out.append(BusMessage(_name(node.node, CommandId.SET_INPUT_TORQUE), torque_dlc, rate))
        return out

    def bus_load(self, bitrate: float = 1_000_000, board_torque_hz: float = 1000) -> BusLoad:
        """Nominal and worst-case load of this configuration on a bus of ``bitrate`` bit/s."""
        return bus_load(self.bus_messages(board_torque_hz), bitrate)

    def check_bus_load(
        self,
        limit_percent: float = 100.0,
        bitrate: float = 1_000_000,
        board_torque_hz: float = 1000,
    ) -> BusLoad:
        """The load, or ValueError naming the heaviest messages when the worst case is over."""
        from bench.bus_budget import check_load

        return check_load(self.bus_messages(board_torque_hz), limit_percent, bitrate)


def to_frames(messages: Iterable[CanSimpleMessage]) -> list[Frame]:
    """Encode drive messages for the wire (:func:`protocols.cansimple.encode_frame`)."""
    return [encode_frame(m) for m in messages]


__all__ = [
    "NODE_NAMES",
    "BankCounters",
    "DriveBank",
    "DriveCounters",
    "DriveNode",
    "to_frames",
]
