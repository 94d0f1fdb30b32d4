"""Navigation-unit emulator: the base attitude and rates over CAN, for boards that point by them.

The thesis's controllers compute their set points from the base attitude; on a real gimbal that
comes from an INS. This emulator sends the plant's base truth as the project's four Nav frames
(`protocols.board_messages`, 0x120–0x123) at `rate_hz` (100 Hz by default, a typical INS output
rate), with a rolling counter and a sample time, and can drop out (the `silence` fault) so that a
board's NAV_TIMEOUT reaction can be tested. Attitude is roll, pitch, yaw of the base [rad]; rates
are about the base frame's axes [rad/s].
"""

from __future__ import annotations

from dataclasses import dataclass

from bench.drive_emulator import _check_rate, _Periodic
from plant_sim.plant import PlantTick
from protocols.board_messages import NavSample, nav_messages
from protocols.busload import BusMessage

NAV_FRAMES = ("Nav_Attitude_A", "Nav_Attitude_B", "Nav_Rate_A", "Nav_Rate_B")
"""The frames of one sample, all 8 bytes (names as in losbench_project.dbc)."""

DEFAULT_NAV_HZ = 100.0


@dataclass
class NavCounters:
    samples_sent: int = 0
    samples_silenced: int = 0


class NavEmulator:
    """Sends one nav sample (four frames) per period of `rate_hz` from the plant's base truth."""

    def __init__(self, rate_hz: float = DEFAULT_NAV_HZ) -> None:
        self.rate_hz = _check_rate("nav rate_hz", rate_hz)
        self._due = _Periodic(self.rate_hz)
        self._counter = 0
        self.silenced = False
        self.counters = NavCounters()

    def tick(self, tick: PlantTick) -> list:
        """The frames due at this tick's time (none, or the four of one sample)."""
        if not self._due.due(tick.t_s):
            return []
        self._counter = (self._counter + 1) % 256
        if self.silenced:
            self.counters.samples_silenced += 1
            return []
        roll, pitch, yaw = (float(x) for x in tick.base_pose[3:6])
        rx, ry, rz = (float(x) for x in tick.deck_rate_rad_s)
        sample = NavSample(
            roll,
            pitch,
            yaw,
            rx,
            ry,
            rz,
            self._counter,
            sample_time_us=round(tick.t_s * 1e6) % (1 << 16),
        )
        self.counters.samples_sent += 1
        return list(nav_messages(sample))

    def silence(self, on: bool = True) -> None:
        """Stop (or resume) sending: the unit keeps counting samples, as a real one would."""
        self.silenced = bool(on)

    def bus_messages(self) -> list[BusMessage]:
        """Its periodic frames, for the bench's bus-load budget."""
        return [BusMessage(name, 8, self.rate_hz) for name in NAV_FRAMES]
