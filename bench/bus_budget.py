"""The CAN bus budget of a whole bench configuration: drives, the board's torques and status,
the navigation unit. Computed before a run; a configuration over the limit is refused with a
message that says which messages to slow down."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

from protocols.busload import BusLoad, BusMessage, bus_load

DESIGN_LIMIT_PERCENT = 70.0
"""DESIGN.md: the default rates must leave the bus under 70 % loaded."""

REFUSE_PERCENT = 100.0
"""Over this the bus cannot carry the configuration at all: the bench refuses to run it."""

_AXIS_PREFIX = re.compile(r"^Axis\d+_")


def _kind(name: str | int) -> str:
    return _AXIS_PREFIX.sub("", str(name))


def bench_messages(
    drives: Any,
    nav: Any | None = None,
    board_torque_hz: float = 1000.0,
    board_status_hz: float = 50.0,
    torque_dlc: int = 4,
) -> list[BusMessage]:
    """Every periodic frame of the configuration: the drives' (with the board's torques to them,
    4 bytes each as the emulated board sends them), the board's status, and the navigation
    unit's if there is one."""
    out = list(drives.bus_messages(board_torque_hz, torque_dlc))
    if board_status_hz > 0:
        out.append(BusMessage("Board_Status", 8, board_status_hz))
    if nav is not None:
        out.extend(nav.bus_messages())
    return out


def check_load(
    messages: Sequence[BusMessage], limit_percent: float = REFUSE_PERCENT, bitrate: float = 1e6
) -> BusLoad:
    """The load of `messages`, or ValueError naming the heaviest kinds of message to slow down
    when the worst case is over `limit_percent`."""
    load = bus_load(list(messages), bitrate)
    if not load.exceeds(limit_percent):
        return load
    excess = load.worst_case_percent - limit_percent
    groups: dict[str, list[Any]] = {}
    for m in load.messages:
        group = groups.setdefault(_kind(m.name), [0.0, 0, set()])
        group[0] += m.worst_case_percent
        group[1] += 1
        group[2].add(m.rate_hz)
    ranked = sorted(groups.items(), key=lambda kv: kv[1][0], reverse=True)
    shed, names = 0.0, []
    for kind, (share, count, rates) in ranked:
        hz = "/".join(f"{r:g}" for r in sorted(rates))
        names.append(f"{kind} ({count} x {hz} Hz, {share:.1f} %)")
        shed += share
        if shed >= excess:
            break
    raise ValueError(
        f"CAN bus load {load.worst_case_percent:.1f} % worst case "
        f"({load.nominal_percent:.1f} % nominal) of {bitrate:,.0f} bit/s exceeds "
        f"{limit_percent:g} %: slow down {', '.join(names)} "
        f"(at least {excess:.1f} % of the bus to shed)"
    )
