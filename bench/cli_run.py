"""`bench run PLAN.toml`: run an acceptance plan and give a verdict table (exit 0 iff all pass)."""

from __future__ import annotations

import argparse
import fnmatch
import math
import time
from datetime import datetime
from pathlib import Path
from typing import Any

from bench.errors import CliError

DEFAULT_PLAN = Path(__file__).with_name("plans") / "default.toml"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="run an acceptance plan against a bench and print the verdicts",
        description="Run the plan's cases over Zenoh (a local bench, or the one the plan "
        "names), print a verdict table, write results.json, junit.xml and the runs' records. "
        "Exit code 0 only if every case passed.",
    )
    p.add_argument("plan", nargs="?", default=str(DEFAULT_PLAN), help="the plan (TOML)")
    p.add_argument(
        "--select",
        action="append",
        default=None,
        metavar="GLOB",
        help="only cases whose name matches (repeatable)",
    )
    p.add_argument("--repeat", type=int, default=1, help="run each case N times")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a case parameter in every case that has it (e.g. duration_s=3)",
    )
    p.add_argument("--out", default=None, help="output folder (default reports/<time>)")
    p.add_argument("--controller", default=None, help="override the plan's board controller")
    p.add_argument(
        "--fault",
        default=None,
        metavar="VARIANT",
        help="run the emulated board as a deliberately broken variant",
    )
    p.add_argument(
        "--no-compare", action="store_true", help="skip the plan's comparison controllers"
    )
    p.set_defaults(func=run_plan_cli)


def _override(plan: Any, sets: list[str]) -> Any:
    import dataclasses
    import json

    cases = list(plan.cases)
    for item in sets:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise CliError(f"--set {item!r}: want KEY=VALUE")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        hit = False
        for i, c in enumerate(cases):
            if key in c.params:
                cases[i] = dataclasses.replace(c, params={**c.params, key: value})
                hit = True
        if not hit:
            raise CliError(f"--set {key}: no case of the plan has that parameter")
    return dataclasses.replace(plan, cases=tuple(cases))


def _fmt(v: float) -> str:
    if isinstance(v, float) and math.isinf(v):
        return "never"
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    return f"{v:.4g}"


def run_plan_cli(args: argparse.Namespace) -> int:
    import dataclasses

    from bench.plan import PlanError, load_plan
    from bench.progress import Progress
    from bench.runner import PASS, Collector, run_case, write_results
    from bench.table import format_table

    try:
        plan = load_plan(args.plan)
    except PlanError as exc:
        raise CliError(str(exc)) from None
    if args.controller:
        from bench.dut import CONTROLLERS

        if args.controller not in CONTROLLERS:
            raise CliError(f"--controller {args.controller!r}: known {', '.join(CONTROLLERS)}")
        plan = dataclasses.replace(plan, controller=args.controller)
    if args.fault:
        from bench.dut import VARIANTS

        if args.fault not in VARIANTS:
            raise CliError(f"--fault {args.fault!r}: known {', '.join(VARIANTS)}")
        plan = dataclasses.replace(plan, variant=args.fault)
    if args.set:
        plan = _override(plan, args.set)
    cases = list(plan.cases)
    if args.select:
        cases = [c for c in cases if any(fnmatch.fnmatch(c.name, g) for g in args.select)]
        if not cases:
            raise CliError(f"--select {args.select}: no case matches")
    if args.repeat < 1:
        raise CliError(f"--repeat must be ≥ 1, got {args.repeat}")
    controllers = [plan.controller] + ([] if args.no_compare else list(plan.comparisons))
    out = Path(args.out or Path("reports") / datetime.now().strftime("%Y%m%d-%H%M%S"))
    w0 = time.perf_counter()
    with _Bench(plan, out) as client:
        col = Collector()
        subs = client.subscribe(col.on_batch, col.on_event)
        results = []
        jobs = [(c, ctl, k) for ctl in controllers for c in cases for k in range(args.repeat)]
        bar = Progress(f"plan {plan.name}", len(jobs), "cases")
        for n, (case, ctl, k) in enumerate(jobs):
            bar.update(n, f"{case.name} ({ctl})")
            r = run_case(client, col, case, ctl, plan.clock, plan.variant)
            if args.repeat > 1:
                r.case = f"{case.name}#{k + 1}"
            results.append(r)
        bar.update(len(jobs))
        bar.close()
        for s in subs:
            s.undeclare()
    wall = time.perf_counter() - w0
    write_results(out, plan, results, wall)
    main = [r for r in results if r.controller == plan.controller]
    rows = []
    for r in main:
        limited = [m for m in r.measurements if m.limit]
        detail = ", ".join(f"{m.name} {_fmt(m.value)} ({m.limit})" for m in limited)
        rows.append((r.case, r.verdict, detail if limited else r.why))
    variant = "" if plan.variant == "none" else f", BROKEN VARIANT {plan.variant}"
    print(f"\nplan {plan.name}: board {plan.controller}{variant}, clock {plan.clock}")
    print(format_table(("case", "verdict", "measured (limit)"), rows))
    if len(controllers) > 1:
        print("\ncomparison (same cases, other controllers):")
        by = {(r.case, r.controller): r for r in results}
        crow = []
        for c in cases:
            cells = [c.name]
            for ctl in controllers:
                r = by.get((c.name, ctl))
                if r is None:
                    cells.append("-")
                    continue
                lim = [m for m in r.measurements if m.limit]
                cells.append(f"{r.verdict} " + " ".join(_fmt(m.value) for m in lim))
            crow.append(cells)
        print(format_table(("case", *controllers), crow))
    passed = sum(r.verdict == PASS for r in main)
    print(
        f"\n{passed} of {len(main)} cases passed; results in {out}/ "
        f"(results.json, junit.xml, runs/); {wall:.1f} s"
    )
    return 0 if passed == len(main) else 1


class _Bench:
    """The bench a plan names: a local one started here (on loopback), or a remote one."""

    def __init__(self, plan: Any, out: Path) -> None:
        self.plan, self.out = plan, out
        self.service = self.server = None

    def __enter__(self) -> Any:
        from bench.client import BenchClient
        from bench.zenoh_link import free_tcp_port, open_session

        p = self.plan
        if p.target == "local":
            from bench.service import BenchService, ServiceConfig

            port = free_tcp_port()
            self.server = open_session(listen_port=port)
            self.service = BenchService(
                self.server, ServiceConfig(bench_id=p.bench_id, record_dir=self.out / "runs")
            ).start()
            endpoint = f"tcp/127.0.0.1:{port}"
        else:
            endpoint = p.connect
        self.session = open_session(connect=[endpoint])
        client = BenchClient(self.session, p.bench_id)
        for _ in range(50):
            try:
                client.status()
                break
            except Exception:
                time.sleep(0.1)
        else:
            raise CliError(f"no bench {p.bench_id!r} answers at {endpoint}")
        return client

    def __exit__(self, *exc: object) -> None:
        self.session.close()
        if self.service is not None:
            self.service.close()
            self.server.close()
