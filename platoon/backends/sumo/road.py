"""A route as the platoon drives it: the lanes it follows through every junction, its length and its limits.

SUMO measures a vehicle's progress (``getDistance``) and its radar gap
(``getLeader``) along the lanes it drives, junction (internal) lanes
included. :class:`RoadPath` lays the route out the same way for one lane
index, so that a route position [m] here, SUMO's odometer and SUMO's radar
all agree on any network. Building it checks that the route is drivable in
that lane with lane changes off: every junction on the way must connect the
lane the platoon is on to the next edge of the route.

The road's limits along the route are the lanes' speed limits and a
curvature limit ``sqrt(a_lat / kappa)`` from the lane shapes (junction
lanes carry netconvert's own turning speed as their limit as well).
:meth:`RoadPath.envelope` turns them into the highest speed from which a
vehicle can still slow down to every limit ahead at a comfortable
deceleration: looking ahead exactly as far as that braking needs.

Everything here is plain XML and numpy; nothing starts SUMO.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from platoon.errors import NetworkError, RouteNotDrivableError

SAMPLE_M = 1.0  # [m] spacing of the limit profile along the route


@dataclass(frozen=True)
class Lane:
    """One lane of the network: SUMO's ``length`` [m], ``speed`` limit [m/s] and centre-line shape [m]."""

    id: str
    length: float
    speed: float
    shape: np.ndarray


@dataclass(frozen=True)
class Road:
    """The parts of a ``.net.xml`` a route needs: lanes, normal edges' lane counts and the connections."""

    lanes: dict[str, Lane]
    edges: dict[str, int]
    links: dict[tuple[str, int, str], list[tuple[int, str | None]]]

    @classmethod
    def parse(cls, net_file: Path) -> Road:
        """Read a network; :class:`NetworkError` with the parser's message when it is not a SUMO network."""
        return _parse(net_file.resolve(), net_file.stat().st_mtime_ns)


@functools.lru_cache(maxsize=8)
def _parse(net_file: Path, _mtime_ns: int) -> Road:
    try:
        root = ET.parse(net_file).getroot()
    except ET.ParseError as exc:
        raise NetworkError(f"{net_file.name} is not well-formed XML: {exc}") from None
    if root.tag != "net":
        raise NetworkError(f"{net_file.name} is not a SUMO network (its root is <{root.tag}>, not <net>)")
    lanes: dict[str, Lane] = {}
    edges: dict[str, int] = {}
    for edge in root.iter("edge"):
        own = edge.findall("lane")
        if edge.get("function") not in ("internal", "crossing", "walkingarea"):
            edges[edge.get("id")] = len(own)
        for lane in own:
            try:
                shape = np.array([[float(c) for c in xy.split(",")[:2]] for xy in lane.get("shape", "").split()])
                lanes[lane.get("id")] = Lane(lane.get("id"), float(lane.get("length")), float(lane.get("speed")), shape)
            except (TypeError, ValueError):
                raise NetworkError(
                    f"{net_file.name}: lane {lane.get('id')!r} lacks a valid length, speed or shape"
                ) from None
    if not edges:
        raise NetworkError(f"{net_file.name} has no edges")
    links: dict[tuple[str, int, str], list[tuple[int, str | None]]] = {}
    for c in root.iter("connection"):
        try:
            key = (c.get("from"), int(c.get("fromLane")), c.get("to"))
            links.setdefault(key, []).append((int(c.get("toLane")), c.get("via")))
        except (TypeError, ValueError):
            raise NetworkError(f"{net_file.name}: a connection from {c.get('from')!r} lacks its lanes") from None
    return Road(lanes, edges, links)


def edge_of(lane_id: str) -> tuple[str, int]:
    edge, _, index = lane_id.rpartition("_")
    return edge, int(index)


@dataclass(frozen=True)
class RoadPath:
    """A route laid out lane by lane for one starting lane index.

    Attributes
    ----------
    lanes : list of Lane
        Every lane driven in one lap, normal and internal, in order.
    starts : (k,) ndarray
        Route position [m] where each lane begins.
    normal : (k,) ndarray of bool
        Which lanes belong to the route's own edges (a vehicle can depart there).
    lap : float
        Length of one lap [m], the junction back to the first edge included when the route repeats.
    repeats : int
        How often the lap is driven.
    """

    lanes: list[Lane]
    starts: np.ndarray
    normal: np.ndarray
    lap: float
    repeats: int

    @classmethod
    def build(cls, road: Road, edges: list[str], lane: int, repeats: int = 1) -> RoadPath:
        """Follow ``edges`` from ``lane`` through every junction.

        Raises
        ------
        RouteNotDrivableError
            Naming the edge whose lane does not continue to the next edge, or an edge the network lacks.
        """
        missing = [e for e in edges if e not in road.edges]
        if missing:
            raise RouteNotDrivableError(missing[0], f"the route names edge {missing[0]!r}, which the network lacks")
        order = edges + edges[:1] if repeats > 1 else edges
        lanes: list[Lane] = []
        normal: list[bool] = []
        current = lane
        for k, edge in enumerate(order):
            if k == len(edges):
                break  # back at the first edge: the lap is closed
            if current >= road.edges[edge]:
                raise RouteNotDrivableError(
                    edge,
                    f"edge {edge!r} has {road.edges[edge]} lane(s); the platoon drives lane {current}",
                    no_lane=True,
                )
            lanes.append(road.lanes[f"{edge}_{current}"])
            normal.append(True)
            if k + 1 == len(order):
                break
            after = order[k + 1]
            options = road.links.get((edge, current, after))
            if not options:
                serving = sorted(i for (e, i, t) in road.links if e == edge and t == after)
                raise RouteNotDrivableError(
                    edge,
                    f"lane {current} of edge {edge!r} has no connection to the route's next edge {after!r} "
                    f"(lane changes are off; lanes that connect: {serving or 'none'})",
                )
            to_lane, via = min(options, key=lambda o: (o[0] != current, o[0]))
            while via:
                lanes.append(road.lanes[via])
                normal.append(False)
                inner, index = edge_of(via)
                onward = road.links.get((inner, index, after))
                via = onward[0][1] if onward else None
            current = to_lane
        lengths = np.array([ln.length for ln in lanes])
        starts = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))
        return cls(lanes, starts, np.array(normal), float(lengths.sum()), repeats)

    @property
    def length(self) -> float:
        """The whole route's length [m], every lap."""
        return self.lap * self.repeats

    def locate(self, position: float) -> tuple[int, float, int]:
        """The lane containing route position ``position`` [m], the position on it and the laps already done."""
        if not 0 <= position < self.length:
            raise NetworkError(f"route position {position:g} m is off the route (0 to {self.length:g} m)")
        laps, offset = divmod(position, self.lap)
        k = int(np.searchsorted(self.starts, offset, side="right") - 1)
        return k, float(offset - self.starts[k]), int(laps)

    def limits(self, max_lateral_accel: float) -> np.ndarray:
        """The speed limit every :data:`SAMPLE_M` along one lap [m/s]: the lane's, and the curvature's.

        Curvature is that of the circle through each vertex of the lanes' shapes
        and its two neighbours; a straight lane has none.
        """
        n = max(int(np.ceil(self.lap / SAMPLE_M)), 1)
        s = np.arange(n) * SAMPLE_M
        k = np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.lanes) - 1)
        limit = np.array([ln.speed for ln in self.lanes])[k]
        points, where = [], []
        for ln, start in zip(self.lanes, self.starts, strict=True):
            if len(ln.shape) < 2:
                continue
            seg = np.linalg.norm(np.diff(ln.shape, axis=0), axis=1)
            along = np.concatenate(([0.0], np.cumsum(seg)))
            scale = ln.length / along[-1] if along[-1] > 0 else 0.0
            points.append(ln.shape)
            where.append(start + along * scale)
        if points:
            xy, sw = np.concatenate(points), np.concatenate(where)
            step = np.diff(xy, axis=0)
            keep = np.concatenate(([True], np.linalg.norm(step, axis=1) > 1e-6))
            xy, sw = xy[keep], sw[keep]
            if len(xy) >= 3:
                # Menger curvature: the circle through each vertex and its neighbours, exact on a sampled arc.
                a, b, c = xy[:-2], xy[1:-1], xy[2:]
                cross = np.abs((b - a)[:, 0] * (c - b)[:, 1] - (b - a)[:, 1] * (c - b)[:, 0])
                sides = np.linalg.norm(b - a, axis=1) * np.linalg.norm(c - b, axis=1) * np.linalg.norm(c - a, axis=1)
                kappa = 2.0 * cross / np.maximum(sides, 1e-12)
                seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
                # Each vertex's curvature holds over the halves of its two segments.
                lo = sw[1:-1] - 0.5 * seg[:-1]
                hi = sw[1:-1] + 0.5 * seg[1:]
                for a0, b0, kap in zip(lo, hi, kappa, strict=True):
                    if kap > 1e-9:
                        sl = slice(max(int(np.floor(a0 / SAMPLE_M)), 0), min(int(np.ceil(b0 / SAMPLE_M)) + 1, n))
                        limit[sl] = np.minimum(limit[sl], np.sqrt(max_lateral_accel / kap))
        return limit

    def envelope(self, limit: np.ndarray, decel: float) -> np.ndarray:
        """Highest speed at each sample [m/s] from which ``decel`` [m/s^2] still meets every limit ahead.

        ``v(s) = min(limit(s), sqrt(v(s + ds)^2 + 2 decel ds))``, swept backwards;
        a repeated route is swept over two laps so that its end sees its start.
        """
        laps = 2 if self.repeats > 1 else 1
        lim = np.tile(limit, laps)
        out = np.empty_like(lim)
        out[-1] = lim[-1]
        rise = 2.0 * decel * SAMPLE_M
        for i in range(len(lim) - 2, -1, -1):
            out[i] = min(lim[i], np.sqrt(out[i + 1] ** 2 + rise))
        return out[: len(limit)]

    def sample(self, profile: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """``profile`` (one value per sample of a lap) at route ``positions`` [m]."""
        s = np.mod(positions, self.lap) if self.repeats > 1 else np.clip(positions, 0.0, self.lap)
        return profile[np.clip((s / SAMPLE_M).astype(int), 0, len(profile) - 1)]
