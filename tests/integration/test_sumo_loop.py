"""The lean bridge loop: radar reads only where used, membership from SUMO's own lists, and its benchmark."""

from __future__ import annotations

import json

import numpy as np
import pytest

from platoon.backends.sumo.bridge import Bridge
from platoon.backends.sumo.world import SumoWorld
from platoon.bench import sumo as bench
from platoon.run import run
from platoon.scenario.load import load_scenario
from tests.integration.test_road import GRID_ROUTE, nets, scenario  # noqa: F401 (nets: the fixture)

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
    monkeypatch.setattr(Bridge, "_crossing", lambda self: np.ones(self.n, dtype=bool))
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
