"""Step metrics on analytic responses with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.metrics.step import overshoot_pct, rise_time, settling_time, steady_state_error

T = np.linspace(0.0, 2.0, 20001)


def _second_order(zeta: float, wn: float) -> np.ndarray:
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * T) * np.sin(wd * T + phi) / math.sqrt(1 - zeta**2)


def test_first_order_rise_and_settling() -> None:
    tau = 0.05
    y = 0.3 * (1 - np.exp(-T / tau))
    assert rise_time(T, y, 0.3) == pytest.approx(tau * math.log(9), abs=2e-4)
    assert settling_time(T, y, 0.3) == pytest.approx(tau * math.log(20), abs=2e-4)
    assert settling_time(T, y, 0.3, band=0.02) == pytest.approx(tau * math.log(50), abs=2e-4)
    assert overshoot_pct(T, y, 0.3) == 0.0


def test_second_order_overshoot_matches_the_formula() -> None:
    zeta, wn = 0.5, 40.0
    y = 0.5 * _second_order(zeta, wn)
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert overshoot_pct(T, y, 0.5) == pytest.approx(expected, rel=1e-3)
    ts = settling_time(T, y, 0.5)
    assert 3.0 / (zeta * wn) * 0.7 < ts < 3.0 / (zeta * wn) * 1.3


def test_a_step_from_an_offset_and_downwards() -> None:
    y = 0.2 - 0.5 * (1 - np.exp(-T / 0.1))
    assert settling_time(T, y, -0.3, y0=0.2) == pytest.approx(0.1 * math.log(20), abs=2e-4)


def test_never_settling_is_nan_and_offsets_show() -> None:
    y = 0.3 * (1 - np.exp(-T / 0.05)) + 0.03 * np.cos(2 * math.pi * 3 * T)
    assert math.isnan(settling_time(T, y, 0.3)), "outside the band at the end of the record"
    y = 0.3 * (1 - np.exp(-T / 0.05)) + 0.03 * np.sin(2 * math.pi * 3 * T)
    assert settling_time(T, y, 0.3) > 1.9, "its last excursion ends just before the record"
    assert steady_state_error(T, np.full_like(T, 0.29), 0.3) == pytest.approx(0.01)
    assert math.isnan(rise_time(T, np.zeros_like(T), 0.3))


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError, match="same length"):
        settling_time(T, T[:-1], 0.3)
    with pytest.raises(ValueError, match="target != y0"):
        overshoot_pct(T, T, 0.0)
