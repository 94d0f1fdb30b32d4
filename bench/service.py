"""The bench service: one Zenoh session, a scenario at a time, every run recorded.

Key space (`protocols.keyspace`) under ``losbench/<bench_id>/``:
- ``alive``: liveliness token while the service runs;
- ``status`` (queryable): state, clock, the running scenario, sim time, link counters, versions;
- ``control/run``: start a scenario (`bench.scenario`); refused while another runs;
- ``control/abort``: abort the running scenario; needs its ``run_id`` (a second client cannot
  abort, or hijack, a run it did not start);
- ``control/fault``: inject a fault now into the running scenario (its ``run_id`` again);
- ``control/result``: the result of a finished run (the last 50 are kept);
- ``telemetry``: every tick, batched; ``events``: scenario start/end, fault start/end.

Each run builds its bench afresh — plant, FOG and drive emulators, a navigation unit, the
emulated board (in lockstep: a thread on simulated time; in real time: its own process behind
an SLCAN pty) — and records telemetry, events, the gyro line and CAN to
``<record_dir>/<run_id>/record.mcap`` (+ ``.asc``), flushed as it goes. Requests are answered
from Zenoh's threads at once; the run itself has its own thread. A slow or dead subscriber
cannot slow the loop (`bench.telemetry_publisher` drops and counts instead).
"""

from __future__ import annotations

import collections
import contextlib
import itertools
import math
import queue
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from bench.bus_budget import bench_messages, check_load
from bench.scenario import AXES, Fault, Scenario, ScenarioError, parse_fault, parse_scenario
from bench.telemetry_publisher import TelemetryPublisher
from bench.telemetry_sample import tick_sample
from protocols.keyspace import CONTROL_VERBS, KeySpace
from protocols.telemetry import (
    ControlReply,
    ControlRequest,
    Event,
    SchemaError,
    Status,
    decode,
    encode,
)

KEEP_RESULTS = 50
_channels = itertools.count()


@dataclass
class ServiceConfig:
    bench_id: str = "bench"
    record_dir: Path = Path("runs")
    controller: str = "stabilizer"
    """The emulated board's default control law (a scenario may name another)."""
    nav_hz: float = 100.0
    """Navigation-unit rate (0: no nav unit on the bus)."""
    telemetry_batch: int = 50
    warmup_limit_s: float = 3.0
    """Simulated time the board has to arm before a run is declared failed."""
    fog: Any = None
    """The gyro the plant carries (`plant_sim.fog.FogParams`, e.g. one a rate-table run
    measured: `bench.fog_config`); None: the model's defaults."""


class AbortedError(Exception):
    """The run's client asked to abort it."""


@dataclass
class Run:
    run_id: str
    scenario: Scenario
    started_wall: float = field(default_factory=time.time)
    abort: threading.Event = field(default_factory=threading.Event)
    faults_now: queue.SimpleQueue = field(default_factory=queue.SimpleQueue)
    sim_time: float = 0.0
    links: dict[str, int] = field(default_factory=dict)
    result: dict[str, Any] | None = None
    thread: threading.Thread | None = None


class BenchService:
    """Serves one bench on a Zenoh session until `close()`."""

    def __init__(self, session: zenoh.Session, config: ServiceConfig | None = None) -> None:
        self.session = session
        self.config = c = config or ServiceConfig()
        self.keys = KeySpace(c.bench_id)
        self._lock = threading.Lock()
        self._current: Run | None = None
        self._results: collections.OrderedDict[str, dict[str, Any]] = collections.OrderedDict()
        self._event_seq = 0
        self._declared: list[Any] = []
        self._events = session.declare_publisher(
            self.keys.events, reliability=zenoh.Reliability.RELIABLE
        )
        self.telemetry = TelemetryPublisher(session, c.bench_id, "lockstep", c.telemetry_batch)
        """One publisher for the service's life: a subscriber matched once hears every run."""
        self.state = "idle"

    # --- lifecycle ------------------------------------------------------------------------

    def start(self) -> BenchService:
        s = self.session
        self._declared.append(s.declare_queryable(self.keys.status, self._on_status))
        for verb in CONTROL_VERBS:
            self._declared.append(s.declare_queryable(self.keys.control(verb), self._handler(verb)))
        self._declared.append(s.liveliness().declare_token(self.keys.alive))
        return self

    def close(self, timeout_s: float = 30.0) -> None:
        run = self._current
        if run is not None:
            run.abort.set()
            if run.thread is not None:
                run.thread.join(timeout_s)
        for d in reversed(self._declared):
            with contextlib.suppress(Exception):  # the session may already be closing
                d.undeclare()
        self._declared.clear()
        self.telemetry.close()
        self._events.undeclare()

    def wait_idle(self, timeout_s: float | None = None) -> bool:
        run = self._current
        if run is None or run.thread is None:
            return True
        run.thread.join(timeout_s)
        return not run.thread.is_alive()

    # --- queries --------------------------------------------------------------------------

    def status(self) -> Status:
        from bench.versions import versions

        run = self._current
        return Status(
            bench_id=self.config.bench_id,
            state=self.state,
            clock=run.scenario.clock if run else "lockstep",
            scenario=run.scenario.name if run else None,
            sim_time=run.sim_time if run else 0.0,
            wall_time=time.time(),
            links=dict(run.links) if run else {},
            versions=versions(),
        )

    def _on_status(self, query: zenoh.Query) -> None:
        query.reply(query.key_expr, encode(self.status()))

    def _handler(self, verb: str):
        def handle(query: zenoh.Query) -> None:
            reply = self._answer(verb, query.payload.to_bytes() if query.payload else b"")
            query.reply(query.key_expr, encode(reply))

        return handle

    def _answer(self, verb: str, payload: bytes) -> ControlReply:
        """The reply to one control request; never raises (a bad request gets ok=False)."""
        try:
            req = decode(payload, ControlRequest)
        except (SchemaError, ValueError) as exc:
            return ControlReply(verb, "invalid", False, f"malformed control request: {exc}")
        if req.verb != verb:
            return ControlReply(
                verb, req.request_id, False, f"request for {req.verb!r} sent to control/{verb}"
            )
        handlers = {
            "run": self._start,
            "abort": self._abort,
            "fault": self._fault,
            "result": self._result,
        }
        try:
            return handlers[verb](req)
        except Exception as exc:  # a bug here must not kill the queryable
            return ControlReply(verb, req.request_id, False, f"{type(exc).__name__}: {exc}")

    def _reply(self, req: ControlRequest, ok: bool, message: str, **data: Any) -> ControlReply:
        return ControlReply(req.verb, req.request_id, ok, message, data)

    def _busy(self) -> str | None:
        run = self._current
        if run is None or run.thread is None or not run.thread.is_alive():
            return None
        s = run.scenario
        return (
            f"bench {self.config.bench_id} is busy: run {run.run_id} ({s.name}) started by "
            f"{s.client} {time.time() - run.started_wall:.1f} s ago; wait for it, or abort it "
            "with its run_id"
        )

    def _owned(self, req: ControlRequest) -> tuple[Run | None, str | None]:
        run = self._current
        run_id = req.params.get("run_id")
        if run is None or run.thread is None or not run.thread.is_alive():
            return None, "no scenario is running"
        if run_id != run.run_id:
            return None, (
                f"run_id {run_id!r} is not the running scenario's: only the client that "
                "started a run (it got the run_id in its reply) may abort it or inject faults"
            )
        return run, None

    # the verbs -----------------------------------------------------------------------------

    def _abort(self, req: ControlRequest) -> ControlReply:
        run, why = self._owned(req)
        if run is None:
            return self._reply(req, False, f"nothing aborted: {why}")
        run.abort.set()
        return self._reply(req, True, f"aborting run {run.run_id}", run_id=run.run_id)

    def _fault(self, req: ControlRequest) -> ControlReply:
        run, why = self._owned(req)
        if run is None:
            return self._reply(req, False, f"no fault injected: {why}")
        raw = {k: v for k, v in req.params.items() if k != "run_id"}
        raw.setdefault("at_s", 0.0)
        try:
            fault = parse_fault("fault", raw, math.inf)
        except ScenarioError as exc:
            return self._reply(req, False, f"no fault injected: {exc}")
        run.faults_now.put(fault)
        return self._reply(req, True, f"{fault.kind} injected into run {run.run_id}")

    def _result(self, req: ControlRequest) -> ControlReply:
        run_id = req.params.get("run_id")
        if run_id in self._results:
            return self._reply(req, True, "finished", **self._results[run_id])
        run = self._current
        if run is not None and run.run_id == run_id:
            return self._reply(req, False, "still running", run_id=run_id, running=True)
        return self._reply(req, False, f"no run {run_id!r} (the last {KEEP_RESULTS} are kept)")

    # start a scenario ----------------------------------------------------------------------

    def _start(self, req: ControlRequest) -> ControlReply:
        from bench.dut import CONTROLLERS, VARIANTS

        try:
            scenario = parse_scenario(req.params, CONTROLLERS, VARIANTS)
        except ScenarioError as exc:
            return self._reply(req, False, f"scenario refused: {exc}", key=exc.key)
        with self._lock:
            busy = self._busy()
            if busy:
                return self._reply(req, False, busy)
            try:
                load = self._bus_budget()
            except ValueError as exc:
                return self._reply(req, False, f"scenario refused: {exc}")
            run = Run(uuid.uuid4().hex[:12], scenario)
            self._current = run
            self.state = "running"
            run.thread = threading.Thread(target=self._execute, args=(run,), daemon=True)
            run.thread.start()
        record = self.config.record_dir / run.run_id / "record.mcap"
        return self._reply(
            req,
            True,
            f"run {run.run_id} started: {scenario.name}",
            run_id=run.run_id,
            record=str(record),
            bus_load_worst_pct=round(load.worst_case_percent, 1),
        )

    def _bus_budget(self):
        from bench.drive_emulator import DriveBank
        from bench.nav_emulator import NavEmulator
        from plant_sim.gimbal_params import JOINTS, PEAK_TORQUE_NM

        drives = DriveBank([PEAK_TORQUE_NM[j] for j in JOINTS])
        nav = NavEmulator(self.config.nav_hz) if self.config.nav_hz > 0 else None
        return check_load(bench_messages(drives, nav))

    # events --------------------------------------------------------------------------------

    def event(self, kind: str, t: float, message: str, severity: str = "info", **data: Any):
        ev = Event(self.config.bench_id, self._event_seq, t, kind, severity, message, data)
        self._event_seq += 1
        payload = encode(ev)
        self._events.put(payload)
        return payload

    # the run ---------------------------------------------------------------------------------

    def _execute(self, run: Run) -> None:
        from bench.recorder import Recorder

        c, s = self.config, run.scenario
        path = c.record_dir / run.run_id / "record.mcap"
        result: dict[str, Any] = {"run_id": run.run_id, "name": s.name, "record": str(path)}
        t0 = time.perf_counter()
        rec = Recorder(path, c.bench_id)
        pub = self.telemetry
        if s.wait_for_telemetry_s > 0:
            pub.wait_for_subscribers(s.wait_for_telemetry_s)
        pub.clock, pub.sink = s.clock, rec.telemetry
        samples0, dropped0 = pub.counters.samples, pub.counters.batches_dropped
        rec.event(self.event("scenario.start", 0.0, f"{s.name} started", **_describe(s, run)), 0.0)
        try:
            stats = _Bench(self, run, rec, pub).run()
            result.update(stats)
            result["outcome"] = "aborted" if run.abort.is_set() else "completed"
        except AbortedError:
            result["outcome"] = "aborted"
        except Exception as exc:
            result["outcome"] = "error"
            result["error"] = f"{type(exc).__name__}: {exc}"
        finally:
            pub.drain()
            pub.sink = None
            result["telemetry_samples"] = pub.counters.samples - samples0
            result["telemetry_batches_dropped"] = pub.counters.batches_dropped - dropped0
            result["wall_s"] = time.perf_counter() - t0
            sev = "info" if result["outcome"] == "completed" else "warning"
            rec.event(
                self.event(
                    "scenario.end", run.sim_time, f"{s.name} {result['outcome']}", sev, **result
                ),
                run.sim_time,
            )
            rec.close()
            run.result = result
            with self._lock:
                self._results[run.run_id] = result
                while len(self._results) > KEEP_RESULTS:
                    self._results.popitem(last=False)
                self.state = "idle"


def _describe(s: Scenario, run: Run) -> dict[str, Any]:
    return {
        "run_id": run.run_id,
        "profile": s.profile,
        "mode": s.mode,
        "duration_s": s.duration_s,
        "clock": s.clock,
        "client": s.client,
        "faults": [f.kind for f in s.faults],
    }


class _Bench:
    """One run's bench: builds the wires and emulators, runs the clock, applies faults."""

    def __init__(self, service: BenchService, run: Run, rec: Any, pub: TelemetryPublisher):
        self.service, self.run_, self.rec, self.pub = service, run, rec, pub
        self.s = run.scenario
        self.los: list[tuple[float, float]] = []
        self.pending = sorted(self.s.faults, key=lambda f: f.at_s)
        self.active: list[tuple[float, Fault]] = []
        self.t_mode: float | None = None
        self.los_cmd = (0.0, 0.0)
        self._next_cmd_t = 0.0
        self._active_faults = 0
        self._rearmed = False
        self._recommand = False
        self.board: Any = None

    # faults ---------------------------------------------------------------------------------

    def _apply(self, fault: Fault, on: bool, t: float) -> None:
        loop = self.loop
        fog, drives, nav, plant = loop.fog, loop.drives, loop.nav, loop.plant
        k, p = fault.kind, fault.params
        if k == "gyro.silence":
            fog.silence(on)
        elif k == "gyro.stuck":
            fog.stuck(on)
        elif k == "gyro.freeze_sequence":
            fog.freeze_sequence(on)
        elif k == "gyro.clear_status":
            fog.clear_status(on)
        elif k == "gyro.drop" and on:
            fog.drop_next(p["n"])
        elif k == "gyro.corrupt" and on:
            fog.corrupt_next(p["n"])
        elif k == "gyro.bit_flip" and on:
            fog.bit_flip_next(p["n"])
        elif k == "gyro.garbage" and on:
            fog.garbage(p["nbytes"])
        elif k == "gyro.bias_step":
            fog.rate_faults(bias_rad_s=p["bias_rad_s"] if on else 0.0)
        elif k == "gyro.scale_step":
            fog.rate_faults(scale=p["scale_ppm"] * 1e-6 if on else 0.0)
        elif k == "gyro.noise_burst":
            fog.rate_faults(noise_rad_s=p["sigma_rad_s"] if on else 0.0)
        elif k == "gyro.latency":
            frames = max(1, round(p["delay_ms"] * 1e-3 * fog.settings.rate_hz))
            fog.rate_faults(delay_frames=frames if on else 0)
        elif k == "drive.error" and on:
            from protocols.odrive_enums import ODriveError

            drives.inject_error(p["axis"], ODriveError.DRV_FAULT)
        elif k == "drive.idle" and on:
            drives.go_idle(p["axis"])
        elif k == "drive.drop_encoder":
            drives.drop_encoder(p["axis"], on)
        elif k == "drive.drop_heartbeat":
            drives.drop_heartbeat(p["axis"], on)
        elif k == "drive.silence":
            drives.silence(on)
        elif k == "nav.silence" and nav is not None:
            nav.silence(on)
        elif k == "can.drop_commands":
            loop.drop_commands = on
        elif k == "can.delay_commands":
            loop.command_delay_s = p["delay_ms"] * 1e-3 if on else 0.0
        elif k == "can.bus_off":
            loop.bus_off = on
            drives.silence(on)
            if nav is not None:
                nav.silence(on)
        elif k == "board.power_off":
            self.board.power(not on)
            # a status heard now is the dead board's, still on its way: only the rebooted
            # board's own statuses may say it runs again
            loop.stats.last_status = None
            self._recommand = not on
        elif k == "can.junk":
            loop.junk_hz = p["rate_hz"] if on else 0.0
        elif k == "plant.torque_loss":
            plant.set_torque_scale(p["axis"], 0.0 if on else 1.0)
        elif k == "plant.friction":
            plant.set_friction_scale(p["axis"], p["factor"] if on else 1.0)
        elif k == "plant.imbalance":
            plant.set_joint_torque(p["axis"], p["torque_nm"] if on else 0.0)
        elif k == "plant.base_shock" and on:
            plant.kick_base(p["about"], p["rate_rad_s"])
        if not fault.instant:
            self._active_faults += 1 if on else -1
        kind = "fault.start" if on else "fault.end"
        data = {"fault": k, **{a: (AXES[v] if a == "axis" else v) for a, v in p.items()}}
        self.rec.event(
            self.service.event(kind, t, f"{k} {'on' if on else 'off'}", "warning", **data), t
        )

    def _faults(self, t: float) -> None:
        while not self.run_.faults_now.empty():
            f = self.run_.faults_now.get()
            self.pending.append(Fault(f.kind, t - (self.t_mode or 0.0), f.duration_s, f.params))
            self.pending.sort(key=lambda x: x.at_s)
        if self.t_mode is None:
            return
        rel = t - self.t_mode
        while self.pending and self.pending[0].at_s <= rel + 1e-9:
            f = self.pending.pop(0)
            self._apply(f, True, t)
            if not f.instant and f.duration_s > 0:
                self.active.append((self.t_mode + f.at_s + f.duration_s, f))
        for end, f in list(self.active):
            if t >= end - 1e-9:
                self._apply(f, False, t)
                self.active.remove((end, f))

    # the loop -------------------------------------------------------------------------------

    def _links(self) -> dict[str, int]:
        loop = self.loop
        fog = loop.fog.counters
        out = {
            "gyro_frames_sent": fog.frames_sent,
            "gyro_frames_invalid": fog.frames_invalid,
            "frames_from_board": loop.stats.frames_from_board,
            "frames_to_board": loop.stats.frames_to_board,
            "torque_frames": loop.stats.torque_frames,
            "telemetry_batches_dropped": self.pub.counters.batches_dropped,
        }
        if hasattr(loop.stats, "late_ticks"):
            out["late_ticks"] = loop.stats.late_ticks
        if hasattr(loop.stats, "overruns"):
            out["overruns"] = loop.stats.overruns
        out["board_commands_dropped"] = loop.commands_dropped
        out["board_commands_delayed"] = loop.commands_delayed
        out["can_junk_frames"] = loop.junk_frames
        out["can_bad_frames"] = sum(loop.decode_counters.errors.values())
        out["drive_watchdog_trips"] = sum(n.counters.watchdog_trips for n in loop.drives.nodes)
        return out

    def _rearm(self, t: float) -> None:
        """Board_Control REARM at the scenario's `rearm_at_s`, once."""
        from protocols.board_messages import BoardControl, ControlAction

        at = self.s.rearm_at_s
        if at is None or self.t_mode is None or self._rearmed or t < self.t_mode + at - 1e-9:
            return
        self._rearmed = True
        self._send(BoardControl(ControlAction.REARM))
        self.rec.event(self.service.event("board.rearm", t, "Board_Control REARM sent"), t)

    def _sweep(self, t: float) -> None:
        """The LOS command of a sweep, sent at its rate (Board_Los_Command over CAN)."""
        from protocols.board_messages import BoardLosCommand

        sw = self.s.sweep
        if sw is None or self.t_mode is None or t < self._next_cmd_t - 1e-9:
            return
        self._next_cmd_t = t + 1.0 / sw.rate_hz
        c = sw.command(t - self.t_mode, self.s.duration_s)
        cmd = (c, 0.0) if sw.axis == "pitch" else (0.0, c)
        self._send(BoardLosCommand(*cmd))
        self.los_cmd = cmd

    def _send(self, msg: Any) -> None:
        from drivers.can_link import send_raw
        from protocols.board_messages import encode_any

        arb, data = encode_any(msg)
        send_raw(self.loop.bus, arb, data)
        self._frame("bench_to_board", arb, data, msg)

    def _on_tick(self, tk: Any) -> None:
        run, loop = self.run_, self.loop
        run.sim_time = tk.t_s
        if loop.stats.ticks % 100 == 0:
            run.links = self._links()
        self._sweep(tk.t_s)
        self._rearm(tk.t_s)
        if self._recommand and self._board_running():
            self._recommand = False
            self._send_mode()
            self.rec.event(
                self.service.event("board.rebooted", tk.t_s, "board back: mode sent again"),
                tk.t_s,
            )
        sample = tick_sample(tk, loop.drives.torques, loop.drives.states)
        sample["los.cmd_pitch"], sample["los.cmd_yaw"] = self.los_cmd
        sample["fault.active"] = float(self._active_faults)
        st = loop.stats.last_status
        if st is not None:
            sample["board.state"] = float(int(st.state))
            sample["board.faults"] = float(int(st.faults))
        self.pub.add(tk.t_s, sample)
        if self.t_mode is not None:
            self.los.append((tk.los_pitch_rad, tk.los_yaw_rad))
        self._faults(tk.t_s)
        if run.abort.is_set():
            raise AbortedError

    def _command_mode(self) -> None:
        from protocols.board_messages import (
            BoardCommand,
            BoardLosCommand,
            BoardMode,
            GimbalAxis,
        )

        s = self.s
        mode = {
            "hold": BoardMode.HOLD,
            "step": BoardMode.STEP,
            "follow": BoardMode.FOLLOW,
            "position": BoardMode.POSITION,
        }[s.mode]
        axis = GimbalAxis(AXES.index(s.axis)) if s.axis else GimbalAxis(0)
        msgs = [BoardCommand(mode, axis, s.setpoint_rad)]
        if s.mode == "follow":
            msgs.insert(0, BoardLosCommand(*s.los_cmd_rad))
            self.los_cmd = s.los_cmd_rad
        for msg in msgs:
            self._send(msg)
        self.t_mode = self.loop.last.t_s
        self._next_cmd_t = self.t_mode

    def _board_running(self) -> bool:
        fw = getattr(self.board, "firmware", None)
        if fw is not None:
            return fw.state.name == "RUNNING"
        st = self.loop.stats.last_status
        return st is not None and st.state.name == "RUNNING"

    def _send_mode(self) -> None:
        """The mode command again (a rebooted board starts idle), keeping the run's clock."""
        t_mode, next_cmd = self.t_mode, self._next_cmd_t
        self._command_mode()
        self.t_mode, self._next_cmd_t = t_mode, next_cmd

    def _frame(self, direction: str, arb: int, data: bytes, msg: object) -> None:
        self.rec.can_frame(direction, arb, data, self.run_.sim_time, decoded=type(msg).__name__)

    def run(self) -> dict[str, Any]:
        from bench.nav_emulator import NavEmulator
        from plant_sim.plant import Plant, PlantConfig
        from plant_sim.profiles import disturbance
        from protocols.board_messages import BoardState

        c, s = self.service.config, self.s
        cfg = PlantConfig() if c.fog is None else PlantConfig(fog=c.fog)
        plant = Plant(cfg, disturbance(s.profile))
        nav = NavEmulator(c.nav_hz) if c.nav_hz > 0 else None
        controller = s.controller or c.controller
        channel = f"bench-{c.bench_id}-{next(_channels)}-{self.run_.run_id}"
        if s.clock == "lockstep":
            from bench.dut import lockstep_with_board

            with lockstep_with_board(channel, plant, s.variant, nav=nav, controller=controller) as (
                loop,
                board,
            ):
                self.loop, self.board = loop, board
                loop.frame_tap = self._frame
                loop.fog.port.tap = lambda d, b: self.rec.serial(d, b, self.run_.sim_time)
                armed = self._warm_up(lambda: board.firmware.state is BoardState.RUNNING)
                self._command_mode()
                w0 = time.perf_counter()
                stats = self._ticks(loop, s.duration_s)
                out = {
                    "clock": "lockstep",
                    "late_ticks": loop.stats.late_ticks,
                    "speed": round(s.duration_s / (time.perf_counter() - w0), 3),
                    "board_state": board.firmware.state.name,
                    "board_faults": [
                        f.name for f in type(board.firmware.faults) if f & board.firmware.faults
                    ],
                    "armed": armed,
                    "board_power_cycles": board.power_cycles,
                }
        else:
            out = self._realtime(plant, nav, controller, channel)
            stats = {}
        out.update(stats)
        out.update(self._measurements())
        out["links"] = self._links()
        return out

    def _warm_up(self, running) -> bool:
        """Tick until the board runs (or the limit): it configures the gyro and arms the
        drives first, as a real board does at power-up."""
        limit = self.service.config.warmup_limit_s
        while not running():
            tk = self.loop.step()
            self._on_tick(tk)
            if tk.t_s > limit:
                return False
        return True

    def _ticks(self, loop: Any, seconds: float) -> dict[str, Any]:
        n = round(seconds * loop.plant.config.tick_rate_hz)
        for _ in range(n):
            self._on_tick(loop.step())
        return {"ticks": loop.stats.ticks, "simulated_s": round(loop.last.t_s, 6)}

    def _realtime(self, plant: Any, nav: Any, controller: str, channel: str) -> dict[str, Any]:
        from bench.drive_emulator import DriveBank
        from bench.dut import board_process
        from bench.fog_emulator import FogEmulator
        from bench.realtime import RealtimeLoop, TimingBudget
        from drivers.fog_port import FogPort
        from plant_sim.gimbal_params import JOINTS, PEAK_TORQUE_NM

        s = self.s
        args = ["--controller", controller, "--fault", s.variant, "--gyro-timeout-ms", "30"]
        warm = self.service.config.warmup_limit_s
        with board_process(channel, s.duration_s + warm + 5.0, *args) as b:
            loop = RealtimeLoop(
                plant,
                FogEmulator(FogPort(b.pty.bench)),
                DriveBank([PEAK_TORQUE_NM[j] for j in JOINTS]),
                b.bus,
                nav=nav,
            )
            self.loop, self.board = loop, b
            loop.frame_tap = self._frame
            loop.fog.port.tap = lambda d, x: self.rec.serial(d, x, self.run_.sim_time)
            state = {"ran": False}

            def on_tick(tk: Any) -> None:
                st = loop.stats.last_status
                if self.t_mode is None and st is not None and st.state.name == "RUNNING":
                    self._command_mode()
                self._on_tick(tk)

            loop.run(s.duration_s + warm, on_tick=on_tick)
            state["ran"] = True
            ok, why = loop.stats.valid(TimingBudget())
            summary = loop.stats.summary()
        return {
            "clock": "realtime",
            "ticks": loop.stats.ticks,
            "simulated_s": round(loop.last.t_s, 6),
            "timing_valid": ok,
            "timing_invalid_why": why,
            **{k: round(v, 1) for k, v in summary.items() if k != "ticks"},
            "board_state": st.state.name if (st := loop.stats.last_status) else None,
            "board_faults": [f.name for f in type(st.faults) if f & st.faults] if st else [],
            "armed": self.t_mode is not None,
            "board_power_cycles": b.power_cycles,
        }

    def _measurements(self) -> dict[str, Any]:
        if not self.los:
            return {}
        # when the mode command went out: where a step's response starts
        a = np.array(self.los)
        return {
            "t_mode_s": self.t_mode,
            "los_pp_pitch_rad": float(np.ptp(a[:, 0])),
            "los_pp_yaw_rad": float(np.ptp(a[:, 1])),
            "los_rms_pitch_rad": float(np.sqrt(np.mean(a[:, 0] ** 2))),
            "los_rms_yaw_rad": float(np.sqrt(np.mean(a[:, 1] ** 2))),
        }
