"""Tri-rotor plants apart from the model: the schema's refusals, the true UAVs resolved, their dynamics."""

import numpy as np
import pytest

from platoon import load_scenario
from platoon.apps.swarm.problem import SwarmProblem, plant_uavs
from platoon.batch.sweep import load_sweep
from platoon.errors import ScenarioError
from platoon.vehicles.trirotor import Fleet, TriRotor

HEX = "hu2020-trirotor-hexagon"


@pytest.mark.parametrize(
    ("overrides", "where"),
    [
        ({"plant.values": {"drag_area": 0.1}}, r"plant\.values\.drag_area"),
        ({"plant.relative": {"mass": 0.1, "thrust": 0.2}}, r"plant\.relative\.thrust"),
        ({"plant.relative.mass": -0.5}, r"plant\.relative\.mass"),
        ({"plant.relative.k_f": 1.0}, r"plant\.relative\.k_f"),
        ({"plant.relative.inertia": [0.1, 0.1, 1.5]}, r"plant\.relative\.inertia"),
        ({"plant.relative.mass": 0.9, "plant.spread": {"std": 0.1}}, r"plant\.relative\.mass: 0\.9 \+- 0\.173"),
        ({"plant.relative.servo_delay": 0.1}, r"plant: the true servo delay 0\.011 s must be a multiple of step"),
        ({"disturbance.wind": {"speed": 3}}, r"disturbance\.wind\.speed"),
        ({"plant.uavs": {"9": {"values": {"mass": 0.6}}}}, r"plant\.uavs\.9: no such UAV"),
        ({"plant.uavs": {"2": {"values": {"drag": 0.6}}}}, r"plant\.uavs\.2\.values\.drag"),
        ({"plant.uavs": {"2": {"relative": {"servo_delay": 0.1}}}}, r"plant\.uavs\.2\.relative\.servo_delay"),
        (
            {"plant.relative.mass": 0.6, "plant.uavs": {"3": {"relative": {"mass": 0.4}}}},
            r"plant\.uavs\.3\.relative\.mass: 1 leaves",
        ),
        ({"plant.uavs": {"1": {"values": {"inertia": [1e-3, 1e-3, 1e-3, 2e-3]}}}}, r"plant\.uavs\.1\.values\.inertia"),
    ],
)
def test_a_plant_the_model_does_not_know_or_too_far_from_it_is_refused_by_name(overrides, where):
    with pytest.raises(ScenarioError, match=where):
        load_scenario(HEX, overrides)


def test_the_true_uavs_take_values_relative_errors_and_seeded_draws():
    sc = load_scenario(
        HEX,
        {
            "plant.values.arm": 0.25,
            "plant.relative": {"mass": 0.1, "inertia": [0.1, 0.0, 0.2], "arm": 0.2},
            "plant.spread": {"std": 0.02, "parameters": ["k_f"], "seed": 4},
        },
    )
    uavs = plant_uavs(sc)
    assert [u.mass for u in uavs] == pytest.approx([0.55] * 6)
    assert [u.arm for u in uavs] == pytest.approx([0.3] * 6)
    ixx, iyy, izz, iyz = uavs[0].inertia
    assert (ixx, iyy, izz, iyz) == pytest.approx((6.8e-3 * 1.1, 5.3e-3, 1.7e-3 * 1.2, 3.1e-4 * 1.2**0.5))
    k_f = np.array([u.k_f for u in uavs]) / sc.uav.k_f - 1
    assert np.ptp(k_f) > 0 and np.abs(k_f).max() <= 0.02 * 3**0.5
    assert k_f.tolist() == [u.k_f / sc.uav.k_f - 1 for u in plant_uavs(sc)]  # the seed fixes the draws


def test_one_uav_set_apart_takes_its_own_values_and_adds_its_own_errors():
    sc = load_scenario(
        HEX,
        {
            "plant.relative": {"mass": 0.1, "inertia": 0.05},
            "plant.uavs": {
                "2": {"values": {"mass": 0.6, "k_f": 2e-5}},
                "4": {"relative": {"mass": -0.2, "inertia": [0.1, 0.0, 0.0]}},
            },
        },
    )
    uavs = dict(zip(sc.uavs, plant_uavs(sc), strict=True))
    assert uavs["2"].mass == pytest.approx(0.66) and uavs["2"].k_f == 2e-5
    assert uavs["4"].mass == pytest.approx(0.45) and uavs["4"].k_f == sc.uav.k_f
    assert uavs["4"].inertia[:3] == pytest.approx((6.8e-3 * 1.15, 5.3e-3 * 1.05, 1.7e-3 * 1.05))
    assert [uavs[u].mass for u in ("1", "3", "5", "6")] == pytest.approx([0.55] * 4)


def test_the_fleet_flies_the_models_equations_and_its_drag_meets_the_air():
    rng = np.random.default_rng(1)
    x, u = 0.3 * rng.standard_normal((3, 12)), 1e5 * rng.standard_normal((3, 6))
    model = TriRotor()
    np.testing.assert_allclose(Fleet((model,) * 3).rates(x, u, np.zeros(3)), model.rates(x, u), rtol=0, atol=1e-9)
    still = np.zeros((1, 12))  # level, at rest, no input: a 3 m/s wind along x pushes with 0.1 x 3 N
    dv = Fleet((model,), drag=0.1).rates(still, np.zeros((1, 6)), np.array([3.0, 0, 0]))[0, :3]
    np.testing.assert_allclose(dv, [0.3 / model.mass, 0, -model.gravity], atol=1e-12)
    assert Fleet((model,)).with_payload(0.1).uavs[0].mass == pytest.approx(0.6)


def test_the_built_in_uncertainty_monte_carlo_plans_120_runs_drawing_only_the_plant():
    plan = load_sweep("hu2020-trirotor-uncertainty-montecarlo")
    assert len(plan.tasks) == 2 * 3 * 20 and plan.axes == ["design.disturbance_observer", "plant.spread.std"]
    assert plan.tasks[0].scenario["design"]["disturbance_observer"] is None
    assert plan.seed_fields == ["plant.spread.seed"]
    last = plan.tasks[-1].scenario
    assert last["design"]["disturbance_observer"] == {"Q": [1.0] * 5 + [10.0]}
    assert last["plant"]["spread"] == {**last["plant"]["spread"], "std": 0.1, "seed": 19}
    assert last["seed"] == 5  # the start positions stay the built-in's


def test_only_a_plant_or_a_disturbance_departing_from_the_model_flies_the_fleet():
    assert SwarmProblem(load_scenario(HEX)).fleet is None  # the thesis's runs, bit for bit
    assert SwarmProblem(load_scenario(HEX, {"disturbance.wind.drag": 0.0})).fleet is None
    windy = SwarmProblem(load_scenario(HEX, {"disturbance.wind.mean": [3, 0, 0]})).fleet
    assert windy is not None and windy.drag == 0.1
    heavy = SwarmProblem(load_scenario(HEX, {"plant.relative.mass": 0.1}))
    assert heavy.fleet is not None and heavy.fleet.drag == 0.0
    assert heavy.gains.K.tolist() == SwarmProblem(load_scenario(HEX)).gains.K.tolist()  # designed on the model
