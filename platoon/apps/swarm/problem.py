"""A tri-rotor swarm scenario (Chapter 5) assembled once per run: the UAV model, its linearisation, the design."""

from __future__ import annotations

import numpy as np

from platoon.apps.swarm.design import closed_loop_spectra, design_swarm, topology_eigenvalues
from platoon.core.design import check_feasible, input_complements
from platoon.errors import DesignError
from platoon.scenario.swarm import PARAMETERS, PlantSpec, SwarmScenario
from platoon.vehicles.trirotor import Fleet, TriRotor, rpm

FEASIBILITY_SAMPLES = 32


class SwarmProblem:
    """A swarm scenario assembled: the UAV model, its linearisation, the design and the graphs."""

    def __init__(self, sc: SwarmScenario) -> None:
        self.scenario = sc
        self.uav = TriRotor(
            mass=sc.uav.mass, arm=sc.uav.arm, inertia=tuple(sc.uav.inertia), k_f=sc.uav.k_f, k_d=sc.uav.k_d
        )
        hover = self.uav.hover_input
        hover_rpm = float(rpm(np.hypot(hover[:3], hover[3:]) ** 0.5).max())  # Remark 5.2.1
        if sc.uav.max_rpm is not None and sc.uav.max_rpm < hover_rpm:
            raise DesignError(
                f"uav.max_rpm = {sc.uav.max_rpm:g} rpm is below the model's hover speed of {hover_rpm:.4g} rpm: "
                "its motors cannot hold its weight"
            )
        # The true UAVs: none when they are the model in still air, so that a perfect-model run flies
        # the model's own equations, bit for bit the thesis's runs.
        self.fleet = (
            Fleet(tuple(plant_uavs(sc)), sc.disturbance.wind.coefficient)
            if sc.plant != PlantSpec() or sc.disturbance.active
            else None
        )
        d = self.uav.design
        self.A, self.B, self.C = d["A_r"], d["B_r"], d["C_r"]
        des = sc.design
        graphs = sc.graphs()
        self.gains = design_swarm(
            self.A,
            self.B,
            self.C,
            np.diag(des.Q),
            np.diag(des.R),
            graphs,
            sc.leader,
            np.diag(des.Q_obs),
            np.diag(des.R_obs),
            des.c,
            None if des.disturbance_observer is None else np.diag(des.disturbance_observer.Q),
            self.B @ d["R"],  # U^{-1} B_c: the outputs' accelerations, Eq. (5.34)
        )
        tracking, observer = closed_loop_spectra(
            self.A, self.B, self.C, self.gains, topology_eigenvalues(graphs, sc.leader)
        )
        self.spectra = {"max_real_tracking": float(tracking.max()), "max_real_observer": float(observer.max())}
        self.B_tilde, B_bar = input_complements(self.B)
        times = np.linspace(0.0, sc.duration, FEASIBILITY_SAMPLES)
        h, h_dot = self.offsets(times)
        check_feasible(self.A, B_bar, np.swapaxes(h, 0, 1), np.swapaxes(h_dot, 0, 1), sc.uavs, "(5.55)")
        self.blocks = []
        for g in graphs:
            l1, l2, _ = g.partition([sc.leader])
            self.blocks.append((l1.toarray(), l2.toarray()))

    def blocks_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """L + G and the pinning column of the topology in force (switched every period)."""
        k = int(np.floor(t / self.scenario.switch_period + 1e-9)) % len(self.blocks)
        return self.blocks[k]

    def offsets(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """h_i(t) and dh_i/dt of the rotating hexagon in the coordinates of Eq. (5.46), (..., N, 12) each."""
        f = self.scenario.formation
        t = np.asarray(t, float)
        n = len(self.scenario.uavs)
        a = f.omega * t[..., None] + 2 * np.pi * np.arange(n) / n
        r, w = f.radius, f.omega
        c, s = np.cos(a), np.sin(a)
        z, o = np.zeros_like(a), np.ones_like(a)
        h = np.stack([-r * w * s, r * w * c, z, z, z, w * o, z, z, a + np.pi, r * c, r * s, f.height * o], axis=-1)
        h_dot = np.stack([-r * w * w * c, -r * w * w * s, z, z, z, z, z, z, w * o, -r * w * s, r * w * c, z], axis=-1)
        return h, h_dot


def plant_uavs(sc: SwarmScenario) -> list[TriRotor]:
    """The true UAV of each ``sc.uavs``: its value (``plant.uavs``, ``plant.values`` or ``uav``) times 1 + its errors.

    A UAV's relative error is the swarm's ``plant.relative``, plus its own in
    ``plant.uavs``, plus its draw of ``plant.spread``.
    """
    pl, model = sc.plant, sc.uav
    n = len(sc.uavs)
    draws = {name: np.zeros(n) for name in PARAMETERS}
    if pl.spread is not None:
        rng = np.random.default_rng(pl.spread.seed)
        std = pl.spread.std
        for name in PARAMETERS:  # a fixed order: one seed gives the same draws whatever the list's order
            if name not in pl.spread.parameters:
                continue
            if pl.spread.distribution == "uniform":
                draws[name] = rng.uniform(-std * 3.0**0.5, std * 3.0**0.5, n)
            else:
                draws[name] = np.clip(rng.normal(0.0, std, n), -3 * std, 3 * std)

    out = []
    for i, uav in enumerate(sc.uavs):

        def base(name: str, uav: str = uav) -> float:
            given = pl.value_of(uav, name)
            return getattr(model, name) if given is None else given

        scale = {name: 1.0 + pl.relative_of(uav, name)[0] + draws[name][i] for name in ("mass", "arm", "k_f", "k_d")}
        sx, sy, sz = (1.0 + r + draws["inertia"][i] for r in pl.relative_of(uav, "inertia"))
        ixx, iyy, izz, iyz = base("inertia")
        out.append(
            TriRotor(
                mass=base("mass") * scale["mass"],
                arm=base("arm") * scale["arm"],
                inertia=(ixx * sx, iyy * sy, izz * sz, iyz * np.sqrt(sy * sz)),
                k_f=base("k_f") * scale["k_f"],
                k_d=base("k_d") * scale["k_d"],
            )
        )
    return out


def plant_record(pr: SwarmProblem) -> dict:
    """The model the controller is designed on and the true UAVs flown, as the metrics record them."""

    def params(u: TriRotor) -> dict:
        return {"mass": u.mass, "inertia": list(u.inertia), "arm": u.arm, "k_f": u.k_f, "k_d": u.k_d}

    sc = pr.scenario
    assert pr.fleet is not None
    return {
        "model": {**params(pr.uav), "servo_delay": sc.uav.servo_delay},
        "plant": {
            "servo_delay": sc.plant_servo_delay,
            "drag": pr.fleet.drag,
            "uavs": {name: params(u) for name, u in zip(sc.uavs, pr.fleet.uavs, strict=True)},
        },
    }


def design_summary(problem: SwarmProblem) -> dict:
    """What ``platoon gains`` prints: K, c and the observer gain F of Sec. 5.3."""
    return problem.gains.as_dict()
