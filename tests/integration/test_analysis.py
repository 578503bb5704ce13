"""String-stability analysis (:mod:`platoon.analysis`) against closed forms, the controllers' own poles and
simulations."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.linalg import expm

from platoon import load_scenario, run
from platoon.analysis.frequency import chains, grid, ratios, response
from platoon.analysis.linearise import linearise
from platoon.analysis.sampled import FollowerLoop, monodromy, sampled_map, spectral_radius
from platoon.analysis.timedomain import simulate
from platoon.analysis.verdict import frequency_verdicts, string_stability_summary
from platoon.apps.platoon.assembly import assemble
from platoon.cli import main

TOY_LAW = {"law": "toy-pf", "k_gap": 1.0, "k_speed": 2.0}
FAST = {"integrator.step": 0.01, "integrator.record_interval": 0.05}  # RK4 well inside every loop's region here


@pytest.fixture(scope="module")
def toy():
    from tests.plugins import toy_platoon

    toy_platoon.register()
    yield toy_platoon
    toy_platoon.unregister()


def homogeneous(n: int, tau: float = 0.5) -> list[dict]:
    return [{"id": f"v{k}", "mass": 1500.0, "tau": tau} for k in range(n)]


def toy_gain(tau: float, omega: np.ndarray) -> np.ndarray:
    """|G(j omega)| of the toy law's gap error, tau e''' + e'' + k_speed e' + k_gap e = 0 driven by the one ahead."""
    s = 1j * omega
    k_g, k_v = TOY_LAW["k_gap"], TOY_LAW["k_speed"]
    return np.abs((k_v * s + k_g) / (tau * s**3 + s**2 + k_v * s + k_g))


def test_accelerations_propagate_as_the_toy_laws_closed_form_vehicle_by_vehicle(toy):
    problem = assemble(load_scenario("hu2020-platoon-pf", {"controller": TOY_LAW, "spacing.d_r": 10.0}))
    lin = linearise(problem)
    omega = grid()
    chain = chains(problem)[0]
    r, pairs = ratios(lin, chain, response(lin, omega), "acceleration")
    tau = problem.fleet.tau
    # a_i / a_(i-1) = G_i with follower i's own lag: the heterogeneous string's ratios differ per pair.
    for k, pair in enumerate(pairs):
        exact = toy_gain(tau[chain.vehicles[k + 1]], omega)
        # Far down the string at high frequency a response is below rounding: such ratios are NaN, never wrong.
        known = np.isfinite(r[:, k])
        assert known[omega <= 10.0].all()
        assert np.max(np.abs(r[known, k] - exact[known]) / exact[known]) < 1e-9, pair


def test_gap_errors_of_a_homogeneous_string_propagate_as_the_closed_form(toy):
    sc = load_scenario("hu2020-platoon-pf", {"controller": TOY_LAW, "spacing.d_r": 10.0, "vehicles": homogeneous(6)})
    problem = assemble(sc)
    lin = linearise(problem)
    omega = grid()
    r, _ = ratios(lin, chains(problem)[0], response(lin, omega), "gap_error")
    exact = np.broadcast_to(toy_gain(0.5, omega)[:, None], r.shape)
    known = np.isfinite(r)
    assert known[omega <= 10.0].all()
    assert np.max(np.abs(r[known] - exact[known]) / exact[known]) < 1e-9
    v = frequency_verdicts(problem, lin)[0]
    # The closed form's peak: |G|^2 = (1 + 4 w^2) / ((1 - w^2)^2 + w^2 (2 - 0.5 w^2)^2) at its maximum.
    fine = np.linspace(0.5, 3.0, 200001)
    assert v.peaks["gap_error"].peak == pytest.approx(toy_gain(0.5, fine).max(), rel=1e-9)
    assert v.string_stable is False and v.internally_stable


def test_a_v2v_delay_multiplies_the_delivered_states_by_exp_minus_j_omega_theta(toy):
    sc = load_scenario("hu2020-platoon-pf", {"controller": TOY_LAW, "spacing.d_r": 10.0, "vehicles": homogeneous(4)})
    problem = assemble(sc)
    lin = linearise(problem)
    omega = grid(61)
    theta = 0.2
    r, _ = ratios(lin, chains(problem)[0], response(lin, omega, theta), "gap_error")
    # The toy law reads the predecessor only over the view: u = k_g (p_ahead e^{-s theta} - p_i - d) + ...
    s = 1j * omega
    k_g, k_v = TOY_LAW["k_gap"], TOY_LAW["k_speed"]
    late = np.exp(-s * theta)
    exact = np.broadcast_to(np.abs((k_v * s + k_g) * late / (0.5 * s**3 + s**2 + k_v * s + k_g))[:, None], r.shape)
    known = np.isfinite(r)
    assert known[omega <= 10.0].all()
    assert np.max(np.abs(r[known] - exact[known]) / exact[known]) < 1e-9


@pytest.mark.parametrize("preset", ["pf", "tpf", "bd"])
def test_the_linearised_thesis_loop_has_the_controllers_own_poles(preset):
    """Eq. (6.6) with xi frozen at 0: the generic finite differences against hu2020's closed-loop matrix."""
    problem = assemble(load_scenario("hu2020-platoon-pf", {"topology.preset": preset}))
    lin = linearise(problem)
    assert lin.controller_states.size == 0  # the coupling weights are frozen
    ours = np.sort_complex(np.linalg.eigvals(lin.A))
    theirs = np.sort_complex(problem.controller.closed_loop_poles([problem.timeline.graph_at(0.0)]))
    # Theirs holds the leader's A_0 poles (0, 0, -1/tau0) and the followers' block: ours is the same matrix.
    assert ours.size == theirs.size
    assert np.max(np.abs(ours - theirs)) < 1e-6 * np.abs(theirs).max()


def _loop(preset: str):
    problem = assemble(load_scenario("platoon-v2v-pf", {"topology.preset": preset}))
    return FollowerLoop.of(linearise(problem), problem.roles["followers"])


def test_a_fast_beacon_without_delay_has_the_continuous_loops_decay_per_period():
    loop = _loop("pf")
    slowest = np.linalg.eigvals(loop.A).real.max()
    T = 1e-3
    assert spectral_radius(loop, T, 0.0, False) == pytest.approx(np.exp(slowest * T), rel=1e-6)


def test_the_monodromy_matrix_matches_a_brute_force_run_of_the_held_loop():
    loop = _loop("bd")
    T, theta = 0.1, 0.05
    rho = spectral_radius(loop, T, theta, True)
    nx, nz = loop.A_own.shape[0], loop.G.shape[0]
    S = loop.chain(True)
    dt = 1e-3
    flow = np.zeros((nx + nz, nx + nz))
    flow[:nx, :nx], flow[:nx, nx:], flow[nx:, nx:] = loop.A_own, loop.A_comm, S
    step, age = expm(flow * dt), expm(S * theta)
    x, z = np.random.default_rng(0).standard_normal(nx), np.zeros(nz)
    queue, norms = [], []
    per, late = round(T / dt), round(theta / dt)
    for k in range(6000):
        if k % per == 0:
            queue.append((k + late, loop.G @ x))
            norms.append(np.linalg.norm(x))
        while queue and queue[0][0] == k:
            z = age @ queue.pop(0)[1]
        y = step @ np.concatenate([x, z])
        x, z = y[:nx], y[nx:]
    assert (norms[-1] / norms[-21]) ** (1 / 20) == pytest.approx(rho, rel=1e-3)
    assert monodromy(loop, T, theta, True).shape == (nx + nz, nx + nz)


def test_the_map_puts_bidirectional_10_hz_beacons_unstable_and_predecessor_following_stable():
    periods, delays = np.array([0.01, 0.05, 0.1]), np.array([0.0, 0.05])
    bd, pf = (sampled_map(_loop(p), periods, delays, True) for p in ("bd", "pf"))
    # Fastest closed-loop pole of BD near -844 rad/s: 50 ms of delay alone breaks the loop at any period ...
    assert bd.radius[1, 2] > 1.1 and np.isnan(bd.boundary[1])
    # ... and even without delay extrapolated 10 Hz packets are stable only below about 32 ms, or again at 0.1 s.
    assert bd.boundary[0] == pytest.approx(0.0325, abs=5e-4)
    # PF has no cycle through communication: every follower's own loop is continuous, so any period is stable.
    assert np.all(pf.radius < 1.0) and np.all(np.isinf(pf.boundary))


def test_a_grid_with_periods_not_computed_claims_no_boundary():
    """30 s of delay is 60 packets in flight at 0.5 s (over MAX_SLOTS), and 1e300 s overflows: unknown, so
    neither 'all stable' nor 'none stable'; the document is strict JSON."""
    pf = _loop("pf")
    smap = sampled_map(pf, np.array([0.1, 0.5, 1e300]), np.array([0.0, 30.0]), True)
    assert np.isnan(smap.radius[1, :2]).all() and np.isnan(smap.radius[:, 2]).all()
    assert smap.computed.tolist() == [False, False] and np.isnan(smap.boundary).all()
    both = sampled_map(pf, np.array([0.1, 0.5]), np.array([0.0, 30.0]), True)
    assert both.computed.tolist() == [True, False] and np.isinf(both.boundary[0]) and np.isnan(both.boundary[1])
    doc = json.loads(json.dumps(both.as_dict(), allow_nan=False))
    assert doc["spectral_radius"][1] == [None, None] and doc["boundary_period_s"] == ["inf", None]


def test_analyse_says_not_computed_where_the_grid_has_a_gap(capsys):
    args = ["analyse", "hu2020-platoon-pf", "--delays=0,30", "--periods=0.1,0.5", "--no-time-domain"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "delay 0 s: all stable, delay 30 s: not computed (over 40 packets in flight" in out


@pytest.mark.sumo
@pytest.mark.slow
@pytest.mark.parametrize("preset", ["bd", "pf"])
def test_sumo_v2v_runs_grow_or_decay_at_the_monodromy_rate(preset):
    """10 Hz beacons, 50 ms delay, extrapolation, no loss; the limits lifted so that the linear loop shows."""
    overrides = {
        "topology.preset": preset,
        "duration": 3.0 if preset == "bd" else 8.0,
        "communication.loss": {"model": "none"},
        "leader_input": {"kind": "piecewise_constant", "times": [], "values": [0.0]},
        "initial.followers": [
            {"position": 200.0 - 5.0 * k + (0.05 if k == 2 else 0.0), "speed": 8.0} for k in range(1, 6)
        ],
    }
    for k in range(6):
        overrides |= {f"vehicles.{k}.max_jerk": 1e4, f"vehicles.{k}.max_accel": 100.0, f"vehicles.{k}.max_brake": 100.0}
    result = run(load_scenario("platoon-v2v-pf", overrides), plots=False)
    assert result.status == "succeeded", result.message
    tr = result.trajectory
    a = np.abs(tr.columns["a"][:, 1:])
    rho = spectral_radius(_loop(preset), 0.1, 0.05, True)
    if preset == "bd":
        early, late = a[(tr.t >= 1.0) & (tr.t < 1.5)].max(), a[(tr.t >= 2.5) & (tr.t < 3.0)].max()
        # The Nyquist-frequency oscillation grows by rho per beacon (1.12) until the coupling weights adapt.
        assert rho > 1.1 and (late / early) ** (1 / 15) == pytest.approx(rho, rel=0.03)
    else:
        early, late = a[(tr.t >= 2.0) & (tr.t < 2.5)].max(), a[(tr.t >= 7.5) & (tr.t < 8.0)].max()
        # At least as fast as the slowest mode of the monodromy (0.91 per beacon), which the string's
        # propagation reaches last.
        assert rho < 1.0 and (late / early) ** (1 / 55) <= rho


def test_the_emergency_brake_is_the_leaders_largest_deceleration_for_a_few_seconds():
    from platoon.analysis.timedomain import BRAKE_DURATION_S, BRAKE_START_S, disturbance_input
    from platoon.vehicles.classes import VEHICLE_CLASSES

    fast = load_scenario("hu2020-platoon-pf", {"initial.leader.speed": 30.0})
    spec = disturbance_input(fast, "brake")
    assert spec["times"] == [BRAKE_START_S, BRAKE_START_S + BRAKE_DURATION_S]
    assert spec["values"] == [0.0, -VEHICLE_CLASSES["passenger"].max_brake, 0.0]
    # From the built-in's 8 m/s at 4.5 m/s^2 the leader stops after 16/9 s: the brake ends there.
    slow = load_scenario("hu2020-platoon-pf", {"vehicles.0.max_brake": 4.5})
    assert disturbance_input(slow, "brake") == {
        "kind": "piecewise_constant",
        "times": [BRAKE_START_S, BRAKE_START_S + 8.0 / 4.5],
        "values": [0.0, -4.5, 0.0],
    }
    assert disturbance_input(load_scenario("hu2020-platoon-twolane"), "brake") is None  # from rest


def test_a_runs_summary_says_the_verdict_measure_and_frequency(toy):
    problem = assemble(load_scenario("hu2020-platoon-pf", {"controller": TOY_LAW, "vehicles": homogeneous(6)}))
    summary = string_stability_summary(problem)
    (p0,) = summary["platoons"]
    assert p0["verdict"] == "string unstable" and p0["measure"] == "gap_error"
    fine = np.linspace(0.5, 3.0, 200001)
    assert p0["peak"] == pytest.approx(toy_gain(0.5, fine).max(), rel=1e-7)
    assert p0["omega_rad_s"] == pytest.approx(fine[np.argmax(toy_gain(0.5, fine))], rel=1e-3)


@pytest.mark.slow
def test_the_toy_strings_simulated_amplification_at_the_peak_is_the_frequency_responses(toy):
    overrides = {"controller": TOY_LAW, "spacing.d_r": 30.0, "vehicles": homogeneous(10), "duration": 60.0, **FAST}
    sc = load_scenario("hu2020-platoon-pf", overrides)
    v = frequency_verdicts(assemble(sc))[0]
    peak, omega = v.peaks["gap_error"].peak, v.peaks["gap_error"].omega_rad_s
    result, (norms,), _ = simulate(sc, "sinusoid", omega)
    assert result.status == "succeeded", result.message
    ratio = norms.peak_ratio["gap_error"]
    # Every consecutive pair of the homogeneous string amplifies by |G(j omega)| in steady state.
    assert np.allclose(ratio, peak, rtol=5e-3), ratio
    assert np.allclose(norms.peak_ratio["acceleration"], peak, rtol=5e-3)


def test_analyse_prints_one_json_document(capsys):
    code = main(["analyse", "hu2020-platoon-pf", "--set", "topology.preset=bd", "--no-time-domain", "--json",
                 "--periods", "0.05,0.1", "--delays", "0,0.05"])  # fmt: skip
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    (p0,) = doc["platoons"]
    assert p0["frequency"]["internally_stable"] and p0["frequency"]["peak"] is not None
    assert doc["linearisation"]["controller_states_frozen"] == 5
    assert [b["delay_s"] for b in p0["sampled"]["boundary"]] == [0.0, 0.05]


def test_analyse_writes_its_document_and_figures(tmp_path, capsys):
    out = tmp_path / "analysis"
    assert main(["analyse", "platoon-v2v-pf", "--set", "topology.preset=bd", "--no-time-domain", "--json",
                 "--out", str(out)]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert doc["files"] == ["analysis.json", "bode.png", "sampled_map.png"]
    assert all((out / name).stat().st_size > 0 for name in doc["files"])
    scenario = doc["platoons"][0]["sampled"]["scenario"]
    # The built-in's own 10 Hz beacons and 50 ms delay on the bidirectional graph: unstable, as simulated above.
    assert scenario["stable"] is False and scenario["spectral_radius"] == pytest.approx(1.1209, abs=1e-4)
    assert json.loads((out / "analysis.json").read_text())["platoons"] == doc["platoons"]


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--periods", "0.1,-1"], "--periods"),
        (["--periods", "fast"], "--periods"),
        (["--delays", "-0.1"], "--delays"),
        (["--frequency", "0"], "--frequency"),
        (["--measure", "jerk"], "--measure"),
    ],
)
def test_analyse_refuses_bad_options_naming_them(capsys, argv, option):
    assert main(["analyse", "hu2020-platoon-pf", "--no-time-domain", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"platoon: error: {option}") and err.count("\n") == 1, err


def ten(controller: dict, **more) -> dict:
    """A homogeneous predecessor-following string of ten (tau = 0.5 s) under ``controller``, for the ode backend."""
    return {"vehicles": homogeneous(10), "controller": controller, "duration": 120.0, **FAST, **more}


def verdict_of(overrides: dict, delay: float | None = None):
    problem = assemble(load_scenario("hu2020-platoon-pf", overrides))
    lin = linearise(problem)
    return problem, lin, frequency_verdicts(problem, lin, delay=delay)[0]


@pytest.mark.parametrize(
    ("headway", "stable"), [(0.95, False), (1.05, True)], ids=["just-below-2tau", "just-above-2tau"]
)
def test_acc_is_string_stable_exactly_from_twice_the_engine_lag(headway, stable):
    """Plexe's ACC: |G|^2 <= 1 iff h >= 2 tau whatever lambda (the w^4 coefficient's discriminant)."""
    _, _, v = verdict_of(ten({"law": "acc", "headway": headway}))
    assert v.measure == "gap_error" and v.string_stable is stable and v.internally_stable
    h, tau, lam = headway, 0.5, 0.1
    w = np.linspace(1e-2, 5.0, 400001)  # the grid's range
    s = 1j * w
    exact = np.abs((s + lam) / (h * tau * s**3 + h * s**2 + (1 + lam * h) * s + lam)).max()
    assert v.peak == pytest.approx(exact, rel=1e-7)


CASES = {
    # (controller, more overrides, delay, string stable)
    "acc-h1.5": ({"law": "acc", "headway": 1.5}, {}, True),
    "acc-h0.5": ({"law": "acc", "headway": 0.5}, {}, False),
    "path-c1-0": ({"law": "path-cacc", "c1": 0.0}, {}, False),
    "path-c1-0.5": ({"law": "path-cacc", "c1": 0.5}, {"topology.preset": "plf"}, True),
    "ploeg-h0.5": ({"law": "ploeg-cacc", "headway": 0.5}, {}, True),
    "ploeg-measured-a-h0.5": ({"law": "ploeg-cacc", "headway": 0.5, "feedforward": "acceleration"}, {}, False),
    "ploeg-measured-a-h2": ({"law": "ploeg-cacc", "headway": 2.0, "feedforward": "acceleration"}, {}, True),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_baseline_verdicts_agree_with_a_ten_vehicle_sinusoid_on_the_ode_backend(case):
    controller, more, stable = CASES[case]
    overrides = ten(controller, **more)
    problem, lin, v = verdict_of(overrides)
    assert v.string_stable is stable and v.internally_stable
    peak = v.peaks[v.measure]
    # A stable string's peak is the DC limit 1 (omega -> 0, no run that long): drive it where it attenuates.
    omega = peak.omega_rad_s if peak.omega_rad_s > 0.05 else 0.5
    predicted, _ = ratios(lin, chains(problem)[0], response(lin, [omega]), v.measure)
    result, (norms,), _ = simulate(load_scenario("hu2020-platoon-pf", overrides), "sinusoid", omega)
    assert result.status == "succeeded", result.message
    # Ten identical vehicles share their poles, so the start's transient dies as t^k e^(-sigma t) down the
    # string: after 120 s the first five ratios are periodic to 1e-5, the last ones not yet everywhere.
    simulated = norms.peak_ratio["gap_error" if v.measure == "gap_error" else "acceleration"][:5]
    assert np.allclose(simulated, predicted[0][:5], rtol=2e-3), (simulated, predicted[0])
    assert (simulated.max() > 1.0) is not stable


def test_path_cacc_needs_the_leaders_information_to_be_string_stable():
    _, _, without = verdict_of(ten({"law": "path-cacc", "c1": 0.0}))
    _, _, with_leader = verdict_of(ten({"law": "path-cacc", "c1": 0.5}, **{"topology.preset": "plf"}))
    assert without.string_stable is False and without.peak > 1.15
    assert with_leader.string_stable is True


def test_ploegs_command_feedforward_has_a_smallest_headway_under_a_v2v_delay():
    """Without delay the gap errors stay zero and accelerations propagate as 1 / (h s + 1) for any h; a 50 ms
    delay on the predecessor's command (and state) needs h of about 0.425 s (0.605 s at 0.1 s, 0.866 s at
    0.2 s): Plexe's 0.5 s passes, 0.2 s does not."""
    problem, lin, ideal = verdict_of(ten({"law": "ploeg-cacc", "headway": 0.2}))
    assert lin.commands and ideal.peaks["gap_error"].peak is None and ideal.measure == "acceleration"
    assert ideal.string_stable
    omega = np.array([0.5, 1.0, 2.0])
    r, _ = ratios(lin, chains(problem)[0], response(lin, omega), "acceleration")
    assert np.allclose(r[:, 1:], (1 / np.abs(1 + 0.2j * omega))[:, None], rtol=1e-9)
    _, _, fast = verdict_of(ten({"law": "ploeg-cacc", "headway": 0.2}), delay=0.05)
    _, _, plexe = verdict_of(ten({"law": "ploeg-cacc", "headway": 0.5}), delay=0.05)
    assert fast.string_stable is False and fast.peak > 1.02
    assert plexe.string_stable is True


@pytest.mark.sumo
@pytest.mark.slow
@pytest.mark.parametrize(("headway", "stable"), [(0.3, False), (1.0, True)])
def test_ploegs_headway_bound_under_a_100_ms_delay_shows_in_sumo_v2v_runs(headway, stable):
    """Command feedforward over 50 Hz beacons and 0.1 s of delay (bound h = 0.605 s for a pure delay): the
    commands are held between beacons, about T/2 more delay, so the runs follow the response at theta + T/2."""
    period, delay = 0.02, 0.1
    overrides = {
        "vehicles": homogeneous(8),
        "controller": {"law": "ploeg-cacc", "headway": headway},
        "duration": 65.0,
        "communication": {"mode": "v2v", "beacon_period": period, "delay": delay, "extrapolate": True},
    }
    sc = load_scenario("platoon-v2v-pf", overrides)
    problem = assemble(sc)
    lin = linearise(problem)
    v = frequency_verdicts(problem, lin)[0]
    assert v.delay_s == delay and v.string_stable is stable
    omega = v.peaks["gap_error"].omega_rad_s if not stable else 0.5
    predicted, _ = ratios(lin, chains(problem)[0], response(lin, [omega], delay + period / 2), "gap_error")
    result, (norms,), _ = simulate(sc, "sinusoid", omega)
    assert result.status == "succeeded", result.message
    simulated = norms.peak_ratio["gap_error"][1:5]
    assert np.allclose(simulated, predicted[0][1:5], rtol=1e-3), (simulated, predicted[0])
    assert (simulated.min() > 1.0) is not stable
