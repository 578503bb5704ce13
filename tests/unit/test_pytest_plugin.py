"""The pytest plugin seen from a user's suite (pytester), without simulating: the option and the fixture's cache."""

from __future__ import annotations

import pytest

from tests.pytester_support import plugin_args

pytest_plugins = ["pytester"]


def test_an_unknown_backend_is_a_usage_error_naming_it(pytester):
    pytester.makepyfile("def test_nothing():\n    pass\n")
    result = pytester.runpytest(*plugin_args(), "--platoon-backend", "carla")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["ERROR: --platoon-backend: unknown backend 'carla'; known: highway, ode, sumo"])
    assert "test_nothing" not in result.stdout.str()


def test_the_option_is_listed_with_the_registered_backends(pytester):
    result = pytester.runpytest(*plugin_args(), "--help")
    assert result.ret == pytest.ExitCode.OK
    result.stdout.fnmatch_lines(["platoon runs (platoon_run fixture):", "  --platoon-backend=NAME"])
    assert "(scenario kinds without it keep their own): highway, ode, sumo" in " ".join(result.stdout.str().split())


def test_the_option_and_the_fixture_share_one_cache_per_session(pytester):
    # run() is replaced by a stand-in that counts, so that the test sees the cache without simulating.
    pytester.makeconftest(
        """
        import pytest
        import platoon.testing
        from platoon.results import RunResult, Trajectory

        CALLS = []

        @pytest.fixture(autouse=True)
        def counted_run(monkeypatch):
            def fake_run(scenario):
                CALLS.append(scenario.backend)
                return RunResult(scenario, "succeeded", "", {}, Trajectory([], list(scenario.ids), {}))
            monkeypatch.setattr(platoon.testing, "run", fake_run)
        """
    )
    pytester.makepyfile(
        """
        from conftest import CALLS

        def test_first(platoon_run):
            assert platoon_run("hu2020-platoon-pf").scenario.backend == "sumo"

        def test_second_sees_the_first_run(platoon_run, platoon_run_cache):
            assert platoon_run is platoon_run_cache
            platoon_run("hu2020-platoon-pf", overrides={"duration": 40.0})
            platoon_run("hu2020-platoon-pf", backend="ode")
            assert (CALLS, len(platoon_run)) == (["sumo", "ode"], 2)
        """
    )
    result = pytester.runpytest(*plugin_args(), "--platoon-backend", "sumo")
    result.assert_outcomes(passed=2)
