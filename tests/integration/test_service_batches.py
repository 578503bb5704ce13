"""Batches over HTTP: a sweep in, one run per distinct scenario through the ordinary queue, the results table out."""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator

import httpx
import pytest
from fastapi.testclient import TestClient

from platoon.backends.sumo.networks import FILES_ENV, NETWORKS_ENV
from services.core.config import Settings
from services.main import create_app
from tests.integration.batch_tables import lines_from_csv, lines_from_json, local_rows, mismatches
from tests.integration.test_service import service

pytestmark = pytest.mark.service

METRICS = ["final_max_abs_spacing_error_m", "settling_time_s"]
GRID = {
    "base": "hu2020-platoon-pf",
    "set": {"duration": 2.0},
    "grid": {"controller.phi": [10, 20], "vehicles.1.tau": [0.4, 0.5, 0.6]},
    "seeds": 2,
    "metrics": METRICS,
}


def wait_done(client: httpx.Client, batch_id: str, timeout: float = 120) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        batch = client.get(f"/v1/batches/{batch_id}").json()
        if batch["done"]:
            return batch
        time.sleep(0.2)
    raise AssertionError(f"batch {batch_id} did not finish: {batch}")


def runs_count(client: httpx.Client) -> int:
    return client.get("/v1/runs", params={"limit": 1}).json()["count"]


@pytest.fixture(scope="module")
def svc(tmp_path_factory, module_database_url) -> Iterator[str]:
    with service(tmp_path_factory.mktemp("batches"), workers=2, database_url=module_database_url) as url:
        yield url


def test_a_grid_gives_one_row_per_task_with_the_metrics_of_local_runs(svc):
    with httpx.Client(base_url=svc, timeout=30) as c:
        accepted = c.post("/v1/batches", json=GRID)
        assert accepted.status_code == 202, accepted.text
        assert accepted.json()["tasks"] == 12 and accepted.json()["simulations"] == 12
        assert accepted.headers["location"] == f"/v1/batches/{accepted.json()['id']}"
        batch_id = accepted.json()["id"]
        local = local_rows(GRID)  # meanwhile, in this process: 12 runs of 2 s
        batch = wait_done(c, batch_id)
        document = c.get(f"/v1/batches/{batch_id}/results").json()
        text = c.get(f"/v1/batches/{batch_id}/results", params={"format": "csv"})
        listed = c.get("/v1/batches").json()
        page = c.get("/").text
    assert batch["counts"]["succeeded"] == 12 and batch["progress"] == 1.0
    assert (batch["tasks"], batch["points"], batch["simulations"], len(batch["run_ids"])) == (12, 6, 12, 12)
    lines = lines_from_json(document)
    assert len(lines) == 12 and all(line["status"] == "succeeded" for line in lines)
    want = [(phi, tau, seed) for phi, tau in itertools.product([10, 20], [0.4, 0.5, 0.6]) for seed in (0, 1)]
    assert [(line["controller.phi"], line["vehicles.1.tau"], line["seed"]) for line in lines] == want
    assert all(isinstance(line["final_max_abs_spacing_error_m"], float) for line in lines)
    assert not mismatches(lines, local, METRICS), mismatches(lines, local, METRICS)[:5]
    assert document["unknown_metrics"] == []
    assert text.headers["content-type"].startswith("text/csv")
    header = "task,point,key,controller.phi,vehicles.1.tau,seed,status,reason,"
    assert text.text.splitlines()[0] == header + "final_max_abs_spacing_error_m,settling_time_s,wall_time_s"
    assert not mismatches(lines_from_csv(text.text), local, METRICS)
    # The page fetches the listing and shows its batches in their own table.
    assert '<tbody id="batches">' in page and '"/v1/batches?limit=20"' in page
    mine = next(b for b in listed["data"] if b["id"] == batch_id)
    assert mine["name"] == "sweep" and mine["tasks"] == 12 and mine["counts"]["succeeded"] == 12


@pytest.mark.parametrize(
    ("grid", "field"),
    [({"vehicles.1.tauu": [0.4]}, "grid.vehicles.1.tauu"), ({"controller.phi": [-1]}, "grid.controller.phi")],
)
def test_a_refused_sweep_is_422_naming_the_axis_and_queues_nothing(svc, grid, field):
    with httpx.Client(base_url=svc, timeout=30) as c:
        before, batches = runs_count(c), c.get("/v1/batches").json()["count"]
        refused = c.post("/v1/batches", json={**GRID, "grid": grid})
        assert refused.status_code == 422
        assert [".".join(d["loc"][1:]) for d in refused.json()["detail"]] == [field]
        assert runs_count(c) == before and c.get("/v1/batches").json()["count"] == batches


def test_a_base_that_is_a_server_file_is_refused(svc):
    with httpx.Client(base_url=svc, timeout=30) as c:
        refused = c.post("/v1/batches", json={**GRID, "base": "/etc/hostname"})
    assert refused.status_code == 422 and refused.json()["detail"][0]["loc"] == ["body", "base"]


def test_a_point_the_design_refuses_is_a_refused_row_and_a_stored_base_works(svc):
    with httpx.Client(base_url=svc, timeout=30) as c:
        stored = c.post("/v1/scenarios", json=c.get("/v1/builtins/hu2020-platoon-tpf").json()).json()["id"]
        sweep = {
            "base": stored,
            "set": {"duration": 0.5},
            "grid": {"integrator.step": [0.002, 0.05]},
            "metrics": ["min_gap_m", "min_gapp_m"],  # a typo: its column is empty, and the results say so
        }
        accepted = c.post("/v1/batches", json=sweep)
        assert accepted.status_code == 202, accepted.text
        batch = wait_done(c, accepted.json()["id"])
        document = c.get(f"/v1/batches/{batch['id']}/results").json()
        lines = lines_from_json(document)
    assert document["unknown_metrics"] == ["min_gapp_m"]
    assert batch["base"] == stored and batch["counts"]["succeeded"] == batch["counts"]["refused"] == 1
    assert [(line["integrator.step"], line["status"]) for line in lines] == [(0.002, "succeeded"), (0.05, "refused")]
    assert "largest safe step" in lines[1]["reason"]


def test_cancelling_a_batch_leaves_nothing_queued_or_running(svc):
    sweep = {"base": "hu2020-platoon-pf", "set": {"duration": 400.0}, "grid": {"vehicles.1.tau": [0.4, 0.45, 0.5]}}
    with httpx.Client(base_url=svc, timeout=30) as c:
        batch_id = c.post("/v1/batches", json={**sweep, "seeds": 2}).json()["id"]
        cancelled = c.post(f"/v1/batches/{batch_id}/cancel").json()
        assert cancelled["done"] and cancelled["counts"]["cancelled"] == 6
        assert cancelled["counts"]["queued"] == cancelled["counts"]["running"] == 0
        statuses = {c.get(f"/v1/runs/{r}").json()["status"] for r in cancelled["run_ids"]}
        lines = lines_from_json(c.get(f"/v1/batches/{batch_id}/results").json())
        assert statuses == {"cancelled"} and {line["status"] for line in lines} == {"cancelled"}
        assert {line["reason"] for line in lines} == {"cancelled on request"}
        assert c.delete(f"/v1/batches/{batch_id}").status_code == 204
        assert c.get(f"/v1/batches/{batch_id}").status_code == 404
        assert all(c.get(f"/v1/runs/{r}").status_code == 404 for r in cancelled["run_ids"])


def test_limits_and_deleting_without_workers(tmp_path, database_url, monkeypatch):
    """The queue limit, the task limit and DELETE's 409, on an API that runs nothing (so runs stay queued)."""
    for name in (NETWORKS_ENV, FILES_ENV):  # create_app sets them for its workers: restored after this test
        monkeypatch.setenv(name, "")
    settings = Settings(data_dir=tmp_path, database_url=database_url, max_queued_per_key=8, max_batch_tasks=10)
    with TestClient(create_app(settings, workers=False)) as c:
        too_many = c.post("/v1/batches", json=GRID)
        assert too_many.status_code == 413 and "at most 10" in too_many.json()["detail"][0]["msg"]
        small = {**GRID, "grid": {"controller.phi": [10, 20, 30]}, "seeds": 1}
        first = c.post("/v1/batches", json=small, params={"plots": True})
        assert first.status_code == 202 and c.get(f"/v1/batches/{first.json()['id']}").json()["plots"] is True
        over = c.post("/v1/batches", json={**small, "grid": {"controller.phi": [1, 2, 3, 4, 5, 6]}})
        assert over.status_code == 429 and runs_count(c) == 3
        assert c.delete(f"/v1/batches/{first.json()['id']}").status_code == 409
        assert c.get("/v1/batches/nope").status_code == 404
        assert c.get("/v1/batches/nope/results").status_code == 404
