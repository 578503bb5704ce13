"""The ``ode`` backend's episode: :func:`platoon.backends.ode.simulate`'s run, advanced from outside.

The same pieces, the same RK4 step, the same pole-bound sub-steps and the
same record times as ``simulate``; an agent's input is added to every
vehicle's input before its limits (:meth:`PlatoonProblem.piece
<platoon.apps.platoon.assembly.PlatoonProblem.piece>`'s ``extra``), on the
compiled kernel where the law has one. Advanced with zeros to the end, it
records what ``simulate`` records, to rounding (the steps land on the
control instants as well as on the record times).
"""

from __future__ import annotations

import bisect

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.results import package
from platoon.backends.episode import EpisodeState
from platoon.backends.toolkit import divergence, record_times
from platoon.core.integrate import RHS, Substeps, _rk4_steps
from platoon.errors import ScenarioError
from platoon.results import RunResult
from platoon.statuses import RunStatus

SNAP = 1e-9
"""How close [s] an asked time must be to a record time or breakpoint to land on it (``3 * 0.1`` is not ``0.3``)."""


def open_episode(problem: PlatoonProblem, seed: int | None = None) -> OdeEpisode:
    """An episode of ``problem`` on the ode backend; ``seed`` is unused (the problem's draws are made).

    Raises
    ------
    ScenarioError
        ``integrator.method`` is not ``rk4`` (the only method an episode steps).
    StepSizeError
        The RK4 step is outside the stability region.
    """
    return OdeEpisode(problem)


class OdeEpisode:
    """One ode run advanced one interval at a time (:class:`platoon.backends.episode.Episode`).

    Parameters
    ----------
    problem
        The assembled scenario; its ``integrator.method`` must be ``rk4``.
    """

    def __init__(self, problem: PlatoonProblem) -> None:
        sc = problem.scenario
        integ = sc.integrator
        if integ.method != "rk4":
            raise ScenarioError(
                [("integrator.method", f"an episode steps rk4 only, not {integ.method!r}: set integrator.method: rk4")]
            )
        self.problem = problem
        self.safe_step = problem.check_rk4_step(integ.step)
        bound = problem.pole_bound()
        self._substeps = None if bound is None else Substeps(bound)
        self._h = float(integ.step)
        self._duration = float(sc.duration)
        self._cuts = [0.0, *[float(b) for b in problem.breakpoints if 0.0 < b < sc.duration], self._duration]
        self._rec = record_times(sc.duration, integ.record_interval)
        self._extra = np.zeros(problem.n_vehicles)  # overwritten in place: every piece reads this buffer
        self._pieces: dict[int, RHS] = {}
        self._y = problem.initial_state()
        self._t = 0.0
        self._ts: list[float] = []
        self._ys: list[np.ndarray] = []
        self._extras: list[np.ndarray] = []
        self._k_rec = 0
        self._collided = False
        self.status, self.message = RunStatus.SUCCEEDED, ""
        # Laid out once: every step reads the spacing errors and gaps off the flat state.
        ro = problem.roles
        self._n = problem.n_vehicles
        self._fol, self._leader_of, self._ahead = ro["followers"], ro["leader"], ro["ahead"]
        self._ahead_length = problem.lengths[ro["ahead"]]
        self._names = problem.follower_ids
        self._threshold = sc.metrics.divergence_threshold
        self._record()

    def _piece(self, k: int) -> RHS:
        """The right-hand side on the ``k``-th piece between breakpoints, built once."""
        if k not in self._pieces:
            self._pieces[k] = self.problem.piece(self._cuts[k], self._cuts[k + 1], extra=self._extra)
        return self._pieces[k]

    def _snap(self, t: float) -> float:
        """``t`` [s] onto the next record time or breakpoint when it is within :data:`SNAP` of it."""
        for grid in (self._rec, self._cuts):
            k = bisect.bisect_left(grid, t - SNAP)
            if k < len(grid) and abs(grid[k] - t) <= SNAP:
                return float(grid[k])
        return t

    def _record(self) -> None:
        """Record the state at the record time just reached; a non-finite or diverged one ends the run."""
        t, y = self._t, self._y
        self._ts.append(t)
        self._ys.append(y.copy())
        self._extras.append(self._extra.copy())
        self._k_rec += 1
        if not np.all(np.isfinite(y)):
            self.status, self.message = RunStatus.DIVERGED, f"state became non-finite at t = {t:.6g} s"
            return
        n, fol = self._n, self._fol
        # PlatoonProblem.spacing_errors on the flat state.
        eps = y[fol] - (y[self._leader_of] + self.problem.policy.offsets(y[n + fol]))
        if np.all(np.abs(eps) <= self._threshold):
            return
        self.status, self.message = (
            RunStatus.DIVERGED,
            divergence(
                t,
                eps,
                self._names,
                self._threshold,
                quantity="spacing error",
                unit="m",
                field="metrics.divergence_threshold",
            ),
        )

    @property
    def done(self) -> bool:
        """Whether the run has reached its end or stopped (diverged, failed)."""
        return self.status != RunStatus.SUCCEEDED or self._t >= self._duration

    def state(self) -> EpisodeState:
        """The state reached."""
        y, n = self._y, self._n
        p = y[:n].copy()
        gap = np.full(n, np.nan)
        gap[self._fol] = p[self._ahead] - p[self._fol] - self._ahead_length  # PlatoonProblem.gaps
        if np.any(gap <= 0.0):
            self._collided = True
        return EpisodeState(self._t, p, y[n : 2 * n].copy(), y[2 * n : 3 * n].copy(), gap, self._collided)

    def advance(self, t_to: float, extra: np.ndarray) -> EpisodeState:
        """Simulate up to ``t_to`` [s] (at most the scenario's duration) with ``extra`` (n,) [m/s^2] added to
        every vehicle's input; a run that has stopped stays where it stopped."""
        self._extra[:] = extra
        t_to = self._snap(min(float(t_to), self._duration))
        try:
            while not self.done and self._t < t_to:
                k = bisect.bisect_right(self._cuts, self._t) - 1
                target = min(self._cuts[k + 1], t_to)
                recording = self._k_rec < self._rec.size and self._rec[self._k_rec] <= target
                if recording:
                    target = float(self._rec[self._k_rec])
                self._t, self._y, _ = _rk4_steps(self._piece(k), self._t, self._y, target, self._h, self._substeps)
                if recording:
                    self._record()
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            self.status, self.message = RunStatus.FAILED, f"integration failed at t = {self._t:.6g} s: {exc}"
        # _record checks the record times; an interval that ends between them is checked here.
        if self.status == RunStatus.SUCCEEDED and not np.all(np.isfinite(self._y)):
            self.status, self.message = RunStatus.DIVERGED, f"state became non-finite at t = {self._t:.6g} s"
        return self.state()

    def frame(self) -> None:
        """The ode backend has no road to draw."""
        return None

    def result(self) -> RunResult:
        """What the run recorded so far, packed as :func:`platoon.backends.ode.simulate` packs it; the inputs
        at each record time include the agent's extra input held over the interval that ended there.

        An episode stopped between record times (on a collision, say) ends with the state it reached as
        its last sample, so that what happened after the last record time is judged as well.
        """
        pr = self.problem
        ts, ys, extras = self._ts, self._ys, self._extras
        if self._t > ts[-1]:
            ts, ys, extras = [*ts, self._t], [*ys, self._y], [*extras, self._extra.copy()]
        t, y = np.array(ts), np.array(ys)
        u = None
        if np.any(np.array(extras)):
            X, state = pr.split(y)
            graph_at = pr.timeline.graph_at
            u = np.array(
                [pr.law(tk, *X[j].T, state[j], pr.exact_view(graph_at(tk)), extras[j])[0] for j, tk in enumerate(t)]
            )
        return package(pr, t, y, self.status, self.message, {"rk4_max_stable_step_s": self.safe_step}, u=u)

    def close(self) -> None:
        """Nothing to release."""
