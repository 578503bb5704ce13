"""The compiled tri-rotor swarm (model with drag, RK4, the law, actuators, protocol, observer) against numpy."""

import numpy as np
import pytest

from platoon.vehicles.trirotor import Fleet, TriRotor, actuators, rotation
from platoon.vehicles.trirotor_kernel import motor_commands, motor_inputs, observer_step, protocol

RNG = np.random.default_rng(7)
UAVS = tuple(
    TriRotor(
        mass=0.5 * (1 + 0.2 * RNG.uniform(-1, 1)),
        arm=0.23 * (1 + 0.1 * RNG.uniform(-1, 1)),
        inertia=tuple(np.array([6.8e-3, 5.3e-3, 1.7e-3, 3.1e-4]) * (1 + 0.2 * RNG.uniform(-1, 1, 4))),
        k_f=1.97e-5 * (1 + 0.1 * RNG.uniform(-1, 1)),
        k_d=2.88e-7 * (1 + 0.1 * RNG.uniform(-1, 1)),
    )
    for _ in range(5)
)


def rk4_step(f, y, h):
    """One classical RK4 step of ``y' = f(y)``, written out as the reference of the compiled one."""
    k1 = f(y)
    k2 = f(y + 0.5 * h * k1)
    k3 = f(y + 0.5 * h * k2)
    k4 = f(y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def states(rng, n):
    """Random states away from hover: speeds, body rates, attitudes (|pitch| < 1.2 rad) and positions."""
    parts = [(3.0, 3), (2.0, 3), (1.2, 3), (20.0, 3)]  # [m/s], [rad/s], [rad], [m]
    return np.hstack([rng.uniform(-bound, bound, (n, k)) for bound, k in parts])


def numpy_rates(fleet, x, u, wind):
    """Each UAV's own numpy model plus the drag -drag (R v - wind) in earth axes, brought to body axes."""
    out = []
    for uav, xi, ui in zip(fleet.uavs, x, u, strict=True):
        rot = rotation(*xi[6:9])
        d = uav.rates(xi, ui)
        d[:3] += rot.T @ (-fleet.drag * (rot @ xi[:3] - wind)) / uav.mass
        out.append(d)
    return np.array(out)


@pytest.mark.parametrize("drag", [0.0, 0.3])
def test_the_compiled_fleet_rates_are_the_numpy_model_per_uav_with_drag(drag):
    rng = np.random.default_rng(3)
    fleet = Fleet(UAVS, drag)
    wind = np.array([3.0, -1.5, 0.7])
    for _ in range(20):
        x, u = states(rng, len(UAVS)), rng.uniform(0, 2e5, (len(UAVS), 6))
        expected = numpy_rates(fleet, x, u, wind)
        np.testing.assert_allclose(fleet.rates(x, u, wind), expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_the_compiled_fleet_refuses_states_of_another_size():
    with pytest.raises(ValueError, match="wanted"):
        Fleet(UAVS).rates(np.zeros((2, 12)), np.zeros((2, 6)), np.zeros(3))  # the kernel would read past the arrays


def test_a_compiled_rk4_step_is_rk4_over_the_numpy_model():
    rng = np.random.default_rng(4)
    fleet = Fleet(UAVS, 0.2)
    wind = np.array([1.0, 2.0, 0.0])
    x, u = states(rng, len(UAVS)), rng.uniform(0, 2e5, (len(UAVS), 6))
    expected = rk4_step(lambda s: numpy_rates(fleet, s, u, wind), x, 0.005)
    np.testing.assert_allclose(fleet.arrays.rk4_step(x, u, wind, 0.005), expected, rtol=1e-12, atol=1e-12)


def test_the_compiled_law_is_the_numpy_phi_r_and_linearising_input():
    rng = np.random.default_rng(5)
    for uav in (TriRotor(), UAVS[0]):
        for _ in range(20):
            x, v = states(rng, 6), rng.uniform(-3, 3, (6, 6))
            np.testing.assert_allclose(uav.law.phi_r(x), uav.phi_r(x), rtol=1e-12, atol=1e-12)
            expected = uav.linearising_input(x, v)
            got = uav.law.linearising_input(x, v)
            np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_the_compiled_actuators_are_remark_5_2_1_clipped_and_back():
    rng = np.random.default_rng(6)
    u = rng.uniform(-1e6, 1e6, (4, 6))
    omega, alpha = np.array([actuators(ui) for ui in u]).transpose(1, 0, 2)
    command, clipped = motor_commands(u, 900.0)
    np.testing.assert_allclose(command[:, :3], np.minimum(omega, 900.0), rtol=1e-14)
    np.testing.assert_allclose(command[:, 3:], alpha, rtol=1e-14, atol=1e-15)
    assert clipped == (omega > 900.0).sum() > 0
    back, fastest = motor_inputs(motor_commands(u, np.inf)[0])
    np.testing.assert_allclose(back, u, rtol=1e-12, atol=1e-12 * np.abs(u).max())
    assert fastest == omega.max()


@pytest.mark.parametrize("estimates", [False, True], ids=["observer", "with-disturbance-estimates"])
def test_the_compiled_protocol_and_observer_step_are_eq_5_51_and_5_52(estimates):
    rng = np.random.default_rng(8)
    n, h, c = 6, 0.005, 1.7
    X_hat, off, off_dot, xr = (rng.standard_normal((n, 12)) for _ in range(4))
    l1, l2, x0 = rng.standard_normal((n, n)), rng.standard_normal((n, 1)), rng.standard_normal(12)
    K, B_tilde, gamma_rows = (rng.standard_normal((6, 12)) for _ in range(3))
    v = protocol(X_hat, off, off_dot, l1, l2, x0, K, c, B_tilde, gamma_rows)
    xi = l1 @ (X_hat - off) + l2 @ x0[None, :]
    expected = -c * xi @ K.T + off_dot @ B_tilde.T - off @ gamma_rows.T
    np.testing.assert_allclose(v, expected, rtol=1e-12, atol=1e-12)
    A, B, C, F = (
        rng.standard_normal((12, 12)),
        rng.standard_normal((12, 6)),
        np.eye(6, 12, 6),
        rng.standard_normal((12, 6)),
    )
    F_d = rng.standard_normal((6, 6)) if estimates else np.zeros((0, 6))
    y_noise, w_proc, d_hat = rng.standard_normal((6, n)), rng.standard_normal((n, 12)), rng.standard_normal((n, 6))
    X_next, d_next = observer_step(X_hat, xr, y_noise, v, w_proc, d_hat, A, B, C, F, F_d, c, h)
    innovation = (C @ xr.T + y_noise - C @ X_hat.T).T
    held = v @ B.T - c * innovation @ F.T + w_proc
    np.testing.assert_allclose(X_next, rk4_step(lambda s: s @ A.T + held, X_hat, h), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(d_next, d_hat - h * c * innovation @ F_d.T if estimates else d_hat, rtol=1e-12)
