"""``platoon bench gym``: environment steps per second of ``platoon/Platoon-v0`` on ``ode``, six vehicles.

One step is one control period of 0.1 s: 50 RK4 steps of 2 ms on the
compiled kernel. Printed beside it, from the same invocation: the episode
alone (no observation or reward) and the compiled RK4 loop alone, so that
the share of each layer shows on a shared, noisy host.
"""

from __future__ import annotations

import json
import statistics
import time

import gymnasium
import numpy as np

from platoon.gym import ENV_ID

STEPS = 2_000  # timed environment steps per repeat (the 40 s built-in is 400 steps: several episodes)
REPEATS = 5  # the median is reported
GOAL = 5_000  # [steps/s]


def _env_rate(env: gymnasium.Env, actions: np.ndarray) -> float:
    """Steps per second over ``actions``, resetting at each episode's end (resets counted in the time)."""
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        *_, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return actions.shape[0] / (time.perf_counter() - start)


def _episode_rate(env, steps: int) -> float:
    """Advances per second of the bare episode over one control period each, reopening it at the end."""
    opened = env.unwrapped._open.get()
    problem, period = env.unwrapped.problem, env.unwrapped.control_period
    extra = np.zeros(problem.n_vehicles)
    episode, k = opened(problem, 0), 0
    start = time.perf_counter()
    for _ in range(steps):
        k += 1
        episode.advance(k * period, extra)
        if episode.done:
            episode, k = opened(problem, 0), 0
    return steps / (time.perf_counter() - start)


def _kernel_rate(env, steps: int) -> float:
    """Control periods per second of the compiled piece's RK4 loop alone (no records, no checks)."""
    problem, period = env.unwrapped.problem, env.unwrapped.control_period
    piece = problem.piece(0.0, problem.breakpoints[0])
    y = problem.initial_state()
    h = problem.scenario.integrator.step
    start = time.perf_counter()
    for _ in range(steps):
        piece.advance(0.0, y.copy(), period, h, None)
    return steps / (time.perf_counter() - start)


def env_steps_per_s(repeats: int = REPEATS) -> float:
    """Environment steps per second of ``Platoon-v0`` on ode with a zero action (median of ``repeats``), for
    benchmarks that print it beside their own figures (``platoon bench highway``)."""
    env = gymnasium.make(ENV_ID).unwrapped
    zeros = np.zeros((STEPS, 1), np.float32)
    _env_rate(env, zeros[:100])  # compiles the kernel, or loads it from numba's cache
    rate = statistics.median(_env_rate(env, zeros) for _ in range(repeats))
    env.close()
    return rate


def run(as_json: bool = False) -> int:
    """Measure and print; returns the exit code."""
    env = gymnasium.make(ENV_ID).unwrapped  # the wrappers' checks are not the environment's cost
    zeros = np.zeros((STEPS, 1), np.float32)
    noise = np.random.default_rng(0).uniform(-1.0, 1.0, (STEPS, 1)).astype(np.float32)
    _env_rate(env, zeros[:100])  # compiles the kernel, or loads it from numba's cache
    doc = {
        "scenario": "hu2020-platoon-pf",
        "backend": "ode",
        "control_period_s": env.control_period,
        "rk4_step_s": env.problem.scenario.integrator.step,
        "steps_per_repeat": STEPS,
        "env_steps_per_s_zero_action": statistics.median(_env_rate(env, zeros) for _ in range(REPEATS)),
        "env_steps_per_s_random_action": statistics.median(_env_rate(env, noise) for _ in range(REPEATS)),
        "episode_advances_per_s": statistics.median(_episode_rate(env, STEPS) for _ in range(REPEATS)),
        "kernel_periods_per_s": statistics.median(_kernel_rate(env, STEPS) for _ in range(REPEATS)),
        "goal_steps_per_s": GOAL,
    }
    env.close()
    if as_json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"{ENV_ID} on ode, hu2020-platoon-pf (6 vehicles): one step = {doc['control_period_s']:g} s")
    print(f"  = {round(doc['control_period_s'] / doc['rk4_step_s'])} RK4 steps of {doc['rk4_step_s'] * 1e3:g} ms")
    for key, what in (
        ("env_steps_per_s_zero_action", "environment, zero action"),
        ("env_steps_per_s_random_action", "environment, random action"),
        ("episode_advances_per_s", "episode alone (no observation or reward)"),
        ("kernel_periods_per_s", "compiled RK4 loop alone"),
    ):
        print(f"  {what:<42} {doc[key]:>9,.0f} steps/s ({1e6 / doc[key]:6.1f} us/step)")
    print(f"  goal >= {GOAL:,} environment steps/s (median of {REPEATS} repeats of {STEPS} steps)")
    return 0
