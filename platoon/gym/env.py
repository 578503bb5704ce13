"""``platoon/Platoon-v0``: a platoon scenario as a Gymnasium environment, on any backend with an episode.

An episode is one run of the scenario (:mod:`platoon.backends.episode`);
one step is one control period. The agent adds its action to one vehicle's
input before that vehicle's limits: the leader's exogenous input w_0(t), or
a follower's control law.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal

import gymnasium
import numpy as np
from gymnasium import spaces
from pydantic import Field, ValidationError

from platoon.apps.platoon.assembly import PlatoonProblem, assemble
from platoon.backends import backend_entry
from platoon.batch.sweep import seed_paths
from platoon.errors import ScenarioError
from platoon.scenario.load import load_scenario
from platoon.scenario.specs import Strict
from platoon.statuses import RunStatus

TIME_EPS = 1e-9  # [s] a control instant this close to the end is the end
MAX_RUN_SEED = 2**31 - 1  # the largest seed drawn for a run: SUMO's --seed is a C int


class Reward(Strict):
    """The reward's weights; each step's reward is minus the weighted sum of its terms.

    Attributes
    ----------
    spacing : float
        Weight of the mean over the followers of eps_i^2 [m^2] at the step's end.
    comfort : float
        Weight of the mean over every vehicle of its jerk squared over the step,
        ``((a(t_k+1) - a(t_k)) / T)^2`` [m^2/s^6].
    safety : float
        Weight of the sum over the followers of how far the gap is under
        ``min_gap + min_time_gap * v_i``, ``max(0, min_gap + min_time_gap v_i - gap_i)`` [m].
    min_gap : float
        [m].
    min_time_gap : float
        [s].
    collision : float
        Penalty subtracted once, on the step that ends in a collision.
    """

    spacing: float = Field(1.0, ge=0)
    comfort: float = Field(0.01, ge=0)
    safety: float = Field(10.0, ge=0)
    min_gap: float = Field(0.5, ge=0)
    min_time_gap: float = Field(0.0, ge=0)
    collision: float = Field(100.0, ge=0)


class EnvOptions(Strict):
    """The environment's own keywords (:class:`PlatoonEnv`), validated like a scenario: a bad one is
    refused naming it, every number finite."""

    agent: str = Field("leader", min_length=1)
    max_input: float = Field(2.0, gt=0, description="[m/s^2]")
    control_period: float = Field(0.1, gt=0, description="[s]")
    record_interval: float | None = Field(None, gt=0, description="[s]")
    reseed: bool = True
    reward: Reward = Reward()
    render_mode: Literal["rgb_array"] | None = None


class PlatoonEnv(gymnasium.Env):
    """A platoon scenario, one control period a step.

    Parameters
    ----------
    scenario
        A built-in name, a YAML / JSON path or a mapping (:func:`platoon.load_scenario`).
    backend
        ``ode`` (None), ``sumo`` or ``highway``: any platoon backend that registers an episode.
    overrides
        ``{dotted.path: value}`` applied to the scenario.
    agent
        ``"leader"`` (the first platoon's leader) or a vehicle id: whose input the action adds to.
    max_input
        Bound of the action [m/s^2].
    control_period
        T, one step [s].
    record_interval
        What the episode's ``result()`` records [s]; None: ``control_period`` (a finer one slows every step).
    reseed
        Whether ``reset`` sets every seed field of the scenario (``communication.seed``,
        ``topology.random_failures.seed``, ``sumo.seed``, ...) from its seed; False keeps the scenario's.
    reward
        Weights of :class:`Reward`, by name; the others keep their defaults.
    render_mode
        None or ``"rgb_array"``.

    Notes
    -----
    Observation: (4N + 2R,) float64 for N followers and R leaders in the
    scenario's vehicle order: per follower ``eps_i`` [m] (spacing error),
    ``v_ahead - v_i`` [m/s], ``a_i`` [m/s^2], ``gap_i`` [m] (bumper gap to
    the vehicle ahead), then per leader ``v`` [m/s] and ``a`` [m/s^2].
    Action: (1,) float32 in ``[-max_input, max_input]`` [m/s^2].
    ``terminated`` on a collision (a gap at or below zero, or the backend's
    report) with ``-reward.collision`` added, or when the run stopped early
    (diverged or failed); ``info["status"]`` says which (``unsafe`` on a
    collision). ``truncated`` at the scenario's duration. A non-finite action
    is refused (``ValueError``).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str | Path | Mapping[str, Any] = "hu2020-platoon-pf",
        backend: str | None = None,
        overrides: Mapping[str, Any] | None = None,
        agent: str = "leader",
        max_input: float = 2.0,
        control_period: float = 0.1,
        record_interval: float | None = None,
        reseed: bool = True,
        reward: Mapping[str, float] | None = None,
        render_mode: str | None = None,
    ) -> None:
        self._kwargs = dict(
            scenario=scenario,
            backend=backend,
            overrides=overrides,
            agent=agent,
            max_input=max_input,
            control_period=control_period,
            record_interval=record_interval,
            reseed=reseed,
            reward=reward,
            render_mode=render_mode,
        )
        given = {k: v for k, v in self._kwargs.items() if k not in ("scenario", "backend", "overrides")}
        try:
            opts = EnvOptions.model_validate({**given, "reward": dict(reward or {})})
        except ValidationError as exc:
            problems = [
                (".".join(str(p) for p in e["loc"]), e["msg"].removeprefix("Value error, "))
                for e in exc.errors(include_url=False)
            ]
            raise ScenarioError(problems) from None
        agent, max_input, control_period = opts.agent, opts.max_input, opts.control_period
        record_interval, reseed = opts.record_interval, opts.reseed
        self.reward_weights = opts.reward
        self.render_mode = opts.render_mode
        self.backend = backend or "ode"
        self.control_period = float(control_period)
        self._open = backend_entry("platoon", self.backend).episode
        if self._open is None:
            raise ValueError(f"backend {self.backend!r} cannot run an episode")
        fixed = {"integrator.record_interval": record_interval or control_period, **dict(overrides or {})}
        self._base = load_scenario(scenario, fixed, backend=self.backend).resolved()
        self._seed_fields = list(seed_paths(self._base)) if reseed else []
        self.problem = self._assemble(None)
        ids = self.problem.ids
        ro = self.problem.roles
        who = ids[ro["leaders"][0]] if agent == "leader" else agent
        if who not in ids:
            raise ValueError(f"agent {agent!r}: 'leader' or one of {ids}")
        self._agent = ids.index(who)
        self._fol, self._ahead, self._leaders = ro["followers"], ro["ahead"], ro["leaders"]
        self._leader_of = ro["leader"]
        size = 4 * self._fol.size + 2 * self._leaders.size
        self._obs = np.zeros(size)
        self.observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float64)
        self.action_space = spaces.Box(-max_input, max_input, (1,), np.float32)
        self._bound = float(self.action_space.high[0])  # [m/s^2] as float32 holds it, as the space checks it
        self._extra = np.zeros(self.problem.n_vehicles)
        self._episode = None
        self._state = None
        self._k = 0

    def _assemble(self, seed: int | None) -> PlatoonProblem:
        """The scenario with every seed field set to ``seed`` (None: as it is), assembled."""
        over = dict.fromkeys(self._seed_fields, seed) if seed is not None and self._seed_fields else {}
        return assemble(load_scenario(self._base, over) if over else load_scenario(self._base))

    def _observe(self) -> np.ndarray:
        s, fol, obs, n4 = self._state, self._fol, self._obs, 4 * self._fol.size
        # eps_i = p_i - (p_leader(i) + d_i(v_i)), PlatoonProblem.spacing_errors on the flat arrays.
        obs[0:n4:4] = s.p[fol] - (s.p[self._leader_of] + self.problem.policy.offsets(s.v[fol]))
        obs[1:n4:4] = s.v[self._ahead] - s.v[fol]
        obs[2:n4:4] = s.a[fol]
        obs[3:n4:4] = s.gap[fol]
        obs[n4::2] = s.v[self._leaders]
        obs[n4 + 1 :: 2] = s.a[self._leaders]
        return obs.copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start a new run, every seed field of the scenario drawn from ``seed`` (:attr:`np_random`)."""
        super().reset(seed=seed)
        if self._episode is not None:
            self._episode.close()  # libsumo hosts one simulation per process: the old one goes first
            self._episode = None
        run_seed = int(self.np_random.integers(0, MAX_RUN_SEED + 1))
        self.problem = self._assemble(run_seed)
        self._episode = self._open.get()(self.problem, run_seed)
        self._state = self._episode.state()
        self._k = 0
        return self._observe(), {"t": self._state.t, "seed": run_seed}

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Advance one control period with ``action`` [m/s^2] added to the agent's input."""
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        w, bound = self.reward_weights, self._bound
        value = float(np.asarray(action).reshape(-1)[0])
        if not math.isfinite(value):
            # Clipping keeps a NaN (every comparison is false) and the vehicles would drive on it.
            raise ValueError(f"action: must be a finite number [m/s^2], got {value}")
        self._extra[self._agent] = min(max(value, -bound), bound)
        before = self._state
        self._k += 1
        self._state = s = self._episode.advance(self._k * self.control_period, self._extra)
        obs = self._observe()
        n4 = 4 * self._fol.size
        eps, gap = obs[0:n4:4], obs[3:n4:4]
        jerk = (s.a - before.a) / self.control_period
        short = w.min_gap + w.min_time_gap * s.v[self._fol] - gap
        terms = {
            "spacing": float(eps @ eps) / max(eps.size, 1),
            "comfort": float(jerk @ jerk) / jerk.size,
            # A gap nothing is seen across (NaN) compares false: no shortfall.
            "safety": float(np.sum(short[short > 0.0])),
        }
        reward = -(w.spacing * terms["spacing"] + w.comfort * terms["comfort"] + w.safety * terms["safety"])
        collided = bool(s.collided or np.any(gap <= 0.0))
        status = getattr(self._episode, "status", RunStatus.SUCCEEDED)
        if collided:
            reward -= w.collision
            if status == RunStatus.SUCCEEDED:
                status = RunStatus.UNSAFE
        duration = self.problem.scenario.duration
        terminated = collided or status != RunStatus.SUCCEEDED
        truncated = not terminated and s.t >= duration - TIME_EPS
        info = {"t": s.t, "terms": terms, "collided": collided, "status": str(status)}
        return obs, float(reward), terminated, truncated, info

    def episode_result(self):
        """What the current episode recorded (:meth:`platoon.backends.episode.Episode.result`)."""
        return self._episode.result()

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the backend's picture of the road, else the vehicles drawn on a line; (H, W, 3) uint8."""
        if self.render_mode != "rgb_array" or self._episode is None:
            return None
        frame = self._episode.frame()
        return frame if frame is not None else self._draw()

    def _draw(self) -> np.ndarray:
        """The vehicles as boxes on the road near the leader, their gaps written above; (240, 640, 3) uint8."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        s, lengths = self._state, self.problem.lengths
        fig = Figure(figsize=(6.4, 2.4), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        front = float(np.max(s.p))
        for j, vid in enumerate(self.problem.ids):
            colour = "tab:red" if j == self._agent else "tab:blue"
            ax.add_patch(_box(s.p[j] - lengths[j] - front, lengths[j], colour))
            ax.text(s.p[j] - lengths[j] / 2 - front, 0.8, vid, ha="center", fontsize=7)
        ax.set_xlim(float(np.min(s.p - lengths)) - front - 5.0, 5.0)
        ax.set_ylim(-1.0, 1.5)
        ax.set_yticks([])
        ax.set_xlabel("position behind the front [m]")
        ax.set_title(f"t = {s.t:.1f} s, leader at {s.v[self._leaders[0]]:.1f} m/s", fontsize=9)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Close the episode's simulator."""
        if self._episode is not None:
            self._episode.close()
            self._episode = None

    def __getstate__(self) -> dict:
        # A live simulator does not pickle: the copy is the same environment, before its first reset.
        return {"kwargs": self._kwargs}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state["kwargs"])


def _box(x: float, length: float, colour: str):
    from matplotlib.patches import Rectangle

    return Rectangle((x, -0.3), length, 0.6, color=colour)
