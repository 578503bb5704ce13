"""String stability in the time domain: simulated disturbances and how they grow from vehicle to vehicle.

Each disturbance replaces the leaders' input w_0 (Eq. (6.20)) and runs the
scenario through :func:`platoon.run` on its own backend; per follower the
peak and L2 norms of its spacing error, predecessor-gap error and
acceleration are taken over a window, and their ratios between consecutive
vehicles (accelerations from the leader on, errors from the second follower
on) are the time-domain counterpart of :mod:`platoon.analysis.frequency`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from platoon.analysis.frequency import chains
from platoon.apps.platoon.assembly import PlatoonProblem, assemble
from platoon.errors import DesignError
from platoon.results import RunResult
from platoon.run import run
from platoon.scenario.load import load_scenario
from platoon.scenario.platoon import PlatoonScenario
from platoon.statuses import RunStatus

Disturbance = Literal["scenario", "brake", "sinusoid"]
DISTURBANCES: tuple[Disturbance, ...] = ("scenario", "brake", "sinusoid")
BRAKE_START_S = 5.0  # [s] when the emergency brake begins
BRAKE_DURATION_S = 2.0  # [s] how long the leader brakes at its largest deceleration
SINE_AMPLITUDE = 0.01  # [m/s^2] small, so that even an amplifying string of tens of vehicles meets no limit
STEADY_PERIODS = 3  # [-] periods of the sinusoid at the end of the run over which amplitudes are taken
QUANTITIES = ("spacing_error", "gap_error", "acceleration")


def disturbance_input(scenario: PlatoonScenario, kind: Disturbance, omega_rad_s: float | None = None) -> dict | None:
    """The leader-input spec of a disturbance (None: the scenario's own).

    ``brake``: piecewise-constant at ``-max_brake`` of the first leader
    (its vehicle spec, the class's default filled in) from
    :data:`BRAKE_START_S` for :data:`BRAKE_DURATION_S`, or until it would
    stop from its initial speed if sooner, then 0; None as well where the
    leader starts at rest (nothing to brake from).
    ``sinusoid``: :data:`SINE_AMPLITUDE` at ``omega_rad_s`` [rad/s] from t = 0.
    """
    if kind == "scenario":
        return None
    if kind == "brake":
        lead = scenario.vehicles[0]
        init = scenario.initial
        speed = init.leaders.get(lead.platoon, init.leader).speed
        span = min(BRAKE_DURATION_S, speed / float(lead.max_brake))
        if span <= 0:
            return None
        return {
            "kind": "piecewise_constant",
            "times": [BRAKE_START_S, BRAKE_START_S + span],
            "values": [0.0, -float(lead.max_brake), 0.0],
        }
    if omega_rad_s is None or not omega_rad_s > 0:
        raise ValueError("a sinusoidal disturbance needs a positive omega_rad_s")
    return {"kind": "sinusoid", "amplitude": SINE_AMPLITUDE, "omega_rad_s": float(omega_rad_s)}


@dataclass(frozen=True)
class Norms:
    """Per follower of one platoon (platoon order), and the ratios of consecutive vehicles.

    Attributes
    ----------
    followers : list of str
    peak, l2 : dict of str to (m,) ndarray
        Per quantity (:data:`QUANTITIES`): sup |y| [m or m/s^2] and sqrt(integral y^2 dt) over the window.
    peak_ratio, l2_ratio : dict of str to (pairs,) ndarray
        Consecutive ratios: accelerations from ``1/0`` (the leader's included), errors from ``2/1``.
    leader_peak, leader_l2 : float
        The leader's acceleration norms.
    """

    followers: list[str]
    peak: dict[str, np.ndarray]
    l2: dict[str, np.ndarray]
    peak_ratio: dict[str, np.ndarray]
    l2_ratio: dict[str, np.ndarray]
    leader_peak: float
    leader_l2: float

    def max_ratio(self, quantity: str, norm: str = "peak") -> float | None:
        r = (self.peak_ratio if norm == "peak" else self.l2_ratio)[quantity]
        return float(np.nanmax(r)) if np.isfinite(r).any() else None

    def as_dict(self) -> dict:
        rows = []
        for k, vid in enumerate(self.followers):
            row: dict[str, Any] = {"id": vid}
            for q in QUANTITIES:
                row[f"peak_{q}"] = float(self.peak[q][k])
                row[f"l2_{q}"] = float(self.l2[q][k])
            rows.append(row)
        return {
            "per_follower": rows,
            "leader_peak_acceleration": self.leader_peak,
            "peak_ratio": {q: _json(self.peak_ratio[q]) for q in QUANTITIES},
            "l2_ratio": {q: _json(self.l2_ratio[q]) for q in QUANTITIES},
            "max_peak_ratio": {q: self.max_ratio(q) for q in QUANTITIES},
            "max_l2_ratio": {q: self.max_ratio(q, "l2") for q in QUANTITIES},
        }


def _ratio(x: np.ndarray) -> np.ndarray:
    return x[1:] / np.where(x[:-1] > 0, x[:-1], np.nan)


def _json(x: np.ndarray) -> list[float | None]:
    """A ratio of zero responses is NaN, which JSON cannot hold: null."""
    return [None if np.isnan(v) else float(v) for v in x]


def norms(problem: PlatoonProblem, result: RunResult, t_from: float = 0.0) -> list[Norms]:
    """Every platoon's :class:`Norms` from a run's trajectory (columns ``eps``, ``p``, ``v``, ``a``) on
    ``t >= t_from`` [s]."""
    tr = result.trajectory
    keep = tr.t >= t_from
    t = tr.t[keep]
    cols = tr.columns
    X = np.stack([cols["p"][keep], cols["v"][keep], cols["a"][keep]], axis=-1)
    fol = problem.roles["followers"]
    series = {
        "spacing_error": cols["eps"][keep][:, fol],
        "gap_error": problem.gap_errors(X),
        "acceleration": cols["a"][keep][:, fol],
    }

    def l2(y: np.ndarray) -> np.ndarray:
        return np.sqrt(np.trapezoid(y**2, t, axis=0)) if t.size > 1 else np.zeros(y.shape[1:])

    out = []
    for ch in chains(problem):
        peak = {q: np.abs(series[q][:, ch.followers]).max(axis=0, initial=0.0) for q in QUANTITIES}
        energy = {q: l2(series[q][:, ch.followers]) for q in QUANTITIES}
        lead_a = cols["a"][keep][:, ch.leader_vehicle]
        lead_peak, lead_l2 = float(np.abs(lead_a).max(initial=0.0)), float(l2(lead_a[:, None])[0])
        peak_ratio, l2_ratio = {}, {}
        for q in QUANTITIES:
            if q == "acceleration":
                peak_ratio[q] = _ratio(np.concatenate([[lead_peak], peak[q]]))
                l2_ratio[q] = _ratio(np.concatenate([[lead_l2], energy[q]]))
            else:
                peak_ratio[q], l2_ratio[q] = _ratio(peak[q]), _ratio(energy[q])
        ids = [problem.ids[v] for v in ch.vehicles[1:]]
        out.append(Norms(ids, peak, energy, peak_ratio, l2_ratio, lead_peak, lead_l2))
    return out


def simulate(
    scenario: PlatoonScenario,
    kind: Disturbance,
    omega_rad_s: float | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> tuple[RunResult, list[Norms], float]:
    """Run ``scenario`` under a disturbance; its result, every platoon's norms and the window's start [s].

    Under a sinusoid the norms are taken over the last :data:`STEADY_PERIODS`
    periods, where the response is periodic (a stable loop's transient has
    died away when the run is long enough); otherwise over the whole run.
    """
    changes = dict(overrides or {})
    spec = disturbance_input(scenario, kind, omega_rad_s)
    if spec is not None:
        changes["leader_input"] = spec
    sc = load_scenario(scenario, changes) if changes else scenario
    result = run(sc, plots=False)
    if result.status == RunStatus.REFUSED:
        raise DesignError(result.message)  # no samples to measure: the analysis is refused as the run was
    t_from = 0.0
    if kind == "sinusoid":
        t_from = max(0.0, sc.duration - STEADY_PERIODS * 2 * np.pi / float(omega_rad_s))
    return result, norms(assemble(sc), result, t_from), t_from
