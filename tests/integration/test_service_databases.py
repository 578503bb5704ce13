"""The service's core behaviours on each database it supports: SQLite and PostgreSQL.

Each database is fresh for this module (or for one test); a PostgreSQL one runs its sessions in Europe/Berlin, so that
an instant stored or read as local time shows as an hour or two off (see tests/databases.py).
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import httpx
import pytest

from services.core.db import MAX_OVERFLOW, POOL_SIZE
from services.launch import serving
from tests.databases import client_connections
from tests.integration.test_service import wait_final

pytestmark = pytest.mark.service

WORKERS = 2
SHORT = {"builtin": "hu2020-platoon-pf", "set": {"duration": 1.0}, "plots": False}
CLOCK_SLACK_S = 30.0  # [s] between a request and the instant it records, on a loaded machine


@dataclass
class Service:
    url: str
    database_url: str


@pytest.fixture(scope="module")
def svc(module_database_url, tmp_path_factory) -> Iterator[Service]:
    env = {"PLATOON_DATABASE_URL": module_database_url}
    with serving(tmp_path_factory.mktemp("svc"), WORKERS, env=env) as url:
        yield Service(url, module_database_url)


@pytest.fixture
def client(svc) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=svc.url, timeout=30) as c:
        yield c


def instant(text: str) -> dt.datetime:
    """An RFC 3339 timestamp from a response; it must carry its UTC offset."""
    parsed = dt.datetime.fromisoformat(text)
    assert parsed.tzinfo is not None, f"timestamp without an offset: {text!r}"
    return parsed


def test_a_short_builtin_run_succeeds_with_its_metrics(client):
    accepted = client.post("/v1/runs", json=SHORT)
    assert accepted.status_code == 202, accepted.text
    done = wait_final(client, accepted.json()["id"])
    assert done["status"] == "succeeded" and done["progress"] == 1.0 and done["attempts"] == 1
    metrics = client.get(f"/v1/runs/{done['id']}/metrics")
    assert metrics.status_code == 200 and "max_abs_spacing_error_m" in metrics.json()


def test_runs_from_several_clients_each_finish_exactly_once(svc):
    def submit(_: int) -> list[str]:
        with httpx.Client(base_url=svc.url, timeout=30) as c:
            return [c.post("/v1/runs", json=SHORT).json()["id"] for _ in range(3)]

    with ThreadPoolExecutor(4) as pool:
        ids = [i for batch in pool.map(submit, range(4)) for i in batch]
    with httpx.Client(base_url=svc.url, timeout=30) as c:
        finals = [wait_final(c, i) for i in ids]
        listed = [r["id"] for r in c.get("/v1/runs", params={"limit": 500}).json()["data"]]
    assert len(set(ids)) == len(ids) == 12
    assert all(f["status"] == "succeeded" and f["attempts"] == 1 for f in finals), finals
    assert all(listed.count(i) == 1 for i in ids)


@pytest.mark.parametrize(
    ("method", "path", "body"),
    [
        ("get", "/v1/runs/abc%00def", None),
        ("post", "/v1/runs/abc%00def/cancel", None),
        ("get", "/v1/runs/abc%00def/metrics", None),
        ("get", "/v1/runs/abc%00def/timeseries", None),
        ("get", "/v1/runs/abc%00def/plots", None),
        ("get", "/v1/runs/abc%00def/plots/overview.png", None),
        ("get", "/v1/scenarios/%00", None),
        ("get", "/v1/networks/net-%00", None),
        ("post", "/v1/runs", {"scenario_id": "abc\u0000def"}),
        ("post", "/v1/runs", {"builtin": "hu2020-platoon-pf", "set": {"name": "pf\u0000"}}),
        ("get", "/v1/batches/abc%00def", None),
        ("get", "/v1/batches/abc%00def/results", None),
        ("post", "/v1/batches", {"base": "abc\u0000def"}),
        ("post", "/v1/batches", {"base": "hu2020-platoon-pf", "set": {"name": "pf\u0000"}}),
    ],
)
def test_a_nul_byte_in_an_id_or_a_name_is_refused_with_422(client, method, path, body):
    r = client.request(method, path, json=body)
    assert r.status_code == 422, r.text
    assert all(d["type"] == "value_error" for d in r.json()["detail"]), r.text


def test_a_scenario_named_with_a_nul_byte_is_refused_with_422(client):
    body = client.get("/v1/builtins/hu2020-platoon-pf").json()
    body["name"] = "pf\u0000"
    r = client.post("/v1/scenarios", json=body)
    assert r.status_code == 422, r.text
    assert [d["loc"] for d in r.json()["detail"]] == [["body", "name"]], r.text


def test_timestamps_are_the_right_instant_with_an_offset(client):
    before = dt.datetime.now(dt.UTC)
    body = client.get("/v1/builtins/hu2020-platoon-pf").json()
    stored = client.post("/v1/scenarios", json=body).json()
    done = wait_final(client, client.post("/v1/runs", json=SHORT).json()["id"])
    after = dt.datetime.now(dt.UTC)
    stamps = {
        "scenario created_at": stored["created_at"],
        "run created_at": done["created_at"],
        "run started_at": done["started_at"],
        "run finished_at": done["finished_at"],
    }
    for what, text in stamps.items():
        at = instant(text)
        assert before - dt.timedelta(seconds=CLOCK_SLACK_S) <= at <= after + dt.timedelta(seconds=CLOCK_SLACK_S), (
            f"{what} {text} is not between {before.isoformat()} and {after.isoformat()}"
        )
    assert instant(done["created_at"]) <= instant(done["started_at"]) <= instant(done["finished_at"])


def test_connections_stay_bounded_after_thirty_runs(database_url, tmp_path):
    if not database_url.startswith("postgresql"):
        pytest.skip("connections are counted in PostgreSQL's pg_stat_activity; SQLite has no server")
    env = {"PLATOON_DATABASE_URL": database_url}
    with serving(tmp_path, WORKERS, env=env) as url, httpx.Client(base_url=url, timeout=30) as c:
        ids = [c.post("/v1/runs", json=SHORT).json()["id"] for _ in range(30)]
        assert all(wait_final(c, i)["status"] == "succeeded" for i in ids)
        held = client_connections(database_url)
    # One pool in the API process; a worker is single-threaded and reuses one connection for every run
    # (an engine per run held 12-18 after 30 runs).
    bound = POOL_SIZE + MAX_OVERFLOW + WORKERS
    assert len(held) <= bound, f"{len(held)} connections (bound {bound}): {held}"
