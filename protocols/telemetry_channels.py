"""Telemetry channel registry: the one place where each channel name is defined.

Every channel carries one float per sample of a `TelemetryBatch`. Its time base is the batch's
``t`` (simulated time in s, or bench time since start in real-time mode), so time is not a channel.
Units are SI (``"1"`` for dimensionless values: counters, status bytes, enum codes). Frames:

- ``camera``   the camera / sensor frame on the inner azimuth (where the FOG sits)
- ``base``     the base frame B on the Stewart platform
- ``inertial`` the inertial frame e
- ``joint``    about a gimbal joint axis (OA, OE, IE, IA: outer azimuth, outer elevation, inner
  elevation, inner azimuth, from the base out)
- ``none``     not a geometric quantity

To add a channel, add one `_define` call (or a loop) below; names are lowercase dotted identifiers.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum
from types import MappingProxyType


class Frame(StrEnum):
    CAMERA = "camera"
    BASE = "base"
    INERTIAL = "inertial"
    JOINT = "joint"
    NONE = "none"


UNITS: frozenset[str] = frozenset({"rad", "rad/s", "N·m", "m/s²", "s", "°C", "A", "Hz", "1"})
"""Unit strings a channel may declare (SI and SI-derived; ``"1"`` is dimensionless)."""

JOINTS: tuple[str, ...] = ("oa", "oe", "ie", "ia")
"""Gimbal joints / drives from the base out; CAN nodes 0, 1, 2, 3."""

JOINT_NAMES: MappingProxyType[str, str] = MappingProxyType(
    {"oa": "outer azimuth", "oe": "outer elevation", "ie": "inner elevation", "ia": "inner azimuth"}
)

CHANNEL_NAME_PATTERN = r"^[a-z][a-z0-9_]*(\.[a-z0-9_]+)+$"
_NAME_RE = re.compile(CHANNEL_NAME_PATTERN[1:-1])


@dataclass(frozen=True)
class ChannelDef:
    """One telemetry channel: name, SI unit, frame, one-line description."""

    name: str
    unit: str
    frame: Frame
    description: str


_REGISTRY: dict[str, ChannelDef] = {}


def _define(name: str, unit: str, frame: Frame, description: str) -> None:
    if not _NAME_RE.fullmatch(name):
        raise ValueError(f"channel name {name!r} does not match {CHANNEL_NAME_PATTERN}")
    if name in _REGISTRY:
        raise ValueError(f"channel {name!r} is defined twice")
    if unit not in UNITS:
        raise ValueError(f"channel {name!r}: unit {unit!r} is not one of {sorted(UNITS)}")
    if not description or "\n" in description:
        raise ValueError(f"channel {name!r}: the description must be one non-empty line")
    _REGISTRY[name] = ChannelDef(name, unit, Frame(frame), description)


for _axis in "xyz":
    _define(
        f"gyro.rate_{_axis}",
        "rad/s",
        Frame.CAMERA,
        f"FOG angular rate about the camera {_axis.upper()} axis, as sent to the board",
    )
for _axis in "xyz":
    _define(
        f"gyro.accel_{_axis}",
        "m/s²",
        Frame.CAMERA,
        f"FOG unit acceleration along the camera {_axis.upper()} axis, as sent to the board",
    )
_define("gyro.seq", "1", Frame.NONE, "KVH frame sequence counter (0…127) of the last frame sent")
_define("gyro.status", "1", Frame.NONE, "KVH status byte of the last frame sent (validity bits)")
_define("gyro.temperature", "°C", Frame.NONE, "FOG temperature field of the last frame sent")

for _j in JOINTS:
    _jn = JOINT_NAMES[_j]
    _define(f"joint.{_j}.angle", "rad", Frame.JOINT, f"{_jn} joint angle (plant truth)")
    _define(f"joint.{_j}.rate", "rad/s", Frame.JOINT, f"{_jn} joint angular rate (plant truth)")
for _j in JOINTS:
    _define(
        f"torque_cmd.{_j}",
        "N·m",
        Frame.JOINT,
        f"torque commanded by the board to the {JOINT_NAMES[_j]} drive (Set_Input_Torque)",
    )
for _j in JOINTS:
    _define(
        f"torque_applied.{_j}",
        "N·m",
        Frame.JOINT,
        f"torque the {JOINT_NAMES[_j]} drive emulator applied to the plant, after limits/faults",
    )
for _j in JOINTS:
    _define(
        f"drive.{_j}.state",
        "1",
        Frame.NONE,
        f"{JOINT_NAMES[_j]} drive ODrive axis state (1 idle, 8 closed loop, ...)",
    )
    _define(
        f"drive.{_j}.error",
        "1",
        Frame.NONE,
        f"{JOINT_NAMES[_j]} drive ODrive axis error bit field (0 when healthy)",
    )

_define("los.err_pitch", "rad", Frame.INERTIAL, "line-of-sight pitch error of the camera")
_define("los.err_yaw", "rad", Frame.INERTIAL, "line-of-sight yaw error of the camera")
_define("los.cmd_pitch", "rad", Frame.INERTIAL, "LOS pitch command sent to the board (FOLLOW)")
_define("los.cmd_yaw", "rad", Frame.INERTIAL, "LOS yaw command sent to the board (FOLLOW)")

for _angle in ("roll", "pitch", "yaw"):
    _define(f"base.{_angle}", "rad", Frame.INERTIAL, f"base {_angle} angle of the Stewart platform")
for _axis in "xyz":
    _define(
        f"base.rate_{_axis}",
        "rad/s",
        Frame.BASE,
        f"base angular rate about the base {_axis.upper()} axis (Stewart platform motion)",
    )

_define("table.angle", "rad", Frame.INERTIAL, "rate-table angle about its axis")
_define("table.rate", "rad/s", Frame.INERTIAL, "rate-table angular rate about its axis")

for _axis in "xyz":
    _A = _axis.upper()
    _define(
        f"ratetable.rate_{_axis}",
        "rad/s",
        Frame.CAMERA,
        f"rate-table mode: gyro rate about its {_A} axis, as received from the gyro",
    )
    _define(
        f"ratetable.mean_{_axis}",
        "rad/s",
        Frame.CAMERA,
        f"rate-table mode: mean of the {_A} rate over the statistics window",
    )
    _define(
        f"ratetable.std_{_axis}",
        "rad/s",
        Frame.CAMERA,
        f"rate-table mode: standard deviation of the {_A} rate over the statistics window",
    )
_define(
    "ratetable.error",
    "rad/s",
    Frame.CAMERA,
    "rate-table mode: gyro rate about the table axis minus the table rate",
)
_define("ratetable.frame_index", "1", Frame.NONE, "rate-table mode: frame count since the start")
_define("ratetable.frame_rate", "Hz", Frame.NONE, "rate-table mode: frames received per second")
_define("ratetable.crc_errors", "1", Frame.NONE, "rate-table mode: frames with a wrong CRC")
_define("ratetable.seq_gaps", "1", Frame.NONE, "rate-table mode: sequence counter gaps")
_define("ratetable.frames_missing", "1", Frame.NONE, "rate-table mode: frames the gaps imply lost")
_define("ratetable.bytes_skipped", "1", Frame.NONE, "rate-table mode: bytes in no good frame")
_define("ratetable.status", "1", Frame.NONE, "rate-table mode: KVH status byte of the frame")
_define("ratetable.temperature", "°C", Frame.NONE, "rate-table mode: gyro temperature field")

_define("board.state", "1", Frame.NONE, "board state in its last Board_Status on CAN (3 running)")
_define("board.faults", "1", Frame.NONE, "board fault bits in its last Board_Status on CAN")
_define("fault.active", "1", Frame.NONE, "scripted faults holding at this tick (events mark each)")

_define("bench.cycle_jitter", "s", Frame.NONE, "bench tick start minus its deadline")
_define("bench.cmd_latency", "s", Frame.NONE, "gyro frame sent to the board's torque command seen")

del _axis, _A, _j, _jn, _angle

CHANNELS: MappingProxyType[str, ChannelDef] = MappingProxyType(_REGISTRY)
"""Every known channel, by name, in definition order."""


def is_channel(name: str) -> bool:
    """True if ``name`` is a registered channel."""
    return name in _REGISTRY


def channel(name: str) -> ChannelDef:
    """The definition of channel ``name``; KeyError names the unknown channel."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown telemetry channel {name!r}") from None
