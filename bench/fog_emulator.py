"""The bench's FOG emulator: a KVH DSP-1750 on its RS-422 line, as a board sees it.

The clock calls :meth:`FogEmulator.emit` once per tick (one gyro period of the plant, 1 kHz by
default) with the plant's sensor sample, and :meth:`FogEmulator.service` to answer the ASCII
commands the board sent. The emulator keeps what a real unit keeps: the sequence counter (0…127,
then 0), the status byte, the configuration (data rate, rotation format, temperature units, line
rate, configuration mode), and the two invalid frames a unit sends after a configuration change.

Wire values: rotation float32 in rad/s (``RATE``) or rad (``DELTA``: rate × 1/DR, the angle over
one sample period of the latest tick's mean rate); acceleration float32 in g
(``protocols.units.mps2_to_g``); temperature int16, rounded to the nearest degree in the configured
units. Vectors are in the sensor (camera) frame, as the plant gives them.

Data rate vs tick rate: a phase accumulator in whole Hz decides how many frames a tick carries:
``DR`` frames per ``tick_rate_hz`` ticks, the first tick after a (re)start sending. A DR that
divides the tick rate gives a frame every k-th tick exactly (1000 Hz ticks, ``=DR,500``: every 2nd
tick); any other DR gives the right mean rate with a jitter of one tick, and a DR above the tick
rate sends bursts of several frames per tick (each carrying that tick's values).

Replies (ASCII, CR LF terminated, written between frames on the same line; a board's frame decoder
skips them as garbage, as it would a real unit's):

* accepted set command: ``OK,<NAME>,<value>`` (``OK,DR,500``, ``OK,CONFIG,1``);
* query: ``<NAME>,<value>`` (``DR,1000``, ``ROTFMT,RATE``, ``TEMPUNITS,C``, ``BAUD,921600``,
  ``CONFIG,0``);
* ``?BIT``: ``BIT,PASS,STATUS=77`` (status byte in hex), ``BIT,FAIL,STATUS=00`` while the
  :meth:`~FogEmulator.clear_status` fault is on;
* refused or malformed command: ``ERR,<reason>`` (``ERR,unknown command '=FOO,1'; known: …``,
  ``ERR,5000 Hz needs 1800000 bit/s; 921600 baud carries at most 2560 frames/s …``); a line
  longer than ``MAX_LINE_LEN`` gets ``ERR,command line longer than 64 characters``.

Configuration changes: an accepted ``=DR``/``=ROTFMT``/``=TEMPUNITS``/``=BAUD`` outside
configuration mode (even to the same value: the unit reconfigures), or leaving configuration mode
with ``=CONFIG,0``, makes the next two frames carry status 0x00. ``=CONFIG,1`` stops the output
until ``=CONFIG,0``; the sequence counter does not advance meanwhile (no frame is produced).
``=BAUD`` is refused when the current data rate would not fit the new line rate; once the ``OK``
reply is out, the bench end of the link is switched to the new rate if it has a ``baudrate``
(a pty ignores it).

Fault hooks (for fault-reaction tests; each effect is counted in :class:`FogEmulatorCounters`):
``drop_next(n)`` (frames produced, sequence advancing, not sent), ``corrupt_next(n)`` (a CRC bit
flipped), ``freeze_sequence(on)`` (frames repeat the last sequence), ``stuck(on)`` (frames repeat
the last values sent), ``silence(on)`` (nothing written: no frames, no replies; the unit keeps
running, so the sequence advances), ``garbage(nbytes)`` (random bytes on the line now, never
containing a frame header), ``clear_status(on)`` (status 0x00). They may be called from another
thread than the clock's.
"""

from __future__ import annotations

import math
import random
import threading
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Protocol

from drivers.fog_port import FogPort, ReceivedCommand
from protocols.kvh_commands import (
    DEFAULT_BAUD,
    DEFAULT_DATA_RATE_HZ,
    MAX_DATA_RATE_HZ,
    MAX_LINE_LEN,
    MIN_DATA_RATE_HZ,
    SUPPORTED_BAUDS,
    Command,
    CommandError,
    QueryBit,
    QuerySetting,
    SetBaud,
    SetConfigMode,
    SetDataRate,
    SetRotationFormat,
    SetTemperatureUnits,
    Setting,
    check_rate_fits_line,
)
from protocols.kvh_frame import (
    ALL_INVALID,
    ALL_VALID,
    HEADER,
    SEQUENCE_MODULO,
    FormatAFrame,
    RotationFormat,
    Status,
    TemperatureUnits,
    encode_frame,
)
from protocols.units import celsius_to_fahrenheit, mps2_to_g

INVALID_FRAMES_AFTER_CHANGE: int = 2
"""Frames with status 0x00 a unit sends after a configuration change."""

Vec3 = tuple[float, float, float]


class SensorSample(Protocol):
    """What `emit` needs of a sample: `plant_sim.plant.PlantTick` has it, so has `FogSample`."""

    @property
    def fog_rate_rad_s(self) -> Sequence[float]: ...

    @property
    def accel_mps2(self) -> Sequence[float]: ...

    @property
    def temperature_c(self) -> float: ...


@dataclass(frozen=True)
class FogSample:
    """A sensor sample without a plant: rates rad/s, specific force m/s², temperature °C."""

    fog_rate_rad_s: Vec3 = (0.0, 0.0, 0.0)
    accel_mps2: Vec3 = (0.0, 0.0, 9.80665)
    temperature_c: float = 25.0


@dataclass(frozen=True)
class FogSettings:
    """The unit's configuration as it stands (what the `?` queries report)."""

    rate_hz: int
    rotation_format: RotationFormat
    temperature_units: TemperatureUnits
    baud: int
    config_mode: bool


@dataclass
class FogEmulatorCounters:
    """What the emulator has done since it was created."""

    ticks: int = 0
    """Calls of `emit`."""
    frames_sent: int = 0
    """Frames written to the line (corrupted ones included)."""
    frames_invalid: int = 0
    """Of those, frames with status 0x00 (after a configuration change, or `clear_status`)."""
    bytes_sent: int = 0
    """Bytes written: frames, replies and garbage."""
    bytes_not_taken: int = 0
    """Bytes the link did not take (its buffer full, non-blocking write)."""
    ticks_in_config: int = 0
    """Ticks during which configuration mode held the output."""
    commands_ok: int = 0
    commands_refused: int = 0
    """Commands refused: malformed, unknown, out of range, or not fitting the line."""
    replies: int = 0
    """Reply lines written (OK, query answers, BIT, ERR)."""
    config_changes: int = 0
    frames_dropped: int = 0
    frames_corrupted: int = 0
    frames_bit_flipped: int = 0
    frames_frozen: int = 0
    """Frames sent with the previous frame's sequence (`freeze_sequence`)."""
    frames_stuck: int = 0
    """Frames sent with stale values (`stuck`)."""
    frames_silenced: int = 0
    replies_silenced: int = 0
    frames_status_cleared: int = 0
    garbage_bytes: int = 0
    baud_switch_errors: int = 0
    """`=BAUD` accepted but the bench's link refused the new rate (the setting is then kept)."""

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


@dataclass(frozen=True)
class CommandResult:
    """One command line handled by `service`: accepted or not, and the reply (without CR LF)."""

    line: bytes
    ok: bool
    reply: str
    sent: bool
    """False when the reply was not written (the `silence` fault)."""


FLOAT32_MAX: float = 3.4028234663852886e38


def _f32_saturate(x: float) -> float:
    """Clamp a finite value to what a float32 field holds (a unit saturates, it does not fail)."""
    return max(-FLOAT32_MAX, min(FLOAT32_MAX, x)) if math.isfinite(x) else x


def _whole_positive(name: str, value: float) -> int:
    if value <= 0 or value != int(value):
        raise ValueError(f"{name} must be a positive whole number, got {value!r}")
    return int(value)


class FogEmulator:
    """A KVH DSP-1750 on the line behind `port`: frames out per tick, commands answered.

    `rate_hz` is the data rate (frames/s), `tick_rate_hz` the rate at which the clock calls
    `emit` (Hz, whole), `baud` the line rate (bit/s) the data rate must fit. `seed` seeds the
    `garbage` bytes.
    """

    def __init__(
        self,
        port: FogPort,
        rate_hz: int = DEFAULT_DATA_RATE_HZ,
        rotation_format: RotationFormat = RotationFormat.RATE,
        temperature_units: TemperatureUnits = TemperatureUnits.CELSIUS,
        baud: int = DEFAULT_BAUD,
        *,
        tick_rate_hz: float = 1000.0,
        seed: int = 0,
    ) -> None:
        rate = _whole_positive("rate_hz", rate_hz)
        if not MIN_DATA_RATE_HZ <= rate <= MAX_DATA_RATE_HZ:
            raise ValueError(f"rate_hz must be {MIN_DATA_RATE_HZ}..{MAX_DATA_RATE_HZ}, got {rate}")
        if baud not in SUPPORTED_BAUDS:
            raise ValueError(f"baud must be one of {', '.join(map(str, SUPPORTED_BAUDS))}")
        try:
            check_rate_fits_line(rate, baud)
        except CommandError as exc:
            raise ValueError(str(exc)) from None
        self.port = port
        self.tick_rate_hz = _whole_positive("tick_rate_hz", tick_rate_hz)
        self.counters = FogEmulatorCounters()
        self._rate_hz = rate
        self._rotation_format = RotationFormat(rotation_format)
        self._temperature_units = TemperatureUnits(temperature_units)
        self._baud = baud
        self._config_mode = False
        self._invalid_pending = 0
        self._last_seq: int | None = None
        self._last_values: tuple[Vec3, Vec3, int] | None = None
        self._stuck_values: tuple[Vec3, Vec3, int] | None = None
        self._phase = 0
        self._restart_phase()
        self._drop = 0
        self._corrupt = 0
        self._frozen = False
        self._stuck = False
        self._silent = False
        self._status_cleared = False
        self._overlong_seen = port.counters.overlong_lines
        self._rng = random.Random(seed)
        self._lock = threading.RLock()
        self._bit_flips = 0
        self._scale_step = 0.0
        self._bias_step = 0.0
        self._noise_sigma = 0.0
        self._delay_frames = 0
        self._history: deque[list[float]] = deque()

    # ----------------------------------------------------------------------------- state

    @property
    def settings(self) -> FogSettings:
        """A snapshot of the configuration."""
        return FogSettings(
            rate_hz=self._rate_hz,
            rotation_format=self._rotation_format,
            temperature_units=self._temperature_units,
            baud=self._baud,
            config_mode=self._config_mode,
        )

    @property
    def sequence(self) -> int | None:
        """Sequence number of the last frame produced (None before the first)."""
        return self._last_seq

    @property
    def invalid_pending(self) -> int:
        """Frames still to go with status 0x00 after the last configuration change."""
        return self._invalid_pending

    # ----------------------------------------------------------------------------- output

    def emit(self, sample: SensorSample) -> int:
        """One tick: send the frames due (0, 1, or a burst above the tick rate); returns how many
        were written to the line."""
        with self._lock:
            self.counters.ticks += 1
            if self._config_mode:
                self.counters.ticks_in_config += 1
                return 0
            self._phase += self._rate_hz
            due = self._phase // self.tick_rate_hz
            self._phase -= due * self.tick_rate_hz
            written = 0
            for _ in range(due):
                written += self._produce(sample)
            return written

    def retick(self, tick_rate_hz: float) -> None:
        """Change the rate at which the clock calls `emit` (Hz, whole): a clock that ticks once
        per frame follows the data rate after a ``=DR`` command this way."""
        with self._lock:
            self.tick_rate_hz = _whole_positive("tick_rate_hz", tick_rate_hz)
            self._restart_phase()

    def _restart_phase(self) -> None:
        # The first tick after a (re)start sends a frame.
        self._phase = max(0, self.tick_rate_hz - self._rate_hz)

    def _values(self, sample: SensorSample) -> tuple[Vec3, Vec3, int]:
        """Wire values of a sample: rotation (rad/s or rad), g, int16 temperature."""
        dt = 1.0 / self._rate_hz if self._rotation_format is RotationFormat.DELTA else 1.0
        rates = self._signal_faults([float(v) for v in sample.fog_rate_rad_s])
        rx, ry, rz = (_f32_saturate(v * dt) for v in rates)
        ax, ay, az = (_f32_saturate(mps2_to_g(float(v))) for v in sample.accel_mps2)
        temp = float(sample.temperature_c)
        if self._temperature_units is TemperatureUnits.FAHRENHEIT:
            temp = celsius_to_fahrenheit(temp)
        temp_int = round(temp) if math.isfinite(temp) else 0
        temp_int = min(32767, max(-32768, temp_int))
        return (rx, ry, rz), (ax, ay, az), temp_int

    def _signal_faults(self, rates: list[float]) -> list[float]:
        """The rate faults on the gyro's output [rad/s, sensor frame]: scale-factor step, bias
        step, noise burst, then extra latency (whole frames)."""
        if self._scale_step:
            rates = [v * (1.0 + self._scale_step) for v in rates]
        if self._bias_step:
            rates = [v + self._bias_step for v in rates]
        if self._noise_sigma:
            g, sd = self._rng.gauss, self._noise_sigma
            rates = [v + g(0.0, sd) for v in rates]
        if self._delay_frames:
            hist = self._history
            if not hist:
                hist.extend([rates] * self._delay_frames)
            hist.append(rates)
            rates = hist.popleft()
        return rates

    def _produce(self, sample: SensorSample) -> int:
        """Make the next frame (sequence, status, values) and put it on the line, faults applied."""
        c = self.counters
        if self._frozen and self._last_seq is not None:
            seq = self._last_seq
            frozen = True
        else:
            seq = 0 if self._last_seq is None else (self._last_seq + 1) % SEQUENCE_MODULO
            frozen = False
        self._last_seq = seq
        status: Status = ALL_VALID
        if self._invalid_pending:
            self._invalid_pending -= 1
            status = ALL_INVALID
        cleared = self._status_cleared
        if cleared:
            status = ALL_INVALID
        if self._stuck:
            if self._stuck_values is None:
                self._stuck_values = self._last_values or self._values(sample)
            values = self._stuck_values
        else:
            values = self._values(sample)
        self._last_values = values
        if self._drop:
            self._drop -= 1
            c.frames_dropped += 1
            return 0
        if self._silent:
            c.frames_silenced += 1
            return 0
        rotation, accel, temp = values
        frame = FormatAFrame(
            rotation,
            accel,
            status=status,
            sequence=seq,
            temperature=temp,
            rotation_format=self._rotation_format,
            temperature_units=self._temperature_units,
        )
        wire = encode_frame(frame)
        if self._bit_flips:
            self._bit_flips -= 1
            c.frames_bit_flipped += 1
            bit = self._rng.randrange(4 * 8, 32 * 8)  # a payload bit: the CRC no longer fits
            wire = bytearray(wire)
            wire[bit // 8] ^= 1 << (bit % 8)
            wire = bytes(wire)
        if self._corrupt:
            self._corrupt -= 1
            c.frames_corrupted += 1
            wire = wire[:-1] + bytes([wire[-1] ^ 0x01])
        self._write(wire)
        c.frames_sent += 1
        c.frames_invalid += status is ALL_INVALID
        c.frames_status_cleared += cleared
        c.frames_frozen += frozen
        c.frames_stuck += self._stuck
        return 1

    def _write(self, data: bytes) -> None:
        before = self.port.counters.bytes_dropped
        self.port.send_bytes(data)
        not_taken = self.port.counters.bytes_dropped - before
        self.counters.bytes_sent += len(data) - not_taken
        self.counters.bytes_not_taken += not_taken

    # ----------------------------------------------------------------------------- commands

    def service(self, timeout: float = 0.0) -> list[CommandResult]:
        """Answer the commands that arrived (waiting up to `timeout` s for the first line)."""
        received = self.port.read_commands(timeout) if timeout > 0 else self.port.poll_commands()
        with self._lock:
            results: list[CommandResult] = []
            overlong = self.port.counters.overlong_lines
            for _ in range(overlong - self._overlong_seen):
                self.counters.commands_refused += 1
                reply = f"ERR,command line longer than {MAX_LINE_LEN} characters"
                results.append(CommandResult(b"", False, reply, self._reply(reply)))
            self._overlong_seen = overlong
            for rc in received:
                results.append(self._handle(rc))
            return results

    def _handle(self, rc: ReceivedCommand) -> CommandResult:
        c = self.counters
        after_reply: Callable[[], None] | None = None
        try:
            if rc.command is None:
                raise rc.error or CommandError("unparsable command")
            reply, after_reply = self._apply(rc.command)
            ok = True
            c.commands_ok += 1
        except CommandError as exc:
            reply = f"ERR,{exc}"
            ok = False
            c.commands_refused += 1
        sent = self._reply(reply)
        if after_reply is not None:
            after_reply()
        return CommandResult(rc.line, ok, reply, sent)

    def _reply(self, text: str) -> bool:
        if self._silent:
            self.counters.replies_silenced += 1
            return False
        self._write(text.encode("ascii", "replace") + b"\r\n")
        self.counters.replies += 1
        return True

    def _changed(self) -> None:
        self.counters.config_changes += 1
        if not self._config_mode:
            self._invalid_pending = INVALID_FRAMES_AFTER_CHANGE
            self._restart_phase()

    def _query(self, setting: Setting) -> str:
        value = {
            Setting.CONFIG: str(int(self._config_mode)),
            Setting.DR: str(self._rate_hz),
            Setting.ROTFMT: self._rotation_format.value,
            Setting.TEMPUNITS: self._temperature_units.value,
            Setting.BAUD: str(self._baud),
        }[setting]
        return f"{setting.value},{value}"

    def _apply(self, command: Command) -> tuple[str, Callable[[], None] | None]:
        """Apply one parsed command: (reply, action to run once the reply is out, or None)."""
        match command:
            case QueryBit():
                status = ALL_INVALID if self._status_cleared else ALL_VALID
                verdict = "PASS" if status.all_valid else "FAIL"
                return f"BIT,{verdict},STATUS={status.to_byte():02X}", None
            case QuerySetting(setting):
                return self._query(setting), None
            case SetConfigMode(enabled):
                if enabled and not self._config_mode:
                    self._config_mode = True
                elif not enabled and self._config_mode:
                    self._config_mode = False
                    self._changed()
                return f"OK,CONFIG,{int(enabled)}", None
            case SetDataRate(rate):
                check_rate_fits_line(rate, self._baud)
                self._rate_hz = rate
                self._changed()
                return f"OK,DR,{rate}", None
            case SetRotationFormat(fmt):
                self._rotation_format = fmt
                self._stuck_values = None
                self._changed()
                return f"OK,ROTFMT,{fmt.value}", None
            case SetTemperatureUnits(units):
                self._temperature_units = units
                self._stuck_values = None
                self._changed()
                return f"OK,TEMPUNITS,{units.value}", None
            case SetBaud(baud):
                try:
                    check_rate_fits_line(self._rate_hz, baud)
                except CommandError as exc:
                    raise CommandError(
                        f"=BAUD,{baud} cannot carry the data rate {self._rate_hz} Hz: {exc}"
                    ) from None
                old = self._baud
                self._baud = baud
                self._changed()
                return f"OK,BAUD,{baud}", lambda: self._switch_baud(old, baud)
        raise CommandError(f"command {command!r} is not supported")

    def _switch_baud(self, old: int, baud: int) -> None:
        link = self.port.link
        if not hasattr(link, "baudrate"):
            return
        try:
            flush = getattr(link, "flush", None)
            if flush is not None:
                flush()
            link.baudrate = baud  # type: ignore[attr-defined]
        except (OSError, ValueError):  # serial.SerialException is an OSError
            self.counters.baud_switch_errors += 1
            self._baud = old

    # ----------------------------------------------------------------------------- faults

    def drop_next(self, n: int) -> None:
        """Leave the next `n` frames off the line (their sequence numbers are used up)."""
        with self._lock:
            self._drop += max(0, int(n))

    def corrupt_next(self, n: int) -> None:
        """Send the next `n` frames with one CRC bit flipped."""
        with self._lock:
            self._corrupt += max(0, int(n))

    def freeze_sequence(self, on: bool) -> None:
        """While on, frames carry the sequence number of the last frame (it stops counting)."""
        with self._lock:
            self._frozen = bool(on)

    def stuck(self, on: bool) -> None:
        """While on, frames repeat the values of the last frame produced before it went on."""
        with self._lock:
            self._stuck = bool(on)
            self._stuck_values = None

    def silence(self, on: bool) -> None:
        """While on, nothing goes on the line (frames and replies); the unit keeps counting."""
        with self._lock:
            self._silent = bool(on)

    def garbage(self, nbytes: int) -> int:
        """Write `nbytes` random bytes on the line now (never holding a frame header)."""
        with self._lock:
            n = max(0, int(nbytes))
            data = bytearray(self._rng.randbytes(n))
            # No header inside; none completed with the bytes before (a frame's CRC ending in
            # FE 81 FF, FE 81 or FE: the first byte is not 81, FF or 55); none with what follows.
            while (i := data.find(HEADER)) >= 0:
                data[i] = 0x00
            if n and data[0] in HEADER[1:]:
                data[0] = 0x00
            for k in range(max(0, n - 3), n):
                if data[k] == HEADER[0]:
                    data[k] = 0x00
            if self._silent:
                return 0
            self._write(bytes(data))
            self.counters.garbage_bytes += n
            return n

    def bit_flip_next(self, n: int) -> None:
        """Flip one random payload bit (bytes 4–31) in each of the next `n` frames."""
        with self._lock:
            self._bit_flips += max(0, int(n))

    def rate_faults(
        self,
        *,
        bias_rad_s: float | None = None,
        scale: float | None = None,
        noise_rad_s: float | None = None,
        delay_frames: int | None = None,
    ) -> None:
        """Set (or, with 0, clear) the signal faults: a bias step [rad/s] and a scale-factor
        step (dimensionless, output × (1 + scale)) on every axis, white noise of that σ [rad/s],
        extra latency of whole frames. None leaves a term as it is."""
        with self._lock:
            if bias_rad_s is not None:
                self._bias_step = float(bias_rad_s)
            if scale is not None:
                self._scale_step = float(scale)
            if noise_rad_s is not None:
                self._noise_sigma = max(0.0, float(noise_rad_s))
            if delay_frames is not None:
                self._delay_frames = max(0, int(delay_frames))
                self._history.clear()

    def clear_status(self, on: bool) -> None:
        """While on, frames carry status 0x00 (every axis invalid) and `?BIT` reports FAIL."""
        with self._lock:
            self._status_cleared = bool(on)
