"""Registries of named extensions, one per axis, with lazy entries (as Gymnasium registers environments).

Every axis along which the package can be extended (scenario kinds,
backends, platoon controllers, benchmarks) keeps one :class:`Registry`. An
entry names its code as ``"package.module:attribute"`` text that is imported
on first use, so that importing a registry, and with it the numeric core,
loads no simulator, web framework or database. A name is registered once:
a second registration is refused rather than silently replacing the first.
Every other list of names (schema checks, request models, command-line
choices) reads its registry instead of repeating it.

Packages extend ``platoon`` through the entry-point group ``platoon.plugins``:
each entry point names a callable that registers its extensions, called with
no arguments the first time any registry is consulted::

    [project.entry-points."platoon.plugins"]
    my-backend = "my_package.platoon_plugin:register"
"""

from __future__ import annotations

import functools
import importlib
import warnings
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

from platoon.errors import RegistryError

PLUGIN_GROUP = "platoon.plugins"

T = TypeVar("T")
E = TypeVar("E")


@functools.cache
def _import(target: str) -> Any:
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr:
        raise RegistryError(f"entry {target!r} is not of the form 'package.module:attribute'")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


@dataclass(frozen=True)
class Ref(Generic[T]):
    """A reference to code: ``"module:attribute"`` text imported on first use, or the object itself.

    Calling a reference calls its target.
    """

    target: str | T

    def get(self) -> T:
        """The object referred to, imported if need be (once per process)."""
        return _import(self.target) if isinstance(self.target, str) else self.target

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.get()(*args, **kwargs)  # type: ignore[operator]


def ref(target: str | T | Ref[T] | None) -> Ref[T] | None:
    """Wrap ``target`` in a :class:`Ref` unless it is one already (None stays None)."""
    if target is None or isinstance(target, Ref):
        return target
    return Ref(target)


_plugins_loaded = False


def load_plugins() -> None:
    """Call every ``platoon.plugins`` entry point once per process; a failing plugin is warned about."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for ep in entry_points(group=PLUGIN_GROUP):
        try:
            hook = ep.load()
            if callable(hook):
                hook()
        except Exception as exc:  # a broken plugin must not take the package down with it
            warnings.warn(f"platoon plugin {ep.name!r} ({ep.value}) failed to load: {exc}", RuntimeWarning, 2)


class Registry(Generic[E]):
    """Named entries of one axis.

    Parameters
    ----------
    axis
        What the names name, for messages (``"backend"``, ``"controller law"``).
    """

    def __init__(self, axis: str) -> None:
        self.axis = axis
        self._entries: dict[str, E] = {}

    def register(self, name: str, entry: E) -> None:
        """Add ``entry`` under ``name``; a name can be registered once."""
        if name in self._entries:
            raise RegistryError(f"{self.axis} {name!r} is already registered")
        self._entries[name] = entry

    def unregister(self, name: str) -> None:
        """Remove an entry (tests use it to clean up what they registered)."""
        self._entries.pop(name, None)

    def __getitem__(self, name: str) -> E:
        load_plugins()
        try:
            return self._entries[name]
        except KeyError:
            raise RegistryError(f"unknown {self.axis} {name!r}; known: {self.names()}") from None

    def __contains__(self, name: object) -> bool:
        load_plugins()
        return name in self._entries

    def names(self) -> list[str]:
        """Every registered name, sorted."""
        load_plugins()
        return sorted(self._entries)

    def items(self) -> list[tuple[str, E]]:
        """``(name, entry)`` pairs, sorted by name."""
        return [(name, self._entries[name]) for name in self.names()]
