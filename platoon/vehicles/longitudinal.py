"""Nonlinear longitudinal vehicle model, Eq. (6.1), and its feedback linearisation, Eq. (6.2).

Every function works on all vehicles at once (arrays of shape (N,)).
Table 6.1 gives only mass and engine lag; the drag defaults below are
documented choices (ERRATA) that a scenario may override per vehicle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

AIR_DENSITY = 1.225  # [kg/m^3] sigma, sea level, 15 degC
FRONTAL_AREA = 2.2  # [m^2] phi_i, a mid-size car
DRAG_COEFFICIENT = 0.35  # [-] c_di
MECHANICAL_DRAG = 150.0  # [N] d_mi, rolling resistance and drivetrain losses


@dataclass(frozen=True)
class Fleet:
    """Physical parameters of N vehicles, one array entry per vehicle.

    Attributes
    ----------
    mass : (N,) ndarray
        m_i [kg].
    tau : (N,) ndarray
        Engine time constant tau_i [s].
    air_density : (N,) ndarray
        sigma [kg/m^3].
    frontal_area : (N,) ndarray
        phi_i [m^2].
    drag_coefficient : (N,) ndarray
        c_di [-].
    mechanical_drag : (N,) ndarray
        d_mi [N].
    force_min, force_max : (N,) ndarray
        Limits on the engine input b_i [N]; -inf / +inf when unlimited.
    """

    mass: np.ndarray
    tau: np.ndarray
    air_density: np.ndarray
    frontal_area: np.ndarray
    drag_coefficient: np.ndarray
    mechanical_drag: np.ndarray
    force_min: np.ndarray
    force_max: np.ndarray

    @classmethod
    def build(
        cls,
        mass: Sequence[float],
        tau: Sequence[float],
        *,
        air_density: Sequence[float] | float = AIR_DENSITY,
        frontal_area: Sequence[float] | float = FRONTAL_AREA,
        drag_coefficient: Sequence[float] | float = DRAG_COEFFICIENT,
        mechanical_drag: Sequence[float] | float = MECHANICAL_DRAG,
        force_min: Sequence[float] | float = -np.inf,
        force_max: Sequence[float] | float = np.inf,
    ) -> Fleet:
        """Broadcast scalars to every vehicle and check physical signs."""
        m = np.asarray(mass, dtype=float)
        n = m.size

        def arr(x: Sequence[float] | float) -> np.ndarray:
            return np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()

        fleet = cls(
            m,
            arr(tau),
            arr(air_density),
            arr(frontal_area),
            arr(drag_coefficient),
            arr(mechanical_drag),
            arr(force_min),
            arr(force_max),
        )
        for name in ("mass", "tau"):
            if np.any(getattr(fleet, name) <= 0):
                raise ValueError(f"{name} must be positive for every vehicle")
        return fleet

    @cached_property
    def aero(self) -> np.ndarray:
        """Aerodynamic factor sigma * phi_i * c_di [kg/m]."""
        return self.air_density * self.frontal_area * self.drag_coefficient

    @cached_property
    def coefficients(self) -> tuple[np.ndarray, ...]:
        """Per-vehicle constants of Eq. (6.1)-(6.2), computed once (the right-hand side runs millions of
        times): ``sigma phi c_d / 2m``, ``sigma phi c_d / m``, ``d_m / m``, ``1 / tau``, ``1 / (tau m)``,
        ``sigma phi c_d / 2``, ``tau sigma phi c_d``."""
        k = self.aero / self.mass
        return (
            0.5 * k,
            k,
            self.mechanical_drag / self.mass,
            1.0 / self.tau,
            1.0 / (self.tau * self.mass),
            0.5 * self.aero,
            self.tau * self.aero,
        )

    @cached_property
    def limited(self) -> bool:
        """Whether any vehicle has a finite engine-input limit."""
        return bool(np.isfinite(self.force_min).any() or np.isfinite(self.force_max).any())

    def drift(self, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        r"""f_i(v_i, a_i) of Eq. (6.1) [m/s^3].

        .. math::
            f_i = -\frac{1}{\tau_i}\Big(a_i + \frac{\sigma\phi_i c_{di}}{2 m_i} v_i^2
            + \frac{d_{mi}}{m_i}\Big) - \frac{\sigma\phi_i c_{di}}{m_i} v_i a_i
        """
        half_k, k, dm, inv_tau, _, _, _ = self.coefficients
        return -(a + half_k * v * v + dm) * inv_tau - k * v * a

    def jerk(self, v: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """da_i/dt = f_i(v_i, a_i) + g_i b_i, Eq. (6.1) [m/s^3], for engine input b_i [N]."""
        return self.drift(v, a) + b * self.coefficients[4]

    def linearising_input(self, u: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        r"""Engine input that makes :math:`\tau_i \dot a_i + a_i = u_i`, Eq. (6.2) [N].

        .. math::
            b_i = u_i m_i + \tfrac12 \sigma\phi_i c_{di} v_i^2 + d_{mi}
            + \tau_i \sigma\phi_i c_{di} v_i a_i

        The result is clipped to ``[force_min, force_max]``; inside the
        limits the linearisation is exact.
        """
        _, _, _, _, _, half_aero, tau_aero = self.coefficients
        b = u * self.mass + (half_aero * v + tau_aero * a) * v + self.mechanical_drag
        return np.clip(b, self.force_min, self.force_max) if self.limited else b


@dataclass(frozen=True)
class CommandLimits:
    r"""Every vehicle's limits on its commanded acceleration, enforced on every backend.

    Under Eq. (6.2) the vehicle obeys :math:`\tau_i \dot a_i + a_i = u_i`, so
    clipping :math:`u_i` to :math:`[-b_i, a_i^{max}]` bounds the acceleration it
    settles to and clipping :math:`|u_i - a_i| \le \tau_i j_i` bounds its jerk.
    Inside the limits the command passes unchanged.

    Attributes
    ----------
    min_accel, max_accel : (n,) ndarray
        Largest deceleration (negative) and acceleration [m/s^2].
    jerk_band : (n,) ndarray
        ``tau_i j_i``: the largest ``|u_i - a_i|`` [m/s^2].
    """

    min_accel: np.ndarray
    max_accel: np.ndarray
    jerk_band: np.ndarray

    @classmethod
    def build(
        cls, max_accel: Sequence[float], max_brake: Sequence[float], max_jerk: Sequence[float], tau: np.ndarray
    ) -> CommandLimits:
        """Limits from each vehicle's largest acceleration, deceleration [m/s^2], jerk [m/s^3] and lag [s]."""
        return cls(-np.asarray(max_brake, float), np.asarray(max_accel, float), tau * np.asarray(max_jerk, float))

    def apply(self, u: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The commands ``u`` [m/s^2] within the limits, at accelerations ``a`` [m/s^2]."""
        u = np.clip(u, self.min_accel, self.max_accel)
        return np.clip(u, a - self.jerk_band, a + self.jerk_band)
