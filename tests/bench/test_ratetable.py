"""Rate-table mode's reader against the emulated table and FOG over a real pty, in real time."""

from __future__ import annotations

import math
import os
import threading

import numpy as np
import pytest

from bench.ratetable import RateTableReader, data_from_frames
from bench.table_emulator import EmulatedRateTable, StreamFaults
from drivers.serial_link import PtyPair, open_serial
from plant_sim.fog import FogParams
from plant_sim.rate_table import Plateaus
from protocols.kvh_stream import FormatAStreamDecoder

D2R = math.pi / 180.0
PROFILE = Plateaus([0.0, 10 * D2R, -10 * D2R], dwell_s=0.8, ramp_s=0.2)


def _run(faults: StreamFaults | None = None, configure: int | None = None, fog=None):
    pair = PtyPair()
    gyro = open_serial(pair.board_path, timeout=0.0, write_timeout=0.0)
    emu = EmulatedRateTable(gyro, PROFILE, "z", fog, faults=faults, seed=1)
    stop = threading.Event()
    th = threading.Thread(target=emu.run, kwargs={"should_stop": stop.is_set}, daemon=True)
    raw = bytearray()
    reader = RateTableReader(pair.bench, 1000, "z", PROFILE, on_bytes=lambda d, b, t: raw.extend(b))
    th.start()
    try:
        if configure is not None:
            reader.configure(configure)
        reader.run(PROFILE.duration_s, idle_timeout_s=2.0)
    finally:
        stop.set()
        th.join(5)
        gyro.close()
        pair.close()
    return emu, reader, bytes(raw)


def test_a_clean_stream_is_read_frame_for_frame_on_the_gyro_clock() -> None:
    emu, reader, _ = _run()
    c = reader.counters()
    assert c["crc_errors"] == c["bytes_skipped"] == c["frames_missing"] == 0
    assert reader.frames == emu.emulator.counters.frames_sent == c["frame_slots"]
    d = reader.data()
    assert np.array_equal(d.index, np.arange(len(d.t)))
    assert d.t[0] == pytest.approx(1e-3) and d.t[-1] == pytest.approx(PROFILE.duration_s)
    # on each plateau the gyro reads the table rate (scale factor, bias, noise: ≪ 0.1 %)
    for start, end, rate in PROFILE.plateau_windows(0.1):
        sel = (d.t > start) & (d.t < end)
        assert np.mean(d.table_axis_rate[sel]) == pytest.approx(rate, abs=1e-3 * D2R + 1e-5)


def test_a_bad_stream_is_counted_resynced_and_keeps_its_time_base() -> None:
    faults = StreamFaults(corrupt_every=97, drop_every=211, garbage_every=301, cut_every=401)
    emu, reader, raw = _run(faults)
    e, c = emu.emulator.counters, reader.counters()
    assert c["crc_errors"] >= e.frames_corrupted > 0
    assert e.frames_dropped > 0 and emu.link.bytes_cut > 0
    lost = e.frames_dropped + e.frames_corrupted + c["frame_slots"] - c["frames_ok"]
    assert c["frames_missing"] == c["frame_slots"] - c["frames_ok"] > 0
    assert lost > 0 and c["bytes_skipped"] >= e.garbage_bytes
    # every frame that arrived sits at its own slot: the table rate still matches
    d = reader.data()
    assert len(np.unique(d.index)) == len(d.index) and d.index[-1] + 1 == c["frame_slots"]
    for start, end, rate in PROFILE.plateau_windows(0.1):
        sel = (d.t > start) & (d.t < end)
        assert np.mean(d.table_axis_rate[sel]) == pytest.approx(rate, abs=1e-3 * D2R + 1e-5)
    # the raw bytes decode again to the same frames (what the record keeps)
    dec = FormatAStreamDecoder()
    again = data_from_frames(dec.feed(raw), 1000, "z", PROFILE)
    assert np.array_equal(again.rates, d.rates) and np.array_equal(again.t, d.t)


def test_configure_sets_the_unit_up_with_its_ascii_commands() -> None:
    emu, reader, _ = _run(configure=500)
    assert reader.replies[:2] == ["OK,CONFIG,1", "OK,DR,500"]
    assert reader.replies[-1] == "OK,CONFIG,0"
    assert emu.emulator.settings.rate_hz == 500 and reader.data_rate_hz == 500
    c = reader.counters()
    # the replies went to the old decoder: the stream after set-up is clean
    assert c["crc_errors"] == c["bytes_skipped"] == 0
    d = reader.data()
    assert np.allclose(np.diff(d.t), 1 / 500)
    assert d.t[-1] == pytest.approx(PROFILE.duration_s)


def test_garbage_and_silence_never_crash_the_reader() -> None:
    pair = PtyPair()
    gyro = open_serial(pair.board_path, timeout=0.0, write_timeout=0.0)
    reader = RateTableReader(pair.bench, 1000, "z")
    try:
        junk = os.urandom(20_000)
        for i in range(0, len(junk), 1000):
            gyro.write(junk[i : i + 1000])
            reader.poll(0.05)
        reader.run(None, idle_timeout_s=0.3, should_stop=lambda: reader.port.counters.bytes_in
                   >= len(junk))  # fmt: skip
    finally:
        gyro.close()
        pair.close()
    c = reader.counters()
    assert c["bytes_in"] == len(junk)
    assert c["frames_ok"] == 0 and c["bytes_skipped"] + reader.port.decoder.bytes_pending == len(
        junk
    )
    assert reader.data().t.shape == (0,)


def test_a_measured_model_drives_the_emulated_unit() -> None:
    """The unit streams the FOG it is given (the path of a fitted fog_config.json)."""
    fog = FogParams.ideal()
    _, reader, _ = _run(fog=fog)
    d = reader.data()
    assert np.max(np.abs(d.table_axis_rate - d.table_rate)) < 1e-6
