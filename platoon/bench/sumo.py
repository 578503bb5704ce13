"""``platoon bench sumo``: bare SUMO, the bridge through libsumo, and the bridge through a TraCI socket.

All three drive the same vehicles on the same network in one invocation:
platoons of ten, predecessor following, spread over the highway's three
lanes, SUMO step 0.1 s, the on-board loop at the built-ins' 2 ms.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from platoon.apps.platoon.assembly import assemble
from platoon.backends.sumo import simulate as sumo_backend
from platoon.backends.sumo.networks import member_routes, network
from platoon.backends.sumo.world import SumoWorld, scratch_dir
from platoon.scenario.load import validate
from platoon.scenario.platoon import PlatoonScenario
from platoon.statuses import RunStatus

SIZES = (100, 1_000, 5_000)  # vehicles
PLATOON = 10  # vehicles per platoon
STEPS = 30  # SUMO steps timed per variant
SOCKET_STEPS = {100: 30, 1_000: 10, 5_000: 3}  # the socket is slow: fewer steps, same per-step figure
TAUS = (0.51, 0.55, 0.62, 0.52, 0.33, 0.48)  # [s] Table 6.1, repeated


def bench_scenario(n: int, steps: int) -> PlatoonScenario:
    """``n`` vehicles in platoons of ten on the three-lane highway, 100 m apart per lane."""
    vehicles, leaders = [], {}
    for k in range(n // PLATOON):
        lane = k % 3
        front = 19_500.0 - 100.0 * (k // 3)
        name = f"p{k}"
        if k:
            leaders[name] = {"position": front, "speed": 8.0}
        for j in range(PLATOON):
            vehicles.append(
                {"id": f"{name}v{j}", "platoon": name, "lane": lane, "mass": 1500.0, "tau": TAUS[(k + j) % len(TAUS)]}
            )
    return validate(
        {
            "name": f"bench-sumo-{n}",
            "backend": "sumo",
            "duration": steps * 0.1,
            "vehicles": vehicles,
            "initial": {"leader": {"position": 19_500.0, "speed": 8.0}, "leaders": leaders},
            "spacing": {"d_r": 5.0},
            "topology": {"preset": "pf"},
            "integrator": {"method": "rk4", "step": 0.002, "record_interval": steps * 0.1},
            "sumo": {"network": "highway", "step_length": 0.1},
        }
    )


def bare_ms_per_step(scenario: PlatoonScenario, steps: int) -> float:
    """SUMO stepping the same vehicles with its own car following, no bridge."""
    problem = assemble(scenario)
    X, _ = problem.split(problem.initial_state())
    net = network(scenario.sumo.network)
    with scratch_dir() as tmp:
        work = Path(tmp)
        routes = work / "members.rou.xml"
        routes.write_text(member_routes(scenario, net, X[:, 0], X[:, 1]), encoding="utf-8")
        world = SumoWorld.start(
            net_file=net.net_file, route_files=[*net.routes_files, routes], step_length=0.1, seed=1, work_dir=work
        )
        try:
            world.step()
            start = time.perf_counter()
            for _ in range(steps):
                world.step()
            return (time.perf_counter() - start) / steps * 1e3
        finally:
            world.close()


def bridge_ms_per_step(scenario: PlatoonScenario, api: str) -> tuple[float, float]:
    """The full bridge, timed over its stepping loop, and the part spent in the on-board loops [ms]."""
    result = sumo_backend.simulate(assemble(scenario), api=api)
    if result.status != RunStatus.SUCCEEDED:
        raise RuntimeError(f"bench run {api} failed: {result.message}")
    m = result.metrics
    return m["bridge_loop_s"] / m["sumo_steps"] * 1e3, m["onboard_loop_s"] / m["sumo_steps"] * 1e3


def run(as_json: bool = False) -> int:
    """Print the per-step times and their ratios for every size."""
    rows = []
    for n in SIZES:
        scenario = bench_scenario(n, STEPS)
        bare = bare_ms_per_step(scenario, STEPS)
        bridge, onboard = bridge_ms_per_step(scenario, "libsumo")
        socket, _ = bridge_ms_per_step(bench_scenario(n, SOCKET_STEPS[n]), "traci")
        rows.append(
            {
                "n": n,
                "bare_ms_per_step": bare,
                "bridge_ms_per_step": bridge,
                "onboard_ms_per_step": onboard,
                "socket_ms_per_step": socket,
                "ratio_bridge_vs_bare": bridge / bare,
                "ratio_socket_vs_bridge": socket / bridge,
            }
        )
    if as_json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"SUMO step 0.1 s, on-board RK4 at 2 ms, platoons of {PLATOON}, predecessor following")
    print(
        f"{'N':>6} {'bare [ms]':>10} {'bridge [ms]':>12} {'on-board [ms]':>14} {'socket [ms]':>12} "
        f"{'bridge/bare':>12} {'socket/bridge':>14}"
    )
    for r in rows:
        print(
            f"{r['n']:>6} {r['bare_ms_per_step']:>10.2f} {r['bridge_ms_per_step']:>12.2f} "
            f"{r['onboard_ms_per_step']:>14.2f} {r['socket_ms_per_step']:>12.2f} "
            f"{r['ratio_bridge_vs_bare']:>12.2f} {r['ratio_socket_vs_bridge']:>14.1f}"
        )
    print("per step; on-board: the part of the bridge spent in the members' 2 ms loops (no SUMO calls)")
    return 0
