"""Formation-containment (Ch. 4): the built-ins, Theorem 4.3.2's prediction, Remark 4.2.1's special cases."""

import json

import numpy as np
import pytest

from platoon import load_scenario, run
from platoon.apps.containment.simulate import hull_distance
from platoon.errors import ScenarioError


@pytest.fixture(scope="module")
def fcc_runs(builtin_run):
    return {name: builtin_run(name) for name in ("hu2020-fcc-satellites", "hu2020-fcc-robots")}


@pytest.mark.parametrize("name", ["hu2020-fcc-satellites", "hu2020-fcc-robots"])
def test_leaders_form_and_followers_are_contained(fcc_runs, name):
    r = fcc_runs[name]
    m = r.metrics
    assert r.status == "succeeded", r.message
    assert m["final_max_formation_error"] < 0.05
    assert m["inside_hull_fraction_final"] == 1.0
    # Theorem 4.3.2: followers end at (-L1^-1 L2) x_E.
    assert m["final_max_prediction_error"] < 0.05
    for weights in m["predicted_hull_weights"].values():
        assert min(weights.values()) >= 0 and sum(weights.values()) == pytest.approx(1.0)
    # Coupling weights stay bounded and settle.
    c = r.trajectory.columns["coupling"][:, :-1]
    assert np.isfinite(c).all() and m["max_coupling_weight"] < 10
    t = r.trajectory.t
    assert np.abs(c[-1] - c[t >= t[-1] - 5][0]).max() < 1e-2


def test_satellites_reproduce_the_printed_gains(fcc_runs):
    d = fcc_runs["hu2020-fcc-satellites"].metrics["design"]
    np.testing.assert_allclose(d["K2"], [[-0.0022, -0.0812, -0.0257], [-0.1804, 0.2749, 0.0790]], atol=5e-5)
    assert np.linalg.eigvalsh(np.array(d["Gamma"])).min() >= -1e-12


def test_satellite_hexagon_is_regular_and_rotates_at_one_rad_per_s(fcc_runs):
    r = fcc_runs["hu2020-fcc-satellites"]
    ids, t = r.trajectory.agents, r.trajectory.t
    leaders = [ids.index(f"s{k}") for k in range(7, 13)]
    x0, x1 = r.trajectory.columns["x0"][:, leaders], r.trajectory.columns["x1"][:, leaders]
    # In the (x0, x1) plane the leaders sit on a circle of radius 15 around the target at the origin,
    # 60 degrees apart, turning at 1 rad/s.
    np.testing.assert_allclose(np.hypot(x0[-1], x1[-1]), 15.0, atol=1e-2)
    angle = np.unwrap(np.arctan2(x0[:, 0], x1[:, 0]))
    late = t >= 30
    slope = np.polyfit(t[late], angle[late], 1)[0]
    assert slope == pytest.approx(1.0, abs=1e-3)
    spacing = np.diff(np.sort(np.mod(np.arctan2(x0[-1], x1[-1]), 2 * np.pi)))
    np.testing.assert_allclose(spacing, np.pi / 3, atol=1e-3)


def test_robots_start_at_rest_and_respect_their_speed_limit(fcc_runs):
    r = fcc_runs["hu2020-fcc-robots"]
    speed = np.hypot(r.trajectory.columns["x1"][:, :-1], r.trajectory.columns["x3"][:, :-1])
    assert speed[0].max() == 0.0
    assert speed.max() <= 0.5 * (1 + 1e-6)  # q is cut at the limit; one integration step may graze it


def test_the_run_folder_has_the_chapter_4_figures(tmp_path):
    r = run(load_scenario("hu2020-fcc-robots", {"duration": 20}), out=tmp_path)
    assert r.status == "succeeded"
    assert {p.name for p in (tmp_path / "plots").iterdir()} == {
        "trajectories.png",
        "errors.png",
        "coupling_weights.png",
    }
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["kind"] == "containment" and "final_max_containment_error" in metrics
    assert (tmp_path / "timeseries.csv").read_text().splitlines()[0] == "t,agent,x0,x1,x2,x3,error_norm,coupling"


def test_a_diverged_run_keeps_its_folder_and_says_nothing_of_the_hull(tmp_path):
    """RK4 at 0.5 s is far past the robots' fastest pole: the state goes non-finite within a second."""
    r = run(
        load_scenario("hu2020-fcc-robots", {"duration": 40, "integrator.method": "rk4", "integrator.step": 0.5}),
        out=tmp_path,
    )
    assert r.status == "diverged" and "non-finite" in r.message
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "diverged"
    assert metrics["inside_hull_fraction_final"] is None and metrics["final_max_hull_distance"] is None
    assert (
        {p.name for p in (tmp_path / "plots").iterdir()}
        == set(metrics["plots"])
        == {
            "trajectories.png",
            "errors.png",
            "coupling_weights.png",
        }
    )


def test_a_position_only_circle_is_infeasible():
    circle = {
        "kind": "ring",
        "amplitudes": [0.3, 0.0, 0.3, 0.0],
        "omega": 0.1,
        "offsets": [0.0, 0.0, 1.5707963267948966, 0.0],
    }
    r = run(load_scenario("hu2020-fcc-robots", {"formation": circle}))
    assert r.status == "refused" and r.metrics["refused_by"] == "FeasibilityError"
    assert "condition (4.18) fails for leader 'r3'" in r.message


def test_assumptions_are_checked_by_name():
    bad = load_scenario("hu2020-fcc-satellites")
    data = bad.model_dump(mode="json", by_alias=True)
    data["links"].append({"from": "f1", "to": "s8", "weight": 1.0})
    with pytest.raises(ScenarioError, match="leader 's8' may not hear follower 'f1'"):
        load_scenario(data)
    data = bad.model_dump(mode="json", by_alias=True)
    data["links"] = [lk for lk in data["links"] if lk["to"] != "f6"]
    with pytest.raises(ScenarioError, match=r"Assumption 4\.3\.2 fails: followers \['f6'\]"):
        load_scenario(data)
    with pytest.raises(ScenarioError, match=r"condition \(4\.17\)"):
        load_scenario("hu2020-fcc-satellites", {"design.eta": 0.1})


@pytest.mark.parametrize(
    ("coords", "words"),
    [
        ([0, 99], r"metrics\.hull_coords\.1: 99 is not a state index \(0 to 3\)"),
        ([-1], r"metrics\.hull_coords\.0: -1 is not a state index"),
        ([0, 0], r"metrics\.hull_coords: an index appears twice"),
        ([], r"metrics\.hull_coords: List should have at least 1 item"),
    ],
)
def test_hull_coordinates_outside_the_state_are_refused_before_the_run(coords, words):
    with pytest.raises(ScenarioError, match=words):
        load_scenario("hu2020-fcc-robots", {"metrics.hull_coords": coords})


def test_a_hull_in_one_coordinate_is_judged_and_drawn(tmp_path):
    r = run(load_scenario("hu2020-fcc-robots", {"duration": 2.0, "metrics.hull_coords": [2]}), out=tmp_path)
    assert r.status == "succeeded" and r.metrics["hull_coords"] == [2] and "plot_error" not in r.metrics
    assert "trajectories.png" in r.metrics["plots"]


def double_integrators(**over) -> dict:
    base = load_scenario("hu2020-fcc-robots").model_dump(mode="json", by_alias=True)
    base.update(agents="linear", duration=60.0, formation={"kind": "none"})
    base.update(over)
    return base


def test_consensus_special_case():
    # Remark 4.2.1: no followers and h = 0: every leader reaches the virtual leader's state.
    data = double_integrators(
        followers=[],
        links=[
            lk
            for lk in double_integrators()["links"]
            if lk["to"][0] == "r" and lk["from"] not in ("r1", "r2") and lk["to"] not in ("r1", "r2")
        ],
    )
    data["initial"]["states"] = {k: v for k, v in data["initial"]["states"].items() if k not in ("r1", "r2")}
    r = run(load_scenario(data))
    assert r.status == "succeeded" and r.metrics["final_max_formation_error"] < 1e-3


def test_formation_tracking_special_case():
    data = double_integrators(followers=[], formation=load_scenario("hu2020-fcc-robots").formation.model_dump())
    data["links"] = [lk for lk in data["links"] if lk["to"] not in ("r1", "r2")]
    data["initial"]["states"] = {k: v for k, v in data["initial"]["states"].items() if k not in ("r1", "r2")}
    r = run(load_scenario(data))
    assert r.status == "succeeded" and r.metrics["final_max_formation_error"] < 1e-3


def test_containment_special_case():
    # h = 0 and leaders that hear nobody: they stay where they are and the followers move in.
    data = double_integrators()
    data["dynamics"]["K1"] = [[0, 0, 0, 0], [0, 0, 0, 0]]  # resting double integrators stay put
    data["links"] = [lk for lk in data["links"] if lk["to"] in ("r1", "r2")]
    r = run(load_scenario(data))
    m = r.metrics
    assert r.status == "succeeded" and m["inside_hull_fraction_final"] == 1.0
    ids = r.trajectory.agents
    p0 = r.trajectory.columns["x0"][:, ids.index("r4")]
    np.testing.assert_allclose(p0, p0[0])
    assert m["final_max_prediction_error"] < 1e-3


def test_exact_and_boundary_layer_sign_functions_agree_within_the_layer():
    # The built-in's LSODA for the continuous law; fixed RK4 steps for the discontinuous one, which
    # chatters on its sliding surface at the step's scale (4 ms keeps that far inside 0.05).
    smooth = run(load_scenario("hu2020-fcc-satellites", {"duration": 30}))
    exact = run(
        load_scenario(
            "hu2020-fcc-satellites",
            {"duration": 30, "integrator.method": "rk4", "integrator.step": 0.004, "design.boundary_layer": 0.0},
        )
    )
    assert smooth.status == exact.status == "succeeded"
    for r in (smooth, exact):
        assert r.metrics["final_max_formation_error"] < 0.05
    states = [np.stack([r.trajectory.columns[f"x{j}"][-1] for j in range(3)], axis=1) for r in (smooth, exact)]
    assert np.abs(states[0] - states[1]).max() < 0.05


def test_hull_distance_handles_flat_hulls():
    square = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    d = hull_distance(np.array([[0.5, 0.5, 1e-5], [2.0, 0.5, 0.0], [0.5, 0.5, 0.0]]), square)
    np.testing.assert_allclose(d, [1e-5, 1.0, 0.0], atol=1e-6)
    d = hull_distance(np.array([[np.nan, 0.5, 0.0], [2.0, 0.5, 0.0]]), square)
    assert np.isnan(d[0]) and d[1] == pytest.approx(1.0, abs=1e-6)
    assert np.isnan(hull_distance(np.array([[0.5, 0.5, 0.0]]), np.vstack([square, [np.inf, 0, 0]]))).all()


def test_virtual_leader_input_moves_the_whole_assembly():
    # A bounded push on the virtual leader (sigma = 0.05 <= mu <= eta): everyone follows it.
    over = {
        "virtual_leader_input": {"times": [5.0, 10.0], "values": [[0, 0], [0.02, 0.0], [0, 0]]},
        "design.sigma": 0.02,
        "agents": "linear",
    }
    r = run(load_scenario("hu2020-fcc-robots", over))
    assert r.status == "succeeded"
    m = r.metrics
    assert m["final_max_formation_error"] < 0.05 and m["inside_hull_fraction_final"] == 1.0


def test_a_line_formation_of_leaders():
    line = {"kind": "line", "origin": [-0.3, 0, -0.3, 0], "step": [0.2, 0, 0.2, 0]}
    data = double_integrators(formation=line)
    data["dynamics"]["K1"] = [[0, 0, 0, 0], [0, 0, 0, 0]]
    r = run(load_scenario(data))
    assert r.status == "succeeded" and r.metrics["final_max_formation_error"] < 1e-3
