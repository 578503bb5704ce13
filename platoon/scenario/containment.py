"""Pydantic schema of a two-layer formation-containment scenario (Chapter 4).

Agents are linear, ``x' = A x + B u`` (Eq. 4.1); a virtual leader runs
``x' = (A + B K_1) x + B u_{N+1}`` (Eq. 4.2); leaders form ``h_i(t)`` around it
and followers converge into the leaders' convex hull. Formation references
are named shapes with exact derivatives, never expressions.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from platoon.core.graph import CommGraph
from platoon.core.signals import Constant, Harmonic
from platoon.scenario.schema import Id, LinkSpec, refuse_duplicates
from platoon.vehicles.unicycle import DOUBLE_INTEGRATOR_A, DOUBLE_INTEGRATOR_B

Matrix = list[list[float]]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class DynamicsSpec(Strict):
    """Agent dynamics Eq. (4.1) and the virtual leader's feedback K_1 of Eq. (4.2)."""

    A: Matrix = Field(description="(n, n) state matrix")
    B: Matrix = Field(description="(n, m) input matrix, full column rank")
    K1: Matrix | None = Field(None, description="(m, n) virtual-leader feedback; none: zero")

    @model_validator(mode="after")
    def _shapes(self) -> DynamicsSpec:
        A, B = np.asarray(self.A, float), np.asarray(self.B, float)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"dynamics.A: must be square, got shape {A.shape}")
        if B.ndim != 2 or B.shape[0] != A.shape[0]:
            raise ValueError(f"dynamics.B: needs {A.shape[0]} rows, got shape {B.shape}")
        if np.linalg.matrix_rank(B) != B.shape[1]:
            raise ValueError("dynamics.B: must have full column rank")
        if self.K1 is not None and np.asarray(self.K1, float).shape != (B.shape[1], A.shape[0]):
            raise ValueError(f"dynamics.K1: must be {B.shape[1]} x {A.shape[0]}")
        return self

    @property
    def n(self) -> int:
        return len(self.A)

    @property
    def m(self) -> int:
        return len(self.B[0])

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``A, B, K1`` as arrays."""
        A, B = np.asarray(self.A, float), np.asarray(self.B, float)
        K1 = np.zeros((B.shape[1], A.shape[0])) if self.K1 is None else np.asarray(self.K1, float)
        return A, B, K1


class DesignSpec(Strict):
    """Theorem 4.3.1's parameters."""

    Q: Matrix = Field(description="(n, n) ARE weight, positive definite")
    R: Matrix = Field(description="(m, m) ARE weight, positive definite")
    mu: float = Field(gt=0, description="leaders' robustness gain, Eq. (4.6)")
    eta: float = Field(gt=0, description="followers' robustness gain, Eq. (4.7)")
    sigma: float = Field(0.0, ge=0, description="bound on the virtual leader's input, Assumption 4.2.1")
    boundary_layer: float = Field(
        0.01, ge=0, description="width of f(.)'s boundary layer in B^T P xi units; 0: the exact sign function"
    )
    c0: float = Field(0.0, ge=0, description="initial coupling weights c_i(0), c-hat_i(0)")


class HarmonicShape(Strict):
    """``h_j(t) = amplitudes[j] sin(omega t + phase + offsets[j])`` (exact derivative)."""

    kind: Literal["harmonic"] = "harmonic"
    amplitudes: list[float]
    omega: float = Field(description="[rad/s]")
    phase: float = Field(0.0, description="[rad]")
    offsets: list[float] = Field(default_factory=list, description="per component [rad]; default 0")


class StaticShape(Strict):
    """A constant offset ``h_i``."""

    kind: Literal["static"]
    value: list[float]


Shape = Annotated[HarmonicShape | StaticShape, Field(discriminator="kind")]


class RingSpec(Strict):
    """Leaders evenly spaced in phase on one harmonic shape: leader k gets ``phase0 + 2 pi k / count``."""

    kind: Literal["ring"] = "ring"
    amplitudes: list[float]
    omega: float = Field(description="[rad/s]")
    phase0: float = Field(0.0, description="[rad]")
    offsets: list[float] = Field(default_factory=list)


class LineSpec(Strict):
    """Agents on a line: the k-th gets the static offset ``origin + k * step``."""

    kind: Literal["line"]
    origin: list[float]
    step: list[float]


class VectorInputSpec(Strict):
    """A piecewise-constant vector input: ``values[k]`` on ``times[k-1] <= t < times[k]``."""

    kind: Literal["piecewise_constant"] = "piecewise_constant"
    times: list[float] = Field(default_factory=list, description="switching times [s], increasing")
    values: list[list[float]] = Field(description="one more vector than times, m components each")


class PerLeaderSpec(Strict):
    """One shape per leader id (leaders not named keep h_i = 0)."""

    kind: Literal["per_leader"]
    shapes: dict[str, Shape]


class NoFormationSpec(Strict):
    """h_i = 0 for every leader: consensus on, or containment around, the virtual leader."""

    kind: Literal["none"]


FormationSpec = Annotated[RingSpec | LineSpec | PerLeaderSpec | NoFormationSpec, Field(discriminator="kind")]
GroupShapeSpec = Annotated[RingSpec | LineSpec, Field(discriminator="kind")]


def group_shapes(spec: RingSpec | LineSpec, members: list[str]) -> dict[str, Harmonic | Constant]:
    """Each member's h_i for a ring (phases ``phase0 + 2 pi k / count``) or a line of agents."""
    if isinstance(spec, RingSpec):
        return {
            a: Harmonic(
                tuple(spec.amplitudes), spec.omega, spec.phase0 + 2 * np.pi * k / len(members), tuple(spec.offsets)
            )
            for k, a in enumerate(members)
        }
    origin, step = np.asarray(spec.origin, float), np.asarray(spec.step, float)
    return {a: Constant(tuple(origin + k * step)) for k, a in enumerate(members)}


class UniformInitial(Strict):
    """Every component of every agent uniform in ``(low, high)``, from ``seed``."""

    mode: Literal["uniform"] = "uniform"
    low: float = -10.0
    high: float = 10.0
    seed: int = Field(0, ge=0)


class GivenInitial(Strict):
    mode: Literal["given"]
    states: dict[str, list[float]]


InitialSpec = Annotated[UniformInitial | GivenInitial, Field(discriminator="mode")]


class AdaptiveIntegratorSpec(Strict):
    method: str = Field("LSODA", description="a scipy solve_ivp method, or rk4")
    step: float = Field(0.001, gt=0, description="rk4 step [s]")
    record_interval: float = Field(0.1, gt=0, description="[s]")
    rtol: float = Field(1e-7, gt=0)
    atol: float = Field(1e-9, gt=0)


class UnicycleSpec(Strict):
    """Sec. 3.4.1's robots: the agents are unicycles linearised to double integrators."""

    v_max: float = Field(10.0, gt=0, description="velocity limit [m/s]")
    v_eps: float = Field(0.05, gt=0, description="regularisation of the v = 0 singularity [m/s]")


class ContainmentMetricsSpec(Strict):
    hull_tol: float = Field(1e-3, gt=0, description="a follower this close to the hull counts as inside")
    hull_coords: list[int] | None = Field(None, description="state indices the hull is taken in; none: all")
    settle_tol: float = Field(0.05, gt=0, description="error norm below which the run counts as settled")


def design_problems(dynamics: DynamicsSpec, Q: Matrix, R: Matrix, agents: str) -> list[str]:
    """Shape and definiteness of the ARE weights, and whether unicycles fit the dynamics."""
    n, m = dynamics.n, dynamics.m
    out = []
    for name, mat, shape in (("design.Q", Q, (n, n)), ("design.R", R, (m, m))):
        arr = np.asarray(mat, float)
        if arr.shape != shape:
            out.append(f"{name}: must be {shape[0]} x {shape[1]}, got {arr.shape}")
        elif np.linalg.eigvalsh(0.5 * (arr + arr.T)).min() <= 0:
            out.append(f"{name}: must be positive definite")
    if agents == "unicycle" and not (
        np.array_equal(np.asarray(dynamics.A, float), DOUBLE_INTEGRATOR_A)
        and np.array_equal(np.asarray(dynamics.B, float), DOUBLE_INTEGRATOR_B)
    ):
        out.append("dynamics: unicycles linearise to the double integrator of Sec. 3.4.1 ([x, v_x, y, v_y])")
    return out


class ContainmentScenario(Strict):
    """Two-layer formation-containment, Eq. (4.6)-(4.8)."""

    kind: Literal["containment"]
    name: str = Field("custom", max_length=128)
    title: str = Field("", max_length=256)
    description: str = Field("", max_length=4000)
    backend: Literal["ode"] = "ode"
    duration: float = Field(gt=0, description="[s]")
    dynamics: DynamicsSpec
    agents: Literal["linear", "unicycle"] = Field("linear", description="the agents' physical model")
    unicycle: UnicycleSpec = UnicycleSpec()
    design: DesignSpec
    virtual_leader: Id = "vl"
    virtual_leader_state: list[float] = Field(description="x_{N+1}(0)")
    virtual_leader_input: VectorInputSpec | None = Field(None, description="u_{N+1}(t); none: zero")
    leaders: list[Id] = Field(min_length=1)
    followers: list[Id] = Field(default_factory=list)
    links: list[LinkSpec]
    formation: FormationSpec = NoFormationSpec(kind="none")
    initial: InitialSpec = UniformInitial()
    integrator: AdaptiveIntegratorSpec = AdaptiveIntegratorSpec()
    metrics: ContainmentMetricsSpec = ContainmentMetricsSpec()

    @property
    def ids(self) -> list[str]:
        """Followers, then leaders, then the virtual leader (the order of Eq. (4.3))."""
        return [*self.followers, *self.leaders, self.virtual_leader]

    def graph(self) -> CommGraph:
        return CommGraph(tuple(self.ids), {(lk.sender, lk.receiver): lk.weight for lk in self.links})

    def shapes(self) -> dict[str, Harmonic | Constant]:
        """Each leader's h_i as a signal with its exact derivative."""
        f = self.formation
        zero = Constant((0.0,) * self.dynamics.n)
        out: dict[str, Harmonic | Constant] = dict.fromkeys(self.leaders, zero)
        if isinstance(f, RingSpec | LineSpec):
            out.update(group_shapes(f, self.leaders))
        elif isinstance(f, PerLeaderSpec):
            for lid, shape in f.shapes.items():
                if isinstance(shape, HarmonicShape):
                    out[lid] = Harmonic(tuple(shape.amplitudes), shape.omega, shape.phase, tuple(shape.offsets))
                else:
                    out[lid] = Constant(tuple(shape.value))
        return out

    @model_validator(mode="after")
    def _consistent(self) -> ContainmentScenario:
        n, m = self.dynamics.n, self.dynamics.m
        problems = []
        ids = self.ids
        refuse_duplicates("leaders", ids)
        problems += design_problems(self.dynamics, self.design.Q, self.design.R, self.agents)
        if len(self.virtual_leader_state) != n:
            problems.append(f"virtual_leader_state: needs {n} components")
        known = set(ids)
        leaders, followers = set(self.leaders), set(self.followers)
        for k, lk in enumerate(self.links):
            for end, name in (("from", lk.sender), ("to", lk.receiver)):
                if name not in known:
                    problems.append(f"links.{k}.{end}: unknown agent {name!r}")
            # Assumption 4.2.2: leaders hear leaders or the virtual leader; followers hear
            # leaders or followers; the virtual leader hears nobody.
            if lk.receiver == self.virtual_leader:
                problems.append(f"links.{k}.to: the virtual leader hears nobody (Assumption 4.2.2)")
            elif lk.receiver in leaders and lk.sender in followers:
                problems.append(
                    f"links.{k}: leader {lk.receiver!r} may not hear follower {lk.sender!r} (Assumption 4.2.2)"
                )
            elif lk.receiver in followers and lk.sender == self.virtual_leader:
                problems.append(
                    f"links.{k}: follower {lk.receiver!r} may not hear the virtual leader (Assumption 4.2.2)"
                )
        f = self.formation
        if isinstance(f, RingSpec) and len(f.amplitudes) != n:
            problems.append(f"formation.amplitudes: needs {n} components")
        if isinstance(f, LineSpec) and not len(f.origin) == len(f.step) == n:
            problems.append(f"formation: origin and step need {n} components")
        vi = self.virtual_leader_input
        if vi is not None and (len(vi.values) != len(vi.times) + 1 or any(len(v) != m for v in vi.values)):
            problems.append(f"virtual_leader_input: needs one more value than times, {m} components each")
        if isinstance(f, PerLeaderSpec):
            for lid, shape in f.shapes.items():
                if lid not in leaders:
                    problems.append(f"formation.shapes.{lid}: not a leader")
                size = len(shape.amplitudes) if isinstance(shape, HarmonicShape) else len(shape.value)
                if size != n:
                    problems.append(f"formation.shapes.{lid}: needs {n} components")
        if isinstance(self.initial, GivenInitial):
            for aid in [*self.followers, *self.leaders]:
                state = self.initial.states.get(aid)
                if state is None or len(state) != n:
                    problems.append(f"initial.states.{aid}: needs {n} components")
        if not self.design.eta >= self.design.mu >= self.design.sigma:
            problems.append(
                f"design: condition (4.17) needs eta >= mu >= sigma, got eta = {self.design.eta:g}, "
                f"mu = {self.design.mu:g}, sigma = {self.design.sigma:g}"
            )
        if problems:
            raise ValueError("\n".join(problems))
        graph = self.graph()
        among_leaders = graph.subgraph([*self.leaders, self.virtual_leader])
        lost = among_leaders.unreachable_from([self.virtual_leader])
        # Leaders that hear nobody are the containment special case of Remark 4.2.1, not a broken 4.3.1.
        if lost and any(r in leaders for _, r in among_leaders.weights):
            raise ValueError(
                f"links: Assumption 4.3.1 fails: leaders {lost} have no path from the virtual leader through leaders"
            )
        lost = [a for a in graph.unreachable_from(self.leaders) if a in followers]
        if lost:
            raise ValueError(f"links: Assumption 4.3.2 fails: followers {lost} have no path from any leader")
        return self
