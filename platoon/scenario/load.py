"""Loading scenarios from files, built-in names or dicts, and ``--set`` overrides."""

from __future__ import annotations

import copy
import functools
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from platoon.errors import ScenarioError
from platoon.scenario.builtins import BUILTINS, builtin_path
from platoon.scenario.kinds import SCENARIO, SCENARIO_TYPES, Scenario

# Tagged unions put the tag in the error path; it is not a field the user wrote.
TAGS = {
    "platoon",
    "containment",
    "piecewise_constant",
    "piecewise_linear",
    "sinusoid",
    "harmonic",
    "static",
    "ring",
    "per_leader",
    "none",
    "uniform",
    "given",
}
_PATH_PREFIX = re.compile(r"^([A-Za-z_][\w]*(?:\.[\w]+)*): (.+)$", re.DOTALL)


def _problems(exc: ValidationError) -> list[tuple[str, str]]:
    out = []
    for err in exc.errors(include_url=False):
        loc = [str(p) for p in err["loc"] if not str(p).startswith("function-")]
        loc = [p for p in loc if p not in TAGS]
        msg = err["msg"].removeprefix("Value error, ")
        for line in msg.splitlines():
            # Cross-field checks run on the whole scenario and name their field in the message.
            match = _PATH_PREFIX.match(line) if not loc else None
            out.append((match[1], match[2]) if match else (".".join(loc), line))
    return out


def read_source(source: str | Path) -> dict[str, Any]:
    """The raw mapping of a built-in name or a YAML / JSON file path (a fresh copy: callers edit it)."""
    if str(source) in BUILTINS:
        return copy.deepcopy(_read_builtin(str(source)))
    return _read_file(Path(source), source)


@functools.cache
def _read_builtin(name: str) -> dict[str, Any]:
    # Built-ins ship with the package and never change while it runs; parsing their YAML is the
    # slowest part of accepting a run in the service.
    return _read_file(builtin_path(name), name)


def _read_file(path: Path, source: str | Path) -> dict[str, Any]:
    if not path.is_file():
        raise ScenarioError([("", f"{source!r} is neither a built-in scenario (see 'platoon list') nor a file")])
    text = path.read_text(encoding="utf-8")
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        kind = "JSON" if path.suffix == ".json" else "YAML"
        raise ScenarioError([("", f"{path.name} is not valid {kind}: {exc}")]) from None
    if not isinstance(data, dict):
        raise ScenarioError([("", f"{path.name} must hold a mapping at the top level")])
    return data


def validate(data: Mapping[str, Any]) -> Scenario:
    """Validate a raw mapping; raise :class:`ScenarioError` naming each bad field."""
    try:
        return SCENARIO.validate_python(dict(data))
    except ValidationError as exc:
        raise ScenarioError(_problems(exc)) from None


def parse_value(text: str) -> Any:
    """An override value: YAML scalars and flow collections (``0.71``, ``true``, ``[1, 2]``), never code."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def apply_overrides(data: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Set dotted paths (``vehicles.0.tau``) in a resolved scenario mapping, in place.

    Every path must name an existing field or list item: a typo is an error,
    not a new key that is silently ignored.
    """
    for path, value in overrides.items():
        parts = path.split(".")
        node: Any = data
        for depth, key in enumerate(parts):
            where = ".".join(parts[: depth + 1])
            last = depth == len(parts) - 1
            if isinstance(node, list):
                if not key.lstrip("-").isdigit():
                    raise ScenarioError([(where, f"--set {path}: {key!r} is not a list index")])
                idx = int(key)
                if not -len(node) <= idx < len(node):
                    reason = f"--set {path}: index {idx} out of range (list has {len(node)} items)"
                    raise ScenarioError([(where, reason)])
                if last:
                    node[idx] = value
                else:
                    node = node[idx]
            elif isinstance(node, dict):
                if key not in node:
                    raise ScenarioError([(where, f"--set {path}: no field {key!r} here; fields: {sorted(node)}")])
                if last:
                    node[key] = value
                else:
                    node = node[key]
            else:
                reason = f"--set {path}: {'.'.join(parts[:depth])} is a value, not a mapping or list"
                raise ScenarioError([(where, reason)])
    return data


def resolve(scenario: Scenario) -> dict[str, Any]:
    """The resolved, JSON-ready form: every default filled in, aliases as written in files."""
    return scenario.model_dump(mode="json", by_alias=True)


def load_scenario(
    source: str | Path | Mapping[str, Any] | Scenario,
    overrides: Mapping[str, Any] | None = None,
    backend: str | None = None,
) -> Scenario:
    """Load, override and validate a scenario.

    Parameters
    ----------
    source
        A built-in name, a YAML / JSON path, a mapping or a scenario.
    overrides
        ``{dotted.path: value}`` applied to the resolved scenario.
    backend
        Replaces the scenario's backend when given.
    """
    if isinstance(source, SCENARIO_TYPES):
        scenario = source
    else:
        scenario = validate(source if isinstance(source, Mapping) else read_source(source))
    if not overrides and backend is None:
        return scenario
    data = resolve(scenario)
    apply_overrides(data, dict(overrides or {}))
    if backend is not None:
        data["backend"] = backend
    return validate(data)
