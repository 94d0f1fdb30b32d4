"""The bench and the emulated board in lockstep, over a real pty pair and a python-can bus.

Nothing passes between them but gyro frames on the pty and CAN frames on the bus: the board's
start-up, its control and the plant's response are all seen through the wire.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bench.dut import lockstep_with_board
from bench.lockstep import LockstepLoop
from plant_sim.plant import Plant, PlantConfig
from plant_sim.profiles import disturbance
from protocols.board_messages import BoardState

_channels = itertools.count()


def _run(variant: str, seconds: float = 4.5) -> tuple[float, float, LockstepLoop, object]:
    los = []
    plant = Plant(PlantConfig(), disturbance("thesis_1"))
    with lockstep_with_board(f"lockstep-{next(_channels)}", plant, variant) as (loop, board):
        loop.run(
            seconds,
            on_tick=lambda tk: (
                los.append((tk.t_s, tk.los_pitch_rad, tk.los_yaw_rad)) if tk.t_s > 2.0 else None
            ),
        )
    a = np.array(los)
    return float(np.ptp(a[:, 1])), float(np.ptp(a[:, 2])), loop, board


def test_lockstep_closes_the_loop_through_the_wire_and_holds_the_los() -> None:
    pitch_pp, yaw_pp, loop, board = _run("none")
    st = loop.stats
    # a board thread sharing the interpreter can miss the 50 ms bound once on a loaded machine
    # (seen once in 4500 ticks during a full suite run); a broken link misses it every tick
    assert st.late_ticks <= st.ticks // 1000, f"{st.late_ticks} late ticks of {st.ticks}"
    assert board.firmware.state is BoardState.RUNNING
    assert st.last_status is not None and st.last_status.state is BoardState.RUNNING
    assert st.torque_frames >= 4 * (st.ticks - 150), "four torques per tick once armed"
    assert loop.torque_dlcs == {4}, "the torque's 4 bytes only: the bus budget counts on it"
    assert pitch_pp < 0.28 / 50 and yaw_pp < 0.36 / 50, (pitch_pp, yaw_pp)
    # the board's configuration commands restart the unit's data-rate phase once, and when
    # they land relative to a tick is up to the board thread: one frame may be skipped there
    assert st.ticks - 2 <= loop.fog.counters.frames_sent <= st.ticks


@pytest.mark.parametrize("variant", ["wrong_sign"])
def test_lockstep_catches_a_broken_board(variant: str) -> None:
    good_pitch, *_ = _run("none", seconds=3.5)
    bad_pitch, *_ = _run(variant, seconds=3.5)
    assert bad_pitch > 5 * good_pitch
