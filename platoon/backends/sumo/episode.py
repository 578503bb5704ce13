"""The ``sumo`` backend's episode: :func:`platoon.backends.sumo.simulate.simulate`'s bridged loop, advanced
from outside one control period at a time.

The same bridge, the same SUMO steps and the same records as ``simulate``
(:class:`platoon.backends.sumo.simulate.BridgedRun`, which both drive); an
agent's input is added to every member's command before its limits
(:attr:`platoon.backends.sumo.bridge.Bridge.extra`). libsumo hosts one
simulation per process: close an episode before opening the next.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.backends.episode import EpisodeState
from platoon.backends.sumo.simulate import BridgedRun, launch
from platoon.backends.sumo.world import scratch_dir
from platoon.controllers.native import SumoCarFollowing
from platoon.errors import RunDiverged, ScenarioError, SimulatorError
from platoon.results import RunResult
from platoon.statuses import RunStatus

SNAP = 1e-9  # [s] an asked time this close to a SUMO step lands on it


def open_episode(problem: PlatoonProblem, seed: int | None = None) -> SumoEpisode:
    """Start SUMO on ``problem`` and observe it at t = 0; ``seed`` is unused (``sumo.seed`` is the scenario's).

    Raises
    ------
    ScenarioError
        SUMO's own car following drives the followers (``controller.law`` ``sumo-acc`` / ``sumo-cacc``), or
        ``integrator.method`` is ``etdrk4``: the agent's input reaches neither.
    StepSizeError
        The on-board RK4 step is outside the stability region.
    SimulatorError
        SUMO could not start or insert the members.
    """
    if isinstance(problem.controller, SumoCarFollowing):
        raise ScenarioError(
            [("controller.law", "an episode needs the bridge: SUMO's own car following takes no input")]
        )
    if problem.scenario.integrator.method == "etdrk4":
        raise ScenarioError([("integrator.method", "an episode's on-board loops step rk4: set integrator.method: rk4")])
    return SumoEpisode(problem)


class SumoEpisode:
    """One bridged SUMO run advanced one interval at a time (:class:`platoon.backends.episode.Episode`)."""

    def __init__(self, problem: PlatoonProblem) -> None:
        self.problem = problem
        self._run = BridgedRun(problem)
        self._run.bridge.extra = np.zeros(problem.n_vehicles)
        self.status, self.message = RunStatus.SUCCEEDED, ""
        self._loop_s = 0.0
        self._fcd: str | None = None
        self._scratch = scratch_dir()
        try:
            self._world = launch(self._run.bridge, self._run.net, Path(self._scratch.name))
        except BaseException:
            self._scratch.cleanup()
            raise
        self._guarded(self._observe)

    def _observe(self) -> None:
        if reason := self._run.observe(self._world):
            self.status, self.message = RunStatus.DIVERGED, reason

    def _guarded(self, work) -> None:
        """Run ``work``; a divergence or SUMO's refusal ends the run as :func:`~platoon.backends.sumo.simulate.drive`
        ends it."""
        start = time.perf_counter()
        try:
            work()
        except RunDiverged as exc:
            self.status, self.message = RunStatus.DIVERGED, str(exc)
        except SimulatorError as exc:
            self.status, self.message = RunStatus.FAILED, str(exc)
        self._loop_s += time.perf_counter() - start

    @property
    def done(self) -> bool:
        """Whether the run has reached its last step or stopped."""
        return self.status != RunStatus.SUCCEEDED or self._run.k >= self._run.n_steps or self._world is None

    def state(self) -> EpisodeState:
        """The state observed at the last SUMO step (SUMO's positions, the models' speeds and accelerations)."""
        run = self._run
        X, _ = self.problem.split(run.bridge.y)
        collided = bool(run.reports.collisions)
        t = run.k * run.dt
        return EpisodeState(t, X[:, 0].copy(), X[:, 1].copy(), X[:, 2].copy(), run.bridge.gap.copy(), collided)

    def advance(self, t_to: float, extra: np.ndarray) -> EpisodeState:
        """Step SUMO up to ``t_to`` [s] with ``extra`` (n,) [m/s^2] on every member's command."""
        run = self._run
        run.bridge.extra[:] = extra
        last = min(run.n_steps, int(np.floor(t_to / run.dt + SNAP)))

        def steps() -> None:
            while not self.done and run.k < last:
                run.step(self._world)
                self._observe()

        self._guarded(steps)
        return self.state()

    def frame(self) -> None:
        """SUMO runs without its GUI here: no picture."""
        return None

    def result(self) -> RunResult:
        """What the run recorded so far, packed as ``simulate`` packs it (SUMO's fcd.xml once closed)."""
        return self._run.result(self.status, self.message, self._loop_s, self._fcd)

    def close(self) -> None:
        """Close SUMO and its scratch folder (safe to call twice)."""
        if self._world is None:
            return
        try:
            self._world.close()
            fcd = Path(self._scratch.name) / "fcd.xml"
            if self.problem.scenario.sumo.fcd_output and fcd.is_file():
                self._fcd = fcd.read_text(encoding="utf-8")
        finally:
            self._world = None
            self._scratch.cleanup()
