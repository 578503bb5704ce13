"""ETDRK4 (platoon.core.expint): exact on linear problems, fourth order otherwise, its coefficients cached."""

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse

from platoon.core.expint import BlockLinear, Fallback, SplitRHS, phi_functions
from platoon.core.integrate import integrate
from platoon.errors import StepSizeWarning


def stable_block(rng, d):
    m = rng.normal(size=(d, d))
    return m - (np.abs(np.linalg.eigvals(m)).max() + 0.5) * np.eye(d)


@pytest.fixture
def linear_problem():
    """y' = L y + c: blocks of 3, 3 and 5 states scattered over 13, two rows free (L = 0 there)."""
    rng = np.random.default_rng(7)
    order = rng.permutation(13)
    idx = [order[:3], order[3:6], order[6:11]]
    blocks = [(i, 20.0 * stable_block(rng, i.size)) for i in idx]  # poles up to ~100 rad/s: RK4 at 0.1 s diverges
    L = np.zeros((13, 13))
    for i, b in blocks:
        L[np.ix_(i, i)] = b
    return BlockLinear(13, blocks), L, rng.normal(size=13), rng.normal(size=13)


def test_phi_functions_match_their_closed_forms():
    z = np.random.default_rng(3).normal(size=(2, 4, 4))
    e, p1, p2, p3 = phi_functions(z, 3)
    eye = np.eye(4)
    for k in range(2):
        zk, inv = z[k], np.linalg.inv(z[k])
        np.testing.assert_allclose(e[k], scipy.linalg.expm(zk), rtol=1e-13)
        np.testing.assert_allclose(p1[k], inv @ (e[k] - eye), atol=1e-12)
        np.testing.assert_allclose(p2[k], inv @ (p1[k] - eye), atol=1e-12)
        np.testing.assert_allclose(p3[k], inv @ (p2[k] - eye / 2), atol=1e-12)
    # At z = 0: phi_k = 1 / k!, where the closed forms divide by zero.
    zero = phi_functions(np.zeros((1, 2, 2)), 3)
    for k, m in enumerate(zero):
        np.testing.assert_allclose(m[0], np.eye(2) / math.factorial(k), rtol=0, atol=0)


def test_exact_on_a_linear_problem_at_any_step(linear_problem):
    lin, L, c, y0 = linear_problem
    split = SplitRHS(lambda t, y, out=None: L @ y + c, lin)
    t_rec = np.array([0.0, 0.35, 1.0, 2.0])
    res = integrate(lambda a, b: split, (0.0, 2.0), y0, t_rec, method="etdrk4", step=0.1, breakpoints=[0.77])
    assert res.status == "succeeded"
    # y(t) from the exponential of [[L, c], [0, 0]]: the solution of y' = L y + c in closed form.
    aug = np.zeros((14, 14))
    aug[:13, :13], aug[:13, 13] = L, c
    for t, y in zip(res.t, res.y, strict=True):
        exact = (scipy.linalg.expm(t * aug) @ np.append(y0, 1.0))[:13]
        np.testing.assert_allclose(y, exact, rtol=0, atol=1e-12)


def rhs(g):
    """``g(t, y)`` as the integrators call a right-hand side: into ``out`` when given."""

    def f(t, y, out=None):
        if out is None:
            return g(t, y)
        out[:] = g(t, y)
        return out

    return f


def test_without_a_linear_part_it_is_classical_rk4():
    f = rhs(lambda t, y: np.array([y[1], -np.sin(y[0]) + np.cos(t)]))
    split = SplitRHS(f, BlockLinear(2, []))
    rec = np.linspace(0.0, 3.0, 7)
    etd = integrate(lambda a, b: split, (0.0, 3.0), [1.0, 0.0], rec, method="etdrk4", step=0.05)
    rk4 = integrate(lambda a, b: f, (0.0, 3.0), [1.0, 0.0], rec, method="rk4", step=0.05)
    np.testing.assert_allclose(etd.y, rk4.y, rtol=0, atol=1e-14)


def test_fourth_order_on_a_nonlinear_problem(linear_problem):
    """y' = L y + sin(y) + cos(t), L's poles within a few rad/s: halving the step divides the error by 2^4 = 16.

    (With poles far beyond 1 / h ETDRK4's stiff order is lower, Hochbruck & Ostermann 2005: a smaller ratio.)
    """
    lin, L, _, y0 = linear_problem
    lin = BlockLinear(13, [(idx[k], mats[k] / 20.0) for idx, mats in lin.groups for k in range(len(idx))])
    L = L / 20.0
    f = rhs(lambda t, y: L @ y + np.sin(y) + np.cos(t))
    split = SplitRHS(f, lin)
    rec = np.array([1.0])
    ref = integrate(lambda a, b: f, (0.0, 1.0), y0, rec, method="DOP853", rtol=1e-13, atol=1e-13).y[-1]
    errors = [
        np.abs(integrate(lambda a, b: split, (0.0, 1.0), y0, rec, method="etdrk4", step=h).y[-1] - ref).max()
        for h in (0.1, 0.05, 0.025)
    ]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 10) & (ratios < 24)), (errors, ratios)


def test_coefficients_are_built_once_per_step(linear_problem, monkeypatch):
    lin, L, c, y0 = linear_problem
    calls = []
    expm = scipy.linalg.expm
    monkeypatch.setattr(scipy.linalg, "expm", lambda m: calls.append(m.shape) or expm(m))
    split = SplitRHS(lambda t, y, out=None: L @ y + c, lin)
    # Record stops 0.1 s apart land on 0.30000000000000004 and such: steps that differ from 0.1 in their last
    # bits share its coefficients. The stretch to 0.77 ends on a 0.07 s step, the one after it starts on 0.03 s.
    rec = np.arange(11) * 0.1
    integrate(lambda a, b: split, (0.0, 1.0), y0, rec, method="etdrk4", step=0.1, breakpoints=[0.77])
    assert sorted(lin.cached_steps) == pytest.approx([0.03, 0.07, 0.1])
    # Two exponentials (for h and h / 2) per step and block size (3 and 5), each of every block of that size.
    assert len(calls) == 3 * 2 * 2
    assert sorted(set(calls)) == [(1, 10, 10), (1, 20, 20), (2, 6, 6), (2, 12, 12)]
    integrate(lambda a, b: split, (0.0, 1.0), y0, rec, method="etdrk4", step=0.1, breakpoints=[0.77])
    assert len(calls) == 12  # a second run on the same linear part computes nothing again


def test_a_block_above_the_dense_limit_acts_through_expm_multiply(linear_problem, monkeypatch):
    """The same steps with the 5-state block kept sparse: phi-functions applied, not formed, agree to rounding."""
    lin, L, c, y0 = linear_problem
    f = rhs(lambda t, y: L @ y + np.sin(y) + c)
    rec = np.array([0.5, 1.0])
    dense = integrate(lambda a, b: SplitRHS(f, lin), (0.0, 1.0), y0, rec, method="etdrk4", step=0.1).y
    monkeypatch.setattr("platoon.core.expint.DENSE_BLOCK_MAX", 4)
    blocks = [(idx[k], mats[k]) for idx, mats in lin.groups for k in range(len(idx))]
    krylov = BlockLinear(13, [(i, scipy.sparse.csr_array(b)) for i, b in blocks])
    assert [i.size for i, _ in krylov.large] == [5] and [g[0].shape for g in krylov.groups] == [(2, 3)]
    mixed = integrate(lambda a, b: SplitRHS(f, krylov), (0.0, 1.0), y0, rec, method="etdrk4", step=0.1).y
    np.testing.assert_allclose(mixed, dense, rtol=0, atol=1e-12)


def test_a_limited_step_falls_back_to_rk4_once_per_episode(linear_problem):
    lin, L, c, y0 = linear_problem
    f = rhs(lambda t, y: L @ y + c)
    bound = {}

    def limited():
        # A limit "binds" on 0.3 <= t < 0.5 (the stages' times of the steps from 0.2 to 0.5).
        return "a limit binds" if bound.pop("now", False) else None

    def watched(t, y, out=None):
        if 0.3 <= t < 0.5:
            bound["now"] = True
        return f(t, y, out)

    split = SplitRHS(watched, lin, limited)
    fb = Fallback(0.01)
    rec = np.array([1.0])
    with pytest.warns(StepSizeWarning, match=r"t = 0.2 s: a limit binds.*RK4 at 0.01 s") as caught:
        res = integrate(lambda a, b: split, (0.0, 1.0), y0, rec, method="etdrk4", step=0.1, fallback=fb)
    assert len(caught) == 1
    assert fb.steps == 3 and [e["t_s"] for e in fb.episodes] == pytest.approx([0.2])
    rk4 = integrate(lambda a, b: f, (0.0, 1.0), y0, rec, method="rk4", step=0.01)
    # The steps RK4 took again carry its error at 10 ms, the others none: the result sits within RK4's.
    aug = np.zeros((14, 14))
    aug[:13, :13], aug[:13, 13] = L, c
    exact = (scipy.linalg.expm(aug) @ np.append(y0, 1.0))[:13]
    assert np.abs(res.y[-1] - exact).max() <= np.abs(rk4.y[-1] - exact).max()


def test_a_piece_without_its_linear_part_fails_the_run_with_a_reason():
    f = rhs(lambda t, y: -y)
    res = integrate(lambda a, b: f, (0.0, 1.0), [1.0], np.array([1.0]), method="etdrk4", step=0.1)
    assert res.status == "failed" and "SplitRHS" in res.message


@pytest.mark.parametrize("shared_max", [0, 8])
def test_blocks_that_share_a_matrix_give_what_each_blocks_own_copy_gives(shared_max, monkeypatch):
    # Twelve blocks of three kinds, as platoons built alike: multiplied by each kind over the blocks that share
    # it (up to SHARED_BLOCKS_MAX kinds) or every block by its own copy; both are L's own products.
    monkeypatch.setattr("platoon.core.expint.SHARED_BLOCKS_MAX", shared_max)
    rng = np.random.default_rng(11)
    kinds = [20.0 * stable_block(rng, 4) for _ in range(3)]
    order = rng.permutation(50)
    blocks = [(order[4 * b : 4 * b + 4], kinds[b % 3]) for b in range(12)]
    lin = BlockLinear(50, blocks)
    L = np.zeros((50, 50))
    for i, b in blocks:
        L[np.ix_(i, i)] = b
    shift, x, fx = rng.normal(size=(3, 50))
    coef = lin.coefficients(0.1)
    assert coef.full[0].shape[0] == (3 if shared_max else 12)
    aug = np.zeros((51, 51))
    aug[:50, :50], aug[:50, 50] = 0.05 * L, 0.05 * (fx - L @ shift)
    # A stage shift + E_2 x + Q f is the solution at h/2 of y' = L y + n from shift + x, n = f - L shift.
    for start, dx in ((shift + x, x), (shift, None)):
        exact = (scipy.linalg.expm(aug) @ np.append(start, 1.0))[:50]
        np.testing.assert_allclose(lin.stage(coef, shift, dx, fx), exact, rtol=0, atol=1e-12)


@pytest.mark.parametrize("sparse", [False, True])
def test_a_quadratic_forcing_is_exact_in_every_stage(linear_problem, sparse, monkeypatch):
    # y' = L y + g(t), g quadratic: the update is exact with or without the forcing declared, but only a
    # declared one puts every stage on the solution at its time; folded into N the stages miss g's drift.
    lin, L, _, y0 = linear_problem
    if sparse:
        monkeypatch.setattr("platoon.core.expint.DENSE_BLOCK_MAX", 4)  # the 5-state block acts through expm_multiply
        lin = BlockLinear(13, [(i, L[np.ix_(i, i)]) for i in (np.flatnonzero(L.any(axis=0)),)])
    rng = np.random.default_rng(11)
    g0, g1, g2 = 50.0 * rng.normal(size=(3, 13))

    def g(t):
        return g0 + g1 * t + g2 * t**2

    aug = np.zeros((16, 16))  # [y, 1, t, t^2 / 2]: g = g0 + g1 t + 2 g2 (t^2 / 2)
    aug[:13, :13], aug[:13, 13], aug[:13, 14], aug[:13, 15] = L, g0, g1, 2.0 * g2
    aug[14, 13] = aug[15, 14] = 1.0

    def exact(t):
        return (scipy.linalg.expm(t * aug) @ np.concatenate([y0, [1.0, 0.0, 0.0]]))[:13]

    def quadratic(t):
        return g(t), g1 + 2.0 * g2 * t, g2

    def stages(forcing):
        """The step's result and the four states ETDRK4 evaluated N at, with their times."""
        seen = []

        def f(t, y, out=None):
            seen.append((t, y.copy()))
            return L @ y + g(t)

        split = SplitRHS(f, lin, forcing=forcing)
        res = integrate(lambda a, b: split, (t0, t0 + h), exact(t0), [t0 + h], method="etdrk4", step=h)
        return res.y[-1], [np.abs(y - exact(t)).max() for t, y in seen]

    h, t0 = 0.2, 0.3
    for forcing in (quadratic, None):
        end, errors = stages(forcing)
        np.testing.assert_allclose(end, exact(t0 + h), rtol=0, atol=1e-10)
        assert len(errors) == 4
        if forcing is not None:
            assert max(errors) < 1e-10, errors
        else:
            assert max(errors[1:]) > 1e-2, errors
