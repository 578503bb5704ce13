"""Sec. 5.4's robustness claim: the thesis's design and our disturbance observer under model errors and wind.

The true UAVs (``plant``) differ from the model the controller and the observer
are designed on (``uav``); the wind acts through the linear drag. Every run is
the built-in's whole 50 s (the README's table), except the payload's, which
needs 60 s to settle again after its step at 30 s.
"""

import csv

import pytest

from platoon import load_scenario, run
from platoon.batch import load_sweep, run_batch
from platoon.batch.sweep import read_sweep

HEX = "hu2020-trirotor-hexagon"
OURS = {"design.disturbance_observer": {}}
MASS_UP, MASS_DOWN = {"plant.relative.mass": 0.1}, {"plant.relative.mass": -0.1}
INERTIA_UP, INERTIA_DOWN = {"plant.relative.inertia": 0.1}, {"plant.relative.inertia": -0.1}
WIND = {"disturbance.wind.mean": [3, 0, 0]}
PAYLOAD = {"disturbance.payload": {"t": 30.0, "mass": 0.05}, "duration": 60.0}
CASES = [MASS_UP, MASS_DOWN, INERTIA_UP, INERTIA_DOWN, WIND]
IDS = ["mass+10%", "mass-10%", "inertia+10%", "inertia-10%", "wind-3m/s"]


@pytest.mark.parametrize(
    ("case", "formation_m", "attitude_rad", "settled_s"),
    [
        (MASS_UP, 16.0936, 0.0140908, None),
        (MASS_DOWN, 16.9673, 0.0148533, None),
        (INERTIA_UP, 9.7677e-4, 8.3146e-6, 23.35),
        (INERTIA_DOWN, 9.2204e-4, 5.7140e-6, 23.3),
        (WIND, 1.07630, 0.0693204, None),
    ],
    ids=IDS,
)
def test_the_thesis_design_keeps_an_offset_under_a_constant_force(case, formation_m, attitude_rad, settled_s):
    m = run(load_scenario(HEX, case)).metrics
    assert m["final_max_formation_error_m"] == pytest.approx(formation_m, rel=1e-4)
    assert m["final_max_attitude_error_rad"] == pytest.approx(attitude_rad, rel=1e-4)
    assert m["settling_time_s"] == settled_s
    assert m["plant"]["uavs"]["1"]["mass"] == pytest.approx(0.5 * (1 + case.get("plant.relative.mass", 0.0)))
    assert m["model"]["mass"] == 0.5


@pytest.mark.parametrize("case", [*CASES, PAYLOAD], ids=[*IDS, "payload+10%@30s"])
def test_the_disturbance_observer_brings_the_swarm_into_formation(case):
    r = run(load_scenario(HEX, {**case, **OURS}))
    assert r.status == "succeeded", r.message
    m = r.metrics
    assert m["final_max_formation_error_m"] < 0.1 and m["final_max_attitude_error_rad"] < 0.05
    assert m["settling_time_s"] is not None and m["settling_time_s"] < m["t_end_s"]
    assert m["max_real_observer"] < 0 and m["max_motor_speed_rpm"] <= 12_000


def test_the_monte_carlo_over_uncertainty_settles_with_ours_and_never_with_the_thesiss(tmp_path):
    # The built-in sweep at its widest spread (10 % std), on 4 of its 20 seeds: the README's table.
    data, _ = read_sweep("hu2020-trirotor-uncertainty-montecarlo")
    data = {**data, "seeds": 4, "grid": {**data["grid"], "plant.spread.std": [0.1]}}
    outcome = run_batch(load_sweep(data), tmp_path, workers=1, plots=False)
    assert outcome.counts()["succeeded"] == 8
    with (tmp_path / "summary.csv").open(newline="") as fh:
        summary = {row["design.disturbance_observer"]: row for row in csv.DictReader(fh)}
    thesis, ours = summary[""], summary["{}"]
    assert float(thesis["settled_fraction"]) == 0.0 and float(ours["settled_fraction"]) == 1.0
    assert float(thesis["final_max_formation_error_m_min"]) > 1.0
    assert float(ours["final_max_formation_error_m_max"]) < 0.1
    assert float(ours["final_max_attitude_error_rad_max"]) < 0.05
