"""Scenario schema: what is refused, with which field and reason; overrides; resolution."""

import copy
import json

import pytest
import yaml

from platoon.apps.platoon.assembly import random_failures, timeline_of
from platoon.errors import ScenarioError
from platoon.scenario.builtins import BUILTINS, register_builtin
from platoon.scenario.kinds import kind_entry
from platoon.scenario.load import load_scenario, read_source, resolve, validate


def refused(data: dict) -> list[tuple[str, str]]:
    with pytest.raises(ScenarioError) as info:
        validate(data)
    return info.value.problems


@pytest.mark.parametrize(
    ("mutate", "field", "reason"),
    [
        (lambda d: d["vehicles"][2].update(mass=0), "vehicles.2.mass", "greater than or equal to 1"),
        (lambda d: d["vehicles"][3].update(tau=-0.1), "vehicles.3.tau", "greater than 0"),
        (lambda d: d.update(duration=0), "duration", "greater than 0"),
        (lambda d: d["integrator"].update(step=0), "integrator.step", "greater than 0"),
        (lambda d: d["spacing"].update(d_r=4.2), "spacing.d_r", "gap of 0.2 m behind a 4 m vehicle"),
        (
            lambda d: d["topology"].update(preset=None, links=[{"from": "v0", "to": "v1"}, {"from": "v9", "to": "v2"}]),
            "topology.links.1.from",
            "unknown vehicle 'v9'",
        ),
        (
            lambda d: d["topology"].update(preset=None, links=[{"from": "v0", "to": "v1"}, {"from": "v1", "to": "v2"}]),
            "topology",
            "no spanning tree rooted at the leader 'v0' at t = 0; no path from the leader to ['v3', 'v4', ",
        ),
        (
            lambda d: d["topology"].update(preset=None, links=[{"from": "v1", "to": "v0"}]),
            "topology.links.0.to",
            "the leader 'v0' receives nothing",
        ),
        (
            lambda d: d["topology"].update(events=[{"t": 5, "kind": "fail", "links": [{"from": "v2", "to": "v1"}]}]),
            "topology.events",
            "link v2 -> v1 is not in the graph",
        ),
        (
            lambda d: d["topology"].update(events=[{"t": 50, "kind": "fail", "links": [{"from": "v0", "to": "v1"}]}]),
            "topology.events.0.t",
            "after the end of the run",
        ),
        (lambda d: d["topology"].update(preset="ring"), "topology.preset", "unknown topology preset 'ring'"),
        (lambda d: d["leader_input"].update(times=[12, 10]), "leader_input", "strictly increasing"),
        (lambda d: d.update(durration=3), "durration", "Extra inputs are not permitted"),
        (lambda d: d["integrator"].update(method="euler"), "integrator.method", "unknown method 'euler'"),
        (lambda d: d["vehicles"].__setitem__(slice(1, None), []), "vehicles", "at least 2 items"),
    ],
)
def test_invalid_scenarios_name_the_field_and_the_reason(pf_data, mutate, field, reason):
    mutate(pf_data)
    problems = refused(pf_data)
    assert any(path == field and reason in msg for path, msg in problems), problems


def test_error_text_lists_every_problem(pf_data):
    pf_data["vehicles"][1]["mass"] = -1
    pf_data["vehicles"][2]["tau"] = 0
    text = str(ScenarioError(refused(pf_data)))
    assert "vehicles.1.mass: Input should be greater than or equal to 1" in text  # a kilogram at least
    assert "vehicles.2.tau: Input should be greater than 0" in text


def test_overrides_follow_dotted_paths_and_list_indices():
    s = load_scenario("hu2020-platoon-pf", {"vehicles.0.tau": 0.71, "duration": 20, "controller.phi": 12})
    assert s.vehicles[0].tau == 0.71 and s.duration == 20 and s.controller.phi == 12
    # Defaults not written in the file are reachable too (the resolved form is overridden).
    assert load_scenario("hu2020-platoon-pf", {"metrics.settle_tol": 0.01}).metrics.settle_tol == 0.01


@pytest.mark.parametrize(
    ("override", "reason"),
    [
        ({"vehicles.9.tau": 1}, "index 9 out of range (list has 6 items)"),
        ({"controler.phi": 3}, "no field 'controler' here"),
        ({"vehicles.0.tau.x": 1}, "vehicles.0.tau is a value"),
        ({"vehicles.x.tau": 1}, "'x' is not a list index"),
        ({"vehicles.1.tau": -2}, "Input should be greater than 0"),
    ],
)
def test_bad_overrides_are_refused(override, reason):
    with pytest.raises(ScenarioError, match=reason.replace("(", r"\(").replace(")", r"\)")):
        load_scenario("hu2020-platoon-pf", override)


def test_resolved_scenario_round_trips(tmp_path):
    s = load_scenario("hu2020-platoon-linkfail")
    data = resolve(s)
    assert data["vehicles"][0]["air_density"] == 1.225
    assert data["topology"]["events"][0]["links"][0] == {"from": "v0", "to": "v2", "weight": 1.0}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    assert load_scenario(path) == s
    ypath = tmp_path / "s.yaml"
    ypath.write_text(yaml.safe_dump(data))
    assert load_scenario(ypath) == s


def test_unknown_source_and_bad_files_are_clear(tmp_path):
    with pytest.raises(ScenarioError, match="neither a built-in scenario"):
        read_source("hu2020-nope")
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicles: [\n")
    with pytest.raises(ScenarioError, match=r"bad\.yaml is not valid YAML"):
        read_source(bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="mapping at the top level"):
        read_source(bad)


def test_builtin_registry_refuses_duplicates():
    assert {"hu2020-platoon-pf", "hu2020-platoon-tpf", "hu2020-platoon-linkfail"} <= set(BUILTINS)
    with pytest.raises(ValueError, match="already registered"):
        register_builtin("hu2020-platoon-pf", BUILTINS["hu2020-platoon-pf"])


def test_builtins_share_table_61(pf_data):
    for name in ("hu2020-platoon-tpf", "hu2020-platoon-linkfail"):
        other = read_source(name)
        assert other["vehicles"] == pf_data["vehicles"]
        assert other["leader_input"] == pf_data["leader_input"]
    s = validate(copy.deepcopy(pf_data))
    assert [v.mass for v in s.vehicles] == [1753, 1837, 1942, 1764, 1029, 1688]
    assert [v.tau for v in s.vehicles] == [0.51, 0.55, 0.62, 0.52, 0.33, 0.48]


def two_platoons(pf_data):
    for k, v in enumerate(pf_data["vehicles"]):
        v["platoon"] = "a" if k < 3 else "b"
    return pf_data


def test_presets_apply_within_each_platoon(pf_data):
    s = validate(two_platoons(pf_data))
    assert s.leaders == ["v0", "v3"]
    assert s.platoons == {"a": ["v0", "v1", "v2"], "b": ["v3", "v4", "v5"]}
    assert {(lk.sender, lk.receiver) for lk in s.links()} == {("v0", "v1"), ("v1", "v2"), ("v3", "v4"), ("v4", "v5")}


@pytest.mark.parametrize(
    ("mutate", "field", "reason"),
    [
        (
            lambda d: d["topology"].update(
                preset=None,
                links=[
                    {"from": "v0", "to": "v1"},
                    {"from": "v1", "to": "v2"},
                    {"from": "v2", "to": "v4"},
                    {"from": "v3", "to": "v5"},
                ],
            ),
            "topology.links.2",
            "'v2' and 'v4' are in different platoons",
        ),
        (lambda d: d["vehicles"][5].update(platoon="c"), "vehicles", "platoon 'c' has no follower"),
        (
            lambda d: d["initial"].update(leaders={"z": {"position": 0, "speed": 0}}),
            "initial.leaders.z",
            "no platoon 'z'",
        ),
    ],
)
def test_invalid_platoon_structures_are_refused(pf_data, mutate, field, reason):
    data = two_platoons(pf_data)
    mutate(data)
    problems = refused(data)
    assert any(path == field and reason in msg for path, msg in problems), problems


@pytest.mark.parametrize(
    ("name", "override", "field", "reason"),
    [
        ("hu2020-platoon-pf", {"duration": -1}, "duration", "greater than 0"),
        ("hu2020-tgft-surveillance", {"duration": -1}, "duration", "greater than 0"),
        ("hu2020-fcc-satellites", {"duration": -1}, "duration", "greater than 0"),
        ("hu2020-trirotor-hexagon", {"duration": -1}, "duration", "greater than 0"),
        # Inside tagged unions: the tag (piecewise_constant, uniform, ring) is not a field the user wrote.
        ("hu2020-platoon-pf", {"leader_input.times": ["soon"]}, "leader_input.times.0", "valid number"),
        ("hu2020-tgft-surveillance", {"initial.low": "x"}, "initial.low", "valid number"),
        ("hu2020-fcc-satellites", {"formation.omega": "x"}, "formation.omega", "valid number"),
        ("hu2020-trirotor-hexagon", {"formation.radius": 0}, "formation.radius", "greater than 0"),
        ("hu2020-fcc-satellites", {"backend": "sumo"}, "backend", "unknown backend 'sumo' for containment"),
        # Only the platoon's law has a linear part for the exponential integrator to split off.
        ("hu2020-fcc-satellites", {"integrator.method": "etdrk4"}, "integrator.method", "unknown method 'etdrk4'"),
        ("hu2020-tgft-surveillance", {"integrator.method": "RK4"}, "integrator.method", "known: ['rk4', 'RK45'"),
        ("hu2020-platoon-pf", {"controller.law": "pid"}, "controller.law", "unknown control law 'pid'"),
        ("hu2020-platoon-pf", {"controller.phi": -1}, "controller.phi", "greater than 0"),
        ("platoon-v2v-pf", {"sumo.step_length": 2}, "sumo.step_length", "less than or equal to 1"),
        ("platoon-v2v-pf", {"sumo.network": "atlantis"}, "sumo.network", "unknown network 'atlantis'"),
        ("platoon-v2v-pf", {"sumo.route": "nowhere"}, "sumo.route", "no route 'nowhere' in network 'highway'"),
        ("platoon-v2v-pf", {"sumo.step_length": 0.105}, "integrator.step", "divides sumo.step_length"),
        ("platoon-v2v-pf", {"backend": "ode"}, "communication.mode", "'v2v' runs on backend 'sumo'"),
    ],
)
def test_every_kind_names_its_own_fields(name, override, field, reason):
    with pytest.raises(ScenarioError) as info:
        load_scenario(name, override)
    assert any(path == field and reason in msg for path, msg in info.value.problems), info.value.problems


def test_unknown_kinds_and_foreign_sections_are_refused(pf_data):
    with pytest.raises(ScenarioError, match=r"kind: unknown scenario kind 'boids'; known: \['containment'"):
        validate({**pf_data, "kind": "boids"})
    swarm = read_source("hu2020-trirotor-hexagon")
    assert ("sumo", "Extra inputs are not permitted") in refused({**swarm, "sumo": {}})


def test_a_rule_on_a_section_left_to_its_defaults_names_the_whole_path(pf_data):
    del pf_data["integrator"]  # the sumo backend's rule on integrator.step must still say integrator.step
    pf_data.update(backend="sumo", sumo={"step_length": 0.105})
    assert any(path == "integrator.step" for path, _ in refused(pf_data))


def test_the_resolved_form_holds_the_chosen_backend_and_law():
    ode = resolve(load_scenario("hu2020-platoon-pf"))
    assert "sumo" not in ode and ode["controller"]["law"] == "hu2020-adaptive"
    on_sumo = resolve(load_scenario("hu2020-platoon-pf", backend="sumo"))
    assert on_sumo["sumo"]["network"] == "highway" and on_sumo["sumo"]["step_length"] == 0.1
    # A default of another backend's section is reachable by --set as soon as that backend is chosen.
    moved = load_scenario("hu2020-platoon-pf", {"sumo.network": "ring"}, backend="sumo")
    assert moved.sumo.network == "ring"


def test_a_scenario_is_validated_once_and_assembled_once_per_run(monkeypatch):
    import platoon.apps.platoon.assembly as assembly
    import platoon.scenario.load as load
    from platoon import run

    validations, timelines = [], []
    real_validate, real_timeline = load.validate, assembly.Timeline
    monkeypatch.setattr(load, "validate", lambda data: validations.append(1) or real_validate(data))
    monkeypatch.setattr(assembly, "Timeline", lambda *a: timelines.append(1) or real_timeline(*a))
    load_scenario("hu2020-platoon-tpf", {"duration": 10.0, "controller.phi": 12.0})
    assert len(validations) == 1, "paths the file writes are overridden in place: one validation"
    failing = {"rate": 0.1, "mean_outage": 1.0, "seed": 1}
    scenario = load_scenario("hu2020-platoon-tpf", {"duration": 10.0, "topology.random_failures": failing})
    assert timelines == [], "validation draws no random failure and builds no timeline"
    run(scenario)
    assert len(timelines) == 1, "the run assembles its timeline once"


def test_setting_another_law_drops_the_old_laws_parameters():
    sc = load_scenario("hu2020-platoon-pf", {"controller.law": "acc", "controller.headway": 0.5})
    assert sc.controller.law == "acc" and sc.controller.headway == 0.5 and sc.controller.lambda_ == 0.1
    same = load_scenario("hu2020-platoon-pf", {"controller.law": "hu2020-adaptive", "controller.phi": 20.0})
    assert (same.controller.gamma, same.controller.phi) == (100.0, 20.0)


def counted(failing: dict, **overrides) -> list:
    """The random failures ``failing`` draws on the tpf built-in, as ``(t, kind, link)``."""
    scenario = load_scenario("hu2020-platoon-tpf", {"topology.random_failures": failing, **overrides})
    return [(ev.t_s, ev.kind, ev.edges) for ev in random_failures(scenario, scenario.initial_graph())]


def test_count_fails_exactly_that_many_distinct_links_once_inside_the_window():
    events = counted({"count": 2, "window": [8, 20], "seed": 3})
    assert [kind for _, kind, _ in events] == ["fail", "fail"], "no mean_outage: they stay down"
    assert len({link for _, _, link in events}) == 2
    assert all(8.0 <= t <= 20.0 for t, _, _ in events)
    assert events == counted({"count": 2, "window": [8, 20], "seed": 3}), "the seed alone decides the draws"
    assert counted({"count": 0, "seed": 3}) == []
    # Every one of tpf's 9 links drawn: each fails once, whatever the seed.
    every = counted({"count": 9, "seed": 5})
    assert len({link for _, _, link in every}) == 9 and all(0 <= t <= 40.0 for t, _, _ in every)


def test_counted_failures_come_back_after_their_outage_within_the_run():
    events = counted({"count": 9, "window": [0, 10], "mean_outage": 3.0, "seed": 1})
    fails = {link: t for t, kind, link in events if kind == "fail"}
    restores = {link: t for t, kind, link in events if kind == "restore"}
    assert len(fails) == 9 and restores, "a 3 s mean outage from before 10 s mostly ends before 40 s"
    assert all(fails[link] < t < 40.0 for link, t in restores.items())
    scenario = load_scenario("hu2020-platoon-tpf", {"topology.random_failures": {"count": 9, "mean_outage": 3.0}})
    assert len(timeline_of(scenario).events) <= kind_entry("platoon").budget(scenario).events == 18


def test_the_poisson_draws_are_unchanged_by_the_count_mode():
    # Figures of the built-ins depend on these draws: pinned from before the count mode existed.
    events = counted({"rate": 0.05, "mean_outage": 2.0, "seed": 7})
    assert len(events) == 41
    assert events[0] == (14.15058511583843, "fail", (("v0", "v1"),))
    assert events[-1] == (35.29550905660205, "restore", (("v4", "v5"),))


@pytest.mark.parametrize(
    ("failing", "field", "words"),
    [
        ({"rate": 0.1, "count": 1, "mean_outage": 1.0}, "topology.random_failures", "exactly one of 'rate'"),
        ({"seed": 1}, "topology.random_failures", "exactly one of 'rate'"),
        ({"rate": 0.1}, "topology.random_failures", "'rate' needs 'mean_outage'"),
        ({"count": 10}, "topology.random_failures.count", "10 links to fail, but only 9 candidate links"),
        ({"count": 1, "window": [5, 50]}, "topology.random_failures.window", "ends at 50 s, after the end of the run"),
        ({"count": 1, "window": [9, 5]}, "topology.random_failures.window", "t_from (9 s) must not be after"),
        ({"rate": 0.1, "mean_outage": 1.0, "window": [1, 2]}, "topology.random_failures", "only used with 'count'"),
        (
            {"count": 2, "links": [{"from": "v0", "to": "v1"}, {"from": "v0", "to": "v1"}]},
            "topology.random_failures.links.1",
            "listed twice",
        ),
    ],
)
def test_bad_random_failure_modes_are_refused_naming_the_field(failing, field, words):
    with pytest.raises(ScenarioError) as info:
        load_scenario("hu2020-platoon-tpf", {"topology.random_failures": failing})
    assert any(path == field and words in reason for path, reason in info.value.problems), info.value.problems
