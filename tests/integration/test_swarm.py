"""The tri-rotor swarm (Ch. 5): hexagon, attitudes, switching topologies, observer, actuator limits."""

import numpy as np
import pytest

from platoon import load_scenario, run


@pytest.fixture(scope="module")
def hexagon(builtin_run):
    return builtin_run("hu2020-trirotor-hexagon")


def test_the_builtin_flies_with_saturation_and_servo_delay_on():
    sc = load_scenario("hu2020-trirotor-hexagon")
    assert sc.uav.max_rpm == 12_000 and sc.uav.servo_delay == 0.01
    assert len(sc.topologies) == 3 and sc.switch_period == 5.0


def test_swarm_reaches_the_hexagon_by_25_s_and_stays_through_every_switch(hexagon):
    r = hexagon
    assert r.status == "succeeded", r.message
    t = r.trajectory.t
    late = t >= 25.0
    assert r.trajectory.columns["position_error"][late].max() < 0.1
    assert r.trajectory.columns["attitude_error"][late].max() < 0.05
    m = r.metrics
    assert m["settling_time_s"] <= 25.0
    assert m["max_motor_speed_rpm"] <= 12_000
    assert m["final_max_formation_error_m"] < 0.01 and m["final_max_attitude_error_rad"] < 0.01


def test_each_uav_faces_the_target_on_a_regular_hexagon(hexagon):
    cols = hexagon.trajectory.columns
    x, y, z, yaw = (cols[k][-1] for k in ("x", "y", "z", "yaw"))
    dx, dy = 5.0 - x, -5.0 - y
    np.testing.assert_allclose(np.hypot(dx, dy), 2.0, atol=0.01)
    np.testing.assert_allclose(z, 2.0, atol=0.01)
    facing = np.angle(np.exp(1j * (yaw - np.arctan2(dy, dx))))
    np.testing.assert_allclose(facing, 0.0, atol=0.01)
    bearings = np.sort(np.mod(np.arctan2(-dy, -dx), 2 * np.pi))
    np.testing.assert_allclose(np.diff(bearings), np.pi / 3, atol=0.01)


def test_design_conditions_5_56_hold(hexagon):
    m = hexagon.metrics
    assert m["max_real_tracking"] < 0 and m["max_real_observer"] < 0
    assert m["design"]["c"] >= m["design"]["c_min"]


def test_observer_error_decays_below_one_percent_by_10_s(hexagon):
    m = hexagon.metrics
    assert m["observer_error_initial"] > 0.4
    assert m["observer_error_1pct_s"] is not None and m["observer_error_1pct_s"] <= 10.0


def test_noisy_measurements_keep_the_swarm_together():
    r = run(
        load_scenario(
            "hu2020-trirotor-hexagon",
            {"duration": 30, "noise.measurement_std": 0.01, "noise.process_std": 0.001, "noise.seed": 3},
        )
    )
    assert r.status == "succeeded"
    assert r.trajectory.columns["position_error"][r.trajectory.t >= 25].max() < 0.2
