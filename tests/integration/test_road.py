"""Platoons on networks a user brings: grids made by netgenerate, a curved road made by netconvert.

Every network here is built in the test by the SUMO wheel's own tools; every
run drives real SUMO through libsumo.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from platoon.backends.sumo.networks import available as network_names
from platoon.backends.sumo.networks import network, road_path
from platoon.backends.sumo.world import netconvert_binary
from platoon.errors import ScenarioError
from platoon.run import run
from platoon.scenario.load import load_scenario, read_source

pytestmark = pytest.mark.sumo

GRID_ROUTE = ["A0A1", "A1B1", "B1B2", "B2C2", "C2C3", "C3D3"]  # a staircase: right, left, right, left, right
BEND_RADIUS = 150.0  # [m]


def tool(name: str) -> str:
    return str(netconvert_binary().with_name(name))


def netgenerate(folder: Path, lanes: int) -> Path:
    out = folder / f"grid{lanes}.net.xml"
    args = ["--grid", "--grid.number", "4", "--grid.length", "200", "--default.speed", "20"]
    args += ["--default.lanenumber", str(lanes), "--no-turnarounds", "-o", str(out)]
    subprocess.run([tool("netgenerate"), *args], check=True, capture_output=True)
    return out


@pytest.fixture(scope="module")
def nets(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("nets")
    arc = [k * math.pi / 48 for k in range(25)]
    bend = " ".join(f"{1000 + BEND_RADIUS * math.sin(t):.3f},{BEND_RADIUS * (1 - math.cos(t)):.3f}" for t in arc)
    (folder / "curve.nod.xml").write_text(
        '<nodes><node id="n0" x="0" y="0"/><node id="n1" x="1000" y="0"/>'
        '<node id="n2" x="1150" y="150"/><node id="n3" x="1150" y="1650"/></nodes>'
    )
    (folder / "curve.edg.xml").write_text(
        '<edges><edge id="straight" from="n0" to="n1" numLanes="2" speed="30"/>'
        f'<edge id="bend" from="n1" to="n2" numLanes="2" speed="30" shape="{bend}"/>'
        '<edge id="slow" from="n2" to="n3" numLanes="2" speed="15"/></edges>'
    )
    curve = folder / "curve.net.xml"
    subprocess.run(
        [
            tool("netconvert"),
            "-n",
            str(folder / "curve.nod.xml"),
            "-e",
            str(folder / "curve.edg.xml"),
            "-o",
            str(curve),
        ],
        check=True,
        capture_output=True,
    )
    return {"grid": netgenerate(folder, 1), "grid2": netgenerate(folder, 2), "curve": curve}


def scenario(net: Path, route: list[str], speed: float, duration: float, position: float = 60.0, **sumo) -> dict:
    data = read_source("hu2020-platoon-pf")
    data.update(backend="sumo", duration=duration)
    data["sumo"] = {"network": str(net), "route": route, "step_length": 0.1, **sumo}
    data["initial"]["leader"] = {"position": position, "speed": speed, "acceleration": 0.0}
    data["integrator"]["record_interval"] = 0.1
    return data


def agrees_with_sumo(r) -> None:
    m = r.metrics
    assert r.status == "succeeded", r.message
    assert m["sumo_collisions"] == [] and m["teleported_members"] == []
    assert m["max_sumo_position_mismatch_m"] < 1e-3
    assert m["max_radar_gap_mismatch_m"] < 1e-2
    # The thesis's 1 m bumper gaps are below any time-gap threshold; nothing else may be found.
    seen = {v["condition"] for v in m["violations"]}
    assert seen <= {"time_gap", "ttc"}, m["violations"]
    gap = r.trajectory.columns["gap"][:, 1:]
    model = r.trajectory.columns["p"][:, :-1] - r.trajectory.columns["p"][:, 1:] - 4.0
    assert np.nanmax(np.abs(gap - model)) < 1e-2, "the radar's gap is the model's at every recorded step"


def test_a_grid_route_through_three_junctions_agrees_with_sumo(nets):
    r = run(load_scenario(scenario(nets["grid"], GRID_ROUTE, 12.0, 90.0)))
    agrees_with_sumo(r)
    path = road_path(network(str(nets["grid"])), GRID_ROUTE, 0)
    junctions = path.starts[~path.normal]
    p_tail = r.trajectory.columns["p"][-1, -1]
    assert p_tail > junctions[2], "the whole platoon passed three junctions"
    assert r.metrics["max_overspeed_mps"] <= r.scenario.metrics.overspeed_margin
    # The turns are tight (about 6 and 9 m radius): the platoon slows for each one and speeds up again.
    v = r.trajectory.columns["v"][:, 0]
    assert v.min() < 5.0 and v[-1] > 10.0


def test_members_starting_past_junctions_sit_exactly_where_their_model_says(nets):
    """The leader starts on the third edge: two junction lanes lie between it and the tail's edge."""
    r = run(load_scenario(scenario(nets["grid"], GRID_ROUTE, 8.0, 10.0, position=440.0)))
    agrees_with_sumo(r)
    assert abs(r.trajectory.columns["gap"][0, 1:] - 1.0).max() < 1e-2, "the radar reads the 1 m bumper gaps"


def test_a_member_cannot_start_inside_a_junction(nets):
    path = road_path(network(str(nets["grid"])), GRID_ROUTE, 0)
    inside = float(path.starts[~path.normal][0]) + 1.0
    r = run(load_scenario(scenario(nets["grid"], GRID_ROUTE, 8.0, 5.0, position=inside)))
    assert r.status == "failed" and "junction lane" in r.message, r.message


def test_a_lane_that_does_not_continue_is_refused_naming_the_edge(nets, tmp_path):
    with pytest.raises(ScenarioError) as err:
        load_scenario(scenario(nets["grid2"], GRID_ROUTE, 12.0, 60.0, lane=0))
    assert [path for path, _ in err.value.problems] == ["sumo.route"]
    assert "edge 'A1B1'" in str(err.value) and "no connection to the route's next edge 'B1B2'" in str(err.value)
    file = tmp_path / "grid2.yaml"
    file.write_text(yaml.safe_dump(scenario(nets["grid2"], GRID_ROUTE, 12.0, 60.0, lane=0)))
    out = subprocess.run([sys.executable, "-m", "platoon", "run", str(file)], capture_output=True, text=True)
    assert out.returncode == 2 and "sumo.route" in out.stderr and "A1B1" in out.stderr


def test_an_unknown_edge_and_a_missing_network_file_are_refused(nets, tmp_path):
    with pytest.raises(ScenarioError, match=r"sumo\.route.*edge 'nowhere'"):
        load_scenario(scenario(nets["grid"], ["A0A1", "nowhere"], 12.0, 10.0))
    with pytest.raises(ScenarioError, match=r"sumo\.network.*no network file"):
        load_scenario(scenario(tmp_path / "absent.net.xml", ["a"], 12.0, 10.0))
    broken = tmp_path / "broken.net.xml"
    broken.write_text(nets["grid"].read_text()[:5000])
    with pytest.raises(ScenarioError, match=r"sumo\.network.*not well-formed XML"):
        load_scenario(scenario(broken, GRID_ROUTE, 12.0, 10.0))


def test_a_scenario_file_names_its_network_relative_to_itself(nets, tmp_path):
    folder = tmp_path / "study"
    (folder / "nets").mkdir(parents=True)
    (folder / "nets" / "grid.net.xml").write_text(nets["grid"].read_text())
    data = scenario(Path("nets/grid.net.xml"), GRID_ROUTE, 12.0, 10.0)
    (folder / "s.yaml").write_text(yaml.safe_dump(data))
    sc = load_scenario(folder / "s.yaml")
    assert Path(sc.sumo.network) == (folder / "nets" / "grid.net.xml").resolve()


def test_the_platoon_slows_for_a_curve_and_a_lower_limit(nets):
    r = run(load_scenario(scenario(nets["curve"], ["straight", "bend", "slow"], 25.0, 95.0, position=300.0)))
    agrees_with_sumo(r)
    margin = r.scenario.metrics.overspeed_margin
    path = road_path(network(str(nets["curve"])), ["straight", "bend", "slow"], 0)
    starts = {ln.id: s for ln, s in zip(path.lanes, path.starts, strict=True)}
    p, v = r.trajectory.columns["p"], r.trajectory.columns["v"]
    in_bend = (p >= starts["bend_0"]) & (p < starts["slow_0"])
    on_slow = p >= starts["slow_0"]
    assert in_bend.any(axis=0).all() and on_slow.any(axis=0).all(), "every member drove the bend and the slow edge"
    curve_limit = math.sqrt(r.scenario.sumo.road.max_lateral_accel * BEND_RADIUS)
    assert v[in_bend].max() <= curve_limit + margin
    assert v[on_slow].max() <= 15.0 + margin
    assert r.metrics["max_overspeed_mps"] <= margin
    # Before the bend the platoon drove at its reference speed (25 m/s, 27 after the leader's step).
    assert v[p < starts["bend_0"] - 300.0].max() > 26.5


def test_a_registered_folder_names_its_networks_like_the_built_ins(nets, tmp_path, monkeypatch):
    folder = tmp_path / "mine" / "grid"
    folder.mkdir(parents=True)
    (folder / "grid.net.xml").write_text(nets["grid"].read_text())
    (folder / "routes.rou.xml").write_text(f'<routes><route id="stairs" edges="{" ".join(GRID_ROUTE)}"/></routes>')
    monkeypatch.setenv("PLATOON_NETWORKS", str(tmp_path / "mine"))
    assert "grid" in network_names()
    sc = load_scenario(
        scenario(Path("unused"), "stairs", 12.0, 10.0) | {"sumo": {"network": "grid", "route": "stairs"}}
    )
    assert sc.sumo.network == "grid" and network("grid").routes["stairs"] == GRID_ROUTE
