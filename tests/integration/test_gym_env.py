"""``platoon/Platoon-v0``: Gymnasium's checks on every backend, seeding, pickling, vector envs, and the agent's
input: none reproduces the controller's run, a hard brake ends in the documented collision penalty."""

from __future__ import annotations

import pickle

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from platoon import load_scenario, run
from platoon.apps.platoon.assembly import assemble
from platoon.backends.ode_episode import open_episode
from platoon.gym import ENV_ID, register
from platoon.gym.env import Reward

SHORT = {"duration": 2.0}
# The links of predecessor following fail at random: the seed decides when.
FAILING = {"duration": 3.0, "topology.random_failures": {"count": 2, "mean_outage": 0.5}}


def rollout(env: gymnasium.Env, seed: int, steps: int) -> tuple[list[np.ndarray], list[float]]:
    """Observations and rewards of ``steps`` steps from ``reset(seed)``, the actions drawn from ``seed``."""
    actions = np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, 1)).astype(np.float32)
    obs, _ = env.reset(seed=seed)
    seen, rewards = [obs], []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        seen.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return seen, rewards


def test_registration_is_safe_to_repeat():
    register()
    register()
    assert gymnasium.spec(ENV_ID).entry_point == "platoon.gym.env:PlatoonEnv"


def test_check_env_passes_on_ode():
    env = gymnasium.make(ENV_ID, overrides=SHORT, render_mode="rgb_array")
    check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


@pytest.mark.sumo
def test_check_env_passes_on_sumo():
    env = gymnasium.make(ENV_ID, backend="sumo", overrides=SHORT)
    check_env(env.unwrapped)
    env.close()


def test_check_env_passes_on_highway():
    env = gymnasium.make(ENV_ID, backend="highway", overrides=SHORT)
    check_env(env.unwrapped)
    env.close()


def test_two_rollouts_with_one_seed_and_the_same_actions_are_identical():
    first = rollout(gymnasium.make(ENV_ID, overrides=FAILING).unwrapped, 7, 30)
    second = rollout(gymnasium.make(ENV_ID, overrides=FAILING).unwrapped, 7, 30)
    assert all(np.array_equal(a, b) for a, b in zip(first[0], second[0], strict=True))
    assert first[1] == second[1]
    # The seed reaches the random link failures: another one draws other failures.
    env = gymnasium.make(ENV_ID, overrides=FAILING).unwrapped
    env.reset(seed=7)
    failures_7 = env.problem.timeline.breakpoints
    env.reset(seed=8)
    assert env.problem.timeline.breakpoints != failures_7


def test_the_environment_pickles():
    env = gymnasium.make(ENV_ID, overrides=SHORT, agent="v2").unwrapped
    env.reset(seed=3)
    env.step(np.array([0.5], np.float32))
    copy = pickle.loads(pickle.dumps(env))
    (seen, rewards), (seen_copy, rewards_copy) = rollout(env, 3, 5), rollout(copy, 3, 5)
    assert all(np.array_equal(a, b) for a, b in zip(seen, seen_copy, strict=True)) and rewards == rewards_copy
    copy.close()


@pytest.mark.parametrize("vector", [gymnasium.vector.SyncVectorEnv, gymnasium.vector.AsyncVectorEnv])
def test_a_vector_env_of_two_runs(vector):
    envs = vector([lambda: gymnasium.make(ENV_ID, overrides=SHORT)] * 2)
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2, *envs.single_observation_space.shape)
    for _ in range(5):
        obs, reward, *_ = envs.step(np.array([[0.5], [-0.5]], np.float32))
    assert reward.shape == (2,) and not np.array_equal(obs[0], obs[1])
    envs.close()


def test_no_agent_input_reproduces_the_controllers_run():
    # Past the leader's acceleration on 10 s <= t < 12 s, so that the spacing errors are not all zero.
    over = {"duration": 14.0}
    env = gymnasium.make(ENV_ID, overrides=over).unwrapped
    obs, _ = env.reset(seed=0)
    eps = [obs[0::4][:5]]
    truncated = False
    while not truncated:
        obs, _, terminated, truncated, _ = env.step(np.zeros(1, np.float32))
        assert not terminated
        eps.append(obs[0:20:4])
    mine = env.episode_result()
    theirs = run(load_scenario("hu2020-platoon-pf", over))
    every = 10  # the built-in records every 0.01 s, the environment every control period of 0.1 s
    theirs_eps = np.asarray(theirs.trajectory.columns["eps"])[::every, 1:]
    assert np.allclose(mine.trajectory.t, theirs.trajectory.t[::every], rtol=0, atol=1e-9)
    assert np.max(np.abs(np.asarray(mine.trajectory.columns["eps"])[:, 1:] - theirs_eps)) <= 1e-9
    assert np.max(np.abs(np.array(eps) - theirs_eps)) <= 1e-9
    assert np.max(np.abs(theirs_eps)) > 1e-3  # the comparison saw the platoon move


@pytest.mark.sumo
def test_no_agent_input_reproduces_the_bridged_sumo_run():
    over = {"duration": 12.5, "integrator.record_interval": 0.1}
    env = gymnasium.make(ENV_ID, backend="sumo", overrides=over, reseed=False).unwrapped  # SUMO's seed as run's
    env.reset(seed=0)
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(1, np.float32))
    mine = env.episode_result()
    env.close()
    theirs = run(load_scenario("hu2020-platoon-pf", over, backend="sumo"))
    # The same SUMO steps on the same bridge: equal to rounding (1e-9 m; bit for bit here).
    followers = np.s_[:, 1:]  # the leader's column is NaN
    assert (
        np.max(np.abs(mine.trajectory.columns["eps"][followers] - theirs.trajectory.columns["eps"][followers])) <= 1e-9
    )
    assert np.max(np.abs(theirs.trajectory.columns["eps"][followers])) > 1e-3
    assert mine.metrics["sumo_collisions"] == theirs.metrics["sumo_collisions"] == []


def test_a_hard_brake_onto_a_follower_that_cannot_brake_ends_in_the_collision_penalty():
    # The leader brakes at 6 m/s^2 (and backs up) while v1 can brake at only 2 m/s^2, 1 m behind it.
    weights = Reward()
    over = {"duration": 10.0, "vehicles.1.max_brake": 2.0}
    env = gymnasium.make(ENV_ID, overrides=over, max_input=6.0).unwrapped
    env.reset(seed=0)
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(np.array([-6.0], np.float32))
        if terminated or truncated:
            break
    assert terminated and not truncated and info["collided"]
    assert obs[3] <= 0.0  # v1's gap to the leader
    terms = info["terms"]
    shaped = weights.spacing * terms["spacing"] + weights.comfort * terms["comfort"] + weights.safety * terms["safety"]
    assert reward == pytest.approx(-shaped - weights.collision, abs=1e-12)
    assert info["t"] < 3.0


def test_a_collision_between_record_times_makes_the_episode_unsafe():
    # The hard brake above, recorded every second: the collision (before 3 s) falls between record times.
    over = {"duration": 10.0, "vehicles.1.max_brake": 2.0}
    env = gymnasium.make(ENV_ID, overrides=over, max_input=6.0, record_interval=1.0).unwrapped
    env.reset(seed=0)
    for _ in range(100):
        obs, _, terminated, truncated, info = env.step(np.array([-6.0], np.float32))
        if terminated or truncated:
            break
    assert terminated and info["collided"] and info["status"] == "unsafe"
    t = info["t"]
    assert t < 3.0 and abs(t - round(t)) > 1e-6  # not a record time
    result = env.episode_result()
    assert result.status == "unsafe" and result.metrics["t_end_s"] == pytest.approx(t, abs=1e-12)
    # The last sample is the state the episode stopped at: v1 in its leader's bumper, as the step observed.
    assert result.trajectory.t[-1] == pytest.approx(t, abs=1e-12)
    assert ("collision", "v1") in {(v["condition"], v["vehicle"]) for v in result.metrics["violations"]}
    assert obs[3] <= 0.0


def test_a_non_finite_action_is_refused():
    env = gymnasium.make(ENV_ID).unwrapped
    env.reset(seed=0)
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match=r"action: must be a finite number"):
            env.step(np.array([bad], np.float32))


def test_an_episode_that_goes_non_finite_between_record_times_diverges_there():
    problem = assemble(load_scenario("hu2020-platoon-pf", {"integrator.record_interval": 1.0}))
    episode = open_episode(problem)
    extra = np.zeros(problem.n_vehicles)
    episode.advance(2.0, extra)  # recorded at 0, 1 and 2 s
    extra[1] = np.nan  # the episode's own API takes any input: the environment refuses this one
    episode.advance(2.5, extra)
    assert episode.done and episode.status == "diverged" and "non-finite at t = 2.5 s" in episode.message
    result = episode.result()
    assert result.status == "diverged" and result.metrics["t_end_s"] == 2.5
    assert list(result.trajectory.t) == [0.0, 1.0, 2.0, 2.5]


@pytest.mark.parametrize(
    ("kwargs", "where"),
    [
        ({"max_input": 0.0}, r"max_input: Input should be greater than 0"),
        ({"max_input": float("inf")}, r"max_input: Input should be a finite number"),
        ({"control_period": -0.1}, r"control_period: Input should be greater than 0"),
        ({"reward": {"collision": -1.0}}, r"reward\.collision: Input should be greater than or equal to 0"),
        ({"reward": {"colision": 1.0}}, r"reward\.colision: Extra inputs are not permitted"),
        ({"render_mode": "human"}, r"render_mode: Input should be 'rgb_array'"),
    ],
)
def test_bad_keywords_are_refused_naming_them(kwargs, where):
    from platoon.errors import ScenarioError
    from platoon.gym.env import PlatoonEnv

    # The class itself: gymnasium.make turns a "human" render mode into a wrapper around "rgb_array".
    with pytest.raises(ScenarioError, match=where):
        PlatoonEnv(**kwargs)
