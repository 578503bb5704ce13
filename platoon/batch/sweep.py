"""Sweep files: a base scenario, the axes that vary it, seeds per point and the metrics to collect.

A sweep is validated with pydantic, then *planned*: every point is resolved
into a full scenario and validated before anything runs, so that a typo in a
path or a value the schema refuses costs nothing but the refusal, which names
the axis, the point and the field. Points are the product of the blocks
``list`` (whole override sets), ``zip`` (paired values), ``grid`` (every
combination) and ``random`` (seeded draws), in that order; each point runs
once per seed, every seed field of the scenario set to that seed.

A task's key is a digest of its resolved scenario: two tasks with one key are
one simulation, and a batch folder that already holds a key's row skips it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from platoon.errors import BudgetError, ScenarioError
from platoon.scenario.base import MAX_ERRORS
from platoon.scenario.limits import Limits
from platoon.scenario.load import load_scenario, read_mapping, read_source
from platoon.scenario.specs import Strict

BUILTIN_SWEEPS_DIR = Path(__file__).with_name("builtins")
MAX_TASKS = 100_000
"""Tasks a sweep may plan on the command line; the service has its own limit."""
_SET_PREFIX = re.compile(r"^--set [^:]+: ")  # the override's own words; a sweep names its axis instead
MAX_SEED = 2**31 - 1
"""The largest seed a list may give: SUMO's ``--seed`` is a C int, the narrowest seed field."""
INTEGER_BOUND = 2**62  # what numpy's 64-bit integer draws take, the endpoint included
MAX_AXIS_VALUES = 10_000
"""Values one axis may list: a grid's size is checked as a product before any point is built."""


class RandomAxis(Strict):
    """One randomly drawn axis: ``dist`` and its parameters.

    ``uniform`` on ``[low, high)``, ``normal`` (``mean``, ``std``),
    ``lognormal`` (``mean``, ``std`` of the logarithm), ``integers`` on
    ``[low, high]`` and ``choice`` among ``values``.
    """

    dist: Literal["uniform", "normal", "lognormal", "integers", "choice"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = Field(None, ge=0)
    values: list[Any] | None = Field(None, min_length=1, max_length=MAX_AXIS_VALUES)

    @model_validator(mode="after")
    def _parameters(self) -> RandomAxis:
        need = {
            "uniform": ("low", "high"),
            "integers": ("low", "high"),
            "normal": ("mean", "std"),
            "lognormal": ("mean", "std"),
            "choice": ("values",),
        }[self.dist]
        given = {k for k in ("low", "high", "mean", "std", "values") if getattr(self, k) is not None}
        if set(need) != given:
            raise ValueError(
                f"dist {self.dist!r} takes exactly {', '.join(need)} (got {', '.join(sorted(given)) or 'none'})"
            )
        if self.low is not None and self.high is not None and not self.low <= self.high:
            raise ValueError(f"low ({self.low:g}) must not exceed high ({self.high:g})")
        if self.dist == "integers" and not (float(self.low).is_integer() and float(self.high).is_integer()):
            raise ValueError("dist 'integers' needs whole numbers for low and high")
        if self.dist == "integers" and not -INTEGER_BOUND <= self.low <= self.high <= INTEGER_BOUND:
            raise ValueError(f"dist 'integers' draws within +-{INTEGER_BOUND:.4g} (64-bit integers)")
        if self.dist == "uniform" and not np.isfinite(self.high - self.low):
            raise ValueError("dist 'uniform' needs high - low to be finite")
        return self

    def draw(self, rng: np.random.Generator, n: int) -> list[Any]:
        """``n`` draws, as plain Python values (a scenario holds no numpy scalars)."""
        if self.dist == "uniform":
            return rng.uniform(self.low, self.high, n).tolist()
        if self.dist == "normal":
            return rng.normal(self.mean, self.std, n).tolist()
        if self.dist == "lognormal":
            return rng.lognormal(self.mean, self.std, n).tolist()
        if self.dist == "integers":
            return rng.integers(int(self.low), int(self.high), n, endpoint=True).tolist()
        picks = rng.integers(0, len(self.values), n)
        return [self.values[int(k)] for k in picks]


class RandomBlock(Strict):
    """``samples`` points drawn from ``seed``, each axis independently."""

    samples: int = Field(ge=1, le=MAX_TASKS)
    seed: int = Field(0, ge=0)
    axes: dict[str, RandomAxis] = Field(min_length=1)


def _axis_lists(value: dict[str, list[Any]], block: str) -> dict[str, list[Any]]:
    for path, values in value.items():
        if not values:
            raise ValueError(f"{path}: an axis needs at least one value")
        if len(values) > MAX_AXIS_VALUES:
            raise ValueError(f"{path}: {len(values)} values; at most {MAX_AXIS_VALUES} per axis")
    if block == "zip" and len({len(v) for v in value.values()}) > 1:
        lengths = ", ".join(f"{p}: {len(v)}" for p, v in value.items())
        raise ValueError(f"zip pairs values by position, so every list needs the same length ({lengths})")
    return value


class SweepSpec(Strict):
    """A sweep file, as :func:`load_sweep` reads it (see the module's docstring).

    ``seeds`` is a count (seeds ``0 .. seeds-1``) or the list of seeds; each
    is written into every field named ``seed`` of the resolved scenario, or
    only into ``seed_fields`` when given. ``metrics`` are the run metrics
    that become columns of the results table; empty means every scalar one.
    """

    name: str = Field("sweep", min_length=1, max_length=128, pattern=r"^[A-Za-z0-9_.-]+$")
    title: str = Field("", max_length=500)
    base: str | dict[str, Any] = Field(description="a built-in scenario, a scenario file, a stored id, or a mapping")
    backend: str | None = Field(None, description="replaces the base scenario's backend")
    set: dict[str, Any] = Field(default_factory=dict, description="dotted path -> value for every point, as --set")
    list_: list[dict[str, Any]] = Field(default_factory=list, alias="list", max_length=MAX_AXIS_VALUES)
    zip_: dict[str, list[Any]] = Field(default_factory=dict, alias="zip")
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    random: RandomBlock | None = None
    seeds: int | list[int] = Field(1, description="per point: a count, or the seeds themselves")
    seed_fields: list[str] | None = Field(None, description="dotted paths the seed is written to; default: all")
    metrics: list[str] = Field(default_factory=list, max_length=1000)

    @field_validator("zip_")
    @classmethod
    def _zip(cls, v: dict[str, list[Any]]) -> dict[str, list[Any]]:
        return _axis_lists(v, "zip")

    @field_validator("grid")
    @classmethod
    def _grid(cls, v: dict[str, list[Any]]) -> dict[str, list[Any]]:
        return _axis_lists(v, "grid")

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: int | list[int]) -> int | list[int]:
        if isinstance(v, int) and not 1 <= v <= MAX_TASKS:
            raise ValueError(f"a count of seeds between 1 and {MAX_TASKS}")
        if isinstance(v, list):
            if not v or len(v) > MAX_TASKS:
                raise ValueError(f"between 1 and {MAX_TASKS} seeds")
            if any(not 0 <= s <= MAX_SEED for s in v) or len(set(v)) != len(v):
                raise ValueError(f"seeds are distinct, from 0 to {MAX_SEED}")
        return v

    @model_validator(mode="after")
    def _one_owner(self) -> SweepSpec:
        owners: dict[str, str] = {}
        for block, paths in self.axes_by_block().items():
            for path in paths:
                if path in owners and owners[path] != block:
                    raise ValueError(f"{block}.{path}: already varied by {owners[path]}")
                owners[path] = block
        return self

    def axes_by_block(self) -> dict[str, list[str]]:
        """The varied paths of each block, in the blocks' order."""
        listed: list[str] = []
        for entry in self.list_:
            listed += [p for p in entry if p not in listed]
        return {
            "list": listed,
            "zip": list(self.zip_),
            "grid": list(self.grid),
            "random": list(self.random.axes) if self.random else [],
        }

    def axes(self) -> list[str]:
        """Every varied path, one column each in the results."""
        return [p for paths in self.axes_by_block().values() for p in paths]

    def seed_values(self) -> list[int]:
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    def n_points(self) -> int:
        """Points before any is built: the product of the blocks' sizes."""
        sizes = [
            len(self.list_) or 1,
            len(next(iter(self.zip_.values()))) if self.zip_ else 1,
            math.prod(len(v) for v in self.grid.values()),
            self.random.samples if self.random else 1,
        ]
        return math.prod(sizes)

    def points(self) -> Iterator[dict[str, Any]]:
        """Each point's overrides, ``{path: value}``, in the plan's order."""
        listed = self.list_ or [{}]
        zipped = [dict(zip(self.zip_, vals, strict=True)) for vals in zip(*self.zip_.values(), strict=True)] or [{}]
        gridded = [dict(zip(self.grid, vals, strict=True)) for vals in itertools.product(*self.grid.values())]
        drawn: list[dict[str, Any]] = [{}]
        if self.random is not None:
            rng = np.random.default_rng(self.random.seed)
            columns = {path: axis.draw(rng, self.random.samples) for path, axis in self.random.axes.items()}
            drawn = [{p: columns[p][k] for p in columns} for k in range(self.random.samples)]
        for a, b, c, d in itertools.product(listed, zipped, gridded, drawn):
            yield {**a, **b, **c, **d}


@dataclass(frozen=True)
class Task:
    """One simulation of a sweep: a point at one seed, resolved.

    Attributes
    ----------
    index : int
        Place in the plan (the results table's order).
    point : int
        Index of its point; tasks of one point differ by seed only.
    values : dict
        The axes' values at this point (``path -> value``).
    seed : int
        Written into every seed field.
    scenario : dict
        The resolved scenario, what a worker validates and runs.
    key : str
        Digest of ``scenario``: the same scenario has the same key in any sweep.
    """

    index: int
    point: int
    values: dict[str, Any]
    seed: int
    scenario: dict[str, Any]
    key: str


@dataclass
class Plan:
    """A sweep with every task resolved and validated."""

    spec: SweepSpec
    axes: list[str]
    tasks: list[Task]
    metrics: list[str]
    kind: str
    base_name: str
    seed_fields: list[str] = field(default_factory=list)

    def unique(self) -> dict[str, Task]:
        """One task per key, the first of each (the rest are the same simulation)."""
        out: dict[str, Task] = {}
        for task in self.tasks:
            out.setdefault(task.key, task)
        return out

    def describe(self) -> dict[str, Any]:
        """What ``batch.json`` records of the plan."""
        return {
            "name": self.spec.name,
            "title": self.spec.title,
            "base": self.base_name,
            "kind": self.kind,
            "axes": self.axes,
            "seeds": self.spec.seed_values(),
            "seed_fields": self.seed_fields,
            "metrics": self.metrics,
            "points": len({t.point for t in self.tasks}),
            "tasks": len(self.tasks),
            "simulations": len(self.unique()),
            "sweep": self.spec.model_dump(mode="json", by_alias=True),
        }


def scenario_key(resolved: Mapping[str, Any]) -> str:
    """A stable digest of a resolved scenario (sorted keys, exact floats)."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def builtin_sweeps() -> dict[str, Path]:
    """The sweeps that ship with the package, by name."""
    return {p.stem: p for p in sorted(BUILTIN_SWEEPS_DIR.glob("*.yaml"))}


def read_sweep(source: str | Path | Mapping[str, Any]) -> tuple[dict[str, Any], Path | None]:
    """The raw mapping of a built-in sweep, a YAML / JSON file or a mapping, and the folder its ``base`` is
    relative to."""
    if isinstance(source, Mapping):
        return dict(source), None
    path = builtin_sweeps().get(str(source), Path(source))
    if not path.is_file():
        raise ScenarioError(
            [("", f"{str(source)!r} is neither a built-in sweep (see 'platoon list sweeps') nor a file")]
        )
    data = read_mapping(path)
    if "name" not in data and path.parent != BUILTIN_SWEEPS_DIR:
        data["name"] = path.stem
    return data, path.parent


def parse_sweep(data: Mapping[str, Any]) -> SweepSpec:
    """Validate a sweep's mapping; a :class:`ScenarioError` names each bad field."""
    try:
        return SweepSpec.model_validate(dict(data))
    except ValidationError as exc:
        problems = []
        for err in exc.errors(include_url=False, include_context=False)[:MAX_ERRORS]:
            loc = [str(s) for s in err["loc"] if not str(s).startswith("function-")]
            problems.append(
                (
                    ".".join(loc).replace("list_", "list").replace("zip_", "zip"),
                    err["msg"].removeprefix("Value error, "),
                )
            )
        raise ScenarioError(problems) from None


def seed_paths(node: Any, prefix: str = "") -> Iterator[str]:
    """Dotted paths of every integer field named ``seed`` in a resolved scenario."""
    if isinstance(node, Mapping):
        for key, value in node.items():
            path = f"{prefix}{key}"
            if key == "seed" and isinstance(value, int) and not isinstance(value, bool):
                yield path
            else:
                yield from seed_paths(value, path + ".")
    elif isinstance(node, list):
        for k, value in enumerate(node):
            yield from seed_paths(value, f"{prefix}{k}.")


def _point_words(values: Mapping[str, Any]) -> str:
    words = ", ".join(f"{p}={v!r}" for p, v in values.items())
    return words if len(words) <= 200 else words[:197] + "..."


def _blame(spec: SweepSpec, field_path: str, values: Mapping[str, Any]) -> str:
    """The axis (``grid.controller.phi``) a refused field belongs to; the point's every axis where none does."""
    owners = {p: block for block, paths in spec.axes_by_block().items() for p in paths if p in values}
    for path, block in owners.items():
        if field_path == path or field_path.startswith(path + ".") or path.startswith(field_path + "."):
            return f"{block}.{path}"
    return ", ".join(f"{block}.{path}" for path, block in owners.items()) or "set"


def plan(
    spec: SweepSpec,
    *,
    folder: Path | None = None,
    stored: Callable[[str], Mapping[str, Any] | None] | None = None,
    limits: Limits | None = None,
    max_tasks: int = MAX_TASKS,
    files: bool = True,
) -> Plan:
    """Resolve and validate every task of a sweep before anything runs.

    Parameters
    ----------
    spec
        The validated sweep.
    folder
        Where a relative ``base`` file is looked up (the sweep file's folder).
    stored
        Looks up a stored scenario by id (the service's database); a ``base``
        that is neither a built-in nor a file is tried there.
    limits
        Every point's budget (:func:`platoon.load_scenario`'s ``limits``).
    max_tasks
        Tasks the sweep may have, checked from the blocks' sizes before any
        point is built.
    files
        Whether a ``base`` may name a file; a service, whose clients never
        name its files, says False.

    Raises
    ------
    ScenarioError
        The base, ``set``, or some point is refused; each problem names the
        axis, the point and the field.
    """
    n_seeds = len(spec.seed_values())
    total = spec.n_points() * n_seeds
    if total > max_tasks:
        reason = f"the sweep has {total} tasks ({spec.n_points()} points x {n_seeds} seeds); at most {max_tasks}"
        raise BudgetError([("", reason)])
    base, base_name = _base(spec, folder, stored, files)
    try:
        resolved = load_scenario(base, spec.set, backend=spec.backend, limits=limits).resolved()
    except ScenarioError as exc:
        named = [(f"base {base_name}" if not p else f"set.{p}" if p in spec.set else p, r) for p, r in exc.problems]
        raise type(exc)(named) from None
    # A seed the sweep itself sets or varies is the user's: the seeds per point leave it alone.
    chosen = {p for p in (*spec.set, *spec.axes()) if p.rsplit(".", 1)[-1] == "seed"}
    if spec.seed_fields is None:
        seed_fields = [p for p in seed_paths(resolved) if p not in chosen]
    else:
        seed_fields = list(spec.seed_fields)
        known = set(seed_paths(resolved))
        problems = [
            (f"seed_fields.{k}", f"{p!r} is not a seed field of the scenario")
            for k, p in enumerate(seed_fields)
            if p not in known
        ]
        problems += [
            (f"seed_fields.{k}", f"{p!r} is set or varied by the sweep itself")
            for k, p in enumerate(seed_fields)
            if p in chosen
        ]
        if problems:
            raise ScenarioError(problems)
    tasks: list[Task] = []
    problems: list[tuple[str, str]] = []
    over_budget = False  # a point over the run's limits is a BudgetError, as one run over them is
    seeds = spec.seed_values()
    for point, values in enumerate(spec.points()):
        for seed in seeds:
            overrides = {**values, **dict.fromkeys(seed_fields, seed)}
            try:
                scenario = load_scenario(resolved, overrides, limits=limits).resolved()
            except ScenarioError as exc:
                over_budget = over_budget or isinstance(exc, BudgetError)
                for field_path, reason in exc.problems:
                    where = _blame(spec, field_path, values)
                    reason = _SET_PREFIX.sub("", reason)
                    problems.append((where, f"point {point} ({_point_words(values)}): {field_path}: {reason}"))
                break
            tasks.append(Task(len(tasks), point, dict(values), seed, scenario, scenario_key(scenario)))
        if len(problems) >= MAX_ERRORS:
            break
    if problems:
        raise (BudgetError if over_budget else ScenarioError)(problems[:MAX_ERRORS])
    return Plan(
        spec, spec.axes(), tasks, list(spec.metrics), str(resolved.get("kind", "platoon")), base_name, seed_fields
    )


def _base(
    spec: SweepSpec, folder: Path | None, stored: Callable[[str], Mapping[str, Any] | None] | None, files: bool
) -> tuple[dict[str, Any] | str, str]:
    if isinstance(spec.base, dict):
        return spec.base, str(spec.base.get("name", "inline"))
    from platoon.scenario.builtins import BUILTINS

    if spec.base in BUILTINS:
        return spec.base, spec.base
    path = Path(spec.base)
    if folder is not None and not path.is_absolute():
        path = folder / path
    if files and path.is_file():
        return read_source(path), spec.base
    found = stored(spec.base) if stored is not None else None
    if found is None:
        where = "a built-in scenario" + (", a file" if files else "") + (" or a stored scenario id" if stored else "")
        raise ScenarioError([("base", f"{spec.base!r} is not {where}")])
    return dict(found), spec.base


def load_sweep(
    source: str | Path | Mapping[str, Any],
    *,
    stored: Callable[[str], Mapping[str, Any] | None] | None = None,
    limits: Limits | None = None,
    max_tasks: int = MAX_TASKS,
    files: bool = True,
) -> Plan:
    """Read, validate and plan a sweep (built-in name, file or mapping); see :func:`plan`."""
    data, folder = read_sweep(source)
    return plan(parse_sweep(data), folder=folder, stored=stored, limits=limits, max_tasks=max_tasks, files=files)
