"""A scenario: what one run of the bench does (profile, board mode, duration, faults).

Pure parsing and validation of a `control/run` request's params; every error names the key and
says what is wrong, so a test engineer or a plan file can be fixed without reading code.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

from plant_sim.profiles import DISTURBANCES

MODES = ("hold", "step", "follow", "position")
CLOCKS = ("lockstep", "realtime")
AXES = ("oa", "oe", "ie", "ia")
MAX_DURATION_S = 3600.0


@dataclass(frozen=True)
class FaultParam:
    """A fault parameter: a number within [lo, hi] (whole if `integer`), in `unit`, or one of
    `choices` (an axis name)."""

    lo: float = 0.0
    hi: float = 0.0
    integer: bool = False
    unit: str = ""
    choices: tuple[str, ...] = ()


_COUNT = FaultParam(1, 1_000_000, integer=True, unit="frames")
_AXIS = FaultParam(choices=AXES)
_DELAY = FaultParam(1, 1000, integer=True, unit="ms")

FAULT_KINDS: dict[str, dict[str, FaultParam]] = {
    # gyro line (the FOG emulator)
    "gyro.silence": {},
    "gyro.drop": {"n": _COUNT},
    "gyro.corrupt": {"n": _COUNT},
    "gyro.bit_flip": {"n": _COUNT},
    "gyro.garbage": {"nbytes": FaultParam(1, 1_000_000, integer=True, unit="bytes")},
    "gyro.stuck": {},
    "gyro.freeze_sequence": {},
    "gyro.clear_status": {},
    "gyro.bias_step": {"bias_rad_s": FaultParam(-10.0, 10.0, unit="rad/s")},
    "gyro.scale_step": {"scale_ppm": FaultParam(-1e6, 1e6, unit="ppm")},
    "gyro.noise_burst": {"sigma_rad_s": FaultParam(0.0, 10.0, unit="rad/s")},
    "gyro.latency": {"delay_ms": _DELAY},
    # CAN (the drive emulators and the bus between)
    "drive.error": {"axis": _AXIS},
    "drive.idle": {"axis": _AXIS},
    "drive.drop_encoder": {"axis": _AXIS},
    "drive.drop_heartbeat": {"axis": _AXIS},
    "drive.silence": {},
    "nav.silence": {},
    "board.power_off": {},
    "can.drop_commands": {},
    "can.delay_commands": {"delay_ms": _DELAY},
    "can.bus_off": {},
    "can.junk": {"rate_hz": FaultParam(1.0, 10_000.0, unit="1/s")},
    # the plant
    "plant.torque_loss": {"axis": _AXIS},
    "plant.friction": {"axis": _AXIS, "factor": FaultParam(0.0, 100.0)},
    "plant.imbalance": {"axis": _AXIS, "torque_nm": FaultParam(-100.0, 100.0, unit="N·m")},
    "plant.base_shock": {
        "about": FaultParam(choices=("roll", "pitch", "yaw")),
        "rate_rad_s": FaultParam(-10.0, 10.0, unit="rad/s"),
    },
}
"""Fault kinds and their parameters. Instant kinds (drop, corrupt, bit flips, garbage, a drive
error or going idle, a base shock) happen at `at_s`; the others hold from `at_s` for
`duration_s` (to the end of the run if 0)."""

INSTANT_FAULTS = frozenset(
    {
        "gyro.drop",
        "gyro.corrupt",
        "gyro.bit_flip",
        "gyro.garbage",
        "drive.error",
        "drive.idle",
        "plant.base_shock",
    }
)

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


class ScenarioError(ValueError):
    """A request that cannot be a scenario; `key` is the dotted path of what is wrong."""

    def __init__(self, key: str, reason: str) -> None:
        super().__init__(f"{key}: {reason}")
        self.key, self.reason = key, reason


@dataclass(frozen=True)
class Fault:
    kind: str
    at_s: float
    duration_s: float = 0.0
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def instant(self) -> bool:
        return self.kind in INSTANT_FAULTS


@dataclass(frozen=True)
class Scenario:
    name: str
    profile: str = "still"
    duration_s: float = 2.0
    mode: str = "hold"
    axis: str | None = None
    setpoint_rad: float = 0.0
    los_cmd_rad: tuple[float, float] = (0.0, 0.0)
    clock: str = "lockstep"
    controller: str | None = None
    variant: str = "none"
    faults: tuple[Fault, ...] = ()
    client: str = "anonymous"
    wait_for_telemetry_s: float = 0.0
    """Hold the start (up to this long) until a telemetry subscriber has matched: a client that
    judges the run from its telemetry needs every sample from the first tick."""
    sweep: Sweep | None = None
    """A logarithmic sine sweep of the LOS command (mode follow), for frequency responses."""
    rearm_at_s: float | None = None
    """Send Board_Control REARM this long after the mode command: how a test engineer brings a
    board back after a fault, to time its recovery."""


@dataclass(frozen=True)
class Sweep:
    axis: str
    amplitude_rad: float
    f0_hz: float
    f1_hz: float
    rate_hz: float = 250.0

    def command(self, tau: float, length_s: float) -> float:
        """The LOS command [rad] at τ s into a sweep of `length_s`: f from f0 to f1, log."""
        if tau < 0:
            return 0.0
        k = self.f1_hz / self.f0_hz
        phase = 2 * math.pi * self.f0_hz * length_s / math.log(k) * (k ** (tau / length_s) - 1)
        return self.amplitude_rad * math.sin(phase)


def _finite(value: Any) -> bool:
    """`value` is a finite int or float (a JSON integer has no size limit: 10**400 is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _number(key: str, value: Any, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not _finite(value):
        raise ScenarioError(key, f"must be a finite number, got {_short(value)}")
    if not lo <= value <= hi:
        raise ScenarioError(key, f"must be within [{lo:g}, {hi:g}], got {value!r}")
    return float(value)


def _short(value: Any) -> str:
    """repr of `value`, an integer too long to print named by its size instead."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"a {value.bit_length()}-bit integer"
    return repr(value)


def _choice(key: str, value: Any, choices: tuple[str, ...] | list[str]) -> str:
    if value not in choices:
        raise ScenarioError(key, f"must be one of {', '.join(choices)}; got {value!r}")
    return str(value)


def parse_fault(key: str, raw: Any, duration_s: float) -> Fault:
    """One fault of a scenario (or injected now: `duration_s` = inf); ScenarioError on error."""
    if not isinstance(raw, dict):
        raise ScenarioError(key, f"must be an object with kind and at_s, got {raw!r}")
    kind = _choice(f"{key}.kind", raw.get("kind"), list(FAULT_KINDS))
    at = _number(f"{key}.at_s", raw.get("at_s", 0.0), 0.0, duration_s)
    dur = _number(f"{key}.duration_s", raw.get("duration_s", 0.0), 0.0, MAX_DURATION_S)
    params: dict[str, Any] = {}
    for p, spec in FAULT_KINDS[kind].items():
        if p not in raw:
            raise ScenarioError(f"{key}.{p}", f"required for {kind}")
        if p == "axis":
            params[p] = AXES.index(_choice(f"{key}.axis", raw[p], AXES))
        elif spec.choices:
            params[p] = _choice(f"{key}.{p}", raw[p], spec.choices)
        else:
            v = _number(f"{key}.{p}", raw[p], spec.lo, spec.hi)
            if spec.integer and v != int(v):
                raise ScenarioError(f"{key}.{p}", f"must be a whole number of {spec.unit}")
            params[p] = int(v) if spec.integer else v
    extra = set(raw) - {"kind", "at_s", "duration_s", *FAULT_KINDS[kind]}
    if extra:
        raise ScenarioError(f"{key}.{sorted(extra)[0]}", f"unknown key for {kind}")
    return Fault(kind, at, dur, params)


_KEYS = frozenset(
    {
        "name",
        "profile",
        "duration_s",
        "mode",
        "axis",
        "setpoint_rad",
        "los_cmd_rad",
        "clock",
        "controller",
        "variant",
        "faults",
        "client",
        "los_sweep",
        "wait_for_telemetry_s",
        "rearm_at_s",
    }
)


def _sweep(raw: Any) -> Sweep:
    if not isinstance(raw, dict):
        raise ScenarioError("los_sweep", f"must be an object, got {raw!r}")
    extra = set(raw) - {"axis", "amplitude_rad", "f0_hz", "f1_hz", "rate_hz"}
    if extra:
        raise ScenarioError(f"los_sweep.{sorted(extra)[0]}", "unknown key")
    axis = _choice("los_sweep.axis", raw.get("axis"), ("pitch", "yaw"))
    amp = _number("los_sweep.amplitude_rad", raw.get("amplitude_rad", 1e-3), 1e-6, 0.2)
    rate = _number("los_sweep.rate_hz", raw.get("rate_hz", 250.0), 10.0, 1000.0)
    f0 = _number("los_sweep.f0_hz", raw.get("f0_hz", 0.5), 0.01, rate / 2)
    f1 = _number("los_sweep.f1_hz", raw.get("f1_hz", 40.0), 0.01, rate / 2)
    if not f1 > f0:
        raise ScenarioError("los_sweep.f1_hz", f"must be above f0_hz ({f0:g}), got {f1:g}")
    return Sweep(axis, amp, f0, f1, rate)


def parse_scenario(
    params: Any, controllers: tuple[str, ...], variants: tuple[str, ...]
) -> Scenario:
    """A `Scenario` from a request's params, or ScenarioError naming the first bad key."""
    if not isinstance(params, dict):
        raise ScenarioError("params", f"must be an object, got {type(params).__name__}")
    extra = set(params) - _KEYS
    if extra:
        raise ScenarioError(sorted(extra)[0], f"unknown key (known: {', '.join(sorted(_KEYS))})")
    profile = _choice("profile", params.get("profile", "still"), sorted(DISTURBANCES))
    duration = _number("duration_s", params.get("duration_s", 2.0), 0.01, MAX_DURATION_S)
    mode = _choice("mode", params.get("mode", "hold"), MODES)
    axis = None
    if mode == "step":
        if "axis" not in params:
            raise ScenarioError("axis", "required for mode step (oa, oe, ie or ia)")
        axis = _choice("axis", params["axis"], AXES)
    setpoint = _number("setpoint_rad", params.get("setpoint_rad", 0.0), -math.pi, math.pi)
    los = params.get("los_cmd_rad", [0.0, 0.0])
    if not isinstance(los, list | tuple) or len(los) != 2:
        raise ScenarioError("los_cmd_rad", f"must be [pitch, yaw] in rad, got {los!r}")
    los_cmd = (
        _number("los_cmd_rad[0]", los[0], -1.0, 1.0),
        _number("los_cmd_rad[1]", los[1], -1.0, 1.0),
    )
    clock = _choice("clock", params.get("clock", "lockstep"), CLOCKS)
    controller = params.get("controller")
    if controller is not None:
        controller = _choice("controller", controller, controllers)
    variant = _choice("variant", params.get("variant", "none"), variants)
    raw_faults = params.get("faults", [])
    if not isinstance(raw_faults, list):
        raise ScenarioError("faults", f"must be a list of faults, got {raw_faults!r}")
    faults = tuple(parse_fault(f"faults[{i}]", f, duration) for i, f in enumerate(raw_faults))
    name = params.get("name", f"{mode}-{profile}")
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):  # match() lets "x\n" by
        raise ScenarioError("name", f"1–64 letters, digits, . _ -; got {name!r}")
    client = params.get("client", "anonymous")
    if not isinstance(client, str) or not _NAME_RE.fullmatch(client):
        raise ScenarioError("client", f"1–64 letters, digits, . _ -; got {client!r}")
    sweep = None
    if "los_sweep" in params:
        if mode != "follow":
            raise ScenarioError("los_sweep", "needs mode follow (the board follows a LOS command)")
        sweep = _sweep(params["los_sweep"])
    wait = _number("wait_for_telemetry_s", params.get("wait_for_telemetry_s", 0.0), 0.0, 60.0)
    rearm = params.get("rearm_at_s")
    if rearm is not None:
        rearm = _number("rearm_at_s", rearm, 0.0, duration)
    return Scenario(
        name,
        profile,
        duration,
        mode,
        axis,
        setpoint,
        los_cmd,
        clock,
        controller,
        variant,
        faults,
        client,
        wait,
        sweep,
        rearm,
    )
