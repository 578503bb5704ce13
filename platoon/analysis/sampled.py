r"""Sampled-data stability of the communication loop: which beacon periods and delays the V2V loop survives.

Between packet arrivals each follower integrates its own loop continuously
while the neighbour states it uses are held (:mod:`platoon.apps.platoon.v2v`):

.. math:: \dot x = A_{own} x + A_{comm} z, \qquad \dot z = S z,

(:math:`z` also holds the senders' commands where a law reads them, never
moved on) with :math:`S = 0` (hold) or, with extrapolation, the per-vehicle chain
:math:`\dot p = v, \dot v = a, \dot a = 0` that moves a packet on by its age
(``p + v s + a s^2/2, v + a s, a``). Beacons leave at :math:`t_k = kT` with
:math:`x(t_k)` and arrive at :math:`t_k + \theta`, :math:`\theta = mT + r`,
:math:`0 \le r < T`; on arrival :math:`z = e^{S\theta} G x(t_{k-m})`. Over one
period the lifted state :math:`(x, z, x(t_{k-1}), \ldots, x(t_{k-m}))` maps
linearly, by the monodromy matrix :math:`M(T, \theta)`; the loop is stable iff
its spectral radius is below 1.

The analysis runs in deviations from the moving equilibrium, on the
followers only: a leader's input is its own, so its deviation (the rigid-body
drift of position and speed, marginal modes of the whole loop) is an
exogenous signal that the followers' stability does not depend on, and its
packets drop out. The controller states frozen by the linearisation
(the thesis's coupling weights) are not in the loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from platoon.analysis.linearise import LinearPlatoon

MAX_SLOTS = 40  # [-] packets in flight (delay / period) beyond which the lifted matrix is too large to solve
BISECTIONS = 40  # [-] halvings of the bracket of a boundary period (2^-40 of the grid's step)
STABLE_BELOW = 1.0  # [-] spectral radius of a stable monodromy matrix


@dataclass(frozen=True)
class FollowerLoop:
    """The followers' part of the linear loop, leaders' deviations zero.

    Attributes
    ----------
    A_own : (nx, nx) ndarray
        Followers' vehicle states (quantity-major ``[p, v, a]``) and kept controller states [1/s].
    A_comm : (nx, nz) ndarray
        On the followers' delivered states (and commands, where the law reads them) [1/s].
    G : (nz, nx) ndarray
        What a packet carries of the state.
    n_followers : int
    """

    A_own: np.ndarray
    A_comm: np.ndarray
    G: np.ndarray
    n_followers: int

    @classmethod
    def of(cls, lin: LinearPlatoon, followers: np.ndarray) -> FollowerLoop:
        """Restrict ``lin`` to ``followers`` (vehicle indices) and the kept controller states."""
        n = lin.n
        veh = np.concatenate([followers, n + followers, 2 * n + followers])
        idx = np.concatenate([veh, 3 * n + np.arange(lin.size - 3 * n)])
        sent = np.concatenate([veh, 3 * n + followers]) if lin.commands else veh
        return cls(
            lin.A_own[np.ix_(idx, idx)], lin.A_comm[np.ix_(idx, sent)], lin.G[np.ix_(sent, idx)], int(followers.size)
        )

    @property
    def A(self) -> np.ndarray:
        """The loop under ideal communication [1/s]."""
        return self.A_own + self.A_comm @ self.G

    def chain(self, extrapolate: bool) -> np.ndarray:
        """``S``: how a held packet moves between arrivals, (nz, nz) [1/s]; a command is held, never moved on."""
        m = self.n_followers
        S = np.zeros((self.G.shape[0], self.G.shape[0]))
        if extrapolate:
            S[:m, m : 2 * m] = np.eye(m)
            S[m : 2 * m, 2 * m :] = np.eye(m)
        return S


def monodromy(loop: FollowerLoop, period: float, delay: float, extrapolate: bool) -> np.ndarray:
    r"""The map of the lifted state over one beacon period (module docstring).

    Parameters
    ----------
    loop
        The followers' loop.
    period
        Beacon period T [s], positive.
    delay
        Delay :math:`\theta` [s], non-negative.
    extrapolate
        Whether receivers move packets on by their age.
    """
    nx, nz = loop.A_own.shape[0], loop.G.shape[0]
    m = int(np.floor(delay / period + 1e-12))
    r = delay - m * period
    if r < 1e-12 * period:
        r = 0.0
    S = loop.chain(extrapolate)
    flow = np.zeros((nx + nz, nx + nz))
    flow[:nx, :nx] = loop.A_own
    flow[:nx, nx:] = loop.A_comm
    flow[nx:, nx:] = S
    age = expm(S * delay)
    size = nx + nz + m * nz
    # Stage 1: sample x(t_k); the lifted state grows by one slot at the front of the queue.
    sample = np.zeros((size + nz, size))
    sample[: nx + nz, : nx + nz] = np.eye(nx + nz)
    sample[nx + nz : 2 * nz + nx, :nx] = loop.G  # the newest packet: the vehicle states (and commands)
    sample[2 * nz + nx :, nx + nz :] = np.eye(m * nz)
    big = size + nz
    arriving = nx + nz + m * nz  # slot of x(t_(k-m)) in the grown state

    def flow_for(dt: float) -> np.ndarray:
        out = np.eye(big)
        out[: nx + nz, : nx + nz] = expm(flow * dt)
        return out

    arrive = np.eye(big)
    arrive[nx : nx + nz, :] = 0.0
    arrive[nx : nx + nz, arriving : arriving + nz] = age
    steps = [arrive, flow_for(period)] if r == 0.0 else [flow_for(r), arrive, flow_for(period - r)]
    M = sample
    for stage in steps:
        M = stage @ M
    # Drop the oldest slot: it has arrived.
    return M[:size]


def spectral_radius(loop: FollowerLoop, period: float, delay: float, extrapolate: bool) -> float:
    """The monodromy matrix's spectral radius [-]: below 1 is stable; NaN where it is not computed: beyond
    :data:`MAX_SLOTS` packets in flight (the lifted state has ``MAX_SLOTS`` copies of the followers' states),
    or where the monodromy matrix overflows (a period or delay of 1e300 s)."""
    if delay / period > MAX_SLOTS:
        return float("nan")
    with np.errstate(over="ignore", invalid="ignore"):
        M = monodromy(loop, period, delay, extrapolate)
    if not np.isfinite(M).all():
        return float("nan")
    return float(np.abs(np.linalg.eigvals(M)).max(initial=0.0))


@dataclass(frozen=True)
class SampledMap:
    """Spectral radii over a grid of beacon periods and delays, and the boundary period per delay.

    Attributes
    ----------
    periods : (P,) ndarray
        Beacon periods [s].
    delays : (D,) ndarray
        Delays [s].
    radius : (D, P) ndarray
        Spectral radius of the monodromy matrix [-]; NaN where it was not computed (:data:`MAX_SLOTS`).
    boundary : (D,) ndarray
        The largest period below which every period is stable, to the bisection's accuracy [s]; NaN where the
        smallest period on the grid is already unstable, or where some period was not computed (then
        ``computed`` is False: an unknown radius is neither stable nor unstable), ``inf`` where the whole grid
        is stable.
    computed : (D,) ndarray of bool
        Whether every period of the grid was computed at that delay.
    extrapolate : bool
    continuous_stable : bool
        Whether the loop under ideal communication is stable.
    """

    periods: np.ndarray
    delays: np.ndarray
    radius: np.ndarray
    boundary: np.ndarray
    computed: np.ndarray
    extrapolate: bool
    continuous_stable: bool

    def as_dict(self) -> dict:
        def num(x: float) -> float | str | None:
            return None if np.isnan(x) else ("inf" if np.isinf(x) else float(x))

        return {
            "periods_s": self.periods.tolist(),
            "delays_s": self.delays.tolist(),
            "spectral_radius": [[num(r) for r in row] for row in self.radius],
            "boundary_period_s": [num(b) for b in self.boundary],
            "computed": self.computed.tolist(),
            "extrapolate": self.extrapolate,
            "continuous_stable": self.continuous_stable,
        }


def sampled_map(loop: FollowerLoop, periods: np.ndarray, delays: np.ndarray, extrapolate: bool) -> SampledMap:
    """The spectral radius over ``periods x delays`` [s] and, per delay, the boundary period by bisection."""
    periods = np.sort(np.asarray(periods, float))
    delays = np.asarray(delays, float)
    radius = np.array([[spectral_radius(loop, T, d, extrapolate) for T in periods] for d in delays])
    boundary = np.full(delays.size, np.inf)
    computed = ~np.isnan(radius).any(axis=1)
    for j, d in enumerate(delays):
        if not computed[j]:  # no claim on a grid with a gap: the unknown radius may be the unstable one
            boundary[j] = np.nan
            continue
        bad = np.flatnonzero(radius[j] >= STABLE_BELOW)
        if bad.size == 0:
            continue
        if bad[0] == 0:
            boundary[j] = np.nan
            continue
        lo, hi = periods[bad[0] - 1], periods[bad[0]]
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            if spectral_radius(loop, mid, d, extrapolate) < STABLE_BELOW:
                lo = mid
            else:
                hi = mid
        boundary[j] = lo
    continuous = bool(np.linalg.eigvals(loop.A).real.max(initial=-np.inf) < 0)
    return SampledMap(periods, delays, radius, boundary, computed, extrapolate, continuous)
