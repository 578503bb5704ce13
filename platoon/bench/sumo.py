"""``platoon bench sumo``: the bridge against bare SUMO, SUMO's own CACC model and the bridge's floor.

Every variant drives the same vehicles on the same network in one
invocation: platoons of ten, predecessor following, spread over the
highway's three lanes, SUMO step 0.1 s. The variants, per SUMO step:

- ``bare``: SUMO's step with its own (Krauss) car following, nothing else;
- ``sumo-cacc``: the same with the members on SUMO's CACC car-following
  model (``carFollowModel="CACC"``), the peer a user would otherwise run;
- ``bridge-rk4``: the whole bridge loop, the on-board RK4 at the built-ins'
  2 ms included (:func:`platoon.backends.sumo.simulate.simulate`), in the
  steady state (:func:`bridge_ms_per_step`), on the compiled kernel
  (:mod:`platoon.apps.platoon.kernel`);
- ``bridge-rk4-numpy``: the same with ``integrator.kernel: numpy``;
- ``bridge-exp``: the same with one ETDRK4 step per SUMO step
  (``integrator.method: etdrk4``, :mod:`platoon.core.expint`);
- ``bridge-floor``: the bridge with no on-board work, SUMO's step for
  speed-commanded members plus one odometer read and one speed command per
  member: what no on-board integrator can go below.

The variants without the bridge run with SUMO's warnings off (SUMO's own
car following brakes the members hard at their insertion).

Only ratios measured side by side mean anything on a shared, noisy host.
Every variant times each of its SUMO steps on its own, after
:data:`WARMUP` untimed ones, and keeps their median: a spike of the host
falls on a few steps, not on the figure. Each figure is then the median of
:data:`REPEATS` rounds of all the variants, each round in another order,
and each ratio to bare SUMO the median of the rounds' own ratios.

A slow spell that lasts a variant's run still moves its figure against
bare SUMO's, timed in another run. Inside each bridge run the bench also
times, step by step, the floor's work in that step (SUMO's step, the
odometer reads, the speed commands) and reports the median of the whole
step over it: the bridge's cost over the floor in the same steps
(:class:`BridgeTiming`; ``within_run`` in ``--json``, with each bridge's
ratio to the floor's run of the same round, ``ratio_vs_floor``).
"""

from __future__ import annotations

import json
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from platoon.apps.platoon.assembly import assemble
from platoon.backends.sumo import simulate as sumo_backend
from platoon.backends.sumo.networks import member_routes, network
from platoon.backends.sumo.world import SumoWorld, scratch_dir
from platoon.scenario.load import validate
from platoon.scenario.platoon import PlatoonScenario

SIZES = (100, 1_000, 5_000)  # vehicles
PLATOON = 10  # vehicles per platoon
STEPS = 30  # SUMO steps timed per variant
WARMUP = 3  # untimed SUMO steps first: the insertion, the first record (every radar read), first calls
REPEATS = 5  # rounds of every variant; each figure is their median (the host changes speed for seconds at a time)
STEP = 0.1  # [s] SUMO step
TAUS = (0.51, 0.55, 0.62, 0.52, 0.33, 0.48)  # [s] Table 6.1, repeated
VARIANTS = ("bare", "sumo-cacc", "bridge-rk4", "bridge-rk4-numpy", "bridge-exp", "bridge-floor")


FRONT = 19_550.5  # [m] the first leader; half a metre off the whole metres keeps every member off the junctions


def bench_scenario(n: int, steps: int) -> PlatoonScenario:
    """``n`` vehicles (a multiple of ten) in platoons of ten on the three-lane highway, 100 m apart per lane."""
    vehicles, leaders = [], {}
    for k in range(n // PLATOON):
        lane = k % 3
        front = FRONT - 100.0 * (k // 3)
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
            "duration": (steps + WARMUP) * STEP,
            "vehicles": vehicles,
            "initial": {"leader": {"position": FRONT, "speed": 8.0}, "leaders": leaders},
            "spacing": {"d_r": 5.0},
            "topology": {"preset": "pf"},
            "integrator": {"method": "rk4", "step": 0.002, "record_interval": (steps + WARMUP) * STEP},
            "sumo": {"network": "highway", "step_length": STEP},
        }
    )


def on_cacc(routes: str) -> str:
    """The route file ``routes`` with every vType on SUMO's CACC car-following model."""
    root = ET.fromstring(routes)
    for vtype in root.iter("vType"):
        vtype.set("carFollowModel", "CACC")
    return ET.tostring(root, encoding="unicode")


def sumo_ms_per_step(scenario: PlatoonScenario, steps: int, variant: str) -> float:
    """SUMO stepping the members with no bridge, the median of ``steps`` steps [ms]: ``bare``, ``sumo-cacc``
    or ``bridge-floor``."""
    problem = assemble(scenario)
    X, _ = problem.split(problem.initial_state())
    depart, speed = X[:, 0], X[:, 1]
    net = network(scenario.sumo.network)
    text = member_routes(scenario, net, depart, speed)
    if variant == "sumo-cacc":
        text = on_cacc(text)
    ids = scenario.ids
    with scratch_dir() as tmp:
        work = Path(tmp)
        routes = work / "members.rou.xml"
        routes.write_text(text, encoding="utf-8")
        # On SUMO's own car following the members, inserted at platoon spacing, brake hard in the first step:
        # a warning per member and round, none of it about the timings.
        world = SumoWorld.start(
            net_file=net.net_file,
            route_files=[*net.routes_files, routes],
            step_length=STEP,
            seed=1,
            work_dir=work,
            warnings=False,
        )
        try:
            world.step()  # inserts the members
            floor = variant == "bridge-floor"
            if floor:
                world.configure_members(ids)
            target = depart.copy()
            walls = []
            for _ in range(WARMUP + steps):
                start = time.perf_counter()
                if floor:
                    # The bridge's own per-member work without the on-board loops: land every member
                    # where a constant-speed model puts it.
                    target += speed * STEP
                    world.set_speeds(ids, (target - depart - world.odometers(ids)) / STEP)
                world.step()
                walls.append(time.perf_counter() - start)
            return float(np.median(walls[WARMUP:])) * 1e3
        finally:
            world.close()


@dataclass(frozen=True)
class BridgeTiming:
    """One bridge run's medians over its timed SUMO steps [ms], and one ratio taken step by step.

    ``sumo_part`` is the floor's work timed inside the bridge's own steps:
    SUMO's step, the odometer reads and the speed commands. A slow spell of
    the host stretches it and the rest of the same step alike, so
    ``over_sumo_part``, the median of each step's whole over its SUMO part,
    is the bridge's cost over the floor that the host's speed moves least.
    """

    ms: float
    onboard: float
    sumo_part: float
    over_sumo_part: float


def _timed(calls: list[float], f: Callable) -> Callable:
    """``f``, adding the seconds each call takes to the last entry of ``calls``."""

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return f(*args, **kwargs)
        finally:
            calls[-1] += time.perf_counter() - start

    return timed


def bridge_ms_per_step(n: int, steps: int, kernel: str = "compiled", method: str = "rk4") -> BridgeTiming:
    """The full bridge per SUMO step at ``n`` vehicles, the part spent in the on-board loops and SUMO's part.

    One run of :func:`bench_scenario`: after :data:`WARMUP` steps (the
    insertion, the first record, what the first step builds once per graph)
    each of ``steps`` SUMO steps is timed on its own, observation, on-board
    loops, commands and SUMO's step together; every figure is a median over
    them (:class:`BridgeTiming`). ``kernel`` is ``integrator.kernel``: the
    compiled on-board loop or numpy; ``method`` ``etdrk4`` takes one
    exponential step per SUMO step.
    """
    scenario = bench_scenario(n, steps)
    update = {"kernel": kernel, "method": method, **({"step": STEP} if method == "etdrk4" else {})}
    integ = scenario.integrator.model_copy(update=update)
    run = sumo_backend.BridgedRun(assemble(scenario.model_copy(update={"integrator": integ})))
    walls, onboard, sumo = [], [], []
    with scratch_dir() as tmp:
        world = sumo_backend.launch(run.bridge, run.net, Path(tmp))
        for name in ("step", "odometers", "set_speeds"):
            setattr(world, name, _timed(sumo, getattr(world, name)))
        try:
            for _ in range(WARMUP + steps):
                sumo.append(0.0)
                start, before = time.perf_counter(), run.bridge.onboard_s
                if reason := run.observe(world):
                    raise RuntimeError(f"bench run diverged: {reason}")
                run.step(world)
                walls.append(time.perf_counter() - start)
                onboard.append(run.bridge.onboard_s - before)
        finally:
            world.close()
    wall, part = np.array(walls[WARMUP:]), np.array(sumo[WARMUP:])
    return BridgeTiming(
        float(np.median(wall)) * 1e3,
        float(np.median(onboard[WARMUP:])) * 1e3,
        float(np.median(part)) * 1e3,
        float(np.median(wall / part)),
    )


BRIDGES = {  # variant: integrator.kernel, integrator.method
    "bridge-rk4": ("compiled", "rk4"),
    "bridge-rk4-numpy": ("numpy", "rk4"),
    "bridge-exp": ("compiled", "etdrk4"),
}


def measure(sizes: Sequence[int] = SIZES, steps: int = STEPS, repeats: int = REPEATS) -> tuple[list[dict], dict]:
    """Every variant at every size: the ``rows``, and per size and bridge variant the medians over the rounds
    of its on-board share, its SUMO part and its ratio to that part (:class:`BridgeTiming`), and of each
    round's ratio to that round's floor run (the goal "within 10 % of the floor" reads this one).

    A round times every variant once, one after the other, each round in another order, so that a slower
    spell of a shared machine falls on all of them alike. ``ms_per_step`` is the median over the rounds,
    ``ratio_vs_bare`` the median of each round's ratio to that round's bare SUMO.
    """
    rows, inside = [], {}
    # Loading the compiled kernel and ETDRK4's first matrix exponentials (once per process) is no per-step cost.
    bridge_ms_per_step(PLATOON, 1)
    bridge_ms_per_step(PLATOON, 1, method="etdrk4")
    for n in sizes:
        scenario = bench_scenario(n, steps)
        ms: dict[str, list[float]] = {v: [] for v in VARIANTS}
        timings: dict[str, list[BridgeTiming]] = {v: [] for v in BRIDGES}
        for r in range(repeats):
            for v in VARIANTS[r % len(VARIANTS) :] + VARIANTS[: r % len(VARIANTS)]:
                if v in BRIDGES:
                    timings[v].append(bridge_ms_per_step(n, steps, *BRIDGES[v]))
                    ms[v].append(timings[v][-1].ms)
                else:
                    ms[v].append(sumo_ms_per_step(scenario, steps, v))
        bare = np.array(ms["bare"])
        rows += [
            {
                "n": n,
                "variant": v,
                "ms_per_step": float(np.median(ms[v])),
                "ratio_vs_bare": float(np.median(np.array(ms[v]) / bare)),
            }
            for v in VARIANTS
        ]
        floor = np.array(ms["bridge-floor"])
        inside[n] = {
            v: {
                "onboard_ms": float(np.median([t.onboard for t in ts])),
                "sumo_part_ms": float(np.median([t.sumo_part for t in ts])),
                "ratio_vs_sumo_part": float(np.median([t.over_sumo_part for t in ts])),
                "ratio_vs_floor": float(np.median(np.array(ms[v]) / floor)),
            }
            for v, ts in timings.items()
        }
    return rows, inside


def run(as_json: bool = False, sizes: Sequence[int] = SIZES, steps: int = STEPS, repeats: int = REPEATS) -> int:
    """Print the per-step times and their ratios to bare SUMO for every size (multiples of ten vehicles), and
    what each bridge run measured inside its own steps."""
    rows, inside = measure(sizes, steps, repeats)
    if as_json:
        within = [{"n": n, "variant": v, **figures} for n, per in inside.items() for v, figures in per.items()]
        print(json.dumps({"rows": rows, "within_run": within}, indent=2))
        return 0
    print(
        f"SUMO step {STEP:g} s, platoons of {PLATOON}, predecessor following, on-board RK4 at 2 ms; "
        f"ms per step: the median of {steps} steps timed one by one, then of {repeats} rounds"
    )
    print(f"{'N':>6} " + " ".join(f"{v:>16}" for v in VARIANTS))
    for n in sizes:
        mine = {r["variant"]: r for r in rows if r["n"] == n}
        cells = " ".join(f"  {mine[v]['ms_per_step']:>7.2f} ({mine[v]['ratio_vs_bare']:>4.2f}x)" for v in VARIANTS)
        print(f"{n:>6} {cells}")
    print("(the median of each round's ratio to bare SUMO)")
    print("Inside each bridge run, step by step: its SUMO part (SUMO's step, odometer reads, speed commands: the")
    print("floor's work), the whole step over it, and the members' on-board loops; then the run over the floor's")
    print("run of the same round")
    header = f"{'SUMO part [ms]':>15} {'step / SUMO part':>17} {'on-board [ms]':>14} {'run / floor run':>16}"
    print(f"{'N':>6} {'variant':>16} {header}")
    for n in sizes:
        for v, f in inside[n].items():
            part, ratio, onboard = f["sumo_part_ms"], f["ratio_vs_sumo_part"], f["onboard_ms"]
            print(f"{n:>6} {v:>16} {part:>15.2f} {ratio:>16.2f}x {onboard:>14.2f} {f['ratio_vs_floor']:>15.2f}x")
    return 0
