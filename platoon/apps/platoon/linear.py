r"""The platoon's closed loop split for ETDRK4 (:mod:`platoon.core.expint`): its exact linear part per graph.

Under the linearisation Eq. (6.2) every vehicle obeys ``tau_i a_i' + a_i = u_i``,
Eq. (6.3), exactly while no limit binds (the drag cancels). With Theorem
6.3.1's law, Eq. (6.6), ``u_i = xi_i a_i / tau0 + phi K e_i`` and
``K e_i = sum_j w_ij (s_i - s_j)``, ``s_j = k_p p_j + k_v v_j + k_a a_j + b_j``,
so the linear part ``L`` of the state ``[p, v, a, xi]`` has the rows

* ``p' = v``, ``v' = a``;
* leader ``r``: ``a_r' = -a_r / tau_r`` (its input ``w(t)`` is left to ``N``);
* follower ``i``: ``a_i' = (-a_i + phi sum_j w_ij (s_i - s_j)) / tau_i``, ``s`` without its bias;
* ``xi' = 0``.

What is left, ``N = f - L y``, holds the bilinear ``xi_i a_i / (tau0 tau_i)``,
the biases, the leaders' inputs and the weights' rates ``xi'``: smooth and
slow, so that the step is no longer bound by the closed loop's poles.
``L`` couples only vehicles joined by links in force: its blocks are the
weakly connected components of the graph's links into followers, the
platoons (or parts of one that a link failure cut off).

Over V2V a follower hears packets, not its neighbours' states: ``L`` keeps
only its own ``s_i`` terms, and the senders' ``-phi w_ij s_j / tau_i``, with
``s_j`` from the held packet moved on by its age, is a quadratic in time
between two packet events, the forcing the stages integrate exactly
(:func:`held_forcing`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.kernel import OFF, CompiledPiece, Supervision, too_fast
from platoon.controllers.neighbours import LinkTable, NeighbourView
from platoon.core.expint import (
    DENSE_BLOCK_MAX,
    BlockLinear,
    Fast,
    Forcing,
    SplitRHS,
    Step,
    StepCoefficients,
    forcing_corrections,
)
from platoon.core.graph import CommGraph
from platoon.errors import ScenarioError

FIELD = "integrator.method"
EXPLICIT_RATE_MAX = 1.0
"""Largest ``h |xi_i| / (tau0 tau_i)`` of a step ETDRK4 takes: the bilinear term's rate [1/s], which its
quadrature treats explicitly, times the step. 0.13 at most in the thesis's cases at 0.1 s."""


def linear_matrix(
    problem: PlatoonProblem, graph: CommGraph, held: bool = False, off: np.ndarray | None = None
) -> sp.csr_array:
    """``L`` over the vehicles' ``[p, v, a]`` rows under ``graph`` (3n, 3n) [1/s], Eq. (6.3), (6.6) (module doc).

    ``held``: the followers hear V2V packets, functions of time between two
    packet events, not their senders' states; only each follower's own
    ``s_i`` terms are then linear in the state, the senders' are left to ``N``.
    ``off`` (n,) bool: members on the SUMO bridge's fallback, whose ACC
    ``u_i = k_gap (s_i - s*) + k_speed (v_ahead - v_i - ds*/dt)`` on the radar
    gap ``s_i = ... - p_i`` replaces the law in their rows: ``-k_gap p_i -
    k_speed v_i`` is linear; the desired gap, the radar reading moved on in
    time and the ACC's clip are left to ``N``, slow beside the law's poles.
    """
    ctrl = problem.controller
    n = problem.n_vehicles
    tau = problem.fleet.tau
    k_p, k_v, k_a, _ = ctrl.projection.per_vehicle
    phi = ctrl.gains.phi
    is_follower = np.zeros(n, bool)
    is_follower[ctrl.followers] = True
    index = {vid: k for k, vid in enumerate(problem.ids)}
    links = np.array([(index[s], index[r], w) for (s, r), w in graph.weights.items()], dtype=float).reshape(-1, 3)
    j, i, w = links[:, 0].astype(int), links[:, 1].astype(int), links[:, 2]
    # A leader's in-links carry nothing: it follows its input w(t); a member off the law reads none either.
    on_law = is_follower if off is None else is_follower & ~off
    keep = on_law[i]
    j, i, w = j[keep], i[keep], w[keep]
    c = phi * w / tau[i]
    k = np.arange(n)
    rows = [k, n + k, 2 * n + k]
    cols = [n + k, 2 * n + k, 2 * n + k]
    vals = [np.ones(n), np.ones(n), -1.0 / tau]
    if off is not None and off.any():
        fb = problem.scenario.fallback
        m = np.flatnonzero(off)
        rows += [2 * n + m, 2 * n + m]
        cols += [m, n + m]
        vals += [-fb.k_gap / tau[m], -fb.k_speed / tau[m]]
    for q, gain in enumerate((k_p, k_v, k_a)):
        rows.append(2 * n + i)
        cols.append(q * n + i)
        vals.append(c * gain[i])
        if not held:
            rows.append(2 * n + i)
            cols.append(q * n + j)
            vals.append(-c * gain[j])
    return sp.csr_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * n, 3 * n))


def linear_part(
    problem: PlatoonProblem, graph: CommGraph, held: bool = False, off: np.ndarray | None = None
) -> BlockLinear:
    """``L`` of the whole state under ``graph`` as blocks, one per weakly connected set of vehicles
    (``held``, ``off``: :func:`linear_matrix`; with ``held`` every vehicle is its own block).

    A set of more than :data:`platoon.core.expint.DENSE_BLOCK_MAX` states
    (a platoon of over 100 vehicles) stays sparse: ETDRK4 then applies its
    phi-functions through ``expm_multiply`` on every stage.
    """
    n = problem.n_vehicles
    L = linear_matrix(problem, graph, held, off)
    coupling = sp.csr_array(L[2 * n :, :n] + L[2 * n :, n : 2 * n] + L[2 * n :, 2 * n :])
    count, label = connected_components(coupling != 0, directed=True, connection="weak")
    members = np.argsort(label, kind="stable")
    cuts = np.cumsum(np.bincount(label, minlength=count))[:-1]
    blocks = []
    for vehicles in np.split(members, cuts):
        idx = np.concatenate([vehicles, n + vehicles, 2 * n + vehicles])
        block = L[idx][:, idx]
        blocks.append((idx, block if idx.size > DENSE_BLOCK_MAX else block.toarray()))
    return BlockLinear(problem.initial_state().size, blocks)


def held_forcing(problem: PlatoonProblem, table: LinkTable, off: np.ndarray | None = None) -> Forcing | None:
    r"""The senders' part of Eq. (6.6) over V2V, ``-phi w_ij s_j / tau_i`` in each follower's ``a_i'`` row, as a
    quadratic in time about ``t`` (:data:`platoon.core.expint.Forcing`) while ``table``'s packets are held.

    A packet ``[p, v, a]`` sent at ``t_s`` is heard at ``t`` as
    ``p + v s + a s^2 / 2, v + a s, a`` with ``s = t - t_s``, so that
    ``s_j(t + r) = s_j(t) + (k_p v_j(t) + k_v a_j) r + k_p a_j r^2 / 2``
    (biases left to ``N``). None where packets are not moved on: a held
    packet is constant, which ETDRK4 integrates exactly as it is. Members
    ``off`` (n,) bool the law, on the fallback's ACC, read no packet.
    """
    if not table.extrapolate or not table.w.size:
        return None
    ctrl = problem.controller
    n = problem.n_vehicles
    size = problem.initial_state().size
    k_p, k_v, k_a, _ = ctrl.projection.per_vehicle
    receiver = np.asarray(ctrl.followers)[np.repeat(np.arange(table.ptr.size - 1), np.diff(table.ptr))]
    c = -ctrl.gains.phi * table.w / problem.fleet.tau[receiver]
    if off is not None:
        c[off[receiver]] = 0.0
    src = table.src
    kp, kv, ka = c * k_p[src], c * k_v[src], c * k_a[src]
    p, v, a = table.packets.T
    g2 = np.zeros(size)
    g2[2 * n : 3 * n] = np.bincount(receiver, 0.5 * kp * a, minlength=n)

    def forcing(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        age = t - table.stamp
        v_t = v + age * a
        p_t = p + age * (v + 0.5 * age * a)
        g0, g1 = np.zeros(size), np.zeros(size)
        g0[2 * n : 3 * n] = np.bincount(receiver, kp * p_t + kv * v_t + ka * a, minlength=n)
        g1[2 * n : 3 * n] = np.bincount(receiver, kp * v_t + kv * a, minlength=n)
        return g0, g1, g2

    return forcing


def refusal(problem: PlatoonProblem) -> str | None:
    """Why ``etdrk4`` cannot run this problem's controller, or None."""
    ctrl = problem.controller
    if not (hasattr(ctrl, "projection") and hasattr(ctrl, "gains")):
        return (
            f"etdrk4 needs the linear part of Theorem 6.3.1's law (controller.law: hu2020-adaptive); "
            f"controller.law {problem.scenario.controller.law!r} has none: use rk4"
        )
    return None


def compiled_step(piece: CompiledPiece, lin: BlockLinear, forcing: Forcing | None) -> Step | None:
    """A whole ETDRK4 step in one compiled call (:meth:`CompiledPiece.etdrk4`) where every block of ``lin`` is
    dense, the held packets' ``forcing``, where one applies, added to its stages as the numpy stages add it
    (:func:`platoon.core.expint.forcing_corrections`); None where a block is too large."""
    layout = lin.layout
    if layout is None:
        return None
    if forcing is None:
        return partial(piece.etdrk4, layout)

    def step(t: float, u: np.ndarray, coef: StepCoefficients) -> np.ndarray:
        return piece.etdrk4(layout, t, u, coef, forcing_corrections(lin, forcing, t, coef.h))

    return step


class ExponentialSplit:
    """What an ETDRK4 run integrates: each piece's right-hand side, its linear part, and a watch on the limits.

    Built once per run: ``L`` once per graph of the timeline, before the run,
    so that a refusal comes before anything is integrated.

    Parameters
    ----------
    problem
        The assembled platoon.
    view
        What communication delivers under a graph (default: the exact states, the ode backend's).
    held
        Whether that is V2V packets (:func:`linear_matrix`).
    step
        A step [s] whose coefficients to build now, for every graph, rather than on the first step.

    Raises
    ------
    ScenarioError
        On ``integrator.method`` when the controller is not Theorem 6.3.1's law.
    """

    def __init__(
        self,
        problem: PlatoonProblem,
        view: Callable[[CommGraph], NeighbourView] | None = None,
        held: bool = False,
        step: float | None = None,
    ) -> None:
        why = refusal(problem)
        if why:
            raise ScenarioError([(FIELD, why)])
        self.problem = problem
        self.view = problem.exact_view if view is None else view
        self.held = held
        self._linear: dict[tuple[int, bytes], BlockLinear] = {}
        self._by_content: dict[bytes, BlockLinear] = {}
        self._reason: str | None = None
        # Per graph, the compiled piece with every member on the law over exact states (:meth:`piece`).
        self._steady: dict[int, SplitRHS] = {}
        # d(xi_i a_i / tau0) / d a_i over tau_i, per follower [1/s per unit xi]: the explicit part's rate.
        self._slope = problem.controller.gains.inv_tau0 / problem.fleet.tau[problem.roles["followers"]]
        for g in problem.timeline.graphs:
            lin = self.linear(g)
            if step is not None:
                lin.coefficients(step)

    def linear(self, graph: CommGraph, off: np.ndarray | None = None) -> BlockLinear:
        """``L`` under ``graph`` with the members ``off`` (n,) bool on the fallback (:func:`linear_matrix`), built
        once per graph and fallback set; those with the same ``L`` (a link that fails and comes back) share one,
        and so its coefficients."""
        key = (id(graph), b"" if off is None or not off.any() else np.packbits(off).tobytes())
        if key not in self._linear:
            lin = linear_part(self.problem, graph, self.held, None if not key[1] else off)
            self._linear[key] = self._by_content.setdefault(lin.fingerprint(), lin)
        return self._linear[key]

    def piece(self, a: float, b: float, supervision: Supervision | None = None) -> SplitRHS:
        """The right-hand side on ``[a, b)`` (:meth:`PlatoonProblem.piece`) with its linear part; ``supervision``
        carries the SUMO bridge's fallback into the compiled kernel and its members' rows into ``L``.

        On the compiled kernel with every member on the law over exact states, the piece is one object per
        graph, moved on to ``[a, b)`` by each call (:meth:`CompiledPiece.restart`): use each piece before
        asking for the next, as :func:`platoon.core.integrate.integrate` does.

        Raises
        ------
        ValueError
            With ``supervision`` where the kernel cannot run.
        """
        graph = self.problem.timeline.graph_at(a)
        pr = self.problem
        view = self.view(graph)
        if pr.kernel is not None and hasattr(view, "table"):
            if supervision is not None or self.held:
                return self._compiled(a, b, graph, view, supervision)
            # Only the piece's end changes from one such piece to the next under one graph.
            key = id(graph)
            if key not in self._steady:
                self._steady[key] = self._compiled(a, b, graph, view, None)
            split = self._steady[key]
            split.f.restart(math.nextafter(b, -math.inf))
            return split
        if supervision is not None:
            raise ValueError("a fallback set needs the compiled kernel")
        return SplitRHS(
            pr.piece(a, b, controls=self.controls), self.linear(graph), self.limited, self._forcing(view), self._fast()
        )

    def standing_step(self, a: float, b: float, y: np.ndarray, h: float) -> np.ndarray | None:
        """``y`` at ``b`` [s] after one ETDRK4 step of ``h`` [s] from ``a``, in one compiled call, where
        :func:`platoon.core.integrate.integrate` would take that one step on :meth:`piece` and keep it: on the
        compiled kernel with every member on the law over exact states, its piece under the graph at ``a`` built
        already, ``b - a`` the step, the weights slow enough (:meth:`_fast`), no limit bound, a finite state.
        The result is then that of ``integrate``, bit for bit. None otherwise: the caller integrates the step the
        general way, which builds the piece, warns, falls back to RK4 or reports the divergence.

        The SUMO bridge's one call per SUMO step in the steady state.
        """
        pr = self.problem
        if pr.kernel is None or self.held or not abs((b - a) - h) <= 1e-9 * h or not b - a < h * (1 + 1e-9):
            return None
        split = self._steady.get(id(pr.timeline.graph_at(a)))
        layout = None if split is None else split.linear.layout
        if layout is None:
            return None
        split.f.restart(math.nextafter(b, -math.inf))
        return split.f.standing_etdrk4(layout, a, y, split.linear.coefficients(h), self._slope, EXPLICIT_RATE_MAX)

    def _compiled(
        self, a: float, b: float, graph: CommGraph, view: NeighbourView, supervision: Supervision | None
    ) -> SplitRHS:
        """:meth:`piece` on the compiled kernel, which evaluates ``f`` and notes which vehicle a limit changed."""
        pr = self.problem
        piece = pr.piece(a, b, view=view, supervision=supervision)

        def limited() -> str | None:
            k = piece.limited()
            return None if k < 0 else f"a limit changed the command or engine force of {pr.ids[k]}"

        off = None if supervision is None else supervision.rows[OFF] > 0
        lin, forcing = self.linear(graph, off), self._forcing(view, off)
        return SplitRHS(piece, lin, limited, forcing, self._fast(off), compiled_step(piece, lin, forcing))

    def _fast(self, off: np.ndarray | None = None) -> Fast:
        """The check before every step (:data:`platoon.core.expint.Fast`): the bilinear ``xi_i a_i / (tau0
        tau_i)`` of Eq. (6.6) is left to ETDRK4's explicit part, and coupling weights wound up (a follower handed
        back with metres of error) make it too fast for the step (:data:`EXPLICIT_RATE_MAX`). Members ``off``
        the law are not asked: their weights are held and unused."""
        pr = self.problem
        n, fol = pr.n_vehicles, pr.roles["followers"]
        slope = self._slope if off is None else np.where(off[fol], 0.0, self._slope)

        def fast(y: np.ndarray, h: float) -> str | None:
            k = too_fast(y[3 * n : 3 * n + fol.size], slope, h, EXPLICIT_RATE_MAX)
            if k < 0:
                return None
            rate = abs(y[3 * n + k]) * slope[k]
            return (
                f"the coupling weight of {pr.ids[fol[k]]}, xi = {y[3 * n + k]:.4g}, makes Eq. (6.6)'s bilinear term "
                f"move at {rate:.4g} /s, too fast for an explicit step of {h:g} s"
            )

        return fast

    def _forcing(self, view: NeighbourView, off: np.ndarray | None = None) -> Forcing | None:
        """The held packets' part of ``N`` on this piece (:func:`held_forcing`); None with exact states."""
        return held_forcing(self.problem, view.table(), off) if self.held else None

    def controls(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, state: np.ndarray, graph: CommGraph
    ) -> tuple[np.ndarray, np.ndarray]:
        """The law's controls on what the view delivers (:meth:`PlatoonProblem.law`), noting whether a limit
        binds."""
        pr = self.problem
        # PlatoonProblem.law clips inside; the unclipped command is needed to see whether a limit binds.
        u = np.empty(pr.n_vehicles)
        u[pr.roles["leaders"]] = pr.leader_input.value(t)
        u[pr.roles["followers"]], state_dot = pr.controller.law(t, p, v, a, state, self.view(graph))
        clipped = pr.limits.apply(u, a)
        if self._reason is None:
            self._reason = self._binding(u, clipped, v, a)
        return clipped, state_dot

    def _binding(self, u: np.ndarray, clipped: np.ndarray, v: np.ndarray, a: np.ndarray) -> str | None:
        hit = np.flatnonzero(clipped != u)
        if hit.size:
            k = hit[0]
            return (
                f"the command of {self.problem.ids[k]}, {u[k]:.4g} m/s^2, is clipped to {clipped[k]:.4g} m/s^2 "
                "by its limits"
            )
        fleet = self.problem.fleet
        if fleet.limited:
            force = fleet.linearising_input(clipped, v, a)
            hit = np.flatnonzero((force <= fleet.force_min) | (force >= fleet.force_max))
            if hit.size:
                k = hit[0]
                return f"the engine input of {self.problem.ids[k]} is at its limit, {force[k]:.4g} N"
        return None

    def limited(self) -> str | None:
        """Why a limit bound since the last call, or None (:data:`platoon.core.expint.Limited`)."""
        reason, self._reason = self._reason, None
        return reason
