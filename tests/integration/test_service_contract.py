"""The service's HTTP contract on a real server: downloads, timestamps, schemas, Location, cancel, DELETE, Allow."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.integration.test_service import SHORT, service, wait_final

pytestmark = pytest.mark.service

RFC3339 = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)$")
LONG = {"builtin": "hu2020-platoon-pf", "set": {"duration": 300.0}, "plots": False}

AGENTS = 2_000  # the issue's download: 2,000 vehicles
INSTANTS = 401  # 4 s recorded every 0.01 s: about 70 MB of CSV
RSS_GROWTH_MB = 50  # what a download may add to the API process
COLUMNS = ["t", "agent", "p", "v", "a", "u", "eps", "xi"]  # what a platoon run records


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("svc")


@pytest.fixture(scope="module")
def client(data) -> Iterator[httpx.Client]:
    with service(data, workers=1) as url, httpx.Client(base_url=url, timeout=60) as c:
        yield c


@pytest.fixture(scope="module")
def done(client) -> dict:
    """A finished short run: 1 s recorded every 0.01 s."""
    run = wait_final(client, client.post("/v1/runs", json=SHORT).json()["id"])
    assert run["status"] == "succeeded", run
    return run


def local_rows(data: Path, run_id: str) -> tuple[list[str], list[list[str]]]:
    with (data / "runs" / run_id / "timeseries.csv").open(newline="") as f:
        header, *rows = list(csv.reader(f))
    return header, rows


def as_json(row: list[str]) -> list:
    return [float(row[0]), row[1], *(float(x) if x else None for x in row[2:])]


def test_every_timestamp_carries_a_utc_offset(client, done):
    stored = client.post("/v1/scenarios", json=client.get("/v1/builtins/hu2020-platoon-pf").json()).json()
    listed = client.get("/v1/runs").json()["data"]
    stamps = [done["created_at"], done["started_at"], done["finished_at"], stored["created_at"]]
    stamps += [r["created_at"] for r in listed] + [client.get("/v1/scenarios").json()["data"][0]["created_at"]]
    assert all(RFC3339.match(s) for s in stamps), stamps


def test_the_request_schemas_say_what_a_scenario_is(client):
    doc = client.get("/openapi.json").json()
    kinds = {"PlatoonScenario", "TrackingScenario", "ContainmentScenario", "SwarmScenario"}
    body = doc["paths"]["/v1/scenarios"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    assert {ref["$ref"].rsplit("/", 1)[1] for ref in body["anyOf"]} == kinds
    assert kinds <= set(doc["components"]["schemas"])
    assert "duration" in doc["components"]["schemas"]["PlatoonScenario"]["required"]
    scenario = doc["components"]["schemas"]["RunCreate"]["properties"]["scenario"]
    assert {"type": "null"} in scenario["anyOf"]
    assert next(s for s in scenario["anyOf"] if s != {"type": "null"})["anyOf"] == body["anyOf"]
    run = doc["components"]["schemas"]["RunPublic"]["properties"]
    assert run["created_at"]["format"] == "date-time"


def test_a_scenario_is_still_validated_once_with_field_paths(client):
    r = client.post("/v1/scenarios", json={"kind": "platoon", "duration": -1})
    assert r.status_code == 422
    assert ["body", "duration"] in [d["loc"] for d in r.json()["detail"]]
    r = client.post("/v1/runs", json={"scenario": {"kind": "platoon", "duration": 1}})
    assert r.status_code == 422 and "Field required" in r.text


def test_created_things_have_a_location(client):
    run = client.post("/v1/runs", json=SHORT)
    assert run.status_code == 202 and run.headers["location"] == f"/v1/runs/{run.json()['id']}"
    assert client.get(run.headers["location"]).json()["id"] == run.json()["id"]
    scenario = client.post("/v1/scenarios", json=client.get("/v1/builtins/hu2020-platoon-pf").json())
    assert scenario.status_code == 201 and scenario.headers["location"] == f"/v1/scenarios/{scenario.json()['id']}"
    assert client.get(scenario.headers["location"]).json()["id"] == scenario.json()["id"]
    wait_final(client, run.json()["id"])


def test_cancelling_a_run_that_ended_is_a_conflict(client, done):
    r = client.post(f"/v1/runs/{done['id']}/cancel")
    assert r.status_code == 409 and "already ended: succeeded" in r.json()["detail"]
    assert client.get(f"/v1/runs/{done['id']}").json()["status"] == "succeeded"
    rid = client.post("/v1/runs", json=LONG).json()["id"]
    r = client.post(f"/v1/runs/{rid}/cancel")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert client.post(f"/v1/runs/{rid}/cancel").status_code == 409
    assert client.post("/v1/runs/unknown/cancel").status_code == 404


def test_runs_filter_by_any_of_several_statuses(client, done):
    rid = client.post("/v1/runs", json=LONG).json()["id"]
    client.post(f"/v1/runs/{rid}/cancel")

    def listed(*statuses: str) -> dict[str, str]:
        page = client.get("/v1/runs", params={"status": list(statuses), "limit": 500}).json()
        assert page["count"] == len(page["data"])
        return {r["id"]: r["status"] for r in page["data"]}

    both = listed("succeeded", "cancelled")
    assert both[done["id"]] == "succeeded" and both[rid] == "cancelled"
    assert set(both.values()) <= {"succeeded", "cancelled"}
    assert rid not in listed("succeeded") and done["id"] not in listed("cancelled")
    assert set(listed()) >= set(both)  # no filter: every run
    r = client.get("/v1/runs", params={"status": ["succeeded", "finished"]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "status", 1]


def test_deleting_a_run_removes_its_row_and_folder(client, data):
    rid = wait_final(client, client.post("/v1/runs", json=SHORT).json()["id"])["id"]
    assert (data / "runs" / rid / "metrics.json").is_file()
    r = client.delete(f"/v1/runs/{rid}")
    assert r.status_code == 204 and r.content == b""
    assert not (data / "runs" / rid).exists()
    assert client.get(f"/v1/runs/{rid}").status_code == 404
    assert client.delete(f"/v1/runs/{rid}").status_code == 404
    assert rid not in [r["id"] for r in client.get("/v1/runs", params={"limit": 500}).json()["data"]]


def test_a_run_not_ended_is_deleted_only_after_a_cancel(client):
    rid = client.post("/v1/runs", json=LONG).json()["id"]
    r = client.delete(f"/v1/runs/{rid}")
    assert r.status_code == 409 and "cancel it first" in r.json()["detail"]
    assert client.get(f"/v1/runs/{rid}").status_code == 200
    client.post(f"/v1/runs/{rid}/cancel")
    assert wait_final(client, rid)["status"] == "cancelled"
    assert client.delete(f"/v1/runs/{rid}").status_code == 204


@pytest.mark.parametrize(
    ("path", "allow"),
    [
        ("/v1/runs", {"GET", "POST", "OPTIONS"}),
        ("/v1/runs/some-id", {"GET", "DELETE", "OPTIONS"}),
        ("/v1/runs/some-id/cancel", {"POST", "OPTIONS"}),
        ("/v1/scenarios", {"GET", "POST", "OPTIONS"}),
        ("/v1/networks", {"GET", "POST", "OPTIONS"}),
    ],
)
def test_options_and_wrong_methods_name_every_allowed_method(client, path, allow):
    r = client.options(path)
    assert r.status_code == 204 and set(r.headers["allow"].split(", ")) == allow
    r = client.put(path)
    assert r.status_code == 405 and set(r.headers["allow"].split(", ")) == allow


def test_timeseries_filters(client, data, done):
    rid = done["id"]
    header, rows = local_rows(data, rid)
    url = f"/v1/runs/{rid}/timeseries"
    assert client.get(url).content == (data / "runs" / rid / "timeseries.csv").read_bytes()
    instants = sorted({float(r[0]) for r in rows})

    def want(agents=None, t_from=None, t_to=None, every=1) -> list[list]:
        kept = {t for k, t in enumerate(instants) if k % every == 0}
        return [
            as_json(r)
            for r in rows
            if float(r[0]) in kept
            and (agents is None or r[1] in agents)
            and (t_from is None or float(r[0]) >= t_from)
            and (t_to is None or float(r[0]) <= t_to)
        ]

    params = [("agent", "v1,v3"), ("agent", "v5"), ("t_from", "0.2"), ("t_to", "0.6"), ("every", "25")]
    expected = want({"v1", "v3", "v5"}, 0.2, 0.6, 25)
    assert {r[0] for r in expected} == {0.25, 0.5} and {r[1] for r in expected} == {"v1", "v3", "v5"}
    got_csv = client.get(url, params=params)
    assert got_csv.headers["content-type"].startswith("text/csv")
    backwards = client.get(url, params={"t_from": 0.6, "t_to": 0.2})
    assert backwards.status_code == 422 and backwards.json()["detail"][0]["loc"] == ["query", "t_to"]
    got_header, *got_rows = list(csv.reader(io.StringIO(got_csv.text)))
    assert got_header == header and [as_json(r) for r in got_rows] == expected
    got_jsonl = client.get(url, params=[*params, ("format", "jsonl")])
    assert got_jsonl.headers["content-type"] == "application/x-ndjson"
    objects = [json.loads(line) for line in got_jsonl.text.splitlines()]
    assert [[o[c] for c in header] for o in objects] == expected
    # Pages of one agent's series, 40 rows at a time, add up to that series.
    pages, offset = [], 0
    while offset is not None:
        page = client.get(url, params={"format": "json", "limit": 40, "offset": offset, "agent": "v2"}).json()
        assert page["columns"] == header and page["offset"] == offset
        pages += page["rows"]
        offset = page["next_offset"]
    assert pages == want({"v2"}) and len(pages) == len(instants)
    assert client.get(url, params={"format": "json", "limit": 10_001}).status_code == 422
    assert client.get(url, params={"t_from": "nan"}).status_code == 422
    assert client.get(url, params={"every": 0}).status_code == 422
    # A name the run does not have (a typo) is refused naming it, not answered with an empty series.
    for fmt in ("csv", "jsonl", "json"):
        typo = client.get(url, params=[("agent", "v1,V3"), ("format", fmt)])
        assert typo.status_code == 422, fmt
        [detail] = typo.json()["detail"]
        assert detail["loc"] == ["query", "agent"] and "'V3'" in detail["msg"] and "v0, v1, v2" in detail["msg"]


def big_row(j: int, k: int) -> list[str]:
    """Agent ``j`` at instant ``k`` of a generated series, with as many digits as the worker writes."""
    p, v = (1000.0 - 7.5 * j + 0.25 * k) / 3, (20.0 + 0.125 * (j % 8)) / 7
    eps = "inf" if j == 7 else f"{1e-4 * k / 3:.10g}"
    return [f"{0.01 * k:.6g}", f"v{j}", f"{p:.10g}", f"{v:.10g}", f"{0.01 / 3:.10g}", f"{-0.25 / 3:.10g}", eps, ""]


def write_big_series(path: Path) -> int:
    """A 2,000-agent time series in the worker's format, some cells empty or infinite; returns its size."""
    with path.open("w", newline="") as f:
        f.write(",".join(COLUMNS) + "\n")
        for k in range(INSTANTS):
            f.write("".join(",".join(big_row(j, k)) + "\n" for j in range(AGENTS)))
    return path.stat().st_size


def server_pid(url: str) -> int:
    """The API process: the one whose command line is ``platoon serve --port <port>`` (workers are spawned)."""
    wanted = f"platoon\0serve\0--port\0{url.rsplit(':', 1)[1]}\0".encode()
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and wanted in (proc / "cmdline").read_bytes():
                return int(proc.name)
        except OSError:
            continue
    raise AssertionError(f"no server process for {url}")


def rss_mb(pid: int) -> float:
    status = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"VmRSS:\s+(\d+) kB", status).group(1)) / 1024


def test_a_2000_agent_series_streams_in_bounded_memory_while_health_answers(tmp_path):
    with service(tmp_path, workers=1) as url, httpx.Client(base_url=url, timeout=120) as c:
        rid = wait_final(c, c.post("/v1/runs", json=SHORT).json()["id"])["id"]
        path = tmp_path / "runs" / rid / "timeseries.csv"
        size = write_big_series(path)
        assert size > 60e6
        series = f"/v1/runs/{rid}/timeseries"
        pid = server_pid(url)
        # Each way of downloading once on a small slice first: what the process holds after is its baseline.
        for fmt in ("csv", "jsonl", "json"):
            assert c.get(series, params={"format": fmt, "t_to": 0.01, "agent": "v1"}).status_code == 200
        baseline = rss_mb(pid)
        peak, health, stop = [baseline], [], threading.Event()

        def watch() -> None:
            with httpx.Client(base_url=url, timeout=120) as probe:
                while not stop.is_set():
                    ok = probe.get("/healthz").status_code == 200
                    health.append((ok, time.monotonic()))
                    peak.append(rss_mb(pid))
                    time.sleep(0.1)

        watcher = threading.Thread(target=watch)
        watcher.start()
        try:
            began = time.monotonic()
            digest, sent = hashlib.sha256(), 0
            with c.stream("GET", series) as r:
                for block in r.iter_bytes():
                    digest.update(block)
                    sent += len(block)
            lines, last = 0, b""
            with c.stream("GET", series, params={"format": "jsonl"}) as r:
                for line in r.iter_lines():
                    lines, last = lines + 1, line
            filtered = 0
            with c.stream("GET", series, params={"agent": "v7", "every": 10}) as r:
                filtered = sum(1 for _ in r.iter_lines())
            far = c.get(series, params={"format": "json", "offset": AGENTS * (INSTANTS - 5), "limit": 10_000}).json()
            ended = time.monotonic()
        finally:
            stop.set()
            watcher.join()
    assert sent == size and digest.hexdigest() == hashlib.sha256(path.read_bytes()).hexdigest()
    assert lines == AGENTS * INSTANTS
    assert json.loads(last) == dict(zip(COLUMNS, as_json(big_row(AGENTS - 1, INSTANTS - 1)), strict=True))
    assert filtered == 1 + (INSTANTS - 1) // 10 + 1  # the header, then instants 0, 10, ..., 400
    assert len(far["rows"]) == 10_000 and far["next_offset"] is None
    assert far["rows"][7][:2] == [3.96, "v7"] and far["rows"][7][6] is None  # an infinite cell is null
    assert health and all(ok for ok, _ in health), health
    # Answered while the downloads ran, not after them: no latency bound, which a loaded machine could break.
    assert any(began < at < ended for _, at in health), (began, ended, health)
    assert max(peak) - baseline < RSS_GROWTH_MB, f"the API grew from {baseline:.0f} MB to {max(peak):.0f} MB"
