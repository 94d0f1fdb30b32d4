"""Rate-table mode: a gyro's Format A stream in, telemetry, record and data for analysis out.

`RateTableReader` reads the serial line of a real KVH unit, or of the emulated table
(`bench.table_emulator`), decodes it, and for every good frame:

- gives it a frame index from its sequence counter (a gap of n advances the index by n, a
  repeated counter by 1), so that the time base is the gyro's own frame clock,
  t = (index + 1) / data rate [s], whatever the OS did to the read timing;
- keeps the rates (sensor frame, rad/s) for the characterization (`data()`);
- publishes one telemetry sample: the rates, the table rate and angle when a profile is known,
  the error on the table axis, per-axis mean and standard deviation over a sliding window, the
  frame rate, and the stream's counters (CRC failures, sequence gaps, bytes skipped...);
- records the raw bytes (both directions) to the run's MCAP, through `on_bytes`.

Bad streams never stop it: the decoder counts, reports (`on_anomaly`) and resyncs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import serial

from drivers.fog_port import GyroPort
from drivers.serial_link import SerialLike, read_available
from plant_sim.rate_table import AXES, RateProfile
from protocols.kvh_commands import (
    SetConfigMode,
    SetDataRate,
    SetRotationFormat,
    SetTemperatureUnits,
)
from protocols.kvh_frame import SEQUENCE_MODULO, FormatAFrame, RotationFormat, TemperatureUnits
from protocols.kvh_stream import StreamEvent

_CHUNK = 1 << 16


@dataclass(frozen=True)
class RateTableData:
    """What a rate-table run measured: t [s] (frame clock), rates (N, 3) [rad/s, sensor frame],
    the table's rate [rad/s] at each t (NaN with no profile), and the frame indices."""

    t: np.ndarray
    rates: np.ndarray
    table_rate: np.ndarray
    index: np.ndarray
    data_rate_hz: float
    axis: str

    @property
    def table_axis_rate(self) -> np.ndarray:
        return self.rates[:, AXES.index(self.axis)]


def next_index(index: int, last_seq: int | None, seq: int) -> int:
    """The frame index of a good frame with sequence `seq` after one with `last_seq` at `index`:
    a gap of n advances it by n, a repeated counter (frozen) by 1, the first frame is 0."""
    return 0 if last_seq is None else index + ((seq - last_seq) % SEQUENCE_MODULO or 1)


class _Columns:
    """Growable float64 columns in chunks (a 3 h run at 1 kHz is 10.8 M rows)."""

    def __init__(self, width: int) -> None:
        self.width = width
        self._chunks: list[np.ndarray] = []
        self._cur = np.empty((_CHUNK, width))
        self._n = 0

    def append(self, row: tuple[float, ...]) -> None:
        if self._n == _CHUNK:
            self._chunks.append(self._cur)
            self._cur = np.empty((_CHUNK, self.width))
            self._n = 0
        self._cur[self._n] = row
        self._n += 1

    def __len__(self) -> int:
        return len(self._chunks) * _CHUNK + self._n

    def array(self) -> np.ndarray:
        return np.concatenate([*self._chunks, self._cur[: self._n]])

    def tail(self, n: int) -> np.ndarray:
        """The last `n` rows (fewer at the start)."""
        if n <= self._n or not self._chunks:
            return self._cur[max(0, self._n - n) : self._n]
        return np.concatenate([self._chunks[-1][self._n - n :], self._cur[: self._n]])


class RateTableReader:
    """The bench end of a gyro's serial line in rate-table mode."""

    def __init__(
        self,
        link: SerialLike,
        data_rate_hz: float,
        axis: str = "z",
        profile: RateProfile | None = None,
        profile_offset_s: float = 0.0,
        rotation_format: RotationFormat = RotationFormat.RATE,
        temperature_units: TemperatureUnits = TemperatureUnits.CELSIUS,
        stats_window_s: float = 1.0,
        stats_every: int = 50,
        publish: Callable[[float, dict[str, float]], None] | None = None,
        on_bytes: Callable[[str, bytes, float], None] | None = None,
        on_anomaly: Callable[[StreamEvent, float], None] | None = None,
    ) -> None:
        if axis not in AXES:
            raise ValueError(f"axis must be one of x, y, z; got {axis!r}")
        if not data_rate_hz > 0:
            raise ValueError(f"data_rate_hz must be > 0, got {data_rate_hz!r}")
        self.link = link
        self.data_rate_hz = float(data_rate_hz)
        self.axis = axis
        self._ax = AXES.index(axis)
        self.profile, self.profile_offset_s = profile, profile_offset_s
        self.publish, self.on_bytes, self.on_anomaly = publish, on_bytes, on_anomaly
        self.port = GyroPort(link, rotation_format, temperature_units, self._anomaly)
        self._window = max(2, round(stats_window_s * data_rate_hz))
        self._stats_every = max(1, stats_every)
        self._cols = _Columns(5)  # index, t, x, y, z
        self._table: list[np.ndarray] = []
        self._last_seq: int | None = None
        self.index = -1
        self.frames = 0
        self._stats: dict[str, float] = {}
        self._rate_marks: list[tuple[float, int]] = []
        self.frame_rate_hz = math.nan
        self.started = time.monotonic()
        self.replies: list[str] = []
        self._pending = b""
        self.link_error: str | None = None
        """Why the line is gone (the port closed under the reader), once it is."""

    # ----------------------------------------------------------------------------- set-up

    def configure(
        self,
        data_rate_hz: int | None = None,
        rotation_format: RotationFormat | None = None,
        temperature_units: TemperatureUnits | None = None,
        settle_s: float = 0.3,
    ) -> list[str]:
        """Set the unit up with its ASCII commands (=CONFIG,1 … =CONFIG,0) and return the
        lines it answered. The decoder starts afresh afterwards, so that the replies and the
        frames sent in config mode do not count as a bad stream."""
        commands: list = [SetConfigMode(True)]
        if data_rate_hz is not None:
            commands.append(SetDataRate(int(data_rate_hz)))
        if rotation_format is not None:
            commands.append(SetRotationFormat(rotation_format))
        if temperature_units is not None:
            commands.append(SetTemperatureUnits(temperature_units))
        commands.append(SetConfigMode(False))
        raw = b""
        for command in commands[:-1]:
            self.port.send_command(command)
            time.sleep(0.02)
            raw += read_available(self.link, 0.05)
        raw += read_available(self.link, 0.0)
        self.port.send_command(commands[-1])
        # the unit streams again right after its reply to =CONFIG,0: what follows the reply is
        # the new stream, kept for the next poll
        deadline = time.monotonic() + settle_s
        end = -1
        while time.monotonic() < deadline:
            raw += read_available(self.link, 0.02)
            end = raw.find(b"CONFIG,0\r\n")
            if end >= 0:
                end += len(b"CONFIG,0\r\n")
                break
        head, self._pending = (raw[:end], raw[end:]) if end >= 0 else (raw, b"")
        self.replies = [
            line.decode("ascii", "replace").strip()
            for line in head.split(b"\n")
            if line.strip() and all(32 <= b < 127 or b == 13 for b in line)
        ]
        if data_rate_hz is not None:
            self.data_rate_hz = float(data_rate_hz)
            self._window = max(2, round(self._window / self.data_rate_hz * data_rate_hz))
        fmt = rotation_format or self.port.rotation_format
        units = temperature_units or self.port.temperature_units
        self.port = GyroPort(self.link, fmt, units, self._anomaly)
        return self.replies

    # ----------------------------------------------------------------------------- the loop

    def _anomaly(self, event: StreamEvent) -> None:
        if self.on_anomaly is not None:
            self.on_anomaly(event, self.t_s)

    @property
    def t_s(self) -> float:
        """The frame clock: end of the last good frame's interval [s] (0 before the first)."""
        return (self.index + 1) / self.data_rate_hz

    def poll(self, timeout_s: float = 0.01) -> int:
        """Read what has arrived (waiting up to `timeout_s` for the first byte), decode, take
        every good frame; returns how many."""
        try:
            data = read_available(self.link, timeout_s)
        except (OSError, ValueError, serial.SerialException) as exc:  # the port closed
            self.link_error = f"{type(exc).__name__}: {exc}"
            return 0
        if self._pending:
            data, self._pending = self._pending + data, b""
        if not data:
            return 0
        if self.on_bytes is not None:
            self.on_bytes("gyro_to_bench", data, self.t_s)
        frames = self.port.decoder.feed(data)
        samples = [self._take(frame) for frame in frames]
        if self.publish is not None and samples:
            self._publish(samples)
        return len(frames)

    def _take(self, frame: FormatAFrame) -> tuple[float, dict[str, float]]:
        self.index = next_index(self.index, self._last_seq, frame.sequence)
        self._last_seq = frame.sequence
        self.frames += 1
        t = self.t_s
        if frame.rotation_format is RotationFormat.RATE:
            x, y, z = frame.rotation
        else:
            x, y, z = frame.rate_rad_s(self.data_rate_hz)
        self._cols.append((self.index, t, x, y, z))
        if self.frames % self._stats_every == 0 or self.frames == 1:
            self._update_stats()
        return t, {
            "ratetable.rate_x": x,
            "ratetable.rate_y": y,
            "ratetable.rate_z": z,
            "ratetable.frame_index": float(self.index),
            "ratetable.status": float(frame.status.to_byte()),
            "ratetable.temperature": float(frame.temperature),
            **self._stats,
        }

    def _publish(self, samples: list[tuple[float, dict[str, float]]]) -> None:
        """Publish the frames of one read; the table is looked up once for all of them."""
        assert self.publish is not None
        if self.profile is not None:
            tp = np.array([t for t, _ in samples]) - self.profile_offset_s
            dt = 1.0 / self.data_rate_hz
            rates = self.profile.mean_rate(tp - dt, tp).tolist()
            angles = self.profile.angle(tp).tolist()
            axis = f"ratetable.rate_{self.axis}"
            for (_, values), rate, angle in zip(samples, rates, angles, strict=True):
                values["table.rate"] = rate
                values["table.angle"] = angle
                values["ratetable.error"] = values[axis] - rate
        for t, values in samples:
            self.publish(t, values)

    def _update_stats(self) -> None:
        now = time.monotonic()
        self._rate_marks.append((now, self.frames))
        while len(self._rate_marks) > 2 and now - self._rate_marks[1][0] >= 1.0:
            self._rate_marks.pop(0)
        (t0, n0) = self._rate_marks[0]
        if now - t0 > 0.05:
            self.frame_rate_hz = (self.frames - n0) / (now - t0)
        tail = self._cols.tail(self._window)[:, 2:]
        mean, std = tail.mean(axis=0), tail.std(axis=0, ddof=1) if len(tail) > 1 else (0, 0, 0)
        c = self.port.counters
        self._stats = {
            **{f"ratetable.mean_{a}": float(mean[i]) for i, a in enumerate(AXES)},
            **{f"ratetable.std_{a}": float(std[i]) for i, a in enumerate(AXES)},
            "ratetable.frame_rate": self.frame_rate_hz,
            "ratetable.crc_errors": float(c.crc_errors),
            "ratetable.seq_gaps": float(c.sequence_gaps),
            "ratetable.frames_missing": float(c.frames_missing),
            "ratetable.bytes_skipped": float(c.bytes_skipped),
        }

    def run(
        self,
        duration_s: float | None = None,
        should_stop: Callable[[], bool] = lambda: False,
        idle_timeout_s: float | None = None,
        on_tick: Callable[[RateTableReader], None] | None = None,
    ) -> None:
        """Poll until `duration_s` of frame clock has passed, `should_stop()`, or the line has
        been silent for `idle_timeout_s` after the first frame."""
        last_data = time.monotonic()
        while not should_stop() and self.link_error is None:
            got = self.poll(0.01)
            now = time.monotonic()
            if got:
                last_data = now
            elif idle_timeout_s is not None and self.frames and now - last_data > idle_timeout_s:
                return
            if on_tick is not None:
                on_tick(self)
            if duration_s is not None and self.t_s >= duration_s - 1e-9:
                return

    # ----------------------------------------------------------------------------- results

    def counters(self) -> dict[str, int]:
        c = self.port.counters.as_dict()
        c["frames_taken"] = self.frames
        c["frame_slots"] = self.index + 1
        return c

    def data(self) -> RateTableData:
        a = self._cols.array()
        t = a[:, 1]
        table = np.full(len(t), math.nan)
        if self.profile is not None and len(t):
            tp, dt = t - self.profile_offset_s, 1.0 / self.data_rate_hz
            table = self.profile.mean_rate(tp - dt, tp)
        return RateTableData(
            t, a[:, 2:5], table, a[:, 0].astype(np.int64), self.data_rate_hz, self.axis
        )


def data_from_frames(
    frames: list[FormatAFrame],
    data_rate_hz: float,
    axis: str = "z",
    profile: RateProfile | None = None,
    profile_offset_s: float = 0.0,
) -> RateTableData:
    """The same `RateTableData` from decoded frames (a record read back, a capture file)."""
    idx = np.empty(len(frames), np.int64)
    rates = np.empty((len(frames), 3))
    index, last = -1, None
    for i, f in enumerate(frames):
        index = next_index(index, last, f.sequence)
        last = f.sequence
        idx[i] = index
        rates[i] = (
            f.rotation if f.rotation_format is RotationFormat.RATE else f.rate_rad_s(data_rate_hz)
        )
    t = (idx + 1) / data_rate_hz
    table = np.full(len(t), math.nan)
    if profile is not None and len(t):
        tp = t - profile_offset_s
        table = profile.mean_rate(tp - 1.0 / data_rate_hz, tp)
    return RateTableData(t, rates, table, idx, float(data_rate_hz), axis)
