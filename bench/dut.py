"""The emulated board as a device under test: its configuration, and `bench board` to run it.

This is the one bench module that imports `controllers` (DESIGN.md): it builds the reference
firmware's configuration from the plant's numbers (the identification a board maker would have
done on this gimbal) and starts the firmware on a serial port and a CAN bus, as its own process or
as a thread of the bench. Either way the bench reaches it only through those wires.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from bench.errors import CliError
from controllers.board import CONTROLLERS, VARIANTS, BoardConfig, BoardFirmware
from controllers.stabilizer import AxisModel, StabilizerGains
from plant_sim.gimbal_params import JOINTS, GimbalParams

if TYPE_CHECKING:
    from bench.lockstep import LockstepLoop
    from bench.nav_emulator import NavEmulator
    from controllers.board_runner import BoardRunner
    from drivers.serial_link import PtyPair
    from drivers.slcan_bridge import SlcanPtyBridge
    from plant_sim.plant import Plant
# The plant (MuJoCo), python-can and pyserial load inside the functions that need them.


def board_axes(
    gimbal: GimbalParams | None = None, inertias: Sequence[float] | None = None
) -> tuple[AxisModel, ...]:
    """The board's axis models from the plant's inertias, friction and torque limits.

    `inertias` [kg·m²] are the plant's `joint_inertias()` if you have a plant at hand; without
    them a plant is built to read them off."""
    params = gimbal or GimbalParams()
    if inertias is None:
        from plant_sim.plant import Plant, PlantConfig

        inertias = Plant(PlantConfig(gimbal=params)).joint_inertias()
    return tuple(
        AxisModel(
            inertia_kgm2=float(inertias[i]),
            coulomb_nm=params.friction[j].coulomb_nm,
            static_nm=params.friction[j].static_nm,
            stribeck_rad_s=params.friction[j].stribeck_rad_s,
            viscous_nms_per_rad=params.friction[j].viscous_nms_per_rad,
            torque_limit_nm=params.motors[j].torque_limit_nm,
        )
        for i, j in enumerate(JOINTS)
    )


REAL_TIME_LOOP_DELAY_MS = 6.3
"""Rate-loop delay the board process designs its gains for: the lockstep 3.3 ms, one more tick
(a real-time bench applies a torque at the tick after it arrives), 2 ms margin for jitter on a
shared machine. Measured over SLCAN on disturbance 1, LOS p-p (worse axis) in 6 runs each:
3.3 ms 3.2–7.7 mrad, 4.3 ms 0.22–0.74 mrad, 6.3 ms 0.23–0.52 mrad."""


def board_model(
    gimbal: GimbalParams | None = None, plant: Plant | None = None
) -> tuple[tuple[AxisModel, ...], tuple[tuple[float, ...], ...]]:
    """What the board knows of the gimbal: its axis models and the joints' mass matrix at the
    centred pose, read off the plant (or one built from `gimbal`), as an identification would."""
    if plant is None:
        from plant_sim.plant import Plant, PlantConfig

        plant = Plant(PlantConfig(gimbal=gimbal or GimbalParams()))
    m = plant.joint_mass_matrix()
    axes = board_axes(plant.config.gimbal, [float(m[i, i]) for i in range(len(JOINTS))])
    return axes, tuple(tuple(float(x) for x in row) for row in m)


def board_config(
    controller: str = "stabilizer", variant: str = "none", gimbal: GimbalParams | None = None, **kw
) -> BoardConfig:
    if controller not in CONTROLLERS:
        raise CliError(f"unknown controller {controller!r}; known: {', '.join(CONTROLLERS)}")
    if variant not in VARIANTS:
        raise CliError(f"unknown fault variant {variant!r}; known: {', '.join(VARIANTS)}")
    axes, mass = board_model(gimbal)
    kw.setdefault("mass_matrix", mass)
    return BoardConfig(axes=axes, controller=controller, variant=variant, **kw)


def start_board_thread(
    serial_spec: str,
    can_spec: str,
    controller: str = "stabilizer",
    variant: str = "none",
    clock: Callable[[], float] | None = None,
    start: bool = True,
    **board_kw: Any,
) -> BoardRunner:
    """The emulated board in a thread of this process, on its own ends of the wires.

    `clock` is the board's time base: wall time by default; in lockstep, the bench's simulated
    time, so that the board's timeouts count simulated time as a lockstep-capable board's do."""
    from controllers.board_runner import BoardRunner
    from drivers.can_link import open_bus
    from drivers.serial_link import open_serial

    runner = BoardRunner(
        BoardFirmware(board_config(controller, variant, **board_kw)),
        open_serial(serial_spec, timeout=0.0),
        open_bus(can_spec),
        **({"clock": clock} if clock is not None else {}),
    )
    if start:
        runner.start_thread()
    else:
        runner.begin()
    return runner


@dataclass
class BoardProcess:
    """The emulated board running as its own `bench board` process, and the bench's ends of
    its wires: `pty.bench` (the gyro line) and `bus` (a virtual bus the SLCAN bridge relays)."""

    pty: PtyPair
    bus: Any
    bridge: SlcanPtyBridge
    proc: subprocess.Popen
    output: tuple[str, str] | None = None
    command: list[str] | None = None
    powered: bool = True
    power_cycles: int = 0

    def power(self, on: bool) -> None:
        """The `board.power_off` fault in real time: off kills the process (power lost, no
        goodbye on any wire); on starts a fresh one on the same pty and SLCAN pty, which boots
        as at power-up."""
        if on == self.powered or self.command is None:
            return
        self.powered = on
        if not on:
            self.proc.kill()
            self.proc.communicate(timeout=10)
            self._drain_dead_board()
            return
        self.power_cycles += 1
        self.proc = subprocess.Popen(
            self.command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )

    def _drain_dead_board(self) -> None:
        """What the dead board wrote that its SLCAN pty still holds (a pty keeps it until the
        next open of its board end) goes through now, while it is off, and not after the new
        board opens the pty, where it would pass for the new board's frames."""
        import os

        fd = os.open(self.bridge.board_path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            time.sleep(0.05)
        finally:
            os.close(fd)

    def finish(self, timeout_s: float = 30.0) -> tuple[str, str]:
        """Wait for the board to exit by itself (its --duration); its (stdout, stderr)."""
        if self.output is None:
            self.output = self.proc.communicate(timeout=timeout_s)
        return self.output


@contextmanager
def board_process(
    channel: str, duration_s: float, *board_args: str, open_timeout_s: float = 20.0
) -> Iterator[BoardProcess]:
    """Start `bench board` on a fresh pty and an SLCAN pty bridged to virtual bus `channel`;
    yield once the board has opened its CAN adapter; stop it and close every wire on exit."""
    import can

    from drivers.can_link import open_bus
    from drivers.serial_link import PtyPair
    from drivers.slcan_bridge import SlcanPtyBridge

    pty = PtyPair(timeout=0)
    bus = can.Bus(interface="virtual", channel=channel)
    relay = open_bus(f"virtual:{channel}")
    bridge = SlcanPtyBridge(relay)
    cmd = [
        sys.executable,
        "-m",
        "bench.cli",
        "board",
        "--serial",
        pty.board_path,
        "--can",
        f"slcan:{bridge.board_path}@1000000",
        "--duration",
        str(duration_s),
        *board_args,
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    board = BoardProcess(pty, bus, bridge, proc, command=cmd)
    try:
        if not bridge.wait_open(timeout=open_timeout_s):
            raise TimeoutError(f"the board process did not open {bridge.board_path} in time")
        yield board
    finally:
        if board.output is None:
            board.proc.terminate()
            board.finish(timeout_s=20.0)
        bridge.close()
        relay.shutdown()
        bus.shutdown()
        pty.close()


@contextmanager
def lockstep_with_board(
    channel: str,
    plant: Plant,
    variant: str = "none",
    nav: NavEmulator | None = None,
    threaded: bool = False,
    **board_kw: Any,
) -> Iterator[tuple[LockstepLoop, BoardRunner]]:
    """The bench in lockstep with the emulated board in a thread on simulated time: a fresh pty
    for the gyro line and virtual bus `channel` for CAN; everything closed on exit."""
    import can

    from bench.drive_emulator import DriveBank
    from bench.fog_emulator import FogEmulator
    from bench.lockstep import LockstepLoop
    from drivers.fog_port import FogPort
    from drivers.serial_link import PtyPair
    from plant_sim.gimbal_params import PEAK_TORQUE_NM

    with PtyPair(timeout=0) as pty:
        bus = can.Bus(interface="virtual", channel=channel)
        loop = LockstepLoop(
            plant,
            FogEmulator(FogPort(pty.bench)),
            DriveBank([PEAK_TORQUE_NM[j] for j in JOINTS]),
            bus,
            nav=nav,
        )

        def make() -> BoardRunner:
            return start_board_thread(
                pty.board_path,
                f"virtual:{channel}",
                variant=variant,
                clock=lambda: loop.last.t_s,
                start=threaded,
                **board_kw,
            )

        board = SwitchedBoard(make, loop, threaded)
        try:
            yield loop, board  # type: ignore[misc]
        finally:
            board.shut_down()
            bus.shutdown()


class SwitchedBoard:
    """The in-process board behind a power switch (the `board.power_off` fault): off, it reads
    and sends nothing, and its wires are let go; on again, a fresh firmware boots on the same
    wires and configures the gyro and arms the drives as at power-up. Everything else is the
    running `BoardRunner`'s (`firmware`, `stats`, `pump`...)."""

    def __init__(self, make: Callable[[], BoardRunner], loop: Any, threaded: bool) -> None:
        self._make, self._loop, self._threaded = make, loop, threaded
        self.runner = make()
        self.powered = True
        self.power_cycles = 0
        self._attach()

    def _attach(self) -> None:
        if not self._threaded:
            self._loop.board_pump = self.runner.pump

    def power(self, on: bool) -> None:
        if on == self.powered:
            return
        self.powered = on
        if not on:
            self._stop_runner()
            self._loop.board_pump = _dead_board
            return
        self.power_cycles += 1
        self.runner = self._make()
        self._attach()

    def _stop_runner(self) -> None:
        self.runner.stop()
        self.runner.bus.shutdown()
        self.runner.serial.close()

    def shut_down(self) -> None:
        if self.powered:
            self._stop_runner()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.runner, name)


def _dead_board(wait_s: float) -> None:
    """The pump of a board with no power: time passes, nothing happens."""
    time.sleep(max(0.0, wait_s))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "board",
        help="run the emulated controller board (reference firmware) on a serial port and CAN",
        description="Run the reference firmware as a board: it configures the gyro on --serial, "
        "arms the four drives on --can, then controls on every gyro frame. Prints its loop "
        "timing as JSON on exit (Ctrl-C or --duration).",
    )
    p.add_argument(
        "--serial",
        required=True,
        metavar="PORT",
        help="gyro line: /dev/ttyUSB0[?baud=921600], a /dev/pts/N, or a pyserial URL",
    )
    p.add_argument(
        "--can",
        required=True,
        metavar="INTERFACE:CHANNEL",
        help="CAN bus: socketcan:can0, slcan:/dev/pts/N@1000000, virtual:bench, …",
    )
    p.add_argument("--controller", default="stabilizer", choices=CONTROLLERS)
    p.add_argument(
        "--fault",
        default="none",
        choices=VARIANTS,
        metavar="VARIANT",
        help=f"a deliberately broken board: {', '.join(VARIANTS)}",
    )
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument(
        "--gyro-timeout-ms",
        type=float,
        default=5.0,
        help="gyro frames may be missing this long before GYRO_TIMEOUT (default 5)",
    )
    p.add_argument(
        "--loop-delay-ms",
        type=float,
        default=REAL_TIME_LOOP_DELAY_MS,
        help="design the stabilizer's gains for this total rate-loop delay (default "
        f"{REAL_TIME_LOOP_DELAY_MS}: a real-time bench over SLCAN applies torques a tick later "
        "than a lockstep one, whose 3.3 ms the in-process board uses)",
    )
    p.add_argument(
        "--stabilizer-gains",
        metavar="JSON",
        default=None,
        help="override StabilizerGains fields on top of the --loop-delay-ms design, e.g. "
        "'{\"outer_integral_ratio\": 0.1}'",
    )
    p.add_argument(
        "--trace",
        metavar="CSV",
        default=None,
        help="write what the board saw and did on every control tick (gyro, joint estimates and "
        "their age, torques) to this CSV on exit",
    )
    p.set_defaults(func=run_board)


def _gains(loop_delay_ms: float, overrides: str | None) -> StabilizerGains:
    gains = StabilizerGains.for_loop_delay(loop_delay_ms / 1e3)
    if overrides is None:
        return gains
    try:
        values = json.loads(overrides)
    except json.JSONDecodeError as exc:
        raise CliError(f"--stabilizer-gains: not JSON: {exc}") from None
    if not isinstance(values, dict):
        raise CliError("--stabilizer-gains: want a JSON object of StabilizerGains fields")
    known = {f.name: f for f in dataclasses.fields(StabilizerGains)}
    for key, value in values.items():
        if key not in known:
            raise CliError(
                f"--stabilizer-gains: unknown field {key!r}; known: {', '.join(sorted(known))}"
            )
        want = type(getattr(gains, key))
        if isinstance(value, bool) != (want is bool) or not isinstance(value, (int, float)):
            raise CliError(f"--stabilizer-gains: {key} must be a {want.__name__}, got {value!r}")
    return dataclasses.replace(gains, **values)


def _write_trace(path: str, rows: list[tuple[float, ...]]) -> None:
    import csv

    from controllers.board import TRACE_COLUMNS

    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TRACE_COLUMNS)
        w.writerows(rows)


def run_board(args: argparse.Namespace) -> int:
    from controllers.board_runner import BoardRunner
    from drivers.can_link import open_bus
    from drivers.serial_link import LinkError, open_serial

    if not args.gyro_timeout_ms > 0:
        raise CliError(f"--gyro-timeout-ms must be positive, got {args.gyro_timeout_ms}")
    if not 0.5 <= args.loop_delay_ms <= 50:
        raise CliError(f"--loop-delay-ms must be within 0.5–50 ms, got {args.loop_delay_ms}")
    config = board_config(
        args.controller,
        args.fault,
        gyro_timeout_s=args.gyro_timeout_ms / 1e3,
        stabilizer=_gains(args.loop_delay_ms, args.stabilizer_gains),
    )
    try:
        port = open_serial(args.serial, timeout=0.0)
    except LinkError as exc:
        raise CliError(str(exc)) from None
    kwargs = {"sleep_after_open": 0} if args.can.startswith("slcan:") else {}
    try:
        bus = open_bus(args.can, **kwargs)
    except LinkError as exc:
        port.close()
        raise CliError(str(exc)) from None
    firmware = BoardFirmware(config)
    if args.trace is not None:
        firmware.trace = []
    runner = BoardRunner(firmware, port, bus)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: runner._stop.set())
    try:
        stats = runner.run(args.duration)
    except KeyboardInterrupt:
        stats = runner.stats
    finally:
        bus.shutdown()
        port.close()
    fw = runner.firmware
    if args.trace is not None and fw.trace is not None:
        _write_trace(args.trace, fw.trace)
    report = {
        "state": fw.state.name,
        "faults": [f.name for f in type(fw.faults) if f & fw.faults],
        "mode": fw.mode.name,
        **stats.summary(),
        "encoder_age_max_us": round(fw.timing.encoder_age_max_s * 1e6),
        "stale_encoder_ticks": fw.timing.stale_encoder_ticks,
        "can_in": stats.can_in,
        "can_out": stats.can_out,
        "gyro": fw.decoder.counters.as_dict(),
    }
    print(json.dumps(report), file=sys.stdout)
    return 0
