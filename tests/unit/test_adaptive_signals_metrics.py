"""Adaptive laws, the sign function, signals and metrics: pure functions against closed forms."""

import numpy as np
import pytest

from platoon.core.adaptive import coupling_weight_rate, heterogeneity_weight_rate, quadratic_form, unit_sign
from platoon.core.metrics import interval_measure, settling_time, string_stability_ratio
from platoon.core.signals import PiecewiseConstant, PiecewiseLinear, Sinusoid, make_signal


def test_exact_sign_function_is_unit_or_zero():
    z = np.array([[3.0, 4.0], [0.0, 0.0], [1e-9, 0.0]])
    f = unit_sign(z)
    np.testing.assert_allclose(f, [[0.6, 0.8], [0, 0], [1, 0]])


def test_boundary_layer_is_linear_inside_and_exact_outside():
    z = np.array([[0.003, 0.004], [3.0, 4.0]])
    f = unit_sign(z, width=0.01)
    np.testing.assert_allclose(f[0], z[0] / 0.01)
    np.testing.assert_allclose(f[1], [0.6, 0.8])
    # The two differ by at most one where |z| < width: the error bound the
    # boundary-layer protocol trades for continuity.
    assert np.linalg.norm(unit_sign(z) - f, axis=1).max() <= 1.0


def test_quadratic_rates():
    xi = np.array([[1.0, 2.0], [0.0, -1.0]])
    M = np.array([[2.0, 1.0], [1.0, 3.0]])
    np.testing.assert_allclose(quadratic_form(xi, M), [2 + 4 + 12, 3])
    np.testing.assert_allclose(coupling_weight_rate(xi, M), quadratic_form(xi, M))


def test_heterogeneity_rate_is_rho_times_product():
    np.testing.assert_allclose(heterogeneity_weight_rate(np.array([2.0, -1.0]), np.array([0.5, 3.0]), 1.5), [1.5, -4.5])


def test_piecewise_constant_is_right_continuous():
    s = PiecewiseConstant((10.0, 12.0), (0.0, 1.0, 0.0))
    assert s.value(9.999) == 0 and s.value(10.0) == 1 and s.value(11.999) == 1 and s.value(12.0) == 0
    assert s.breakpoints == [10.0, 12.0]
    np.testing.assert_array_equal(s.derivative(np.array([5.0, 11.0])), [0.0, 0.0])


def test_piecewise_linear_and_sinusoid_derivatives_match_finite_differences():
    lin = PiecewiseLinear((0.0, 2.0, 4.0), (0.0, 4.0, 0.0))
    sin = Sinusoid(amplitude=0.7, omega_rad_s=1.3, phase_rad=0.2, start_s=1.0, stop_s=9.0)
    for sig in (lin, sin):
        for t in (1.5, 3.1, 5.2):
            fd = (sig.value(t + 1e-6) - sig.value(t - 1e-6)) / 2e-6
            assert sig.derivative(t) == pytest.approx(fd, rel=1e-6, abs=1e-9)
    assert sin.value(0.5) == 0 and sin.value(9.0) == 0


def test_signal_registry_refuses_unknown_kinds_and_bad_tables():
    with pytest.raises(ValueError, match="unknown signal kind"):
        make_signal("expression", text="t**2")
    with pytest.raises(ValueError, match="strictly increasing"):
        PiecewiseConstant((2.0, 1.0), (0.0, 1.0, 2.0))
    with pytest.raises(ValueError, match="len\\(values\\) = len\\(times\\) \\+ 1"):
        PiecewiseConstant((1.0,), (0.0,))


def test_settling_time():
    t = np.arange(6.0)
    err = np.array([[0.0, 0.0], [0.5, 0.0], [0.2, -0.3], [0.05, 0.0], [0.01, 0.0], [0.0, 0.0]])
    assert settling_time(t, err, 0.1) == 3.0
    assert settling_time(t, np.zeros((6, 2)), 0.1) == 0.0
    assert settling_time(t, np.ones((6, 2)), 0.1) is None
    assert settling_time(t[:0], np.zeros((0, 2)), 0.1) is None, "a run that ended before the phase settles never"


def test_a_non_finite_error_is_never_settled():
    t = np.arange(6.0)
    err = np.zeros((6, 2))
    err[1:, 1] = np.nan  # the state went non-finite after the first sample and stayed so
    assert settling_time(t, err, 0.1) is None
    err[1:, 1] = np.inf
    assert settling_time(t, err, 0.1) is None
    err[:, 1] = 0.0
    err[2, 0] = np.nan  # one NaN in the middle: settled only after it
    assert settling_time(t, err, 0.1) == 3.0


def test_string_stability_ratio_and_intervals():
    assert string_stability_ratio(np.array([1.0, 0.5, 0.8])) == pytest.approx(1.6)
    assert string_stability_ratio(np.array([0.0, 0.0])) is None
    assert interval_measure([(0, 2), (1, 3), (5, 6)]) == pytest.approx(4.0)


def test_a_nan_value_has_diverged():
    from platoon.backends.toolkit import divergence

    kw = {"quantity": "spacing error", "unit": "m", "field": "metrics.divergence_threshold"}
    assert divergence(1.0, np.array([0.5, 2.0]), ["v1", "v2"], 100.0, **kw) is None
    why = divergence(1.0, np.array([0.5, np.nan, 200.0]), ["v1", "v2", "v3"], 100.0, **kw)
    assert why is not None and why.startswith("diverged at t = 1 s: spacing error of v2 is nan m")


@pytest.mark.parametrize("interval", [0.002, 0.01, 0.05, 0.1, 0.3])
def test_record_times_end_at_the_duration_for_every_duration(interval):
    """n x interval rounds past the duration as often as short of it (3 x 0.1 > 0.3, 230 x 0.01 > 2.3): the
    samples still end at the duration itself, strictly increasing, never further apart than the interval."""
    from platoon.backends.toolkit import record_times

    for duration in np.round(np.arange(0.1, 100.0, 0.1), 10):
        rec = record_times(float(duration), interval)
        assert rec[0] == 0.0 and rec[-1] == duration
        gaps = np.diff(rec)
        assert gaps.min() > 0 and gaps.max() <= interval * (1 + 1e-9)
    np.testing.assert_array_equal(record_times(0.25, 0.1), [0.0, 0.1, 0.2, 0.25])
