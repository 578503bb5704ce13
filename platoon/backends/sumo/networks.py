"""The SUMO networks a scenario can name: built-ins, registered folders, files; their rebuild; the route file.

Nothing here starts SUMO: reading a network's routes (to validate a
scenario) and writing the route file of a run are plain XML.
"""

from __future__ import annotations

import importlib.resources
import os
import re
import subprocess
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from platoon.backends.sumo.road import Road, RoadPath, edge_of
from platoon.errors import NetworkError, SimulatorError
from platoon.scenario.platoon import PlatoonScenario

NAME = re.compile(r"[a-z][a-z0-9_-]*")


NETWORKS_ENV = "PLATOON_NETWORKS"
"""Environment variable: folders (``os.pathsep``-separated) of further networks named like the built-ins."""

FILES_ENV = "PLATOON_NETWORK_FILES"
"""Environment variable: ``refuse`` where scenarios may not name files (the service, which reads no client's paths)."""

NetworkRef = str
"""A network as a scenario names it: a built-in's or registered folder's name, or a path to a ``.net.xml``."""


def networks_dir() -> Path:
    """The folder of the built-in networks, one sub-folder per network."""
    return Path(str(importlib.resources.files("platoon.sumo_nets")))


def registered_dirs() -> list[Path]:
    """Folders searched for networks by name: those of :data:`NETWORKS_ENV`, then the built-ins'."""
    extra = [Path(p) for p in os.environ.get(NETWORKS_ENV, "").split(os.pathsep) if p]
    return [*extra, networks_dir()]


def is_path(ref: NetworkRef) -> bool:
    """Whether a scenario names its network by file rather than by name."""
    return ref.endswith(".net.xml")


def _named(folder: Path) -> dict[str, Path]:
    if not folder.is_dir():
        return {}
    return {p.name: p for p in folder.iterdir() if NAME.fullmatch(p.name) and (p / f"{p.name}.net.xml").is_file()}


def available() -> list[str]:
    """Names of every network a scenario can name: the built-ins and the registered folders'."""
    return sorted({name for folder in registered_dirs() for name in _named(folder)})


@dataclass(frozen=True)
class Network:
    """One network: its files and the routes scenarios can name.

    Attributes
    ----------
    name : str
    net_file : Path
    routes_files : tuple of Path
        Route files read beside the network (background flows name their routes there).
    config_file : Path or None
        The netconvert configuration that rebuilds a built-in.
    routes : dict of str to list of str
        Route id to its edges (a repeated route lists its edges once).
    repeats : dict of str to int
        How often each route's edges are driven in turn.
    """

    name: str
    net_file: Path
    routes_files: tuple[Path, ...]
    config_file: Path | None
    routes: dict[str, list[str]]
    repeats: dict[str, int]

    def road(self) -> Road:
        """The parsed network (cached while the file is unchanged)."""
        return Road.parse(self.net_file)


def network(ref: NetworkRef, routes: Sequence[str | Path] = ()) -> Network:
    """A network by name (registered folders first, then the built-ins) or by path, with extra route files.

    Names never reach the file system as paths; a path names its own file.

    Raises
    ------
    NetworkError
        For an unknown name, a missing file, or a route file that does not parse.
    """
    if os.environ.get(FILES_ENV) == "refuse" and is_path(ref):
        raise NetworkError("a network is named here by its name or the id POST /v1/networks returned, not by path")
    if os.environ.get(FILES_ENV) == "refuse" and routes:
        # "route file" in the words: the scenario's check names sumo.routes for them.
        raise NetworkError("route files come here with their network (POST /v1/networks), not by path")
    if is_path(ref):
        net_file = Path(ref)
        if not net_file.is_file():
            raise NetworkError(f"no network file {ref!r}")
        name, folder, config = net_file.name.removesuffix(".net.xml"), None, None
    else:
        found = next((f[ref] for f in map(_named, registered_dirs()) if ref in f), None)
        if found is None:
            raise NetworkError(f"unknown network {ref!r}; known: {available()}")
        name, folder = ref, found
        net_file, config = folder / f"{ref}.net.xml", folder / f"{ref}.netccfg"
    files = [folder / "routes.rou.xml"] if folder is not None and (folder / "routes.rou.xml").is_file() else []
    files += [Path(r) for r in routes]
    ids, repeats = {}, {}
    for f in files:
        try:
            root = ET.parse(f).getroot()
        except (OSError, ET.ParseError) as exc:
            raise NetworkError(f"route file {f.name}: {exc}") from None
        for el in root.iter("route"):
            if el.get("id") and el.get("edges"):
                ids[el.get("id")] = el.get("edges").split()
                repeats[el.get("id")] = 1 + int(el.get("repeat", "0"))
    return Network(name, net_file, tuple(files), config if config and config.is_file() else None, ids, repeats)


def route_of(net: Network, route: str | Sequence[str]) -> tuple[list[str], int]:
    """The edges and repeat count of a route given by id or as its list of edges."""
    if isinstance(route, str):
        if route not in net.routes:
            raise NetworkError(f"no route {route!r} in network {net.name!r}; known: {sorted(net.routes)}")
        return net.routes[route], net.repeats[route]
    return list(route), 1


def road_path(net: Network, route: str | Sequence[str], lane: int) -> RoadPath:
    """The route laid out for ``lane``; :class:`RouteBroken` where it cannot be driven in that lane."""
    edges, repeats = route_of(net, route)
    return RoadPath.build(net.road(), edges, lane, repeats)


def rebuild(name: str, out: Path) -> Path:
    """Run the network's netconvert configuration, writing the result to ``out``."""
    from platoon.backends.sumo.world import netconvert_binary  # imports SUMO's wheel: only when rebuilding

    net = network(name)
    if net.config_file is None:
        raise NetworkError(f"network {name!r} has no netconvert configuration to rebuild it from")
    proc = subprocess.run(
        [str(netconvert_binary()), "-c", str(net.config_file), "--output-file", str(out.resolve())],
        cwd=net.config_file.parent,
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise NetworkError(f"netconvert failed for {name!r}: {proc.stderr.strip()}")
    return out


def topology_signature(net_file: Path) -> dict:
    """What makes two networks equivalent: edges, lanes (length, speed, shape) and connections."""
    root = ET.parse(net_file).getroot()
    lanes = {}
    for edge in root.iter("edge"):
        if edge.get("function") == "internal":
            continue
        for lane in edge.iter("lane"):
            lanes[lane.get("id")] = (lane.get("length"), lane.get("speed"), lane.get("shape"))
    connections = sorted(
        (c.get("from"), c.get("to"), c.get("fromLane"), c.get("toLane"))
        for c in root.iter("connection")
        if not c.get("from", "").startswith(":")
    )
    return {"lanes": lanes, "connections": connections}


def departure(path: RoadPath, route: list[str], position: float, vid: str) -> tuple[list[str], float, int]:
    """Edges from the one containing route ``position`` [m] on, the position on that edge, and the repeat count.

    Raises
    ------
    SimulatorError
        When the position is off the route or inside a junction, where SUMO cannot insert a vehicle.
    """
    try:
        k, on_lane, laps_done = path.locate(position)
    except NetworkError as exc:
        raise SimulatorError(f"member {vid!r} cannot be inserted: {exc}") from None
    if not path.normal[k]:
        lane = path.lanes[k]
        raise SimulatorError(
            f"member {vid!r} would start {on_lane:.3g} m into junction lane {lane.id!r} (route position "
            f"{position:g} m, {lane.length:.3g} m long); SUMO inserts vehicles on edges only: move the platoon"
        )
    edge = edge_of(path.lanes[k].id)[0]
    at = sum(1 for j in range(k) if path.normal[j])
    rotated = route[at:] + (route[:at] if path.repeats > 1 else [])
    assert rotated[0] == edge
    return rotated, on_lane, max(path.repeats - laps_done - 1, 0)


def member_routes(scenario: PlatoonScenario, net: Network, positions: np.ndarray, speeds: np.ndarray) -> str:
    """The route file of the platoon members, each on its own vType, and of the background flows."""
    ss = scenario.sumo
    route, _ = route_of(net, ss.route)
    root = ET.Element("routes")
    for v in scenario.vehicles:
        vt = ET.SubElement(
            root,
            "vType",
            id=f"platoon-{v.id}",
            length=f"{v.length}",
            minGap="0",
            maxSpeed="100",
            accel="10",
            decel="10",
            emergencyDecel="20",
            sigma="0",
            speedFactor="1",
            mass=f"{v.mass}",
            vClass=v.vclass,
            color="0,0.6,1",
        )
        if v.emission_class is not None:
            vt.set("emissionClass", v.emission_class)
        for key in ("tau", "air_density", "frontal_area", "drag_coefficient", "mechanical_drag"):
            ET.SubElement(vt, "param", key=key, value=f"{getattr(v, key)}")
    for k, flow in enumerate(ss.background):
        ET.SubElement(
            root,
            "vType",
            id=f"background-{k}",
            length=f"{flow.length}",
            maxSpeed=f"{flow.max_speed}",
            color="0.6,0.6,0.6",
        )
    paths: dict[int, RoadPath] = {}
    for v, p, s in zip(scenario.vehicles, positions, speeds, strict=True):
        lane = ss.lane if v.lane is None else v.lane
        if lane not in paths:
            paths[lane] = road_path(net, ss.route, lane)
        edges, pos, repeat = departure(paths[lane], route, float(p), v.id)
        attrs = {"id": f"platoon-{v.id}", "edges": " ".join(edges)}
        if repeat:
            attrs["repeat"] = str(repeat)
        ET.SubElement(root, "route", **attrs)
        ET.SubElement(
            root,
            "vehicle",
            id=v.id,
            type=f"platoon-{v.id}",
            route=f"platoon-{v.id}",
            depart="0",
            departPos=f"{pos:.9f}",
            departSpeed=f"{s:.9f}",
            departLane=str(lane),
            insertionChecks="none",
        )
    for k, flow in enumerate(ss.background):
        end = scenario.duration if flow.end is None else flow.end
        ET.SubElement(
            root,
            "flow",
            id=f"background-{k}",
            type=f"background-{k}",
            route=flow.route,
            begin=f"{flow.begin}",
            end=f"{end}",
            vehsPerHour=f"{flow.vehs_per_hour}",
            departLane=str(flow.lane),
            departSpeed=str(flow.speed),
        )
    return ET.tostring(root, encoding="unicode")
