"""Stabilization metrics on sinusoids with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.metrics.stabilization import (
    integral_abs,
    max_abs,
    peak_to_peak,
    rejection_db,
    rms,
    window,
)

T = np.arange(0, 7.0, 1e-3)


def test_sine_measurements() -> None:
    a = 250e-6
    e = a * np.sin(2 * math.pi * 2.0 * T)
    t, w = window(T, e, start_s=2.0, length_s=5.0)
    assert t[0] == pytest.approx(2.0) and len(t) == 5000
    assert peak_to_peak(w) == pytest.approx(2 * a, rel=1e-4)
    assert rms(w) == pytest.approx(a / math.sqrt(2), rel=1e-3)
    assert max_abs(w) == pytest.approx(a, rel=1e-4)
    assert integral_abs(t, w) == pytest.approx(5.0 * 2 * a / math.pi, rel=1e-3)


def test_rejection_in_db() -> None:
    base = 0.14 * np.sin(T)
    assert rejection_db(base, base / 1000) == pytest.approx(60.0)
    assert rejection_db(base, base) == pytest.approx(0.0)


def test_an_empty_window_is_an_error() -> None:
    with pytest.raises(ValueError, match="no samples"):
        window(T, T, start_s=10.0)
