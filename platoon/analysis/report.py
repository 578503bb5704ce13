"""One scenario's whole analysis, what ``platoon analyse`` prints and writes.

:func:`analyse` linearises the scenario's controller once and gives, per
platoon, the frequency-domain peaks and verdicts
(:mod:`platoon.analysis.verdict`), the sampled-data map of the V2V loop
(:mod:`platoon.analysis.sampled`) and, unless switched off, the time-domain
norms under the scenario's own leader input, an emergency brake and a
sinusoid (:mod:`platoon.analysis.timedomain`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from platoon.analysis.frequency import MEASURES, chains, grid, ratios, response
from platoon.analysis.linearise import linearise
from platoon.analysis.sampled import MAX_SLOTS, FollowerLoop, SampledMap, sampled_map, spectral_radius
from platoon.analysis.timedomain import DISTURBANCES, disturbance_input, simulate
from platoon.analysis.verdict import frequency_verdicts
from platoon.apps.platoon.assembly import assemble
from platoon.scenario.platoon import PlatoonScenario

DEFAULT_PERIODS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5)  # [s] beacon periods of the sampled-data map
DEFAULT_DELAYS = (0.0, 0.02, 0.05, 0.1, 0.2)  # [s] delays of the sampled-data map


class AnalyseOptions(BaseModel):
    """What to analyse; each field is a switch of ``platoon analyse``."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    frequency: float | None = Field(
        None, gt=0, description="frequency of the sinusoidal disturbance [Hz]; none: the verdict's peak frequency"
    )
    periods: list[float] | None = Field(None, min_length=1, description="beacon periods of the map [s]")
    delays: list[float] | None = Field(None, min_length=1, description="delays of the map [s]")
    time_domain: bool = Field(True, description="whether to simulate the disturbances")
    measure: str | None = Field(None, description=f"the verdict's measure: one of {', '.join(MEASURES)}")

    @field_validator("periods")
    @classmethod
    def _positive(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and min(v) <= 0:
            raise ValueError("every beacon period must be positive [s]")
        return v

    @field_validator("delays")
    @classmethod
    def _non_negative(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and min(v) < 0:
            raise ValueError("every delay must be non-negative [s]")
        return v

    @field_validator("measure")
    @classmethod
    def _known(cls, v: str | None) -> str | None:
        if v is not None and v not in MEASURES:
            raise ValueError(f"must be one of {', '.join(MEASURES)}")
        return v


@dataclass
class Analysis:
    """The analysis of one scenario: a JSON-ready document and what the figures need.

    Attributes
    ----------
    document : dict
        Everything, JSON-ready (``analysis.json``).
    omega : (W,) ndarray
        The frequency grid [rad/s].
    curves : list
        Per platoon its name and per measure the ratios over ``omega`` and the pairs' names.
    maps : list of (str, SampledMap)
    marks : list of (float, float)
        The scenario's own (beacon period, delay) where it communicates over V2V [s].
    time_rows : list
        Per disturbance and platoon a label and the peak ratios per quantity.
    """

    document: dict
    omega: np.ndarray
    curves: list = field(default_factory=list)
    maps: list[tuple[str, SampledMap]] = field(default_factory=list)
    marks: list[tuple[float, float]] = field(default_factory=list)
    time_rows: list = field(default_factory=list)

    def write(self, out: Path) -> list[str]:
        """``analysis.json`` and the figures into ``out``; the files' names."""
        from platoon.analysis import plots

        out.mkdir(parents=True, exist_ok=True)
        (out / "analysis.json").write_text(json.dumps(self.document, indent=2))
        names = ["analysis.json", plots.bode(out / "bode.png", self.omega, self.curves).name]
        names.append(plots.sampled(out / "sampled_map.png", self.maps, self.marks).name)
        if self.time_rows:
            names.append(plots.time_ratios(out / "time_ratios.png", self.time_rows).name)
        return names


def _num(x: float | None) -> float | str | None:
    if x is None or np.isnan(x):
        return None
    return "inf" if np.isinf(x) else float(x)


def analyse(scenario: PlatoonScenario, options: AnalyseOptions | None = None) -> Analysis:
    """Analyse a validated platoon scenario (module docstring)."""
    options = AnalyseOptions() if options is None else options
    problem = assemble(scenario)
    lin = linearise(problem)
    omega = grid()
    verdicts = frequency_verdicts(problem, lin, options.measure, omega)
    delay = verdicts[0].delay_s if verdicts else 0.0
    X = response(lin, omega, delay)
    comm = scenario.communication
    v2v = comm.mode == "v2v"
    periods = sorted(set(options.periods or DEFAULT_PERIODS) | ({comm.beacon_period} if v2v else set()))
    delays = sorted(set(options.delays or DEFAULT_DELAYS) | ({comm.delay} if v2v else set()))
    analysis = Analysis({}, omega)
    if v2v:
        analysis.marks.append((comm.beacon_period, comm.delay))
    platoons = []
    fol = problem.roles["followers"]
    for ch, verdict in zip(chains(problem), verdicts, strict=True):
        analysis.curves.append((ch.name, {m: ratios(lin, ch, X, m) for m in MEASURES}))
        loop = FollowerLoop.of(lin, fol[ch.followers])
        smap = sampled_map(loop, np.array(periods), np.array(delays), comm.extrapolate)
        analysis.maps.append((ch.name, smap))
        entry: dict[str, Any] = {"frequency": verdict.as_dict(), "sampled": smap.as_dict()}
        # A law on its own sensors only (ACC) has no communication loop: every period is trivially stable.
        entry["sampled"]["communicates"] = bool(np.abs(loop.A_comm).max(initial=0.0) > 0)
        entry["sampled"]["boundary_note"] = (
            "largest period below which every period on the grid is stable [s]; null: the smallest is unstable, "
            'or (computed: false) some period was not computed; "inf": every one is stable'
        )
        entry["sampled"]["boundary"] = [
            {"delay_s": float(d), "boundary_period_s": _num(b), "computed": bool(c)}
            for d, b, c in zip(smap.delays, smap.boundary, smap.computed, strict=True)
        ]
        if v2v:
            r = spectral_radius(loop, comm.beacon_period, comm.delay, comm.extrapolate)
            entry["sampled"]["scenario"] = {
                "beacon_period_s": comm.beacon_period,
                "delay_s": comm.delay,
                "spectral_radius": _num(r),
                "stable": None if np.isnan(r) else bool(r < 1.0),
            }
        platoons.append({"platoon": ch.name, **entry})
    doc: dict[str, Any] = {
        "scenario": scenario.name,
        "controller": scenario.controller.law,
        "topology": scenario.topology.preset or "links",
        "linearisation": {
            "states": lin.size,
            "cruise_speed_mps": float(lin.x0[problem.n_vehicles]),
            "controller_states_kept": lin.controller_states.tolist(),
            "controller_states_frozen": int(problem.controller.initial_state().size - lin.controller_states.size),
            "equilibrium_residual": lin.residual,
            "graph": "the communication graph at t = 0",
        },
        "delay_s": delay,
        "platoons": platoons,
    }
    if options.time_domain:
        doc["time_domain"] = _time_domain(scenario, verdicts, options, analysis)
    analysis.document = doc
    return analysis


def _time_domain(scenario: PlatoonScenario, verdicts, options: AnalyseOptions, analysis: Analysis) -> list[dict]:
    if options.frequency is not None:
        omega = 2 * np.pi * options.frequency
    else:
        omega = next((v.peaks[v.measure].omega_rad_s for v in verdicts if v.peaks[v.measure].omega_rad_s), 1.0)
    rows = []
    for kind in DISTURBANCES:
        if kind == "brake" and disturbance_input(scenario, kind) is None:
            why = "the leader starts at rest: nothing to brake from"
            rows.append({"disturbance": kind, "omega_rad_s": None, "status": "skipped", "message": why,
                         "window_from_s": 0.0, "platoons": []})  # fmt: skip
            continue
        result, per, t_from = simulate(scenario, kind, omega if kind == "sinusoid" else None)
        label = f"{kind} ({omega:.3g} rad/s)" if kind == "sinusoid" else kind
        row = {
            "disturbance": kind,
            "omega_rad_s": omega if kind == "sinusoid" else None,
            "status": str(result.status),
            "message": result.message,
            "window_from_s": t_from,
            "platoons": [],
        }
        for ch, norms in zip(chains(assemble(scenario)), per, strict=True):
            d = norms.as_dict()
            row["platoons"].append({"platoon": ch.name, **d})
            analysis.time_rows.append((f"{ch.name}: {label}", d["peak_ratio"]))
        rows.append(row)
    return rows


def _fmt(x: Any, spec: str = ".4g") -> str:
    return "-" if x is None else (x if isinstance(x, str) else format(x, spec))


def _bound(entry: dict) -> str:
    b = entry["boundary_period_s"]
    if not entry["computed"]:
        return f"not computed (over {MAX_SLOTS} packets in flight, or a matrix that overflows)"
    if b is None:
        return "none stable"
    return "all stable" if b == "inf" else f"{b:.4g} s"


def lines(doc: dict) -> list[str]:
    """The text ``platoon analyse`` prints of an analysis document."""
    out = [
        f"{doc['scenario']}: {doc['controller']} on {doc['topology']}, linearised at "
        f"{doc['linearisation']['cruise_speed_mps']:g} m/s ({doc['linearisation']['states']} states, "
        f"{doc['linearisation']['controller_states_frozen']} controller states frozen), delay {doc['delay_s']:g} s"
    ]
    for p in doc["platoons"]:
        f = p["frequency"]
        out.append(
            f"  platoon {p['platoon']}: {f['verdict']} ({f['measure']} peak {_fmt(f['peak'])} at "
            f"{_fmt(f['omega_rad_s'])} rad/s); rightmost pole {f['max_real_pole_rad_s']:.4g} rad/s "
            f"({f['internal_stability_of']})"
        )
        for m, pk in f["peaks"].items():
            out.append(
                f"    {m:<14} peak {_fmt(pk['peak']):>10} ({_fmt(pk['peak_db'], '+.3f')} dB) at "
                f"{_fmt(pk['omega_rad_s'])} rad/s, pair {_fmt(pk['pair'])}"
                + (" (at the grid's edge: may grow beyond it)" if pk["at_grid_edge"] else "")
            )
        s = p["sampled"]
        kind = "extrapolated" if s["extrapolate"] else "held"

        bounds = ", ".join(f"delay {b['delay_s']:g} s: {_bound(b)}" for b in s["boundary"])
        if not s["communicates"]:
            out.append("    sampled-data: the law reads nothing over communication, no V2V loop to break")
        else:
            out.append(f"    sampled-data ({kind} packets), largest stable beacon period per delay: {bounds}")
        if "scenario" in s:
            sc = s["scenario"]
            word = {True: "stable", False: "UNSTABLE", None: "not computed"}[sc["stable"]]
            out.append(
                f"    at the scenario's T = {sc['beacon_period_s']:g} s, delay {sc['delay_s']:g} s: {word} "
                f"(spectral radius {_fmt(sc['spectral_radius'])})"
            )
    for row in doc.get("time_domain", []):
        head = row["disturbance"] + (f" at {row['omega_rad_s']:.4g} rad/s" if row["omega_rad_s"] else "")
        out.append(f"  time domain, {head}: {row['status']}" + (f" ({row['message']})" if row["message"] else ""))
        for p in row["platoons"]:
            mx = p["max_peak_ratio"]
            out.append(
                f"    platoon {p['platoon']}: max peak ratio spacing {_fmt(mx['spacing_error'])}, "
                f"gap {_fmt(mx['gap_error'])}, acceleration {_fmt(mx['acceleration'])}"
            )
            out.append(f"      {'follower':<10} {'peak eps':>10} {'peak gap e':>10} {'peak a':>10} {'L2 eps':>10}")
            for r in p["per_follower"]:
                out.append(
                    f"      {r['id']:<10} {r['peak_spacing_error']:>10.4g} {r['peak_gap_error']:>10.4g} "
                    f"{r['peak_acceleration']:>10.4g} {r['l2_spacing_error']:>10.4g}"
                )
    return out
