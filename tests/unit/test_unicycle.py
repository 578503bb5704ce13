"""The unicycle's feedback linearisation (Sec. 3.4.1) on a bare plane."""

import numpy as np

from platoon.vehicles.unicycle import Unicycles


def test_linearisation_is_exact_away_from_rest():
    rng = np.random.default_rng(3)
    s = np.column_stack(
        [rng.uniform(-5, 5, 200), rng.uniform(-5, 5, 200), rng.uniform(-np.pi, np.pi, 200), rng.uniform(0.2, 8, 200)]
    )
    u = rng.uniform(-2, 2, (200, 2))
    robots = Unicycles()
    ds = robots.rates(s, u)
    th, v = s[:, 2], s[:, 3]
    # d/dt [x, v_x, y, v_y] by the chain rule must equal the double integrator's [v_x, u_x, v_y, u_y].
    dvx = np.cos(th) * ds[:, 3] - v * np.sin(th) * ds[:, 2]
    dvy = np.sin(th) * ds[:, 3] + v * np.cos(th) * ds[:, 2]
    z = robots.to_linear(s)
    np.testing.assert_allclose(ds[:, 0], z[:, 1], atol=1e-12)
    np.testing.assert_allclose(ds[:, 1], z[:, 3], atol=1e-12)
    np.testing.assert_allclose(np.column_stack([dvx, dvy]), u, atol=1e-9)


def test_rest_is_regularised_and_speed_is_limited():
    robots = Unicycles(v_max=1.0, v_eps=0.05)
    at_rest = np.array([[0.0, 0.0, 0.0, 0.0]])
    ds = robots.rates(at_rest, np.array([[0.0, 1.0]]))
    assert np.isfinite(ds).all() and ds[0, 2] == 1.0 / 0.05  # turns towards +y
    fast = np.array([[0.0, 0.0, 0.0, 1.0]])
    assert robots.rates(fast, np.array([[3.0, 0.0]]))[0, 3] == 0.0
    np.testing.assert_allclose(
        robots.from_linear(robots.to_linear(np.array([[1.0, 2.0, 0.4, 3.0]]))), [[1.0, 2.0, 0.4, 3.0]]
    )
