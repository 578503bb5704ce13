"""Uploaded SUMO networks: checked by the parser and by SUMO itself before anything can name them."""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path

from fastapi import APIRouter, HTTPException, Response

from platoon.backends.sumo.road import Road
from platoon.errors import NetworkError
from services import crud
from services.api.deps import CallerDep, EngineDep, PageDep, SettingsDep
from services.api.responses import unprocessable
from services.api.routes.scenarios import LOCATION, answer_allow
from services.models import NetworkCreate, NetworkPublic, NetworksPublic

router = APIRouter(prefix="/v1", tags=["networks"])

SUMO_CHECK_S = 60.0  # [s] how long SUMO may take to load an uploaded network


def public(row) -> NetworkPublic:
    return NetworkPublic(
        id=row.id,
        name=row.name,
        size_bytes=row.size_bytes,
        edges=row.edges,
        routes=json.loads(row.routes),
        created_at=row.created_at,
    )


def sumo_loads(folder: Path, net: Path, routes: Path | None) -> str | None:
    """SUMO's own complaint about the network (and routes), or None when it loads them."""
    from platoon.backends.sumo.world import sumo_binary  # the SUMO wheel: only when a network arrives

    cmd = [sumo_binary(), "--net-file", str(net), "--end", "0", "--no-step-log", "true", "--no-warnings", "true"]
    if routes is not None:
        cmd += ["--route-files", str(routes)]
    try:
        proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=SUMO_CHECK_S, check=False)
    except subprocess.TimeoutExpired:
        return f"SUMO did not load the network within {SUMO_CHECK_S:g} s"
    if proc.returncode != 0:
        said = [ln for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip() and "SUMO_HOME" not in ln]
        return "SUMO refused it: " + " ".join(said)[-2000:]
    return None


@router.post(
    "/networks",
    response_model=NetworkPublic,
    status_code=201,
    responses={
        201: {"description": "stored; ``Location`` is the network", "headers": LOCATION},
        413: {"description": "network over the size limit"},
        422: {"description": "not a usable network"},
    },
)
def create_network(
    response: Response, engine: EngineDep, settings: SettingsDep, _: CallerDep, body: NetworkCreate
) -> NetworkPublic:
    size = len(body.net_xml.encode()) + len((body.routes_xml or "").encode())
    if size > settings.max_network_bytes:
        raise HTTPException(
            status_code=413, detail=f"network of {size} bytes over the limit of {settings.max_network_bytes}"
        )
    network_id = f"net-{uuid.uuid4().hex}"
    root = settings.networks_dir
    root.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".upload-", dir=root))
    try:
        net = staging / f"{network_id}.net.xml"
        net.write_text(body.net_xml, encoding="utf-8")
        try:
            road = Road.parse(net)
        except NetworkError as exc:
            raise unprocessable(str(exc).replace(net.name, "net_xml"), "body", "net_xml") from None
        routes, route_ids = None, []
        if body.routes_xml is not None:
            routes = staging / "routes.rou.xml"
            routes.write_text(body.routes_xml, encoding="utf-8")
            try:
                route_ids = [r.get("id") for r in ET.fromstring(body.routes_xml).iter("route") if r.get("id")]
            except ET.ParseError as exc:
                raise unprocessable(f"not well-formed XML: {exc}", "body", "routes_xml") from None
        if (why := sumo_loads(staging, net, routes)) is not None:
            raise unprocessable(why, *(["body", "net_xml"] if routes is None else ["body"]))
        # Only a network SUMO loaded becomes visible under its id.
        staging.rename(root / network_id)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    row = crud.create_network(
        engine=engine, network_id=network_id, name=body.name, size=size, edges=len(road.edges), routes=route_ids
    )
    response.headers["Location"] = str(router.url_path_for("get_network", network_id=network_id))
    return public(row)


@router.get("/networks", response_model=NetworksPublic)
def list_networks(
    engine: EngineDep,
    _: CallerDep,
    page: PageDep,
) -> NetworksPublic:
    rows, count = crud.list_networks(engine=engine, limit=page.limit, offset=page.offset)
    return NetworksPublic(data=[public(r) for r in rows], count=count)


@router.get("/networks/{network_id}", response_model=NetworkPublic, responses={404: {}})
def get_network(network_id: str, engine: EngineDep, _: CallerDep) -> NetworkPublic:
    row = crud.get_network(engine=engine, network_id=network_id)
    if row is None:
        raise HTTPException(status_code=404, detail=f"no network {network_id!r}")
    return public(row)


answer_allow(router)
