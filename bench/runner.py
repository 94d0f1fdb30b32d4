"""The acceptance runner: a plan's cases run over Zenoh against a bench, measured and judged.

The runner is a Zenoh client of the bench (`bench.client`), local or on another host. For each
case it starts a scenario, collects the run's telemetry between its start and end events,
computes the case's measurements (`bench.metrics`), checks them against the plan's limits, and
checks the bench's own health (a lockstep tick the board missed, a real-time run that broke its
timing budget): a broken run gets INVALID, never a pass or a fail.
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.metrics import frequency as freq
from bench.metrics import stabilization as stab
from bench.metrics import step as stepm
from bench.plan import Case, Plan

PASS, FAIL, INVALID = "PASS", "FAIL", "INVALID"


def format_value(v: float, missing: str = "nan") -> str:
    """A measurement for a table: 4 significant digits, "never" for an event that did not
    happen (inf), `missing` for one that could not be measured (nan)."""
    if isinstance(v, float) and math.isinf(v):
        return "never"
    if isinstance(v, float) and math.isnan(v):
        return missing
    return f"{v:.4g}"


_PLOTTED = {"joint", "los", "torque_applied", "drive", "base"}


@dataclass
class Measured:
    name: str
    value: float
    limit: str
    passed: bool


@dataclass
class CaseResult:
    case: str
    kind: str
    controller: str
    verdict: str
    measurements: list[Measured] = field(default_factory=list)
    why: str = ""
    run: dict[str, Any] = field(default_factory=dict)
    simulated_s: float = 0.0
    wall_s: float = 0.0


class Collector:
    """Telemetry and events of the run in progress (fed from Zenoh's threads)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.run_id: str | None = None
        self.collecting = False
        self.ended = threading.Event()
        self.t: list[float] = []
        self.cols: dict[str, list[float]] = {}
        self.batches: list[Any] = []

    def arm(self) -> None:
        """Start collecting for the next run. The bench runs one scenario at a time and the
        previous run's telemetry has all arrived, so whatever comes now is the next run's."""
        with self.lock:
            self.run_id, self.collecting = None, True
            self.ended.clear()
            self.batches = []

    def on_event(self, ev: Any) -> None:
        with self.lock:
            if ev.kind == "scenario.end" and ev.data.get("run_id") == self.run_id:
                self.ended.set()

    def on_batch(self, b: Any) -> None:
        with self.lock:
            if self.collecting:
                self.batches.append(b)

    def series(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        with self.lock:
            batches = sorted(self.batches, key=lambda b: b.seq)
        t = np.array([x for b in batches for x in b.t])
        names = {n for b in batches for n in b.channels}
        cols = {
            n: np.array([x for b in batches for x in b.channels.get(n, [math.nan] * len(b))])
            for n in names
        }
        return t, cols

    def samples(self) -> int:
        with self.lock:
            return sum(len(b.t) for b in self.batches)


def scenario_for(case: Case, controller: str, clock: str, variant: str = "none") -> dict[str, Any]:
    """The `control/run` params of a case."""
    p = case.params
    base: dict[str, Any] = {
        "name": case.name,
        "controller": controller,
        "clock": clock,
        "variant": variant,
        "wait_for_telemetry_s": 5.0,
    }
    if case.kind == "step":
        return {
            **base,
            "profile": "still",
            "mode": "step",
            "axis": p["axis"],
            "setpoint_rad": p["amplitude_rad"],
            "duration_s": p["duration_s"],
        }
    if case.kind == "stabilization":
        return {**base, "profile": p["profile"], "mode": "hold", "duration_s": p["duration_s"]}
    if case.kind == "frequency_response":
        sweep = {k: p[k] for k in ("axis", "amplitude_rad", "f0_hz", "f1_hz")}
        return {
            **base,
            "profile": "still",
            "mode": "follow",
            "duration_s": p["duration_s"],
            "los_sweep": sweep,
        }
    fault = dict(p["fault"])
    out = {
        **base,
        "profile": p["profile"],
        "mode": "hold",
        "duration_s": p["duration_s"],
        "faults": [fault],
    }
    if p.get("rearm_at_s") is not None:
        out["rearm_at_s"] = p["rearm_at_s"]
    return out


FAULT_STATE, RUNNING_STATE = 4.0, 3.0
"""`board.state` values (protocols.board_messages.BoardState FAULT, RUNNING)."""


def measure(
    case: Case, t: np.ndarray, cols: dict[str, np.ndarray], run: dict[str, Any]
) -> dict[str, float]:
    """The case's measurements from its run's telemetry (`t` in s of the run's clock)."""
    t_mode = float(run.get("t_mode_s", 0.0))
    p = case.params
    if case.kind == "step":
        keep = t >= t_mode
        tt, y = t[keep] - t_mode, cols[f"joint.{p['axis']}.angle"][keep]
        target = p["amplitude_rad"]
        y0 = float(y[0])
        return {
            "rise_time_s": stepm.rise_time(tt, y, target, y0),
            "settling_time_s": stepm.settling_time(tt, y, target, y0, 0.05),
            "settling_time_2pct_s": stepm.settling_time(tt, y, target, y0, 0.02),
            "overshoot_pct": stepm.overshoot_pct(tt, y, target, y0),
            "steady_state_error_rad": stepm.steady_state_error(tt, y, target),
        }
    if case.kind == "stabilization":
        out: dict[str, float] = {}
        start = t_mode + p["window_start_s"]
        for axis, base_name in (("pitch", "base.pitch"), ("yaw", "base.yaw")):
            tw, e, b = stab.window(
                t, cols[f"los.err_{axis}"], cols[base_name], start_s=start, length_s=p["window_s"]
            )
            out[f"los_pp_{axis}_urad"] = stab.peak_to_peak(e) * 1e6
            out[f"los_rms_{axis}_urad"] = stab.rms(e) * 1e6
            out[f"los_max_{axis}_urad"] = stab.max_abs(e) * 1e6
            out[f"los_iae_{axis}_urad_s"] = stab.integral_abs(tw, e) * 1e6
            out[f"rejection_{axis}_db"] = stab.rejection_db(b, e)
        return out
    if case.kind == "frequency_response":
        f, resp = response_of(case, t, cols, run)
        gm, pm = freq.margins(f, resp)
        return {
            "bandwidth_hz": freq.bandwidth_hz(f, resp),
            "peak_db": freq.peak_db(resp),
            "phase_margin_deg": pm,
            "gain_margin_db": gm,
        }
    t_fault = t_mode + float(p["fault"].get("at_s", 0.0))
    after = t >= t_fault
    tq = np.stack([cols[f"torque_applied.{j}"] for j in ("oa", "oe", "ie", "ia")], axis=1)
    st = np.stack([cols[f"drive.{j}.state"] for j in ("oa", "oe", "ie", "ia")], axis=1)
    zero = after & np.all(tq == 0.0, axis=1)
    idle = after & np.all(st == 1.0, axis=1)
    los = np.maximum(np.abs(cols["los.err_pitch"]), np.abs(cols["los.err_yaw"]))
    state = cols.get("board.state", np.full(len(t), np.nan))
    faulted = after & (state == FAULT_STATE)
    recovered = math.nan
    fault_s = float(p["fault"].get("duration_s", 0.0))
    t_back = None
    if p.get("rearm_at_s") is not None:
        t_back = t_mode + float(p["rearm_at_s"])  # from the REARM
    elif fault_s > 0:
        t_back = t_fault + fault_s  # from the fault's end: a board that recovers by itself
    if t_back is not None:
        back = (t >= t_back) & (state == RUNNING_STATE) & np.all(st == 8.0, axis=1)
        recovered = (float(t[np.argmax(back)]) - t_back) * 1e3 if back.any() else math.inf
    return {
        "torques_zero_ms": (float(t[np.argmax(zero)]) - t_fault) * 1e3 if zero.any() else math.inf,
        "drives_idle_ms": (float(t[np.argmax(idle)]) - t_fault) * 1e3 if idle.any() else math.inf,
        "fault_reported_ms": (
            (float(t[np.argmax(faulted)]) - t_fault) * 1e3 if faulted.any() else math.inf
        ),
        "board_faulted": float(faulted.any()),
        "recovered_ms": recovered,
        "los_max_urad_during": float(np.max(los[after])) * 1e6 if after.any() else math.nan,
    }


def board_failure(case: Case, run: dict[str, Any]) -> str:
    """What the board did wrong regardless of the measurements ('' if nothing): a board that
    never arms, or that misses the lockstep bound, fails (it is the board's fault, not the
    bench's). In a fault-reaction case, missing ticks after the fault are the reaction."""
    if not run.get("armed", False):
        return "the board never armed: no heartbeats in closed loop, or silent"
    if run.get("late_ticks", 0) and case.kind != "fault_reaction":
        return f"the board missed the lockstep bound on {run['late_ticks']} ticks"
    return ""


def response_of(case: Case, t: np.ndarray, cols: dict[str, np.ndarray], run: dict[str, Any]):
    """(f [Hz], T(f)) of a frequency-response case: LOS command to LOS, inertial frame."""
    t_mode = float(run.get("t_mode_s", 0.0))
    axis = case.params["axis"]
    keep = t >= t_mode
    fs = 1.0 / float(np.median(np.diff(t)))
    u, y = cols[f"los.cmd_{axis}"][keep], cols[f"los.err_{axis}"][keep]
    return freq.closed_loop_response(
        u, y - np.mean(y), fs, case.params["f0_hz"], case.params["f1_hz"]
    )


def health(run: dict[str, Any], samples: int) -> str:
    """Why the bench cannot judge the run ('' if it can)."""
    if run.get("outcome") != "completed":
        return f"run {run.get('outcome')}: {run.get('error', '')}".strip()
    if run.get("clock") == "realtime" and not run.get("timing_valid", True):
        return f"timing budget broken: {run.get('timing_invalid_why')}"
    if samples != run.get("telemetry_samples"):
        return f"telemetry incomplete: {samples} of {run.get('telemetry_samples')} samples"
    if run.get("telemetry_batches_dropped", 0):
        return f"{run['telemetry_batches_dropped']} telemetry batches dropped"
    return ""


def run_case(
    client: Any,
    col: Collector,
    case: Case,
    controller: str,
    clock: str,
    variant: str = "none",
    timeout_s: float = 600.0,
) -> CaseResult:
    w0 = time.perf_counter()
    col.arm()
    from bench.client import BenchUnreachableError

    try:
        rep = client.run(**scenario_for(case, controller, clock, variant))
    except BenchUnreachableError as exc:
        return CaseResult(
            case.name,
            case.kind,
            controller,
            INVALID,
            why=f"{exc}: the bench is gone, or this client may not control it (access control)",
            wall_s=time.perf_counter() - w0,
        )
    if not rep.ok:
        return CaseResult(
            case.name,
            case.kind,
            controller,
            INVALID,
            why=rep.message,
            wall_s=time.perf_counter() - w0,
        )
    run_id = rep.data["run_id"]
    with col.lock:
        col.run_id = run_id
    try:
        result = client.wait_result(run_id, timeout_s)
    except (BenchUnreachableError, TimeoutError) as exc:
        return CaseResult(
            case.name,
            case.kind,
            controller,
            INVALID,
            why=f"run {run_id} lost: {exc}",
            wall_s=time.perf_counter() - w0,
        )
    col.ended.wait(10.0)
    deadline = time.monotonic() + 10.0
    while col.samples() < result.get("telemetry_samples", 0) and time.monotonic() < deadline:
        time.sleep(0.02)
    t, cols = col.series()
    series = (t, {k: v for k, v in cols.items() if k.split(".")[0] in _PLOTTED})
    res = CaseResult(
        case.name,
        case.kind,
        controller,
        INVALID,
        run=result,
        simulated_s=float(result.get("simulated_s", 0.0)),
    )
    why = health(result, col.samples())
    bad = "" if why else board_failure(case, result)
    if why:
        res.why = why
    elif bad:
        res.verdict, res.why = FAIL, bad
    else:
        try:
            values = measure(case, t, cols, result)
        except (KeyError, ValueError) as exc:
            res.why = f"cannot measure: {exc}"
        else:
            for lim in case.limits:
                v = values[lim.measurement]
                res.measurements.append(Measured(lim.measurement, v, str(lim), lim.check(v)))
            for name, v in values.items():
                if name not in {m.name for m in res.measurements}:
                    res.measurements.append(Measured(name, v, "", True))
            failed = [m for m in res.measurements if m.limit and not m.passed]
            res.verdict = FAIL if failed else PASS
            res.why = "; ".join(f"{m.name} = {m.value:.4g} (limit {m.limit})" for m in failed)
    res.wall_s = time.perf_counter() - w0
    res.series = series  # type: ignore[attr-defined]  # for the report, not in results.json
    return res


def write_results(out: Path, plan: Plan, results: list[CaseResult], wall_s: float) -> None:
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "plan": plan.name,
        "file": str(plan.path),
        "passed": all(r.verdict == PASS for r in results if r.controller == plan.controller),
        "simulated_s": sum(r.simulated_s for r in results),
        "wall_s": wall_s,
        "cases": [asdict(r) for r in results],
    }
    (out / "results.json").write_text(json.dumps(doc, indent=2, default=_json_default) + "\n")
    _junit(out / "junit.xml", plan, [r for r in results if r.controller == plan.controller])


def _json_default(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, np.floating | np.integer):
        return x.item()
    return str(x)


def _junit(path: Path, plan: Plan, results: list[CaseResult]) -> None:
    from xml.etree import ElementTree as ET

    suite = ET.Element(
        "testsuite",
        name=plan.name,
        tests=str(len(results)),
        failures=str(sum(r.verdict == FAIL for r in results)),
        errors=str(sum(r.verdict == INVALID for r in results)),
        time=f"{sum(r.wall_s for r in results):.3f}",
    )
    for r in results:
        tc = ET.SubElement(
            suite,
            "testcase",
            classname=f"{plan.name}.{r.kind}",
            name=r.case,
            time=f"{r.wall_s:.3f}",
        )
        if r.verdict == FAIL:
            ET.SubElement(tc, "failure", message=r.why).text = r.why
        elif r.verdict == INVALID:
            ET.SubElement(tc, "error", message=r.why).text = r.why
        props = ET.SubElement(tc, "properties")
        for m in r.measurements:
            ET.SubElement(props, "property", name=m.name, value=f"{m.value:.6g}")
    ET.ElementTree(suite).write(path, encoding="utf-8", xml_declaration=True)
