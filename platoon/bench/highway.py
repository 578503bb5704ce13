"""``platoon bench highway``: ms per simulated second on backend ``highway`` beside ``ode``, same scenario.

One platoon of n members, predecessor following, Table 6.1's lags repeated,
the leader's input step of the Chapter 6 built-ins, RK4 at 2 ms, highway-env
at 10 Hz, no traffic and no animation. Each backend runs the same scenario in
one invocation, after a warm-up run that loads the compiled kernel; only the
ratio means anything on a shared host.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence

from platoon.apps.platoon.assembly import assemble
from platoon.backends import backend_entry
from platoon.scenario.load import validate
from platoon.scenario.platoon import PlatoonScenario
from platoon.statuses import RunStatus

SIZES = (6, 50, 200)  # members
DURATION = 4.0  # [s] simulated per run
TAUS = (0.51, 0.55, 0.62, 0.52, 0.33, 0.48)  # [s] Table 6.1, repeated


def bench_scenario(n: int, backend: str, duration: float = DURATION) -> PlatoonScenario:
    """``n`` members of one predecessor-following platoon on ``backend``."""
    vehicles = [{"id": f"v{k}", "mass": 1500.0, "tau": TAUS[k % len(TAUS)]} for k in range(n)]
    return validate(
        {
            "name": f"bench-highway-{n}",
            "backend": backend,
            "duration": duration,
            "vehicles": vehicles,
            "initial": {"leader": {"position": 200.0, "speed": 8.0}},
            "leader_input": {"kind": "piecewise_constant", "times": [1.0, 2.0], "values": [0.0, 1.0, 0.0]},
            "spacing": {"d_r": 5.0},
            "topology": {"preset": "pf"},
            "integrator": {"method": "rk4", "step": 0.002, "record_interval": 0.1},
        }
    )


def ms_per_second(n: int, backend: str, duration: float = DURATION) -> float:
    """Wall time of one run per simulated second [ms], assembly and packing excluded."""
    problem = assemble(bench_scenario(n, backend, duration))
    simulate = backend_entry("platoon", backend).simulate
    start = time.perf_counter()
    result = simulate(problem)
    wall = time.perf_counter() - start
    if result.status != RunStatus.SUCCEEDED:
        raise RuntimeError(f"bench run failed: {result.message}")
    return wall / duration * 1e3


def run(as_json: bool = False, sizes: Sequence[int] = SIZES, duration: float = DURATION) -> int:
    """Print ms per simulated second on ``highway`` and ``ode``, and their ratio, for every size."""
    for backend in ("ode", "highway"):
        ms_per_second(6, backend, 0.2)  # warm-up: the compiled kernel, highway-env's imports
    rows = []
    for n in sizes:
        ms = {b: ms_per_second(n, b, duration) for b in ("ode", "highway")}
        rows.append(
            {"n": n, "ode_ms_per_s": ms["ode"], "highway_ms_per_s": ms["highway"], "ratio": ms["highway"] / ms["ode"]}
        )
    from platoon.bench.gym import GOAL, env_steps_per_s

    env = env_steps_per_s()
    if as_json:
        print(json.dumps({"rows": rows, "platoon_v0_ode_steps_per_s": env, "goal_steps_per_s": GOAL}, indent=2))
        return 0
    print("one platoon, predecessor following, RK4 at 2 ms, highway-env at 10 Hz; ms per simulated second")
    print(f"{'N':>5} {'ode':>10} {'highway':>10} {'ratio':>7}")
    for r in rows:
        print(f"{r['n']:>5} {r['ode_ms_per_s']:>10.1f} {r['highway_ms_per_s']:>10.1f} {r['ratio']:>7.2f}")
    print(f"Platoon-v0 on ode, six vehicles: {env:,.0f} environment steps/s (goal >= {GOAL:,}; bench gym splits it)")
    return 0
