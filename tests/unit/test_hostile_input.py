"""Hostile scenarios: non-finite numbers, control characters, budgets refused before validation,
and validation that stays O(n log n) in the size of the scenario."""

import gc
import json
import math
import time

import numpy as np
import pytest
import yaml

from platoon.errors import BudgetError, ScenarioError
from platoon.scenario import load as load_module
from platoon.scenario.builtins import BUILTINS
from platoon.scenario.kinds import kind_entry
from platoon.scenario.limits import Limits, admit, check_budget
from platoon.scenario.load import load_scenario, parse_value, read_source, validate
from platoon.scenario.specs import MAX_STATE

SERVICE = Limits(agents=2_000, steps=2e6, samples=5e6, events=1e5, values=50_000, lift="ask the operator")
"""The service's default limits (services/core/config.py), with a graph-event limit."""


def problems(source, overrides=None, **kw) -> list[tuple[str, str]]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(source, overrides, **kw)
    return info.value.problems


@pytest.mark.parametrize(
    ("source", "path", "value"),
    [
        ("hu2020-platoon-pf", "vehicles.1.mass", math.inf),
        ("hu2020-platoon-pf", "leader_input.values.1", math.nan),
        ("hu2020-platoon-pf", "leader_input.times.0", -math.inf),
        ("hu2020-platoon-pf", "controller.gamma", math.inf),
        ("hu2020-platoon-pf", "initial.leader.position", math.nan),
        ("hu2020-platoon-pf", "duration", math.inf),
        ("hu2020-platoon-twolane", "sumo.step_length", math.nan),
        ("hu2020-fcc-robots", "virtual_leader_state.0", math.inf),
        ("hu2020-fcc-robots", "dynamics.A.0.1", math.nan),
        ("hu2020-tgft-surveillance", "design.mu", math.inf),
        ("hu2020-trirotor-hexagon", "uav.mass", math.inf),
        ("hu2020-trirotor-hexagon", "step", math.inf),
        ("hu2020-trirotor-hexagon", "design.Q.0", math.nan),
    ],
)
def test_every_float_field_refuses_nan_and_infinities(source, path, value):
    assert problems(source, {path: value}) == [(path, "Input should be a finite number")]


@pytest.mark.parametrize(
    ("path", "value"),
    [
        ("initial.leader.position", 1e17),  # the 10 m gaps round away there: a false collision at t = 0
        ("initial.leader.speed", 1e300),
        ("initial.leader.acceleration", -1e4),
        ("spacing.d_r", 1e300),  # the followers' desired places would round the spacing errors to zero
        ("vehicles.1.mass", 1e-300),  # the jerk taken back from the force rounds to 7.6e286 m/s^3
    ],
)
def test_magnitudes_no_float_resolves_a_platoon_at_are_refused_naming_the_field(path, value):
    [(where, why)] = problems("hu2020-platoon-pf", {path: value})
    assert where == path and why.startswith(("Input should be less than", "Input should be greater than"))


@pytest.mark.parametrize(
    ("source", "path", "value"),
    [
        # At 1e300 LSODA's first step overflowed: 400,000 steps at t = 0 (42 s), then a failed run.
        ("hu2020-fcc-satellites", "initial.high", 1e300),
        ("hu2020-fcc-robots", "virtual_leader_state.0", 1e300),
        ("hu2020-fcc-robots", "initial.states.r3.1", -2e6),
        ("hu2020-tgft-surveillance", "leader_initial.t13.0", 1e300),
        ("hu2020-tgft-surveillance", "leaders.0.input.values.1.0", 1e300),
    ],
)
def test_tracking_and_containment_states_and_inputs_past_the_bound_are_refused(source, path, value):
    [(where, why)] = problems(source, {path: value})
    assert where == path and why.startswith(("Input should be less than", "Input should be greater than"))
    # The bound itself is a state the schema takes.
    load_scenario(source, {path: math.copysign(MAX_STATE, value)})


@pytest.mark.parametrize(
    ("source", "path", "value", "where"),
    [
        ("hu2020-platoon-pf", "duration", True, "duration"),  # YAML's `yes`: lax validation ran it for 1 s
        ("hu2020-platoon-pf", "vehicles.1.mass", "1837", "vehicles.1.mass"),
        ("hu2020-fcc-robots", "virtual_leader_state", [False, 0.0, 0.7, 0.0], "virtual_leader_state.0"),
        ("hu2020-trirotor-hexagon", "uav.inertia", [0.01, True, 0.02, 0.0], "uav.inertia.1"),
    ],
)
def test_a_number_is_neither_a_boolean_nor_a_text(source, path, value, where):
    assert problems(source, {path: value}) == [(where, "Input should be a valid number")]


def test_yaml_yes_is_no_duration_and_arrays_still_fill_fixed_length_fields(tmp_path):
    text = yaml.safe_dump(read_source("hu2020-platoon-pf")).replace("duration: 40.0", "duration: yes")
    (tmp_path / "s.yaml").write_text(text, encoding="utf-8")
    assert problems(tmp_path / "s.yaml") == [("duration", "Input should be a valid number")]
    # YAML 1.1 reads 1e2 as text (it asks for a dot); the loader reads it as YAML 1.2 does, a number.
    (tmp_path / "s.yaml").write_text(text.replace("duration: yes", "duration: 1e2"), encoding="utf-8")
    assert load_scenario(tmp_path / "s.yaml").duration == 100.0
    assert [parse_value(t) for t in ("1e9", "-2.5E-3", "1e9x", "v1e3")] == [1e9, -2.5e-3, "1e9x", "v1e3"]
    sc = load_scenario(
        "hu2020-trirotor-hexagon", {"uav.inertia": [0.01, 0.01, 0.02, 0], "disturbance.wind.mean": [1, 0, 0]}
    )
    assert sc.uav.inertia == (0.01, 0.01, 0.02, 0.0) and sc.disturbance.wind.mean == (1.0, 0.0, 0.0)


def test_numpy_values_and_tuples_from_python_callers_validate_as_the_numbers_and_lists_they_hold():
    sc = load_scenario("platoon-v2v-pf", {"communication.seed": np.int64(7), "vehicles.0.tau": np.float32(0.5)})
    assert sc.communication.seed == 7 and type(sc.communication.seed) is int and sc.vehicles[0].tau == 0.5
    sc = load_scenario("hu2020-fcc-robots", {"virtual_leader_state": (0.5, 0, 0.7, 0)})
    assert (
        sc.virtual_leader_state
        == load_scenario("hu2020-fcc-robots", {"virtual_leader_state": np.array([0.5, 0, 0.7, 0])}).virtual_leader_state
        == [0.5, 0.0, 0.7, 0.0]
    )
    assert problems("hu2020-platoon-pf", {"vehicles.0.tau": np.bool_(True)}) == [
        ("vehicles.0.tau", "Input should be a valid number")
    ]


def test_a_v2v_delay_no_packet_arrives_within_is_refused():
    [(where, why)] = problems("platoon-v2v-pf", {"communication.delay": 1e300})
    assert where == "communication.delay" and why.endswith("no packet would arrive")


def test_yaml_and_json_non_finite_tokens_reach_the_schema_and_are_refused(tmp_path):
    data = read_source("hu2020-platoon-pf")
    text = yaml.safe_dump(data).replace("mass: 1837", "mass: .inf")
    (tmp_path / "s.yaml").write_text(text, encoding="utf-8")
    assert problems(tmp_path / "s.yaml") == [("vehicles.1.mass", "Input should be a finite number")]
    data["leader_input"]["values"][1] = math.nan  # json writes NaN, which json.loads reads back
    (tmp_path / "s.json").write_text(json.dumps(data), encoding="utf-8")
    assert "NaN" in (tmp_path / "s.json").read_text(encoding="utf-8")
    assert problems(tmp_path / "s.json") == [("leader_input.values.1", "Input should be a finite number")]


@pytest.mark.parametrize(
    ("path", "value", "what"),
    [
        ("name", "pf\x00", "'\\x00' at index 2"),
        ("name", "two\nlines", "'\\n' at index 3"),
        ("title", "a\x1bb", "'\\x1b' at index 1"),
        ("description", "bell\x07", "'\\x07' at index 4"),
        ("vehicles.0.id", "v\x000", "'\\x00' at index 1"),
        ("vehicles.1.platoon", "p\x7f", "'\\x7f' at index 1"),
    ],
)
def test_names_ids_and_text_refuse_control_characters(path, value, what):
    [(field, reason)] = problems("hu2020-platoon-pf", {path: value})
    assert field == path
    assert reason.endswith(f"contains the control character {what}")


def test_a_description_keeps_its_tabs_and_newlines():
    text = "line one\n\tline two"
    assert load_scenario("hu2020-platoon-pf", {"description": text}).description == text


def test_ids_as_keys_refuse_control_characters():
    data = read_source("hu2020-fcc-robots")
    data["initial"] = {"mode": "given", "states": {"r\x00": [0, 0, 0, 0]}}
    assert any(p.startswith("initial.states") and "'\\x00'" in r for p, r in problems(data))


@pytest.mark.parametrize(
    ("source", "overrides", "field", "words"),
    [
        ("hu2020-platoon-pf", {"duration": "1e12"}, "duration", "5e+14 integration steps"),
        ("hu2020-platoon-pf", {"integrator.record_interval": 1e-9}, "integrator.record_interval", "2.4e+11 recorded"),
        ("hu2020-platoon-pf", {"integrator.step": 1e-7}, "integrator.step", "4e+08 integration steps"),
        (
            "hu2020-platoon-pf",
            {"topology.random_failures": {"rate": 2000, "mean_outage": 1e-4}},
            "topology.random_failures",
            "expected changes of the communication graph",
        ),
        ("hu2020-fcc-robots", {"integrator.record_interval": 1e-6}, "integrator.record_interval", "samples"),
        ("hu2020-tgft-surveillance", {"integrator.step": 1e-6}, "integrator.step", "1e+08 integration steps"),
        ("hu2020-trirotor-hexagon", {"record_interval": 1e-6}, "record_interval", "3.5e+08 recorded samples"),
        ("hu2020-trirotor-hexagon", {"switch_period": 1e-4}, "switch_period", "5e+05 expected changes"),
    ],
)
def test_admission_refuses_what_would_cost_too_much_naming_the_field(source, overrides, field, words):
    found = problems(source, overrides, limits=SERVICE)
    [reason] = [r for p, r in found if p == field and words in r]
    assert "above the limit of" in reason and reason.endswith("; ask the operator")


def test_v2v_beacons_finer_than_the_step_are_refused():
    found = problems("platoon-v2v-pf", {"communication.beacon_period": 1e-9})
    assert found == [("communication.beacon_period", "1e-09 s is below integrator.step (0.002 s)")]


def test_admission_refuses_before_building_any_model(monkeypatch):
    """The 26,000-vehicle request and the random-failure bomb never reach validation."""

    def no_validation(data):
        raise AssertionError("validated a scenario that admission should have refused")

    monkeypatch.setattr(load_module, "validate", no_validation)
    data = read_source("hu2020-platoon-pf")
    data["vehicles"] = [{"id": f"v{k}", "mass": 1500, "tau": 0.5} for k in range(26_000)]
    start = time.process_time()  # CPU time: a loaded machine does not stretch it
    found = problems(data, limits=SERVICE)
    assert time.process_time() - start < 5.0  # a linear pass: milliseconds, where validating took seconds
    assert ("vehicles", "26000 agents exceed the limit of 2000; ask the operator") in found
    bomb = {"topology": {"preset": "pf", "random_failures": {"rate": 2000, "mean_outage": 1e-4}}}
    [(field, reason)] = problems("hu2020-platoon-pf", bomb, limits=SERVICE)
    # At least 5 links (pf of six vehicles), two events per mean cycle of 1/2000 + 1e-4 s, over 40 s.
    assert field == "topology.random_failures" and float(reason.split()[0]) >= 2 * 5 * 40 / 6e-4


def test_admission_leaves_wrong_types_to_validation():
    for data in (
        {"duration": "soon", "vehicles": 7, "integrator": [1]},
        {"kind": "swarm", "duration": -1, "uavs": {"a": 1}, "step": None, "switch_period": "x"},
        {"kind": 3},
        {"kind": "tracking", "duration": True, "integrator": {"step": "tiny"}},
    ):
        admit(data, Limits(agents=1, steps=1, samples=1, events=1))
    admit({"topology": {"random_failures": {"rate": "high", "links": 3}}, "duration": 10}, Limits(events=0))


def test_an_unusable_interval_counts_at_its_default_and_validation_names_it():
    [(field, reason)] = problems("hu2020-platoon-pf", {"integrator.step": "fast"}, limits=SERVICE)
    assert field == "integrator.step" and "valid number" in reason


def test_the_exact_budget_is_checked_after_validation():
    scenario = load_scenario("hu2020-platoon-pf")
    with pytest.raises(BudgetError) as info:
        check_budget(scenario, Limits(samples=24_000))
    assert [p for p, _ in info.value.problems] == ["duration"]
    with pytest.raises(BudgetError):
        load_scenario(scenario, limits=Limits(samples=24_000))
    assert check_budget(scenario, Limits(samples=24_006)).samples == 24_006


def test_a_budget_error_is_one_line_and_a_scenario_error():
    with pytest.raises(ScenarioError) as info:
        load_scenario("hu2020-platoon-pf", {"duration": 1e12}, limits=SERVICE)
    assert isinstance(info.value, BudgetError)
    assert "\n" not in str(info.value) and str(info.value).startswith("over the run's limits: duration: ")


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_every_builtin_fits_the_command_line_and_service_limits_and_its_estimate_bounds_it(name):
    for limits in (Limits.for_this_machine(), SERVICE):
        scenario = load_scenario(name, limits=limits)
    entry = kind_entry(scenario.kind)
    exact, estimated = entry.budget(scenario), entry.estimate.get()(read_source(name))
    assert (estimated.agents, estimated.steps, estimated.samples) == (exact.agents, exact.steps, exact.samples)
    assert estimated.events >= exact.events


def test_the_random_failure_estimate_bounds_the_exact_count():
    failing = {"rate": 0.05, "mean_outage": 2.0}
    scenario = load_scenario("hu2020-platoon-tpf", {"topology.random_failures": failing})
    exact = kind_entry("platoon").budget(scenario).events
    data = read_source("hu2020-platoon-tpf")
    data["topology"]["random_failures"] = failing
    estimated = kind_entry("platoon").estimate.get()(data).events
    assert exact == pytest.approx(2 * 9 * 40 / (20 + 2))  # tpf of six vehicles: 9 links
    assert estimated >= exact


def test_machine_limits_scale_with_memory(monkeypatch):
    from platoon.scenario import limits

    monkeypatch.setattr(limits, "physical_memory", lambda: 2**30)
    small = Limits.for_this_machine()
    assert small.samples == 0.5 * 2**30 / limits.BYTES_PER_SAMPLE and small.agents is None


def _best_of(runs: int, func) -> float:
    best = math.inf
    for _ in range(runs):
        gc.collect()  # no collection of an earlier run's garbage inside this one
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best


def _platoon_with_events(n: int) -> dict:
    data = read_source("hu2020-platoon-pf")
    data["vehicles"] = [{"id": f"v{k}", "mass": 1500, "tau": 0.5, "platoon": f"p{k // 2}"} for k in range(n)]
    # every other platoon's link fails and comes back: n/2 events on n/2 links, n/2 leaders
    data["topology"]["events"] = [
        {"t": 1.0 + k * 1e-3, "kind": kind, "links": [{"from": f"v{2 * k}", "to": f"v{2 * k + 1}"}]}
        for k in range(0, n // 2, 2)
        for kind in ("fail", "restore")
    ]
    return data


def _tracking_with_groups(n: int) -> dict:
    data = read_source("hu2020-tgft-surveillance")
    followers = [f"f{k}" for k in range(n)]
    leader = data["leaders"][0]["id"]
    data["followers"] = followers
    data["leaders"] = data["leaders"][:1]
    data["leader_initial"] = {}
    data["initial"] = {"mode": "uniform"}
    formation = data["phases"][0]["subgroups"][0]["formation"]
    data["phases"] = [
        {
            "start": 0.0,
            "links": [{"from": leader, "to": f} for f in followers],
            "subgroups": [{"followers": [f], "leaders": [leader], "formation": formation} for f in followers],
        }
    ]
    return data


@pytest.mark.parametrize("build", [_platoon_with_events, _tracking_with_groups])
def test_validation_grows_no_faster_than_n_log_n(build):
    """Eight times the scenario must cost well under 64 times as much: the quadratic steps measured 36 to
    57 times, the linear ones 8 to 10 (the margin is for a loaded machine)."""
    small, large = build(1_000), build(8_000)
    validate(small)  # imports and caches out of the timing
    t_small = _best_of(3, lambda: validate(small))
    t_large = _best_of(3, lambda: validate(large))
    assert t_large < 24 * t_small + 0.25, (t_small, t_large)


def test_an_override_of_a_left_out_field_is_admitted_with_its_value():
    """Admission sees the merged scenario: an override that lowers the cost is counted, one that raises it too."""
    data = read_source("hu2020-platoon-pf")
    del data["integrator"]
    data["duration"] = 4_000.0  # 2.4e6 samples at the default record interval, 2.4e4 every second
    tight = Limits(samples=1e5)
    assert problems(data, limits=tight)[0][0] == "duration"
    assert load_scenario(data, {"integrator.record_interval": 1.0}, limits=tight).integrator.record_interval == 1.0
    [(field, _)] = problems(data, {"integrator.record_interval": 1e-9}, limits=Limits(samples=1e9))
    assert field == "integrator.record_interval"


def test_a_scenario_of_too_many_values_is_refused_naming_its_longest_list(pf_data):
    pf_data["topology"] = {"links": [{}] * 60_000}
    with pytest.raises(BudgetError) as info:
        load_scenario(pf_data, limits=SERVICE)
    ((where, reason),) = info.value.problems
    assert where == "topology.links" and "60000 items" in reason and "50000 values" in reason


def test_values_in_overrides_count_too():
    with pytest.raises(BudgetError) as info:
        load_scenario("hu2020-platoon-pf", {"topology": {"links": [{}] * 60_000}}, limits=SERVICE)
    assert info.value.problems[0][0] == "topology.links"


def test_deep_nesting_is_refused_without_recursing(pf_data):
    node: dict = {}
    pf_data["x"] = node
    for _ in range(5_000):  # deeper than Python's recursion limit
        node["a"] = {}
        node = node["a"]
    with pytest.raises(BudgetError) as info:
        load_scenario(pf_data, {"duration": 2.0}, limits=Limits())
    assert "nested more than 64 levels" in info.value.problems[0][1]


def test_every_builtin_is_within_the_default_depth_and_the_service_values():
    for name in BUILTINS:
        load_scenario(name, limits=SERVICE)


def test_a_refusal_lists_fifty_problems_and_counts_the_rest(pf_data):
    pf_data["topology"] = {"links": [{}] * 1_000}
    got = problems(pf_data)
    assert len(got) == 51 and got[-1] == ("", "and 1950 more problems")


@pytest.mark.parametrize("index", ["--1", "²", "٣", "9" * 5000, "+1"])
def test_an_override_index_must_be_ascii_digits(index):
    got = problems("hu2020-platoon-pf", {f"vehicles.{index}.mass": 1.0})
    assert got[0][0] == f"vehicles.{index}" and "is not a list index" in got[0][1]


def test_an_integer_of_hundreds_of_digits_is_invalid_not_a_crash(pf_data):
    pf_data["duration"] = 10**400
    assert problems(pf_data, limits=SERVICE)[0][0] == "duration"


def test_an_etdrk4_budget_counts_its_rk4_fallback_steps():
    # Every exponential step of 0.1 s may be taken again with RK4 at 2 ms (a limit that binds throughout).
    etd = {"integrator.method": "etdrk4", "integrator.step": 0.1, "duration": 400.0}
    tight = Limits(steps=1e5)  # RK4 at 2 ms over 400 s takes 2e5 steps, ETDRK4 4,000
    [(field, reason)] = problems("hu2020-platoon-pf", etd, limits=tight)
    assert field == "duration" and "integrator.fallback_step = 0.002 s" in reason
    finer = {**etd, "duration": 40.0, "integrator.fallback_step": 1e-4}
    [(field, _)] = problems("hu2020-platoon-pf", finer, limits=tight)
    assert field == "integrator.fallback_step"
    scenario = load_scenario("hu2020-platoon-pf", {**etd, "duration": 40.0, "integrator.fallback_step": 0.01})
    assert check_budget(scenario, Limits()).steps == pytest.approx(4_000)  # the exponential step is the finer
