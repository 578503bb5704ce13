r"""The distributed adaptive platoon protocol of Theorem 6.3.1, Eq. (6.6)-(6.7).

Followers are linearised by Eq. (6.2) to ``tau_i a_i' + a_i = u_i``, Eq. (6.3),
i.e. ``x_i' = A_i x_i + B_i u_i`` with ``x_i = [p_i, v_i, a_i]``, Eq. (6.4).
The protocol uses only the leader's model (tau_0) and the bounds of the
followers' lags:

.. math::
    u_i = B_0^T \xi_i x_i + \varphi K e_i, \qquad
    \dot\xi_i = \rho\, x_i^T B_0 K e_i, \qquad
    e_i = \sum_{j=0}^N \alpha_{ij}\big((x_i - d_i) - (x_j - d_j)\big)
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from pydantic import Field

from platoon.controllers.contract import ControllerParams
from platoon.controllers.neighbours import LinearProjection, NeighbourView
from platoon.core.adaptive import heterogeneity_weight_rate
from platoon.core.design import lqr_gain
from platoon.core.graph import CommGraph
from platoon.errors import DesignError, DesignWarning

if TYPE_CHECKING:
    from platoon.apps.platoon.assembly import PlatoonProblem

LAW = "hu2020-adaptive"
DENSE_EIG_MAX_STATES = 1500  # [-] above this, sparse eigensolvers estimate the spectrum
SCALING_ITERATIONS = 50  # [-] power iterations for the scaling of the pole bound (closed_loop_bound)


class Hu2020Params(ControllerParams):
    """Parameters of Theorem 6.3.1."""

    law: Literal["hu2020-adaptive"] = LAW
    gamma: float = Field(100.0, gt=0, description="ARE weight, Q = gamma I in Eq. (6.7) [-]")
    phi: float = Field(10.0, gt=0, description="coupling gain varphi [-]")
    phi_below_bound: Literal["error", "warn"] = Field(
        "error", description="what to do when phi < 1/(2 delta lambda_min)"
    )


def linearised_model(tau: float) -> tuple[np.ndarray, np.ndarray]:
    """``A_i, B_i`` of Eq. (6.4) for engine lag ``tau`` [s]."""
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / tau]])
    B = np.array([[0.0], [0.0], [1.0 / tau]])
    return A, B


@dataclass(frozen=True)
class PlatoonGains:
    """Designed parameters of Theorem 6.3.1.

    Attributes
    ----------
    tau0 : float
        Leader's engine lag [s], the model the gains are designed on.
    gamma : float
        ARE weight, Q = gamma I_3 in Eq. (6.7).
    phi : float
        Coupling gain varphi.
    K : (3,) ndarray
        K = -B_0^T P, Eq. (6.7), in [1/m, s/m, s^2/m] scaled by tau0.
    P : (3, 3) ndarray
        Solution of Eq. (6.7).
    rho : float
        tau0 / min tau_i, the adaptation rate.
    delta : float
        tau0 / max tau_i.
    lambda_min : float
        Smallest real part of an eigenvalue of L + G over the graphs checked.
    phi_min : float
        Theorem 6.3.1's bound 1 / (2 delta lambda_min).
    """

    tau0: float
    gamma: float
    phi: float
    K: np.ndarray
    P: np.ndarray
    rho: float
    delta: float
    lambda_min: float
    phi_min: float

    def as_dict(self) -> dict:
        """JSON-ready view (what ``platoon gains`` prints)."""
        return {
            "tau0_s": self.tau0,
            "gamma": self.gamma,
            "phi": self.phi,
            "phi_min": self.phi_min,
            "rho": self.rho,
            "delta": self.delta,
            "lambda_min": self.lambda_min,
            "P": self.P.tolist(),
            "K": self.K.tolist(),
        }


def min_real_eigenvalue(l1: sp.csr_array, acyclic: bool) -> float:
    """Smallest real part of an eigenvalue of ``L + G`` (its diagonal when triangular)."""
    if acyclic:
        return float(l1.diagonal().min())
    n = l1.shape[0]
    if n <= DENSE_EIG_MAX_STATES:
        return float(np.linalg.eigvals(l1.toarray()).real.min())
    vals = spla.eigs(l1.astype(float), k=1, which="SR", return_eigenvectors=False)
    return float(vals.real.min())


def design_gains(
    tau0: float,
    follower_taus: Sequence[float],
    gamma: float,
    phi: float,
    graphs: Sequence[CommGraph],
    leader: str,
    *,
    on_phi_below_bound: str = "error",
) -> PlatoonGains:
    """Design K, P, rho, delta and check phi against Theorem 6.3.1.

    Parameters
    ----------
    tau0
        Leader's engine lag [s].
    follower_taus
        Followers' engine lags [s].
    gamma
        Positive ARE weight of Eq. (6.7).
    phi
        Coupling gain varphi.
    graphs
        Every communication graph the run will use; those in which every
        follower can reach the leader enter the bound on phi. The theorem
        assumes bidirectional links among followers (real eigenvalues); for
        directed graphs the smallest real part is used.
    leader
        The leader's id.
    on_phi_below_bound
        ``"error"`` raises :class:`DesignError`, ``"warn"`` emits a
        :class:`DesignWarning` and goes on.
    """
    if gamma <= 0:
        raise DesignError(f"controller.gamma must be positive, got {gamma}")
    A0, B0 = linearised_model(tau0)
    try:
        K, P = lqr_gain(A0, B0, gamma * np.eye(3), np.eye(1))
    except DesignError as exc:
        # The ARE's own words name no field: these two are all Eq. (6.7) is made of.
        raise DesignError(
            f"{exc} (Eq. (6.7) with controller.gamma = {gamma:g}, the leader's tau0 = {tau0:g} s)"
        ) from exc
    taus = np.asarray(follower_taus, dtype=float)
    rho = tau0 / taus.min()
    delta = tau0 / taus.max()
    lams = []
    for g in graphs:
        if not g.has_spanning_tree(leader):
            continue
        l1, _, followers = g.partition([leader])
        lams.append(min_real_eigenvalue(l1, g.is_acyclic_among(followers)))
    if not lams:
        raise DesignError("no communication graph of the run has a spanning tree rooted at the leader")
    lam_min = min(lams)
    phi_min = 1.0 / (2.0 * delta * lam_min)
    if phi < phi_min:
        msg = (
            f"controller.phi = {phi:g} is below Theorem 6.3.1's bound 1/(2 delta lambda_min) = "
            f"{phi_min:.4g} (delta = {delta:.4g}, lambda_min = {lam_min:.4g})"
        )
        if on_phi_below_bound == "error":
            raise DesignError(msg)
        warnings.warn(msg, DesignWarning, stacklevel=2)
    return PlatoonGains(float(tau0), float(gamma), float(phi), K.ravel(), P, float(rho), float(delta), lam_min, phi_min)


def projection(K: np.ndarray, offsets0: np.ndarray, slope: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Constants of ``K (x_i - d_i)`` for a spacing policy affine in the own speed.

    With ``d_i = [o_i + s_i v_i, 0, 0]``,
    ``K (x_i - d_i) = K_1 p_i + (K_2 - K_1 s_i) v_i + K_3 a_i - K_1 o_i``.

    Returns
    -------
    speed_gain : (N,) ndarray
        ``K_2 - K_1 s_i``.
    bias : (N,) ndarray
        ``-K_1 o_i``.
    """
    return K[1] - K[0] * slope, -K[0] * offsets0


@dataclass(frozen=True)
class FollowerGains:
    """Theorem 6.3.1's parameters laid out per follower, for every platoon at once.

    Each follower uses the design of its own platoon (its leader's tau0).

    Attributes
    ----------
    K : (N, 3) ndarray
        Each follower's K = -B_0^T P.
    k_v, bias : (N,) ndarray
        The speed coefficient and constant of ``K (x_i - d_i)`` for the
        spacing policy (:func:`projection`).
    inv_tau0 : (N,) ndarray
        1 / tau0 of the follower's leader [1/s].
    rho : (N,) ndarray
        Adaptation rate of the follower's platoon.
    phi : float
        Coupling gain varphi.
    root_k : (R, 3) ndarray
        K of each platoon, in leader order, to project the leaders' states.
    """

    K: np.ndarray
    k_v: np.ndarray
    bias: np.ndarray
    inv_tau0: np.ndarray
    rho: np.ndarray
    phi: float
    root_k: np.ndarray

    @classmethod
    def stack(
        cls, designs: list[PlatoonGains], platoon_of: np.ndarray, offsets0: np.ndarray, slope: np.ndarray
    ) -> FollowerGains:
        """Lay out one design per platoon over the followers (``platoon_of`` indexes ``designs``)."""
        K = np.array([designs[k].K for k in platoon_of]).reshape(-1, 3)
        k_v, bias = projection(K.T, offsets0, slope)
        return cls(
            K,
            k_v,
            bias,
            np.array([1.0 / designs[k].tau0 for k in platoon_of]),
            np.array([designs[k].rho for k in platoon_of]),
            designs[0].phi,
            np.array([d.K for d in designs]),
        )


def adaptive_input(a_f: np.ndarray, k_e: np.ndarray, g: FollowerGains, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (6.6) given the feedback ``K e_i`` of each follower's neighbourhood error.

    Returns the commanded accelerations ``u`` [m/s^2] and the rates of the
    coupling weights ``xi'`` [1/s].
    """
    a_b0 = a_f * g.inv_tau0  # B_0^T x_i
    u = xi * a_b0
    u += g.phi * k_e
    return u, heterogeneity_weight_rate(a_b0, k_e, g.rho)


def closed_loop_poles(
    taus: np.ndarray,
    root_taus: np.ndarray,
    g: FollowerGains,
    graph: CommGraph,
    roots: list[str],
    xi: np.ndarray,
    speed_sensitivity: np.ndarray,
) -> np.ndarray:
    """Eigenvalues of the platoons linearised with frozen coupling weights [rad/s].

    The follower block of the closed loop has diagonal blocks
    ``A_i + B_i [0, 0, xi_i / tau0] + phi (L+G)_ii B_i K T_i`` and
    off-diagonal blocks ``phi (L+G)_ij B_i K T_j``, with ``T_j`` the
    spacing policy's dependence of ``x_j - d_j`` on ``v_j``. When the
    followers' graph has no cycle it is block-triangular and the spectrum is
    that of the diagonal blocks, computed for all vehicles at once. The
    leaders' ``A_0`` poles are included.
    """
    l1, _, followers = graph.partition(roots)
    n = len(followers)
    T = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    T[:, 0, 1] = -speed_sensitivity
    KT = np.einsum("nk,nkj->nj", g.K, T)  # (n, 3): K T_j

    def diag_blocks(diag: np.ndarray) -> np.ndarray:
        blocks = np.zeros((n, 3, 3))
        blocks[:, 0, 1] = 1.0
        blocks[:, 1, 2] = 1.0
        blocks[:, 2, 2] = -1.0 / taus + xi * g.inv_tau0 / taus
        blocks[:, 2, :] += (g.phi * diag / taus)[:, None] * KT
        return blocks

    root_poles = np.concatenate([np.linalg.eigvals(linearised_model(tr)[0]) for tr in np.unique(root_taus)])
    diag = l1.diagonal()
    if graph.is_acyclic_among(followers):
        poles = np.linalg.eigvals(diag_blocks(diag)).ravel()
        return np.concatenate([root_poles, poles])
    coo = l1.tocoo()
    off = coo.row != coo.col
    rows, cols, vals = coo.row[off], coo.col[off], coo.data[off]
    # Off-diagonal coupling enters only the acceleration row of block i.
    r_idx = np.repeat(3 * rows + 2, 3)
    c_idx = (3 * cols[:, None] + np.arange(3)[None, :]).ravel()
    data = ((g.phi * vals / taus[rows])[:, None] * KT[cols]).ravel()
    blocks = diag_blocks(diag)
    bi = np.repeat(np.arange(n), 9)
    br = 3 * bi + np.tile(np.repeat(np.arange(3), 3), n)
    bc = 3 * bi + np.tile(np.arange(3), 3 * n)
    A = sp.csr_array(
        (np.concatenate([blocks.ravel(), data]), (np.concatenate([br, r_idx]), np.concatenate([bc, c_idx]))),
        shape=(3 * n, 3 * n),
    )
    if 3 * n <= DENSE_EIG_MAX_STATES:
        poles = np.linalg.eigvals(A.toarray())
    else:
        poles = spla.eigs(A, k=min(16, 3 * n - 2), which="LM", return_eigenvectors=False)
    return np.concatenate([root_poles, poles])


@dataclass(frozen=True)
class ClosedLoopBound:
    r"""A Gershgorin bound on the poles of :func:`closed_loop_poles` under one graph, at any coupling weights.

    Only the acceleration row of follower ``i`` depends on its weight, through
    its diagonal entry ``c_i = (-1 + xi_i / tau0 + phi (L+G)_ii K_3) / tau_i``
    [1/s] (Eq. (6.3), (6.6)); everything else is fixed by the graph. Under
    a diagonal similarity of every follower's ``[p, v, a]``
    (:func:`closed_loop_bound`) each eigenvalue lies in a disc centred on
    some ``c_i`` of radius ``r_i``, or on 0 of radius at most ``floor`` (the
    position and speed rows), or is a leader's (``0`` or ``-1/tau0``), so that

    .. math::
        |\lambda| \le \max\big(\mathrm{floor},\ \max_i |c_i(\xi_i)| + r_i\big)

    for every pole in the left half-plane, where a step can keep it stable
    (:meth:`reach`: a disc centred right of the axis reaches less).

    As in :func:`closed_loop_poles` the weights are frozen: their own rates
    (Eq. (6.6), bilinear in ``a_i`` and ``K e_i``) are not in the matrix.

    Attributes
    ----------
    base : (N,) ndarray
        ``c_i`` at ``xi_i = 0`` [1/s].
    slope : (N,) ndarray
        ``dc_i / dxi_i = 1 / (tau0 tau_i)`` [1/s].
    radius : (N,) ndarray
        ``r_i`` [1/s].
    floor : float
        The position and speed rows' discs and the leaders' ``1 / tau0`` [1/s].
    """

    base: np.ndarray
    slope: np.ndarray
    radius: np.ndarray
    floor: float

    @cached_property
    def rows(self) -> np.ndarray:
        """``base``, ``slope`` and ``radius`` stacked (3, N), as the compiled kernel reads them."""
        return np.vstack([self.base, self.slope, self.radius])

    def reach(self, xi: np.ndarray) -> np.ndarray:
        """Each follower's disc's farthest point from the origin in the closed left half-plane at weights ``xi``
        [rad/s], (N,).

        A pole in the right half-plane grows at any step (weights wound up that far make the loop itself
        unstable), so a disc centred there counts only with what it reaches across the imaginary axis.
        """
        c = self.slope * xi
        c += self.base
        return np.where(c <= 0, self.radius - c, np.sqrt(np.maximum(self.radius**2 - c**2, 0.0)))

    def __call__(self, xi: np.ndarray) -> float:
        """The bound on every stable closed-loop pole's magnitude at weights ``xi`` [rad/s]."""
        c = self.slope * xi
        c += self.base
        # Every step asks: with every disc centred left of the axis (always, but for wound-up weights) the
        # farthest point is radius - c, in two array operations.
        if c.max(initial=-np.inf) <= 0:
            c -= self.radius
            return max(self.floor, -float(c.min(initial=0.0)))
        return max(self.floor, float(self.reach(xi).max(initial=0.0)))

    def explain(self, xi: np.ndarray, followers: Sequence[str]) -> str:
        """Which follower's weight sets the bound, in words."""
        reach = self.reach(xi)
        k = int(np.argmax(reach))
        return (
            f"the coupling weight of {followers[k]}, xi = {xi[k]:.4g} (Eq. (6.6)), bounds its closed-loop poles "
            f"by {reach[k]:.4g} rad/s (Gershgorin)"
        )


def closed_loop_bound(
    taus: np.ndarray,
    root_taus: np.ndarray,
    g: FollowerGains,
    graph: CommGraph,
    roots: list[str],
    xi_ref: np.ndarray,
    speed_sensitivity: np.ndarray,
) -> ClosedLoopBound:
    """:class:`ClosedLoopBound` of the matrix :func:`closed_loop_poles` solves, without solving it.

    The acceleration row of follower ``i`` holds ``phi (L+G)_ij K T_j / tau_i``
    against ``[p_j, v_j, a_j]``, the diagonal block's included. When the
    followers' graph has no cycle the matrix is block-triangular and its
    poles are those of the diagonal blocks, so only a cyclic graph's
    off-diagonal blocks enter. The similarity is ``diag(x)`` for a positive
    ``x``: then ``|lambda| <= max_r (|M| x)_r / x_r`` for the entrywise
    magnitudes ``|M|`` (Collatz-Wielandt), which is tightest at the Perron
    vector of ``|M|``. ``x`` is its power iteration at the weights
    ``xi_ref``, from ``(1, s, s^2)`` per follower with
    ``s = sqrt|c2| + cbrt|c1|`` of its own position and speed entries: a
    bound at any positive ``x``, within a few per cent of the Perron root after
    :data:`SCALING_ITERATIONS` sparse products. O(N + E) each, once per graph.
    """
    l1, _, followers = graph.partition(roots)
    n = taus.size
    KT = np.column_stack([g.K[:, 0], g.K[:, 1] - g.K[:, 0] * speed_sensitivity, g.K[:, 2]])  # K T_j, (N, 3)
    diag = l1.diagonal()
    own = (g.phi * diag / taus)[:, None] * KT
    base = own[:, 2] - 1.0 / taus
    slope = g.inv_tau0 / taus
    i = np.arange(n)
    # |M| without the acceleration rows' diagonal, the one entry the weights move.
    rows = [3 * i, 3 * i + 1, 3 * i + 2, 3 * i + 2]
    cols = [3 * i + 1, 3 * i + 2, 3 * i, 3 * i + 1]
    vals = [np.ones(n), np.ones(n), np.abs(own[:, 0]), np.abs(own[:, 1])]
    if not graph.is_acyclic_among(followers):
        coo = l1.tocoo()
        off = coo.row != coo.col
        r, c, v = coo.row[off], coo.col[off], coo.data[off]
        rows.append(np.repeat(3 * r + 2, 3))
        cols.append((3 * c[:, None] + np.arange(3)).ravel())
        vals.append(np.abs((g.phi * v / taus[r])[:, None] * KT[c]).ravel())
    m_off = sp.csr_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * n, 3 * n))
    m_diag = np.zeros(3 * n)
    m_diag[2::3] = np.abs(base + slope * xi_ref)
    s = max(1.0, float(np.max(np.sqrt(np.abs(own[:, 1])) + np.cbrt(np.abs(own[:, 0])), initial=0.0)))
    x = np.tile([1.0, s, s * s], n)
    best, best_x = np.inf, x
    for _ in range(SCALING_ITERATIONS):
        mx = m_off @ x + m_diag * x
        worst = float(np.max(mx / x, initial=0.0))
        if worst < best:
            best, best_x = worst, x
        # A shift keeps every entry positive (|M| x >= 0), which any scaling needs.
        x = mx + x
        x /= x.max()
    ratio = (m_off @ best_x) / best_x
    return ClosedLoopBound(
        base,
        slope,
        ratio[2::3],
        max(
            float(np.max(1.0 / root_taus)),
            float(np.max(ratio[0::3], initial=0.0)),
            float(np.max(ratio[1::3], initial=0.0)),
        ),
    )


@dataclass(frozen=True)
class AdaptiveLawArrays:
    """Eq. (6.6) as flat arrays, what the compiled kernel (:mod:`platoon.apps.platoon.kernel`) evaluates.

    Attributes
    ----------
    projection : (4, n) ndarray
        ``k_p, k_v, k_a, b`` of every vehicle: ``s_j = K (x_j - d_j)`` (:class:`LinearProjection`).
    inv_tau0, rho : (N,) ndarray
        Per follower, 1 / tau0 of its leader [1/s] and its platoon's adaptation rate.
    phi : float
        Coupling gain varphi.
    """

    projection: np.ndarray
    inv_tau0: np.ndarray
    rho: np.ndarray
    phi: float


@dataclass(frozen=True)
class Hu2020Controller:
    """Theorem 6.3.1's protocol designed for one run: Eq. (6.6) on what each follower's view delivers.

    Attributes
    ----------
    designs : list of PlatoonGains
        One design per platoon, in platoon order.
    gains : FollowerGains
        The designs laid out per follower, the spacing policy folded in.
    projection : LinearProjection
        ``K (x_j - d_j)`` of every vehicle, what the view's disagreement takes.
    followers : (N,) ndarray
        Vehicle indices of the followers.
    xi0 : float
        xi_i(0) [-].
    taus, root_taus, speed_sensitivity : ndarray
        The followers' and leaders' lags [s] and the policy's d(offset)/dv, for the poles.
    leader_ids : list of str
    """

    designs: list[PlatoonGains]
    gains: FollowerGains
    projection: LinearProjection
    followers: np.ndarray
    xi0: float
    taus: np.ndarray
    root_taus: np.ndarray
    speed_sensitivity: np.ndarray
    leader_ids: list[str]

    state_size = 1
    panels = (("xi", "coupling_weights.png", "xi [-]", "Coupling weights xi_i, Eq. (6.6)"),)

    def initial_state(self) -> np.ndarray:
        return np.full(self.followers.size, self.xi0)

    def law(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, state: np.ndarray, view: NeighbourView
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (6.6): ``u_i = B_0^T xi_i x_i + phi K e_i``, ``xi_i' = rho x_i^T B_0 K e_i``."""
        # K e_i is the disagreement of the projected states K (x_j - d_j): the protocol is linear in e_i.
        k_e = view.disagreement(t, self.projection, p, v, a)
        return adaptive_input(a[self.followers], k_e, self.gains, state)

    def compiled_law(self) -> AdaptiveLawArrays:
        """The law for the compiled kernel, which evaluates :meth:`law` to rounding."""
        g = self.gains
        return AdaptiveLawArrays(self.projection.per_vehicle, g.inv_tau0, g.rho, g.phi)

    def design_summary(self) -> list[dict]:
        return [d.as_dict() for d in self.designs]

    def columns(self, state: np.ndarray) -> dict[str, np.ndarray]:
        return {"xi": state}

    def metrics(self, state: np.ndarray) -> tuple[dict, list[dict]]:
        overall = {"max_coupling_weight": float(np.abs(state).max())}
        return overall, [{"final_coupling_weight": float(x)} for x in state[-1]]

    def closed_loop_poles(self, graphs: Sequence[CommGraph]) -> np.ndarray:
        xi = self.initial_state()
        return np.concatenate(
            [
                closed_loop_poles(self.taus, self.root_taus, self.gains, g, self.leader_ids, xi, self.speed_sensitivity)
                for g in graphs
            ]
        )

    def pole_bound(self, graph: CommGraph) -> ClosedLoopBound:
        """:class:`ClosedLoopBound` under ``graph``, to follow the coupling weights between RK4 steps."""
        return closed_loop_bound(
            self.taus, self.root_taus, self.gains, graph, self.leader_ids, self.initial_state(), self.speed_sensitivity
        )


def check_finite_loop(problem: PlatoonProblem, gains: FollowerGains, taus: np.ndarray, xi0: float) -> None:
    """Refuse gains whose closed loop is not finite in floating point under some graph of the run.

    The schema bounds neither the coupling gain nor the weights: products as large as
    ``phi (L+G)_ii |K| / tau_i`` or ``xi_i / (tau0 tau_i)`` (Eq. (6.6)) overflow, and no integrator can step,
    nor any analysis linearise, such a loop. O(E) per graph, in the links themselves.

    Raises
    ------
    DesignError
        Naming ``initial.xi``, or ``controller.phi`` with the largest degree of ``L + G`` it meets.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        if not np.isfinite(xi0 * gains.inv_tau0 / taus).all():
            raise DesignError(
                f"initial.xi = {xi0:.4g} overflows the acceleration feedback xi_i / (tau0 tau_i) of Eq. (6.6)"
            )
        # (L+G)_ii is the sum of the weights into i: its largest over every graph, read off the links.
        degree = 0.0
        for graph in problem.timeline.graphs:
            into: dict[str, float] = {}
            for (_, receiver), w in graph.weights.items():
                into[receiver] = into.get(receiver, 0.0) + w
            degree = max(degree, max(into.values(), default=0.0))
        if not np.isfinite(gains.phi * degree * np.abs(gains.K).max(axis=1) / taus).all():
            raise DesignError(
                f"controller.phi = {gains.phi:.4g} overflows the coupling phi (L+G)_ii K / tau_i of Eq. (6.6) "
                f"(degrees of L+G up to {degree:.4g}, |K| up to {np.abs(gains.K).max():.4g})"
            )


def design(problem: PlatoonProblem, params: Hu2020Params) -> Hu2020Controller:
    """Theorem 6.3.1's design for each platoon over every graph of the run's timeline.

    Raises
    ------
    DesignError
        When the ARE has no solution, phi is below the theorem's bound
        (unless ``phi_below_bound: warn``), or the closed loop is not finite
        (:func:`check_finite_loop`).
    """
    tau = dict(zip(problem.ids, problem.fleet.tau.tolist(), strict=True))
    graphs = problem.timeline.graphs
    designs = [
        design_gains(
            tau[members[0]],
            [tau[m] for m in members[1:]],
            params.gamma,
            params.phi,
            [g.subgraph(members) for g in graphs],
            members[0],
            on_phi_below_bound=params.phi_below_bound,
        )
        for members in problem.scenario.platoons.values()
    ]
    ro = problem.roles
    rank = ro["rank"]
    sens = problem.policy.speed_sensitivity()
    gains = FollowerGains.stack(designs, ro["platoon"], problem.policy.offsets(np.zeros_like(rank)), sens)
    projection = LinearProjection.build(
        gains.K, gains.k_v, gains.bias, gains.root_k, ro["followers"], ro["leaders"], problem.n_vehicles
    )
    xi0 = problem.scenario.initial.xi
    taus = problem.fleet.tau[ro["followers"]]
    check_finite_loop(problem, gains, taus, xi0)
    return Hu2020Controller(
        designs,
        gains,
        projection,
        ro["followers"],
        xi0,
        taus,
        problem.fleet.tau[ro["leaders"]],
        sens,
        problem.leader_ids,
    )
