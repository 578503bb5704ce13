"""Built-in scenarios: YAML files shipped with the package, registered by name."""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).parent / "builtins"

BUILTINS: dict[str, Path] = {}


def register_builtin(name: str, path: Path) -> None:
    """Register a scenario file under a name; a name can be registered once."""
    if name in BUILTINS:
        raise ValueError(f"built-in scenario {name!r} is already registered")
    BUILTINS[name] = path


def builtin_path(name: str) -> Path:
    """The file of a built-in scenario."""
    try:
        return BUILTINS[name]
    except KeyError:
        raise KeyError(f"unknown built-in scenario {name!r}; known: {sorted(BUILTINS)}") from None


def builtin_titles() -> dict[str, str]:
    """``{name: title}`` of every built-in, sorted by name."""
    from platoon.scenario.load import read_source

    return {name: str(read_source(name).get("title", "")) for name in sorted(BUILTINS)}


for _file in sorted(HERE.glob("*.yaml")):
    register_builtin(_file.stem, _file)
