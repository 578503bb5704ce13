"""What every scenario kind shares: its base fields, its backend and the backend's options.

A kind's schema subclasses :class:`ScenarioBase` with ``kind: Literal[...]``.
Validating one checks ``backend`` against the backend registry, validates the
section named after that backend (its options, e.g. ``sumo:``) with the
backend's own model, keeps any other backend's section that the file
gives, and runs the backend's own rules last; every refusal names its field.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import PydanticCustomError

from platoon.backends import Problems, backend_entry, backends_for, has_backend, option_sections
from platoon.scenario.specs import Line, Text

MAX_ERRORS = 50
"""Errors a refusal carries; the rest are counted (a list of 10^5 wrong items is not 10^5 lines)."""


def carried(exc: ValidationError, prefix: tuple = ()) -> list[dict[str, Any]]:
    """The errors of ``exc`` ready to raise again in another :class:`ValidationError`, under ``prefix``.

    Pydantic rebuilds an error only from its own known types; re-raising
    keeps each error's rendered message and location as they were. Beyond
    :data:`MAX_ERRORS`, one error at ``prefix`` says how many more there are.
    """
    errors = exc.errors(include_url=False, include_context=False)
    out: list[dict[str, Any]] = [
        {
            "type": PydanticCustomError(e["type"], "{message}", {"message": e["msg"]}),
            "loc": (*prefix, *e["loc"]),
            "input": e.get("input"),
        }
        for e in errors[:MAX_ERRORS]
    ]
    if len(errors) > MAX_ERRORS:
        more = f"and {len(errors) - MAX_ERRORS} more problems"
        out.append({"type": PydanticCustomError("more", more), "loc": prefix, "input": None})
    return out


def field_error(path: str, reason: str, value: Any = None) -> dict[str, Any]:
    """An error of ours in pydantic's form, at a dotted ``path``."""
    loc = tuple(int(p) if p.isdigit() else p for p in path.split(".")) if path else ()
    return {"type": PydanticCustomError("scenario", "{reason}", {"reason": reason}), "loc": loc, "input": value}


class ScenarioBase(BaseModel):
    """The fields of every scenario kind.

    Sections of backend options are kept as extra fields: ``scenario.sumo``
    is the ``sumo`` backend's options model.
    """

    # Extra fields are allowed only for backend sections; the validator refuses every other one.
    # Every float is finite and every number a number, as in every section (:class:`platoon.scenario.specs.Strict`).
    model_config = ConfigDict(extra="allow", populate_by_name=True, allow_inf_nan=False, strict=True)

    kind: str
    name: Line = Field("custom", max_length=128)
    title: Line = Field("", max_length=256)
    description: Text = Field("", max_length=4000)
    backend: str = Field("ode", description="the simulator: a backend registered for this kind")
    duration: float = Field(gt=0, description="simulated time [s]")

    @classmethod
    def kind_name(cls) -> str:
        """The ``kind`` this schema validates."""
        return get_args(cls.model_fields["kind"].annotation)[0]

    @model_validator(mode="wrap")
    @classmethod
    def _with_backend(cls, data: Any, handler: Any) -> ScenarioBase:
        if not isinstance(data, Mapping):
            return handler(data)
        kind = cls.kind_name()
        sections = option_sections(kind)
        errors: list[Any] = [
            {"type": "extra_forbidden", "loc": (k,), "input": v}
            for k, v in data.items()
            if k not in cls.model_fields and k not in sections
        ]
        model = None
        try:
            model = handler({k: v for k, v in data.items() if k in cls.model_fields})
        except ValidationError as exc:
            errors += carried(exc)
        raw = {k: v for k, v in data.items() if k in sections}
        backend = data.get("backend", cls.model_fields["backend"].default)
        if isinstance(backend, str):
            if not has_backend(kind, backend):
                reason = f"unknown backend {backend!r} for {kind} scenarios; known: {backends_for(kind)}"
                errors.append(field_error("backend", reason, backend))
            elif backend in sections:
                raw.setdefault(backend, {})  # the chosen backend's options, defaults filled
        options = {}
        for name, value in raw.items():
            try:
                options[name] = sections[name].options.get().model_validate(value)
            except ValidationError as exc:
                errors += carried(exc, (name,))
        if errors or model is None:
            raise ValidationError.from_exception_data(cls.__name__, errors)
        model.__pydantic_extra__ = options
        check = backend_entry(kind, model.backend).check
        problems: Problems = check(model) if check is not None else []
        for where, variant in model.variants() if check is not None else ():
            # A compared law is checked as the controller of its own run, and named by its place in the list.
            problems += [
                (where + p.removeprefix("controller") if p.startswith("controller") else f"{where}: {p}", r)
                for p, r in check(variant)
            ]
        if problems:
            raise ValidationError.from_exception_data(cls.__name__, [field_error(p, r) for p, r in problems])
        return model

    def variants(self) -> list[tuple[str, ScenarioBase]]:
        """The runs a scenario stands for besides itself, as ``(field, scenario)``; none unless a kind compares."""
        return []

    def resolved(self) -> dict[str, Any]:
        """The resolved, JSON-ready form: every default filled in, aliases as written in files."""
        return self.model_dump(mode="json", by_alias=True)
