"""Sweep files: blocks, seeds and keys planned before anything runs; refusals name the axis and the field."""

from __future__ import annotations

import pytest

from platoon.batch.sweep import load_sweep, scenario_key
from platoon.errors import BudgetError, ScenarioError

BASE = {"base": "hu2020-platoon-pf", "set": {"duration": 1.0}}


def test_blocks_multiply_in_order_and_each_point_runs_once_per_seed():
    plan = load_sweep(
        {
            **BASE,
            "list": [{"controller.gamma": 50.0}, {"controller.gamma": 100.0, "controller.phi": 20.0}],
            "zip": {"vehicles.1.tau": [0.4, 0.6], "vehicles.1.mass": [1500.0, 1900.0]},
            "grid": {"spacing.d_r": [5.0, 6.0]},
            "seeds": [3, 9],
        }
    )
    assert len(plan.tasks) == 2 * 2 * 2 * 2
    assert plan.axes == ["controller.gamma", "controller.phi", "vehicles.1.tau", "vehicles.1.mass", "spacing.d_r"]
    first, last = plan.tasks[0], plan.tasks[-1]
    assert first.values == {
        "controller.gamma": 50.0,
        "vehicles.1.tau": 0.4,
        "vehicles.1.mass": 1500.0,
        "spacing.d_r": 5.0,
    }
    assert (first.seed, last.seed) == (3, 9)
    assert last.scenario["controller"]["phi"] == 20.0 and last.scenario["vehicles"][1]["mass"] == 1900.0
    assert last.scenario["communication"]["seed"] == 9 and last.scenario["duration"] == 1.0
    assert len(plan.unique()) == len(plan.tasks)


def test_random_draws_come_from_the_seed_alone():
    sweep = {
        **BASE,
        "random": {"samples": 5, "seed": 4, "axes": {"vehicles.2.tau": {"dist": "uniform", "low": 0.3, "high": 0.7}}},
    }
    a, b = load_sweep(sweep), load_sweep(sweep)
    taus = [t.values["vehicles.2.tau"] for t in a.tasks]
    assert taus == [t.values["vehicles.2.tau"] for t in b.tasks] and len(set(taus)) == 5
    assert all(0.3 <= x < 0.7 for x in taus)
    assert [t.key for t in a.tasks] == [t.key for t in b.tasks]
    other = load_sweep({**sweep, "random": {**sweep["random"], "seed": 5}})
    assert [t.values["vehicles.2.tau"] for t in other.tasks] != taus


def test_a_key_is_the_resolved_scenario_so_equal_points_share_one_simulation():
    plan = load_sweep({**BASE, "grid": {"controller.phi": [10.0, 10]}})
    assert plan.tasks[0].key == plan.tasks[1].key and len(plan.unique()) == 1
    assert scenario_key({"b": 1, "a": 2.5}) == scenario_key({"a": 2.5, "b": 1})


def test_a_sweep_too_large_is_refused_from_its_sizes_before_any_point_is_built():
    grid = {f"vehicles.{k}.tau": [0.3 + 0.01 * i for i in range(100)] for k in range(1, 4)}
    with pytest.raises(BudgetError, match=r"1000000 tasks .* at most 100000"):
        load_sweep({**BASE, "grid": grid})


def test_a_point_over_the_runs_limits_is_a_budget_refusal_naming_its_axis():
    from platoon.scenario.limits import Limits

    where = r"grid\.duration: point 1 \(duration=1000000000000\.0\): duration: 5e\+14 integration steps"
    with pytest.raises(BudgetError, match=where):
        load_sweep({**BASE, "grid": {"duration": [1.0, 1e12]}}, limits=Limits(steps=10**6))


def test_a_service_sweep_names_no_file(tmp_path):
    scenario = tmp_path / "pf.yaml"
    scenario.write_text("{}")
    with pytest.raises(ScenarioError, match=r"base: .* is not a built-in scenario$"):
        load_sweep({"base": str(scenario)}, files=False)


@pytest.mark.parametrize(
    ("sweep", "where"),
    [
        ({"grid": {"controller.phi": []}}, r"grid: .*at least one value"),
        ({"zip": {"controller.phi": [1, 2], "controller.gamma": [1]}}, r"zip: .*same length"),
        ({"grid": {"controller.phi": [1]}, "zip": {"controller.phi": [2]}}, r"grid\.controller\.phi: already varied"),
        ({"seeds": 0}, r"seeds"),
        ({"random": {"samples": 2, "axes": {"controller.phi": {"dist": "normal", "low": 1}}}}, r"takes exactly mean"),
        (
            {"random": {"samples": 2, "axes": {"vehicles.1.mass": {"dist": "integers", "low": 0, "high": 1e300}}}},
            r"random\.axes\.vehicles\.1\.mass: .*draws within \+-4\.612e\+18 \(64-bit integers\)",
        ),
        (
            {"random": {"samples": 2, "axes": {"controller.phi": {"dist": "uniform", "low": -1e308, "high": 1e308}}}},
            r"random\.axes\.controller\.phi: .*high - low to be finite",
        ),
        ({"seed_fields": ["controller.phi"]}, r"seed_fields\.0: 'controller.phi' is not a seed field"),
        (
            {"grid": {"communication.seed": [1, 2]}, "seed_fields": ["communication.seed"]},
            r"seed_fields\.0: 'communication.seed' is set or varied by the sweep itself",
        ),
        ({"base": "no-such-scenario"}, r"base: 'no-such-scenario' is not a built-in scenario, a file"),
        ({"set": {"controller.phii": 1}}, r"set\.controller\.phii"),
        ({"colour": "red"}, r"colour: Extra inputs"),
    ],
)
def test_bad_sweeps_name_their_field(sweep, where):
    with pytest.raises(ScenarioError, match=where):
        load_sweep({**BASE, **sweep})


def test_the_builtin_monte_carlo_plans_640_sumo_runs_each_seed_in_every_draw(capsys):
    from platoon.cli import main

    plan = load_sweep("hu2020-platoon-linkfail-montecarlo")
    assert len(plan.tasks) == len(plan.unique()) == 2 * 4 * 4 * 20
    assert plan.axes == ["topology.preset", "topology.random_failures.count", "communication.loss.p"]
    assert set(plan.seed_fields) == {"topology.random_failures.seed", "communication.seed", "sumo.seed"}
    last = plan.tasks[-1].scenario
    assert last["backend"] == "sumo" and last["communication"]["mode"] == "v2v"
    assert last["topology"]["preset"] == "tpf" and last["communication"]["loss"]["p"] == 0.3
    assert last["topology"]["random_failures"] == {**last["topology"]["random_failures"], "count": 3, "seed": 19}
    assert main(["list", "sweeps"]) == 0
    assert "hu2020-platoon-linkfail-montecarlo\tSec. 6.4 Monte-Carlo" in capsys.readouterr().out


def test_a_seed_sumo_cannot_take_is_refused_before_anything_starts():
    with pytest.raises(ScenarioError, match=r"seeds: .*from 0 to 2147483647"):
        load_sweep({**BASE, "seeds": [0, 2**31]})
    with pytest.raises(ScenarioError, match=r"sumo\.seed: Input should be less than or equal to 2147483647"):
        load_sweep({"base": "platoon-v2v-pf", "grid": {"sumo.seed": [1, 2**31]}})


def test_a_seed_the_sweep_varies_is_left_to_its_axis():
    plan = load_sweep({**BASE, "grid": {"communication.seed": [11, 12]}, "seeds": 2})
    assert "communication.seed" not in plan.seed_fields
    assert [t.scenario["communication"]["seed"] for t in plan.tasks] == [11, 11, 12, 12]
