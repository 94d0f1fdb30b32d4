"""Benchmark: the bench's two clocks with the emulated board behind real wires.

Lockstep: simulated seconds per wall second with the board in-process (pty + virtual bus),
pumped on the bench's thread and in a thread of its own,
against plain `mj_step` of the same plant in the same run (the ceiling). Real time: 10 s at
1 kHz against the board as its own process over the SLCAN bridge: cycle jitter p50/p99/max,
command latency, overruns, and the run's validity against the 200 µs p99 budget.
"""

from __future__ import annotations

import statistics
import time

import mujoco

from bench.drive_emulator import DriveBank
from bench.dut import board_process, lockstep_with_board
from bench.fog_emulator import FogEmulator
from bench.realtime import RealtimeLoop, TimingBudget
from drivers.fog_port import FogPort
from plant_sim.gimbal_params import JOINTS, PEAK_TORQUE_NM
from plant_sim.plant import Plant, PlantConfig
from plant_sim.profiles import disturbance

LOCKSTEP_S = 3.0
REALTIME_S = 10.0


def _drives() -> DriveBank:
    return DriveBank([PEAK_TORQUE_NM[j] for j in JOINTS])


def lockstep_speed() -> tuple[float, float, float]:
    """Simulated s per wall s: lockstep with the board pumped on the bench's thread, with the
    board in its own thread, and plain mj_step."""
    plant = Plant(PlantConfig(), disturbance("thesis_1"))
    model = mujoco.MjModel.from_xml_string(plant.xml)
    data = mujoco.MjData(model)
    n = round(LOCKSTEP_S / model.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    plain = LOCKSTEP_S / (time.perf_counter() - t0)
    speeds: dict[bool, list[float]] = {False: [], True: []}
    for rep in range(3):
        for threaded in (False, True):
            plant = Plant(PlantConfig(), disturbance("thesis_1"))
            name = f"bench-lockstep-{rep}-{threaded}"
            with lockstep_with_board(name, plant, threaded=threaded) as (loop, _):
                speeds[threaded].append(loop.run(LOCKSTEP_S).speed)
    return statistics.median(speeds[False]), statistics.median(speeds[True]), plain


def realtime_jitter() -> None:
    with board_process("bench-rt", REALTIME_S + 6) as board:
        loop = RealtimeLoop(
            Plant(PlantConfig(), disturbance("thesis_1")),
            FogEmulator(FogPort(board.pty.bench)),
            _drives(),
            board.bus,
        )
        st = loop.run(REALTIME_S)
    s = st.summary()
    ok, why = st.valid(TimingBudget())
    print(f"Real time, {REALTIME_S:g} s at 1 kHz, emulated board as a process over SLCAN")
    print(
        f"  cycle jitter   p50 {s['jitter_p50_us']:8.1f} µs  p99 {s['jitter_p99_us']:8.1f} µs  "
        f"max {s['jitter_max_us']:8.1f} µs   (budget p99 200 µs)"
    )
    print(
        f"  cmd latency    p50 {s['latency_p50_us']:8.1f} µs  p99 {s['latency_p99_us']:8.1f} µs  "
        f"max {s['latency_max_us']:8.1f} µs"
    )
    print(
        f"  overruns {st.overruns} of {st.ticks} ticks; run {'VALID' if ok else 'INVALID: ' + why}"
    )


def main() -> None:
    lock, threaded, plain = lockstep_speed()
    print("Lockstep, emulated board in-process over a pty + virtual bus (median of 3)")
    print(f"  plain mj_step (baseline)        {plain:8.1f} simulated s per wall s   1.000×")
    print(
        f"  board pumped on bench thread    {lock:8.1f} simulated s per wall s   "
        f"{lock / plain:.3f}×   (goal: ≥ 10× real time)"
    )
    print(
        f"  board in its own thread         {threaded:8.1f} simulated s per wall s   "
        f"{threaded / plain:.3f}×"
    )
    realtime_jitter()


if __name__ == "__main__":
    main()
