r"""The tri-rotor swarm's flight compiled: the model (5.1)-(5.4) with drag, the law (5.28), protocol and observer.

:class:`platoon.vehicles.trirotor.TriRotor` writes the model and the law with
numpy over broadcast axes, and keeps doing so for the design: its hover trim
and Jacobians are taken by complex-step differentiation, which needs complex
arrays. A swarm of six UAVs stepped every 5 ms, though, spends its time in
the call overhead of numpy on 3-vectors (a few microseconds a call, hundreds
of calls a step), not in the arithmetic; here each UAV is one loop of scalar
operations, and the loop of :func:`platoon.apps.swarm.simulate.simulate`
makes two calls a step: :func:`control`, from the states to the actuators'
commands (the protocol (5.51), the law, Remark 5.2.1), and :func:`advance`,
the true UAVs and the observers (5.52) over the step. What stays in Python
is the servos' queue, the records and the random draws, in their order, so
that a seed gives the same run. The two paths agree to rounding
(``tests/unit/test_trirotor_kernel.py``): the small matrix products and the
6 x 6 solves are written out as loops, which compile in a fraction of the
time numba takes over its BLAS and LAPACK calls.

Everything compiled for the swarm lives in this one file: numba's cache
checks only the source file of the function it caches, so a caller here of
a kernel in another file would keep running the old callee after an edit.

The model's functions take a fleet of ``N`` UAVs as per-UAV arrays
(:class:`FleetArrays`): the perfect model is a fleet of identical UAVs
without drag. Units are SI throughout: states as Eq. (5.7)
``[u_b, v_b, w_b, p, q, r, phi, theta, psi, x, y, z]`` [m/s, rad/s, rad, m],
inputs as Eq. (5.8) [rad^2/s^2].
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from platoon.core.jit import njit


@njit(cache=True)
def _attitude(phi, theta, psi, rot, euler):
    """R_b^e of Eq. (5.18)-(5.20) into ``rot`` and Psi(eta) of Eq. (5.3) into ``euler`` (3, 3) each."""
    sf, cf, st, ct, ss, cs = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi)
    tt = np.tan(theta)
    rot[0, 0], rot[0, 1], rot[0, 2] = ct * cs, sf * st * cs - cf * ss, cf * st * cs + sf * ss
    rot[1, 0], rot[1, 1], rot[1, 2] = ct * ss, sf * st * ss + cf * cs, cf * st * ss - sf * cs
    rot[2, 0], rot[2, 1], rot[2, 2] = -st, sf * ct, cf * ct
    euler[0, 0], euler[0, 1], euler[0, 2] = 1.0, sf * tt, cf * tt
    euler[1, 0], euler[1, 1], euler[1, 2] = 0.0, cf, -sf
    euler[2, 0], euler[2, 1], euler[2, 2] = 0.0, sf / ct, cf / ct


@njit(cache=True)
def _gyro_free(w, inertia, inertia_inv, out):
    """The body rates' motion without input, ``-I^{-1} S(w) I w`` of Eq. (5.2), into ``out`` (3,) [rad/s^2]."""
    iw0 = inertia[0, 0] * w[0] + inertia[0, 1] * w[1] + inertia[0, 2] * w[2]
    iw1 = inertia[1, 0] * w[0] + inertia[1, 1] * w[1] + inertia[1, 2] * w[2]
    iw2 = inertia[2, 0] * w[0] + inertia[2, 1] * w[1] + inertia[2, 2] * w[2]
    # S(w) I w, with S of Eq. (5.6).
    g0 = w[1] * iw2 - w[2] * iw1
    g1 = w[2] * iw0 - w[0] * iw2
    g2 = w[0] * iw1 - w[1] * iw0
    for i in range(3):
        out[i] = -(inertia_inv[i, 0] * g0 + inertia_inv[i, 1] * g1 + inertia_inv[i, 2] * g2)


@njit(cache=True)
def rates(x, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, out):
    """dx/dt of Eq. (5.1)-(5.4) with the linear drag, for every UAV, into ``out`` (N, 12).

    Parameters
    ----------
    x, u : ndarray
        States (N, 12) and inputs (N, 6).
    wind : ndarray
        The air's velocity in earth axes (3,) [m/s].
    gravity, accel, inv_mass : ndarray
        Per UAV (N,): g [m/s^2], k_f / m [m/rad^2] and 1 / m [1/kg].
    inertia, inertia_inv : ndarray
        I of Eq. (5.5) and its inverse (N, 3, 3) [kg m^2], [1/(kg m^2)].
    torque : ndarray
        I^{-1} (k_f H_t - k_d H_f) (N, 3, 6): the inputs' angular accelerations, Eq. (5.2).
    force : ndarray
        H_f of Eq. (5.1) (3, 6), the same for every UAV.
    drag : float
        The drag coefficient [N s/m]: the force ``-drag (R v_b - wind)`` in earth axes at the centre of gravity.
    out : ndarray
        (N, 12), written.
    """
    rot, euler = np.empty((3, 3)), np.empty((3, 3))
    v_e, dw = np.empty(3), np.empty(3)
    for n in range(x.shape[0]):
        a, b, c, p, q, r = x[n, 0], x[n, 1], x[n, 2], x[n, 3], x[n, 4], x[n, 5]
        phi, theta = x[n, 6], x[n, 7]
        _attitude(phi, theta, x[n, 8], rot, euler)
        for i in range(3):
            v_e[i] = rot[i, 0] * a + rot[i, 1] * b + rot[i, 2] * c
        # Gravity in body axes, minus S(w) v, plus the rotors' thrust: Eq. (5.1), (5.9)-(5.11).
        g = gravity[n]
        grav = (g * np.sin(theta), g * (-np.sin(phi) * np.cos(theta)), g * (-np.cos(phi) * np.cos(theta)))
        sw_v = (q * c - r * b, r * a - p * c, p * b - q * a)
        for i in range(3):
            thrust = 0.0
            for j in range(6):
                thrust += force[i, j] * u[n, j]
            # R^T f: the drag force back in body axes.
            drag_b = 0.0
            for j in range(3):
                drag_b += rot[j, i] * (-drag * (v_e[j] - wind[j]))
            out[n, i] = grav[i] - sw_v[i] + accel[n] * thrust + inv_mass[n] * drag_b
        _gyro_free(x[n, 3:6], inertia[n], inertia_inv[n], dw)
        for i in range(3):
            spin = 0.0
            for j in range(6):
                spin += torque[n, i, j] * u[n, j]
            out[n, 3 + i] = dw[i] + spin
            # Eq. (5.3) and (5.4): eta' = Psi w, lambda' = R v.
            out[n, 6 + i] = euler[i, 0] * p + euler[i, 1] * q + euler[i, 2] * r
            out[n, 9 + i] = v_e[i]


@njit(cache=True)
def rk4_step(x, u, wind, h, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag):
    """The fleet after one RK4 step of ``h`` [s] with ``u`` and ``wind`` held (see :func:`rates`), (N, 12).

    The same combination of stages as :func:`platoon.core.integrate.rk4_step`.
    """
    k1, k2, k3, k4, y = np.empty_like(x), np.empty_like(x), np.empty_like(x), np.empty_like(x), np.empty_like(x)
    rates(x, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, k1)
    _stage(x, 0.5 * h, k1, y)
    rates(y, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, k2)
    _stage(x, 0.5 * h, k2, y)
    rates(y, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, k3)
    _stage(x, h, k3, y)
    rates(y, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, k4)
    return _rk4_sum(x, h, k1, k2, k3, k4)


# Plain loops rather than numpy's array expressions or matrix products on these few numbers: numba
# compiles each of those into a loop of its own, or a BLAS call, at seconds a function.


@njit(cache=True)
def _stage(x, a, k, out):
    """``x + a k`` into ``out`` (2-D)."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            out[i, j] = x[i, j] + a * k[i, j]


@njit(cache=True)
def _rk4_sum(x, h, k1, k2, k3, k4):
    """The RK4 step from its four stages (2-D), as :func:`platoon.core.integrate.rk4_step` sums them."""
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            out[i, j] = x[i, j] + (h / 6.0) * (k1[i, j] + 2.0 * (k2[i, j] + k3[i, j]) + k4[i, j])
    return out


@njit(cache=True)
def _affine(x, A, b, out):
    """``x @ A.T + b`` into ``out``: ``A`` applied to each row of ``x`` (2-D)."""
    for i in range(x.shape[0]):
        for j in range(A.shape[0]):
            acc = 0.0
            for k in range(x.shape[1]):
                acc += x[i, k] * A[j, k]
            out[i, j] = acc + b[i, j]


@njit(cache=True)
def _phi_r_row(x, U_inv, rot, euler, out):
    """x_r = U^{-1} [eta, lambda, Psi w, R v] of Eq. (5.31), (5.45) for one state (12,), into ``out``."""
    _attitude(x[6], x[7], x[8], rot, euler)
    pc = np.empty(12)
    for i in range(6):
        pc[i] = x[6 + i]
    for i in range(3):
        pc[6 + i] = euler[i, 0] * x[3] + euler[i, 1] * x[4] + euler[i, 2] * x[5]
        pc[9 + i] = rot[i, 0] * x[0] + rot[i, 1] * x[1] + rot[i, 2] * x[2]
    for i in range(12):
        acc = 0.0
        for j in range(12):
            acc += U_inv[i, j] * pc[j]
        out[i] = acc


@njit(cache=True)
def phi_r(x, U_inv):
    """x_r = U^{-1} phi_c(x), Eq. (5.31), ordered as Eq. (5.46), of every state (N, 12)."""
    out = np.empty_like(x)
    rot, euler = np.empty((3, 3)), np.empty((3, 3))
    for n in range(x.shape[0]):
        _phi_r_row(x[n], U_inv, rot, euler, out[n])
    return out


@njit(cache=True)
def linearising_input(x, v, gravity, inertia, inertia_inv, torque, force, L, M0, U_inv):
    """u = M(x)^{-1} (-L_f^2 H + L x_r + M_0 v), the robust linearising input of Eq. (5.28)-(5.30), (N, 6).

    Parameters
    ----------
    x, v : ndarray
        States (N, 12) and the new inputs (N, 6) [rad/s^2, m/s^2].
    gravity : float
        The model's g [m/s^2].
    inertia, inertia_inv, torque : ndarray
        The model's I, I^{-1} (3, 3) and torque map (3, 6), as in :func:`rates`.
    force : ndarray
        (k_f / m) H_f (3, 6): the inputs' accelerations in body axes.
    L, M0, U_inv : ndarray
        L and M(0) (6, 6) of Eq. (5.32), (5.36) and U^{-1} (12, 12) of Eq. (5.31).

    Every pitch must stay below pi/2, where Psi(eta) and M(x) are singular:
    the caller checks (:func:`control` does).
    """
    n_uav = x.shape[0]
    out = np.empty((n_uav, 6))
    rot, euler = np.empty((3, 3)), np.empty((3, 3))
    xr, w_free, rhs = np.empty(12), np.empty(3), np.empty(6)
    M = np.empty((6, 6))
    for n in range(n_uav):
        _phi_r_row(x[n], U_inv, rot, euler, xr)  # leaves R and Psi of x[n] in rot, euler
        p, q, r = x[n, 3], x[n, 4], x[n, 5]
        phi, theta = x[n, 6], x[n, 7]
        sp, cp, tt, ct = np.sin(phi), np.cos(phi), np.tan(theta), np.cos(theta)
        # L_f^2 H, the drift of d^2y/dt^2: Psi' w + Psi w_free for the attitude, -g e_3 for the position.
        d_eta0 = euler[0, 0] * p + euler[0, 1] * q + euler[0, 2] * r
        d_eta1 = euler[1, 0] * p + euler[1, 1] * q + euler[1, 2] * r
        _gyro_free(x[n, 3:6], inertia, inertia_inv, w_free)
        # Psi' = dPsi/dphi phi' + dPsi/dtheta theta' (Psi does not depend on psi).
        dp = (
            (0.0, cp * tt, -sp * tt),
            (0.0, -sp, -cp),
            (0.0, cp / ct, -sp / ct),
        )
        dt = (
            (0.0, sp / ct**2, cp / ct**2),
            (0.0, 0.0, 0.0),
            (0.0, sp * tt / ct, cp * tt / ct),
        )
        for i in range(3):
            psi_dot_w = 0.0
            free = 0.0
            for j in range(3):
                psi_dot_w += (dp[i][j] * d_eta0 + dt[i][j] * d_eta1) * x[n, 3 + j]
                free += euler[i, j] * w_free[j]
            rhs[i] = -(psi_dot_w + free)
        rhs[3], rhs[4], rhs[5] = 0.0, 0.0, gravity
        for i in range(6):
            lx, mv = 0.0, 0.0
            for j in range(12):
                lx += L[i, j] * xr[j]
            for j in range(6):
                mv += M0[i, j] * v[n, j]
            rhs[i] = rhs[i] + lx + mv
        # M(x) of Eq. (5.36): [Psi I^{-1} (k_f H_t - k_d H_f); R (k_f / m) H_f].
        for i in range(3):
            for j in range(6):
                top, bottom = 0.0, 0.0
                for k in range(3):
                    top += euler[i, k] * torque[k, j]
                    bottom += rot[i, k] * force[k, j]
                M[i, j], M[3 + i, j] = top, bottom
        _solve(M, rhs, out[n])
    return out


@njit(cache=True)
def _solve(M, b, out):
    """x of ``M x = b`` into ``out`` by Gaussian elimination with partial pivoting (LAPACK's getrf), M and b spent.

    Written out rather than numba's ``np.linalg.solve``, which takes seconds longer to compile for a 6 x 6 system.
    """
    n = b.size
    for k in range(n):
        pivot = k
        for i in range(k + 1, n):
            if abs(M[i, k]) > abs(M[pivot, k]):
                pivot = i
        for j in range(n):
            M[k, j], M[pivot, j] = M[pivot, j], M[k, j]
        b[k], b[pivot] = b[pivot], b[k]
        for i in range(k + 1, n):
            f = M[i, k] / M[k, k]
            for j in range(k + 1, n):
                M[i, j] -= f * M[k, j]
            b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= M[i, j] * out[j]
        out[i] = acc / M[i, i]


# --- the swarm's sampled controller and its step, Sec. 5.3 -------------------------------------------------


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
    n_uav, n = X_hat.shape
    v = np.empty((n_uav, K.shape[0]))
    xi = np.empty(n)
    for i in range(n_uav):
        for j in range(n):
            acc = 0.0
            for k in range(n_uav):
                acc += l1[i, k] * (X_hat[k, j] - off[k, j])
            xi[j] = acc + l2[i, 0] * x0[j]
        for r in range(K.shape[0]):
            feedback, ahead, drift = 0.0, 0.0, 0.0
            for j in range(n):
                feedback += (-c * xi[j]) * K[r, j]
                ahead += off_dot[i, j] * B_tilde[r, j]
                drift += off[i, j] * gamma_rows[r, j]
            v[i, r] = feedback + (ahead - drift)
    return v


@njit(cache=True)
def motor_commands(u, omega_max):
    """The motors' speeds clipped at ``omega_max`` [rad/s] and the servos' angles [rad] that ``u`` asks for.

    Remark 5.2.1 (:func:`platoon.vehicles.trirotor.actuators` with numpy):
    ``omega_i = (u_i^2 + u_{i+3}^2)^{1/4}``, ``alpha_i = atan2(u_i, u_{i+3})``.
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
    n_uav, n = X_hat.shape
    p, m = C.shape[0], B.shape[1]
    innovation = np.empty((n_uav, p))
    held = np.empty((n_uav, n))
    d_next = d_hat.copy()
    for i in range(n_uav):
        for r in range(p):
            measured, predicted = 0.0, 0.0
            for j in range(n):
                measured += xr[i, j] * C[r, j]
                predicted += X_hat[i, j] * C[r, j]
            innovation[i, r] = (measured + y_noise[r, i]) - predicted
        for j in range(n):
            drive, correction = 0.0, 0.0
            for r in range(m):
                drive += v[i, r] * B[j, r]
            for r in range(p):
                correction += (c * innovation[i, r]) * F[j, r]
            held[i, j] = drive - correction + w_proc[i, j]
        for r in range(F_d.shape[0]):
            acc = 0.0
            for s in range(p):
                acc += (h * c * innovation[i, s]) * F_d[r, s]
            d_next[i, r] = d_hat[i, r] - acc
    k1, k2, k3, k4, y = (
        np.empty_like(X_hat),
        np.empty_like(X_hat),
        np.empty_like(X_hat),
        np.empty_like(X_hat),
        np.empty_like(X_hat),
    )
    _affine(X_hat, A, held, k1)
    _stage(X_hat, 0.5 * h, k1, y)
    _affine(y, A, held, k2)
    _stage(X_hat, 0.5 * h, k2, y)
    _affine(y, A, held, k3)
    _stage(X_hat, h, k3, y)
    _affine(y, A, held, k4)
    return _rk4_sum(X_hat, h, k1, k2, k3, k4), d_next


@njit(cache=True)
def control(X, X_hat, d_hat, off, off_dot, l1, l2, x0, K, c, B_tilde, gamma_rows, R, law, omega_max):
    """Every UAV's controller at one sample: the protocol, the robust linearising input, the actuators' commands.

    Parameters
    ----------
    X, X_hat, d_hat : ndarray
        The UAVs' states (N, 12), Eq. (5.7), their observers' estimates (N, 12) and disturbance estimates (N, 6).
    off, off_dot, l1, l2, x0, K, c, B_tilde, gamma_rows : ndarray
        As :func:`protocol` takes them.
    R : ndarray
        M_0^{-1} (6, 6): each UAV applies ``v - M_0^{-1} d_hat`` (zero without the disturbance observer).
    law : tuple
        The model's :attr:`platoon.vehicles.trirotor_kernel.LawArrays.args`.
    omega_max : float
        The motors' speed limit [rad/s] (inf for none).

    Returns
    -------
    inside : bool
        Whether every UAV is inside the flight envelope (finite, |pitch| < pi/2); if not, nothing else is computed.
    xr, v, command : ndarray
        x_r (N, 12) of Eq. (5.31), the protocol's v (N, 6), and the motor speeds and servo angles (N, 6).
    clipped : int
        How many motor speeds the limit clipped.
    """
    n_uav = X.shape[0]
    inside = True
    for n in range(n_uav):
        for j in range(12):
            inside = inside and np.isfinite(X[n, j])
        inside = inside and abs(X[n, 7]) < np.pi / 2  # where Psi(eta) and M(x) turn singular
    if not inside:
        return False, np.empty((0, 12)), np.empty((0, 6)), np.empty((0, 6)), 0
    v = protocol(X_hat, off, off_dot, l1, l2, x0, K, c, B_tilde, gamma_rows)
    applied_v = np.empty_like(v)
    for n in range(n_uav):
        for r in range(v.shape[1]):
            acc = 0.0
            for s in range(d_hat.shape[1]):
                acc += d_hat[n, s] * R[r, s]
            applied_v[n, r] = v[n, r] - acc
    command, clipped = motor_commands(linearising_input(X, applied_v, *law), omega_max)
    return True, phi_r(X, law[-1]), v, command, clipped


@njit(cache=True)
def advance(X, X_hat, d_hat, xr, v, applied, y_noise, w_proc, air, h, fleet, observer):
    """The true UAVs and the observers after one step of ``h`` [s], the inputs held over it.

    Parameters
    ----------
    X, X_hat, d_hat, xr, v : ndarray
        As :func:`control` took and returned them at the step's start.
    applied : ndarray
        The motor speeds and servo angles (N, 6) that reach the UAVs this step.
    y_noise, w_proc : ndarray
        The measurement (6, N) and process (N, 12) noise, as :func:`observer_step` takes them.
    air : ndarray
        The wind (3,) [m/s].
    fleet : tuple
        The true UAVs' :attr:`platoon.vehicles.trirotor_kernel.FleetArrays.args`.
    observer : tuple
        ``(A, B, C, F, F_d, c)`` as :func:`observer_step` takes them.

    Returns the states, the estimates, the disturbance estimates and the fastest motor's speed [rad/s].
    """
    A, B, C, F, F_d, c = observer
    X_hat, d_hat = observer_step(X_hat, xr, y_noise, v, w_proc, d_hat, A, B, C, F, F_d, c, h)
    u, fastest = motor_inputs(applied)
    return rk4_step(X, u, air, h, *fleet), X_hat, d_hat, fastest


@dataclass(frozen=True)
class FleetArrays:
    """The per-UAV parameters :func:`rates` and :func:`rk4_step` take, stacked for ``N`` UAVs."""

    gravity: np.ndarray  # (N,) [m/s^2]
    accel: np.ndarray  # (N,) k_f / m [m/rad^2]
    inv_mass: np.ndarray  # (N,) [1/kg]
    inertia: np.ndarray  # (N, 3, 3) [kg m^2]
    inertia_inv: np.ndarray  # (N, 3, 3)
    torque: np.ndarray  # (N, 3, 6)
    force: np.ndarray  # (3, 6) H_f
    drag: float  # [N s/m]

    @cached_property
    def args(self) -> tuple:
        """The fields in order: the parameters of :func:`rates` and :func:`rk4_step` after ``h``."""
        return tuple(getattr(self, f.name) for f in fields(self))

    def rates(self, x: np.ndarray, u: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """dx/dt (N, 12) of states (N, 12) under inputs (N, 6) and the wind (3,) [m/s]."""
        self._check(x, u, wind)
        out = np.empty((len(self.gravity), 12))
        rates(x, u, wind, *self.args, out)
        return out

    def rk4_step(self, x: np.ndarray, u: np.ndarray, wind: np.ndarray, h: float) -> np.ndarray:
        """The states after one RK4 step of ``h`` [s], ``u`` and ``wind`` held."""
        self._check(x, u, wind)
        return rk4_step(x, u, wind, h, *self.args)

    def _check(self, x: np.ndarray, u: np.ndarray, wind: np.ndarray) -> None:
        # The kernels index without bounds checks: a wrong shape would read past the arrays.
        n = len(self.gravity)
        if x.shape != (n, 12) or u.shape != (n, 6) or wind.shape != (3,):
            raise ValueError(f"states {x.shape}, inputs {u.shape}, wind {wind.shape}: ({n}, 12), ({n}, 6), (3,) wanted")


@dataclass(frozen=True)
class LawArrays:
    """The model's parameters and design that :func:`phi_r` and :func:`linearising_input` take."""

    gravity: float  # [m/s^2]
    inertia: np.ndarray  # (3, 3) [kg m^2]
    inertia_inv: np.ndarray  # (3, 3)
    torque: np.ndarray  # (3, 6)
    force: np.ndarray  # (3, 6) (k_f / m) H_f
    L: np.ndarray  # (6, 12)
    M0: np.ndarray  # (6, 6)
    U_inv: np.ndarray  # (12, 12)

    @cached_property
    def args(self) -> tuple:
        """The fields in order: the parameters of :func:`linearising_input` after ``x`` and ``v``."""
        return tuple(getattr(self, f.name) for f in fields(self))

    def phi_r(self, x: np.ndarray) -> np.ndarray:
        """x_r of every state (N, 12), Eq. (5.31)."""
        if x.ndim != 2 or x.shape[1] != 12:
            raise ValueError(f"states {x.shape}: (N, 12) wanted")
        return phi_r(x, self.U_inv)

    def linearising_input(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """u (N, 6) of Eq. (5.28) for states (N, 12) and new inputs (N, 6); pitches below pi/2 (unchecked)."""
        if x.ndim != 2 or x.shape[1] != 12 or v.shape != (x.shape[0], 6):
            raise ValueError(f"states {x.shape}, inputs {v.shape}: (N, 12) and (N, 6) wanted")
        return linearising_input(x, v, *self.args)
