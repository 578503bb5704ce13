"""The vehicle model of Eq. (6.1) and its feedback linearisation Eq. (6.2), on a bare road."""

import numpy as np
import pytest

from platoon.vehicles.longitudinal import Fleet


def random_fleet(rng, n):
    return Fleet.build(
        rng.uniform(800, 40000, n),
        rng.uniform(0.1, 1.5, n),
        air_density=rng.uniform(1.0, 1.3, n),
        frontal_area=rng.uniform(1.5, 10, n),
        drag_coefficient=rng.uniform(0.2, 0.9, n),
        mechanical_drag=rng.uniform(0, 800, n),
    )


def test_feedback_linearisation_is_exact():
    rng = np.random.default_rng(7)
    fleet = random_fleet(rng, 5000)
    v, a, u = rng.uniform(0, 45, 5000), rng.uniform(-8, 4, 5000), rng.uniform(-8, 4, 5000)
    jerk = fleet.jerk(v, a, fleet.linearising_input(u, v, a))
    # tau a' + a = u, Eq. (6.3)
    np.testing.assert_allclose(fleet.tau * jerk + a, u, rtol=0, atol=1e-9)


def test_drag_decelerates_a_coasting_vehicle():
    fleet = Fleet.build([1500.0], [0.5])
    # b = 0, a = 0: only drag acts, a' = -(0.5 k v^2 + d_m/m)/tau < 0 and grows with v.
    slow, fast = fleet.drift(np.array([5.0]), np.zeros(1)), fleet.drift(np.array([30.0]), np.zeros(1))
    assert fast < slow < 0
    assert slow[0] == pytest.approx(-(0.5 * 1.225 * 2.2 * 0.35 / 1500 * 25 + 150 / 1500) / 0.5)


def test_force_limits_saturate_and_break_exactness_only_there():
    fleet = Fleet.build([1500.0, 1500.0], [0.5, 0.5], force_min=-3000.0, force_max=3000.0)
    v, a = np.array([20.0, 20.0]), np.zeros(2)
    b = fleet.linearising_input(np.array([5.0, 0.5]), v, a)
    assert b[0] == 3000.0
    jerk = fleet.jerk(v, a, b)
    assert fleet.tau[0] * jerk[0] + a[0] < 5.0
    assert fleet.tau[1] * jerk[1] + a[1] == pytest.approx(0.5)


def test_non_physical_parameters_are_refused():
    with pytest.raises(ValueError, match="mass must be positive"):
        Fleet.build([0.0], [0.5])
    with pytest.raises(ValueError, match="tau must be positive"):
        Fleet.build([1000.0], [-0.5])
