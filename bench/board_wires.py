"""What both clocks do with the board's CAN side: send the bench's frames, take the board's.

`LockstepLoop` and `RealtimeLoop` share it: every frame to the board is encoded, sent and shown
to the run's record (`frame_tap`); every frame from the board is counted, decoded, recorded and
handed to the drive emulators, except the torques a `can.drop_commands` fault loses on the way
and those a `can.delay_commands` fault holds back.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

from bench.nav_emulator import NavEmulator
from drivers.can_link import send_raw
from protocols.board_messages import BoardStatus, decode_any_frame, encode_any
from protocols.cansimple import SetInputTorque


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
        msg = decode_any_frame(frame)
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

    def _release_delayed(self, t_sim: float) -> None:
        """Hand the drives the delayed commands that are due by `t_sim` [s]."""
        q = self._delayed
        while q and q[0][0] <= t_sim + 1e-12:
            _, msg = q.popleft()
            self._send(self.drives.on_message(msg, t_sim))
