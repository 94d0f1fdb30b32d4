"""The navigation-unit emulator: its frames on the wire, and a board pointing by them."""

from __future__ import annotations

import itertools

import can
import numpy as np
import pytest

from bench.bus_budget import DESIGN_LIMIT_PERCENT, bench_messages, check_load
from bench.drive_emulator import DriveBank
from bench.dut import lockstep_with_board
from bench.nav_emulator import NavEmulator
from drivers.can_link import send_raw
from plant_sim.gimbal_params import JOINTS, PEAK_TORQUE_NM
from plant_sim.plant import Plant, PlantConfig
from plant_sim.profiles import disturbance
from protocols.board_messages import (
    BoardCommand,
    BoardMode,
    BoardState,
    NavAssembler,
    decode_any_frame,
    encode_any,
)

_channels = itertools.count()


def test_one_sample_per_period_carries_the_base_truth() -> None:
    plant = Plant(PlantConfig(), disturbance("thesis_2"))
    nav = NavEmulator(100.0)
    asm = NavAssembler()
    samples = []
    for _ in range(2500):
        tick = plant.step([0.0] * 4)
        for msg in nav.tick(tick):
            arb, data = encode_any(msg)
            frame = can.Message(arbitration_id=arb, data=data, is_extended_id=False)
            got = asm.feed(decode_any_frame(frame))
            if got is not None:
                samples.append((tick, got))
    assert len(samples) == 250 and nav.counters.samples_sent == 250
    tick, s = samples[-1]
    assert s.pitch_rad == pytest.approx(float(tick.base_pose[4]), abs=1e-6)
    assert s.yaw_rad == pytest.approx(float(tick.base_pose[5]), abs=1e-6)
    assert s.rate_y_rad_s == pytest.approx(float(tick.deck_rate_rad_s[1]), abs=1e-6)
    counters = [x.counter for _, x in samples]
    assert all((b - a) % 256 == 1 for a, b in itertools.pairwise(counters))


def test_silence_stops_the_frames_and_keeps_counting() -> None:
    plant = Plant(PlantConfig())
    nav = NavEmulator(100.0)
    nav.silence()
    frames = [m for _ in range(100) for m in nav.tick(plant.step([0.0] * 4))]
    assert frames == [] and nav.counters.samples_silenced == 10


def test_bus_budget_of_the_default_configuration() -> None:
    """Drives at their default rates, the board's 4-byte torques at 1 kHz, its status and the
    navigation unit at 100 Hz fit DESIGN.md's 70 %; the same with 8-byte torques does not (the
    message says which to slow down), and a configuration over 100 % is refused."""
    drives = DriveBank([PEAK_TORQUE_NM[j] for j in JOINTS])
    load = check_load(bench_messages(drives, NavEmulator()), DESIGN_LIMIT_PERCENT)
    assert load.worst_case_percent < 60
    with pytest.raises(ValueError, match=r"slow down Set_Input_Torque \(4 x 1000 Hz"):
        check_load(bench_messages(drives, NavEmulator(), torque_dlc=8), DESIGN_LIMIT_PERCENT)
    fast = DriveBank([PEAK_TORQUE_NM[j] for j in JOINTS], encoder_hz=1000)
    with pytest.raises(ValueError, match=r"exceeds 100 %: slow down .*Get_Encoder_Estimates"):
        check_load(bench_messages(fast, NavEmulator(1000.0), torque_dlc=8))


def test_a_board_points_by_the_nav_unit_through_the_wire() -> None:
    """POSITION mode (the thesis's way): set points from the base attitude heard over CAN."""
    plant = Plant(PlantConfig(), disturbance("thesis_2"))
    los = []
    with lockstep_with_board(
        f"nav-{next(_channels)}", plant, nav=NavEmulator(), controller="position"
    ) as (loop, board):
        for _ in range(1000):
            loop.step()
            if board.firmware.state is BoardState.RUNNING:
                break
        send_raw(loop.bus, *encode_any(BoardCommand(BoardMode.POSITION)))
        loop.run(5.0, on_tick=lambda tk: los.append((tk.los_pitch_rad, tk.los_yaw_rad)))
        assert board.firmware.state is BoardState.RUNNING, board.firmware.faults
    a = np.array(los[2500:])
    assert np.ptp(a[:, 0]) < 0.28 / 10 and np.ptp(a[:, 1]) < 0.32 / 10
