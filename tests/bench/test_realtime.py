"""The real-time clock against the emulated board as its own process, over a pty and SLCAN.

This checks the clock's mechanics and its self-measurement (every tick on a deadline, jitter,
command latency and overruns counted, the validity verdict); the figures themselves are for
`make bench` (bench/perf/realtime_jitter.py), not for a test on a shared machine.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.drive_emulator import DriveBank
from bench.dut import board_process
from bench.fog_emulator import FogEmulator
from bench.realtime import RealtimeLoop, RealtimeStats, TimingBudget
from drivers.fog_port import FogPort
from plant_sim.gimbal_params import JOINTS, PEAK_TORQUE_NM
from plant_sim.plant import Plant, PlantConfig
from plant_sim.profiles import Still, disturbance
from protocols.board_messages import BoardState


def test_real_time_ticks_on_deadlines_against_a_board_process() -> None:
    with board_process("rt-test", 8, "--gyro-timeout-ms", "30") as board:
        loop = RealtimeLoop(
            Plant(PlantConfig(), Still()),
            FogEmulator(FogPort(board.pty.bench)),
            DriveBank([PEAK_TORQUE_NM[j] for j in JOINTS]),
            board.bus,
        )
        st = loop.run(2.0)
    assert st.ticks == 2000 and len(st.jitter_s) == 2000
    assert loop.fog.counters.frames_sent == 2000
    # On a loaded 2-core machine the bench can stall past the board's 5 ms gyro budget, and
    # the board then rightly faults (seen once in a fresh-clone run, after 729 ticks of
    # control): require control for a while, and a status report, not a whole clean run.
    assert st.torque_frames > 4 * 200, "the board controlled through the wire"
    assert st.last_status is not None
    assert st.last_status.state in (BoardState.RUNNING, BoardState.FAULT)
    assert len(st.latency_s) > 200 and 0 < min(st.latency_s) < max(st.latency_s)
    if st.overruns == 0:
        assert st.last_status.state is BoardState.RUNNING
    s = st.summary()
    assert s["jitter_p50_us"] <= s["jitter_p99_us"] <= s["jitter_max_us"]


def test_real_time_closes_the_loop_with_a_board_process_and_holds_the_los() -> None:
    """Disturbance 1 for 10 s at 1 kHz: the board, its own process behind a pty and SLCAN,
    holds the LOS. Its gains are designed for the real-time loop delay (`bench board`'s
    default); a run whose timing broke its budget proves nothing and must say so."""
    los, base = [], []

    def keep(tk) -> None:
        if tk.t_s > 2.5:
            los.append((tk.los_pitch_rad, tk.los_yaw_rad))
            base.append(tk.base_pose[4:6])

    with board_process("rt-hold", 16, "--gyro-timeout-ms", "30") as board:
        loop = RealtimeLoop(
            Plant(PlantConfig(), disturbance("thesis_1")),
            FogEmulator(FogPort(board.pty.bench)),
            DriveBank([PEAK_TORQUE_NM[j] for j in JOINTS]),
            board.bus,
        )
        st = loop.run(10.0, on_tick=keep)
    # a handful of overruns in 10,000 ticks on a shared 2-core machine still closes the loop;
    # beyond that the run proves nothing about the board
    ok, why = st.valid(TimingBudget(jitter_p99_s=200e-6, max_overruns=25))
    if not ok:
        pytest.skip(f"run invalid on this loaded machine: {why}")
    los_pp, base_pp = np.ptp(np.array(los), axis=0), np.ptp(np.array(base), axis=0)
    assert st.last_status is not None and st.last_status.state is BoardState.RUNNING
    print(f"real time, disturbance 1: LOS p-p {np.round(los_pp * 1e6)} µrad; {st.summary()}")
    assert (los_pp < base_pp / 100).all(), f"LOS p-p {los_pp * 1e6} µrad, base {base_pp * 1e6}"


def test_validity_verdict_names_what_broke_the_budget() -> None:
    st = RealtimeStats(ticks=1000, jitter_s=[10e-6] * 985 + [500e-6] * 15)
    ok, why = st.valid(TimingBudget(jitter_p99_s=200e-6))
    assert not ok and "p99 cycle jitter 500 µs" in why
    st.jitter_s = [10e-6] * 1000
    assert st.valid(TimingBudget()) == (True, "")
    st.overruns = 2
    assert st.valid(TimingBudget()) == (False, "2 overruns (budget 0)")
