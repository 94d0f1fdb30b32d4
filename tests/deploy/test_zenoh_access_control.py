"""The lab Zenoh configs of deploy/zenoh/ in force: a real bench service on a session opened from
bench-usrpwd.json5 (or bench-tls.json5) on a free loopback port, clients from operator*.json5 and
viewer*.json5. The operator runs, aborts and gets replies; the viewer reads status, liveliness,
telemetry and events, but its control queries (run, abort, fault, result) get no reply and
change nothing; it cannot publish into the bench's key space nor pose as the bench's control
queryable. A wrong password, an unknown user or a certificate from another CA cannot connect;
a session without credentials is never let in."""

from __future__ import annotations

import contextlib
import functools
import shutil
import subprocess
import threading
import time
from pathlib import Path

import pytest

from bench.client import BenchClient, BenchUnreachableError, alive_benches, all_statuses
from bench.errors import CliError
from bench.service import BenchService, ServiceConfig
from bench.zenoh_link import free_tcp_port, open_session
from protocols.keyspace import KeySpace
from protocols.telemetry import ControlReply, ControlRequest, Event, TelemetryBatch, decode, encode

DEPLOY = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"
BENCH = "acl-test"
KEYS = KeySpace(BENCH)
PASSWORDS = {"operator": "op-Secret-1", "viewer": "view-Secret-2"}


def _copy(name: str, dst: Path, subs: dict[str, str]) -> Path:
    """A copy of deploy/zenoh/<name> with each `old` replaced by `new` (each must be there)."""
    text = (DEPLOY / name).read_text()
    for old, new in subs.items():
        assert old in text, f"{old!r} is not in {name}"
        text = text.replace(old, new)
    out = dst / name
    out.write_text(text)
    return out


def _serve(stack: contextlib.ExitStack, tmp: Path, config_name: str, subs: dict[str, str]):
    """A bench service on a session from a copy of `config_name`, listening on a free port;
    `stack` closes both (a session left open keeps the test process from exiting)."""
    scheme = "tls" if "tls" in config_name else "tcp"
    for attempt in range(3):
        port = free_tcp_port()
        listen = {f"{scheme}/0.0.0.0:7447": f"{scheme}/127.0.0.1:{port}"}
        config = _copy(config_name, tmp, {**listen, **subs})
        try:
            session = open_session(config_file=config)
            break
        except CliError:  # another process took the port in between
            if attempt == 2:
                raise
    stack.callback(session.close)
    service = BenchService(session, ServiceConfig(bench_id=BENCH, record_dir=tmp / "runs"))
    stack.callback(service.close)
    service.start()
    return service, port


def _client(stack: contextlib.ExitStack, config: Path):
    session = open_session(config_file=config)
    stack.callback(session.close)
    return session


def _get_all(session, key: str, payload: bytes | None = None, timeout: float = 3.0):
    """Every reply to a query, and how long the query took to finish."""
    t0 = time.monotonic()
    replies = list(session.get(key, payload=payload, timeout=timeout))
    return replies, time.monotonic() - t0


def _wait(cond, timeout_s: float = 10.0) -> bool:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            return False
        time.sleep(0.02)
    return True


class Watcher:
    """Counts the telemetry samples and events a client receives."""

    def __init__(self, client: BenchClient) -> None:
        self.samples, self.batches, self.events = 0, 0, []
        self._lock = threading.Lock()
        self.subs = client.subscribe(on_batch=self._batch, on_event=self._event)

    def _batch(self, b: TelemetryBatch) -> None:
        with self._lock:
            self.samples += len(b.t)
            self.batches += 1

    def _event(self, e: Event) -> None:
        with self._lock:
            self.events.append(e)

    def kinds(self) -> list[str]:
        with self._lock:
            return [e.kind for e in self.events]


# --- user/password ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def usrpwd(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("acl")
    users = tmp / "users.txt"
    users.write_text("".join(f"{u}:{p}\n" for u, p in PASSWORDS.items()))

    def client_config(port: int, name: str, password: str, user: str | None = None) -> Path:
        subs = {
            "tcp/bench-host:7447": f"tcp/127.0.0.1:{port}",
            'password: "CHANGE-ME"': f'password: "{password}"',
        }
        if user is not None:
            subs[f'user: "{name.removesuffix(".json5")}"'] = f'user: "{user}"'
        d = tmp / f"{name}-{password}-{user}"
        d.mkdir(exist_ok=True)
        return _copy(name, d, subs)

    with contextlib.ExitStack() as stack:
        service, port = _serve(
            stack, tmp, "bench-usrpwd.json5", {"/etc/losbench/zenoh/users.txt": str(users)}
        )
        sessions = {
            who: _client(stack, client_config(port, f"{who}.json5", PASSWORDS[who]))
            for who in PASSWORDS
        }
        yield service, sessions, port, functools.partial(client_config, port)


def test_operator_controls_the_bench_and_the_viewer_only_watches(usrpwd) -> None:
    service, sessions, _, _ = usrpwd
    operator = BenchClient(sessions["operator"], BENCH, timeout_s=5.0)
    viewer = BenchClient(sessions["viewer"], BENCH, timeout_s=5.0)
    watch = Watcher(viewer)
    assert viewer.status().state == "idle" and operator.status().state == "idle"
    assert [s.bench_id for s in all_statuses(sessions["viewer"])] == [BENCH]
    assert alive_benches(sessions["viewer"]) == [BENCH]

    # the viewer cannot start a run: no reply at all (the bench never saw the query), at once
    t0 = time.monotonic()
    with pytest.raises(BenchUnreachableError, match="no bench 'acl-test' answered"):
        viewer.run(profile="still", duration_s=30.0, client="viewer")
    assert time.monotonic() - t0 < 1.0, "refused at once, not after the 5 s query timeout"
    assert operator.status().state == "idle" and service.state == "idle"

    rep = operator.run(profile="still", duration_s=30.0, client="operator")
    assert rep.ok, rep.message
    run_id = rep.data["run_id"]
    assert _wait(lambda: watch.batches > 0), "the viewer receives the run's telemetry"
    assert "scenario.start" in watch.kinds()

    # with the run_id in hand the viewer still cannot abort it, inject a fault nor read it
    for verb, params in (
        ("abort", {"run_id": run_id}),
        ("fault", {"run_id": run_id, "kind": "gyro.silence", "duration_s": 0.2}),
        ("result", {"run_id": run_id}),
    ):
        with pytest.raises(BenchUnreachableError):
            viewer.control(verb, **params)
    st = viewer.status()
    assert st.state == "running" and st.scenario == "hold-still" and st.sim_time > 0

    assert operator.control("abort", run_id=run_id).ok
    res = operator.wait_result(run_id, timeout_s=30.0)
    assert res["outcome"] == "aborted", res
    assert _wait(lambda: "scenario.end" in watch.kinds())
    assert not any(k.startswith("fault.") for k in watch.kinds()), "no fault was injected"
    assert _wait(lambda: watch.samples == res["telemetry_samples"], 5.0), (
        watch.samples,
        res["telemetry_samples"],
    )
    assert res["telemetry_samples"] > 0
    for s in watch.subs:
        s.undeclare()


def test_the_viewer_cannot_pose_as_the_bench_nor_publish_into_its_key_space(usrpwd) -> None:
    _, sessions, _, _ = usrpwd
    op, vw = sessions["operator"], sessions["viewer"]
    got: list[bytes] = []
    sub = op.declare_subscriber(KEYS.telemetry, lambda s: got.append(s.payload.to_bytes()))
    fake = vw.declare_queryable(KEYS.control("result"), lambda q: q.reply(q.key_expr, b"fake"))
    time.sleep(0.3)
    vw.put(KEYS.telemetry, b"fake telemetry")
    vw.put(KEYS.events, b"fake event")
    req = ControlRequest("result", "r-1", {"run_id": "0123456789ab"})
    replies, _ = _get_all(op, KEYS.control("result"), encode(req))
    assert len(replies) == 1 and replies[0].ok is not None, "only the bench answers"
    rep = decode(replies[0].ok.payload.to_bytes(), ControlReply)
    assert not rep.ok and "no run '0123456789ab'" in rep.message
    time.sleep(0.3)
    assert got == [], "the viewer's puts did not get past the bench"
    fake.undeclare()
    sub.undeclare()


def test_wildcard_queries_get_nothing_past_the_rules(usrpwd) -> None:
    _, sessions, _, _ = usrpwd
    # `losbench/**` is wider than any allowed key expression: denied, even to the operator
    for who in ("operator", "viewer"):
        replies, took = _get_all(sessions[who], KEYS.all)
        assert replies == [] and took < 1.0


@pytest.mark.parametrize(
    ("who", "password", "user"),
    [("viewer", "wrong", None), ("operator", "wrong", None), ("viewer", "x", "mallory")],
    ids=["viewer-wrong-password", "operator-wrong-password", "unknown-user"],
)
def test_a_client_without_valid_credentials_cannot_connect(usrpwd, who, password, user) -> None:
    _, _, _, client_config = usrpwd
    config = client_config(f"{who}.json5", password, user)
    t0 = time.monotonic()
    with pytest.raises(CliError, match=r"cannot open a Zenoh session .*Unable to connect"):
        open_session(config_file=config)
    assert time.monotonic() - t0 < 3.0


def test_the_default_loopback_client_sees_nothing_of_a_hardened_bench(usrpwd) -> None:
    # what `bench status --connect tcp/...` opens: a peer session without credentials, which
    # opens (peers retry in the background) but is never let in
    _, _, port, _ = usrpwd
    session = open_session(connect=[f"tcp/127.0.0.1:{port}"])
    try:
        assert all_statuses(session, timeout_s=0.5) == []
        assert alive_benches(session, timeout_s=0.5) == []
        with pytest.raises(BenchUnreachableError):
            BenchClient(session, BENCH, timeout_s=0.5).status()
    finally:
        session.close()


# --- mutual TLS -----------------------------------------------------------------------------


def _certs(pki: Path, *cmds: list[str]) -> None:
    for cmd in cmds:
        subprocess.run(
            ["sh", str(DEPLOY / "make-certs.sh"), cmd[0], str(pki), *cmd[1:]],
            check=True,
            capture_output=True,
            timeout=30,
        )


@pytest.mark.skipif(shutil.which("openssl") is None, reason="the openssl CLI is not installed")
def test_mtls_operator_by_certificate_name_viewer_reads_other_ca_refused(tmp_path) -> None:
    pki, rogue = tmp_path / "pki", tmp_path / "rogue"
    _certs(
        pki,
        ["ca"],
        ["bench", "DNS:localhost,IP:127.0.0.1"],
        ["client", "operator"],
        ["client", "viewer"],
    )
    # a certificate with the operator's name, from a CA the bench does not trust
    _certs(rogue, ["ca"], ["client", "operator"])
    with contextlib.ExitStack() as stack:
        service, port = _serve(
            stack, tmp_path, "bench-tls.json5", {"/etc/losbench/zenoh/pki": str(pki)}
        )

        def client(name: str, pki_dir: Path, subdir: str):
            d = tmp_path / subdir
            d.mkdir()
            subs = {
                "tls/bench-host:7447": f"tls/localhost:{port}",
                "/etc/losbench/zenoh/pki": str(pki_dir),
            }
            return _client(stack, _copy(name, d, subs))

        op = client("operator-tls.json5", pki, "op")
        vw = client("viewer-tls.json5", pki, "vw")
        events: list[Event] = []
        sub = vw.declare_subscriber(
            KEYS.events, lambda s: events.append(decode(s.payload.to_bytes(), Event))
        )
        time.sleep(0.3)
        req = encode(ControlRequest("result", "r-2", {"run_id": "0123456789ab"}))
        replies, _ = _get_all(op, KEYS.control("result"), req)
        assert len(replies) == 1 and replies[0].ok is not None
        assert not decode(replies[0].ok.payload.to_bytes(), ControlReply).ok
        replies, took = _get_all(vw, KEYS.control("result"), req)
        assert replies == [] and took < 1.0, "the viewer's control query is dropped"
        replies, _ = _get_all(vw, KEYS.status)
        assert len(replies) == 1 and replies[0].ok is not None
        service.event("acl.probe", 0.0, "hello viewers")
        assert _wait(lambda: [e.kind for e in events] == ["acl.probe"], 5.0)
        sub.undeclare()
        with pytest.raises(CliError, match="Unable to connect"):
            client("operator-tls.json5", rogue, "rogue-client")


RUN_PLAN = """\
[plan]
name = "locked"

[bench]
target = "zenoh"
bench_id = "acl-test"

[[cases]]
name = "gyro-dropout"
kind = "fault_reaction"
fault = { kind = "gyro.silence", at_s = 0.3, duration_s = 0.2 }
limits = { torques_zero_ms = "<= 10" }
"""


def test_bench_run_drives_a_locked_down_bench_only_as_an_operator(usrpwd, tmp_path, capsys):
    from bench.cli import main

    _, _, _, client_config = usrpwd
    plan = tmp_path / "plan.toml"
    plan.write_text(RUN_PLAN)
    operator = client_config("operator.json5", PASSWORDS["operator"])
    code = main(["run", str(plan), "--zenoh-config", str(operator), "--out", str(tmp_path / "a")])
    out = capsys.readouterr()
    assert code == 0, out.out + out.err
    assert "1 of 1 cases passed" in out.out
    viewer = client_config("viewer.json5", PASSWORDS["viewer"])
    code = main(["run", str(plan), "--zenoh-config", str(viewer), "--out", str(tmp_path / "b")])
    out = capsys.readouterr()
    assert code != 0 and "Traceback" not in out.err
    assert "may not control it" in out.out
