"""The REST service against a real uvicorn server on 127.0.0.1 and a real SQLite file."""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest
import sqlalchemy

from platoon import load_scenario, run
from services.launch import serving

pytestmark = pytest.mark.service

FINAL = {"succeeded", "failed", "diverged", "cancelled"}
SHORT = {"builtin": "hu2020-platoon-pf", "set": {"duration": 1.0}, "plots": False}


def service(data: Path, workers: int = 2, api_key: str | None = None, database_url: str | None = None):
    """``platoon serve`` as a user starts it, on a free loopback port; on ``database_url`` (default: SQLite in
    ``data``)."""
    return serving(data, workers, api_key, env={"PLATOON_DATABASE_URL": database_url} if database_url else None)


def wait_final(client: httpx.Client, run_id: str, timeout: float = 300) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        r = client.get(f"/v1/runs/{run_id}").json()
        if r["status"] in FINAL:
            return r
        time.sleep(0.2)
    raise AssertionError(f"run {run_id} did not finish: {r}")


@pytest.fixture(scope="module")
def svc(tmp_path_factory, module_database_url) -> Iterator[str]:
    with service(tmp_path_factory.mktemp("svc"), database_url=module_database_url) as url:
        yield url


def test_a_builtin_over_http_gives_the_metrics_of_platoon_run(svc):
    with httpx.Client(base_url=svc, timeout=10) as c:
        accepted = c.post("/v1/runs", json={"builtin": "hu2020-platoon-pf"})
        assert accepted.status_code == 202 and accepted.json()["status"] == "queued"
        done = wait_final(c, accepted.json()["id"])
        assert done["status"] == "succeeded" and done["progress"] == 1.0
        remote = c.get(f"/v1/runs/{done['id']}/metrics").json()
        plots = c.get(f"/v1/runs/{done['id']}/plots").json()
        png = c.get(f"/v1/runs/{done['id']}/plots/overview.png")
        series = c.get(f"/v1/runs/{done['id']}/timeseries", params={"format": "json", "agent": "v5", "t_from": 39.5})
    local = run(load_scenario("hu2020-platoon-pf")).metrics
    for key in (
        "max_abs_spacing_error_m",
        "final_max_abs_spacing_error_m",
        "settling_time_s",
        "min_gap_m",
        "string_stability_ratio",
        "spanning_tree_lost_s",
    ):
        assert remote[key] == pytest.approx(local[key], rel=1e-9, abs=1e-15), key
    assert "overview.png" in plots and png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
    rows = series.json()["rows"]
    assert rows and all(r[1] == "v5" and r[0] >= 39.5 for r in rows)


def test_fifty_runs_from_ten_clients_all_finish_once_and_health_keeps_answering(svc):
    answers: list[int | str] = []
    stop = threading.Event()

    def probe() -> None:
        # What each probe got: a status code, or why it got none (a transport error or its 30 s timeout).
        with httpx.Client(base_url=svc, timeout=30) as c:
            while not stop.is_set():
                try:
                    answers.append(c.get("/healthz").status_code)
                except httpx.HTTPError as exc:
                    answers.append(f"{type(exc).__name__}: {exc}")
                time.sleep(0.05)

    def client(k: int) -> list[str]:
        with httpx.Client(base_url=svc, timeout=10) as c:
            return [c.post("/v1/runs", json=SHORT).json()["id"] for _ in range(5)]

    prober = threading.Thread(target=probe)
    prober.start()
    try:
        with ThreadPoolExecutor(10) as pool:
            ids = [i for batch in pool.map(client, range(10)) for i in batch]
        with httpx.Client(base_url=svc, timeout=10) as c:
            finals = [wait_final(c, i, timeout=300) for i in ids]
    finally:
        stop.set()
        prober.join()
    assert len(set(ids)) == 50
    assert all(f["status"] == "succeeded" and f["attempts"] == 1 for f in finals)
    # How fast is measured by `platoon bench service`; here only that it keeps answering under load: every
    # probe answered, and probes ran all along (one every 0.05 s plus its answer while 50 runs took seconds).
    assert len(answers) >= 10 and set(answers) == {200}, [a for a in answers if a != 200][:5]


def test_killing_a_worker_fails_its_run_with_a_reason_and_spares_the_others(tmp_path, database_url):
    with service(tmp_path, 2, database_url=database_url) as url, httpx.Client(base_url=url, timeout=10) as c:
        long_id = c.post(
            "/v1/runs", json={"builtin": "hu2020-platoon-pf", "set": {"duration": 400.0}, "plots": False}
        ).json()["id"]
        deadline = time.monotonic() + 60
        while c.get(f"/v1/runs/{long_id}").json()["progress"] <= 0.0:
            assert time.monotonic() < deadline
            time.sleep(0.1)
        others = [c.post("/v1/runs", json=SHORT).json()["id"] for _ in range(3)]
        # The worker's pid is in the database, not in the public model.
        engine = sqlalchemy.create_engine(database_url)
        with engine.connect() as conn:
            pid = conn.execute(sqlalchemy.text("select worker_pid from runs where id = :id"), {"id": long_id}).scalar()
        engine.dispose()
        os.kill(pid, signal.SIGKILL)
        killed = wait_final(c, long_id)
        assert killed["status"] == "failed" and f"worker process {pid} died (signal 9)" in killed["error"]
        assert all(wait_final(c, i)["status"] == "succeeded" for i in others)


def test_queued_runs_survive_a_restart(tmp_path, database_url):
    with service(tmp_path, 1, database_url=database_url) as url, httpx.Client(base_url=url, timeout=10) as c:
        ids = [c.post("/v1/runs", json=SHORT).json()["id"] for _ in range(6)]
    with service(tmp_path, 1, database_url=database_url) as url, httpx.Client(base_url=url, timeout=10) as c:
        finals = [wait_final(c, i) for i in ids]
    # A stop lets a running run finish or puts it back in the queue: every one completes, once.
    assert all(f["status"] == "succeeded" for f in finals)


@pytest.mark.parametrize(
    ("method", "path", "body", "code", "text"),
    [
        (
            "post",
            "/v1/runs",
            {"builtin": "hu2020-platoon-pf", "set": {"vehicles.2.mass": -1}},
            422,
            "Input should be greater than or equal to 1",
        ),
        ("post", "/v1/runs", {"builtin": "nope"}, 404, "no built-in scenario 'nope'"),
        ("post", "/v1/runs", {"builtin": "hu2020-platoon-pf", "scenario_id": "x"}, 422, "give exactly one"),
        ("post", "/v1/runs", {"scenario_id": "missing"}, 404, "no scenario 'missing'"),
        ("get", "/v1/runs/unknown", None, 404, "no run 'unknown'"),
        ("get", "/v1/runs/unknown/metrics", None, 404, "no run 'unknown'"),
        ("get", "/v1/builtins/nope", None, 404, "no built-in scenario"),
        ("post", "/v1/scenarios", {"kind": "platoon", "duration": 1}, 422, "Field required"),
        ("post", "/v1/runs", {"builtin": "hu2020-platoon-pf", "set": {"duration": 1e9}}, 413, "integration steps"),
        (
            "post",
            "/v1/runs",
            {"builtin": "hu2020-platoon-pf", "set": {"integrator.record_interval": 1e-5}},
            413,
            "recorded samples",
        ),
        (
            "post",
            "/v1/runs",
            {"builtin": "hu2020-platoon-pf", "set": {"integrator.record_interval": 1e-9}},
            413,
            "integrator.record_interval",
        ),
        (
            "post",
            "/v1/runs",
            {"builtin": "hu2020-platoon-pf", "set": {"topology.random_failures": {"rate": 2000, "mean_outage": 1e-4}}},
            413,
            "expected changes of the communication graph",
        ),
        ("post", "/v1/runs", {"builtin": "hu2020-platoon-pf", "backend": "gazebo"}, 422, "unknown backend 'gazebo'"),
    ],
)
def test_bad_requests_get_the_right_4xx_with_a_message(svc, method, path, body, code, text):
    r = getattr(httpx, method)(svc + path, json=body, timeout=10) if body is not None else httpx.get(svc + path)
    assert r.status_code == code, r.text
    assert text in r.text


def test_oversize_bodies_are_refused(svc):
    r = httpx.post(svc + "/v1/scenarios", content=b"x" * 2_000_000, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "request body over" in r.text


def test_stored_scenarios_run_by_id(svc):
    with httpx.Client(base_url=svc, timeout=10) as c:
        body = c.get("/v1/builtins/hu2020-platoon-tpf").json()
        body["duration"] = 2.0
        stored = c.post("/v1/scenarios", json=body)
        assert stored.status_code == 201
        sid = stored.json()["id"]
        assert c.get(f"/v1/scenarios/{sid}").json()["scenario"]["duration"] == 2.0
        done = wait_final(c, c.post("/v1/runs", json={"scenario_id": sid, "plots": False}).json()["id"])
        assert done["status"] == "succeeded" and done["name"] == "hu2020-platoon-tpf"
        assert sid in [s["id"] for s in c.get("/v1/scenarios").json()["data"]]


def kept_metrics(c: httpx.Client, run_id: str, timeout: float = 120) -> dict:
    """A cancelled run's metrics, once its worker has stopped at its next sample and published them."""
    deadline = time.monotonic() + timeout
    while (r := c.get(f"/v1/runs/{run_id}/metrics")).status_code == 404:
        assert time.monotonic() < deadline, f"run {run_id} kept nothing: {r.text}"
        time.sleep(0.2)
    return r.json()


def started(c: httpx.Client, run_id: str, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while c.get(f"/v1/runs/{run_id}").json()["progress"] <= 0.0:
        assert time.monotonic() < deadline, f"run {run_id} never started stepping"
        time.sleep(0.1)


def test_a_run_cancelled_while_running_keeps_what_it_computed(svc):
    """As Ctrl-C in ``platoon run``: status cancelled, the samples up to the stop, its metrics and series."""
    with httpx.Client(base_url=svc, timeout=10) as c:
        rid = c.post(
            "/v1/runs", json={"builtin": "hu2020-platoon-pf", "set": {"duration": 3000.0}, "plots": False}
        ).json()["id"]
        started(c, rid)
        c.post(f"/v1/runs/{rid}/cancel")
        assert wait_final(c, rid)["status"] == "cancelled"
        kept = kept_metrics(c, rid)
        assert kept["status"] == "cancelled" and kept["message"] == "cancelled on request"
        assert 0.0 < kept["t_end_s"] < 3000.0
        series = c.get(f"/v1/runs/{rid}/timeseries", params={"agent": "v5"}).text.splitlines()
        assert float(series[-1].split(",")[0]) == pytest.approx(kept["t_end_s"])
        row = c.get(f"/v1/runs/{rid}").json()
        assert row["status"] == "cancelled" and row["error"] == "cancelled on request"
        assert c.delete(f"/v1/runs/{rid}").status_code == 204
        assert c.get(f"/v1/runs/{rid}/metrics").status_code == 404


def test_a_stiff_run_on_an_adaptive_solver_is_cancelled_and_frees_its_worker(svc):
    """phi = gamma = 1e9 under RK45: poles near -1e10 rad/s shrink its steps to 1e-10 s, beyond any record
    (its bound of 10 x 1000 s / 2 ms = 5e6 steps is hours away). Its solver steps reach the worker's progress,
    so the cancel stops it and the queue moves on."""
    stiff = {"duration": 1000.0, "integrator.method": "RK45", "controller.gamma": 1e9, "controller.phi": 1e9}
    with httpx.Client(base_url=svc, timeout=10) as c:
        rids = [c.post("/v1/runs", json={**SHORT, "set": stiff}).json()["id"] for _ in range(2)]  # both workers
        for rid in rids:
            started(c, rid)
        after = c.post("/v1/runs", json=SHORT).json()["id"]
        for rid in rids:
            c.post(f"/v1/runs/{rid}/cancel")
        for rid in rids:
            kept = kept_metrics(c, rid)
            assert kept["status"] == "cancelled" and kept["t_end_s"] < 0.01
        assert wait_final(c, after)["status"] == "succeeded"


def test_api_key_is_required_when_set(tmp_path, database_url):
    with service(tmp_path, 1, "s3cret", database_url=database_url) as url:
        assert httpx.get(url + "/healthz").status_code == 200  # health checks stay open
        assert httpx.get(url + "/v1/runs").status_code == 401
        assert httpx.get(url + "/v1/runs", headers={"X-API-Key": "wrong"}).status_code == 401
        ok = httpx.get(url + "/v1/runs", headers={"X-API-Key": "s3cret"})
        assert ok.status_code == 200 and ok.json()["count"] == 0


def test_the_web_page_is_served(svc):
    page = httpx.get(svc + "/")
    assert page.status_code == 200 and "platoon runs" in page.text and "/v1/runs" in page.text
