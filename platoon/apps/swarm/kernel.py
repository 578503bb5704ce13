r"""The swarm's sampled controller compiled, apart from the UAV's law: protocol (5.51), actuators, observer (5.52).

With six UAVs each numpy call of the loop in :func:`platoon.apps.swarm.simulate.simulate`
works on a handful of numbers and costs its call overhead (microseconds),
so the loop compiles these steps like the model and the linearising input
(:mod:`platoon.vehicles.trirotor_kernel`). The random draws stay with the
caller, in their order, so that a seed gives the same run. Every operation is
the numpy loop's, in its order; only the libraries' matrix products differ, by rounding.
"""

from __future__ import annotations

import numpy as np

from platoon.core.jit import njit


@njit(cache=True)
def protocol(X_hat, off, off_dot, l1, l2, x0, K, c, B_tilde, gamma_rows):
    """The new inputs v (N, m) of the distributed protocol, Eq. (5.51), with the compensation gamma of Eq. (5.57).

    Parameters
    ----------
    X_hat : ndarray
        The observers' estimates (N, n) in the coordinates of Eq. (5.46).
    off, off_dot : ndarray
        The formation's offsets h_i(t) and their rates (N, n).
    l1, l2 : ndarray
        L + G (N, N) of the topology in force and its pinning column (N, 1).
    x0 : ndarray
        The leader's state (n,).
    K, c : ndarray, float
        The feedback gain (m, n) and the coupling gain of Sec. 5.3.
    B_tilde, gamma_rows : ndarray
        B-tilde (m, n) of Eq. (5.55) and B-tilde A_r (m, n).
    """
    xi = l1 @ (X_hat - off) + l2 @ x0.reshape(1, -1)
    gamma = off_dot @ B_tilde.T - off @ gamma_rows.T
    return (-c * xi) @ K.T + gamma


@njit(cache=True)
def motor_commands(u, omega_max):
    """The motors' speeds clipped at ``omega_max`` [rad/s] and the servos' angles [rad] that ``u`` asks for.

    Remark 5.2.1: ``omega_i = (u_i^2 + u_{i+3}^2)^{1/4}``, ``alpha_i = atan2(u_i, u_{i+3})``.
    Returns the commands (N, 6), speeds then angles, and how many speeds were clipped.
    """
    out = np.empty_like(u)
    clipped = 0
    for n in range(u.shape[0]):
        for i in range(3):
            speed = (u[n, i] ** 2 + u[n, 3 + i] ** 2) ** 0.25
            if speed > omega_max:
                clipped += 1
                speed = omega_max
            out[n, i] = speed
            out[n, 3 + i] = np.arctan2(u[n, i], u[n, 3 + i])
    return out, clipped


@njit(cache=True)
def motor_inputs(applied):
    """The inputs of Eq. (5.8), ``omega^2 sin(alpha)`` then ``omega^2 cos(alpha)``, from speeds and angles (N, 6).

    Returns them (N, 6) and the largest speed [rad/s].
    """
    out = np.empty_like(applied)
    fastest = -np.inf
    for n in range(applied.shape[0]):
        for i in range(3):
            speed, alpha = applied[n, i], applied[n, 3 + i]
            fastest = max(fastest, speed)
            out[n, i] = speed**2 * np.sin(alpha)
            out[n, 3 + i] = speed**2 * np.cos(alpha)
    return out, fastest


@njit(cache=True)
def observer_step(X_hat, xr, y_noise, v, w_proc, d_hat, A, B, C, F, F_d, c, h):
    """The observers (5.52) and disturbance estimates after one step of ``h`` [s], all inputs held over it.

    Parameters
    ----------
    X_hat : ndarray
        The estimates (N, n).
    xr, y_noise : ndarray
        The UAVs' states x_r (N, n), Eq. (5.31), and the noise on their measured outputs C_r x_r (p, N).
    v : ndarray
        The new inputs the protocol gave (N, m): the observer predicts with them.
    w_proc : ndarray
        The process noise (N, n), zeros without.
    d_hat, F_d : ndarray
        The disturbance estimates (N, p) and their gain (p, p); F_d empty (0, p) without the extension.
    A, B, C, F : ndarray
        A_r, B_r, C_r of Eq. (5.46) and the observer gain F of Sec. 5.3.
    c, h : float
        The coupling gain and the step [s].

    Returns the estimates (N, n), moved by RK4, and the disturbance estimates
    (N, p), moved by Euler (exact: their rate is held).
    """
    innovation = ((C @ xr.T + y_noise) - C @ X_hat.T).T
    held = v @ B.T - (c * innovation) @ F.T + w_proc
    if F_d.shape[0] > 0:
        d_hat = d_hat - (h * c * innovation) @ F_d.T
    k1 = X_hat @ A.T + held
    k2 = (X_hat + 0.5 * h * k1) @ A.T + held
    k3 = (X_hat + 0.5 * h * k2) @ A.T + held
    k4 = (X_hat + h * k3) @ A.T + held
    return X_hat + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4), d_hat
