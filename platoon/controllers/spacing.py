"""Spacing policies: where each follower should be relative to its leader.

Follower ``i`` aims at the position ``p_0 + d_i`` with ``d_i < 0`` (ERRATA:
followers behind the leader), the position component of the formation vector
d_i of Sec. 6.2.3. Every policy is affine in the follower's own, locally
measured speed, ``d_i(v_i) = d_i(0) + s_i v_i``: the controllers rely on that
form (:func:`platoon.controllers.hu2020.projection`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class Layout:
    """What a policy knows of the followers, one entry each, in follower order.

    Attributes
    ----------
    rank : (N,) ndarray
        Place in the platoon, 1 right behind the leader (float).
    ahead : (N,) ndarray
        Position among the followers of the vehicle ahead; -1 when it is the leader.
    ahead_length : (N,) ndarray
        Length of the vehicle ahead [m].
    standstill, headway : (N,) ndarray
        Each follower's own standstill gap [m] and time headway [s].
    """

    rank: np.ndarray
    ahead: np.ndarray
    ahead_length: np.ndarray
    standstill: np.ndarray
    headway: np.ndarray


class SpacingPolicy(Protocol):
    """Position offsets of the followers, affine in each follower's own speed."""

    def offsets(self, v: np.ndarray) -> np.ndarray:
        """Desired position relative to the leader [m] of every follower at its own speed ``v`` [m/s], (..., N)."""
        ...

    def speed_sensitivity(self) -> np.ndarray:
        """d(offset)/d(v) [s] of every follower, (N,); zero for a constant spacing."""
        ...

    def front_gap(self, v: np.ndarray) -> np.ndarray:
        """Desired front-to-front distance to the vehicle ahead [m] at the follower's speed ``v``, (..., N)."""
        ...


@dataclass(frozen=True)
class ConstantSpacing:
    """The thesis's policy: ``d_k = -k d_r`` (Sec. 6.2.3), front to front, whatever the lengths.

    Attributes
    ----------
    d_r : float
        Front-to-front distance between consecutive vehicles [m].
    rank : (N,) ndarray
    """

    d_r: float
    rank: np.ndarray

    def offsets(self, v: np.ndarray) -> np.ndarray:
        return -self.rank * self.d_r

    def speed_sensitivity(self) -> np.ndarray:
        return np.zeros_like(self.rank, dtype=float)

    def front_gap(self, v: np.ndarray) -> np.ndarray:
        return np.full(np.shape(v), self.d_r)


@dataclass(frozen=True)
class TimeHeadway:
    """Constant time headway: ``d_k = -k (d_r + h v_k)``, with the follower's own speed.

    In steady state every vehicle drives at the leader's speed ``v`` and
    consecutive vehicles are ``d_r + h v`` apart (front to front).

    Attributes
    ----------
    d_r : float
        Standstill front-to-front distance [m].
    headway : float
        Time headway h [s].
    rank : (N,) ndarray
    """

    d_r: float
    headway: float
    rank: np.ndarray

    def offsets(self, v: np.ndarray) -> np.ndarray:
        return -self.rank * (self.d_r + self.headway * v)

    def speed_sensitivity(self) -> np.ndarray:
        return -self.rank * self.headway

    def front_gap(self, v: np.ndarray) -> np.ndarray:
        return self.d_r + self.headway * v


@dataclass(frozen=True)
class VehicleSpacing:
    """Each vehicle's own bumper gap: ``s0_i + h_i v_i`` behind the vehicle ahead, whatever its length.

    Follower ``i`` behind vehicle ``j`` aims ``L_j + s0_i + h_i v_i`` front to
    front, so that a car behind a 12 m truck keeps its own gap rather than
    a distance sized for the truck. Summed along the platoon with the
    follower's own speed (as :class:`TimeHeadway` does),
    ``d_i = -sum_k (L_(k-1) + s0_k) - (sum_k h_k) v_i`` over the vehicles
    ``k`` from the first follower to ``i``.

    Attributes
    ----------
    base, slope : (N,) ndarray
        ``sum_k (L_(k-1) + s0_k)`` [m] and ``sum_k h_k`` [s].
    own : (N,) ndarray
        ``L_(i-1) + s0_i`` [m].
    headway : (N,) ndarray
        ``h_i`` [s].
    """

    base: np.ndarray
    slope: np.ndarray
    own: np.ndarray
    headway: np.ndarray

    @classmethod
    def of(cls, layout: Layout) -> VehicleSpacing:
        own = layout.ahead_length + layout.standstill
        base, slope = np.zeros_like(own), np.zeros_like(own)
        for i in np.argsort(layout.rank, kind="stable"):
            j = layout.ahead[i]
            base[i] = own[i] + (base[j] if j >= 0 else 0.0)
            slope[i] = layout.headway[i] + (slope[j] if j >= 0 else 0.0)
        return cls(base, slope, own, layout.headway.copy())

    def offsets(self, v: np.ndarray) -> np.ndarray:
        return -self.base - self.slope * v

    def speed_sensitivity(self) -> np.ndarray:
        return -self.slope

    def front_gap(self, v: np.ndarray) -> np.ndarray:
        return self.own + self.headway * v


SPACING_POLICIES: dict[str, Callable[[Any, Layout], SpacingPolicy]] = {}


def register_spacing_policy(name: str, factory: Callable[[Any, Layout], SpacingPolicy]) -> None:
    """Add a policy ``factory(spacing_spec, layout)``; a name can be registered once."""
    if name in SPACING_POLICIES:
        raise ValueError(f"spacing policy {name!r} is already registered")
    SPACING_POLICIES[name] = factory


register_spacing_policy("constant", lambda spec, layout: ConstantSpacing(spec.d_r, layout.rank))
register_spacing_policy("headway", lambda spec, layout: TimeHeadway(spec.d_r, spec.headway, layout.rank))
register_spacing_policy("vehicle", lambda spec, layout: VehicleSpacing.of(layout))
