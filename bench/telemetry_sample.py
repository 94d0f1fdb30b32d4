"""One tick of the bench as telemetry channels (names from `protocols.telemetry_channels`)."""

from __future__ import annotations

from plant_sim.plant import PlantTick
from protocols.telemetry_channels import JOINTS

_GYRO = ("gyro.rate_x", "gyro.rate_y", "gyro.rate_z")
_ANGLE = tuple(f"joint.{j}.angle" for j in JOINTS)
_RATE = tuple(f"joint.{j}.rate" for j in JOINTS)
_TORQUE = tuple(f"torque_applied.{j}" for j in JOINTS)
_STATE = tuple(f"drive.{j}.state" for j in JOINTS)
_BASE = ("base.roll", "base.pitch", "base.yaw")


def tick_sample(tick: PlantTick, torques: object, states: object) -> dict[str, float]:
    """Plant truth, the FOG's output (camera frame), the torques the drives applied and their
    states, the LOS error (inertial frame) and the base attitude."""
    out: dict[str, float] = {}
    for names, values in (
        (_GYRO, tick.fog_rate_rad_s),
        (_ANGLE, tick.joint_angle_rad),
        (_RATE, tick.joint_rate_rad_s),
        (_TORQUE, torques),
        (_BASE, tick.base_pose[3:6]),
    ):
        for name, v in zip(names, values, strict=True):  # type: ignore[call-overload]
            out[name] = float(v)
    for name, st in zip(_STATE, states, strict=True):  # type: ignore[call-overload]
        out[name] = float(int(st))
    out["los.err_pitch"] = float(tick.los_pitch_rad)
    out["los.err_yaw"] = float(tick.los_yaw_rad)
    return out
