"""The tri-rotor of Chapter 5: model, hover trim, robust feedback linearisation (ERRATA)."""

import numpy as np
import pytest

from platoon.vehicles.trirotor import TriRotor, actuators, complex_step_jacobian, rpm

# Sec. 5.4's printed B-tilde, its first six columns (the rest are zero; one column was lost in the text).
PRINTED_B_TILDE = np.array(
    [
        [0, 406.09, 29.68, 0, -0.05, 0.28],
        [-351.68, -203.04, 29.68, 0, -0.05, 0.28],
        [351.68, -203.04, 29.68, 0, -0.05, 0.28],
        [0, -59.36, 203.04, 0, -1.79, 0.10],
        [51.41, 29.68, 203.04, 1.99, 0.89, -0.05],
        [-51.41, 29.68, 203.04, -1.99, 0.89, -0.05],
    ]
)


@pytest.fixture(scope="module")
def uav():
    return TriRotor()


def test_hover_trim_balances_gravity_and_drag_torque(uav):
    u0 = uav.hover_input
    assert np.abs(uav.rates(np.zeros(12), u0)).max() < 1e-9
    omega, tilt = actuators(u0)
    np.testing.assert_allclose(rpm(omega), 2754, atol=1)  # about 2,750 RPM
    np.testing.assert_allclose(np.degrees(tilt), 3.64, atol=0.01)  # servos tilted against the drag torque
    # Closed forms: u1..3 = k_d m g / (3 k_f^2 l), u4..6 = m g / (3 k_f).
    np.testing.assert_allclose(u0[:3], uav.k_d * uav.mass * uav.gravity / (3 * uav.k_f**2 * uav.arm), rtol=1e-9)
    np.testing.assert_allclose(u0[3:], uav.mass * uav.gravity / (3 * uav.k_f), rtol=1e-9)
    assert np.linalg.cond(uav.design["M0"]) == pytest.approx(97, abs=1)


def test_matrix_model_matches_the_printed_component_equations(uav):
    rng = np.random.default_rng(5)
    x, u = rng.uniform(-1, 1, 12), rng.uniform(0, 1e5, 6)
    d = uav.rates(x, u)
    g, m, kf = uav.gravity, uav.mass, uav.k_f
    s3 = np.sqrt(3)
    # Eq. (5.9)-(5.11) and (5.18).
    assert d[0] == pytest.approx(x[1] * x[5] - x[2] * x[4] + g * np.sin(x[7]) - s3 * kf / (2 * m) * (u[1] - u[2]))
    assert d[1] == pytest.approx(
        x[2] * x[3] - x[0] * x[5] - g * np.sin(x[6]) * np.cos(x[7]) + kf / m * (u[0] - u[1] / 2 - u[2] / 2)
    )
    assert d[2] == pytest.approx(x[0] * x[4] - x[1] * x[3] - g * np.cos(x[6]) * np.cos(x[7]) + kf / m * u[3:].sum())
    ixx, iyy, izz, iyz = uav.inertia
    assert d[3] == pytest.approx(
        (x[4] * x[5] * (iyy - izz) + iyz * (x[4] ** 2 - x[5] ** 2)) / ixx
        + s3 * uav.k_d / (2 * ixx) * (u[1] - u[2])
        + s3 * uav.arm * kf / (2 * ixx) * (u[4] - u[5])
    )
    assert d[11] == pytest.approx(
        -x[0] * np.sin(x[7]) + x[1] * np.sin(x[6]) * np.cos(x[7]) + x[2] * np.cos(x[6]) * np.cos(x[7])
    )


def test_robust_linearisation_is_exact(uav):
    d = uav.design
    rng = np.random.default_rng(11)
    for _ in range(100):
        x = np.concatenate([rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3)])
        v = rng.uniform(-3, 3, 6)
        x_dot = uav.rates(x, uav.linearising_input(x, v))
        lhs = complex_step_jacobian(uav.phi_r, x) @ x_dot  # d phi_r(x)/dt along the nonlinear model
        rhs = d["A_r"] @ uav.phi_r(x) + d["B_r"] @ v
        assert np.abs(lhs - rhs).max() <= 1e-6 * (1 + np.abs(rhs).max())


def test_linear_model_is_the_jacobian_linearisation_at_hover(uav):
    d = uav.design
    J = complex_step_jacobian(lambda x: uav.rates(x, uav.hover_input), np.zeros(12))
    G = complex_step_jacobian(lambda u: uav.rates(np.zeros(12), u), uav.hover_input)
    # U is a permutation at hover, so x_r and x share coordinates there (Eq. (5.46)).
    np.testing.assert_allclose(d["A_r"], J, atol=1e-10)
    np.testing.assert_allclose(d["B_r"], G, atol=1e-15)


def test_pseudo_inverse_of_B_r_has_the_printed_pattern(uav):
    pinv = np.linalg.pinv(uav.design["B_r"])
    scale = np.abs(pinv).max()
    ours = np.where(np.abs(pinv) < 1e-9 * scale, 0.0, np.sign(pinv))
    np.testing.assert_array_equal(ours[:, :6], np.sign(PRINTED_B_TILDE))
    assert not ours[:, 6:].any()


def test_pitch_at_ninety_degrees_is_refused(uav):
    x = np.zeros(12)
    x[7] = np.pi / 2
    with pytest.raises(ValueError, match=r"\|pitch\| must stay below pi/2"):
        uav.linearising_input(x, np.zeros(6))
