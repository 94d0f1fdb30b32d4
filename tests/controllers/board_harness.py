"""A wire-less test harness for the board firmware: the plant, plus just enough FOG and drive
behaviour to exercise the firmware's logic (the real emulators, over real wires, are the bench's).
Not a test module (no test_ prefix): imported by tests/controllers/test_board*.py."""

from __future__ import annotations

import numpy as np

from bench.dut import board_model
from controllers.board import BoardConfig, BoardFirmware, Outbox
from plant_sim.plant import Plant, PlantConfig
from plant_sim.profiles import Profile, Still
from protocols.board_messages import NavSample, nav_messages
from protocols.cansimple import (
    EncoderEstimates,
    Heartbeat,
    SetAxisState,
    SetInputTorque,
)
from protocols.kvh_commands import LineSplitter, SetConfigMode, parse_command
from protocols.kvh_frame import ALL_INVALID, FormatAFrame, encode_frame
from protocols.odrive_enums import AxisState, ODriveError, ProcedureResult


class Harness:
    """Plant + firmware, ticked together at 1 kHz with no wire in between."""

    def __init__(
        self,
        profile: Profile | None = None,
        heartbeat_every: int = 100,
        nav: bool = False,
        **board_kw,
    ) -> None:
        self.plant = Plant(PlantConfig(), profile or Still())
        axes, mass = board_model(plant=self.plant)
        board_kw.setdefault("mass_matrix", mass)
        self.board = BoardFirmware(BoardConfig(axes=axes, **board_kw))
        self.torque = [0.0] * 4
        self.axis_state = [AxisState.IDLE] * 4
        self.axis_error = [ODriveError(0)] * 4
        self.seq = 0
        self.k = 0
        self.invalid_to_send = 0
        self.splitter = LineSplitter()
        self.commands: list = []
        self.can_out: list = []
        self.heartbeat_every = heartbeat_every
        self.heartbeats_on = True
        self.gyro_on = True
        self.corrupt_next = 0
        self.nav = nav
        self.last_tick = None
        self._handle(self.board.start(0.0))

    @property
    def t(self) -> float:
        return self.k * 1e-3

    def _handle(self, out: Outbox) -> None:
        for data in out.serial:
            for line in self.splitter.feed(data):
                cmd = parse_command(line)
                self.commands.append(cmd)
                if cmd == SetConfigMode(False):
                    self.invalid_to_send = 2
        for msg in out.can:
            self.can_out.append((self.t, msg))
            if (
                isinstance(msg, SetInputTorque)
                and self.axis_state[msg.node] is AxisState.CLOSED_LOOP_CONTROL
            ):
                self.torque[msg.node] = msg.torque_nm
            elif isinstance(msg, SetAxisState):
                self.axis_state[msg.node] = msg.state
                if msg.state is not AxisState.CLOSED_LOOP_CONTROL:
                    self.torque[msg.node] = 0.0

    def send(self, msg: object) -> None:
        self._handle(self.board.on_can(msg, self.t))

    def tick(self) -> None:
        tick = self.plant.step(self.torque)
        self.last_tick = tick
        self.k += 1
        t = self.t
        for node in range(4):
            self._handle(
                self.board.on_can(
                    EncoderEstimates(
                        node,
                        float(tick.encoder_angle_rad[node]),
                        float(tick.joint_rate_rad_s[node]),
                    ),
                    t,
                )
            )
            if self.heartbeats_on and self.k % self.heartbeat_every == node:
                self._handle(
                    self.board.on_can(
                        Heartbeat(
                            node,
                            self.axis_error[node],
                            self.axis_state[node],
                            ProcedureResult.SUCCESS,
                            False,
                        ),
                        t,
                    )
                )
        if self.nav:
            roll, pitch, yaw = tick.base_pose[3:].tolist()
            rx, ry, rz = tick.deck_rate_rad_s.tolist()
            for msg in nav_messages(NavSample(roll, pitch, yaw, rx, ry, rz, self.k % 256)):
                self._handle(self.board.on_can(msg, t))
        if self.gyro_on:
            status = (
                ALL_INVALID if self.invalid_to_send else FormatAFrame((0, 0, 0), (0, 0, 0)).status
            )
            self.invalid_to_send = max(0, self.invalid_to_send - 1)
            frame = encode_frame(
                FormatAFrame(
                    tuple(tick.fog_rate_rad_s.tolist()),
                    tuple((tick.accel_mps2 / 9.80665).tolist()),
                    status=status,
                    sequence=self.seq,
                )
            )
            self.seq = (self.seq + 1) % 128
            if self.corrupt_next:
                frame = frame[:10] + bytes([frame[10] ^ 0xFF]) + frame[11:]
                self.corrupt_next -= 1
            self._handle(self.board.on_serial(frame, t))
        self._handle(self.board.poll(t))

    def run(self, seconds: float) -> list:
        ticks = []
        for _ in range(round(seconds * 1000)):
            self.tick()
            ticks.append(self.last_tick)
        return ticks

    def torques_sent(self, node: int) -> np.ndarray:
        return np.array(
            [
                m.torque_nm
                for _, m in self.can_out
                if isinstance(m, SetInputTorque) and m.node == node
            ]
        )
