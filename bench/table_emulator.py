"""A FOG on an emulated rate table, streaming KVH Format A frames on a serial line in real time.

This is the hardware a lab has for rate-table mode, played by a process of its own so that the
bench reads it exactly as it reads a real gyro: through a serial port, nothing else. The table
turns by a `plant_sim.rate_table` profile; the FOG model (`plant_sim.fog`) samples it at the data
rate; the `FogEmulator` puts each sample on the line as a frame and answers the unit's ASCII
commands (``=CONFIG``, ``=DR``, ``=ROTFMT``...). The profile starts with the first frame.

The clock paces frames by absolute deadlines from a monotonic clock; a late slot is caught up
with a burst, so the number of frames sent always matches the wall time × the data rate.

Bad streams for tests and demos (`StreamFaults`): every n-th frame corrupted (one CRC bit),
dropped, preceded by garbage bytes, or cut short by some bytes (a dropped-bytes line fault).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import serial

from bench.fog_emulator import FogEmulator, FogSample
from drivers.fog_port import FogPort
from drivers.serial_link import SerialLike
from plant_sim.fog import FogModel, FogParams
from plant_sim.rate_table import AXES, RateProfile
from protocols.kvh_commands import DEFAULT_BAUD, DEFAULT_DATA_RATE_HZ
from protocols.units import STANDARD_GRAVITY

BLOCK_S = 0.25
"""Seconds of FOG output computed at a time (the model is vectorized; a frame costs a lookup)."""


@dataclass(frozen=True)
class StreamFaults:
    """Periodic line faults, each every n-th frame (0: off)."""

    corrupt_every: int = 0
    drop_every: int = 0
    garbage_every: int = 0
    garbage_bytes: int = 17
    cut_every: int = 0
    cut_bytes: int = 5

    def __post_init__(self) -> None:
        for name in ("corrupt_every", "drop_every", "garbage_every", "cut_every"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be ≥ 0, got {getattr(self, name)}")
        if not 1 <= self.cut_bytes <= 35:
            raise ValueError(f"cut_bytes must be 1..35, got {self.cut_bytes}")
        if self.garbage_bytes < 1:
            raise ValueError(f"garbage_bytes must be ≥ 1, got {self.garbage_bytes}")

    @classmethod
    def parse(cls, spec: str) -> StreamFaults:
        """From ``"corrupt=100,drop=250,garbage=300:17,cut=400:5"`` (every n-th frame[:bytes])."""
        kw: dict[str, int] = {}
        names = {"corrupt": "corrupt_every", "drop": "drop_every"}
        for part in filter(None, (p.strip() for p in spec.split(","))):
            key, _, value = part.partition("=")
            every, _, nbytes = value.partition(":")
            try:
                if key in names and not nbytes:
                    kw[names[key]] = int(every)
                elif key in ("garbage", "cut"):
                    kw[f"{key}_every"] = int(every)
                    if nbytes:
                        kw[f"{key}_bytes"] = int(nbytes)
                else:
                    raise ValueError
            except ValueError:
                raise ValueError(
                    f"stream fault {part!r}: want corrupt=N, drop=N, garbage=N[:BYTES] or "
                    "cut=N[:BYTES] (every N-th frame)"
                ) from None
        return cls(**kw)


class _CuttingLink:
    """The line between the unit and the cable: `cut_next(n)` loses n bytes of the next write."""

    def __init__(self, link: SerialLike) -> None:
        self.link = link
        self._cut = 0
        self.bytes_cut = 0

    def cut_next(self, nbytes: int) -> None:
        self._cut = nbytes

    def write(self, data: bytes) -> int | None:
        n = len(data)
        if self._cut and n > self._cut:
            mid = n // 2
            self.link.write(data[:mid] + data[mid + self._cut :])
            self.bytes_cut += self._cut
            self._cut = 0
            return n  # the unit believes it sent it all
        return self.link.write(data)

    def __getattr__(self, name: str):  # read side, fileno, close: the real link's
        return getattr(self.link, name)


class EmulatedRateTable:
    """The table, the FOG on it and the unit's serial side, clocked in real time."""

    def __init__(
        self,
        link: SerialLike,
        profile: RateProfile,
        axis: str = "z",
        fog: FogParams | None = None,
        data_rate_hz: int = DEFAULT_DATA_RATE_HZ,
        baud: int = DEFAULT_BAUD,
        faults: StreamFaults | None = None,
        earth_rate_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
        seed: int = 0,
    ) -> None:
        if axis not in AXES:
            raise ValueError(f"axis must be one of x, y, z; got {axis!r}")
        self.profile, self.axis = profile, AXES.index(axis)
        self.params = fog if fog is not None else FogParams()
        self.earth = np.asarray(earth_rate_rad_s, float)
        self.faults = faults or StreamFaults()
        self.link = _CuttingLink(link)
        self.port = FogPort(self.link)  # type: ignore[arg-type]
        self.emulator = FogEmulator(
            self.port, data_rate_hz, baud=baud, tick_rate_hz=data_rate_hz, seed=seed
        )
        self._seed = seed
        self._rate = data_rate_hz
        self._model = FogModel(self.params, data_rate_hz, seed=seed)
        self._t0_s = 0.0
        """Profile time at which the current model's first sample ends its interval."""
        self._block: np.ndarray = np.zeros((0, 3))
        self._block_start = 0
        self.frames = 0
        """Frame slots clocked since the start (each sends one frame unless faulted/silent)."""
        self.profile_time_s = 0.0
        self.line_error: str | None = None
        """Why the unit stopped: its port closed under it (None while it streams)."""

    def _fog_rates(self, k: int) -> np.ndarray:
        """FOG output for the model's k-th sample (computed a block at a time)."""
        if not self._block_start <= k < self._block_start + len(self._block):
            n = max(1, round(BLOCK_S * self._rate))
            dt = 1.0 / self._rate
            t1 = self._t0_s + (k + 1 + np.arange(n)) * dt
            true = np.tile(self.earth, (n, 1))
            true[:, self.axis] += self.profile.mean_rate(t1 - dt, t1)
            self._block = self._model.sample_block(true)
            self._block_start = k
        return self._block[k - self._block_start]

    def _slot(self, k: int) -> None:
        f = self.faults
        n = self.frames + 1
        if f.corrupt_every and n % f.corrupt_every == 0:
            self.emulator.corrupt_next(1)
        if f.drop_every and n % f.drop_every == 0:
            self.emulator.drop_next(1)
        if f.garbage_every and n % f.garbage_every == 0:
            self.emulator.garbage(f.garbage_bytes)
        if f.cut_every and n % f.cut_every == 0:
            self.link.cut_next(f.cut_bytes)
        rate = self._fog_rates(k)
        sample = FogSample(
            (float(rate[0]), float(rate[1]), float(rate[2])),
            (0.0, 0.0, STANDARD_GRAVITY),
            self._model.temperature_c,
        )
        self.emulator.emit(sample)
        self.frames = n

    def _follow_rate(self, k: int) -> int:
        """After a ``=DR`` change: a new model at the new rate, from the current profile time."""
        rate = self.emulator.settings.rate_hz
        if rate == self._rate:
            return k
        self._t0_s = self.profile_time_s
        self._rate = rate
        self._model = FogModel(self.params, rate, seed=self._seed)
        self._block, self._block_start = np.zeros((0, 3)), 0
        self.emulator.retick(rate)
        return 0

    def _restart(self) -> int:
        self._t0_s = 0.0
        self.profile_time_s = 0.0
        self._model = FogModel(self.params, self._rate, seed=self._seed)
        self._block, self._block_start = np.zeros((0, 3)), 0
        return 0

    def run(
        self,
        duration_s: float | None = None,
        should_stop: Callable[[], bool] = lambda: False,
        on_second: Callable[[int], None] | None = None,
    ) -> int:
        """Stream until the profile (or `duration_s`) ends or `should_stop()`; returns frames.
        Commands are answered between frames; in config mode the clock runs but sends nothing."""
        end = self.profile.duration_s if duration_s is None else duration_s
        start = time.monotonic()
        k, slot, base, next_report = 0, 0, start, 1
        configuring = False
        while not should_stop():
            try:
                serviced = self.emulator.service()
            except (OSError, serial.SerialException) as exc:
                self.line_error = f"{type(exc).__name__}: {exc}"
                break
            if serviced and self.emulator.settings.rate_hz != self._rate:
                k = self._follow_rate(k)
                base, slot = time.monotonic(), 0
            if self.emulator.settings.config_mode:
                configuring = True
                time.sleep(0.001)
                continue
            if configuring:  # set up anew: the table starts its profile again
                configuring = False
                k, slot, base = self._restart(), 0, time.monotonic()
            due = base + (slot + 1) / self._rate
            now = time.monotonic()
            if now < due:
                time.sleep(min(due - now, 0.002))
                continue
            self.profile_time_s = self._t0_s + (k + 1) / self._rate
            if self.profile_time_s > end + 1e-9:
                break
            try:
                self._slot(k)
            except (OSError, serial.SerialException) as exc:  # the cable is gone
                self.line_error = f"{type(exc).__name__}: {exc}"
                break
            k += 1
            slot += 1
            if on_second is not None and now - start >= next_report:
                on_second(self.frames)
                next_report += 1
        return self.frames


def expected_frames(duration_s: float, data_rate_hz: float) -> int:
    """Frames a table run of `duration_s` at `data_rate_hz` sends (one per slot)."""
    return math.floor(duration_s * data_rate_hz + 1e-9)
