"""Gyro dynamics from a chirp on the emulated rate table: the FOG model's configured bandwidth,
filter order and latency come back out of its own output (noise, bias, scale factor on)."""

from __future__ import annotations

import dataclasses
import math
from functools import cache

import numpy as np
import pytest
from scipy.signal import lfilter

from bench.gyro_dynamics import (
    FrequencyResponse,
    bandwidth_hz,
    fit_arx,
    fit_fog_dynamics,
    measure_response,
    model_response,
    total_delay_s,
)
from plant_sim.fog import FogModel, FogParams, design_bandwidth_filter
from plant_sim.rate_table import ChirpRate, RateTable

# (output rate, bandwidth, filter order, latency): the default gyro at 5 kHz, a slow one at 1 kHz
CASES = [
    (5000.0, 440.0, 1, 1.3e-3),
    (5000.0, 440.0, 2, 1.3e-3),
    (1000.0, 200.0, 1, 1.3e-3),
    (1000.0, 200.0, 2, 1.3e-3),
    (1000.0, 120.0, 2, 3.7e-3),
]
IDS = [f"{fs:g}Hz-bw{bw:g}-order{n}-lat{lat * 1e3:g}ms" for fs, bw, n, lat in CASES]


def _band(fs: float) -> tuple[float, float, float]:
    """(chirp end, f_lo, f_hi) [Hz]: the sweep runs past the band, whose top bins would
    otherwise fall in the window's taper at the end of the record."""
    return 0.48 * fs, 2.0, 0.4 * fs


@cache
def _run(fs: float, bw: float, order: int, lat: float) -> tuple[np.ndarray, np.ndarray]:
    params = FogParams(bandwidth_hz=bw, filter_order=order, latency_s=lat)
    chirp = ChirpRate(0.1, 1.0, _band(fs)[0], duration_s=20.0)
    _, rate, out = RateTable(chirp, FogModel(params, fs, seed=3), axis="z").run()
    return rate, out[:, 2]


@cache
def _measured(fs: float, bw: float, order: int, lat: float) -> FrequencyResponse:
    _, f_lo, f_hi = _band(fs)
    return measure_response(*_run(fs, bw, order, lat), fs, f_lo, f_hi)


def _predicted(fs: float, bw: float, order: int, lat: float) -> FrequencyResponse:
    f = np.logspace(0.0, math.log10(0.4 * fs), 2000)
    return FrequencyResponse.from_complex(f, model_response(f, fs, bw, order, lat))


@pytest.mark.parametrize(("fs", "bw", "order", "lat"), CASES, ids=IDS)
def test_the_measured_bandwidth_and_delay_are_the_whole_chains(
    fs: float, bw: float, order: int, lat: float
) -> None:
    resp = _measured(fs, bw, order, lat)
    chain = _predicted(fs, bw, order, lat)
    assert bandwidth_hz(resp) == pytest.approx(bandwidth_hz(chain), rel=0.01)
    # the interpolated latency and the integrating sensor roll off too: 9 % below 440 Hz at 5 kHz
    assert bandwidth_hz(resp) < 0.96 * bw
    same_bins = FrequencyResponse.from_complex(
        resp.f_hz, model_response(resp.f_hz, fs, bw, order, lat)
    )
    assert total_delay_s(resp) == pytest.approx(total_delay_s(same_bins), abs=5e-6)
    # latency + filter + half an output interval; the line over the flat part reads an order-2
    # filter's group delay a little high, as it rises towards the corner
    b, a = design_bandwidth_filter(bw, order, fs)
    dc_delay = lat + _dc_group_delay(b, a) / fs + 0.5 / fs
    assert total_delay_s(resp) == pytest.approx(dc_delay, rel=0.02)


def _dc_group_delay(b: np.ndarray, a: np.ndarray) -> float:
    """Σ k·c_k / Σ c_k of numerator minus denominator: a rational filter's group delay at DC in
    samples."""
    k_b, k_a = np.arange(len(b)), np.arange(len(a))
    return float(k_b @ b / b.sum() - k_a @ a / a.sum())


@pytest.mark.parametrize(("fs", "bw", "order", "lat"), CASES, ids=IDS)
def test_the_fit_recovers_the_configured_bandwidth_order_and_latency(
    fs: float, bw: float, order: int, lat: float
) -> None:
    resp = _measured(fs, bw, order, lat)
    fit = fit_fog_dynamics(resp, fs)
    assert fit.order == order
    assert fit.bandwidth_hz == pytest.approx(bw, rel=0.01)
    assert fit.latency_s == pytest.approx(lat, abs=2e-5)
    assert fit.dc_gain == pytest.approx(1.0, abs=2e-3)
    assert fit.rms_error_db < 0.05 and fit.rms_error_deg < 0.3
    other = fit_fog_dynamics(resp, fs, orders=(3 - order,))
    assert other.rms_error_db > 10 * fit.rms_error_db


def test_the_fit_becomes_fog_params_that_reproduce_the_measurement() -> None:
    fs, bw, order, lat = CASES[1]
    resp = _measured(fs, bw, order, lat)
    fit = fit_fog_dynamics(resp, fs)
    base = FogParams(arw_rad_sqrt_s=1e-6)
    params = fit.to_fog_params(base)
    assert (params.bandwidth_hz, params.filter_order, params.latency_s) == (
        fit.bandwidth_hz,
        fit.order,
        fit.latency_s,
    )
    assert dataclasses.replace(params, bandwidth_hz=440.0, latency_s=1.3e-3, filter_order=1) == base
    assert params.filter_order == order
    model = model_response(
        resp.f_hz, fs, params.bandwidth_hz, params.filter_order, params.latency_s
    )
    assert np.max(np.abs(20 * np.log10(np.abs(model) / resp.gain))) < 0.1


def test_a_pure_delay_in_place_of_the_models_interpolation_would_not_fit() -> None:
    """At 5 kHz, 1.3 ms is 6.5 samples: the half-sample interpolation costs 0.33 dB at 440 Hz."""
    f = np.array([440.0])
    fs, bw, order, lat = CASES[0]
    interpolated = model_response(f, fs, bw, order, lat)
    whole = model_response(f, fs, bw, order, 6.0 / fs)
    loss_db = 20 * math.log10(abs(interpolated[0]) / abs(whole[0]))
    assert loss_db == pytest.approx(20 * math.log10(math.cos(math.pi * 440.0 / fs)), abs=1e-9)


@pytest.mark.parametrize("case", [CASES[0], CASES[3]], ids=[IDS[0], IDS[3]])
def test_an_order_2_arx_model_reproduces_the_measured_response(
    case: tuple[float, float, int, float],
) -> None:
    fs, bw, _, lat = case
    rate, gyro = _run(*case)
    resp = _measured(*case)
    arx = fit_arx(rate, gyro, na=2, nb=4, nk=math.floor(lat * fs))
    model = arx.response(resp.f_hz, fs)
    upto = resp.f_hz <= bw
    assert np.max(np.abs(20 * np.log10(model.gain[upto] / resp.gain[upto]))) < 1.0
    assert np.max(np.abs(np.degrees(model.phase_rad[upto] - resp.phase_rad[upto]))) < 3.0
    assert arx.one_step_fit_pct > 95 and arx.simulation_fit_pct > 95
    assert len(arx.a) == 3 and len(arx.b) == math.floor(lat * fs) + 4


def test_arx_recovers_an_exact_difference_equation() -> None:
    rng = np.random.default_rng(1)
    u = rng.standard_normal(5000)
    b, a = np.array([0.0, 0.0, 0.3, 0.2]), np.array([1.0, -1.2, 0.5])
    fit = fit_arx(u, lfilter(b, a, u), na=2, nb=2, nk=2)
    np.testing.assert_allclose(fit.a, a, atol=1e-10)
    np.testing.assert_allclose(fit.b, b, atol=1e-10)
    assert fit.offset == pytest.approx(0.0, abs=1e-12)
    assert fit.one_step_fit_pct == pytest.approx(100.0) and fit.simulation_fit_pct == pytest.approx(
        100.0
    )


def test_wrong_inputs_are_refused() -> None:
    rate, gyro = _run(*CASES[2])
    fs = CASES[2][0]
    with pytest.raises(ValueError, match="constant: no excitation"):
        measure_response(np.full_like(rate, 0.1), gyro, fs, 2.0, 400.0)
    with pytest.raises(ValueError, match="differ in length: 20000 vs 19999"):
        measure_response(rate, gyro[1:], fs, 2.0, 400.0)
    with pytest.raises(ValueError, match=r"f_hi ≤ fs/2 = 500 Hz"):
        measure_response(rate, gyro, fs, 2.0, 600.0)
    with pytest.raises(ValueError, match="0 < f_lo"):
        measure_response(rate, gyro, fs, 0.0, 400.0)
    with pytest.raises(ValueError, match="must be 1-D"):
        measure_response(rate, np.column_stack([gyro, gyro]), fs, 2.0, 400.0)
    low = ChirpRate(0.1, 1.0, 20.0, duration_s=20.0)
    _, r_low, o_low = RateTable(low, FogModel(FogParams(), fs, seed=3)).run()
    with pytest.raises(ValueError, match="the sweep must cover 2–400 Hz"):
        measure_response(r_low, o_low[:, 2], fs, 2.0, 400.0)
    with pytest.raises(ValueError, match=r"outside \(0, fs/2 = 250 Hz\]: was it measured"):
        fit_fog_dynamics(_measured(*CASES[2]), 500.0)
    with pytest.raises(ValueError, match="orders must be drawn from"):
        fit_fog_dynamics(_measured(*CASES[2]), fs, orders=(3,))
    with pytest.raises(ValueError, match="u is constant"):
        fit_arx(np.ones(1000), gyro[:1000], 2, 2, 1)
    with pytest.raises(ValueError, match="of one length"):
        fit_arx(rate, gyro[1:], 2, 2, 1)
