"""Sec. 5.4's robustness claim: the thesis's design and our disturbance observer under model errors and wind.

The true UAVs (``plant``) differ from the model the controller and the observer
are designed on (``uav``); the wind acts through the linear drag. Runs are
shortened to what each claim needs: the thesis's design is recorded at 10 s, when
its offsets are already formed (they grow to 16-17 m under +-10 % mass by 50 s);
the extension's runs end once they have settled (README's table: the full 50 s).
"""

import pytest

from platoon import load_scenario, run

HEX = "hu2020-trirotor-hexagon"
OURS = {"design.disturbance_observer": {}}
MASS_UP, MASS_DOWN = {"plant.relative.mass": 0.1}, {"plant.relative.mass": -0.1}
WIND = {"disturbance.wind.mean": [3, 0, 0]}


@pytest.mark.parametrize(
    ("case", "formation_m", "attitude_rad"),
    [(MASS_UP, 12.869, 0.010830), (MASS_DOWN, 12.204, 0.012203), (WIND, 1.0721, 0.067650)],
    ids=["mass+10%", "mass-10%", "wind-3m/s"],
)
def test_the_thesis_design_keeps_an_offset_under_a_constant_force(case, formation_m, attitude_rad):
    m = run(load_scenario(HEX, {**case, "duration": 10.0})).metrics
    assert m["final_max_formation_error_m"] == pytest.approx(formation_m, rel=1e-3)
    assert m["final_max_attitude_error_rad"] == pytest.approx(attitude_rad, rel=1e-3)
    assert m["plant"]["uavs"]["1"]["mass"] == pytest.approx(0.5 * (1 + case.get("plant.relative.mass", 0.0)))
    assert m["model"]["mass"] == 0.5


@pytest.mark.parametrize(
    ("case", "duration"), [(MASS_UP, 40.0), (MASS_DOWN, 30.0), (WIND, 35.0)], ids=["mass+10%", "mass-10%", "wind-3m/s"]
)
def test_the_disturbance_observer_brings_the_swarm_into_formation(case, duration):
    r = run(load_scenario(HEX, {**case, **OURS, "duration": duration}))
    assert r.status == "succeeded", r.message
    m = r.metrics
    assert m["final_max_formation_error_m"] < 0.1 and m["final_max_attitude_error_rad"] < 0.05
    assert m["max_real_observer"] < 0 and m["max_motor_speed_rpm"] <= 12_000
