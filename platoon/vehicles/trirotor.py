r"""The tri-rotor UAV of Chapter 5: nonlinear model, Eq. (5.1)-(5.20), and robust feedback linearisation.

State, Eq. (5.7): ``x = [u_b, v_b, w_b, p, q, r, phi, theta, psi, x_v, y_v, z_v]``; input,
Eq. (5.8): ``u_i = omega_mi^2 sin(alpha_si)``, ``u_{i+3} = omega_mi^2 cos(alpha_si)``.
Outputs, Eq. (5.21): attitude and position, each of relative degree 2, so the
Lie derivatives are written out by hand:

.. math::
    \dot y = [\Psi(\eta)\,\omega;\ R(\eta)\, v], \qquad
    \ddot y = [\dot\Psi\,\omega + \Psi f_\omega(\omega);\ -g e_3] + M(x) u

with the decoupling matrix M(x) of Eq. (5.36). The robust feedback
linearisation, Eq. (5.28)-(5.35), is taken at hover: the zero state with the
trim input :math:`\alpha_c(0)` that balances gravity and the rotors' drag
torque (ERRATA). Its Jacobians at hover are computed once, by complex-step
differentiation (exact to rounding), never inside the control loop, which runs
the compiled model and law of :mod:`platoon.vehicles.trirotor_kernel`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from platoon.vehicles.trirotor_kernel import FleetArrays, LawArrays

MASS = 0.5  # [kg] Table 5.2
GRAVITY = 9.81  # [m/s^2]
ARM = 0.23  # [m] l
I_XX, I_YY, I_ZZ, I_YZ = 6.8e-3, 5.3e-3, 1.7e-3, 3.1e-4  # [kg m^2]
K_F = 1.97e-5  # [kg m / rad^2] thrust per squared motor speed
K_D = 2.88e-7  # [kg m^2 / rad^2] drag torque per squared motor speed
MAX_RPM = 12_000.0  # [rpm] motor speed saturation of Sec. 5.4
SERVO_DELAY = 0.01  # [s] servo response delay of Sec. 5.4

S3 = np.sqrt(3.0)


def skew(w: np.ndarray) -> np.ndarray:
    """S(w) of Eq. (5.6)."""
    p, q, r = w
    z = np.zeros_like(p)
    return np.array([[z, -r, q], [r, z, -p], [-q, p, z]])


def euler_rates_matrix(phi, theta) -> np.ndarray:
    """Psi(eta) of Eq. (5.3): eta' = Psi omega, Eq. (5.15)-(5.17)."""
    sp, cp, tt, ct = np.sin(phi), np.cos(phi), np.tan(theta), np.cos(theta)
    z, o = np.zeros_like(sp), np.ones_like(sp)
    return np.array([[o, sp * tt, cp * tt], [z, cp, -sp], [z, sp / ct, cp / ct]])


def rotation(phi, theta, psi) -> np.ndarray:
    """R_b^e, Eq. (5.18)-(5.20) (roll-pitch-yaw, Z-Y-X)."""
    sf, cf, st, ct, ss, cs = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi)
    return np.array(
        [
            [ct * cs, sf * st * cs - cf * ss, cf * st * cs + sf * ss],
            [ct * ss, sf * st * ss + cf * cs, cf * st * ss - sf * cs],
            [-st, sf * ct, cf * ct],
        ]
    )


@dataclass(frozen=True)
class TriRotor:
    """Physical parameters (Table 5.2 by default) and the model built on them.

    The methods are numpy over broadcast leading axes, real or complex: the
    design differentiates them by complex step. The flight loop runs their
    compiled twins instead (:mod:`platoon.vehicles.trirotor_kernel`, through
    :attr:`law` and :class:`Fleet`), which agree with them to rounding.
    """

    mass: float = MASS
    gravity: float = GRAVITY
    arm: float = ARM
    inertia: tuple[float, float, float, float] = (I_XX, I_YY, I_ZZ, I_YZ)
    k_f: float = K_F
    k_d: float = K_D

    @cached_property
    def I(self) -> np.ndarray:  # noqa: E743 - the thesis's name for the inertia matrix, Eq. (5.5)
        ixx, iyy, izz, iyz = self.inertia
        return np.array([[ixx, 0, 0], [0, iyy, -iyz], [0, -iyz, izz]])

    @cached_property
    def H_f(self) -> np.ndarray:
        """Force map of Eq. (5.1), read off (5.9)-(5.11) (ERRATA)."""
        return np.array([[0, -S3 / 2, S3 / 2, 0, 0, 0], [1, -0.5, -0.5, 0, 0, 0], [0, 0, 0, 1, 1, 1]])

    @cached_property
    def H_t(self) -> np.ndarray:
        """Torque map of Eq. (5.2), read off (5.12)-(5.14) (ERRATA)."""
        l = self.arm  # noqa: E741 - the arm length l of Table 5.2
        return np.array([[0, 0, 0, 0, S3 * l / 2, -S3 * l / 2], [0, 0, 0, -l, l / 2, l / 2], [l, l, l, 0, 0, 0]])

    @cached_property
    def _torque_map(self) -> np.ndarray:
        return np.linalg.solve(self.I, self.k_f * self.H_t - self.k_d * self.H_f)

    def rates(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dx/dt of Eq. (5.1)-(5.4) for states (..., 12) and inputs (..., 6), batched over leading axes."""
        v, w, eta = x[..., 0:3], x[..., 3:6], x[..., 6:9]
        phi, theta = eta[..., 0], eta[..., 1]
        grav = np.stack([np.sin(theta), -np.sin(phi) * np.cos(theta), -np.cos(phi) * np.cos(theta)], axis=-1)
        Sw = _last2(skew(np.moveaxis(w, -1, 0)))
        dv = self.gravity * grav - np.einsum("...ij,...j->...i", Sw, v) + (self.k_f / self.mass) * (u @ self.H_f.T)
        gyro = np.einsum("...ij,...j->...i", Sw, w @ self.I.T)
        dw = -gyro @ np.linalg.inv(self.I).T + u @ self._torque_map.T
        deta = np.einsum("...ij,...j->...i", _last2(euler_rates_matrix(phi, theta)), w)
        dlam = np.einsum("...ij,...j->...i", _last2(rotation(*np.moveaxis(eta, -1, 0))), v)
        return np.concatenate([dv, dw, deta, dlam], axis=-1)

    # --- classic feedback linearisation, Eq. (5.24)-(5.26) ---------------------------------------

    def phi_c(self, x: np.ndarray) -> np.ndarray:
        """[y, dy/dt], Eq. (5.45): ``[eta, lambda, Psi omega, R v]``, batched."""
        v, w, eta, lam = x[..., 0:3], x[..., 3:6], x[..., 6:9], x[..., 9:12]
        psi_m = _last2(euler_rates_matrix(eta[..., 0], eta[..., 1]))
        rot = _last2(rotation(*np.moveaxis(eta, -1, 0)))
        return np.concatenate(
            [eta, lam, np.einsum("...ij,...j->...i", psi_m, w), np.einsum("...ij,...j->...i", rot, v)], axis=-1
        )

    def decoupling(self, x: np.ndarray) -> np.ndarray:
        """M(x), Eq. (5.36), batched: (..., 6, 6)."""
        eta = x[..., 6:9]
        top = _last2(euler_rates_matrix(eta[..., 0], eta[..., 1])) @ self._torque_map
        bottom = _last2(rotation(*np.moveaxis(eta, -1, 0))) @ ((self.k_f / self.mass) * self.H_f)
        return np.concatenate([top, bottom], axis=-2)

    def drift2(self, x: np.ndarray) -> np.ndarray:
        """L_f^2 H: the part of d^2y/dt^2 without the input, batched."""
        w, eta = x[..., 3:6], x[..., 6:9]
        phi, theta = eta[..., 0], eta[..., 1]
        psi_m = _last2(euler_rates_matrix(phi, theta))
        deta = np.einsum("...ij,...j->...i", psi_m, w)
        sp, cp, tt, ct = np.sin(phi), np.cos(phi), np.tan(theta), np.cos(theta)
        z = np.zeros_like(sp)
        d_phi = _last2(np.array([[z, cp * tt, -sp * tt], [z, -sp, -cp], [z, cp / ct, -sp / ct]]))
        d_theta = _last2(np.array([[z, sp / ct**2, cp / ct**2], [z, z, z], [z, sp * tt / ct, cp * tt / ct]]))
        psi_dot = d_phi * deta[..., 0, None, None] + d_theta * deta[..., 1, None, None]
        Sw = _last2(skew(np.moveaxis(w, -1, 0)))
        w_free = -np.einsum("...ij,...j->...i", Sw, w @ self.I.T) @ np.linalg.inv(self.I).T
        att = np.einsum("...ij,...j->...i", psi_dot, w) + np.einsum("...ij,...j->...i", psi_m, w_free)
        pos = np.zeros_like(att)
        pos[..., 2] = -self.gravity
        return np.concatenate([att, pos], axis=-1)

    def check_state(self, x: np.ndarray) -> None:
        """Refuse states where Psi and M(x) are singular."""
        pitch = np.abs(np.real(x[..., 7]))
        if not np.all(pitch < np.pi / 2):
            raise ValueError(f"pitch {float(pitch.max()):.4g} rad: |pitch| must stay below pi/2 (Psi is singular)")

    def alpha_c(self, x: np.ndarray) -> np.ndarray:
        """alpha_c(x) = -M^{-1} L_f^2 H, Eq. (5.25)."""
        return -np.linalg.solve(self.decoupling(x), self.drift2(x)[..., None])[..., 0]

    # --- robust feedback linearisation at hover, Eq. (5.28)-(5.35) ----------------------------------

    @cached_property
    def hover_input(self) -> np.ndarray:
        """The trim input alpha_c(0): thrust balances gravity, the servos tilt against the drag torque."""
        return self.alpha_c(np.zeros(12))

    @cached_property
    def design(self) -> dict[str, np.ndarray]:
        """L, R, U of Eq. (5.32)-(5.34) and A_r, B_r, C_r in the state order of Eq. (5.46)."""
        zero = np.zeros(12)
        M0 = self.decoupling(zero)
        dalpha = complex_step_jacobian(self.alpha_c, zero)
        U = complex_step_jacobian(self.phi_c, zero)
        L = -M0 @ dalpha
        A_c = np.block([[np.zeros((6, 6)), np.eye(6)], [np.zeros((6, 12))]])
        B_c = np.vstack([np.zeros((6, 6)), np.eye(6)])
        U_inv = np.linalg.inv(U)
        A_r = U_inv @ (A_c @ U + B_c @ L)
        B_r = U_inv @ B_c @ M0
        # y = [eta, lambda] = the last six entries of x_r = [lambda', eta', eta, lambda].
        C_r = np.hstack([np.zeros((6, 6)), np.eye(6)])
        return {"L": L, "R": np.linalg.inv(M0), "U": U, "A_r": A_r, "B_r": B_r, "C_r": C_r, "M0": M0}

    def phi_r(self, x: np.ndarray) -> np.ndarray:
        """x_r = U^{-1} phi_c(x), Eq. (5.31), ordered as Eq. (5.46); batched."""
        return self.phi_c(x) @ np.linalg.inv(self.design["U"]).T

    def linearising_input(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """u = alpha(x) + beta(x) v, Eq. (5.28)-(5.30); batched over leading axes."""
        self.check_state(x)
        d = self.design
        rhs = -self.drift2(x) + self.phi_r(x) @ d["L"].T + v @ d["M0"].T
        return np.linalg.solve(self.decoupling(x), rhs[..., None])[..., 0]

    @cached_property
    def law(self) -> LawArrays:
        """The model and design for the compiled :meth:`phi_r` and :meth:`linearising_input` of the flight loop."""
        d = self.design
        return LawArrays(
            gravity=float(self.gravity),
            inertia=self.I,
            inertia_inv=np.linalg.inv(self.I),
            torque=self._torque_map,
            force=(self.k_f / self.mass) * self.H_f,
            L=d["L"],
            M0=d["M0"],
            U_inv=np.linalg.inv(d["U"]),
        )


@dataclass(frozen=True)
class Fleet:
    """The true tri-rotors of a swarm, each with its own parameters, under wind through a linear drag.

    The drag force in earth axes is ``-drag (R(eta) v_b - w)`` on the air-relative
    velocity, through the centre of gravity (no moment); ``drag = 0`` is the thesis's model.
    """

    uavs: tuple[TriRotor, ...]
    drag: float = 0.0  # [N s/m]

    @cached_property
    def arrays(self) -> FleetArrays:
        """The UAVs' parameters stacked for the compiled model (:mod:`platoon.vehicles.trirotor_kernel`)."""
        return FleetArrays(
            gravity=np.array([u.gravity for u in self.uavs], float),
            accel=np.array([u.k_f / u.mass for u in self.uavs]),
            inv_mass=np.array([1.0 / u.mass for u in self.uavs]),
            inertia=np.array([u.I for u in self.uavs]),
            inertia_inv=np.array([np.linalg.inv(u.I) for u in self.uavs]),
            torque=np.array([u._torque_map for u in self.uavs]),
            force=self.uavs[0].H_f,
            drag=float(self.drag),
        )

    def with_payload(self, mass: float) -> Fleet:
        """Every UAV ``mass`` [kg] heavier at its centre of gravity: its inertia about it stays."""
        return Fleet(tuple(replace(u, mass=u.mass + mass) for u in self.uavs), self.drag)

    def rates(self, x: np.ndarray, u: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """dx/dt of Eq. (5.1)-(5.4) plus the drag, for states (N, 12), inputs (N, 6) and the wind (3,) [m/s].

        Compiled (:func:`platoon.vehicles.trirotor_kernel.rates`): real states only.
        """
        return self.arrays.rates(np.asarray(x, float), np.asarray(u, float), np.asarray(wind, float))


def _last2(m: np.ndarray) -> np.ndarray:
    """(3, 3, ...) matrices built from broadcast entries, moved to (..., 3, 3)."""
    return np.moveaxis(np.asarray(m), (0, 1), (-2, -1))


def complex_step_jacobian(f, x0: np.ndarray, h: float = 1e-30) -> np.ndarray:
    """Jacobian of a real-analytic ``f`` at ``x0``: Im f(x0 + i h e_k) / h, exact to rounding."""
    cols = []
    for k in range(x0.size):
        dx = np.zeros(x0.size, complex)
        dx[k] = 1j * h
        cols.append(np.imag(f(x0 + dx)) / h)
    return np.array(cols).T


def actuators(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Motor speeds [rad/s] and servo angles [rad] from the inputs, Remark 5.2.1."""
    return (u[:3] ** 2 + u[3:] ** 2) ** 0.25, np.arctan2(u[:3], u[3:])


def rpm(omega: np.ndarray) -> np.ndarray:
    """rad/s to revolutions per minute."""
    return omega * 60.0 / (2 * np.pi)
