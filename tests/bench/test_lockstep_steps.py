"""Steps through the wire: the runner's Board_Command (STEP) over CAN, the emulated board's tuned
position PID, the drives and the plant in lockstep. Same targets as the thesis (Tables 5.3–5.4):
settling to 5 % within 0.1 s and overshoot under 10 %, for 0.3 and 0.5 rad on every axis."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bench.dut import lockstep_with_board
from drivers.can_link import send_raw
from plant_sim.gimbal_params import JOINTS
from plant_sim.plant import Plant, PlantConfig
from plant_sim.profiles import Still
from protocols.board_messages import BoardCommand, BoardMode, BoardState, GimbalAxis, encode_any

_channels = itertools.count()


def _step_through_the_wire(axis: int, target: float) -> tuple[float, float, np.ndarray]:
    with lockstep_with_board(f"steps-{next(_channels)}", Plant(PlantConfig(), Still())) as (
        loop,
        board,
    ):
        for _ in range(1000):
            loop.step()
            if board.firmware.state is BoardState.RUNNING:
                break
        assert board.firmware.state is BoardState.RUNNING
        loop.run(0.05)
        send_raw(loop.bus, *encode_any(BoardCommand(BoardMode.STEP, GimbalAxis(axis), target)))
        ys = []
        loop.run(0.4, on_tick=lambda tk: ys.append(tk.joint_angle_rad.copy()))
    y = np.array(ys)
    rel = y[:, axis]  # STEP's set point is the joint angle, absolute
    t = np.arange(1, len(rel) + 1) * 1e-3
    outside = np.nonzero(np.abs(rel - target) > 0.05 * target)[0]
    settling = float(t[outside[-1]]) if len(outside) else 0.0
    overshoot = float((rel.max() - target) / target)
    return settling, overshoot, y


@pytest.mark.parametrize("axis", range(4), ids=JOINTS)
@pytest.mark.parametrize("target", [0.3, 0.5])
def test_step_through_the_wire_meets_the_thesis_targets(axis: int, target: float) -> None:
    settling, overshoot, _ = _step_through_the_wire(axis, target)
    assert settling <= 0.1, f"{JOINTS[axis]} {target} rad: settled in {settling * 1e3:.0f} ms"
    assert overshoot < 0.10, f"{JOINTS[axis]} {target} rad: overshoot {overshoot:.1%}"
