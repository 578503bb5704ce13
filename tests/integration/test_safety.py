"""Honest outcomes, safe switching and real vehicles: what a traffic engineer can trust a run to say."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from platoon import load_scenario, run
from platoon.controllers.acc import string_stable_headway
from platoon.errors import ScenarioError
from platoon.scenario.load import read_source

HETEROGENEOUS = Path(__file__).parents[1] / "data" / "scenarios" / "heterogeneous-cutoff.yaml"


def test_a_collision_on_the_ode_backend_ends_unsafe_and_names_it():
    # v3 starts 5 m/s faster than v2, 1 m behind its bumper: no braking within 9 m/s^2 avoids it.
    followers = [
        {"position": 200.0 - 5 * k, "speed": 13.0 if k == 3 else 8.0, "acceleration": 0.0} for k in range(1, 6)
    ]
    r = run(load_scenario("hu2020-platoon-pf", {"initial.followers": followers, "duration": 5}))
    assert r.status == "unsafe"
    assert r.message.startswith("unsafe: collision of v3 at t = ")
    hit = [v for v in r.metrics["violations"] if v["condition"] == "collision"]
    assert hit[0]["vehicle"] == "v3" and hit[0]["worst"] < 0 and hit[0]["t_s"] < 1.0
    assert r.metrics["collisions"] >= 1
    # Run on, the model drives through the crash until its errors diverge: the collision stays in the message.
    longer = run(load_scenario("hu2020-platoon-pf", {"initial.followers": followers, "duration": 30}))
    assert longer.status == "diverged" and "; unsafe before: collision of v3 at t = " in longer.message


@pytest.mark.parametrize("backend", ["ode", "highway"])
def test_a_leader_braking_past_standstill_ends_unsafe_as_reversing_not_succeeded(backend):
    """w0 = -5 m/s^2 for 2 s from 8 m/s: the leader's speed tends to 8 - 10 = -2 m/s behind its engine lag,
    and the followers' with it (the model does not stop at zero). SUMO's vehicles stop and read as a mismatch;
    these backends say so."""
    changes = {"duration": 14.0, "leader_input.values": [0, -5, 0]}
    r = run(load_scenario("hu2020-platoon-pf", changes, backend=backend))
    assert r.status == "unsafe" and "reversing of" in r.message
    backing = {v["vehicle"]: v for v in r.metrics["violations"] if v["condition"] == "reversing"}
    assert set(backing) == {f"v{k}" for k in range(6)}
    assert -2.0 <= backing["v0"]["worst"] <= -1.9  # 8 + the integral of w0, less what the lag still holds
    # Zero at 11.6 s without the lag, later with it, and before the input ends at 12 s plus a few lags.
    assert 11.6 < backing["v0"]["t_s"] < 13.0


def test_fail_on_adds_the_conditions_that_end_a_run_unsafe(builtin_run):
    quiet = builtin_run("hu2020-platoon-pf")
    # The thesis's platoon drives 1 m apart at 8-10 m/s: a 0.1 s time gap, reported but not failing.
    assert quiet.status == "succeeded"
    assert quiet.metrics["min_time_gap_s"] == pytest.approx(0.1, rel=0.01)
    assert {v["condition"] for v in quiet.metrics["violations"]} == {"time_gap"}
    strict = run(load_scenario("hu2020-platoon-pf", {"metrics.fail_on": ["time_gap"]}))
    assert strict.status == "unsafe" and "time_gap of v1 at t = 0 s" in strict.message
    # Those that always fail stay, in the order of SAFETY_CONDITIONS.
    assert strict.scenario.metrics.fail_on == ["collision", "mismatch", "time_gap", "reversing"]


def test_safety_and_comfort_figures_are_those_of_the_series(builtin_run):
    r = builtin_run("hu2020-platoon-tpf")
    m, c = r.metrics, r.trajectory.columns
    assert m["peak_abs_accel_mps2"] == pytest.approx(np.abs(c["a"]).max())
    assert m["rms_accel_mps2"] == pytest.approx(np.sqrt(np.mean(c["a"] ** 2)))
    gap = c["p"][:, :-1] - c["p"][:, 1:] - 4.0
    assert m["min_time_gap_s"] == pytest.approx((gap / c["v"][:, 1:]).min())
    # Under Eq. (6.2) the jerk is (u - a) / tau.
    tau = np.array([v.tau for v in r.scenario.vehicles])
    assert m["peak_abs_jerk_mps3"] == pytest.approx(np.abs((c["u"] - c["a"]) / tau).max(), rel=1e-6)
    assert m["saturated_fraction"] == 0.0
    per = {p["id"]: p for p in m["per_vehicle"]}
    assert per["v3"]["peak_abs_accel_mps2"] == pytest.approx(np.abs(c["a"][:, 3]).max())
    assert per["v3"]["time_below_time_gap_s"] == pytest.approx(40.0)


def test_per_follower_figures_are_each_columns_own_and_a_platoon_at_rest_has_no_time_gap():
    r = run(load_scenario("hu2020-platoon-tpf", {"duration": 15}))
    a = r.trajectory.columns["a"]
    for j, p in enumerate(r.metrics["per_vehicle"], start=1):
        # The per-follower figures are computed for all followers at once and must be the column's own, bit
        # for bit, so that the recorded built-in figures stay.
        assert p["rms_accel_mps2"] == float(np.sqrt(np.mean(a[:, j] ** 2)))
        assert p["peak_abs_accel_mps2"] == float(np.abs(a[:, j]).max())
    at_rest = {"initial.leader.speed": 0.0, "leader_input.times": [], "leader_input.values": [0.0], "duration": 2}
    still = run(load_scenario("hu2020-platoon-pf", at_rest))
    assert still.status == "succeeded"
    assert still.metrics["min_time_gap_s"] is None
    assert [p["min_time_gap_s"] for p in still.metrics["per_vehicle"]] == [None] * 5
    assert [p["time_below_time_gap_s"] for p in still.metrics["per_vehicle"]] == [0.0] * 5


def test_a_truck_in_a_car_platoon_gets_its_own_gap_and_the_car_behind_keeps_its_time_gap():
    data = read_source("hu2020-platoon-pf")
    data["vehicles"][2].update(vclass="truck", mass=15000, tau=0.9, length=12.0)
    data.update(duration=60.0, spacing={"policy": "vehicle", "standstill": 2.0, "headway": 0.6})
    data["initial"]["leader"]["speed"] = 23.0
    r = run(load_scenario(data))
    assert r.status == "succeeded", r.message
    p, v = r.trajectory.columns["p"], r.trajectory.columns["v"]
    lengths = np.array([4.0, 4.0, 12.0, 4.0, 4.0, 4.0])
    gaps = p[:, :-1] - p[:, 1:] - lengths[:-1]
    # In steady state every follower keeps s0 + h v behind whatever is ahead: the truck changes
    # the car behind it by nothing but its own length.
    np.testing.assert_allclose(gaps[-1], 2.0 + 0.6 * v[-1, 1:], atol=1e-3)
    # The car behind the truck never drives closer than its own time gap.
    assert (gaps[:, 2] / v[:, 3]).min() >= 0.6
    assert r.metrics["per_vehicle"][2]["min_time_gap_s"] >= 0.6


@pytest.mark.sumo
@pytest.mark.slow
@pytest.mark.parametrize("limited", [False, True], ids=["free", "force-limited"])
def test_ten_heterogeneous_vehicles_fall_back_and_rejoin_safely(limited):
    over = {}
    if limited:
        data = read_source(HETEROGENEOUS)
        for v in data["vehicles"]:
            v.update(force_max=2.0 * v["mass"], force_min=-6.0 * v["mass"])
        over = {"vehicles": data["vehicles"]}
    r = run(load_scenario(HETEROGENEOUS, over))
    m = r.metrics
    assert r.status == "succeeded", r.message
    assert m["collisions"] == 0 and m["sumo_collisions"] == [] and m["teleported_members"] == []
    assert np.isfinite(r.trajectory.columns["p"]).all()
    # Every acceleration within its vehicle's limits, and far from them: the switches are bumpless.
    a = r.trajectory.columns["a"]
    brake = np.array([v.max_brake for v in r.scenario.vehicles])
    accel = np.array([v.max_accel for v in r.scenario.vehicles])
    assert ((a >= -brake) & (a <= accel)).all()
    assert m["peak_abs_accel_mps2"] < 1.5 and m["peak_abs_jerk_mps3"] < 5.0
    assert not [v for v in m["violations"] if v["condition"] in ("accel", "jerk", "mismatch", "collision")]
    # v5 loses the leader; everyone behind it falls back with it, and every one of them rejoins.
    last = {}
    for e in m["fallback_events"]:
        last[e["vehicle"]] = e["mode"]
    assert set(last) == {"v5", "v6", "v7", "v8", "v9"} and set(last.values()) == {"cooperative"}
    assert m["final_max_abs_spacing_error_m"] < 1e-3
    # The tail loosens instead of braking hard: 25 m/s at the outage, never below 20 m/s.
    assert r.trajectory.columns["v"][:, 9].min() > 20.0


@pytest.mark.sumo
def test_a_string_on_the_fallback_does_not_amplify_a_leader_step():
    # Ten vehicles of different lags, every link down from t = 0: all of them drive on ACC, each
    # starting at its own equilibrium gap; the leader accelerates by 2 m/s.
    data = read_source(HETEROGENEOUS)
    data["vehicles"] = [{**v, "vclass": "passenger", "length": 4.0, "mass": 1500.0} for v in data["vehicles"]]
    taus = np.array([v["tau"] for v in data["vehicles"]])
    fb = load_scenario(HETEROGENEOUS).fallback
    h = string_stable_headway(taus, fb.k_gap, fb.k_speed, fb.headway)
    v0 = 20.0
    position, followers = 400.0, []
    for k in range(1, 10):
        position -= 4.0 + fb.standstill + h[k] * v0
        followers.append({"position": position, "speed": v0, "acceleration": 0.0})
    links = [{"from": f"v{k - 1}", "to": f"v{k}"} for k in range(1, 10)]
    data.update(
        duration=60.0,
        initial={"leader": {"position": 400.0, "speed": v0}, "followers": followers},
        topology={"preset": "pf", "events": [{"t": 0.0, "kind": "fail", "links": links}]},
        sumo={"network": "highway"},
    )
    r = run(load_scenario(data))
    assert r.status == "succeeded", r.message
    # A_i(s) = G_i(s) A_(i-1)(s) with |G_i(j w)| <= 1: no follower's acceleration has more energy than
    # the one ahead of it, and none peaks higher.
    a = r.trajectory.columns["a"]
    energy = np.sqrt(np.sum(a**2, axis=0) * 0.1)
    assert np.all(np.diff(energy) <= 1e-9), energy
    assert np.all(np.diff(np.abs(a).max(axis=0)) <= 1e-9)
    assert r.metrics["collisions"] == 0


@pytest.mark.sumo
def test_sumo_knows_each_vehicles_class_and_emission_class():
    quiet = {"duration": 8.0, "sumo.emissions": True, "sumo.background": [], "topology.events": []}
    r = run(load_scenario(HETEROGENEOUS, quiet))
    co2 = {e["id"]: e["co2_g"] for e in r.metrics["emissions"]}
    cars = [co2[v] for v in ("v0", "v1", "v3", "v5", "v7", "v9")]
    assert max(cars) - min(cars) < 1e-6 * max(cars), "the cars share SUMO's default class for passenger cars"
    assert co2["v4"] > 2.5 * max(cars) and co2["v8"] > co2["v4"], "a truck and a bus are not cars"
    petrol = run(load_scenario(HETEROGENEOUS, {**quiet, "vehicles.0.emission_class": "HBEFA4/PC_petrol_Euro-6ab"}))
    assert petrol.metrics["emissions"][0]["co2_g"] != co2["v0"]
    with pytest.raises(ScenarioError, match=r"vehicles\.4\.emission_class: emissionClass with name 'HBEFA4/Nope'"):
        load_scenario(HETEROGENEOUS, {**quiet, "vehicles.4.emission_class": "HBEFA4/Nope"})
