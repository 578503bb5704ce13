"""The RK4 step that follows the state: a cheap bound on the closed-loop poles, and the sub-steps it asks for."""

from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from platoon import load_scenario
from platoon.apps.platoon.assembly import assemble
from platoon.controllers.hu2020 import closed_loop_poles
from platoon.core.integrate import (
    MAX_HALVINGS,
    RK4_REACH,
    SUBSTEP_SAFETY,
    Substeps,
    integrate,
    rk4_stability_limit,
)
from platoon.errors import StepSizeWarning

HETEROGENEOUS = Path(__file__).parents[1] / "data" / "scenarios" / "heterogeneous-cutoff.yaml"
RK4_REAL_AXIS = 2.785293563  # [-] the stability region's reach along the negative real axis


class Gershgorin:
    """The test's bound for ``y' = A y``: the farthest point of Gershgorin's discs of ``A``."""

    def __init__(self, A: np.ndarray) -> None:
        self.value = float(np.max(np.abs(A).sum(axis=1) - np.abs(np.diag(A)) + np.abs(np.diag(A))))

    def __call__(self, t, y):
        return self.value

    def explain(self, t, y):
        return "the test matrix's discs"


def linear(A: np.ndarray):
    def piece(a, b):
        def f(t, y, out=None):
            return np.matmul(A, y, out=out)

        return f

    return piece


def test_reach_is_the_shortest_over_every_ray_of_the_left_half_plane():
    angles = np.linspace(np.pi / 2, 3 * np.pi / 2, 501)
    shortest, _ = rk4_stability_limit(np.exp(1j * angles))
    # Rounded down, so that a step within it is stable whichever way the pole points.
    assert RK4_REACH <= shortest < RK4_REACH + 1e-3
    assert SUBSTEP_SAFETY * RK4_REACH < RK4_REAL_AXIS


def test_substeps_keep_a_step_far_outside_the_region_stable_and_say_so():
    # Poles -900 and -40 (triangular): 10 ms x 900 = 9, over three times RK4's reach.
    A = np.array([[-900.0, 50.0], [0.0, -40.0]])
    bound = Gershgorin(A)
    assert bound.value >= np.abs(np.linalg.eigvals(A)).max()
    y0 = np.array([1.0, 1.0])
    rec = np.linspace(0.1, 1.0, 10)
    plain = integrate(linear(A), (0.0, 1.0), y0, rec, step=0.01)
    assert np.abs(plain.y[-1]).max() > 1e100
    substeps = Substeps(bound)
    with pytest.warns(StepSizeWarning) as caught:
        res = integrate(linear(A), (0.0, 1.0), y0, rec, step=0.01, substeps=substeps)
    assert res.status == "succeeded"
    exact = np.array([expm(A * t) @ y0 for t in rec])
    np.testing.assert_allclose(res.y, exact, rtol=1e-5)
    # The least halving that brings h x bound under the safe fraction of the reach: 10 ms / 8.
    h = substeps.smallest_step_s
    assert h == pytest.approx(0.01 / 8)
    assert h * bound.value <= SUBSTEP_SAFETY * RK4_REACH < 2 * h * bound.value
    assert h * np.abs(np.linalg.eigvals(A)).max() <= RK4_REAL_AXIS
    # One episode from t = 0: one warning, with when, why and the step used.
    assert len(caught) == 1 and len(substeps.episodes) == 1
    msg = str(caught[0].message)
    assert msg.startswith("t = 0 s: the test matrix's discs;") and "sub-steps at 0.00125 s (0.01 s / 8)" in msg


def test_a_bound_that_never_asks_changes_no_bit():
    A = np.array([[-30.0, 5.0], [0.0, -2.0]])
    rec = np.linspace(0.01, 2.0, 200)
    plain = integrate(linear(A), (0.0, 2.0), np.ones(2), rec, step=0.003, breakpoints=[0.7071])
    substeps = Substeps(Gershgorin(A))
    watched = integrate(linear(A), (0.0, 2.0), np.ones(2), rec, step=0.003, breakpoints=[0.7071], substeps=substeps)
    assert substeps.episodes == []
    np.testing.assert_array_equal(plain.y, watched.y)
    np.testing.assert_array_equal(plain.t, watched.t)


def test_an_episode_ends_where_the_bound_allows_the_step_again():
    # Stiff on [0.2, 0.4) only: the steps before the episode are those of a plain run, bit for bit.
    fast, slow = np.array([[-600.0]]), np.array([[-1.0]])

    def piece(a, b):
        return linear(fast if 0.2 <= a < 0.4 else slow)(a, b)

    class Bound:
        def __call__(self, t, y):
            return 600.0 if 0.2 <= t < 0.4 else 1.0

        def explain(self, t, y):
            return "a stiff interval"

    rec = np.linspace(0.05, 1.0, 20)
    substeps = Substeps(Bound())
    with pytest.warns(StepSizeWarning, match=r"^t = 0\.2 s: a stiff interval;"):
        res = integrate(piece, (0.0, 1.0), np.ones(1), rec, step=0.01, breakpoints=[0.2, 0.4], substeps=substeps)
    plain = integrate(piece, (0.0, 1.0), np.ones(1), rec, step=0.01, breakpoints=[0.2, 0.4])
    before = rec <= 0.2
    np.testing.assert_array_equal(res.y[before], plain.y[before])
    assert [e["t_s"] for e in substeps.episodes] == [pytest.approx(0.2)]
    assert substeps.smallest_step_s == pytest.approx(0.01 / 4)
    # Decayed through the stiff interval, where the plain run's error grew 31-fold per step.
    assert abs(res.y[-1, 0]) < 1e-30 and abs(plain.y[-1, 0]) > 1e20


def test_substeps_stop_halving_at_the_deepest_allowed():
    substeps = Substeps(Gershgorin(np.array([[-1e12]])))
    with pytest.warns(StepSizeWarning, match="the deepest allowed"):
        assert substeps.halvings(0.0, np.zeros(1), 0.002) == MAX_HALVINGS


def platoon_cases():
    tpf = assemble(load_scenario("hu2020-platoon-tpf"))
    bd = assemble(load_scenario("hu2020-platoon-tpf", {"topology.preset": "bd"}))
    # Ten vehicles from 1,200 to 15,000 kg on a speed-dependent spacing policy.
    mixed = assemble(load_scenario(HETEROGENEOUS))
    return {"tpf": tpf, "bd": bd, "heterogeneous": mixed}


@pytest.mark.parametrize("case", ["tpf", "bd", "heterogeneous"])
def test_the_platoon_bound_is_above_every_closed_loop_pole_at_any_weights(case):
    problem = platoon_cases()[case]
    c = problem.controller
    rng = np.random.default_rng(1)
    n = c.followers.size
    for graph in problem.timeline.graphs:
        bound = c.pole_bound(graph)
        for xi in (np.zeros(n), np.full(n, 0.32), np.full(n, -196.0), rng.uniform(-200, 200, n)):
            poles = closed_loop_poles(c.taus, c.root_taus, c.gains, graph, c.leader_ids, xi, c.speed_sensitivity)
            # Poles in the right half-plane (weights wound up to instability) grow at any step: not bounded.
            stable = np.abs(poles[poles.real <= 0]).max()
            assert bound(xi) >= stable
            # Cheap, yet not loose: within 2 % of the fastest pole at the weights the thesis's cases reach.
            if np.all(np.abs(xi) < 1):
                assert bound(xi) < 1.02 * stable + 5.0


@pytest.mark.parametrize("name", ["hu2020-platoon-pf", "hu2020-platoon-tpf", "hu2020-platoon-linkfail"])
def test_the_bound_lets_the_builtins_run_at_their_step(name):
    problem = assemble(load_scenario(name))
    step = problem.scenario.integrator.step
    bound = problem.pole_bound()
    y = problem.initial_state()
    # The weights reach 0.32 in the thesis's cases; a margin on top.
    y[3 * problem.n_vehicles :] = 0.5
    for t in [0.0, *problem.breakpoints]:
        assert step * bound(t, y) < SUBSTEP_SAFETY * RK4_REACH
