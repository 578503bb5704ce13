"""The lean bridge loop: radar reads only where used, membership from SUMO's own lists, and its benchmark."""

from __future__ import annotations

import json

import numpy as np
import pytest

from platoon.apps.platoon.assembly import assemble
from platoon.apps.platoon.linear import ExponentialSplit
from platoon.backends.sumo.bridge import LANE_MARGIN, Bridge, _changes_lanes, _landed, _observed, _speeds
from platoon.backends.sumo.limits import SpeedGovernor
from platoon.backends.sumo.networks import network
from platoon.backends.sumo.world import SumoWorld
from platoon.bench import sumo as bench
from platoon.run import run
from platoon.scenario.load import load_scenario
from tests.integration.test_road import GRID_ROUTE, nets, scenario  # noqa: F401 (nets: the fixture)
from tests.integration.test_step_follows_state import REJOIN

pytestmark = pytest.mark.sumo


@pytest.fixture
def radar_reads(monkeypatch) -> list[int]:
    """How many radars each :meth:`SumoWorld.leaders` call reads, in call order."""
    reads: list[int] = []
    leaders = SumoWorld.leaders

    def counted(self, ids, lookahead):
        reads.append(len(ids))
        return leaders(self, ids, lookahead)

    monkeypatch.setattr(SumoWorld, "leaders", counted)
    return reads


def test_reading_the_radar_only_where_used_changes_nothing(nets, radar_reads, monkeypatch):  # noqa: F811
    # Through three junctions, with a link failure that puts v3..v5 on the radar-driven fallback and back:
    # every figure, event and violation is the one of a bridge that reads every radar every step.
    data = scenario(nets["grid"], GRID_ROUTE, 12.0, 38.0)
    data["integrator"]["record_interval"] = 1.0
    data["topology"]["events"] = [
        {"t": 15.0, "kind": "fail", "links": [{"from": "v2", "to": "v3"}]},
        {"t": 25.0, "kind": "restore", "links": [{"from": "v2", "to": "v3"}]},
    ]
    lean = run(load_scenario(data))
    lean_reads = sum(radar_reads)
    radar_reads.clear()
    lane_groups = Bridge._lane_groups
    # Without the lanes laid out the bridge reads every radar at every step.
    monkeypatch.setattr(Bridge, "_lane_groups", lambda self, net: (lane_groups(self, net)[0], None))
    full = run(load_scenario(data))
    assert lean.status == full.status == "succeeded", (lean.message, full.message)
    assert {e["vehicle"] for e in lean.metrics["fallback_events"]} == {"v3", "v4", "v5"}
    # Every step of the full read compares same-lane gaps too, which agree to rounding.
    assert lean.metrics["max_radar_gap_mismatch_m"] == pytest.approx(full.metrics["max_radar_gap_mismatch_m"], abs=1e-6)
    for key in ("max_sumo_position_mismatch_m", "fallback_events", "violations"):
        assert lean.metrics[key] == full.metrics[key], key
    for name, column in full.trajectory.columns.items():
        np.testing.assert_array_equal(lean.trajectory.columns[name], column, err_msg=name)
    assert lean_reads < sum(radar_reads), "steps with every follower cooperative read only where lanes change"


def test_on_the_highway_between_records_no_radar_is_read(radar_reads):
    r = run(load_scenario("hu2020-platoon-pf", {"duration": 5.0, "integrator.record_interval": 1.0}, backend="sumo"))
    assert r.status == "succeeded", r.message
    # Six records of all six members; no follower is near a lane boundary, none falls back.
    assert sum(radar_reads) == 6 * 6


SINUSOID = {"kind": "sinusoid", "amplitude": 0.3, "omega_rad_s": 0.7, "start_s": 5.0}


@pytest.mark.parametrize("leader_input", [None, SINUSOID], ids=["piecewise-constant", "sinusoid"])
def test_the_standing_etdrk4_step_is_the_general_paths_bit_for_bit(leader_input, monkeypatch):
    # v4 cut off from 27.4 s to 33.7 s: steps on the fallback and blending after each switch take the general
    # path, as do those where the rejoin's weights are too fast; the others are one compiled call each. Every
    # figure, warning and event is that of a run that takes the general path at every step. The compiled call
    # looks a piecewise-constant leader input up itself; any other is evaluated before it.
    # Records every 0.5 s: the steps between them observe SUMO in one compiled call too.
    etdrk4 = {"integrator.method": "etdrk4", "integrator.step": 0.1, "integrator.record_interval": 0.5}
    sc = load_scenario(REJOIN, etdrk4 if leader_input is None else {**etdrk4, "leader_input": leader_input})
    standing = ExponentialSplit.standing_step
    said: list[bool] = []

    def counted(self, *args):
        y = standing(self, *args)
        said.append(y is not None)
        return y

    monkeypatch.setattr(ExponentialSplit, "standing_step", counted)
    lean = run(sc, plots=False)
    taken, declined = sum(said), len(said) - sum(said)
    monkeypatch.setattr(ExponentialSplit, "standing_step", lambda self, *args: None)
    general = run(sc, plots=False)
    # Asked only where every member runs the law and none blends: measured 267 taken, 54 declined (the weights
    # too fast after the rejoin, and the first step under each graph, which builds its piece).
    assert taken > 250 and declined > 0
    assert lean.status == general.status
    for key in ("warnings", "fallback_events", "etdrk4_rk4_steps", "etdrk4_rk4_by_reason", "violations"):
        assert lean.metrics[key] == general.metrics[key], key
    for name, column in general.trajectory.columns.items():
        np.testing.assert_array_equal(lean.trajectory.columns[name], column, err_msg=name)


def test_one_pass_over_the_observation_takes_numpys_values_nan_included():
    rng = np.random.default_rng(2)
    depart, odometers, y = rng.normal(size=(3, 50))
    model = y.copy()
    p_obs, off = np.empty(50), np.empty(50)
    assert _landed(depart, odometers, y, p_obs, off) == np.abs(depart + odometers - model).max()
    np.testing.assert_array_equal(p_obs, depart + odometers)
    np.testing.assert_array_equal(off, np.abs(depart + odometers - model))
    np.testing.assert_array_equal(y, p_obs)
    odometers[7] = np.nan
    assert np.isnan(_landed(depart, odometers, y, p_obs, off))


def test_the_speed_commands_are_numpys_to_the_bit():
    y = np.array([5.0, -0.0, 0.0, -1e-14, np.nan, 3.0, 1.0])
    p_obs = np.array([4.0, 0.0, -0.0, 0.0, 0.0, np.inf, 1.0])
    np.testing.assert_array_equal(_speeds(y, p_obs, 0.1), np.maximum((y - p_obs) / 0.1, 0.0))
    assert not np.signbit(_speeds(y, p_obs, 0.1)).any()  # SUMO reads a negative speed as "hand it back"


def test_one_call_reads_the_radars_the_lanes_and_the_fallback_ask_for():
    # The rows are those whose predecessor drives another lane index (none in this built-in), those whose front
    # and predecessor's front lie on different lanes of the route (margins taken), and the ACC's.
    sc = load_scenario("hu2020-platoon-twolane")
    problem = assemble(sc)
    bridge = Bridge(problem, None, network(sc.sumo.network, sc.sumo.routes))
    members, bounds, starts, counts, laps = bridge._lanes
    rng = np.random.default_rng(4)
    crossing = 0
    depart = bridge.depart
    for trial in range(20):
        # Around one of the route's lane boundaries (its edges are 5 km long, joined by 0.1 m junctions).
        boundary = starts[0, rng.integers(1, counts[0])]
        odometers = boundary - depart + rng.normal(scale=4.0, size=bridge.n)
        y = bridge.y.copy()
        acc = rng.random(bridge.n) < 0.2 if trial % 2 else np.zeros(0, dtype=bool)
        p_obs, off = np.empty(bridge.n), np.empty(bridge.n)
        worst, rows, gap = _observed(
            depart, odometers, y, p_obs, off, bridge._other_lane, *bridge._lanes, bridge._ahead, LANE_MARGIN, acc
        )
        read = bridge._other_lane.copy()
        _changes_lanes(depart + odometers, members, bounds, starts, counts, laps, bridge._ahead, LANE_MARGIN, read)
        np.testing.assert_array_equal(rows, np.flatnonzero(read | acc if acc.size else read))
        crossing += int(read.sum()) if not acc.size else 0
        assert (
            worst == np.abs(depart + odometers - bridge.y[: bridge.n]).max()
            and np.isnan(gap).all()
            and gap.size == bridge.n
        )
    # Some fronts lie across a boundary from their predecessor's, others not.
    assert 0 < crossing < 10 * bridge.n


def test_the_governors_one_call_reads_the_limits_and_the_worst_overspeed():
    sc = load_scenario("hu2020-platoon-pf", backend="sumo")
    problem = assemble(sc)
    governor = SpeedGovernor(problem, network(sc.sumo.network, sc.sumo.routes))
    X, _ = problem.split(problem.initial_state())
    p, v = X[:, 0] + np.arange(6.0), np.linspace(10.0, 40.0, 6)
    worst = governor.observe(p, v)
    assert worst == (v - governor.legal).max() and np.all(np.isfinite(governor.legal))
    # The highway's limit is passed by the fastest members only.
    assert 0 < worst <= 40.0 - governor.legal.min()
    allowed = governor.allowed.copy()
    assert governor.observe(p, v) == worst
    np.testing.assert_array_equal(governor.allowed, allowed)
    v[3] = np.nan
    assert np.isnan(governor.observe(p, v))


def test_the_governor_looks_a_piecewise_constant_input_up_as_the_signal_does():
    # The leader's input is 1 m/s^2 on 10 s <= t < 12 s; 0.1 s advances in on-board steps of 0.025 s, four each.
    sc = load_scenario("hu2020-platoon-pf", {"integrator.step": 0.025}, backend="sumo")
    problem = assemble(sc)
    net = network(sc.sumo.network, sc.sumo.routes)
    looked_up, evaluated = SpeedGovernor(problem, net), SpeedGovernor(problem, net)
    evaluated._steps = None
    assert looked_up._steps is not None
    start = looked_up.v_ref.copy()
    for k in range(150):
        for governor in (looked_up, evaluated):
            governor.advance(0.1 * k, 0.1 * (k + 1))
    np.testing.assert_array_equal(looked_up.v_ref, evaluated.v_ref)
    # Through the leader's lag, 2 m/s gained but for what its lag still owes at 15 s.
    assert 1.9 < looked_up.v_ref[0] - start[0] < 2.0


@pytest.mark.parametrize("when", ["after", "before"])
def test_a_member_removed_by_a_client_is_reported_as_left(monkeypatch, when):
    # Removed after a step, it is in SUMO's arrival list when the bridge looks; removed before one, SUMO
    # clears that list in the step and the bridge learns it from the odometer read that fails.
    step = SumoWorld.step

    def removing(self):
        if when == "after":
            step(self)
        if abs(self.time - 2.0) < 1e-9:
            self.api.vehicle.remove("v3")
        if when == "before":
            step(self)

    monkeypatch.setattr(SumoWorld, "step", removing)
    r = run(load_scenario("hu2020-platoon-pf", {"duration": 5.0}, backend="sumo"))
    assert r.status == "failed" and "member(s) ['v3'] left the simulation at t = " in r.message, r.message


def test_the_bench_prints_every_variant_for_each_size(capfd):
    assert bench.run(as_json=True, sizes=(20, 30), steps=5, repeats=1) == 0
    out, err = capfd.readouterr()
    printed = json.loads(out)
    # SUMO's own car following brakes the members it inserts at platoon spacing: a line per member and round,
    # 27,000 at the default sizes, that say nothing of the timings.
    assert "Warning" not in err, err[:300]
    rows, within = printed["rows"], printed["within_run"]
    assert {(r["n"], r["variant"]) for r in rows} == {(n, v) for n in (20, 30) for v in bench.VARIANTS}
    assert all(set(r) == {"n", "variant", "ms_per_step", "ratio_vs_bare"} for r in rows)
    # Each a median of SUMO steps timed one by one: positive and finite.
    assert all(r["ms_per_step"] > 0 and np.isfinite(r["ratio_vs_bare"]) for r in rows)
    assert all(r["ratio_vs_bare"] == 1.0 for r in rows if r["variant"] == "bare")
    # SUMO's part of a bridge step is timed inside that step: never more than the whole, nor the on-board loops.
    assert {(w["n"], w["variant"]) for w in within} == {(n, v) for n in (20, 30) for v in bench.BRIDGES}
    assert all(w["sumo_part_ms"] > 0 and w["ratio_vs_sumo_part"] >= 1.0 and w["onboard_ms"] > 0 for w in within)
    whole = {(r["n"], r["variant"]): r["ms_per_step"] for r in rows}
    assert all(w["sumo_part_ms"] < whole[w["n"], w["variant"]] for w in within)
    # One round: each run over the floor's run of that round, exactly.
    assert all(w["ratio_vs_floor"] == whole[w["n"], w["variant"]] / whole[w["n"], "bridge-floor"] for w in within)


def test_the_worlds_direct_libsumo_calls_answer_as_libsumos_methods(tmp_path):
    # The world calls libsumo's compiled functions where its Python methods only pass their arguments on:
    # the answers and SUMO's state must be the methods' own.
    from platoon.apps.platoon.assembly import assemble
    from platoon.backends.sumo.networks import member_routes, network

    scenario = bench.bench_scenario(20, 5)
    X, _ = assemble(scenario).split(assemble(scenario).initial_state())
    net = network(scenario.sumo.network)
    routes = tmp_path / "members.rou.xml"
    routes.write_text(member_routes(scenario, net, X[:, 0], X[:, 1]), encoding="utf-8")
    world = SumoWorld.start(
        net_file=net.net_file, route_files=[*net.routes_files, routes], step_length=0.1, seed=1, work_dir=tmp_path
    )
    try:
        ids = scenario.ids
        world.step()
        world.configure_members(ids)
        assert world.calls.getDistance is world.api._libsumo.vehicle_getDistance
        world.set_speeds(ids, np.linspace(6.0, 9.0, len(ids)))
        world.step()
        v = world.api.vehicle
        np.testing.assert_array_equal(world.speeds(ids), np.linspace(6.0, 9.0, len(ids)))
        np.testing.assert_array_equal(world.odometers(ids), [v.getDistance(i) for i in ids])
        np.testing.assert_array_equal(world.accelerations(ids), [v.getAcceleration(i) for i in ids])
        co2, fuel = world.emission_rates(ids)
        np.testing.assert_array_equal(co2, [v.getCO2Emission(i) for i in ids])
        np.testing.assert_array_equal(fuel, [v.getFuelConsumption(i) for i in ids])
        assert co2.max() > 0  # those told to speed up burn fuel
        with pytest.raises(world.errors):
            world.odometers(["no-such-vehicle"])
    finally:
        world.close()
