"""Networks uploaded to the REST service, and runs that name them, against a real server and real SUMO."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from platoon.backends.sumo.world import netconvert_binary
from platoon.statuses import RunStatus
from services.launch import serving

pytestmark = [pytest.mark.service, pytest.mark.sumo]

LIMIT = 150_000  # [bytes] the server's network size limit here
ROUTE = ["A0A1", "A1B1", "B1B2"]


def grid(folder: Path, n: int) -> str:
    out = folder / f"grid{n}.net.xml"
    args = ["--grid", "--grid.number", str(n), "--grid.length", "200", "--no-turnarounds", "-o", str(out)]
    subprocess.run([str(netconvert_binary().with_name("netgenerate")), *args], check=True, capture_output=True)
    return out.read_text()


@pytest.fixture(scope="module")
def client(tmp_path_factory) -> Iterator[httpx.Client]:
    data = tmp_path_factory.mktemp("svc")
    with (
        serving(data, 1, env={"PLATOON_MAX_NETWORK_BYTES": str(LIMIT)}) as url,
        httpx.Client(base_url=url, timeout=120) as c,
    ):
        yield c


def run_on(network: str) -> dict:
    return {
        "builtin": "hu2020-platoon-pf",
        "backend": "sumo",
        "plots": False,
        "set": {
            "duration": 8.0,
            "sumo.network": network,
            "sumo.route": ROUTE,
            "initial.leader.speed": 10.0,
            "initial.leader.position": 100.0,
        },
    }


def wait_final(c: httpx.Client, run_id: str, timeout: float = 180) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        r = c.get(f"/v1/runs/{run_id}").json()
        if r["status"] not in (RunStatus.QUEUED, RunStatus.RUNNING):
            return r
        time.sleep(0.3)
    raise AssertionError(f"run {run_id} did not finish")


def test_an_uploaded_network_is_stored_listed_and_driven(client, tmp_path):
    r = client.post("/v1/networks", json={"name": "grid 3x3", "net_xml": grid(tmp_path, 3)})
    assert r.status_code == 201, r.text
    net = r.json()
    assert net["id"].startswith("net-") and net["edges"] == 24 and net["name"] == "grid 3x3"
    assert client.get(f"/v1/networks/{net['id']}").json() == net
    assert net["id"] in [n["id"] for n in client.get("/v1/networks").json()["data"]]
    created = client.post("/v1/runs", json=run_on(net["id"]))
    assert created.status_code == 202, created.text
    done = wait_final(client, created.json()["id"])
    assert done["status"] == "succeeded", done["error"]
    metrics = client.get(f"/v1/runs/{done['id']}/metrics").json()
    assert metrics["max_sumo_position_mismatch_m"] < 1e-3


def test_a_broken_network_is_refused_with_the_parsers_message(client, tmp_path):
    r = client.post("/v1/networks", json={"name": "cut", "net_xml": grid(tmp_path, 3)[:3000]})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "net_xml"] and "not well-formed" in r.json()["detail"][0]["msg"]


def test_a_network_sumo_rejects_is_refused_with_sumos_message(client):
    lane = '<lane id="e_0" index="0" speed="10" length="5" shape="0,0 5,0"/>'
    bad = f'<net version="1.20"><edge id="e" from="a" to="b">{lane}</edge></net>'
    r = client.post("/v1/networks", json={"name": "no junctions", "net_xml": bad})
    assert r.status_code == 422 and "SUMO refused it" in r.text, r.text


def test_a_network_over_the_size_limit_is_refused(client, tmp_path):
    big = grid(tmp_path, 6)
    assert len(big) > LIMIT
    r = client.post("/v1/networks", json={"name": "big", "net_xml": big})
    assert r.status_code == 413 and str(LIMIT) in r.text


def test_a_run_naming_an_unknown_network_or_a_file_is_refused_at_submission(client):
    r = client.post("/v1/runs", json=run_on("net-0123456789abcdef0123456789abcdef"))
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "sumo", "network"] and "unknown network" in r.text
    r = client.post("/v1/runs", json=run_on("/etc/hosts.net.xml"))
    assert r.status_code == 422 and "not by path" in r.text
    assert r.json()["detail"][0]["loc"] == ["body", "sumo", "network"]
    routed = run_on("highway")
    routed["set"] = {**routed["set"], "sumo.route": "main", "sumo.routes": ["/etc/hosts.rou.xml"]}
    r = client.post("/v1/runs", json=routed)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "sumo", "routes"]
    assert "route files come here with their network" in r.text
    assert client.get("/v1/runs").json()["count"] <= 1, "nothing refused was queued"
