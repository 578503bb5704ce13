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


def test_a_motor_limit_below_the_hover_speed_is_refused_naming_the_field():
    r = run(load_scenario("hu2020-trirotor-hexagon", {"uav.max_rpm": 100}))
    assert r.status == "refused" and r.metrics["refused_by"] == "DesignError"
    # Remark 5.2.1 at the trim input: sqrt(m g / 3 / k_f) per motor, 2754 rpm for Table 5.2's UAV.
    assert r.message.startswith("uav.max_rpm = 100 rpm is below the model's hover speed of 2754 rpm")


def test_a_swarm_drifting_off_its_formation_ends_diverged_with_what_it_flew():
    """Sec. 5.4's design under a 10 % heavier plant sinks off its slots (16 m at 50 s, the robustness table):
    with the threshold at 12 m (it starts 5.2 m off) the run ends as the first UAV passes it, the samples up to
    there kept."""
    r = run(load_scenario("hu2020-trirotor-hexagon", {"plant.relative.mass": 0.1, "divergence_threshold": 12.0}))
    assert r.status == "diverged"
    assert "formation error of" in r.message and "(divergence_threshold = 12 m)" in r.message
    err = r.trajectory.columns["position_error"]
    assert err[-1].max() > 12.0 and err[:-1].max() <= 12.0
    assert 0 < r.metrics["t_end_s"] < 50.0 and r.trajectory.t[-1] == r.metrics["t_end_s"]


def test_a_leader_state_no_float_resolves_a_formation_at_is_refused_naming_its_entry():
    from platoon.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"leader_state\.9: 1e\+300 is beyond \+-1e\+06"):
        load_scenario("hu2020-trirotor-hexagon", {"leader_state.9": 1e300})
