"""The compiled on-board kernel against the numpy path: the same runs, to 1e-12 m.

The kernel (:mod:`platoon.apps.platoon.kernel`) does every operation of the
numpy path in its order except the sum over each follower's links and,
without force limits, the terms of Eq. (6.1) that Eq. (6.2) cancels, so the
two may part by rounding alone; a slip in a constant, a limit or a packet's
age shows as far more.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from platoon import load_scenario, run
from platoon.apps.platoon.assembly import assemble
from platoon.apps.platoon.kernel import CompiledPiece
from tests.integration.test_road import nets, scenario  # noqa: F401 (nets: the fixture)

DATA = Path(__file__).parents[1] / "data" / "scenarios"
TOL_M = 1e-12  # [m] positions; speeds [m/s] and accelerations [m/s^2] to the same absolute bound
# [-] The coupling weights integrate x_i^T B_0 K e_i, Eq. (6.6), whose K e_i is a difference of projections of
# positions hundreds of metres long: its rounding, not the kernel's, sets how far two evaluation orders part.
TOL_XI = 1e-9


def both(scenario, overrides: dict) -> tuple:
    """The run on the numpy path and on the compiled kernel."""
    numpy_run = run(load_scenario(scenario, {**overrides, "integrator.kernel": "numpy"}))
    compiled = run(load_scenario(scenario, {**overrides, "integrator.kernel": "compiled"}))
    return numpy_run, compiled


def assert_agree(numpy_run, compiled) -> None:
    """Same outcome, same record times, every state within :data:`TOL_M` (weights :data:`TOL_XI`)."""
    assert (compiled.status, compiled.message) == (numpy_run.status, numpy_run.message)
    np.testing.assert_array_equal(compiled.trajectory.t, numpy_run.trajectory.t)
    diffs = {}
    for name in ("p", "v", "a", "xi"):
        a, b = numpy_run.trajectory.columns[name], compiled.trajectory.columns[name]
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        diffs[name] = float(np.nanmax(np.abs(a - b)))
    assert max(diffs["p"], diffs["v"], diffs["a"]) <= TOL_M and diffs["xi"] <= TOL_XI, diffs


def test_a_compiled_law_runs_on_the_kernel_and_the_numpy_setting_keeps_numpy():
    compiled = assemble(load_scenario("hu2020-platoon-pf"))
    assert isinstance(compiled.piece(0.0, 1.0), CompiledPiece)
    plain = assemble(load_scenario("hu2020-platoon-pf", {"integrator.kernel": "numpy"}))
    assert plain.kernel is None and not isinstance(plain.piece(0.0, 1.0), CompiledPiece)


@pytest.mark.parametrize(
    ("name", "duration"), [("hu2020-platoon-pf", 16.0), ("hu2020-platoon-tpf", 16.0), ("hu2020-platoon-linkfail", 26.0)]
)
def test_the_ode_built_ins_agree(name, duration):
    # The leader's manoeuvre (10 to 12 s), every link event (the last at 25 s) and a transient after.
    numpy_run, compiled = both(name, {"duration": duration})
    assert numpy_run.status == "succeeded"
    assert_agree(numpy_run, compiled)


CYCLIC = {
    "name": "cyclic-limited",
    "duration": 12.0,
    "vehicles": [
        {"id": "v0", "mass": 1753.0, "tau": 0.51},
        # Engine forces that bind while the platoon accelerates: the clipped Eq. (6.2).
        {"id": "v1", "mass": 1837.0, "tau": 0.55, "force_max": 3000.0},
        {"id": "v2", "mass": 1942.0, "tau": 0.62, "max_jerk": 2.0},
        {"id": "v3", "mass": 1029.0, "tau": 0.33, "max_accel": 1.2},
        {"id": "v4", "mass": 1688.0, "tau": 0.48},
    ],
    "initial": {"leader": {"position": 100.0, "speed": 10.0}},
    "leader_input": {"kind": "sinusoid", "amplitude": 1.5, "omega_rad_s": 1.2, "start_s": 1.0},
    "spacing": {"d_r": 6.0},
    # v1 -> v2 -> v3 -> v1 is a weighted cycle; v4 hears v3 and v1.
    "topology": {
        "links": [
            {"from": "v0", "to": "v1", "weight": 1.5},
            {"from": "v1", "to": "v2", "weight": 0.7},
            {"from": "v2", "to": "v3", "weight": 1.3},
            {"from": "v3", "to": "v1", "weight": 0.4},
            {"from": "v3", "to": "v4", "weight": 0.9},
            {"from": "v1", "to": "v4", "weight": 0.6},
        ],
        # Off the 2 ms grid: the step before each event is shortened to land on it.
        "events": [
            {"t": 3.1234567, "kind": "fail", "links": [{"from": "v1", "to": "v4"}]},
            {"t": 7.0007, "kind": "restore", "links": [{"from": "v1", "to": "v4", "weight": 0.6}]},
        ],
    },
    "integrator": {"method": "rk4", "step": 0.002, "record_interval": 0.01},
}


def test_a_weighted_cyclic_digraph_with_off_grid_events_and_binding_limits_agrees():
    numpy_run, compiled = both(CYCLIC, {})
    assert numpy_run.status == "succeeded", numpy_run.message
    a = numpy_run.trajectory.columns["a"]
    # The limits do bind (else they are not tested): v3 tops out at its 1.2 m/s^2.
    assert a[:, 3].max() == pytest.approx(1.2, abs=0.02)
    assert_agree(numpy_run, compiled)


def test_the_scipy_solvers_evaluate_the_kernel_too():
    over = {"integrator.method": "DOP853", "integrator.rtol": 1e-10, "integrator.atol": 1e-12}
    numpy_run, compiled = both(CYCLIC, over)
    # An adaptive solver may pick other steps on rates that differ by rounding: agreement to its tolerance.
    np.testing.assert_allclose(compiled.trajectory.columns["p"], numpy_run.trajectory.columns["p"], atol=1e-7)


@pytest.mark.sumo
@pytest.mark.parametrize("name", ["platoon-v2v-pf", "hu2020-platoon-twolane"])
def test_the_sumo_built_ins_agree(name):
    numpy_run, compiled = both(name, {"duration": 14.0})
    assert numpy_run.status == "succeeded", numpy_run.message
    assert_agree(numpy_run, compiled)


@pytest.mark.sumo
@pytest.mark.slow
def test_v2v_with_loss_and_delay_through_a_fallback_agrees():
    # v5 is cut off from 15 s to 25 s: the members behind it fall back, then close up (the kernel's fallback
    # modes against the bridge's numpy controls); every packet is late, one in five lost.
    over = {
        "duration": 28.0,
        "communication": {"mode": "v2v", "beacon_period": 0.1, "delay": 0.03, "loss": {"model": "bernoulli", "p": 0.2}},
    }
    numpy_run, compiled = both(DATA / "heterogeneous-cutoff.yaml", over)
    assert numpy_run.status == "succeeded", numpy_run.message
    modes = {(e["vehicle"], e["mode"]) for e in numpy_run.metrics["fallback_events"]}
    assert {("v5", "fallback"), ("v5", "closing")} <= modes
    assert numpy_run.metrics["packets_dropped"] > 0
    assert_agree(numpy_run, compiled)


@pytest.mark.sumo
def test_the_roads_speed_caps_agree(nets):  # noqa: F811
    # A 150 m bend and a 15 m/s edge: the governor caps the leader (the kernel's supervision) on both.
    data = scenario(nets["curve"], ["straight", "bend", "slow"], 25.0, 36.0, position=300.0)
    numpy_run, compiled = both(data, {})
    assert numpy_run.status == "succeeded", numpy_run.message
    assert numpy_run.metrics["max_overspeed_mps"] < numpy_run.scenario.metrics.overspeed_margin
    assert numpy_run.trajectory.columns["v"][:, 0].min() < 20.0, "the cap bound: the leader slowed for the bend"
    assert_agree(numpy_run, compiled)


@pytest.mark.parametrize(
    ("name", "shared"), [("hu2020-platoon-pf", (True, True, True)), ("own-limits", (True, True, False))]
)
def test_constants_every_vehicle_shares_are_read_once_with_the_same_rates(name, shared):
    # The law's design gives every vehicle the same gains and rates; a vehicle with a max_accel of its own makes
    # the limits per vehicle. Read once or per vehicle, the rates are the same to the last bit.
    data = {
        **CYCLIC,
        "name": name,
        "vehicles": [{k: v for k, v in veh.items() if k != "force_max"} for veh in CYCLIC["vehicles"]],
    }
    problem = assemble(load_scenario(name) if name.startswith("hu2020") else load_scenario(data))
    kernel = problem.kernel
    assert kernel.shared == shared and not kernel.limited
    per_vehicle = dataclasses.replace(kernel)
    per_vehicle.__dict__["shared"] = (False, False, False)
    table = problem.exact_view(problem.timeline.initial).table()
    y = problem.initial_state() + np.random.default_rng(2).normal(scale=0.5, size=problem.initial_state().size)
    rates = [CompiledPiece(k, table, 1.0, lambda: None)(0.3, y) for k in (kernel, per_vehicle)]
    np.testing.assert_array_equal(rates[0], rates[1])
    assert np.abs(rates[0]).max() > 0.1


@pytest.mark.parametrize(
    ("name", "parts"),
    [("hu2020-platoon-pf", 3), ("hu2020-platoon-tpf", 3), ("hu2020-platoon-twolane", 2), ("platoon-v2v-pf", None)],
)
def test_rk4_taken_part_by_part_is_bit_for_bit_one_pass(name, parts, monkeypatch):
    # Parts of about two vehicles: predecessor following splits after every second vehicle, two-predecessor
    # following too (each hears the two before it), the two bidirectional platoons only between them; over V2V
    # (on SUMO) the packets are data and any end holds. The leaders' manoeuvre and a transient after it.
    whole = run(load_scenario(name, {"duration": 14.0}))
    monkeypatch.setattr("platoon.apps.platoon.kernel.CHUNK", 2)
    if parts is not None:
        problem = assemble(load_scenario(name))
        assert problem.piece(0.0, 1.0)._parts.shape[0] == parts
    split = run(load_scenario(name, {"duration": 14.0}))
    assert split.status == whole.status == "succeeded"
    for column in ("p", "v", "a", "xi"):
        np.testing.assert_array_equal(split.trajectory.columns[column], whole.trajectory.columns[column])


def test_a_cycle_stays_in_one_part_and_the_parts_agree_bit_for_bit(monkeypatch):
    # v1 hears v3, listed after it: no part may end between them. Parts of one vehicle where they can be: the
    # leader, the cycle v1 -> v2 -> v3 -> v1, and v4; engine forces and jerk limits bind on the way.
    whole = run(load_scenario(CYCLIC))
    monkeypatch.setattr("platoon.apps.platoon.kernel.CHUNK", 1)
    problem = assemble(load_scenario(CYCLIC))
    parts = problem.piece(0.0, 1.0)._parts.tolist()
    assert parts == [[0, 1, 0, 0, 0, 1], [1, 4, 0, 3, 1, 1], [4, 5, 3, 4, 1, 1]]
    split = run(load_scenario(CYCLIC))
    assert split.status == whole.status == "succeeded"
    for column in ("p", "v", "a", "xi"):
        np.testing.assert_array_equal(split.trajectory.columns[column], whole.trajectory.columns[column])
