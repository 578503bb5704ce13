"""The route layout's pure parts: lengths through junctions, the curvature limit, the braking envelope."""

import math

import numpy as np
import pytest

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
