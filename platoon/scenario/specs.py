"""Specs shared by several scenario kinds: ids, links, signals, linear and unicycle agents, shapes.

Every spec is data: it names a shape or a model and gives its parameters;
nothing in it is executed, and turning it into the objects a simulation uses
is the assembly step's work (``platoon.apps``), never validation's.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

from platoon.core.integrate import ADAPTIVE_METHODS
from platoon.core.signals import check_pieces, check_window
from platoon.vehicles.unicycle import DOUBLE_INTEGRATOR_A, DOUBLE_INTEGRATOR_B

_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_CONTROL_BUT_TAB_NEWLINE = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")


def _refuse(chars: re.Pattern[str], what: str) -> BeforeValidator:
    """A validator that names the first control character of a text and where it is.

    It runs before the field's own pattern so that a NUL byte gets this message, not the pattern's.
    """

    def check(value: Any) -> Any:
        if isinstance(value, str) and (bad := chars.search(value)):
            raise ValueError(f"{what} contains the control character {bad[0]!r} at index {bad.start()}")
        return value

    return BeforeValidator(check)


# Names, ids and free text refuse control characters: PostgreSQL stores no NUL in text, and a
# terminal, a log line or a file name would show or take the others wrongly.
Id = Annotated[
    str,
    _refuse(_CONTROL, "an id"),
    Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.:-]+$"),
]
Line = Annotated[str, _refuse(_CONTROL, "a one-line text")]
"""One line of text (a name, a title): no control character, tab and newline included."""
Text = Annotated[str, _refuse(_CONTROL_BUT_TAB_NEWLINE, "a text")]
"""Free text (a description): tabs and newlines, no other control character."""
Matrix = list[list[float]]


def _listed(value: Any) -> Any:
    """A YAML or JSON array as the tuple a fixed-length field holds: strict validation takes no list for one."""
    return tuple(value) if isinstance(value, list) else value


Triple = Annotated[tuple[float, float, float], BeforeValidator(_listed)]
"""Three numbers, given as an array."""
Quadruple = Annotated[tuple[float, float, float, float], BeforeValidator(_listed)]
"""Four numbers, given as an array."""
IntPair = Annotated[tuple[int, int], BeforeValidator(_listed)]
"""Two integers, given as an array."""
MAX_STATE = 1e6
"""Largest magnitude of a component of an agent's initial state or input in a tracking or containment scenario,
or of a swarm's leader state [its model's units: m, m/s, rad, rad/s for the swarm]: a float still resolves
1e-10 of a unit there. From 1e300 on the adaptive solver's first
step overflows, and it spends its whole step budget at t = 0 (400,000 LSODA steps, 42 s, for
``hu2020-fcc-satellites`` with ``initial.high = 1e300``)."""
StateValue = Annotated[float, Field(ge=-MAX_STATE, le=MAX_STATE)]
"""A component of an agent's initial state or input, within :data:`MAX_STATE`."""


class Strict(BaseModel):
    """Unknown fields are errors: a typo must not silently fall back to a default; every float is finite; a
    number is a number, not ``true`` or ``"5"``."""

    # NaN and infinities are refused in every float field: a non-finite mass or signal parameter
    # would only show as a non-finite state after the run had started. Strict: YAML reads `yes` and
    # `on` as true, which lax validation took as the number 1 (`duration: yes` ran for 1 s).
    model_config = ConfigDict(extra="forbid", populate_by_name=True, allow_inf_nan=False, strict=True)


def one_of(value: str, names: list[str], what: str) -> str:
    """``value`` when it is one of ``names``; else the error that names the known ones (for field validators)."""
    if value not in names:
        raise ValueError(f"unknown {what} {value!r}; known: {names}")
    return value


def refuse_duplicates(field: str, ids: list[str]) -> None:
    """Raise naming ``field`` when an id occurs twice (one pass over the ids)."""
    seen: set[str] = set()
    dup: set[str] = set()
    for i in ids:
        (dup if i in seen else seen).add(i)
    if dup:
        raise ValueError(f"{field}: duplicate ids {sorted(dup)}")


class LinkSpec(Strict):
    """A directed link: ``to`` receives ``from``'s state."""

    sender: Id = Field(alias="from")
    receiver: Id = Field(alias="to")
    weight: float = Field(1.0, gt=0, description="a_ij or pinning gain g_i [-]")


class PiecewiseConstantSpec(Strict):
    kind: Literal["piecewise_constant"] = "piecewise_constant"
    times: list[float] = Field(description="switching times [s], increasing")
    values: list[float] = Field(description="one more value than times [m/s^2]")

    @model_validator(mode="after")
    def _pieces(self) -> PiecewiseConstantSpec:
        check_pieces(self.times, len(self.values), 1)
        return self


class PiecewiseLinearSpec(Strict):
    kind: Literal["piecewise_linear"]
    times: list[float] = Field(description="knot times [s], increasing")
    values: list[float] = Field(description="value at each knot [m/s^2]")

    @model_validator(mode="after")
    def _pieces(self) -> PiecewiseLinearSpec:
        check_pieces(self.times, len(self.values), 0)
        return self


class SinusoidSpec(Strict):
    kind: Literal["sinusoid"]
    amplitude: float = Field(description="[m/s^2]")
    omega_rad_s: float = Field(gt=0, description="angular frequency [rad/s]")
    phase_rad: float = Field(0.0, description="[rad]")
    start_s: float = Field(0.0, ge=0, description="switch-on time [s]")
    stop_s: float | None = Field(None, description="switch-off time [s]; none: never")

    @model_validator(mode="after")
    def _window(self) -> SinusoidSpec:
        if self.stop_s is not None:
            check_window(self.start_s, self.stop_s)
        return self


SignalSpec = Annotated[PiecewiseConstantSpec | PiecewiseLinearSpec | SinusoidSpec, Field(discriminator="kind")]


class DynamicsSpec(Strict):
    """Linear agent dynamics Eq. (3.1) / (4.1) and the virtual leader's feedback K_1 of Eq. (4.2)."""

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
    """Agents evenly spaced in phase on one harmonic shape: agent k gets ``phase0 + 2 pi k / count``."""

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


GroupShapeSpec = Annotated[RingSpec | LineSpec, Field(discriminator="kind")]


class VectorInputSpec(Strict):
    """A piecewise-constant vector input: ``values[k]`` on ``times[k-1] <= t < times[k]``."""

    kind: Literal["piecewise_constant"] = "piecewise_constant"
    times: list[float] = Field(default_factory=list, description="switching times [s], increasing")
    values: list[list[StateValue]] = Field(description="one more vector than times, m components each")


class UniformInitial(Strict):
    """Every component of every agent uniform in ``(low, high)``, from ``seed``."""

    mode: Literal["uniform"] = "uniform"
    low: StateValue = -10.0
    high: StateValue = 10.0
    seed: int = Field(0, ge=0)


class GivenInitial(Strict):
    mode: Literal["given"]
    states: dict[Id, list[StateValue]]


AgentsInitialSpec = Annotated[UniformInitial | GivenInitial, Field(discriminator="mode")]


class AdaptiveIntegratorSpec(Strict):
    method: str = Field("LSODA", description="a scipy solve_ivp method, or rk4")
    step: float = Field(0.001, gt=0, description="rk4 step [s]")
    record_interval: float = Field(0.1, gt=0, description="[s]")
    rtol: float = Field(1e-7, gt=0)
    atol: float = Field(1e-9, gt=0)

    @field_validator("method")
    @classmethod
    def _known_method(cls, v: str) -> str:
        # No etdrk4: the tracking and containment protocols' sign functions and weights have no linear part
        # to split off (platoon.core.expint.SplitRHS).
        return one_of(v, ["rk4", *ADAPTIVE_METHODS], "method")


class UnicycleSpec(Strict):
    """Sec. 3.4.1's robots: the agents are unicycles linearised to double integrators."""

    v_max: float = Field(10.0, gt=0, description="velocity limit [m/s]")
    v_eps: float = Field(0.05, gt=0, description="regularisation of the v = 0 singularity [m/s]")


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
