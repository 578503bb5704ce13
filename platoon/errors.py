"""Every exception and warning this package raises on purpose, in one place.

The doors (command line, service, tests) catch :class:`PlatoonError` and
its subclasses; anything else is a bug.
"""

from __future__ import annotations


class PlatoonError(Exception):
    """Base class of every error this package raises on purpose."""


class ScenarioError(PlatoonError, ValueError):
    """A scenario (file, built-in or override) is invalid.

    Parameters
    ----------
    problems
        ``(field path, reason)`` pairs, one per problem found.
    """

    def __init__(self, problems: list[tuple[str, str]]) -> None:
        self.problems = list(problems)
        lines = [f"{path}: {reason}" if path else reason for path, reason in self.problems]
        super().__init__("invalid scenario:\n  " + "\n  ".join(lines))


class BudgetError(ScenarioError):
    """A scenario is valid in form but would cost more than the caller's limits allow.

    Raised by :func:`platoon.scenario.limits.admit` on the raw mapping, before
    full validation, and by :func:`platoon.scenario.limits.check_budget` on the
    validated scenario. Its ``problems`` are ``(field path, reason)`` pairs, as
    :class:`ScenarioError`'s; each reason says the value, the limit and how to
    lift it.
    """

    def __init__(self, problems: list[tuple[str, str]]) -> None:
        super().__init__(problems)
        # One line, so that a command line or a log shows the whole refusal at once.
        self.args = ("over the run's limits: " + "; ".join(f"{p}: {r}" if p else r for p, r in self.problems),)


class RegistryError(PlatoonError, KeyError):
    """A name is not registered, or is registered twice."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class GraphError(PlatoonError, ValueError):
    """A communication graph or event timeline is malformed."""


class DesignError(PlatoonError):
    """A controller cannot be designed with the given data (ARE, gain bounds)."""


class FeasibilityError(DesignError):
    """A formation reference violates a feasibility condition."""


class DesignWarning(UserWarning):
    """A design bound does not hold but the scenario asked to go on."""


class StepSizeError(PlatoonError, ValueError):
    """A fixed integration step lies outside the method's stability region.

    Parameters
    ----------
    step_s
        The requested step [s].
    max_step_s
        The largest step that keeps every closed-loop pole inside the
        stability region [s].
    fastest_pole
        The closed-loop eigenvalue that limits the step [rad/s].
    """

    def __init__(self, step_s: float, max_step_s: float, fastest_pole: complex) -> None:
        self.step_s = step_s
        self.max_step_s = max_step_s
        self.fastest_pole = fastest_pole
        super().__init__(
            f"integrator.step = {step_s:g} s is outside RK4's stability region: the fastest "
            f"closed-loop pole is {fastest_pole.real:.4g}{fastest_pole.imag:+.4g}j rad/s, so the "
            f"largest safe step is {max_step_s:.4g} s (use a smaller step or method 'LSODA')"
        )


class StepSizeWarning(UserWarning):
    """The RK4 step left the stability region during a run, and the integrator sub-stepped there."""


class NetworkError(PlatoonError, ValueError):
    """An unknown network or route, or a network that does not rebuild."""


class RouteNotDrivableError(NetworkError):
    """A route that cannot be driven in the platoon's lane; ``edge`` is where it breaks.

    ``no_lane`` is true when the edge lacks the lane itself rather than a connection from it.
    """

    def __init__(self, edge: str, message: str, *, no_lane: bool = False) -> None:
        super().__init__(message)
        self.edge = edge
        self.no_lane = no_lane


class SimulatorError(PlatoonError):
    """A simulator refused to start or failed during the run; the message carries its own words."""


class RunDiverged(PlatoonError):  # noqa: N818 - an outcome of the run, not a fault of the program
    """Raised inside a backend when its state stops being finite; the run ends ``diverged``."""


class RunStopped(PlatoonError):  # noqa: N818 - an outcome, like RunDiverged
    """Raise from a ``progress`` callback to end a run at that sample and keep what it recorded: the backend
    returns it ``cancelled``, with the exception's words as the message (Ctrl-C in ``platoon run``)."""
