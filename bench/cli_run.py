"""`bench run PLAN.toml`: run an acceptance plan and give a verdict table (exit 0 iff all pass)."""

from __future__ import annotations

import argparse
import fnmatch
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import Any

from bench.errors import CliError

DEFAULT_PLAN = Path(__file__).with_name("plans") / "default.toml"
COMPARED_KINDS = ("step", "stabilization")
"""Case kinds the comparison controllers run (what the thesis's Tables 5.3–5.6 cover)."""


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
        "--jobs",
        type=int,
        default=1,
        help="run cases on this many local benches at once (separate processes)",
    )
    p.add_argument(
        "--fault",
        default=None,
        metavar="VARIANT",
        help="run the emulated board as a deliberately broken variant",
    )
    p.add_argument(
        "--no-compare", action="store_true", help="skip the plan's comparison controllers"
    )
    p.add_argument(
        "--zenoh-config",
        metavar="FILE",
        default=None,
        help='a plan with target = "zenoh": reach the bench with this Zenoh config (a lab '
        "bench with TLS or a login and access control: deploy/zenoh/operator*.json5)",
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
    from bench.runner import format_value

    return format_value(v)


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
    # the comparison is with the thesis's tables: steps and stabilization only
    jobs = [
        (c, ctl, k)
        for ctl in controllers
        for c in cases
        if ctl == plan.controller or c.kind in COMPARED_KINDS
        for k in range(args.repeat)
    ]
    if args.jobs < 1:
        raise CliError(f"--jobs must be ≥ 1, got {args.jobs}")
    if args.jobs > 1 and plan.target != "local":
        raise CliError("--jobs > 1 needs local benches (the plan's bench.target is zenoh)")
    results: list[Any] = [None] * len(jobs)
    with _Benches(plan, out, min(args.jobs, len(jobs)), args.zenoh_config) as clients:
        bar = Progress(f"plan {plan.name}", len(jobs), "cases")
        todo = list(enumerate(jobs))
        lock = threading.Lock()
        done = [0]

        def worker(client: Any) -> None:
            col = Collector()
            subs = client.subscribe(col.on_batch, col.on_event)
            try:
                while True:
                    with lock:
                        if not todo:
                            return
                        i, (case, ctl, k) = todo.pop(0)
                        bar.update(done[0], f"{case.name} ({ctl})")
                    r = run_case(client, col, case, ctl, plan.clock, plan.variant)
                    if args.repeat > 1:
                        r.case = f"{case.name}#{k + 1}"
                    if ctl != plan.controller:
                        r.series = None  # only the plan's board is plotted
                    with lock:
                        results[i] = r
                        done[0] += 1
            finally:
                for sub in subs:
                    sub.undeclare()

        threads = [threading.Thread(target=worker, args=(c,), daemon=True) for c in clients]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        bar.update(len(jobs))
        bar.close()
    wall = time.perf_counter() - w0
    write_results(out, plan, results, wall)
    from bench.report import write_report

    series = {i: r.series for i, r in enumerate(results) if getattr(r, "series", None)}
    report = write_report(out, plan, results, series, wall)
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
        f"\n{passed} of {len(main)} cases passed in {wall:.1f} s; report: {report} "
        f"(and results.json, junit.xml, runs/ next to it)"
    )
    return 0 if passed == len(main) else 1


class _Benches:
    """The benches a plan runs on: local ones started here (loopback), or the remote one.

    One local bench runs in this process; with --jobs N, N benches run as `bench serve`
    processes, so that cases run in parallel on the machine's cores."""

    def __init__(self, plan: Any, out: Path, n: int, zenoh_config: str | None = None) -> None:
        self.plan, self.out, self.n = plan, out, n
        self.zenoh_config = zenoh_config
        self.services: list[Any] = []
        self.procs: list[Any] = []
        self.sessions: list[Any] = []

    def __enter__(self) -> list[Any]:
        import subprocess
        import sys

        from bench.client import BenchClient
        from bench.zenoh_link import free_tcp_port, open_session

        p = self.plan
        ids, endpoints = [], []
        if p.target != "local":
            ids, endpoints = [p.bench_id], [p.connect]
        elif self.n == 1:
            from bench.service import BenchService, ServiceConfig

            port = free_tcp_port()
            server = open_session(listen_port=port)
            self.sessions.append(server)
            fog = None
            if p.fog_config is not None:
                from bench.fog_config import load_fog_config

                fog = load_fog_config(p.fog_config)
            config = ServiceConfig(bench_id=p.bench_id, record_dir=self.out / "runs", fog=fog)
            self.services.append(BenchService(server, config).start())
            ids, endpoints = [p.bench_id], [f"tcp/127.0.0.1:{port}"]
        else:
            for k in range(self.n):
                port = free_tcp_port()
                bench_id = f"{p.bench_id}-{k + 1}"
                self.procs.append(
                    subprocess.Popen(
                        [
                            sys.executable,
                            "-m",
                            "bench.cli",
                            "serve",
                            "--bench-id",
                            bench_id,
                            "--port",
                            str(port),
                            "--record-dir",
                            str(self.out / "runs"),
                            *(["--fog-config", str(p.fog_config)] if p.fog_config else []),
                        ],
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.PIPE,
                        text=True,
                    )
                )
                ids.append(bench_id)
                endpoints.append(f"tcp/127.0.0.1:{port}")
        clients = []
        for bench_id, endpoint in zip(ids, endpoints, strict=True):
            if self.zenoh_config is not None and p.target != "local":
                session = open_session(config_file=self.zenoh_config)
            else:
                session = open_session(connect=[endpoint])
            self.sessions.insert(0, session)
            client = BenchClient(session, bench_id)
            for _ in range(100):
                try:
                    client.status()
                    break
                except Exception:
                    time.sleep(0.1)
            else:
                self.__exit__()
                raise CliError(f"no bench {bench_id!r} answers at {endpoint}")
            clients.append(client)
        return clients

    def __exit__(self, *exc: object) -> None:
        for service in self.services:
            service.close()
        for session in self.sessions:
            session.close()
        for proc in self.procs:
            proc.terminate()
        for proc in self.procs:
            try:
                proc.wait(timeout=30)
            except Exception:
                proc.kill()
