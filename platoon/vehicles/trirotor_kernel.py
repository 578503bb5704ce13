r"""The tri-rotor's simulation path compiled: the model (5.1)-(5.4) with drag, RK4 over it, and the law (5.28).

:class:`platoon.vehicles.trirotor.TriRotor` writes the same equations with
numpy over broadcast axes, and keeps doing so for the design: its hover trim
and Jacobians are taken by complex-step differentiation, which needs complex
arrays. A swarm of six UAVs stepped every 5 ms, though, spends its time in
the call overhead of numpy on 3-vectors (a few microseconds a call, hundreds
of calls a step), not in the arithmetic; here each UAV is one loop of scalar
operations. The two paths agree to rounding (``tests/unit/test_trirotor_kernel.py``).

Every function takes a fleet of ``N`` UAVs as per-UAV arrays
(:class:`FleetArrays`): the perfect model is a fleet of identical UAVs
without drag. Units are SI throughout: states as Eq. (5.7)
``[u_b, v_b, w_b, p, q, r, phi, theta, psi, x, y, z]`` [m/s, rad/s, rad, m],
inputs as Eq. (5.8) [rad^2/s^2].
"""

from __future__ import annotations

from dataclasses import dataclass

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
    k1, k2, k3, k4 = np.empty_like(x), np.empty_like(x), np.empty_like(x), np.empty_like(x)
    rates(x, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, k1)
    rates(x + 0.5 * h * k1, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, k2)
    rates(x + 0.5 * h * k2, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, k3)
    rates(x + h * k3, u, wind, gravity, accel, inv_mass, inertia, inertia_inv, torque, force, drag, k4)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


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
    the caller checks (:meth:`TriRotor.check_state`).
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
        out[n] = np.linalg.solve(M, rhs)
    return out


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

    def rates(self, x: np.ndarray, u: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """dx/dt (N, 12) of states (N, 12) under inputs (N, 6) and the wind (3,) [m/s]."""
        out = np.empty((len(self.gravity), 12))
        rates(x, u, wind, *self._args(), out)
        return out

    def rk4_step(self, x: np.ndarray, u: np.ndarray, wind: np.ndarray, h: float) -> np.ndarray:
        """The states after one RK4 step of ``h`` [s], ``u`` and ``wind`` held."""
        return rk4_step(x, u, wind, h, *self._args())

    def _args(self) -> tuple:
        return (
            self.gravity,
            self.accel,
            self.inv_mass,
            self.inertia,
            self.inertia_inv,
            self.torque,
            self.force,
            self.drag,
        )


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

    def phi_r(self, x: np.ndarray) -> np.ndarray:
        """x_r of every state (N, 12), Eq. (5.31)."""
        return phi_r(x, self.U_inv)

    def linearising_input(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """u (N, 6) of Eq. (5.28) for states (N, 12) and new inputs (N, 6); pitches below pi/2 (unchecked)."""
        return linearising_input(
            x, v, self.gravity, self.inertia, self.inertia_inv, self.torque, self.force, self.L, self.M0, self.U_inv
        )
