"""Frequency-response metrics on a known closed loop: a sweep through a simulated system."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy import signal

from bench.metrics.frequency import bandwidth_hz, closed_loop_response, margins, peak_db

FS = 1000.0


def _sweep_through(sys_tf, seconds: float = 8.0, f0: float = 0.5, f1: float = 40.0):
    t = np.arange(0, seconds, 1 / FS)
    u = signal.chirp(t, f0, seconds, f1, method="logarithmic")
    _, y = control.forced_response(sys_tf, t, u)
    return u, y


def test_a_second_order_closed_loop() -> None:
    """L = wc/s · 1/(1 + s/p): known T, bandwidth and margins."""
    wc, p = 2 * math.pi * 10, 2 * math.pi * 40
    s = control.tf("s")
    loop = wc / s / (1 + s / p)
    closed = control.feedback(loop, 1)
    u, y = _sweep_through(control.c2d(closed, 1 / FS))
    f, t = closed_loop_response(u, y, FS, 0.5, 40.0)
    bw_true = control.bandwidth(closed) / (2 * math.pi)
    assert bandwidth_hz(f, t) == pytest.approx(bw_true, rel=0.05)
    gm_true, pm_true, *_ = control.stability_margins(loop)
    gm, pm = margins(f, t)
    assert pm == pytest.approx(pm_true, abs=3.0)
    assert math.isinf(gm) and math.isinf(gm_true)
    assert peak_db(t) < 1.0


def test_no_excitation_is_an_error() -> None:
    with pytest.raises(ValueError, match="no excitation in the band"):
        closed_loop_response(np.zeros(8000), np.ones(8000), FS, 0.5, 40.0)
