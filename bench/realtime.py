"""The real-time clock: ticks on absolute wall-clock deadlines, commands applied as they arrive.

Any board, real or emulated, runs against it. Each tick starts at t0 + k·dt (sleep to just
before the deadline, then spin), sends the drives' due frames and the FOG frame, takes whatever
the board has sent so far (zero-order hold: the drives apply the last torque they received),
and steps the plant one tick. The bench measures itself: cycle jitter (tick start minus its
deadline), command latency (gyro frame out to the board's next torque command in), overruns
(ticks that started a whole period late). A run whose timing broke its budget is marked invalid,
not passed.
"""

from __future__ import annotations

import gc
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from bench.board_wires import BoardWires
from bench.drive_emulator import DriveBank
from bench.fog_emulator import FogEmulator
from bench.nav_emulator import NavEmulator
from plant_sim.plant import Plant, PlantTick
from protocols.board_messages import BoardStatus, project_codec
from protocols.cansimple import SetInputTorque

SPIN_S = 0.0003
SWITCH_INTERVAL_S = 0.0002
"""The last stretch before a deadline is spun, not slept: sleep wakes up late by ~50–100 µs."""


@dataclass(frozen=True)
class TimingBudget:
    """What a real-time run must keep to be valid (s)."""

    jitter_p99_s: float = 200e-6
    max_overruns: int = 0


@dataclass
class RealtimeStats:
    ticks: int = 0
    overruns: int = 0
    jitter_s: list[float] = field(default_factory=list)
    latency_s: list[float] = field(default_factory=list)
    torque_frames: int = 0
    frames_from_board: int = 0
    frames_to_board: int = 0
    last_status: BoardStatus | None = None
    wall_s: float = 0.0

    @staticmethod
    def _pct(values: list[float], q: float) -> float:
        if not values:
            return float("nan")
        s = sorted(values)
        return s[min(len(s) - 1, int(q * len(s)))]

    def summary(self) -> dict[str, float]:
        """Jitter and command latency figures in µs."""
        j, lat = self.jitter_s, self.latency_s
        return {
            "ticks": self.ticks,
            "overruns": self.overruns,
            "jitter_p50_us": 1e6 * statistics.median(j) if j else float("nan"),
            "jitter_p99_us": 1e6 * self._pct(j, 0.99),
            "jitter_max_us": 1e6 * max(j) if j else float("nan"),
            "latency_p50_us": 1e6 * statistics.median(lat) if lat else float("nan"),
            "latency_p99_us": 1e6 * self._pct(lat, 0.99),
            "latency_max_us": 1e6 * max(lat) if lat else float("nan"),
        }

    def valid(self, budget: TimingBudget) -> tuple[bool, str]:
        """(valid, why not) against a budget."""
        p99 = self._pct(self.jitter_s, 0.99)
        if self.overruns > budget.max_overruns:
            return False, f"{self.overruns} overruns (budget {budget.max_overruns})"
        if p99 > budget.jitter_p99_s:
            return False, (
                f"p99 cycle jitter {p99 * 1e6:.0f} µs over the "
                f"{budget.jitter_p99_s * 1e6:.0f} µs budget"
            )
        return True, ""


class RealtimeLoop(BoardWires):
    """Plant, FOG and drive emulators ticking on the wall clock against any board."""

    def __init__(
        self,
        plant: Plant,
        fog: FogEmulator,
        drives: DriveBank,
        bus: object,
        clock: Callable[[], float] = time.perf_counter,
        nav: NavEmulator | None = None,
    ) -> None:
        self.plant, self.fog, self.drives, self.bus, self.clock = plant, fog, drives, bus, clock
        self._init_wires(nav)
        self.dt = 1.0 / plant.config.tick_rate_hz
        self.stats = RealtimeStats()
        self.last: PlantTick = plant.step([0.0] * len(drives))
        project_codec()  # built on first use (tens of ms): not inside the first deadline
        self._frame_sent_at: float | None = None

    def _drain(self, t_sim: float, wait_s: float = 0.0) -> None:
        """Take every frame the board has sent; with `wait_s`, keep waiting that long for more,
        so that each is stamped when it arrives (the command latency), not at the next tick."""
        end = self.clock() + wait_s
        while True:
            left = end - self.clock()
            frame = self.bus.recv(timeout=max(0.0, left))  # type: ignore[attr-defined]
            if frame is None:
                if left <= 0.0:
                    return
                continue
            now = self.clock()
            msg = self._take(frame, t_sim)
            if isinstance(msg, SetInputTorque) and self._frame_sent_at is not None:
                self.stats.latency_s.append(now - self._frame_sent_at)
                self._frame_sent_at = None

    def run(
        self, seconds: float, on_tick: Callable[[PlantTick], None] | None = None
    ) -> RealtimeStats:
        n = round(seconds / self.dt)
        gc.collect()
        gc.freeze()
        gc_was_on = gc.isenabled()
        gc.disable()  # a cyclic collection is a multi-ms pause: none inside the timed loop
        switch = sys.getswitchinterval()
        # other threads of this process (telemetry sender, recorder, SLCAN bridge) give the GIL
        # back within this, not CPython's default 5 ms, which is five whole ticks
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        try:
            self._ticks(n, on_tick)
        finally:
            sys.setswitchinterval(switch)
            if gc_was_on:
                gc.enable()
            gc.unfreeze()
        return self.stats

    def _ticks(self, n: int, on_tick: Callable[[PlantTick], None] | None) -> None:
        start = self.clock() + 0.01
        st = self.stats
        for k in range(n):
            deadline = start + k * self.dt
            if (remaining := deadline - self.clock()) > SPIN_S:
                self._drain(self.last.t_s, remaining - SPIN_S)
            while self.clock() < deadline:
                pass
            now = self.clock()
            late = now - deadline
            st.jitter_s.append(late)
            if late >= self.dt:
                st.overruns += 1
            s = self.last
            self._drain(s.t_s)
            self._release_delayed(s.t_s)
            self._send(
                self.drives.tick(s.t_s, s.encoder_angle_rad.tolist(), s.joint_rate_rad_s.tolist())
            )
            if self.nav is not None:
                self._send(self.nav.tick(s))
            self.fog.service()
            if self.fog.emit(s):
                self._frame_sent_at = self.clock()
            self.last = self.plant.step(self.drives.torques)
            st.ticks += 1
            if on_tick is not None:
                on_tick(self.last)
            self._drain(self.last.t_s)
        st.wall_s = self.clock() - start
