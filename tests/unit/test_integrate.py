"""The integrator: order of accuracy, breakpoints, stability region, failure modes."""

import numpy as np
import pytest

from platoon.core.integrate import check_rk4_step, integrate, rk4_stability_limit
from platoon.errors import RunStopped, StepSizeError


def decay(lam: float):
    def piece(a, b):
        def f(t, y, out=None):
            dy = lam * y
            if out is not None:
                out[:] = dy
                return out
            return dy

        return f

    return piece


def test_rk4_is_fourth_order():
    errs = []
    for h in (0.02, 0.01):
        res = integrate(decay(-2.0), (0.0, 1.0), np.array([1.0]), np.array([1.0]), step=h)
        errs.append(abs(res.y[-1, 0] - np.exp(-2.0)))
    assert errs[0] / errs[1] == pytest.approx(16.0, rel=0.05)


@pytest.mark.parametrize("method", ["RK45", "LSODA"])
def test_adaptive_methods_match_the_closed_form(method):
    rec = np.linspace(0, 2, 11)
    res = integrate(decay(-1.5), (0.0, 2.0), np.array([2.0]), rec, method=method, rtol=1e-10, atol=1e-12)
    assert res.status == "succeeded"
    np.testing.assert_allclose(res.y[:, 0], 2.0 * np.exp(-1.5 * rec), rtol=1e-7)


def test_pieces_switch_exactly_at_breakpoints_even_off_the_step_grid():
    # y' = 1 before t = 0.333, y' = -1 after: y(1) = 0.333 - 0.667 exactly.
    def piece(a, b):
        slope = 1.0 if a < 0.333 else -1.0

        def f(t, y, out=None):
            return np.full_like(y, slope) if out is None else np.copyto(out, slope) or out

        return f

    for method in ("rk4", "RK45"):
        res = integrate(
            piece, (0.0, 1.0), np.zeros(1), np.array([0.5, 1.0]), method=method, step=0.1, breakpoints=[0.333]
        )
        assert res.y[-1, 0] == pytest.approx(0.333 - 0.667, abs=1e-12)
        assert res.t.tolist() == [0.5, 1.0]


def test_rk4_stability_region_extents():
    # Known extents: 2.7853 on the negative real axis, 2 sqrt(2) on the imaginary axis.
    h, pole = rk4_stability_limit(np.array([-1.0]))
    assert h == pytest.approx(2.785293563, rel=1e-8)
    assert pole == -1.0
    h, _ = rk4_stability_limit(np.array([2j, -2j]))
    assert h == pytest.approx(np.sqrt(2), rel=1e-8)
    assert rk4_stability_limit(np.array([0.0, 1.0]))[0] == np.inf


def test_step_outside_the_region_is_refused_with_the_safe_step():
    with pytest.raises(StepSizeError, match=r"largest safe step is 0\.009284 s") as info:
        check_rk4_step(0.01, np.array([-300.0, -1.0]))
    assert info.value.max_step_s == pytest.approx(2.785293563 / 300)
    assert check_rk4_step(0.009, np.array([-300.0])) == pytest.approx(2.785293563 / 300)


def test_divergence_stops_the_run_and_keeps_the_data():
    rec = np.linspace(0, 5, 51)
    res = integrate(
        decay(2.0), (0.0, 5.0), np.array([1.0]), rec, step=0.01, check=lambda t, y: "too big" if y[0] > 100 else None
    )
    assert res.status == "diverged" and res.message == "too big"
    assert res.t[-1] == pytest.approx(np.ceil(np.log(100) / 2 / 0.1) * 0.1)
    np.testing.assert_allclose(res.y[:, 0], np.exp(2 * res.t), rtol=1e-6)


@pytest.mark.parametrize("method", ["rk4", "LSODA", "RK45"])
def test_a_stop_from_progress_ends_the_run_cancelled_with_its_samples(method):
    calls = []

    def progress(t):
        calls.append(t)
        if t >= 2.0:
            raise RunStopped(f"stopped at t = {t:g} s")

    rec = np.linspace(0, 20, 201)
    res = integrate(
        decay(-1.5),
        (0.0, 20.0),
        np.array([2.0]),
        rec,
        method=method,
        step=0.01,
        rtol=1e-10,
        atol=1e-12,
        progress=progress,
    )
    assert res.status == "cancelled" and res.message == "stopped at t = 2 s"
    at_records = [t for t in calls if t in set(rec)]  # adaptive solvers report their steps between records too
    assert res.t.tolist() == at_records == rec[:21].tolist()  # the stopping sample is kept
    assert calls == sorted(calls) and (method == "rk4") == (calls == at_records)
    np.testing.assert_allclose(res.y[:, 0], 2.0 * np.exp(-1.5 * res.t), rtol=1e-7)


@pytest.mark.parametrize("method", ["LSODA", "RK45", "Radau"])
def test_an_adaptive_piece_reports_and_checks_each_record_as_it_is_reached(method):
    """One piece of 1,000 s with no breakpoint: progress comes sample by sample, not once the piece is solved,
    and a run that diverges early stops there instead of solving the rest."""
    seen = []
    res = integrate(
        decay(0.05),
        (0.0, 1000.0),
        np.array([1.0]),
        np.linspace(0, 1000, 1001),
        method=method,
        check=lambda t, y: "too big" if y[0] > np.exp(0.05 * 10.5) else None,
        progress=seen.append,
    )
    assert res.status == "diverged" and res.t[-1] == pytest.approx(11.0)
    assert [t for t in seen if t in set(res.t)] == res.t.tolist() and seen == sorted(seen)
    whole = integrate(decay(0.05), (0.0, 1000.0), np.array([1.0]), np.linspace(0, 1000, 1001), method=method)
    assert res.nfev < whole.nfev / 10


@pytest.mark.parametrize("method", ["RK45", "RK23"])
def test_a_stiff_adaptive_piece_reports_its_steps_between_records_and_can_be_stopped(method):
    """y' = -1e7 (y - cos t): an explicit solver's steps shrink to about 3e-7 s, millions before the first record
    at 1 s; the run is still seen to move, and stops when asked, with the samples it recorded."""

    def piece(a, b):
        return lambda t, y: -1e7 * (y - np.cos(t))

    seen = []

    def progress(t):
        seen.append(t)
        if len(seen) == 200:
            raise RunStopped("stopped on request")

    res = integrate(piece, (0.0, 10.0), np.ones(1), np.linspace(0, 10, 11), method=method, progress=progress)
    assert res.status == "cancelled" and res.message == "stopped on request"
    assert res.t.tolist() == [0.0] and 0 < seen[-1] < 1e-3 and seen == sorted(seen)


@pytest.mark.parametrize(("method", "cure"), [("RK45", "an implicit method"), ("LSODA", "a boundary layer")])
def test_an_adaptive_solver_past_its_step_bound_fails_the_run_with_what_it_recorded(method, cure):
    """y' = -sign(y - 0.5): from 1 the state reaches 0.5 at t = 0.5 s and chatters about it; the solver's steps
    shrink to nothing there, and its bound ends the run, the samples before it kept."""

    def piece(a, b):
        return lambda t, y: -np.sign(y - 0.5)

    res = integrate(
        piece,
        (0.0, 2.0),
        np.ones(1),
        np.linspace(0, 2, 21),
        method=method,
        rtol=1e-10,
        atol=1e-12,
        max_solver_steps=2_000,
    )
    assert res.status == "failed" and f"solver {method} took 2000 steps by t = 0.5" in res.message
    assert cure in res.message and ", at steps of " in res.message
    # The bound met before a piece's first step (here the first piece's): no step size to say.
    at_start = integrate(piece, (0.0, 2.0), np.ones(1), [0.0, 2.0], method=method, max_solver_steps=0)
    assert at_start.status == "failed" and "took 0 steps by t = 0 s, the most this run allows: " in at_start.message
    np.testing.assert_allclose(res.t, np.linspace(0, 0.5, 6))  # every sample up to the chattering
    np.testing.assert_allclose(res.y[:, 0], 1.0 - res.t, atol=1e-8)


def test_an_exception_in_the_model_fails_the_run_and_keeps_the_data():
    def piece(a, b):
        def f(t, y, out=None):
            if t > 0.55:
                raise ValueError("sensor lost")
            return np.zeros_like(y) if out is None else out * 0

        return f

    res = integrate(piece, (0.0, 1.0), np.ones(1), np.linspace(0, 1, 11), step=0.05)
    assert res.status == "failed" and "sensor lost" in res.message and "t = 0.5" in res.message
    assert res.t[-1] == pytest.approx(0.5) and res.y.shape == (6, 1)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="unknown method"):
        integrate(decay(-1.0), (0, 1), np.ones(1), np.array([1.0]), method="Euler")
    with pytest.raises(ValueError, match="rk4 needs a positive step"):
        integrate(decay(-1.0), (0, 1), np.ones(1), np.array([1.0]))


def test_a_time_only_term_is_evaluated_once_per_distinct_rk4_time():
    from platoon.core.integrate import StageTimes

    calls = []
    term = StageTimes(lambda t: calls.append(t) or 2.0 * t)
    h = 0.1
    for k in range(5):  # RK4 asks t, t + h/2 twice, t + h; the next step starts where this one ended
        t = k * h
        assert [term(t), term(t + h / 2), term(t + h / 2), term(t + h)] == [2 * t, 2 * t + h, 2 * t + h, 2 * (t + h)]
    assert len(calls) == 1 + 2 * 5
