"""The lockstep clock: the bench is the master, a tick at a time, deterministic.

Each tick: the drives' due frames (encoder estimates, heartbeats) go on the bus and the FOG's
frame goes on the gyro line; the bench then waits, bounded, for the board's torque commands for
that tick (one Set_Input_Torque per drive); then the plant steps with what the drives apply.
A board that misses the bound is counted as a late tick, and the run goes on with the torques
the drives already hold (a board fault, reported, never a hang). Torques are expected once the
drives are in closed loop and the board has started sending them; until then (the board is
starting, or has stopped after a fault) the wait is only long enough for it to answer.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from bench.board_wires import BoardWires
from bench.drive_emulator import DriveBank
from bench.fog_emulator import FogEmulator
from bench.nav_emulator import NavEmulator
from plant_sim.plant import Plant, PlantTick
from protocols.board_messages import BoardStatus
from protocols.cansimple import SetInputTorque
from protocols.odrive_enums import AxisState

N_AXES = 4


@dataclass
class LockstepStats:
    """Counts and timing of a lockstep run (wall times in s)."""

    ticks: int = 0
    late_ticks: int = 0
    """Ticks on which the board's torques did not all arrive within the bound."""
    torque_frames: int = 0
    frames_from_board: int = 0
    frames_to_board: int = 0
    wall_s: float = 0.0
    simulated_s: float = 0.0
    wait_s: list[float] = field(default_factory=list)
    last_status: BoardStatus | None = None

    @property
    def speed(self) -> float:
        """Simulated seconds per wall second."""
        return self.simulated_s / self.wall_s if self.wall_s else 0.0


class LockstepLoop(BoardWires):
    """Plant, FOG emulator and drive emulators on one side of the wires; the board on the other."""

    def __init__(
        self,
        plant: Plant,
        fog: FogEmulator,
        drives: DriveBank,
        bus: object,
        board_wait_s: float = 0.05,
        idle_wait_s: float = 0.002,
        clock: Callable[[], float] = time.perf_counter,
        nav: NavEmulator | None = None,
    ) -> None:
        self.plant, self.fog, self.drives, self.bus = plant, fog, drives, bus
        self._init_wires(nav)
        self.board_pump: Callable[[float], None] | None = None
        """Set to the in-process board's `BoardRunner.pump` to run it on this thread, right
        after each tick's frames are written (no thread handoff); None: a board that runs by
        itself (a thread, a process, a real board that supports lockstep)."""
        self._idle_pumps = 0
        self.torque_dlcs: set[int] = set()
        """Data lengths of the board's Set_Input_Torque frames seen (for its bus budget)."""
        self.board_wait_s, self.idle_wait_s = board_wait_s, idle_wait_s
        self.clock = clock
        self.stats = LockstepStats()
        self.last: PlantTick = plant.step([0.0] * N_AXES)
        self._board_controls = False
        """The board sent a torque per drive on the last tick: expect it on this one too."""
        self._torques_this_tick = 0

    def _pumped_idle(self) -> bool:
        """Not waiting for torques: two empty pumps mean the board has nothing more to say."""
        self._idle_pumps += 1
        if self._idle_pumps >= 2:
            self._idle_pumps = 0
            return True
        return False

    def _receive(self, t: float, deadline: float, want_torques: bool) -> bool:
        """Take the board's frames until it has sent one torque per drive (or the deadline)."""
        got: set[int] = set()
        self._torques_this_tick = 0
        pump = self.board_pump
        while True:
            remaining = deadline - self.clock()
            if pump is not None:
                frame = self.bus.recv(timeout=0.0)  # type: ignore[attr-defined]
                if frame is None:
                    if remaining <= 0.0:
                        return not want_torques
                    pump(min(remaining, 0.001))
                    frame = self.bus.recv(timeout=0.0)  # type: ignore[attr-defined]
                    if frame is None:
                        if not want_torques and self._pumped_idle():
                            return True
                        continue
            else:
                frame = self.bus.recv(timeout=max(0.0, remaining))  # type: ignore[attr-defined]
            if frame is None:
                return not want_torques
            msg = self._take(frame, t)
            if isinstance(msg, SetInputTorque):
                self.torque_dlcs.add(frame.dlc)
                got.add(msg.node)
                self._torques_this_tick = len(got)
                if want_torques and len(got) == N_AXES:
                    return True

    def step(self) -> PlantTick:
        """One tick of the whole bench."""
        s = self.last
        t = s.t_s
        self._release_delayed(t)
        self._send(self.drives.tick(t, s.encoder_angle_rad.tolist(), s.joint_rate_rad_s.tolist()))
        if self.nav is not None:
            self._send(self.nav.tick(s))
        self.fog.service()
        armed = all(st is AxisState.CLOSED_LOOP_CONTROL for st in self.drives.states)
        t0 = self.clock()
        fc = self.fog.counters
        spoiled = fc.frames_corrupted + fc.frames_bit_flipped
        sent = self.fog.emit(s)
        # a frame the bench spoiled on purpose is one the board rightly does not act on
        spoiled = fc.frames_corrupted + fc.frames_bit_flipped > spoiled
        want = armed and sent > 0 and self._board_controls and not spoiled
        ok = self._receive(t, t0 + (self.board_wait_s if want else self.idle_wait_s), want)
        self.stats.wait_s.append(self.clock() - t0)
        if want and not ok:
            self.stats.late_ticks += 1
        self._board_controls = (want and ok) or self._torques_this_tick == N_AXES
        self.last = self.plant.step(self.drives.torques)
        self.stats.ticks += 1
        self.stats.simulated_s = self.last.t_s
        return self.last

    def run(
        self, seconds: float, on_tick: Callable[[PlantTick], None] | None = None
    ) -> LockstepStats:
        """Run `seconds` of simulated time."""
        start = self.clock()
        n = round(seconds * self.plant.config.tick_rate_hz)
        for _ in range(n):
            tick = self.step()
            if on_tick is not None:
                on_tick(tick)
        self.stats.wall_s += self.clock() - start
        return self.stats
