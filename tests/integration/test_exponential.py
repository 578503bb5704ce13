"""ETDRK4 on the ode backend: the Chapter 6 platoons at 20 to 50 times RK4's step, against RK4 at 0.25 ms."""

import copy
from pathlib import Path

import numpy as np
import pytest

from platoon import load_scenario, run
from platoon.apps.platoon.assembly import assemble
from platoon.apps.platoon.linear import ExponentialSplit, linear_matrix
from platoon.bench.ode import bench_scenario
from platoon.errors import ScenarioError
from platoon.scenario.load import read_source

REFERENCE_STEP = 0.00025  # [s] RK4, 8 times finer than the default step: its own error is far below the tolerances
ETD = {"integrator.method": "etdrk4", "integrator.record_interval": 0.1}
# Largest |p - p_ref| over 40 s [m] per step. Measured 3.1e-5 to 3.6e-5 m at 0.1 s and 5.8e-6 to 9.9e-6 m at
# 50 ms over the cases (the most at 50 ms: lags from 0.2 to 1.2 s): the error of the quadrature of N alone.
TOLERANCE_M = {0.1: 6e-5, 0.05: 1.5e-5}


def cyclic() -> dict:
    """PF plus a weighted cycle among the followers (v5 -> v1, v3 -> v2) and a second pinned follower."""
    data = copy.deepcopy(read_source("hu2020-platoon-pf"))
    chain = [("v0", "v1", 1.0), ("v1", "v2", 1.0), ("v2", "v3", 1.0), ("v3", "v4", 1.0), ("v4", "v5", 1.0)]
    extra = [("v5", "v1", 0.5), ("v3", "v2", 0.7), ("v0", "v3", 1.5)]
    data["topology"] = {"links": [{"from": s, "to": r, "weight": w} for s, r, w in chain + extra]}
    data["name"] = "pf-cyclic"
    return data


def heterogeneous() -> dict:
    """PF with lags from 0.2 s to 1.2 s and a leader input that switches off the step grid."""
    data = copy.deepcopy(read_source("hu2020-platoon-pf"))
    for vehicle, tau in zip(data["vehicles"], (0.51, 0.2, 1.2, 0.35, 0.9, 0.25), strict=True):
        vehicle["tau"] = tau
    data["leader_input"]["times"] = [10.03, 12.07]
    data["name"] = "pf-heterogeneous"
    return data


def linkfail_off_grid() -> dict:
    """The link-failure built-in with its events moved off the step grid."""
    data = copy.deepcopy(read_source("hu2020-platoon-linkfail"))
    for event, t in zip(data["topology"]["events"], (11.013, 14.0571, 25.0333), strict=True):
        event["t"] = t
    return data


CASES = {
    "pf": "hu2020-platoon-pf",
    "tpf": "hu2020-platoon-tpf",
    "linkfail": linkfail_off_grid,
    "cyclic": cyclic,
    "heterogeneous": heterogeneous,
}


def source(case):
    src = CASES[case]
    return src() if callable(src) else src


def positions(result) -> np.ndarray:
    return result.trajectory.columns["p"]


@pytest.fixture(scope="module")
def reference():
    """RK4 at 0.25 ms, recorded every 0.1 s, once per case."""
    cache = {}

    def get(case):
        if case not in cache:
            sc = load_scenario(source(case), {"integrator.step": REFERENCE_STEP, "integrator.record_interval": 0.1})
            cache[case] = run(sc, plots=False)
        return cache[case]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_etdrk4_matches_fine_rk4_at_large_steps(reference, case):
    ref = reference(case)
    assert ref.status == "succeeded"
    errors = {}
    for h, tol in TOLERANCE_M.items():
        r = run(load_scenario(source(case), {**ETD, "integrator.step": h}), plots=False)
        assert r.status == "succeeded"
        assert not [w for w in r.metrics["warnings"] if "ETDRK4" in w]  # no limit binds: no step falls back
        np.testing.assert_array_equal(r.trajectory.t, ref.trajectory.t)
        errors[h] = np.abs(positions(r) - positions(ref)).max()
        assert errors[h] < tol, (case, h, errors[h])
    # Halving the step divides the error by 3.2 to 6.1 here, not 16: with h |lambda| far above 1 (poles near
    # 600 rad/s) ETDRK4 is in its stiff regime, where its order falls short of four (Hochbruck & Ostermann, 2005).
    # More than a first-order method's 2 all the same.
    assert errors[0.1] / errors[0.05] > 2.5


def jacobian(f, y: np.ndarray, n: int) -> np.ndarray:
    """Central differences of ``f(0.5, y)`` in the vehicles' ``[p, v, a]`` (3n, 3n)."""
    eps = 1e-7
    jac = np.empty((3 * n, 3 * n))
    for k in range(3 * n):
        up, down = y.copy(), y.copy()
        up[k] += eps
        down[k] -= eps
        jac[:, k] = (f(0.5, up) - f(0.5, down))[: 3 * n] / (2 * eps)
    return jac


def test_linear_part_is_the_jacobian_of_the_closed_loop_at_zero_weights():
    """With xi = 0 the bilinear term's derivatives vanish, so the Jacobian of f in p, v, a is L exactly."""
    problem = assemble(load_scenario(cyclic()))
    n = problem.n_vehicles
    graph = problem.timeline.graph_at(0.0)
    f = problem.piece(0.0, 1.0)
    y = problem.initial_state()
    rng = np.random.default_rng(1)
    y[: 3 * n] += rng.normal(scale=1e-4, size=3 * n)  # inside every limit
    jac = jacobian(f, y, n)
    np.testing.assert_allclose(jac, linear_matrix(problem, graph).toarray(), rtol=1e-5, atol=1e-6)


def test_a_member_on_the_fallback_has_its_acc_rows_and_no_links():
    """The Jacobian of the compiled kernel's f with v4 and v5 on the fallback's ACC (the gap it opens to
    independent of speed, inside every clip) is L of that fallback set: their rows read no neighbour."""
    from platoon.apps.platoon import kernel as kn

    problem = assemble(load_scenario(cyclic()))
    n, fb = problem.n_vehicles, problem.scenario.fallback
    graph = problem.timeline.graph_at(0.0)
    y = problem.initial_state()
    y[: 3 * n] += np.random.default_rng(2).normal(scale=1e-4, size=3 * n)
    off = np.isin(np.arange(n), [4, 5])
    rows = np.zeros((kn.ROWS, n))
    rows[kn.OFF] = off
    rows[kn.T_SWITCH] = -10.0  # long past its blend
    rows[kn.GAP_SWITCH], rows[kn.HEADWAY] = 6.0, 5.0  # opened at 6 m, far below standstill + 5 s x v
    rows[kn.RADAR_GAP], rows[kn.RADAR_SPEED], rows[kn.RADAR_P] = 6.0, y[n : 2 * n], y[:n]
    knobs = np.array([0.5, fb.standstill, fb.k_gap, fb.k_speed, fb.max_accel, fb.max_brake, 0.0, 5.0, 0.0, 0.0])
    f = problem.piece(0.0, 1.0, supervision=kn.Supervision(rows, knobs))
    jac = jacobian(f, y, n)
    L = linear_matrix(problem, graph, off=off).toarray()
    np.testing.assert_allclose(jac, L, rtol=1e-5, atol=1e-6)
    tau = problem.fleet.tau
    for i in (4, 5):
        assert np.flatnonzero(L[2 * n + i]).tolist() == [i, n + i, 2 * n + i]
        assert L[2 * n + i, i] == pytest.approx(-fb.k_gap / tau[i])
    assert not np.allclose(L, linear_matrix(problem, graph).toarray())


def test_blocks_are_the_platoons():
    problem = assemble(load_scenario("hu2020-platoon-twolane"))
    lin = ExponentialSplit(problem).linear(problem.timeline.graph_at(0.0))
    sizes = sorted(len(m) for m in problem.scenario.platoons.values())
    assert sorted(3 * b for idx, _ in lin.groups for b in [idx.shape[1] // 3] * idx.shape[0]) == [3 * s for s in sizes]
    assert lin.free.size == problem.controller.followers.size  # the coupling weights: L = 0


def test_coefficients_are_built_once_per_graph_and_step(monkeypatch):
    import scipy.linalg

    calls = []
    expm = scipy.linalg.expm
    monkeypatch.setattr(scipy.linalg, "expm", lambda m: calls.append(m.shape) or expm(m))
    sc = load_scenario(linkfail_off_grid(), {**ETD, "integrator.step": 0.1})
    problem = assemble(sc)
    split = ExponentialSplit(problem)
    monkeypatch.setattr("platoon.backends.ode.ExponentialSplit", lambda _: split)
    from platoon.backends.ode import simulate

    assert simulate(problem).status == "succeeded"
    # One graph per piece between the events at 11.013, 14.0571 and 25.0333 s (the restore builds a new one):
    # each keeps 0.1 s and the steps that land on and leave its events, off the 0.1 s grid.
    cached = [sorted(split.linear(g).cached_steps) for g in problem.timeline.graphs]
    expected = [[0.013, 0.1], [0.0571, 0.087, 0.1], [0.0333, 0.0429, 0.1], [0.0667, 0.1]]
    assert cached == [pytest.approx(e) for e in expected]
    # Two exponentials (for h and h / 2) per step and graph, of the one platoon's block: nothing rebuilt.
    assert len(calls) == 2 * sum(map(len, expected))
    assert set(calls) == {(1, 36, 36), (1, 72, 72)}


def test_graphs_with_the_same_linear_part_share_it():
    data = copy.deepcopy(read_source("hu2020-platoon-linkfail"))
    data["topology"]["events"] = [
        {"t": 11.0, "kind": "fail", "links": [{"from": "v0", "to": "v2"}]},
        {"t": 14.0, "kind": "restore", "links": [{"from": "v0", "to": "v2"}]},
    ]
    problem = assemble(load_scenario(data, {**ETD, "integrator.step": 0.1}))
    first, cut, back = problem.timeline.graphs
    split = ExponentialSplit(problem)
    assert split.linear(back) is split.linear(first) and split.linear(cut) is not split.linear(first)


def test_saturation_falls_back_to_rk4_with_one_warning():
    data = copy.deepcopy(read_source("hu2020-platoon-pf"))
    for vehicle in data["vehicles"]:
        vehicle["max_accel"] = 0.8  # below the leader's input of 1 m/s^2 on 10 s <= t < 12 s: every command clips
    ref = run(load_scenario(data, {"integrator.step": REFERENCE_STEP, "integrator.record_interval": 0.1}), plots=False)
    r = run(load_scenario(data, {**ETD, "integrator.step": 0.1}), plots=False)
    assert r.status == "succeeded"
    fallbacks = [w for w in r.metrics["warnings"] if "run RK4 at" in w]
    # Two episodes: the clipping while the leader's command is clipped, and from 11.9 s on the coupling weights
    # the clipping wound up past 3, too fast for the explicit part at 0.1 s (measured 19 and 281 steps).
    assert len(fallbacks) == r.metrics["etdrk4_rk4_episodes"] == 2
    assert fallbacks[0].startswith("t = 10 s: a limit changed the command or engine force of v0")
    assert fallbacks[1].startswith("t = 11.9 s: the coupling weight of v2") and "too fast" in fallbacks[1]
    by_reason = r.metrics["etdrk4_rk4_by_reason"]
    assert set(by_reason) == {"limit", "fast_weights"} and sum(by_reason.values()) == r.metrics["etdrk4_rk4_steps"]
    assert 15 <= by_reason["limit"] <= 21  # the 2 s of clipping at 0.1 s a step, give or take its edges
    # The clipped acceleration is held at 0.8 m/s^2 as the fine RK4 holds it.
    v = r.trajectory.columns["v"][:, 0]
    np.testing.assert_allclose(v[-1], 8.0 + 0.8 * 2.0, atol=1e-3)
    # Measured 2.8e-5 m: the clipped steps and those after 11.9 s at RK4's 2 ms, the others as unclipped runs.
    assert np.abs(positions(r) - positions(ref)).max() < TOLERANCE_M[0.1]


def saturated() -> dict:
    """PF whose every command clips while the leader accelerates: ETDRK4 hands 20 steps to RK4."""
    data = copy.deepcopy(read_source("hu2020-platoon-pf"))
    for vehicle in data["vehicles"]:
        vehicle["max_accel"] = 0.8
    return data


def two_lengths() -> dict:
    """PF of six and a second platoon of three, 300 m ahead: dense blocks of two sizes, two groups."""
    data = copy.deepcopy(read_source("hu2020-platoon-pf"))
    for vehicle in data["vehicles"]:
        vehicle["platoon"] = "a"
    data["vehicles"] += [{"id": f"b{j}", "platoon": "b", "mass": 1600.0, "tau": 0.4 + 0.1 * j} for j in range(3)]
    data["initial"]["leaders"] = {"b": {"position": 500.0, "speed": 8.0}}
    data["name"] = "pf-two-lengths"
    return data


def compiled_against_numpy(sc, monkeypatch) -> tuple[list[tuple], object]:
    """Run ``sc`` with ETDRK4's compiled step (CompiledPiece.etdrk4), then on the numpy stages and update on the
    same coefficients, and check the two agree: every operation alike but the block products' sums, so to
    rounding, falling back to RK4 at the same steps for the same reasons. Returns the compiled calls'
    arguments and the compiled run."""
    from platoon.apps.platoon.kernel import CompiledPiece
    from platoon.core.expint import BlockLinear

    calls = []
    compiled = CompiledPiece.etdrk4
    monkeypatch.setattr(CompiledPiece, "etdrk4", lambda self, *a: calls.append(a) or compiled(self, *a))
    fast = run(sc, plots=False)
    made = list(calls)
    monkeypatch.setattr(BlockLinear, "layout", property(lambda self: None))
    calls.clear()
    slow = run(sc, plots=False)
    assert not calls
    assert fast.status == slow.status == "succeeded"
    assert fast.metrics["warnings"] == slow.metrics["warnings"]
    assert fast.metrics["etdrk4_rk4_steps"] == slow.metrics["etdrk4_rk4_steps"]
    np.testing.assert_allclose(positions(fast), positions(slow), rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.trajectory.columns["xi"], slow.trajectory.columns["xi"], rtol=0, atol=1e-12)
    return made, fast


@pytest.mark.parametrize("make", [cyclic, linkfail_off_grid, heterogeneous, saturated, two_lengths])
def test_the_compiled_etdrk4_step_takes_the_numpy_steps(make, monkeypatch):
    """One compiled call per step wherever ETDRK4 steps, the same run as on the numpy stages."""
    made, fast = compiled_against_numpy(load_scenario(make(), {**ETD, "integrator.step": 0.1}), monkeypatch)
    assert len(made) >= 400 - fast.metrics["etdrk4_rk4_steps"]


def test_the_rk4_fallback_substeps_where_the_weights_leave_its_region():
    # xi(0) = -400 (Eq. (6.6)) puts v4's poles near 3,000 rad/s, out of RK4's region at the 2 ms fallback
    # step; limits that bind within 0.2 s send ETDRK4 to that fallback.
    over = {"initial.xi": -400.0, "duration": 5.0, **{f"vehicles.{k}.max_accel": 0.5 for k in range(1, 5)}}
    fine = {**over, **ETD, "integrator.method": "rk4", "integrator.step": REFERENCE_STEP}
    ref = run(load_scenario("hu2020-platoon-tpf", fine), plots=False)
    r = run(load_scenario("hu2020-platoon-tpf", {**over, **ETD, "integrator.step": 0.1}), plots=False)
    assert r.status == ref.status == "succeeded", r.message
    said = [w for w in r.metrics["warnings"] if "RK4 sub-steps at" in w]
    assert said and "s: the coupling weight of v4, xi = -400 (Eq. (6.6))" in said[0]
    # Measured 2.2e-4 m; 7.9e-3 m when the fallback's steps ignored the bound.
    assert np.abs(positions(r) - positions(ref)).max() < 1e-3


def test_a_platoon_too_long_for_dense_exponentials_runs_sparse():
    """101 vehicles in one chain: 303 states, above DENSE_BLOCK_MAX, integrated through expm_multiply."""
    sc = bench_scenario(101)  # 2 s, the leader accelerating on 0.5 s <= t < 1.5 s
    rk4 = run(load_scenario(sc, {"integrator.step": REFERENCE_STEP, "integrator.record_interval": 0.1}), plots=False)
    problem = assemble(load_scenario(sc, {**ETD, "integrator.step": 0.1}))
    assert [idx.size for idx, _ in ExponentialSplit(problem).linear(problem.timeline.graph_at(0.0)).large] == [303]
    r = run(load_scenario(sc, {**ETD, "integrator.step": 0.1}), plots=False)
    assert r.status == "succeeded"
    error = np.abs(positions(r) - positions(rk4)).max()
    assert error < TOLERANCE_M[0.1], error


def test_a_law_without_a_linear_part_is_refused():
    problem = assemble(load_scenario("hu2020-platoon-pf", {**ETD, "integrator.step": 0.1}))
    problem.controller = object()  # a plug-in law that is not Theorem 6.3.1's
    with pytest.raises(ScenarioError, match=r"integrator\.method"):
        ExponentialSplit(problem)


@pytest.mark.sumo
def test_one_exponential_step_per_sumo_step_follows_the_rk4_bridge():
    # Both platoons start at rest and the leaders accelerate on 0.5 s <= t < 10.5 s; SUMO hosts them either way.
    over = {"duration": 14.0}
    rk4 = run(load_scenario("hu2020-platoon-twolane", over), plots=False)
    exp = run(load_scenario("hu2020-platoon-twolane", {**over, **ETD, "integrator.step": 0.1}), plots=False)
    assert (rk4.status, exp.status) == ("succeeded", "succeeded"), exp.message
    assert exp.metrics["max_sumo_position_mismatch_m"] < 1e-9
    # Measured 2.1e-5 m over the full 45 s.
    assert np.abs(exp.trajectory.columns["p"] - rk4.trajectory.columns["p"]).max() < TOLERANCE_M[0.1]


@pytest.mark.sumo
def test_over_v2v_etdrk4_is_exact_between_packets_and_within_tolerance_where_limits_bind():
    # 10 Hz beacons, 20 % loss, 50 ms delay, packets moved on by their age: each follower's neighbour term is a
    # quadratic in time between two packet events, which the stages integrate exactly. The leader's step at
    # t = 10 s makes followers meet max_accel (the fine RK4 run clips too), and those steps run RK4.
    fine = {"integrator.step": REFERENCE_STEP, "integrator.record_interval": 0.1}
    ref = run(load_scenario("platoon-v2v-pf", fine), plots=False)
    exp = run(load_scenario("platoon-v2v-pf", {**ETD, "integrator.step": 0.1}), plots=False)
    assert (ref.status, exp.status) == ("succeeded", "succeeded"), exp.message
    assert ref.metrics["saturated_fraction"] > 0
    np.testing.assert_array_equal(exp.trajectory.t, ref.trajectory.t)
    error = np.abs(positions(exp) - positions(ref)).max(axis=1)
    before = exp.trajectory.t < 10.0
    # Measured 3.8e-10 m before the step and 4.8e-5 m after it; folded into N, the neighbour term's drift over
    # a half step put the stages so far off that a limit seemed to bind from t = 0 and every step ran RK4.
    assert error[before].max() < 1e-8
    assert error.max() < TOLERANCE_M[0.1]
    limited = exp.metrics["etdrk4_rk4_steps"]
    assert 0 < limited < 100  # of 800 steps of 50 ms (the packets' arrivals halve every SUMO step)
    assert min(w for w in exp.metrics["warnings"] if "ETDRK4" in w).startswith("t = 10.")


@pytest.mark.sumo
def test_over_v2v_the_compiled_step_takes_the_numpy_steps(monkeypatch):
    """The held packets' forcing is added to the compiled step's stages as the numpy stages add it."""
    sc = load_scenario("platoon-v2v-pf", {**ETD, "integrator.step": 0.1})
    made, fast = compiled_against_numpy(sc, monkeypatch)
    # 800 steps of 50 ms, each with the forcing's corrections to its stages, less those run with RK4 (measured 50).
    assert len(made) >= 800 - fast.metrics["etdrk4_rk4_steps"]
    corrections = [args[-1] for args in made]
    assert all(c.shape == (3, corrections[0].shape[1]) for c in corrections)
    assert max(np.abs(c).max() for c in corrections) > 0


V2V = {"communication": {"mode": "v2v", "beacon_period": 0.1, "delay": 0.05, "loss": {"model": "bernoulli", "p": 0.1}}}


@pytest.mark.sumo
@pytest.mark.parametrize("communication", ["ideal", "v2v"])
def test_on_the_fallback_etdrk4_steps_on_with_the_acc_rows_and_hands_wound_up_weights_to_rk4(communication):
    # v4 is cut off from 27.4 s to 33.7 s: it and the two behind it run the fallback's ACC, then rejoin with
    # errors of metres, and their weights wind up to |xi| ~ 200 (tests/data/scenarios/random-failure-rejoin.yaml).
    src = Path(__file__).parents[1] / "data" / "scenarios" / "random-failure-rejoin.yaml"
    over = V2V if communication == "v2v" else {}
    fine = run(
        load_scenario(src, {**over, "integrator.step": REFERENCE_STEP, "integrator.record_interval": 0.1}), plots=False
    )
    exp = run(load_scenario(src, {**over, **ETD, "integrator.step": 0.1}), plots=False)
    assert [(e["t_s"], e["vehicle"]) for e in exp.metrics["fallback_events"]] == [
        (e["t_s"], e["vehicle"]) for e in fine.metrics["fallback_events"]
    ]
    error = np.abs(positions(exp) - positions(fine)).max(axis=1)
    t = exp.trajectory.t
    # Measured 4e-9 m while on the fallback (both ways); 1.3e-2 m (V2V: 4.7e-3 m) at the end, as RK4 at 2 ms:
    # both follow the fine run into the loose rejoin, where the weights wind up and every step runs RK4.
    assert error[(t >= 27.4) & (t < 33.7)].max() < 1e-7
    assert error.max() < 0.05
    # Counted by reason whether announced or not: over V2V the limits' episodes at the leader's step use up the
    # warnings before the rejoin.
    by_reason = exp.metrics["etdrk4_rk4_by_reason"]
    assert {"fast_weights", "blend_or_road_cap"} <= set(by_reason) <= {"limit", "fast_weights", "blend_or_road_cap"}
    assert sum(by_reason.values()) == exp.metrics["etdrk4_rk4_steps"]
    if communication == "v2v":
        assert by_reason["limit"] > 0
    else:
        assert any("too fast for an explicit step of 0.1 s" in w for w in exp.metrics["warnings"])
        # Measured 124: 31 blending after a switch, 93 after the rejoin, where the weights make the bilinear
        # term too fast. The 53 fallback steps outside a blend, which ran RK4 before the fallback's own linear
        # part, would make 177.
        assert exp.metrics["etdrk4_rk4_steps"] <= 130


def test_the_held_forcing_is_what_the_packets_add_to_each_followers_acceleration_rate():
    """Between packet events f(t, y) - f(t', y) at a fixed state is the forcing's change, and its slope and
    curvature are f's; a member on the fallback reads no packet."""
    from platoon.apps.platoon.linear import held_forcing
    from platoon.backends.sumo.bridge import v2v_channel
    from platoon.controllers.neighbours import ReceivedNeighbours

    free = {f"vehicles.{k}.{what}": 1e9 for k in range(6) for what in ("max_accel", "max_brake", "max_jerk")}
    problem = assemble(load_scenario("platoon-v2v-pf", {"integrator.kernel": "numpy", **free}))  # no limit binds
    n, fol = problem.n_vehicles, problem.roles["followers"]
    channel = v2v_channel(problem)
    y = problem.initial_state()
    X, _ = problem.split(y)
    channel.prime(X)
    X[:, 2] = np.linspace(-0.5, 0.5, n)  # packets sent at 0.1 s with accelerations, heard at 0.15 s
    channel.at(0.1, X)
    channel.at(0.15, X)
    graph = problem.timeline.graph_at(0.0)
    pos = np.full(n, -1)
    pos[fol] = np.arange(fol.size)
    view = ReceivedNeighbours(channel, *channel.active(graph), pos, fol)
    forcing = held_forcing(problem, view.table())
    f = problem.piece(0.0, 1.0, view=view)
    rows = slice(2 * n, 3 * n)

    def rate(t):
        return f(t, y)[rows]

    t, dt = 0.17, 1e-3
    g0, g1, g2 = forcing(t)
    np.testing.assert_allclose(rate(t + dt) - rate(t), forcing(t + dt)[0][rows] - g0[rows], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose((rate(t + dt) - rate(t - dt)) / (2 * dt), g1[rows], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose((rate(t + dt) - 2 * rate(t) + rate(t - dt)) / dt**2 / 2, g2[rows], rtol=1e-4, atol=1e-6)
    assert np.abs(g1[rows]).max() > 1.0  # the packets' drift is no rounding error
    off = np.isin(np.arange(n), [3])
    held = held_forcing(problem, view.table(), off)(t)
    assert all(g[2 * n + 3] == 0.0 for g in held)
    np.testing.assert_array_equal(np.delete(held[0], 2 * n + 3), np.delete(g0, 2 * n + 3))
