"""The SUMO networks shipped in ``sumo_nets/``, chosen by name; their rebuild; the members' route file.

Nothing here starts SUMO: reading a network's routes (to validate a
scenario) and writing the route file of a run are plain XML.
"""

from __future__ import annotations

import importlib.resources
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from platoon.errors import NetworkError, SimulatorError
from platoon.scenario.platoon import PlatoonScenario


def networks_dir() -> Path:
    """The folder holding one sub-folder per network."""
    return Path(str(importlib.resources.files("platoon.sumo_nets")))


def available() -> list[str]:
    """Names of the shipped networks."""
    return sorted(p.name for p in networks_dir().iterdir() if (p / f"{p.name}.net.xml").is_file())


@dataclass(frozen=True)
class Network:
    """One network: its files and the routes scenarios can name.

    Attributes
    ----------
    name : str
    net_file, routes_file, config_file : Path
    routes : dict of str to list of str
        Route id to its edges (a repeated route lists its edges once).
    repeats : dict of str to int
        How often each route's edges are driven in turn.
    """

    name: str
    net_file: Path
    routes_file: Path
    config_file: Path
    routes: dict[str, list[str]]
    repeats: dict[str, int]


def network(name: str) -> Network:
    """Look a network up by name; names never reach the file system as paths."""
    if name not in available():
        raise NetworkError(f"unknown network {name!r}; known: {available()}")
    folder = networks_dir() / name
    routes_file = folder / "routes.rou.xml"
    routes, repeats = {}, {}
    for el in ET.parse(routes_file).getroot().iter("route"):
        routes[el.get("id")] = el.get("edges").split()
        repeats[el.get("id")] = 1 + int(el.get("repeat", "0"))
    return Network(name, folder / f"{name}.net.xml", routes_file, folder / f"{name}.netccfg", routes, repeats)


def rebuild(name: str, out: Path) -> Path:
    """Run the network's netconvert configuration, writing the result to ``out``."""
    from platoon.backends.sumo.world import netconvert_binary  # imports SUMO's wheel: only when rebuilding

    net = network(name)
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


def lane_lengths(net_file: Path) -> dict[str, float]:
    """Length of each normal edge's first lane [m]."""
    out = {}
    for edge in ET.parse(net_file).getroot().iter("edge"):
        if edge.get("function") != "internal":
            lane = edge.find("lane")
            out[edge.get("id")] = float(lane.get("length"))
    return out


def departure(net: Network, route_id: str, position: float) -> tuple[list[str], float, int]:
    """Edges from the one containing ``position`` [m] on, the position on that edge, and the repeat count."""
    edges = net.routes[route_id]
    lengths = lane_lengths(net.net_file)
    lap = sum(lengths[e] for e in edges)
    repeats = net.repeats[route_id]
    if not 0 <= position < lap * repeats:
        raise SimulatorError(
            f"a member cannot be inserted: route position {position:g} m is off route {route_id!r} "
            f"(0 to {lap * repeats:g} m)"
        )
    offset = position % lap
    laps_done = int(position // lap)
    start = 0.0
    for k, e in enumerate(edges):
        if offset < start + lengths[e]:
            rotated = edges[k:] + (edges[:k] if repeats > 1 else [])
            return rotated, offset - start, max(repeats - laps_done - 1, 0)
        start += lengths[e]
    raise AssertionError("unreachable: offset lies inside the lap")


def member_routes(scenario: PlatoonScenario, net: Network, positions: np.ndarray, speeds: np.ndarray) -> str:
    """The route file of the platoon members, each on its own vType, and of the background flows."""
    ss = scenario.sumo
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
            color="0,0.6,1",
        )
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
    for v, p, s in zip(scenario.vehicles, positions, speeds, strict=True):
        edges, pos, repeat = departure(net, ss.route, float(p))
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
            departLane=str(ss.lane if v.lane is None else v.lane),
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
