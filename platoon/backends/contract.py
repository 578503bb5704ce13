"""The contract every backend keeps, as scipy documents ``OdeSolver``.

To implement a new backend for a scenario kind:

1. Write ``simulate(problem, progress) -> RunResult`` (:class:`Simulate`).

   *It receives* the kind's assembly, built once per run by the kind's
   assembler (:mod:`platoon.scenario.kinds`): for a platoon a
   :class:`platoon.apps.platoon.assembly.PlatoonProblem` holding the validated
   scenario, the fleet, the communication timeline with its random failures
   drawn, the spacing policy, the leader's input and the designed controller.
   A backend never re-derives any of it (no second timeline, no second
   design), and never imports another backend.

   *It records* the state at the record times (``integrator.record_interval``,
   :func:`platoon.backends.toolkit.record_times`, or every ``k``-th step of a
   simulator that steps on its own clock, :func:`~platoon.backends.toolkit.sample_stride`),
   and calls ``progress(t)`` with the simulated time of each sample when
   ``progress`` is given, once the sample is recorded (an adaptive solver also
   between samples). ``progress`` may raise
   :class:`platoon.errors.RunStopped`: end the run there and return it
   ``cancelled``, with the exception's words as the message and every sample
   up to and including that one (:func:`~platoon.core.integrate.integrate`
   and :func:`~platoon.backends.sumo.simulate.drive` do it for the loops they run).

   *It returns* a :class:`platoon.results.RunResult` made by the kind's
   packer (a platoon backend calls :func:`platoon.apps.platoon.results.package`
   with its record times, states and extra figures), so that every backend
   writes the same run folder. Figures of its own (SUMO's collisions, packet
   counts) go in ``extra``.

   *It reports failure* by returning, never by raising, once the run has
   started: status ``failed`` with the simulator's own words in the message,
   or ``diverged`` when a state goes non-finite or past the scenario's
   divergence threshold (:func:`~platoon.backends.toolkit.divergence`), with
   the time; in both cases with everything recorded up to that point. It
   raises before starting only for a refusal of the input: a step outside
   the integrator's stability region (:class:`platoon.errors.StepSizeError`)
   or a design that does not hold (:class:`platoon.errors.DesignError`).

2. Optionally write its options: a pydantic model of the scenario section
   named after the backend, and ``check(scenario) -> [(path, reason), ...]``
   for the rules only it needs; both run when a scenario naming it is
   validated, so that a run it cannot do is refused at the door.

3. Register it once: ``register_backend(kind, name, "pkg.mod:simulate",
   options="pkg.mod:Options", check="pkg.mod:check")``
   (:func:`platoon.backends.register_backend`), from your package's
   ``platoon.plugins`` entry point.
"""

from __future__ import annotations

from typing import Any, Protocol

from platoon.core.integrate import Progress
from platoon.results import RunResult


class Simulate(Protocol):
    """``simulate(problem, progress) -> RunResult``: one run of an assembled scenario."""

    def __call__(self, problem: Any, progress: Progress | None = None) -> RunResult: ...
