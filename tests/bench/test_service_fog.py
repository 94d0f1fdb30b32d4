"""The bench simulates the gyro a rate-table run measured: a FOG configuration reaches the plant."""

from __future__ import annotations

import time

import pytest

from bench.client import BenchClient
from bench.fog_config import save_fog_config
from bench.service import BenchService, ServiceConfig
from bench.zenoh_link import free_tcp_port, open_session
from plant_sim.fog import FogParams, rate_from_deg_per_h


def _hold_los_pp(tmp_path, fog) -> float:
    port = free_tcp_port()
    server = open_session(listen_port=port)
    service = BenchService(
        server, ServiceConfig(bench_id="fog-b", record_dir=tmp_path / "runs", fog=fog)
    ).start()
    client_session = open_session(connect=[f"tcp/127.0.0.1:{port}"])
    try:
        time.sleep(0.3)
        client = BenchClient(client_session, "fog-b")
        rep = client.run(profile="still", duration_s=2.0)
        res = client.wait_result(rep.data["run_id"])
        assert res["outcome"] == "completed", res
        return max(res["los_pp_pitch_rad"], res["los_pp_yaw_rad"])
    finally:
        client_session.close()
        service.close()
        server.close()


def test_a_measured_bias_makes_the_held_los_drift(tmp_path) -> None:
    """A board holding the LOS nulls what its gyro says: a 0.1 °/s bias on every axis of the
    gyro in the plant turns into a drift of the camera, absent with the default gyro."""
    from bench.fog_config import load_fog_config

    biased = FogParams.from_datasheet(
        arw_deg_sqrt_h=0.012, bias_instability_deg_h=0.0, bias_deg_h=(360.0, 360.0, 360.0)
    )
    path = save_fog_config(tmp_path / "fog.json", biased)
    fog = load_fog_config(path)
    assert fog.bias_rad_s[2] == pytest.approx(rate_from_deg_per_h(360.0))
    drift = _hold_los_pp(tmp_path, fog)
    still = _hold_los_pp(tmp_path, None)
    assert still < 1e-4 and drift > 1e-3, (still, drift)
