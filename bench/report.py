"""The HTML report of a plan run: verdicts, a plot per case, the thesis's tables side by side.

One self-contained file (`report.html`, plots inline as SVG, no scripts, no network) that a
test engineer can open in any browser or attach to an acceptance record. Plots by matplotlib:
step responses with the target, the ±5 % band and the settling limit; LOS error traces with the
metric window; fault timelines with the applied torques, the drive states and the fault window.
"""

from __future__ import annotations

import html
import io
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bench import thesis_tables as thesis

JOINTS = ("oa", "oe", "ie", "ia")
_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em; color: #222; max-width: 1100px; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; }
th { background: #f0f0f0; }
.PASS { color: #116611; font-weight: bold; } .FAIL { color: #aa1111; font-weight: bold; }
.INVALID { color: #aa6600; font-weight: bold; }
figure { margin: 1em 0 2em 0; } figcaption { font-size: 0.9em; color: #555; }
"""


def _svg(fig: Any) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    plt.close(fig)
    text = buf.getvalue()
    return text[text.index("<svg") :]


def _limit_value(result: Any, name: str) -> float | None:
    for m in result.measurements:
        if m.name == name and m.limit:
            try:
                return float(m.limit.split()[-1])
            except ValueError:
                return None
    return None


def plot_step(result: Any, case: Any, t: np.ndarray, cols: dict[str, np.ndarray]) -> str:
    t_mode = float(result.run.get("t_mode_s", 0.0))
    axis, target = case.params["axis"], case.params["amplitude_rad"]
    keep = t >= t_mode - 0.02
    tt, y = (t[keep] - t_mode) * 1e3, cols[f"joint.{axis}.angle"][keep]
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(tt, y, label=f"{axis.upper()} joint angle")
    ax.axhline(target, color="k", lw=0.8, ls="--", label="target")
    ax.axhspan(target * 0.95, target * 1.05, color="green", alpha=0.12, label="±5 % band")
    limit = _limit_value(result, "settling_time_s")
    if limit is not None:
        ax.axvline(limit * 1e3, color="red", lw=0.8, ls=":", label=f"settling limit {limit:g} s")
    ax.set_xlabel("time from the step command [ms]")
    ax.set_ylabel("angle [rad]")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return _svg(fig)


def plot_stabilization(result: Any, case: Any, t: np.ndarray, cols: dict[str, np.ndarray]) -> str:
    t_mode = float(result.run.get("t_mode_s", 0.0))
    p = case.params
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for name, label in (("los.err_pitch", "LOS pitch"), ("los.err_yaw", "LOS yaw")):
        ax.plot(t - t_mode, cols[name] * 1e6, lw=0.8, label=label)
    ax.axvspan(
        p["window_start_s"],
        p["window_start_s"] + p["window_s"],
        color="grey",
        alpha=0.1,
        label="metric window",
    )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("LOS error, inertial [µrad]")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    return _svg(fig)


def plot_fault(result: Any, case: Any, t: np.ndarray, cols: dict[str, np.ndarray]) -> str:
    t_mode = float(result.run.get("t_mode_s", 0.0))
    f = case.params["fault"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 4.2), sharex=True)
    for j in JOINTS:
        a1.plot(t - t_mode, cols[f"torque_applied.{j}"], lw=0.8, label=j.upper())
        a2.step(t - t_mode, cols[f"drive.{j}.state"], lw=0.8, where="post", label=j.upper())
    at = float(f.get("at_s", 0.0))
    dur = float(f.get("duration_s", 0.0)) or 0.002
    for a in (a1, a2):
        a.axvspan(at, at + dur, color="red", alpha=0.12, label=f"{f['kind']}")
        a.grid(alpha=0.3)
    a1.set_ylabel("torque applied [N·m]")
    a2.set_ylabel("ODrive axis state")
    a2.set_yticks([1, 8], ["idle", "closed loop"])
    a2.set_xlabel("time [s]")
    a1.legend(loc="upper right", fontsize=7, ncol=5)
    return _svg(fig)


def plot_bode(result: Any, case: Any, t: np.ndarray, cols: dict[str, np.ndarray]) -> str:
    from bench.runner import response_of

    f, resp = response_of(case, t, cols, result.run)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 4.4), sharex=True)
    a1.semilogx(f, 20 * np.log10(np.abs(resp)), ".-", ms=3)
    a1.axhline(-3.0, color="red", lw=0.8, ls=":", label="−3 dB")
    bw = next((m.value for m in result.measurements if m.name == "bandwidth_hz"), math.nan)
    if math.isfinite(bw):
        for a in (a1, a2):
            a.axvline(bw, color="grey", lw=0.8, ls="--")
    a1.set_ylabel("|T| [dB]")
    a1.legend(loc="lower left", fontsize=8)
    a2.semilogx(f, np.degrees(np.unwrap(np.angle(resp))), ".-", ms=3)
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel(f"frequency [Hz] (LOS {case.params['axis']} command → LOS, inertial)")
    for a in (a1, a2):
        a.grid(alpha=0.3, which="both")
    return _svg(fig)


PLOTS = {
    "step": plot_step,
    "stabilization": plot_stabilization,
    "frequency_response": plot_bode,
    "fault_reaction": plot_fault,
}


def _fmt(v: float) -> str:
    from bench.runner import format_value

    return format_value(v, missing="—")


def _row(cells: list[str], head: bool = False) -> str:
    tag = "th" if head else "td"
    return "<tr>" + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>"


def _measure(results: list[Any], case: str, controller: str, name: str) -> float:
    for r in results:
        if r.case == case and r.controller == controller:
            for m in r.measurements:
                if m.name == name:
                    return m.value
    return math.nan


def thesis_comparison(plan: Any, results: list[Any]) -> str:
    """Our controllers next to the thesis's Tables 5.3–5.6, case by case."""
    ours = [plan.controller, *plan.comparisons]
    out = ["<h2>Against the thesis (Tables 5.3–5.6)</h2>"]
    steps = [c for c in plan.cases if c.kind == "step"]
    if steps:
        out.append("<h3>Steps: settling time to 5 % [s] / overshoot [%]</h3><table>")
        out.append(_row(["case", *ours, *(f"thesis {c}" for c in thesis.CONTROLLERS)], True))
        for c in steps:
            cells = [c.name]
            for ctl in ours:
                st = _measure(results, c.name, ctl, "settling_time_s")
                ov = _measure(results, c.name, ctl, "overshoot_pct")
                cells.append(f"{_fmt(st)} / {_fmt(ov)}")
            row = thesis.STEP.get(c.params["axis"], {})
            cells += [
                f"{row[k][0]:g} / {row[k][1]:g}" if k in row else "—" for k in thesis.CONTROLLERS
            ]
            out.append(_row(cells))
        out.append("</table>")
    stabs = [c for c in plan.cases if c.kind == "stabilization"]
    if stabs:
        out.append("<h3>Stabilization: LOS peak-to-peak, pitch / yaw [µrad]</h3><table>")
        out.append(_row(["case", *ours, *(f"thesis {c}" for c in thesis.CONTROLLERS)], True))
        for c in stabs:
            cells = [f"{c.name} ({c.params['profile']})"]
            for ctl in ours:
                p = _measure(results, c.name, ctl, "los_pp_pitch_urad")
                y = _measure(results, c.name, ctl, "los_pp_yaw_urad")
                cells.append(f"{_fmt(p)} / {_fmt(y)}")
            row = thesis.STABILIZATION_PP_RAD.get(c.params["profile"], {})
            cells += [
                f"{row[k][0] * 1e6:g} / {row[k][1] * 1e6:g}" if k in row else "—"
                for k in thesis.CONTROLLERS
            ]
            out.append(_row(cells))
        out.append("</table>")
        out.append(
            "<h3>Stabilization: integral of |LOS error| over the window, pitch / yaw "
            "[mrad·s] (Table 5.6; the thesis gives it in mrad)</h3><table>"
        )
        out.append(_row(["case", *ours, *(f"thesis {c}" for c in thesis.CONTROLLERS)], True))
        for c in stabs:
            cells = [f"{c.name} ({c.params['profile']})"]
            for ctl in ours:
                p = _measure(results, c.name, ctl, "los_iae_pitch_urad_s") / 1e3
                y = _measure(results, c.name, ctl, "los_iae_yaw_urad_s") / 1e3
                cells.append(f"{_fmt(p)} / {_fmt(y)}")
            iae = thesis.STABILIZATION_IAE_MRAD.get(c.params["profile"], {})
            cells += [
                f"{iae[k][0]:g} / {iae[k][1]:g}" if k in iae else "—" for k in thesis.CONTROLLERS
            ]
            out.append(_row(cells))
        out.append("</table>")
    return "\n".join(out)


def write_report(
    out: Path, plan: Any, results: list[Any], series: dict[int, Any], wall_s: float
) -> Path:
    """`out/report.html`; `series[i]` is (t, channels) of `results[i]`, when it ran."""
    main = [r for r in results if r.controller == plan.controller]
    passed = sum(r.verdict == "PASS" for r in main)
    broken = (
        "" if plan.variant == "none" else f", broken variant <b>{html.escape(plan.variant)}</b>"
    )
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>losbench — {html.escape(plan.name)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Acceptance report: {html.escape(plan.name)}</h1>",
        f"<p>Board: <b>{html.escape(plan.controller)}</b>{broken}; clock "
        f"{html.escape(plan.clock)}; plan <code>{html.escape(str(plan.path))}</code>.</p>",
        f"<p class='{'PASS' if passed == len(main) else 'FAIL'}'>{passed} of {len(main)} "
        f"cases passed.</p>",
        f"<p>Simulated {sum(r.simulated_s for r in results):.1f} s in {wall_s:.1f} s wall.</p>",
        "<h2>Verdicts</h2><table>",
        _row(["case", "kind", "verdict", "measured (limit)", "why"], True),
    ]
    for r in main:
        lim = ", ".join(
            f"{m.name} {_fmt(m.value)} ({html.escape(m.limit)})" for m in r.measurements if m.limit
        )
        parts.append(
            _row(
                [
                    html.escape(r.case),
                    r.kind,
                    f"<span class='{r.verdict}'>{r.verdict}</span>",
                    lim,
                    html.escape(r.why),
                ]
            )
        )
    parts.append("</table>")
    if plan.comparisons:
        parts.append(thesis_comparison(plan, results))
    parts.append("<h2>Cases</h2>")
    cases = {c.name: c for c in plan.cases}
    for i, r in enumerate(results):
        if r.controller != plan.controller or i not in series:
            continue
        case = cases.get(r.case.split("#")[0])
        t, cols = series[i]
        if case is None or len(t) == 0:
            continue
        try:
            svg = PLOTS[case.kind](r, case, t, cols)
        except (KeyError, ValueError) as exc:
            svg = f"<p>no plot: {html.escape(str(exc))}</p>"
        parts.append(
            f"<figure id='{html.escape(r.case)}'>{svg}<figcaption>{html.escape(r.case)}: "
            f"<span class='{r.verdict}'>{r.verdict}</span> {html.escape(r.why)} — record "
            f"<code>{html.escape(str(r.run.get('record', '')))}</code></figcaption></figure>"
        )
    parts.append("</body></html>")
    path = out / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
