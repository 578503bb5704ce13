r"""Local fallback: constant-time-headway adaptive cruise control on the vehicle's own sensors.

A follower that has lost every communication path to the leader cannot run
its cooperative law meaningfully; it drives on its own radar gap and speed
until a path comes back.

.. math:: u = k_s (s - s^*) + k_v (v_{ahead} - v - \dot s^*), \quad u \in [-b_{max}, a_{max}]

towards a desired bumper gap :math:`s^*`, at rest :math:`s_0 + h v`. With the
engine lag of Eq. (6.3) the gap to a predecessor that changes speed obeys

.. math:: G(s) = \frac{k_v s + k_s}{\tau s^3 + s^2 + (k_v + k_s h) s + k_s},

and the string of ACC vehicles does not amplify a disturbance when
:math:`|G(j\omega)| \le 1` for every :math:`\omega` (:func:`string_stable_headway`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HEADWAY_MARGIN = 0.1  # [s] added to the smallest string-stable headway where a vehicle's lag demands more


def string_stable_headway(tau: np.ndarray, k_gap: float, k_speed: float, at_least: float) -> np.ndarray:
    r"""The smallest time headway, from ``at_least`` on, that keeps a string of ACC vehicles stable [s].

    :math:`|G(j\omega)|^2 \le 1` for every :math:`\omega` is
    :math:`A + B x + \tau^2 x^2 \ge 0` for every :math:`x = \omega^2 \ge 0`, with
    :math:`c = k_v + k_s h`, :math:`A = c^2 - k_v^2 - 2 k_s`, :math:`B = 1 - 2 \tau c`:
    :math:`A \ge 0` (:math:`h \ge h_A`) and either :math:`B \ge 0` (:math:`h \le h_C`)
    or :math:`B^2 \le 4 \tau^2 A` (:math:`h \ge h_B = 2\tau + (1 - 2\tau k_v)^2 / (4 \tau k_s)`).
    Where ``at_least`` lies outside that set the headway is raised to its edge
    plus :data:`HEADWAY_MARGIN`.

    Parameters
    ----------
    tau
        Engine lags [s].
    k_gap, k_speed
        k_s [1/s^2] and k_v [1/s].
    at_least
        The headway asked for [s].
    """
    tau = np.asarray(tau, dtype=float)
    h_a = (-k_speed + np.sqrt(k_speed**2 + 2 * k_gap)) / k_gap
    h_b = 2 * tau + (1 - 2 * tau * k_speed) ** 2 / (4 * tau * k_gap)
    h_c = (1 / (2 * tau) - k_speed) / k_gap
    h = np.maximum(at_least, h_a)
    stable = (h <= h_c) | (h >= h_b)
    return np.where(stable, h, np.maximum(h_b + HEADWAY_MARGIN, at_least))


@dataclass(frozen=True)
class HeadwayACC:
    """Constant-time-headway ACC, one headway per vehicle (module docstring).

    Attributes
    ----------
    headway : (n,) ndarray
        h [s], each vehicle's (:func:`string_stable_headway`).
    standstill : float
        s_0 [m], bumper to bumper.
    k_gap : float
        k_s [1/s^2].
    k_speed : float
        k_v [1/s].
    max_accel, max_brake : float
        Limits of the command [m/s^2].
    """

    headway: np.ndarray
    standstill: float
    k_gap: float
    k_speed: float
    max_accel: float
    max_brake: float

    def equilibrium_gap(self, v: np.ndarray) -> np.ndarray:
        """The bumper gap the ACC settles to at speed ``v`` [m/s]: ``s_0 + h v`` [m]."""
        return self.standstill + self.headway * v

    def command(
        self, gap: np.ndarray, v: np.ndarray, v_ahead: np.ndarray, desired: np.ndarray, desired_rate: np.ndarray
    ) -> np.ndarray:
        """Commanded acceleration [m/s^2] towards the bumper gap ``desired`` [m], which changes at
        ``desired_rate`` [m/s], from radar gaps [m], own speeds and speeds ahead [m/s]."""
        u = self.k_gap * (gap - desired) + self.k_speed * (v_ahead - v - desired_rate)
        return np.clip(u, -self.max_brake, self.max_accel)
