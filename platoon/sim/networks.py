"""The SUMO networks shipped in ``sumo_nets/``, chosen by name, and their rebuild."""

from __future__ import annotations

import importlib.resources
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import sumo

from platoon.errors import PlatoonError


class NetworkError(PlatoonError, ValueError):
    """An unknown network or route, or a network that does not rebuild."""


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
        raise NetworkError(f"sumo.network: unknown network {name!r}; known: {available()}")
    folder = networks_dir() / name
    routes_file = folder / "routes.rou.xml"
    routes, repeats = {}, {}
    for el in ET.parse(routes_file).getroot().iter("route"):
        routes[el.get("id")] = el.get("edges").split()
        repeats[el.get("id")] = 1 + int(el.get("repeat", "0"))
    return Network(name, folder / f"{name}.net.xml", routes_file, folder / f"{name}.netccfg", routes, repeats)


def netconvert_binary() -> Path:
    """``netconvert`` of the eclipse-sumo wheel."""
    return Path(sumo.SUMO_HOME) / "bin" / "netconvert"


def rebuild(name: str, out: Path) -> Path:
    """Run the network's netconvert configuration, writing the result to ``out``."""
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
