"""What both clocks do with the board's CAN side: send the bench's frames, take the board's.

`LockstepLoop` and `RealtimeLoop` share it: every frame to the board is encoded, sent and shown
to the run's record (`frame_tap`); every frame from the board is counted, decoded, recorded and
handed to the drive emulators, except the torques a `can.drop_commands` fault loses on the way
and those a `can.delay_commands` fault holds back.
"""

from __future__ import annotations

import random
from collections import deque
from collections.abc import Callable
from typing import Any

import can

from bench.nav_emulator import NavEmulator
from drivers.can_link import send_raw
from protocols.board_messages import BoardStatus, decode_any, decode_any_frame, encode_any
from protocols.cansimple import CanDecodeCounters, DecodeError, SetInputTorque


class BoardWires:
    """Mixin: needs `bus`, `drives` and `stats` (frames_to_board, frames_from_board,
    torque_frames, last_status) on the loop."""

    bus: Any
    drives: Any
    stats: Any

    def _init_wires(self, nav: NavEmulator | None) -> None:
        self.nav = nav
        self.drop_commands = False
        """The `can.drop_commands` fault: the board's torque commands are lost on the bus (the
        bench still sees them; the drives do not), so the drives' watchdogs run out."""
        self.commands_dropped = 0
        self.command_delay_s = 0.0
        """The `can.delay_commands` fault: the board's torque commands reach the drives this
        much later (a congested or misconfigured bus)."""
        self.commands_delayed = 0
        self.bus_off = False
        """The `can.bus_off` fault: nothing from the board reaches the drives (the bench still
        records it); with the drives and the nav unit silenced, the bus is dead both ways."""
        self.frames_lost_bus_off = 0
        self.junk_hz = 0.0
        """The `can.junk` fault: frames of unknown ids and wrong lengths arrive among the
        board's at this mean rate [1/s] (a noisy board or a bad node on the bus)."""
        self.junk_frames = 0
        self._junk_rng = random.Random(0)
        self._junk_t: float | None = None
        self.decode_counters = CanDecodeCounters()
        """Every frame the bench took from the bus, by decode outcome (bad ones by reason)."""
        self._delayed: deque[tuple[float, object]] = deque()
        self.frame_tap: Callable[[str, int, bytes, object], None] | None = None
        """Called with (direction, id, data, decoded message) for every CAN frame this loop
        sends or receives, in the loop's thread (the run's record)."""

    def _send(self, messages: list) -> None:
        tap = self.frame_tap
        for msg in messages:
            arb, data = encode_any(msg)
            send_raw(self.bus, arb, data)
            self.stats.frames_to_board += 1
            if tap is not None:
                tap("bench_to_board", arb, data, msg)

    def _take(self, frame: Any, t_sim: float) -> object:
        """One frame from the board, at simulated time `t_sim`; its decoded message."""
        self.stats.frames_from_board += 1
        msg = decode_any_frame(frame, self.decode_counters)
        if self.frame_tap is not None:
            self.frame_tap("board_to_bench", frame.arbitration_id, bytes(frame.data), msg)
        if self.bus_off:
            self.frames_lost_bus_off += 1
            if isinstance(msg, SetInputTorque):
                self.stats.torque_frames += 1
            return msg
        if isinstance(msg, SetInputTorque):
            self.stats.torque_frames += 1
            if self.drop_commands:
                self.commands_dropped += 1
                return msg
            if self.command_delay_s > 0.0:
                self._delayed.append((t_sim + self.command_delay_s, msg))
                self.commands_delayed += 1
                return msg
        elif isinstance(msg, BoardStatus):
            self.stats.last_status = msg
        self._send(self.drives.on_message(msg, t_sim))
        return msg

    def _junk(self, t_sim: float) -> None:
        """The `can.junk` frames due by `t_sim` [s], taken as if the board had sent them:
        ids no message has, or a known id with the wrong length (never a frame a drive acts
        on)."""
        last, self._junk_t = self._junk_t, t_sim
        if not self.junk_hz or last is None:
            return
        rng = self._junk_rng
        expected = self.junk_hz * max(0.0, t_sim - last)
        n = int(expected) + (rng.random() < expected - int(expected))
        for _ in range(n):
            arb = rng.randrange(0x800)
            data = rng.randbytes(rng.randrange(9))
            if not isinstance(decode_any(arb, data), DecodeError):
                continue
            self.junk_frames += 1
            self._take(can.Message(arbitration_id=arb, data=data, is_extended_id=False), t_sim)

    def _release_delayed(self, t_sim: float) -> None:
        """Hand the drives the delayed commands that are due by `t_sim` [s]."""
        self._junk(t_sim)
        q = self._delayed
        while q and q[0][0] <= t_sim + 1e-12:
            _, msg = q.popleft()
            self._send(self.drives.on_message(msg, t_sim))
