"""Registries: lazy entries, duplicates refused, unknown names answered with the known ones; imports stay light."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from platoon.backends import BACKENDS, backend_entry, backends_for, register_backend
from platoon.controllers import CONTROLLERS, register_controller
from platoon.errors import RegistryError
from platoon.registry import Ref, Registry
from platoon.scenario.kinds import KINDS, register_kind


def loaded_after(code: str) -> list[str]:
    """Top-level modules of a simulator, web framework or database loaded by ``code`` in a fresh interpreter."""
    probe = (
        f"{code}\nimport sys, json\n"
        "banned = {'sumo', 'libsumo', 'traci', 'sumolib', 'fastapi', 'starlette', 'uvicorn', 'sqlalchemy'}\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} & banned)))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def test_the_core_imports_no_simulator_web_or_database():
    assert loaded_after("import platoon.core, platoon.core.graph, platoon.core.integrate, platoon.core.design") == []


def test_validating_a_sumo_scenario_imports_no_simulator():
    # The registries name their code lazily: looking backends up, and validating against the
    # sumo backend's options and rules, must not start (or even import) SUMO.
    assert loaded_after("from platoon import load_scenario; load_scenario('platoon-v2v-pf')") == []


def test_registering_twice_is_refused():
    with pytest.raises(RegistryError, match="backend 'platoon/ode' is already registered"):
        register_backend("platoon", "ode", "platoon.backends.ode:simulate")
    with pytest.raises(RegistryError, match="control law 'hu2020-adaptive' is already registered"):
        register_controller("hu2020-adaptive", "x:y", "x:z")
    with pytest.raises(RegistryError, match="scenario kind 'swarm' is already registered"):
        register_kind("swarm", schema="a:b", assemble="a:b", design="a:b", budget="a:b", summary="a:b")


def test_unknown_names_list_the_known_ones():
    with pytest.raises(RegistryError, match=r"unknown backend 'gazebo' for tracking scenarios; known: \['ode'\]"):
        backend_entry("tracking", "gazebo")
    with pytest.raises(RegistryError, match=r"unknown scenario kind 'boids'; known: \['containment', 'platoon'"):
        KINDS["boids"]
    assert {"ode", "sumo"} <= set(backends_for("platoon"))
    assert "hu2020-adaptive" in CONTROLLERS


def test_entries_are_imported_on_first_use_only():
    reg: Registry[Ref] = Registry("thing")
    reg.register("later", Ref("no_such_module_here:f"))  # registering imports nothing
    assert "later" in reg
    with pytest.raises(ModuleNotFoundError):
        reg["later"].get()
    assert Ref(len)("abc") == 3, "a reference to an object calls it"
    with pytest.raises(RegistryError, match="is not of the form"):
        Ref("no-colon").get()


def test_every_builtin_backend_resolves():
    for _, entry in BACKENDS.items():
        assert callable(entry.simulate.get())
        if entry.check is not None:
            assert callable(entry.check.get())
