"""``platoon bench ode``: throughput of the ode backend (compiled, numpy, ETDRK4) and python-control beside it.

Every number comes from one invocation on one machine; only ratios measured
side by side mean anything on a shared, noisy host. The kernel's throughput
at each size is the median of :data:`REPEATS` rounds over all the sizes.
"""

from __future__ import annotations

import json
import time

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem, assemble
from platoon.apps.platoon.linear import ExponentialSplit
from platoon.backends.toolkit import record_times
from platoon.core.expint import Fallback
from platoon.core.integrate import integrate
from platoon.scenario.load import validate
from platoon.scenario.platoon import PlatoonScenario

TAUS = (0.55, 0.62, 0.52, 0.33, 0.48)  # [s] Table 6.1's followers, repeated along long platoons
MASSES = (1837.0, 1942.0, 1764.0, 1029.0, 1688.0)  # [kg]
SIZES = (10, 100, 1_000, 10_000, 100_000)  # vehicles, leader included
NUMPY_SIZES = (10, 100, 1_000, 10_000)  # the numpy path beside the kernel (at 100,000 it takes minutes)
PC_SIZES = (10, 50)
DURATION = 2.0  # [s]
STEP = 0.001  # [s]
PC_RTOLS = (1e-6, 1e-11)  # python-control runs: a usual tolerance, and one that nears RK4's accuracy
REPEATS = 3  # rounds of the kernel's sizes; each figure is their median (one round moved about 10 %)
ETD_VEHICLES = 1_000  # [vehicles] in platoons of ETD_PLATOON
ETD_PLATOON = 10  # [vehicles] per platoon, leader included
ETD_STEP = 0.1  # [s] ETDRK4's step
ETD_RK4_STEP = 0.002  # [s] the default RK4 step it is compared with
ETD_DURATION = 4.0  # [s] simulated by each; the leaders accelerate on 0.5 s <= t < 1.5 s


def bench_scenario(n: int, kernel: str = "compiled") -> PlatoonScenario:
    """A predecessor-following platoon of ``n`` vehicles with the built-in's gains.

    The leader accelerates at 1 m/s^2 on 0.5 s <= t < 1.5 s so that the
    errors are non-zero and the comparison means something. ``kernel`` is
    ``integrator.kernel``.
    """
    vehicles = [{"id": "v0", "mass": 1753.0, "tau": 0.51}]
    vehicles += [{"id": f"v{k}", "mass": MASSES[(k - 1) % 5], "tau": TAUS[(k - 1) % 5]} for k in range(1, n)]
    return validate(
        {
            "name": f"bench-pf-{n}",
            "duration": DURATION,
            "vehicles": vehicles,
            "leader_input": {"kind": "piecewise_constant", "times": [0.5, 1.5], "values": [0.0, 1.0, 0.0]},
            "spacing": {"d_r": 5.0},
            "topology": {"preset": "pf"},
            "integrator": {"method": "rk4", "step": STEP, "record_interval": 0.01, "kernel": kernel},
        }
    )


def platoons_scenario(n: int, platoon: int) -> PlatoonScenario:
    """``n`` vehicles in predecessor-following platoons of ``platoon``, each leader 500 m ahead of the last."""
    vehicles, leaders = [], {}
    for k in range(n // platoon):
        name = f"p{k}"
        if k:
            leaders[name] = {"position": 200.0 + 500.0 * k, "speed": 8.0}
        vehicles += [
            {"id": f"{name}v{j}", "platoon": name, "mass": 1500.0, "tau": TAUS[(k + j) % len(TAUS)]}
            for j in range(platoon)
        ]
    return validate(
        {
            "name": f"bench-etd-{n}",
            "duration": ETD_DURATION,
            "vehicles": vehicles,
            "initial": {"leader": {"position": 200.0, "speed": 8.0}, "leaders": leaders},
            "leader_input": {"kind": "piecewise_constant", "times": [0.5, 1.5], "values": [0.0, 1.0, 0.0]},
            "spacing": {"d_r": 5.0},
            "topology": {"preset": "pf"},
            "integrator": {"method": "etdrk4", "step": ETD_STEP, "record_interval": ETD_STEP},
        }
    )


def etdrk4_against_rk4(n: int = ETD_VEHICLES, platoon: int = ETD_PLATOON) -> dict:
    """Wall time per 0.1 s simulated of ETDRK4 at :data:`ETD_STEP` and RK4 at :data:`ETD_RK4_STEP`, one process.

    Both integrate the same assembled problem over :data:`ETD_DURATION` with
    records every :data:`ETD_STEP`. ETDRK4 runs twice: ``etdrk4_first_run_ms_per_0p1s`` includes building its
    coefficients, ``etdrk4_ms_per_0p1s`` (and ``speedup``) finds them built. ``max_abs_diff_m`` is the largest
    position difference between ETDRK4 and RK4 [m].
    """
    problem = assemble(platoons_scenario(n, platoon))
    rec = record_times(ETD_DURATION, ETD_STEP)
    y0 = problem.initial_state()
    breaks = problem.breakpoints
    split = ExponentialSplit(problem)
    walls = []
    # The first run builds the coefficients (one matrix exponential per distinct platoon and step), the second
    # finds them built: what every later graph and run of the same platoons costs.
    for _ in range(2):
        start = time.perf_counter()
        etd = integrate(
            split.piece,
            (0.0, ETD_DURATION),
            y0,
            rec,
            method="etdrk4",
            step=ETD_STEP,
            breakpoints=breaks,
            fallback=Fallback(problem.scenario.integrator.fallback_step),
        )
        walls.append(time.perf_counter() - start)
    start = time.perf_counter()
    rk4 = integrate(problem.piece, (0.0, ETD_DURATION), y0, rec, method="rk4", step=ETD_RK4_STEP, breakpoints=breaks)
    rk4_s = time.perf_counter() - start
    per = ETD_DURATION / 0.1
    diff = np.abs(problem.split(etd.y)[0][..., 0] - problem.split(rk4.y)[0][..., 0]).max()
    return {
        "n": n,
        "platoon": platoon,
        "etdrk4_step_s": ETD_STEP,
        "rk4_step_s": ETD_RK4_STEP,
        "etdrk4_ms_per_0p1s": 1e3 * walls[1] / per,
        "etdrk4_first_run_ms_per_0p1s": 1e3 * walls[0] / per,
        "rk4_ms_per_0p1s": 1e3 * rk4_s / per,
        "speedup": rk4_s / walls[1],
        "max_abs_diff_m": float(diff),
    }


def simulate_rk4(problem: PlatoonProblem) -> tuple[float, np.ndarray, np.ndarray]:
    """Wall time [s], record times and states of the project's RK4 run."""
    sc = problem.scenario
    rec = record_times(sc.duration, sc.integrator.record_interval)
    breaks = problem.leader_input.breakpoints
    y0 = problem.initial_state()
    start = time.perf_counter()
    res = integrate(problem.piece, (0.0, sc.duration), y0, rec, method="rk4", step=STEP, breakpoints=breaks)
    return time.perf_counter() - start, res.t, res.y


def reference_positions(problem: PlatoonProblem, t: np.ndarray) -> np.ndarray:
    """Positions from scipy's DOP853 at tight tolerances, the yardstick of both runs' accuracy."""
    sc = problem.scenario
    res = integrate(
        problem.piece,
        (0.0, sc.duration),
        problem.initial_state(),
        t,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        breakpoints=problem.leader_input.breakpoints,
    )
    return problem.split(res.y)[0][..., 0]


def simulate_python_control(problem: PlatoonProblem, t_eval: np.ndarray, rtol: float) -> tuple[float, np.ndarray]:
    """The same platoon built the way python-control invites: one ``nlsys`` per vehicle, interconnected.

    Each follower is Eq. (6.1) under Eq. (6.2) and (6.6) with predecessor
    following; ``input_output_response`` integrates the interconnection with
    scipy's RK45 at relative tolerance ``rtol`` (``atol = rtol / 100`` [m]).
    """
    import control as ct

    fleet, g = problem.fleet, problem.controller.designs[0]
    n = problem.n_vehicles
    d_r = problem.scenario.spacing.d_r
    w = problem.leader_input

    def leader_update(t, x, u, params):
        b = fleet.linearising_input(np.atleast_1d(w.value(t)), x[1:2], x[2:3])
        return [x[1], x[2], fleet.jerk(x[1:2], x[2:3], b)[0]]

    def follower(k: int):
        sub = slice(k, k + 1)
        fl = type(fleet)(*(getattr(fleet, f)[sub] for f in fleet.__dataclass_fields__))

        def update(t, x, u, params):
            e = np.array([x[0] - u[0] + d_r, x[1] - u[1], x[2] - u[2]])
            ke = float(g.K @ e)
            uk = x[3] * x[2] / g.tau0 + g.phi * ke
            b = fl.linearising_input(np.array([uk]), x[1:2], x[2:3])
            return [x[1], x[2], fl.jerk(x[1:2], x[2:3], b)[0], g.rho * x[2] / g.tau0 * ke]

        return ct.nlsys(
            update,
            lambda t, x, u, params: x[:3],
            inputs=["p_in", "v_in", "a_in"],
            outputs=["p", "v", "a"],
            states=4,
            name=f"v{k}",
        )

    systems = [
        ct.nlsys(leader_update, lambda t, x, u, params: x, inputs=0, outputs=["p", "v", "a"], states=3, name="v0")
    ]
    systems += [follower(k) for k in range(1, n)]
    connections = [[f"v{k}.{q}_in", f"v{k - 1}.{q}"] for k in range(1, n) for q in ("p", "v", "a")]
    outputs = [f"v{k}.p" for k in range(n)]
    # The tail's speed and acceleration feed no one: said so, python-control does not warn about them.
    tail = [f"v{n - 1}.v", f"v{n - 1}.a"]
    plant = ct.interconnect(systems, connections=connections, inplist=[], outlist=outputs, ignore_outputs=tail)

    X, xi = problem.split(problem.initial_state())
    x0 = list(X[0]) + [val for k in range(1, n) for val in (*X[k], xi[k - 1])]
    start = time.perf_counter()
    resp = ct.input_output_response(
        plant,
        t_eval,
        0,
        x0,
        t_eval=t_eval,
        solve_ivp_method="RK45",
        solve_ivp_kwargs={"rtol": rtol, "atol": 1e-2 * rtol},
    )
    wall = time.perf_counter() - start
    states = np.asarray(resp.states)
    positions = np.concatenate([states[0:1], states[3::4]])
    return wall, positions.T


def throughput(sizes: tuple[int, ...], kernel: str, repeats: int = 1) -> list[dict]:
    """``{n, vehicle_steps_per_s, wall_s}`` of the RK4 run at each size, on ``integrator.kernel``; the wall is
    the median of ``repeats`` rounds, each of which runs every size once."""
    problems = {n: assemble(bench_scenario(n, kernel)) for n in sizes}
    walls: dict[int, list[float]] = {n: [] for n in sizes}
    for _ in range(repeats):
        for n in sizes:
            walls[n].append(simulate_rk4(problems[n])[0])
    rows = []
    for n in sizes:
        wall = float(np.median(walls[n]))
        rows.append({"n": n, "vehicle_steps_per_s": n * round(DURATION / STEP) / wall, "wall_s": wall})
    return rows


def run(as_json: bool = False, repeats: int = REPEATS) -> int:
    """Print throughput per size, on the compiled kernel (median of ``repeats`` rounds) and on numpy, and the
    python-control comparison."""
    # Loading the compiled kernel (once per process) is no part of any size's throughput.
    throughput((10,), "compiled")
    rows = throughput(SIZES, "compiled", repeats)
    numpy_rows = throughput(NUMPY_SIZES, "numpy")
    etd = etdrk4_against_rk4()
    comparisons = []
    try:
        import control  # noqa: F401
    except ImportError:
        control_missing = "python-control is not installed: pip install 'platoon[bench]'"
    else:
        control_missing = ""
        for n in PC_SIZES:
            problem = assemble(bench_scenario(n))
            wall_ours, t, y = simulate_rk4(problem)
            X, _ = problem.split(y)
            p_ref = reference_positions(problem, t)
            for rtol in PC_RTOLS:
                wall_pc, p_pc = simulate_python_control(problem, t, rtol)
                comparisons.append(
                    {
                        "n": n,
                        "rtol": rtol,
                        "ratio": wall_pc / wall_ours,
                        "max_abs_diff": float(np.abs(p_pc - X[..., 0]).max()),
                        "ours_s": wall_ours,
                        "python_control_s": wall_pc,
                        "ours_error_m": float(np.abs(X[..., 0] - p_ref).max()),
                        "python_control_error_m": float(np.abs(p_pc - p_ref).max()),
                    }
                )
    if as_json:
        out = {"rows": rows, "numpy_rows": numpy_rows, "etdrk4": etd, "python_control": comparisons}
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"ode backend, predecessor following, {DURATION:g} s at {STEP * 1e3:g} ms steps (RK4); the kernel's "
        f"figures the median of {repeats} rounds"
    )
    print(f"{'N':>8} {'vehicle-steps/s':>16} {'wall [s]':>10} {'numpy path':>16} {'kernel / numpy':>15}")
    slow = {r["n"]: r for r in numpy_rows}
    for r in rows:
        other = slow.get(r["n"])
        beside = f"{other['vehicle_steps_per_s']:>16.3e} {other['wall_s'] / r['wall_s']:>15.1f}" if other else ""
        print(f"{r['n']:>8} {r['vehicle_steps_per_s']:>16.3e} {r['wall_s']:>10.3f} {beside}")
    print(
        f"\netdrk4 at {etd['etdrk4_step_s']:g} s against rk4 at {etd['rk4_step_s'] * 1e3:g} ms, N = {etd['n']} in "
        f"platoons of {etd['platoon']}: {etd['etdrk4_ms_per_0p1s']:.3g} against {etd['rk4_ms_per_0p1s']:.3g} ms per "
        f"0.1 s simulated ({etd['speedup']:.1f} x; its first run, building its coefficients, "
        f"{etd['etdrk4_first_run_ms_per_0p1s']:.3g} ms), largest |dp| {etd['max_abs_diff_m']:.2e} m"
    )
    if control_missing:
        print(control_missing)
        return 0
    print("\nagainst python-control input_output_response (per-vehicle nlsys, scipy RK45)")
    print(
        f"{'N':>6} {'rtol':>7} {'ours [s]':>9} {'p-c [s]':>8} {'ratio':>7} {'max |dp| [m]':>13} "
        f"{'our error [m]':>14} {'p-c error [m]':>14}"
    )
    for c in comparisons:
        print(
            f"{c['n']:>6} {c['rtol']:>7.0e} {c['ours_s']:>9.3f} {c['python_control_s']:>8.3f} {c['ratio']:>7.1f} "
            f"{c['max_abs_diff']:>13.2e} {c['ours_error_m']:>14.2e} {c['python_control_error_m']:>14.2e}"
        )
    print("errors: largest position difference to scipy DOP853 at rtol = atol = 1e-12")
    return 0
