"""Loading scenarios from files, built-in names or mappings, with ``--set`` overrides; one validation each.

The ``kind`` of the mapping picks the schema from the kind registry (a
missing ``kind`` means a platoon). A refusal is a
:class:`platoon.errors.ScenarioError` naming each field by the path a user
writes: ``duration``, ``vehicles.2.mass``, never a schema's internal name;
given :class:`platoon.scenario.limits.Limits`, a run that would cost more is
refused as a :class:`platoon.errors.BudgetError` before it is validated.
"""

from __future__ import annotations

import copy
import functools
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import ValidationError

from platoon.controllers.contract import DEFAULT_LAW
from platoon.errors import ScenarioError
from platoon.scenario.base import MAX_ERRORS, ScenarioBase
from platoon.scenario.builtins import BUILTINS, builtin_path
from platoon.scenario.kinds import DEFAULT_KIND, KINDS
from platoon.scenario.limits import Limits, admit, check_budget, check_shape

_INDEX = re.compile(r"-?[0-9]{1,18}")  # ASCII digits only: str.isdigit() admits '²', which int() refuses
_PATH_PREFIX = re.compile(r"^([A-Za-z_][\w]*(?:\.[\w]+)*): (.+)$", re.DOTALL)


def _user_path(loc: tuple, data: Any) -> list[str]:
    """The path a user wrote, from a pydantic error location.

    A tagged union puts the chosen member's tag into the location
    (``leader_input.piecewise_constant.times``): the tag is the value of the
    member's discriminator in the input, not a key of it, so following the
    input drops it. A step is such a tag when it is the node's ``kind`` or the
    next step is a key of the node; a section named like some value
    (``sumo`` beside ``backend: sumo``) is not. Once a step leaves the input
    (a section left to its defaults), every further step is kept as it is.
    """
    out: list[str] = []
    node: Any = data
    steps = [s for s in loc if not (isinstance(s, str) and s.startswith("function-"))]
    for k, step in enumerate(steps):
        inside = (isinstance(node, Mapping) and step in node) or (
            isinstance(node, list) and isinstance(step, int) and -len(node) <= step < len(node)
        )
        if not inside and isinstance(node, Mapping) and step in [v for v in node.values() if isinstance(v, str)]:
            following = steps[k + 1] if k + 1 < len(steps) else None
            if node.get("kind") == step or (following is not None and following in node):
                continue
        node = node[step] if inside else None
        out.append(str(step))
    return out


def _problems(exc: ValidationError, data: Any) -> list[tuple[str, str]]:
    out = []
    errors = exc.errors(include_url=False, include_context=False)
    # The scenario's own check has already cut its errors to MAX_ERRORS and one that counts the rest.
    shown = errors if len(errors) <= MAX_ERRORS + 1 else errors[:MAX_ERRORS]
    for err in shown:
        loc = _user_path(tuple(err["loc"]), data)
        msg = err["msg"].removeprefix("Value error, ")
        for line in msg.splitlines():
            # Cross-field checks run on the whole scenario and name their field in the message.
            match = _PATH_PREFIX.match(line) if not loc else None
            out.append((match[1], match[2]) if match else (".".join(loc), line))
    if len(shown) < len(errors):
        out.append(("", f"and {len(errors) - len(shown)} more problems"))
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
    return anchored(read_mapping(path), path.parent)


class YamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``1e9`` and ``5E-3`` as the numbers they are, as YAML 1.2 does: YAML 1.1
    asks for a dot, and the strict schemas take no text for a number."""


YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"), list("-+0123456789")
)


def read_yaml(text: str) -> Any:
    """A YAML document's data (:class:`YamlLoader`: safe, never code)."""
    return yaml.load(text, Loader=YamlLoader)


def read_mapping(path: Path) -> dict[str, Any]:
    """The mapping a YAML or JSON file (by its suffix) holds at its top level; anything else is refused."""
    text = path.read_text(encoding="utf-8")
    try:
        data = json.loads(text) if path.suffix == ".json" else read_yaml(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        kind = "JSON" if path.suffix == ".json" else "YAML"
        raise ScenarioError([("", f"{path.name} is not valid {kind}: {exc}")]) from None
    if not isinstance(data, dict):
        raise ScenarioError([("", f"{path.name} must hold a mapping at the top level")])
    return data


def anchored(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``data`` with the relative file paths of its backend sections made relative to ``folder``.

    A scenario file names its network and route files relative to itself, as a
    user would write them; the run then records where they really are.
    """
    from platoon.backends import option_sections

    kind = data.get("kind", "platoon")
    for name, entry in option_sections(kind if isinstance(kind, str) else "").items():
        section = data.get(name)
        anchor = getattr(entry.options.get(), "anchored", None)
        if isinstance(section, dict) and anchor is not None:
            data[name] = anchor(section, folder)
    return data


def plain(data: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``data`` with Python's own values where a Python caller may have put numpy's or a tuple: the
    schemas validate strictly, and take no ``np.int64`` seed, no tuple for a list, no array.

    numpy's scalars become the numbers they hold (``np.bool_`` a bool, which no number field takes), tuples and
    arrays lists. Iterative, so that nesting of any depth meets the schema's own refusal, not Python's stack.
    """
    root: list[Any] = [data]
    stack: list[tuple[Any, Any]] = [(root, 0)]
    while stack:
        holder, key = stack.pop()
        value = holder[key]
        if isinstance(value, np.generic):
            holder[key] = value.item()
        elif isinstance(value, Mapping):
            holder[key] = copied = dict(value)
            stack.extend((copied, k) for k in copied)
        elif isinstance(value, list | tuple | np.ndarray):
            holder[key] = copied = list(value)
            stack.extend((copied, k) for k in range(len(copied)))
    return root[0]


def validate(data: Mapping[str, Any]) -> ScenarioBase:
    """Validate a raw mapping with its kind's schema; raise :class:`ScenarioError` naming each bad field."""
    kind = data.get("kind", DEFAULT_KIND)
    if not isinstance(kind, str) or kind not in KINDS:
        raise ScenarioError([("kind", f"unknown scenario kind {kind!r}; known: {KINDS.names()}")])
    schema = KINDS[kind].schema.get()
    try:
        return schema.model_validate(plain(data))
    except ValidationError as exc:
        raise ScenarioError(_problems(exc, data)) from None


def parse_value(text: str) -> Any:
    """An override value: YAML scalars and flow collections (``0.71``, ``1e9``, ``true``, ``[1, 2]``), never
    code."""
    try:
        return read_yaml(text)
    except yaml.YAMLError:
        return text


def apply_overrides(data: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Set dotted paths (``vehicles.0.tau``) in a scenario mapping, in place.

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
                if not _INDEX.fullmatch(key):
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


def _reaches(data: Any, path: str) -> bool:
    """Whether every step of a dotted path exists in ``data`` (a mapping key or a list item)."""
    node = data
    for key in path.split("."):
        if isinstance(node, dict) and key in node:
            node = node[key]
        elif isinstance(node, list) and _INDEX.fullmatch(key) and -len(node) <= int(key) < len(node):
            node = node[int(key)]
        else:
            return False
    return True


def resolve(scenario: ScenarioBase) -> dict[str, Any]:
    """The resolved, JSON-ready form: every default filled in, aliases as written in files."""
    return scenario.resolved()


def _admit_raw(data: Mapping[str, Any], overrides: Mapping[str, Any] | None, limits: Limits) -> None:
    """The scenario's size and depth with the overrides, before anything copies or walks it
    recursively; without overrides, its kind's counts first (they say best what is too large; with
    overrides they wait for the merged scenario, which an override may make cheaper)."""
    if not overrides:
        admit(data, limits)
    check_shape(data, overrides, limits)


def load_scenario(
    source: str | Path | Mapping[str, Any] | ScenarioBase,
    overrides: Mapping[str, Any] | None = None,
    *,
    backend: str | None = None,
    limits: Limits | None = None,
) -> ScenarioBase:
    """Load, override and validate a scenario, validating once where the overrides allow.

    Parameters
    ----------
    source
        A built-in name, a YAML / JSON path, a mapping or a scenario.
    overrides
        ``{dotted.path: value}``; a path may name a default the source does
        not write (the overrides then apply to the resolved scenario).
    backend
        Replaces the scenario's backend when given.
    limits
        When given, the merged raw mapping's budget is checked against them
        before validation (:func:`platoon.scenario.limits.admit`, linear in
        its size) and the validated scenario's exact budget after it
        (:func:`platoon.scenario.limits.check_budget`). Overrides of fields
        the source leaves out are applied to the resolved scenario, so that
        admission then follows a first validation.

    Raises
    ------
    BudgetError
        The scenario would cost more than ``limits`` allow (a :class:`ScenarioError`).
    ScenarioError
        The scenario is invalid.
    """
    if limits is not None and isinstance(source, Mapping):
        _admit_raw(source, overrides, limits)
    if isinstance(source, ScenarioBase):
        if not overrides and backend is None:
            if limits is not None:
                check_budget(source, limits)
            return source
        data = source.resolved()
    elif isinstance(source, Mapping):
        # Overrides edit nested sections in place; without them a shallow copy keeps the caller's mapping
        # intact at no cost per item.
        data = copy.deepcopy(dict(source)) if overrides else dict(source)
    else:
        data = read_source(source)
    if backend is not None:
        data["backend"] = backend
    overrides = dict(overrides or {})
    law = overrides.get("controller.law")
    section = data.get("controller")
    if isinstance(law, str) and (not isinstance(section, Mapping) or section.get("law", DEFAULT_LAW) != law):
        # Another law has other parameters: the old law's would be unknown fields of the new one.
        data["controller"] = {"law": law}
    if limits is not None and isinstance(source, str | Path):
        _admit_raw(data, overrides, limits)
    if not all(_reaches(data, path) for path in overrides):
        # A path names a default the source leaves out: fill every default in first. This validation
        # comes before the admission that sees the overrides; it is O(n log n) in a scenario whose size
        # is already bounded, and builds no run.
        data = validate(data).resolved()
    data = apply_overrides(data, overrides)
    if limits is not None and (overrides or isinstance(source, ScenarioBase)):
        admit(data, limits)  # without overrides a file or mapping was admitted as it came
    scenario = validate(data)
    if limits is not None:
        check_budget(scenario, limits)
    return scenario
