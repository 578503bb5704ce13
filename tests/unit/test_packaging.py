"""pyproject.toml lists its packages by hand (the networks live outside platoon/): none may be missing."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_every_package_is_listed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("platoon", "services")
        for p in (ROOT / top).rglob("__init__.py")
    }
    assert found | {"platoon.sumo_nets"} == listed
