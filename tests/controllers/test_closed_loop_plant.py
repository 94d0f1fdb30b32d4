"""The reference control laws closing the loop on the real MuJoCo plant, without the wire.

This checks the laws and their tuning; the same laws behind the wire (emulated board, bench) are
tested by the bench-service suites. Board models come from the plant's own numbers, as a board's
identification of the gimbal would.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bench.dut import board_axes, board_model
from controllers.position import PositionController
from controllers.stabilizer import CascadedStabilizer
from plant_sim.gimbal_params import JOINTS, GimbalParams
from plant_sim.plant import Plant, PlantConfig
from plant_sim.profiles import Still, disturbance


def _step(axis: int, target: float) -> np.ndarray:
    plant = Plant(PlantConfig(), Still())
    axes, mass = board_model(plant=plant)
    ctrl = PositionController(axes, mass_matrix=mass)
    set_points = [0.0] * 4
    set_points[axis] = target
    u, ys = [0.0] * 4, []
    for _ in range(400):
        tick = plant.step(u)
        u = ctrl.update(set_points, tick.encoder_angle_rad.tolist())
        ys.append(tick.joint_angle_rad[axis])
    return np.array(ys)


@pytest.mark.parametrize("axis", range(4), ids=JOINTS)
@pytest.mark.parametrize("target", [0.3, 0.5])
def test_step_meets_the_thesis_targets(axis: int, target: float) -> None:
    """Settling to 5 % within 0.1 s, overshoot under 10 % (Tables 5.3–5.4 design targets)."""
    y = _step(axis, target)
    t = np.arange(1, len(y) + 1) * 1e-3
    outside = np.nonzero(np.abs(y - target) > 0.05 * target)[0]
    settling = t[outside[-1]] if len(outside) else 0.0
    overshoot = (y.max() - target) / target
    assert settling <= 0.1, f"{JOINTS[axis]} {target} rad: settled in {settling * 1e3:.0f} ms"
    assert overshoot < 0.10, f"{JOINTS[axis]} {target} rad: overshoot {overshoot:.1%}"


def _stabilize(name: str, sign: float = 1.0) -> tuple[float, float, float, float]:
    plant = Plant(PlantConfig(), disturbance(name))
    ctrl = CascadedStabilizer(board_axes(plant.config.gimbal, plant.joint_inertias()))
    u, los, base = [0.0] * 4, [], []
    for _ in range(7000):
        tick = plant.step(u)
        u = ctrl.update(tick.fog_rate_rad_s.tolist(), tick.encoder_angle_rad.tolist())
        u[2] *= sign
        if tick.t_s > 2.0:
            los.append((tick.los_pitch_rad, tick.los_yaw_rad))
            base.append(tick.base_pose[4:6])
    los_a, base_a = np.array(los), np.array(base)
    return (*np.ptp(los_a, axis=0), *np.ptp(base_a, axis=0))


@pytest.mark.parametrize("name", ["thesis_1", "thesis_4"])
def test_cascaded_stabilizer_holds_the_los_under_base_motion(name: str) -> None:
    pitch_pp, yaw_pp, base_pitch_pp, base_yaw_pp = _stabilize(name)
    assert pitch_pp < base_pitch_pp / 100, f"pitch {pitch_pp * 1e6:.0f} µrad p-p"
    assert yaw_pp < base_yaw_pp / 100, f"yaw {yaw_pp * 1e6:.0f} µrad p-p"


def test_a_wrong_sign_on_the_inner_pitch_axis_loses_the_los() -> None:
    good_pitch, *_ = _stabilize("thesis_1")
    bad_pitch, _, base_pitch_pp, _ = _stabilize("thesis_1", sign=-1.0)
    assert bad_pitch > 20 * good_pitch
    assert bad_pitch > base_pitch_pp / 10


def test_board_models_are_the_plant_numbers() -> None:
    plant = Plant(dataclasses.replace(PlantConfig()), Still())
    axes = board_axes(plant.config.gimbal, plant.joint_inertias())
    assert axes[0].inertia_kgm2 == pytest.approx(1.377, rel=1e-3)
    assert axes[3].static_nm == GimbalParams().friction["ia"].static_nm
