"""The HTML report of a rate-table run: what was measured, as tables and plots.

One self-contained file like the acceptance report (`bench.report`): the stream's counters, the
characterization table, and plots of the gyro against the table (rate over time, plateau
residuals), the Allan deviation of each axis with the fitted noise lines, and the Bode plot of
the table axis with the fitted FOG model.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bench import gyro_dynamics
from bench.allan import BI_FLOOR_FACTOR
from bench.report import _CSS, _svg
from plant_sim.rate_table import AXES

MAX_POINTS = 4000
RAD_TO_DEG = 180.0 / math.pi


def _decimate(t: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    step = max(1, len(t) // MAX_POINTS)
    return (t[::step], *(y[::step] for y in ys))


def plot_rates(c: Any, data: Any) -> str:
    t, gyro, table = _decimate(data.t, data.table_axis_rate, data.table_rate)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 4.6), sharex=True)
    ax.plot(t, gyro * RAD_TO_DEG, lw=0.8, label=f"gyro {c.axis}")
    if np.isfinite(table).any():
        ax.plot(t, table * RAD_TO_DEG, lw=0.8, ls="--", label="table")
        ax2.plot(t, (gyro - table) * RAD_TO_DEG * 3600, lw=0.5, color="C3")
        ax2.set_ylabel("gyro − table [°/h]")
    for p in c.plateaus:
        ax.axvspan(p["start_s"], p["end_s"], color="C2", alpha=0.08)
    ax.set_ylabel("rate [°/s]")
    ax2.set_xlabel("t [s] (frame clock)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    ax2.grid(alpha=0.3)
    return _svg(fig)


def plot_residuals(c: Any) -> str | None:
    sf = c.scale_factor
    if sf is None:
        return None
    rates = np.array([p["rate_rad_s"] for p in c.plateaus]) * RAD_TO_DEG
    resid = np.array(sf.residuals_rad_s)
    full = max(abs(p["mean_rad_s"] - sf.bias_rad_s) for p in c.plateaus)
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.axhline(0, color="k", lw=0.6)
    ax.plot(rates, resid / full * 1e6, "o")
    ax.set_xlabel("table rate [°/s]")
    ax.set_ylabel("residual [ppm of full scale]")
    ax.set_title(
        f"K = {sf.scale_factor:.7f} (error {sf.scale_factor_error_ppm:.1f} ppm), "
        f"nonlinearity {sf.nonlinearity_ppm:.1f} ppm",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    return _svg(fig)


def plot_allan(c: Any) -> str | None:
    if not c.noise:
        return None
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for k, (a, n) in enumerate(c.noise.items()):
        taus = np.array(n.taus_s)
        adev = np.array(n.adev_rad_s) * RAD_TO_DEG * 3600
        ax.loglog(taus, adev, "o-", ms=3, lw=0.8, color=f"C{k}", label=f"{a}")
        if a != c.axis:
            continue
        if n.arw_rad_sqrt_s is not None:
            ax.loglog(taus, n.arw_rad_sqrt_s / np.sqrt(taus) * RAD_TO_DEG * 3600, "--",
                      color="0.4", lw=0.8, label="ARW N/√τ")  # fmt: skip
        if n.bias_instability_rad_s is not None:
            floor = BI_FLOOR_FACTOR * n.bias_instability_rad_s * RAD_TO_DEG * 3600
            ax.axhline(floor, ls=":", color="0.4", lw=0.8, label="0.664·B")
        if n.rrw_rad_s_sqrt_s is not None:
            ax.loglog(taus, n.rrw_rad_s_sqrt_s * np.sqrt(taus / 3) * RAD_TO_DEG * 3600, "-.",
                      color="0.4", lw=0.8, label="RRW K·√(τ/3)")  # fmt: skip
    ax.set_xlabel("τ [s]")
    ax.set_ylabel("Allan deviation [°/h]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return _svg(fig)


def plot_bode(c: Any) -> str | None:
    d = c.dynamics
    if d is None:
        return None
    f = np.array(d.f_hz)
    h = np.array(d.gain) * np.exp(1j * np.array(d.phase_rad))
    fm = np.geomspace(f[0], f[-1], 300)
    model = gyro_dynamics.model_response(
        fm, c.data_rate_hz, d.fit.bandwidth_hz, d.fit.order, d.fit.latency_s, d.fit.dc_gain,
        integrating=False,
    )  # fmt: skip
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax.semilogx(f, 20 * np.log10(np.abs(h)), "o", ms=3, label="measured")
    ax.semilogx(fm, 20 * np.log10(np.abs(model)), lw=1, label="fitted FOG model")
    ax.axhline(-3.01, ls=":", color="0.5", lw=0.8)
    ax.axvline(d.bandwidth_hz, ls=":", color="C3", lw=0.8)
    ax.set_ylabel("gain [dB]")
    ax.legend(fontsize=8)
    ax2.semilogx(f, np.degrees(np.unwrap(np.angle(h))), "o", ms=3)
    ax2.semilogx(fm, np.degrees(np.unwrap(np.angle(model))), lw=1)
    ax2.set_ylabel("phase [°]")
    ax2.set_xlabel("f [Hz]")
    for a in (ax, ax2):
        a.grid(alpha=0.3, which="both")
    return _svg(fig)


def _table(head: tuple[str, ...], rows: list[tuple[Any, ...]]) -> str:
    th = "".join(f"<th>{html.escape(str(h))}</th>" for h in head)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in r) + "</tr>" for r in rows
    )
    return f"<table><tr>{th}</tr>{body}</table>"


def write_report(c: Any, data: Any, path: str | Path) -> Path:
    from bench.gyro_characterization import summary_rows

    path = Path(path)
    parts = [
        f"<h1>Rate-table run: gyro axis {html.escape(c.axis)} on the table</h1>",
        f"<p>{c.frames} frames at {c.data_rate_hz:g} Hz, {c.duration_s:.1f} s; plateaus from "
        f"the {html.escape(c.plateau_source)}.</p>",
        "<h2>Characterization</h2>",
        _table(("quantity", "value", "uncertainty"), summary_rows(c)),
    ]
    if c.notes:
        parts.append("<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in c.notes) + "</ul>")
    if c.stream:
        parts += ["<h2>Gyro stream</h2>", _table(("counter", "count"), list(c.stream.items()))]
    if c.plateaus:
        rows = [
            (f"{p['start_s']:.1f}–{p['end_s']:.1f}", f"{p['rate_rad_s'] * RAD_TO_DEG:.4f}",
             f"{p['mean_rad_s'] * RAD_TO_DEG:.6f}", f"{p['sem_rad_s'] * RAD_TO_DEG * 3600:.4f}")
            for p in c.plateaus
        ]  # fmt: skip
        parts += [
            "<h2>Plateaus</h2>",
            _table(("window [s]", "table [°/s]", f"gyro {c.axis} mean [°/s]", "s.e. [°/h]"), rows),
        ]
    figures = [
        ("Gyro rate against the table rate (plateau windows shaded)", plot_rates(c, data)),
        ("Scale-factor residuals per plateau", plot_residuals(c)),
        ("Allan deviation per axis, with the noise terms read off", plot_allan(c)),
        ("Frequency response table → gyro, with the fitted FOG model", plot_bode(c)),
    ]
    for caption, svg in figures:
        if svg is not None:
            parts.append(f"<figure>{svg}<figcaption>{html.escape(caption)}</figcaption></figure>")
    axes = ", ".join(AXES)
    doc = (
        f"<!doctype html><html><head><meta charset='utf-8'><title>losbench rate table</title>"
        f"<style>{_CSS}</style></head><body>{''.join(parts)}"
        f"<p><small>Axes {axes} are the gyro's sensor frame.</small></p></body></html>"
    )
    path.write_text(doc)
    return path
