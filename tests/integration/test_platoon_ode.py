"""The Chapter 6 built-ins on the ode backend: the numbers Theorem 6.3.1 and Sec. 6.4 predict."""

import json
import logging
import re

import numpy as np
import pytest

from platoon import load_scenario, run
from tests.conftest import BUILTIN_PLATOONS

# Measured before the work began (issue "Facts"): peak spacing errors of the
# reference simulation, RK4 at 2 ms.
REFERENCE_PEAK_M = {"hu2020-platoon-pf": 0.025, "hu2020-platoon-tpf": 0.011}


def series(result, name):
    return result.trajectory.t, result.trajectory.columns[name]


@pytest.mark.parametrize("name", BUILTIN_PLATOONS)
def test_builtin_is_quiet_before_the_disturbance_and_converges_after(builtin_runs, name):
    r = builtin_runs[name]
    m = r.metrics
    t, eps = series(r, "eps")
    eps = eps[:, 1:]
    assert r.status == "succeeded"
    assert np.abs(eps[t < 10.0]).max() < 1e-6
    during = np.abs(eps[(t >= 10.0) & (t < 20.0)]).max()
    assert 1e-3 < during < 0.05
    assert m["final_max_abs_spacing_error_m"] < 0.05
    assert m["final_max_abs_spacing_error_m"] < 1e-9  # exponential convergence, as the facts say
    assert 10.0 < m["settling_time_s"] <= 30.0
    assert m["spanning_tree_lost_s"] == 0
    assert m["collisions"] == 0 and m["min_gap_m"] > 0.9
    # The leader's speed rises by the integral of w0: 8 + 2 = 10 m/s.
    assert m["leader_final_speed_mps"] == pytest.approx(10.0, abs=1e-6)
    v = series(r, "v")[1]
    np.testing.assert_allclose(v[-1], 10.0, atol=1e-6)


@pytest.mark.parametrize("name", BUILTIN_PLATOONS)
def test_coupling_weights_stay_bounded_and_settle(builtin_runs, name):
    t, xi = series(builtin_runs[name], "xi")
    xi = xi[:, 1:]
    assert np.abs(xi).max() < 1.0
    np.testing.assert_allclose(xi[t < 10.0], 0.0, atol=1e-9)
    # Settled: no change over the last 10 s, and near 0.27 as measured before.
    assert np.abs(xi[-1] - xi[t >= 30.0][0]).max() < 1e-6
    np.testing.assert_allclose(xi[-1], 0.27, atol=0.025)


@pytest.mark.parametrize("name", sorted(REFERENCE_PEAK_M))
def test_peak_errors_match_the_reference_simulation(builtin_runs, name):
    assert builtin_runs[name].metrics["max_abs_spacing_error_m"] == pytest.approx(REFERENCE_PEAK_M[name], rel=0.08)


def test_two_predecessor_following_halves_the_peak(builtin_runs):
    pf = builtin_runs["hu2020-platoon-pf"].metrics["max_abs_spacing_error_m"]
    tpf = builtin_runs["hu2020-platoon-tpf"].metrics["max_abs_spacing_error_m"]
    assert tpf < 0.5 * pf


@pytest.mark.slow
def test_rk4_agrees_with_scipy_lsoda(builtin_runs):
    rk4 = builtin_runs["hu2020-platoon-linkfail"]
    lsoda = run(load_scenario("hu2020-platoon-linkfail", {"integrator.method": "LSODA"}))
    assert lsoda.status == "succeeded"
    np.testing.assert_allclose(lsoda.trajectory.columns["eps"][:, 1:], rk4.trajectory.columns["eps"][:, 1:], atol=1e-6)


def test_metrics_are_consistent_with_the_time_series(builtin_runs):
    r = builtin_runs["hu2020-platoon-pf"]
    m = r.metrics
    eps = r.trajectory.columns["eps"][:, 1:]
    peaks = np.abs(eps).max(axis=0)
    assert [p["id"] for p in m["per_vehicle"]] == ["v1", "v2", "v3", "v4", "v5"]
    np.testing.assert_allclose([p["max_abs_spacing_error_m"] for p in m["per_vehicle"]], peaks)
    assert m["string_stability_ratio"] == pytest.approx(max(peaks[1:] / peaks[:-1]))
    p = r.trajectory.columns["p"]
    assert m["min_gap_m"] == pytest.approx((p[:, :-1] - p[:, 1:] - 4.0).min())
    assert m["rk4_max_stable_step_s"] == pytest.approx(0.00923, abs=5e-5)
    assert m["design"]["K"] == pytest.approx([-10, -17.8426, -9.9178], abs=5e-5)


def test_cut_off_follower_is_detected_named_and_timed(caplog):
    # Both of v3's links fail at 15 s (TPF: v3 hears v1 and v2) and come back at 25 s.
    v3_links = [{"from": "v1", "to": "v3"}, {"from": "v2", "to": "v3"}]
    overrides = {
        "topology.events": [
            {"t": 15.0, "kind": "fail", "links": v3_links},
            {"t": 25.0, "kind": "restore", "links": v3_links},
        ]
    }
    with caplog.at_level(logging.WARNING, logger="platoon"):
        r = run(load_scenario("hu2020-platoon-tpf", overrides))
    m = r.metrics
    assert m["spanning_tree_lost_s"] == pytest.approx(10.0)
    assert m["unreachable_followers"] == ["v3"]
    assert m["connectivity_events"] == [{"t_s": 15.0, "unreachable": ["v3"]}, {"t_s": 25.0, "unreachable": []}]
    assert any("t = 15 s: v3 lost every path to the leader v0" in rec.getMessage() for rec in caplog.records)
    # Cut off after the disturbance, the platoon still converges once the links are back.
    assert m["final_max_abs_spacing_error_m"] < 0.05 and m["collisions"] == 0


def test_constant_time_headway_settles_at_d_r_plus_h_v():
    # The speed-dependent offset slows convergence: give it 80 s.
    r = run(load_scenario("hu2020-platoon-pf", {"spacing.policy": "headway", "spacing.headway": 0.5, "duration": 80}))
    assert r.status == "succeeded"
    p, v = r.trajectory.columns["p"], r.trajectory.columns["v"]
    gaps_front_to_front = p[-1, :-1] - p[-1, 1:]
    np.testing.assert_allclose(gaps_front_to_front, 5.0 + 0.5 * 10.0, atol=1e-3)
    np.testing.assert_allclose(v[-1], 10.0, atol=1e-6)
    # Before the disturbance the followers sit at d_r + h v0 = 9 m.
    np.testing.assert_allclose(p[0, :-1] - p[0, 1:], 9.0)


def test_a_diverging_run_ends_diverged_and_keeps_its_data(tmp_path):
    r = run(load_scenario("hu2020-platoon-pf", {"metrics.divergence_threshold": 0.01}), out=tmp_path, plots=False)
    assert r.status == "diverged"
    assert "spacing error of" in r.message and "metrics.divergence_threshold = 0.01 m" in r.message
    t_end = r.metrics["t_end_s"]
    assert 10.0 < t_end < 14.0
    assert r.trajectory.t[-1] == pytest.approx(t_end)
    assert (tmp_path / "timeseries.csv").read_text().count("\n") == 1 + 6 * r.trajectory.t.size
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["status"] == "diverged" and saved["message"] == r.message


def test_a_figure_that_cannot_be_drawn_costs_the_run_none_of_its_files(tmp_path, caplog):
    from platoon.results import write_run_folder

    r = run(load_scenario("hu2020-platoon-pf", {"duration": 5}))

    def broken(result, folder):
        raise OverflowError("Exceeded cell block limit")

    r.plotter = broken
    with caplog.at_level(logging.WARNING, logger="platoon"):
        write_run_folder(r, tmp_path)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["status"] == "succeeded" and "plots" not in saved
    assert saved["plot_error"] == "OverflowError: Exceeded cell block limit"
    assert saved["max_abs_spacing_error_m"] == pytest.approx(r.metrics["max_abs_spacing_error_m"])
    assert (tmp_path / "timeseries.csv").read_text().count("\n") == 1 + 6 * r.trajectory.t.size
    assert "plots not drawn: OverflowError" in caplog.text


def test_too_large_a_step_is_refused_before_running():
    r = run(load_scenario("hu2020-platoon-tpf", {"integrator.step": 0.005}))
    assert r.status == "refused" and r.metrics["refused_by"] == "StepSizeError"
    assert re.search(r"largest safe step is 0\.00462\d s", r.message)
    assert r.trajectory.t.size == 0


@pytest.mark.parametrize("method", ["rk4", "etdrk4", "LSODA"])
def test_a_weight_or_gain_that_overflows_the_loop_is_refused_naming_the_field(method):
    """xi_i / (tau0 tau_i) of Eq. (6.6) is not finite at xi = 1e308: no integrator can step it."""
    r = run(load_scenario("hu2020-platoon-pf", {"initial.xi": 1e308, "integrator.method": method}))
    assert r.status == "refused" and r.metrics["refused_by"] == "DesignError"
    assert r.message.startswith("initial.xi = 1e+308 overflows") and r.trajectory.t.size == 0
    big = run(load_scenario("hu2020-platoon-pf", {"initial.xi": 1e300, "integrator.method": method}))
    assert big.status == "diverged"  # finite, however wild: run and judged
    coupled = run(load_scenario("hu2020-platoon-pf", {"controller.phi": 1e307, "integrator.method": method}))
    assert coupled.status == "refused" and coupled.metrics["refused_by"] == "DesignError"
    assert coupled.message.startswith("controller.phi = 1e+307 overflows the coupling")


def test_a_refused_run_fails_every_check_instead_of_passing_on_no_samples():
    from platoon import testing

    r = run(load_scenario("hu2020-platoon-tpf", {"integrator.step": 0.005}))
    checks = [
        lambda: testing.assert_min_gap(r, 0.5),
        lambda: testing.assert_no_collision(r),
        lambda: testing.assert_peak_accel(r, 10.0),
        lambda: testing.assert_string_stable(r),
        lambda: testing.assert_converges(r, tol_m=1.0, by_s=1.0),
    ]
    for check in checks:
        with pytest.raises(AssertionError, match=r"refused before it started: integrator\.step"):
            check()


def test_initial_errors_converge_from_a_spread_start():
    followers = [{"position": 195.0 - 5 * k - 1.5, "speed": 7.0, "acceleration": 0.0} for k in range(5)]
    r = run(load_scenario("hu2020-platoon-pf", {"initial.followers": followers, "duration": 60}))
    m = r.metrics
    assert r.status == "succeeded" and m["max_abs_spacing_error_m"] >= 1.5
    assert m["final_max_abs_spacing_error_m"] < 1e-3


def test_a_start_with_overlapping_vehicles_is_unsafe_from_t0():
    """Alternate followers 1.5 m ahead of their slots overlap the vehicle ahead (1 m bumper gaps)."""
    followers = [{"position": 195.0 - 5 * k + (-1) ** k * 1.5, "speed": 7.0, "acceleration": 0.0} for k in range(5)]
    r = run(load_scenario("hu2020-platoon-pf", {"initial.followers": followers, "duration": 5}))
    assert r.status == "unsafe" and r.message.startswith("unsafe: collision of v1 at t = 0 s (bumper gap -0.5 m)")
    assert r.metrics["min_gap_m"] == pytest.approx(-2.0)


def test_a_counted_random_failure_cuts_off_the_follower_whose_only_link_fails():
    # TPF: v1 hears only the leader, so failing v0 -> v1 (no mean outage: for good) cuts v1 off to the end.
    failing = {"count": 1, "window": [12, 15], "seed": 2, "links": [{"from": "v0", "to": "v1"}]}
    r = run(load_scenario("hu2020-platoon-tpf", {"duration": 20.0, "topology.random_failures": failing}))
    [(t_fail, mark)] = [(t, m) for t, m in r.marks if m.startswith("fail")]
    assert mark == "fail v0->v1" and 12.0 <= t_fail <= 15.0
    assert r.metrics["unreachable_followers"] == ["v1"]
    assert r.metrics["spanning_tree_lost_s"] == pytest.approx(20.0 - t_fail)


@pytest.mark.parametrize("backend", ["ode", "highway"])
def test_a_duration_off_the_record_grid_ends_its_samples_at_the_duration(backend):
    """230 x 0.01 s is 2.3000000000000003 s: the last sample is at 2.3 s, not past the end of the run."""
    r = run(load_scenario("hu2020-platoon-pf", {"duration": 2.3}, backend=backend))
    assert r.status == "succeeded", r.message
    assert r.trajectory.t[-1] == 2.3 and r.trajectory.t.size == 231 and r.metrics["t_end_s"] == 2.3
