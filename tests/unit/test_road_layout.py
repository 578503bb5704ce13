"""The route layout's pure parts: lengths through junctions, the curvature limit, the braking envelope."""

import math

import numpy as np
import pytest

from platoon.backends.sumo.bridge import _changes_lane
from platoon.backends.sumo.road import SAMPLE_M, Lane, Road, RoadPath
from platoon.errors import RouteNotDrivableError


def straight(lane_id: str, x0: float, length: float, speed: float) -> Lane:
    return Lane(lane_id, length, speed, np.array([[x0, 0.0], [x0 + length, 0.0]]))


def road() -> Road:
    arc = np.array([[100 + 50 * math.sin(t), 50 * (1 - math.cos(t))] for t in np.linspace(0, math.pi / 2, 31)])
    lanes = {
        "a_0": straight("a_0", 0.0, 100.0, 30.0),
        ":j_0_0": Lane(":j_0_0", 50 * math.pi / 2, 30.0, arc),
        "b_0": Lane("b_0", 400.0, 10.0, np.array([[150.0, 50.0], [150.0, 450.0]])),
    }
    links = {("a", 0, "b"): [(0, ":j_0_0")], (":j_0", 0, "b"): [(0, None)]}
    return Road(lanes, {"a": 1, "b": 1}, links)


def test_junction_lanes_count_in_the_route_positions():
    path = RoadPath.build(road(), ["a", "b"], 0)
    assert [ln.id for ln in path.lanes] == ["a_0", ":j_0_0", "b_0"]
    assert path.normal.tolist() == [True, False, True]
    assert path.lap == pytest.approx(100.0 + 25 * math.pi + 400.0)
    assert path.locate(120.0)[0] == 1 and path.locate(200.0) == (2, pytest.approx(200.0 - 100 - 25 * math.pi), 0)


def test_a_missing_connection_names_the_edge():
    r = road()
    broken = Road(r.lanes, {**r.edges, "c": 1}, r.links)
    with pytest.raises(RouteNotDrivableError, match="edge 'b' has no connection to the route's next edge 'c'"):
        RoadPath.build(broken, ["a", "b", "c"], 0)


def test_the_curvature_limit_of_an_arc_is_sqrt_of_a_lat_times_radius():
    path = RoadPath.build(road(), ["a", "b"], 0)
    limit = path.limits(2.0)
    inside = slice(int(110 / SAMPLE_M), int((100 + 25 * math.pi - 10) / SAMPLE_M))
    assert limit[inside] == pytest.approx(math.sqrt(2.0 * 50.0), rel=1e-3)
    assert limit[:90].min() == 30.0 and limit[-100:].max() == 10.0


def test_the_envelope_is_the_braking_parabola_to_each_limit():
    path = RoadPath.build(road(), ["a", "b"], 0)
    limit = path.limits(np.inf)
    env = path.envelope(limit, 1.5)
    start_b = int(np.ceil(path.starts[2] / SAMPLE_M))
    s = np.arange(start_b) * SAMPLE_M
    expected = np.minimum(30.0, np.sqrt(10.0**2 + 2 * 1.5 * (start_b * SAMPLE_M - s)))
    assert env[:start_b] == pytest.approx(expected, abs=0.05)
    assert np.all(env <= limit + 1e-12)


def test_a_follower_is_crossing_where_its_front_and_its_predecessors_lie_on_different_lanes():
    # Lanes a_0 [0, 100), the junction [100, 178.54), b_0 [178.54, 578.54) m; driven twice. Each pair is a
    # follower and the vehicle ahead of it, the follower's front taken 1 m back and its predecessor's 1 m on.
    r = road()
    path = RoadPath.build(Road(r.lanes, r.edges, {**r.links, ("b", 0, "a"): [(0, None)]}), ["a", "b"], 0, 2)
    pairs = [(50.0, 60.0), (95.0, 105.0), (98.5, 99.5), (200.0, 300.0), (570.0, 585.0), (590.0, 600.0)]
    p = np.array([x for pair in pairs for x in pair])
    members = np.arange(0, p.size, 2)
    ahead = np.arange(p.size) + 1
    out = np.zeros(p.size, dtype=bool)
    _changes_lane(p, members, ahead, path.starts, path.lap, 1.0, out)
    # Within a_0; a_0 and the junction; the same, by the margin alone; within b_0; b_0 and the next
    # lap's a_0; within that a_0.
    assert out[members].tolist() == [False, True, True, False, True, False]
    assert not out[members + 1].any()
