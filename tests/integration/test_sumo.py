"""The sumo backend: real SUMO through libsumo, the bridge driving each member."""

import json
import shutil

import numpy as np
import pytest

from platoon import load_scenario, run
from platoon.backends.sumo import networks
from platoon.errors import ScenarioError
from tests.conftest import BUILTIN_PLATOONS

pytestmark = pytest.mark.sumo


def on_grid(ode_run, sumo_run, name):
    """The ode run's series at the sumo run's record times."""
    idx = np.searchsorted(ode_run.trajectory.t, sumo_run.trajectory.t - 1e-9)
    np.testing.assert_allclose(ode_run.trajectory.t[idx], sumo_run.trajectory.t, atol=1e-9)
    return ode_run.trajectory.columns[name][idx]


@pytest.fixture(scope="module")
def sumo_runs(builtin_run):
    return {name: builtin_run(name, "sumo") for name in BUILTIN_PLATOONS}


@pytest.mark.parametrize("name", BUILTIN_PLATOONS)
def test_sumo_and_ode_agree_with_ideal_communication(builtin_runs, sumo_runs, name):
    s = sumo_runs[name]
    m = s.metrics
    assert s.status == "succeeded", s.message
    assert m["backend"] == "sumo" and m["communication"] == "ideal"
    eps_ode = on_grid(builtin_runs[name], s, "eps")[:, 1:]
    assert np.abs(eps_ode - s.trajectory.columns["eps"][:, 1:]).max() < 0.01
    # SUMO put every member where its model was, at every step.
    assert m["max_sumo_position_mismatch_m"] < 1e-6
    assert m["final_max_abs_spacing_error_m"] < 0.05 and m["settling_time_s"] <= 30
    assert m["collisions"] == 0 and m["sumo_collisions"] == [] and m["teleported_members"] == []
    # SUMO's own radar gap equals the modelled bumper-to-bumper gap.
    p = s.trajectory.columns["p"]
    np.testing.assert_allclose(s.trajectory.columns["gap"][:, 1:], p[:, :-1] - p[:, 1:] - 4.0, atol=1e-6)


def test_cut_off_followers_fall_back_to_acc_and_resume():
    events = [
        {"t": 15.0, "kind": "fail", "links": [{"from": "v2", "to": "v3"}]},
        {"t": 25.0, "kind": "restore", "links": [{"from": "v2", "to": "v3"}]},
    ]
    r = run(load_scenario("hu2020-platoon-pf", {"topology.events": events, "duration": 90}, backend="sumo"))
    m = r.metrics
    assert r.status == "succeeded", r.message
    # Predecessor following: without v2 -> v3, v3 and everyone behind it lose the leader.
    assert m["unreachable_followers"] == ["v3", "v4", "v5"]
    assert m["spanning_tree_lost_s"] == pytest.approx(10.0)
    switched = {(e["vehicle"], e["mode"]): e["t_s"] for e in m["fallback_events"]}
    for vid in ("v3", "v4", "v5"):
        assert switched[(vid, "fallback")] == pytest.approx(15.0)
        # With the path back they close up on the ACC first, and rejoin once near their slots.
        assert switched[(vid, "closing")] == pytest.approx(25.0)
        assert 25.0 < switched[(vid, "cooperative")] < 80.0
        assert m["fallback_s"][vid] == pytest.approx(10.0)
        assert m["closing_s"][vid] == pytest.approx(switched[(vid, "cooperative")] - 25.0)
    t = r.trajectory.t
    fb = r.trajectory.columns["fallback"]
    rejoined = max(switched[(vid, "cooperative")] for vid in ("v3", "v4", "v5"))
    assert fb[(t >= 15) & (t < 25)][:, 3:].all() and not fb[t >= rejoined].any()
    # On ACC the gaps open from 1 m, gradually: the three share 2 m/s of opening.
    gap = r.trajectory.columns["gap"]
    assert 5.0 < gap[np.searchsorted(t, 24.9), 3] < 12.0
    assert m["collisions"] == 0 and m["min_gap_m"] > 0.5
    # Nobody brakes or jerks hard on the way out and back in, and the weights do not wind up.
    assert m["peak_abs_accel_mps2"] < 1.5 and m["peak_abs_jerk_mps3"] < 3.0
    assert m["max_coupling_weight"] < 0.35
    # Back on cooperative control the platoon closes up again.
    assert m["final_max_abs_spacing_error_m"] < 0.05


def test_followers_behind_a_fallback_vehicle_fall_back_too():
    # Two-predecessor following: only v3 loses the leader, v4 and v5 still hear v2.
    # Keeping their formation slots behind an ACC vehicle that opens its gap would
    # drive them into it; they follow it on ACC instead.
    v3 = [{"from": "v1", "to": "v3"}, {"from": "v2", "to": "v3"}]
    events = [{"t": 15.0, "kind": "fail", "links": v3}, {"t": 25.0, "kind": "restore", "links": v3}]
    r = run(load_scenario("hu2020-platoon-tpf", {"topology.events": events, "duration": 90}, backend="sumo"))
    m = r.metrics
    assert m["unreachable_followers"] == ["v3"]
    reasons = {e["vehicle"]: e.get("reason") for e in m["fallback_events"] if e["mode"] == "fallback"}
    assert reasons == {
        "v3": "no path to its leader",
        "v4": "the vehicle ahead is on fallback",
        "v5": "the vehicle ahead is on fallback",
    }
    assert m["collisions"] == 0 and m["sumo_collisions"] == [] and m["min_gap_m"] > 0.5
    assert m["final_max_abs_spacing_error_m"] < 0.05


@pytest.fixture(scope="module")
def v2v_runs(builtin_run):
    return {
        "extrapolated": builtin_run("platoon-v2v-pf"),
        "held": run(load_scenario("platoon-v2v-pf", {"communication.extrapolate": False})),
    }


def test_v2v_platoon_converges_with_extrapolation(v2v_runs):
    r = v2v_runs["extrapolated"]
    m = r.metrics
    assert r.status == "succeeded", r.message
    assert m["communication"] == "v2v"
    assert m["final_max_abs_spacing_error_m"] < 0.05
    assert 0.15 < m["loss_ratio"] < 0.25  # 20 % Bernoulli loss, seeded
    assert m["collisions"] == 0


def test_without_extrapolation_the_speed_times_age_error_remains(v2v_runs):
    m = v2v_runs["held"].metrics
    # Held packets are 50-150 ms old (delay plus beacon period): at 10 m/s each
    # link is wrong by about 1 m, and predecessor following adds it up.
    assert m["final_max_abs_spacing_error_m"] > 1.0
    eps = v2v_runs["held"].trajectory.columns["eps"][-1, 1:]
    assert np.all(np.diff(np.abs(eps)) > 0), "the offset grows along the string"


def test_gilbert_elliott_loss_is_seeded_and_bursty():
    a = run(load_scenario("platoon-v2v-pf", {"communication.loss.model": "gilbert_elliott", "duration": 15}))
    b = run(load_scenario("platoon-v2v-pf", {"communication.loss.model": "gilbert_elliott", "duration": 15}))
    assert a.metrics["packets_dropped"] == b.metrics["packets_dropped"] > 0
    np.testing.assert_array_equal(a.trajectory.columns["p"], b.trajectory.columns["p"])


def test_background_traffic_never_splits_or_teleports_the_platoon():
    flows = [
        {"lane": 1, "vehs_per_hour": 1800, "speed": "desired"},
        {"lane": 2, "vehs_per_hour": 1200, "speed": "desired"},
    ]
    r = run(load_scenario("hu2020-platoon-tpf", {"sumo.background": flows}, backend="sumo"))
    m = r.metrics
    assert r.status == "succeeded", r.message
    assert m["teleported_members"] == [] and m["sumo_collisions"] == []
    p = r.trajectory.columns["p"]
    assert np.all(np.diff(p, axis=1) < 0), "members keep their order"
    # Nothing got between two members: each radar sees its predecessor.
    np.testing.assert_allclose(r.trajectory.columns["gap"][:, 1:], p[:, :-1] - p[:, 1:] - 4.0, atol=1e-6)
    assert m["final_max_abs_spacing_error_m"] < 0.05


def test_ramp_traffic_merges_around_the_platoon():
    flows = [{"route": "ramp", "lane": 0, "vehs_per_hour": 900}, {"route": "main", "lane": 2, "vehs_per_hour": 900}]
    over = {
        "sumo.network": "onramp",
        "sumo.lane": 1,
        "sumo.background": flows,
        "duration": 60,
        "initial.leader.position": 400.0,
    }
    r = run(load_scenario("hu2020-platoon-pf", over, backend="sumo"))
    assert r.status == "succeeded", r.message
    assert r.metrics["teleported_members"] == [] and r.metrics["collisions"] == 0
    assert np.all(np.diff(r.trajectory.columns["p"], axis=1) < 0)


def test_diverged_run_keeps_its_data(tmp_path):
    r = run(
        load_scenario("hu2020-platoon-pf", {"metrics.divergence_threshold": 0.01}, backend="sumo"),
        out=tmp_path,
        plots=False,
    )
    assert r.status == "diverged" and "diverged at t = 1" in r.message
    assert 10.0 < r.trajectory.t[-1] < 14.0
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "diverged"


def test_a_lane_the_road_lacks_is_refused_naming_the_field():
    with pytest.raises(
        ScenarioError, match=r"sumo\.lane: not drivable: edge 'h0' has 3 lane\(s\); the platoon drives lane 7"
    ):
        load_scenario("hu2020-platoon-pf", {"sumo.lane": 7}, backend="sumo")
    with pytest.raises(ScenarioError, match=r"vehicles\.2\.lane: not drivable: edge 'h0' has 3 lane\(s\)"):
        load_scenario("hu2020-platoon-pf", {"vehicles.2.lane": 3}, backend="sumo")


def test_driving_off_the_end_of_the_route_fails_and_keeps_the_series(tmp_path):
    r = run(
        load_scenario("hu2020-platoon-pf", {"initial.leader.position": 19_900.0}, backend="sumo"),
        out=tmp_path,
        plots=False,
    )
    assert r.status == "failed" and "left the simulation" in r.message
    assert 5.0 < r.trajectory.t[-1] < 14.0
    lines = (tmp_path / "timeseries.csv").read_text().splitlines()
    assert len(lines) == 1 + 6 * r.trajectory.t.size


@pytest.fixture
def broken_networks(tmp_path, monkeypatch):
    copy = tmp_path / "nets"
    shutil.copytree(networks.networks_dir(), copy)
    monkeypatch.setattr(networks, "networks_dir", lambda: copy)
    return copy


def test_a_corrupt_network_file_is_refused_before_sumo_starts(broken_networks):
    net = broken_networks / "highway" / "highway.net.xml"
    net.write_text(net.read_text()[:2000])
    with pytest.raises(ScenarioError, match=r"sumo\.network: highway\.net\.xml is not well-formed XML"):
        load_scenario("hu2020-platoon-pf", backend="sumo")


def test_a_route_through_unknown_edges_is_refused_naming_the_edge(broken_networks):
    (broken_networks / "highway" / "routes.rou.xml").write_text(
        '<routes><route id="main" edges="h0 h1 nowhere"/></routes>'
    )
    with pytest.raises(ScenarioError, match=r"sumo\.route: not drivable: the route names edge 'nowhere'"):
        load_scenario("hu2020-platoon-pf", backend="sumo")


def test_fcd_and_emissions_outputs(tmp_path):
    r = run(
        load_scenario(
            "hu2020-platoon-pf", {"duration": 5, "sumo.fcd_output": True, "sumo.emissions": True}, backend="sumo"
        ),
        out=tmp_path,
        plots=False,
    )
    assert r.status == "succeeded"
    fcd = (tmp_path / "fcd.xml").read_text()
    assert fcd.count('<vehicle id="v3"') >= 49
    em = {e["id"]: e for e in json.loads((tmp_path / "metrics.json").read_text())["emissions"]}
    assert set(em) == {"v0", "v1", "v2", "v3", "v4", "v5"}
    # About 8 m/s for 5 s: a passenger car burns grams of fuel and emits grams of CO2.
    assert all(0.5 < e["co2_g"] < 100 and 0.1 < e["fuel_g"] < 50 for e in em.values()), em


def test_two_lane_builtin_reaches_equal_spacing_in_both_lanes(builtin_run):
    r = builtin_run("hu2020-platoon-twolane")
    m = r.metrics
    assert r.status == "succeeded", r.message
    assert m["backend"] == "sumo"
    final = {p["id"]: p["final_abs_spacing_error_m"] for p in m["per_vehicle"]}
    assert set(final) == {"a1", "a2", "b1", "b2"}
    assert max(final.values()) < 0.05
    # Both platoons drive side by side in their own lanes: each radar sees its own predecessor.
    p = r.trajectory.columns["p"]
    ids = r.trajectory.agents
    for ahead, behind in (("a0", "a1"), ("a1", "a2"), ("b0", "b1"), ("b1", "b2")):
        gap = r.trajectory.columns["gap"][:, ids.index(behind)]
        np.testing.assert_allclose(gap, p[:, ids.index(ahead)] - p[:, ids.index(behind)] - 4.0, atol=1e-6)
    # Side by side: the leaders differ only through their engine lags (0.51 s and 0.52 s).
    np.testing.assert_allclose(p[:, ids.index("a0")], p[:, ids.index("b0")], atol=0.1)
    # From rest to the leaders' 8 m/s cruise.
    np.testing.assert_allclose(r.trajectory.columns["v"][0], 0.0)
    np.testing.assert_allclose(r.trajectory.columns["v"][-1], 8.0, atol=1e-6)
    assert m["collisions"] == 0 and m["sumo_collisions"] == []


def test_high_gains_over_sampled_bidirectional_links_end_unsafe_and_say_when():
    # Measured before the work began: the thesis's gains over 10 Hz V2V on a bidirectional graph
    # are unstable. With every command within the vehicles' limits the state stays finite, the
    # oscillation grows until vehicles collide: the run must say so, not hide it.
    r = run(
        load_scenario(
            "platoon-v2v-pf", {"topology.preset": "bd", "communication.loss.model": "none", "communication.delay": 0.0}
        )
    )
    assert r.status == "unsafe", r.message
    assert r.message.startswith("unsafe: collision of ") and " at t = " in r.message
    first = min(v["t_s"] for v in r.metrics["violations"] if v["condition"] == "collision")
    assert 10.0 < first < 40.0
    assert r.trajectory.t.size > 100 and np.isfinite(r.trajectory.columns["p"]).all()


@pytest.mark.slow
def test_random_link_failures_are_seeded_and_handled():
    over = {"topology.random_failures": {"rate": 0.05, "mean_outage": 4.0, "seed": 3}, "duration": 60}
    a = run(load_scenario("hu2020-platoon-pf", over, backend="sumo"))
    b = run(load_scenario("hu2020-platoon-pf", over, backend="sumo"))
    assert a.status == b.status == "succeeded", a.message
    assert a.metrics["connectivity_events"] == b.metrics["connectivity_events"]
    np.testing.assert_array_equal(a.trajectory.columns["p"], b.trajectory.columns["p"])
    m = a.metrics
    # With predecessor following every failure cuts someone off: the fallback takes over and hands back.
    assert m["spanning_tree_lost_s"] > 0 and m["fallback_events"]
    modes = {e["mode"] for e in m["fallback_events"]}
    assert {"fallback", "closing", "cooperative"} <= modes
    assert m["collisions"] == 0 and m["sumo_collisions"] == []
