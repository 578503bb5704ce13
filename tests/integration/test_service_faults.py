"""The service under faults an operator meets: the OOM killer, a stop with runs running, hostile bodies.

Each test runs a real ``platoon serve`` on loopback, on SQLite and on
PostgreSQL (the ``database_url`` fixture), and asserts what must hold on a
slow machine too: which runs end how, how many times, which processes live.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import psutil
import pytest
import sqlalchemy as sa

from platoon.scenario.load import read_source
from services.launch import free_port, serving
from services.worker import WORKER_NICENESS
from tests.integration.test_service import SHORT, wait_final

pytestmark = [pytest.mark.service, pytest.mark.slow]

LONG = {"builtin": "hu2020-platoon-pf", "set": {"duration": 400.0}, "plots": False}
# [s] whether a worker does something at all (ends when orphaned, steps on), not how fast: idle, orphans are
# gone within 0.3 s; with six busy loops beside them on two cores, up to 1.3 s, most of it the kernel tearing
# down a niced process.
LIVENESS_S = 30.0
CPU_BOUND_S = 5.0  # [s] of the API's CPU time for a refusal: a linear pass takes milliseconds
KEY = {"X-API-Key": "k3y"}


@pytest.fixture(scope="module")
def svc_any(tmp_path_factory, module_database_url):
    """One service for the tests that only send requests."""
    with start(tmp_path_factory.mktemp("svc"), module_database_url, workers=1) as url:
        yield url


def start(data: Path, database_url: str, workers: int = 2, grace_s: float = 30.0, **kw):
    env = {"PLATOON_DATABASE_URL": database_url, "PLATOON_SHUTDOWN_GRACE_S": str(grace_s)}
    return serving(data, workers, env=env, **kw)


def rows(database_url: str) -> dict[str, dict]:
    """Every run's status, attempts and worker as the database holds them."""
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as conn:
            got = conn.execute(sa.text("select id, status, attempts, worker_pid from runs")).mappings().all()
    finally:
        engine.dispose()
    return {r["id"]: dict(r) for r in got}


def worker_pids(database_url: str) -> list[int]:
    """The worker processes the service recorded."""
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as conn:
            return list(conn.execute(sa.text("select pid from workers")).scalars())
    finally:
        engine.dispose()


def running(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie waiting for a reaper is not)."""
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def wait_progress(c: httpx.Client, run_id: str, timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while c.get(f"/v1/runs/{run_id}").json()["progress"] <= 0.0:
        assert time.monotonic() < deadline, f"run {run_id} never started stepping"
        time.sleep(0.1)


def agree_with_folders(data: Path, final: dict[str, dict]) -> None:
    """A run folder exists exactly for the runs with an outcome, and says the same outcome; a run cancelled
    while it ran may keep what it computed, cancelled too."""
    for run_id, row in final.items():
        metrics = data / "runs" / run_id / "metrics.json"
        if row["status"] in ("succeeded", "diverged", "unsafe"):
            assert json.loads(metrics.read_text())["status"] == row["status"], run_id
        elif row["status"] == "cancelled" and metrics.exists():
            assert json.loads(metrics.read_text())["status"] == "cancelled", run_id
        else:
            assert not metrics.exists(), f"{run_id} is {row['status']} but has a metrics.json"


def test_killing_the_api_process_ends_its_workers_and_a_restart_settles_every_run(tmp_path, database_url):
    with start(tmp_path, database_url) as url, httpx.Client(base_url=url, timeout=10) as c:
        long_ids = [c.post("/v1/runs", json=LONG).json()["id"] for _ in range(2)]
        for rid in long_ids:
            wait_progress(c, rid)
        queued = [c.post("/v1/runs", json=SHORT).json()["id"] for _ in range(4)]
        workers = worker_pids(database_url)
        assert len(workers) == 2 and set(workers) <= {p.pid for p in psutil.Process(url.process.pid).children()}
        # The API keeps its CPU: the simulations run niced, relative to the service (a niced CI runner, say).
        niced = min(psutil.Process(url.process.pid).nice() + WORKER_NICENESS, 19)
        assert [psutil.Process(pid).nice() for pid in workers] == [niced] * 2
        url.process.kill()  # what the OOM killer does
        url.process.wait()
        deadline = time.monotonic() + LIVENESS_S
        while any(running(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not [pid for pid in workers if running(pid)], f"workers outlived their service by {LIVENESS_S} s"
        # Their runs went back to the queue: nothing was claimed by an orphan, nothing is left running.
        left = rows(database_url)
        assert {left[r]["status"] for r in long_ids} == {"queued"}
        assert all(left[r]["status"] == "queued" and left[r]["attempts"] == 0 for r in queued)
    with start(tmp_path, database_url) as url, httpx.Client(base_url=url, timeout=10) as c:
        for rid in long_ids:
            c.post(f"/v1/runs/{rid}/cancel")
        finals = {rid: wait_final(c, rid, timeout=300) for rid in queued}
        assert all(f["status"] == "succeeded" and f["attempts"] == 1 for f in finals.values())
    final = rows(database_url)
    assert all(final[r]["status"] == "cancelled" for r in long_ids)
    agree_with_folders(tmp_path, final)


def test_a_restart_ends_the_workers_of_a_service_that_died_before_it_settles_their_runs(tmp_path, database_url):
    """A worker that cannot see its parent die (stopped, so its watch cannot run) is ended by the next start."""
    with start(tmp_path, database_url, workers=1) as url, httpx.Client(base_url=url, timeout=10) as c:
        rid = c.post("/v1/runs", json=LONG).json()["id"]
        wait_progress(c, rid)
        (pid,) = worker_pids(database_url)
        worker = psutil.Process(pid)
        worker.suspend()
        url.process.kill()
        url.process.wait()
        time.sleep(1.0)
        assert running(worker.pid)
    try:
        with start(tmp_path, database_url, workers=1) as url, httpx.Client(base_url=url, timeout=10) as c:
            assert not running(worker.pid)
            settled = c.get(f"/v1/runs/{rid}").json()
            # Its run had stepped: failed with the reason, not run again behind the user's back.
            assert settled["status"] == "failed" and "stopped during the run" in settled["error"]
    finally:
        if running(worker.pid):
            worker.kill()
    agree_with_folders(tmp_path, rows(database_url))


def test_sigterm_lets_running_runs_finish_within_the_grace_period_and_requeues_the_rest(tmp_path, database_url):
    grace_s = 8.0
    with start(tmp_path, database_url, grace_s=grace_s) as url, httpx.Client(base_url=url, timeout=10) as c:
        long_id = c.post("/v1/runs", json=LONG).json()["id"]
        wait_progress(c, long_id)
        short_id = c.post("/v1/runs", json={**SHORT, "set": {"duration": 4.0}}).json()["id"]
        wait_progress(c, short_id)
        waiting = [c.post("/v1/runs", json=SHORT).json()["id"] for _ in range(3)]
        t0 = time.monotonic()
        url.process.send_signal(signal.SIGTERM)
        url.process.wait(timeout=grace_s + 30)
        took = time.monotonic() - t0
        assert url.process.returncode in (0, -signal.SIGTERM)  # uvicorn re-raises the signal once it has stopped
    final = rows(database_url)
    assert not [r for r, row in final.items() if row["status"] == "running"]
    # The long run could not finish in the grace period: back in the queue with its attempt counted.
    assert final[long_id]["status"] == "queued" and final[long_id]["attempts"] == 1
    assert took >= grace_s * 0.9
    # The short one finished (or, on a machine too slow for it, waits in the queue); none failed.
    assert final[short_id]["status"] in ("succeeded", "queued")
    assert {final[r]["status"] for r in waiting} <= {"queued", "succeeded"}
    agree_with_folders(tmp_path, final)
    with start(tmp_path, database_url) as url, httpx.Client(base_url=url, timeout=10) as c:
        c.post(f"/v1/runs/{long_id}/cancel")
        assert all(wait_final(c, r, timeout=300)["status"] == "succeeded" for r in [short_id, *waiting])
    agree_with_folders(tmp_path, rows(database_url))


def test_an_idle_service_stops_at_once(tmp_path, database_url):
    # A grace period no machine comes near: stopping before it ends is the property, not a speed.
    with start(tmp_path, database_url, grace_s=3600.0) as url:
        url.process.send_signal(signal.SIGTERM)
        try:
            url.process.wait(timeout=300)
        except subprocess.TimeoutExpired:
            pytest.fail("idle workers waited for the grace period")


def chunks(total: int, size: int = 1 << 16):
    for _ in range(total // size):
        yield b"x" * size


def rss(pid: int) -> int:
    return psutil.Process(pid).memory_info().rss


def cpu_s(pid: int) -> float:
    """The CPU time a process has used [s], all its threads: unlike the wall clock, a loaded machine does not
    stretch it."""
    times = psutil.Process(pid).cpu_times()
    return times.user + times.system


@pytest.mark.parametrize("headers", [{}, KEY], ids=["without key", "with key"])
def test_a_chunked_body_of_128_mb_is_cut_off_before_it_is_read_whole(tmp_path, database_url, headers):
    with start(tmp_path, database_url, workers=1, api_key="k3y") as url:
        before = rss(url.process.pid)
        try:
            r = httpx.post(
                url + "/v1/scenarios",
                content=chunks(128 << 20),
                headers={**headers, "content-type": "application/json"},
                timeout=60,
            )
            # Without the key nothing of the body is read: 401. With it, the count stops it: 413.
            assert r.status_code == (413 if headers else 401), r.text
        except httpx.TransportError:
            pass  # the server answered and closed while the client was still sending; fine as well
        grown = rss(url.process.pid) - before
        assert grown < 50 << 20, f"the API grew by {grown / 2**20:.0f} MB"
        assert httpx.get(url + "/healthz", timeout=10).status_code == 200
        # The refusal is an answer the client can read when it waits for one.
        big = httpx.post(url + "/v1/scenarios", content=b"x" * 2_000_000, headers=headers, timeout=30)
        assert big.status_code == (413 if headers else 401)


def test_every_door_but_the_health_checks_and_the_page_shell_needs_the_key(tmp_path, database_url):
    with start(tmp_path, database_url, workers=1, api_key="k3y") as url:
        for path in ("/docs", "/redoc", "/openapi.json", "/v1/runs", "/v1/builtins", "/nowhere"):
            r = httpx.get(url + path)
            assert r.status_code == 401 and "X-API-Key" in r.text, path
            assert httpx.get(url + path, headers=KEY).status_code in (200, 404), path
        for path in ("/healthz", "/readyz", "/"):
            assert httpx.get(url + path).status_code == 200, path


def test_a_huge_platoon_and_a_random_failure_bomb_are_refused_at_once_while_others_are_served(tmp_path, database_url):
    base = read_source("hu2020-platoon-pf")
    huge = {**base, "vehicles": [{"id": f"{i:x}", "mass": 1800, "tau": 0.5} for i in range(26_000)]}
    bomb = {"builtin": "hu2020-platoon-pf", "set": {"topology.random_failures": {"rate": 2000, "mean_outage": 1e-4}}}
    body = json.dumps({"scenario": huge}, separators=(",", ":"))
    assert len(body) < 1_000_000  # inside the body limit: admission, not the gate, must refuse it
    with start(tmp_path, database_url, workers=1) as url, httpx.Client(base_url=url, timeout=30) as c:
        with ThreadPoolExecutor(3) as pool:
            before = cpu_s(url.process.pid)
            answers = [
                pool.submit(c.post, "/v1/runs", content=body, headers={"content-type": "application/json"}),
                pool.submit(c.post, "/v1/runs", json=bomb),
                pool.submit(c.post, "/v1/runs", json=SHORT),
            ]
            huge_r, bomb_r, normal_r = (a.result() for a in answers)
            spent = cpu_s(url.process.pid) - before
        assert huge_r.status_code == 413 and huge_r.json()["detail"][0]["loc"] == ["body", "vehicles"], huge_r.text
        assert "26000" in huge_r.text.replace(",", "") or "2.6e+04" in huge_r.text
        assert bomb_r.status_code == 413 and "topology.random_failures" in ".".join(bomb_r.json()["detail"][0]["loc"])
        assert normal_r.status_code == 202
        # The API's CPU time for the three, which a loaded machine does not stretch as it does the wall clock
        # (`platoon bench service` measures the latency): validating the huge list would take seconds.
        assert spent < CPU_BOUND_S, f"{spent:.2f} s"
        assert wait_final(c, normal_r.json()["id"])["status"] == "succeeded"


def test_a_second_service_on_the_same_database_leaves_the_first_ones_runs_alone(tmp_path, database_url):
    with start(tmp_path, database_url, workers=1) as first, httpx.Client(base_url=first, timeout=10) as c:
        rid = c.post("/v1/runs", json=LONG).json()["id"]
        wait_progress(c, rid)
        with start(tmp_path, database_url, workers=1) as second:
            (theirs,) = [pid for pid in worker_pids(database_url) if pid in children(first)]
            assert running(theirs)
            seen = c.get(f"/v1/runs/{rid}").json()
            # The run goes on under the first service, as the second one sees it: on a loaded machine the niced
            # worker may take a while to record more progress, so wait for it rather than for a fixed time.
            deadline = time.monotonic() + LIVENESS_S
            while (later := httpx.get(f"{second}/v1/runs/{rid}", timeout=10).json())["progress"] <= seen["progress"]:
                assert later["status"] == "running" and time.monotonic() < deadline, later
                time.sleep(0.2)
            assert later["status"] == "running"
        assert c.post(f"/v1/runs/{rid}/cancel").status_code == 200
        assert wait_final(c, rid)["status"] == "cancelled"


def children(url) -> set[int]:
    return {p.pid for p in psutil.Process(url.process.pid).children()}


@pytest.mark.parametrize(
    "body",
    [
        {"scenario_id": "\ud800"},
        {"builtin": "hu2020-platoon-pf", "set": {"\ud800": 1}},
        {"builtin": "hu2020-platoon-pf", "set": {"vehicles.².mass": 1}},
        {"builtin": "hu2020-platoon-pf", "set": {"vehicles.--1.mass": 1}},
        {"builtin": "hu2020-platoon-pf", "set": {f"vehicles.{'9' * 5000}.mass": 1}},
    ],
    ids=["surrogate id", "surrogate path", "superscript index", "double minus", "5000 digits"],
)
def test_strange_text_is_a_422_never_a_500(svc_any, body):
    r = httpx.post(f"{svc_any}/v1/runs", content=json.dumps(body), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text


LINKS = ",".join(["{}"] * 60_000)
DEEP = '{"a":' * 900 + "1" + "}" * 900


@pytest.mark.parametrize(
    ("raw", "code", "where"),
    [
        ('{"scenario": {"duration": 1' + "0" * 400 + "}}", 422, "duration"),
        ('{"builtin": "hu2020-platoon-pf", "set": {"topology": {"links": [' + LINKS + "]}}}", 413, "topology"),
        ('{"scenario": ' + DEEP + ', "set": {"duration": 2}}', 413, '"a"'),
    ],
    ids=["400-digit duration", "60,000 empty links", "900 levels deep"],
)
def test_small_bodies_that_would_cost_a_lot_are_refused_quickly(svc_any, raw, code, where):
    before = cpu_s(svc_any.process.pid)
    r = httpx.post(f"{svc_any}/v1/runs", content=raw, headers={"content-type": "application/json"}, timeout=60)
    assert r.status_code == code, r.text[:300]
    assert where in json.dumps(r.json()["detail"])
    assert len(r.content) < 20_000  # a refusal lists a bounded number of problems
    assert cpu_s(svc_any.process.pid) - before < CPU_BOUND_S


def test_without_a_configured_key_a_made_up_one_buys_no_share_of_the_queue_limit(tmp_path, database_url):
    env = {"PLATOON_DATABASE_URL": database_url, "PLATOON_MAX_QUEUED_PER_KEY": "2"}
    with serving(tmp_path, 1, env=env) as url, httpx.Client(base_url=url, timeout=10) as c:
        ids = [c.post("/v1/runs", json=LONG).json()["id"]]
        wait_progress(c, ids[0])
        ids += [c.post("/v1/runs", json=LONG).json()["id"] for _ in range(2)]  # the limit: two waiting
        assert c.post("/v1/runs", json=LONG, headers={"X-API-Key": "made-up"}).status_code == 429
        for rid in ids:
            c.post(f"/v1/runs/{rid}/cancel")


@pytest.mark.filterwarnings("ignore:Using `httpx` with `starlette.testclient`")
def test_a_database_that_does_not_answer_is_a_503_not_a_500(tmp_path, monkeypatch):
    from fastapi.testclient import TestClient

    from platoon.backends.sumo.networks import FILES_ENV, NETWORKS_ENV

    # The app sets these for its own process; recorded here so that they are gone again after the test.
    for name in (FILES_ENV, NETWORKS_ENV):
        monkeypatch.setenv(name, "")

    from services.core.config import Settings
    from services.main import create_app

    app = create_app(Settings(data_dir=tmp_path), workers=False)
    with TestClient(app) as client:
        # A PostgreSQL URL on a port nothing listens on: every query fails to connect.
        app.state.engine = sa.create_engine(f"postgresql+psycopg://nobody@127.0.0.1:{free_port()}/none")
        r = client.get("/v1/runs")
        assert r.status_code == 503 and r.headers["retry-after"] == "5" and "retry" in r.json()["detail"]
