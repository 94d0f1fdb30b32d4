"""The emulated controller board's firmware: a pure state machine fed bytes and CAN messages.

It never touches a port: `BoardFirmware` takes what arrived (serial bytes from the gyro, decoded
CAN messages, the time) and returns what the board sends (`Outbox`: serial bytes, CAN messages).
`controllers.board_runner` is the I/O edge that connects it to a real serial port and CAN bus,
so the bench reaches it exactly as it reaches a real board.

Start-up, as a real board: BOOT → CONFIG_GYRO (ASCII configuration of the unit, then wait for
valid frames: a unit sends invalid frames after a change) → ARMING (each drive to torque control,
passthrough, closed loop; wait for every heartbeat to report closed loop without error) →
RUNNING (a control tick per gyro frame: torque commands to the four drives). Faults (gyro frames
missing or failing CRC beyond their budget, a drive error or a drive gone idle, a heartbeat or
encoder stream lost, navigation lost in POSITION mode) → FAULT: torques zero, drives idle, the
fault latched in Board_Status. Board_Control CLEAR_FAULTS or REARM arms again; GO_SAFE idles.

Broken variants (`BoardConfig.variant`) exist to prove the bench fails a bad board: wrong sign on
one axis, unstable (loop gain multiplied), silent (sends nothing), late (torques delayed), noisy
(torque noise).
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass, field

from controllers.position import PositionController, PositionGains
from controllers.stabilizer import AxisModel, CascadedStabilizer, StabilizerGains
from protocols.board_messages import (
    BoardCommand,
    BoardControl,
    BoardFault,
    BoardLosCommand,
    BoardMode,
    BoardState,
    BoardStatus,
    ControlAction,
    NavAssembler,
    NavSample,
)
from protocols.cansimple import (
    ClearErrors,
    DecodeError,
    EncoderEstimates,
    Heartbeat,
    SetAxisState,
    SetControllerMode,
    SetInputTorque,
)
from protocols.kvh_commands import (
    SetConfigMode,
    SetDataRate,
    SetRotationFormat,
    SetTemperatureUnits,
    format_command,
)
from protocols.kvh_frame import FormatAFrame, RotationFormat, TemperatureUnits
from protocols.kvh_stream import FormatAStreamDecoder
from protocols.odrive_enums import AxisState, ControlMode, InputMode

N_AXES = 4
VARIANTS = ("none", "wrong_sign", "unstable", "silent", "late", "noisy")
POSITION_LAW = {"stabilizer": "pid", "position": "pid", "thesis_pid": "thesis_pid", "smc": "smc"}
"""Joint-position law of each controller (STEP mode always; HOLD too for the thesis-style)."""
CONTROLLERS = tuple(POSITION_LAW)


@dataclass(frozen=True)
class BoardConfig:
    """Everything the firmware is built with. Times in s, rates in Hz."""

    axes: tuple[AxisModel, AxisModel, AxisModel, AxisModel]
    controller: str = "stabilizer"
    """Control law for HOLD/FOLLOW: "stabilizer" (cascaded gyro), or one of the thesis's way,
    per-axis position loops with set points from the base attitude: "position" (tuned PID),
    "thesis_pid" (Table 5.1 gains) or "smc" (sliding mode)."""
    gyro_rate_hz: int = 1000
    gyro_timeout_s: float = 0.005
    gyro_crc_budget: int = 3
    """Consecutive CRC failures tolerated before GYRO_CRC."""
    heartbeat_timeout_s: float = 0.35
    encoder_timeout_s: float = 0.05
    nav_timeout_s: float = 0.05
    arming_timeout_s: float = 1.0
    valid_frames_to_run: int = 5
    status_every_ticks: int = 20
    stabilizer: StabilizerGains = field(default_factory=StabilizerGains)
    position: PositionGains = field(default_factory=PositionGains)
    minimal_dlc: bool = True
    """Send commands with only the bytes their signals use (Set_Input_Torque: 4, not 8): with
    the nav unit at 100 Hz and the board's status, that takes the bus's worst case from 74 % to
    about 61 %, under DESIGN.md's 70 %, at a torque every gyro frame."""
    mass_matrix: tuple[tuple[float, ...], ...] | None = None
    """The joints' mass matrix [kg·m²] (OA, OE, IE, IA) the board identified: decouples the
    position loops (see controllers.position); None: per-joint loops."""
    variant: str = "none"
    variant_axis: int = 2
    unstable_gain: float = 8.0
    late_ticks: int = 20
    noise_nm: float = 2.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant {self.variant!r}; known: {', '.join(VARIANTS)}")
        if self.controller not in CONTROLLERS:
            raise ValueError(
                f"unknown controller {self.controller!r}; known: {', '.join(CONTROLLERS)}"
            )


@dataclass
class Outbox:
    """What the board sends after one input: gyro-port bytes and CAN messages, in order."""

    serial: list[bytes] = field(default_factory=list)
    can: list[object] = field(default_factory=list)

    def extend(self, other: Outbox) -> None:
        self.serial += other.serial
        self.can += other.can


TRACE_COLUMNS: tuple[str, ...] = (
    "t_s",
    "gyro_seq",
    *(f"gyro_{a}_rad_s" for a in "xyz"),
    *(f"enc_{j}_rad" for j in ("oa", "oe", "ie", "ia")),
    *(f"vel_{j}_rad_s" for j in ("oa", "oe", "ie", "ia")),
    *(f"enc_age_{j}_s" for j in ("oa", "oe", "ie", "ia")),
    *(f"torque_{j}_nm" for j in ("oa", "oe", "ie", "ia")),
)
"""What the board saw and did on each control tick, when tracing (`BoardFirmware.trace`)."""

STALE_ENCODER_S = 0.006
"""An estimate older than this is stale: 1.5 periods of the drives' default 250 Hz."""


@dataclass
class BoardTiming:
    """The board's own loop timing, measured by its runner (s)."""

    ticks: int = 0
    last_cycle_s: float = 0.0
    max_cycle_s: float = 0.0
    max_since_status_s: float = 0.0
    encoder_age_max_s: float = 0.0
    """Oldest joint estimate a control tick had to use (now − its arrival)."""
    stale_encoder_ticks: int = 0
    """Control ticks that used an estimate older than `STALE_ENCODER_S`."""

    def record(self, cycle_s: float) -> None:
        self.ticks += 1
        self.last_cycle_s = cycle_s
        self.max_cycle_s = max(self.max_cycle_s, cycle_s)
        self.max_since_status_s = max(self.max_since_status_s, cycle_s)


class BoardFirmware:
    """The board. Call `start`, then `on_serial`, `on_can` and `poll` as things happen."""

    def __init__(self, config: BoardConfig) -> None:
        self.config = config
        self.dt = 1.0 / config.gyro_rate_hz
        self.state = BoardState.BOOT
        self.mode = BoardMode.HOLD
        self.faults = BoardFault(0)
        self.decoder = FormatAStreamDecoder(RotationFormat.RATE, TemperatureUnits.CELSIUS)
        self.stabilizer = CascadedStabilizer(config.axes, config.stabilizer, self.dt)
        self.position = PositionController(
            config.axes,
            config.position,
            self.dt,
            law=POSITION_LAW[config.controller],
            mass_matrix=config.mass_matrix,
        )
        self.nav = NavAssembler()
        self.timing = BoardTiming()
        self._rng = random.Random(config.seed)
        self._late: deque[list[float]] = deque()
        self._enc_pos = [0.0] * N_AXES
        self._enc_vel = [0.0] * N_AXES
        self._enc_time = [-math.inf] * N_AXES
        self._law_t = -math.inf
        self._hb_time = [-math.inf] * N_AXES
        self._hb_state = [AxisState.UNDEFINED] * N_AXES
        self._last_frame_t = -math.inf
        self._crc_seen = 0
        self._crc_run = 0
        self._valid_run = 0
        self._state_t = 0.0
        self._status_counter = 0
        self._tick_count = 0
        self._status_t = -math.inf
        self._now = 0.0
        self.trace: list[tuple[float, ...]] | None = None
        """If a list: one row per control tick, `TRACE_COLUMNS`."""
        self._set_points = [0.0] * N_AXES
        self._los_cmd = (0.0, 0.0)
        self._nav_sample: NavSample | None = None
        self._nav_time = -math.inf
        self.counters = {"frames": 0, "invalid_frames": 0, "can_in": 0, "can_bad": 0, "commands": 0}

    # --- inputs --------------------------------------------------------------------------------

    def start(self, t: float) -> Outbox:
        """Power-on: configure the gyro over its serial line."""
        out = Outbox()
        if self._silent:
            return out
        for cmd in (
            SetConfigMode(True),
            SetDataRate(self.config.gyro_rate_hz),
            SetRotationFormat(RotationFormat.RATE),
            SetTemperatureUnits(TemperatureUnits.CELSIUS),
            SetConfigMode(False),
        ):
            out.serial.append(format_command(cmd))
        self._enter(BoardState.CONFIG_GYRO, t)
        self._last_frame_t = t
        return out

    def on_serial(self, data: bytes, t: float) -> Outbox:
        """Bytes from the gyro line; every complete frame is one control tick."""
        self._now = t
        out = Outbox()
        for frame in self.decoder.feed(data):
            out.extend(self._on_frame(frame, t))
        crc = self.decoder.counters.crc_errors
        if crc > self._crc_seen:
            self._crc_run += crc - self._crc_seen
            self._crc_seen = crc
            if self._crc_run >= self.config.gyro_crc_budget and self._armed_or_running():
                out.extend(self._fault(BoardFault.GYRO_CRC, t))
        return out

    def on_can(self, msg: object, t: float) -> Outbox:
        """A decoded CAN message (ODrive or project) that reached the board."""
        self._now = t
        self.counters["can_in"] += 1
        out = Outbox()
        if isinstance(msg, DecodeError):
            self.counters["can_bad"] += 1
        elif isinstance(msg, Heartbeat):
            if msg.node < N_AXES:
                self._hb_time[msg.node] = t
                self._hb_state[msg.node] = msg.axis_state
                if self.state is BoardState.RUNNING:
                    if msg.axis_error:
                        out.extend(self._fault(BoardFault.DRIVE_ERROR, t))
                    elif msg.axis_state is not AxisState.CLOSED_LOOP_CONTROL:
                        out.extend(self._fault(BoardFault.DRIVE_IDLE, t))
        elif isinstance(msg, EncoderEstimates):
            if msg.node < N_AXES:
                n = msg.node
                self._enc_pos[n] = msg.pos_rad
                self._enc_vel[n] = msg.vel_rad_s
                self._enc_time[n] = t
        elif isinstance(msg, BoardCommand):
            self.counters["commands"] += 1
            self._command(msg)
        elif isinstance(msg, BoardLosCommand):
            self._los_cmd = (msg.los_pitch_rad, msg.los_yaw_rad)
        elif isinstance(msg, BoardControl):
            out.extend(self._control(msg.action, t))
        else:
            sample = self.nav.feed(msg)
            if sample is not None:
                self._nav_sample, self._nav_time = sample, t
        return out

    def poll(self, t: float) -> Outbox:
        """Time passing with nothing arriving: timeouts, arming progress, periodic status."""
        self._now = t
        out = Outbox()
        if self._silent:
            return out
        c = self.config
        if self.state in (BoardState.FAULT, BoardState.SAFE_IDLE) and (
            t - self._status_t >= c.status_every_ticks / c.gyro_rate_hz
        ):
            out.can.append(self._status())
        if self.state is BoardState.CONFIG_GYRO and t - self._state_t > c.arming_timeout_s:
            out.extend(self._fault(BoardFault.GYRO_TIMEOUT, t))
        if self.state is BoardState.ARMING:
            if all(s is AxisState.CLOSED_LOOP_CONTROL for s in self._hb_state) and all(
                t - h <= c.heartbeat_timeout_s for h in self._hb_time
            ):
                self._begin_running(t)
            elif t - self._state_t > c.arming_timeout_s:
                lost = any(t - h > c.heartbeat_timeout_s for h in self._hb_time)
                out.extend(
                    self._fault(BoardFault.HEARTBEAT_LOST if lost else BoardFault.DRIVE_IDLE, t)
                )
        if self.state in (BoardState.ARMING, BoardState.RUNNING):
            if t - self._last_frame_t > c.gyro_timeout_s:
                out.extend(self._fault(BoardFault.GYRO_TIMEOUT, t))
            elif any(t - h > c.heartbeat_timeout_s for h in self._hb_time) and (
                self.state is BoardState.RUNNING
            ):
                out.extend(self._fault(BoardFault.HEARTBEAT_LOST, t))
            elif self.state is BoardState.RUNNING and any(
                t - e > c.encoder_timeout_s for e in self._enc_time
            ):
                out.extend(self._fault(BoardFault.ENCODER_TIMEOUT, t))
            elif (
                self.state is BoardState.RUNNING
                and self._uses_nav()
                and t - self._nav_time > c.nav_timeout_s
            ):
                out.extend(self._fault(BoardFault.NAV_TIMEOUT, t))
        return out

    # --- internals -----------------------------------------------------------------------------

    @property
    def _silent(self) -> bool:
        return self.config.variant == "silent"

    def _uses_nav(self) -> bool:
        return self.mode is BoardMode.POSITION or (
            self.config.controller != "stabilizer"
            and self.mode in (BoardMode.HOLD, BoardMode.FOLLOW)
        )

    def _armed_or_running(self) -> bool:
        return self.state in (BoardState.ARMING, BoardState.RUNNING)

    def _enter(self, state: BoardState, t: float) -> None:
        self.state = state
        self._state_t = t

    def _arm(self, t: float) -> Outbox:
        out = Outbox()
        for node in range(N_AXES):
            out.can.append(ClearErrors(node))
            out.can.append(
                SetControllerMode(node, ControlMode.TORQUE_CONTROL, InputMode.PASSTHROUGH)
            )
            out.can.append(SetAxisState(node, AxisState.CLOSED_LOOP_CONTROL))
        self._enter(BoardState.ARMING, t)
        return out

    def _begin_running(self, t: float) -> None:
        self._enter(BoardState.RUNNING, t)
        self.stabilizer.arm(list(self._enc_pos))
        self.position.reset()
        self._set_points = list(self._enc_pos)
        self._late.clear()

    def _fault(self, fault: BoardFault, t: float) -> Outbox:
        first = self.state is not BoardState.FAULT
        self.faults |= fault
        out = Outbox()
        if first and not self._silent:
            self._enter(BoardState.FAULT, t)
            for node in range(N_AXES):
                out.can.append(SetInputTorque(node, 0.0))
                out.can.append(SetAxisState(node, AxisState.IDLE))
            out.can.append(self._status())
        return out

    def _control(self, action: ControlAction, t: float) -> Outbox:
        if action in (ControlAction.CLEAR_FAULTS, ControlAction.REARM):
            self.faults = BoardFault(0)
            self._crc_run = 0
            if self.state in (BoardState.FAULT, BoardState.SAFE_IDLE, BoardState.RUNNING) or (
                action is ControlAction.REARM
            ):
                self._last_frame_t = t
                return self._arm(t)
            return Outbox()
        out = Outbox()
        self._enter(BoardState.SAFE_IDLE, t)
        for node in range(N_AXES):
            out.can.append(SetInputTorque(node, 0.0))
            out.can.append(SetAxisState(node, AxisState.IDLE))
        return out

    def _command(self, cmd: BoardCommand) -> None:
        if cmd.mode is BoardMode.STEP:
            self._set_points = list(self._enc_pos)
            self._set_points[int(cmd.axis)] = cmd.setpoint_rad
            self.position.reset()
        elif cmd.mode in (BoardMode.HOLD, BoardMode.FOLLOW) and self.mode not in (
            BoardMode.HOLD,
            BoardMode.FOLLOW,
        ):
            self.stabilizer.arm(list(self._enc_pos))
        self.mode = cmd.mode

    def _on_frame(self, frame: FormatAFrame, t: float) -> Outbox:
        self.counters["frames"] += 1
        self._last_frame_t = t
        self._crc_run = 0
        out = Outbox()
        valid = all(frame.status.gyro_valid)
        if not valid:
            self.counters["invalid_frames"] += 1
        if self.state is BoardState.CONFIG_GYRO:
            self._valid_run = self._valid_run + 1 if valid else 0
            if self._valid_run >= self.config.valid_frames_to_run:
                out.extend(self._arm(t))
            return out
        if self.state is BoardState.ARMING:
            out.extend(self.poll(t))
            if self.state is BoardState.ARMING:
                if not self._silent:
                    # zero torque every frame while the drives come up: their watchdogs start
                    # on entering closed loop and would trip before a slow heartbeat shows them
                    # armed
                    out.can.extend(SetInputTorque(node, 0.0) for node in range(N_AXES))
                return out
        if self.state is not BoardState.RUNNING or self._silent:
            return out
        if not valid:
            return self._fault(BoardFault.GYRO_INVALID, t)
        gyro = list(frame.rate_rad_s(self.config.gyro_rate_hz))
        torques = self._law(gyro)
        torques = self._apply_variant(torques)
        if self.trace is not None:
            self.trace.append(
                (
                    t,
                    frame.sequence,
                    *gyro,
                    *self._encoder_now(),
                    *self._enc_vel,
                    *(t - e for e in self._enc_time),
                    *torques,
                )
            )
        for node, tau in enumerate(torques):
            out.can.append(SetInputTorque(node, tau))
        self._tick_count += 1
        if self._tick_count % self.config.status_every_ticks == 0:
            out.can.append(self._status())
        return out

    def _law(self, gyro: list[float]) -> list[float]:
        age = self._now - min(self._enc_time)
        tm = self.timing
        tm.encoder_age_max_s = max(tm.encoder_age_max_s, age)
        if age > STALE_ENCODER_S:
            tm.stale_encoder_ticks += 1
        enc, vel = self._encoder_now(), self._enc_vel
        if self.mode is BoardMode.IDLE:
            return [0.0] * N_AXES
        if self.mode is BoardMode.STEP:
            return self.position.update(self._set_points, enc, vel)
        if self.mode is BoardMode.POSITION or self.config.controller != "stabilizer":
            return self.position.update(self._base_set_points(), enc, vel)
        los = self._los_cmd if self.mode is BoardMode.FOLLOW else (0.0, 0.0)
        fresh = [t > self._law_t for t in self._enc_time]
        self._law_t = self._now
        return self.stabilizer.update(gyro, enc, los, vel, fresh)

    def _encoder_now(self) -> list[float]:
        """Joint angles now: each drive's last estimate carried forward at its rate (drives report
        at a few hundred Hz, the loop runs at the gyro rate), at most `encoder_timeout_s` ahead.
        (Carrying the rate forward too, at the acceleration between estimates, was tried: on
        disturbance 1 in lockstep it cut yaw 746 → 407 µrad but raised pitch 1152 → 2224.)"""
        now, cap = self._now, self.config.encoder_timeout_s
        return [
            p + v * min(max(0.0, now - t), cap)
            for p, v, t in zip(self._enc_pos, self._enc_vel, self._enc_time, strict=True)
        ]

    def _base_set_points(self) -> list[float]:
        """Joint angles that point the camera at zero LOS for the base attitude from nav: the
        boresight direction in the base frame, solved for OA and OE (IE, IA at zero)."""
        att = self._nav_sample
        if att is None:
            return [0.0] * N_AXES
        roll, pitch, yaw = att.roll_rad, att.pitch_rad, att.yaw_rad
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        # d = R_base^T · x̂ (first row of R = Rz·Ry·Rx, as a column)
        dx = cy * cp
        dy = cy * sp * sr - sy * cr
        dz = cy * sp * cr + sy * sr
        return [math.atan2(dy, dx), math.atan2(-dz, math.hypot(dx, dy)), 0.0, 0.0]

    def _apply_variant(self, torques: list[float]) -> list[float]:
        c = self.config
        v = c.variant
        if v == "wrong_sign":
            torques[c.variant_axis] = -torques[c.variant_axis]
        elif v == "unstable":
            torques = [c.unstable_gain * x for x in torques]
        elif v == "noisy":
            torques = [x + self._rng.gauss(0.0, c.noise_nm) for x in torques]
        elif v == "late":
            self._late.append(torques)
            torques = self._late.popleft() if len(self._late) > c.late_ticks else [0.0] * N_AXES
        return [
            max(-a.torque_limit_nm, min(a.torque_limit_nm, x))
            for a, x in zip(c.axes, torques, strict=True)
        ]

    def _status(self) -> BoardStatus:
        self._status_counter = (self._status_counter + 1) % 256
        self._status_t = self._now
        tm = self.timing
        msg = BoardStatus(
            state=self.state,
            mode=self.mode,
            counter=self._status_counter,
            faults=self.faults,
            cycle_time_us=min(65535, round(tm.last_cycle_s * 1e6)),
            cycle_time_max_us=min(65535, round(tm.max_since_status_s * 1e6)),
        )
        tm.max_since_status_s = 0.0
        return msg
