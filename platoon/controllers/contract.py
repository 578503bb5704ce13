"""The contract between a platoon controller and the backends that drive it.

To implement a new controller (as scipy documents a new ``OdeSolver``):

1. Write its parameters as a pydantic model that subclasses
   :class:`ControllerParams`, with ``law: Literal["my-law"] = "my-law"`` and
   the unit of every field in its description. It validates the scenario's
   ``controller`` section; nothing in it is executed.
2. Write ``design(problem, params) -> PlatoonController``: everything computed
   once per run, from the assembled platoon
   (:class:`platoon.apps.platoon.assembly.PlatoonProblem`: its vehicles and
   their roles, engine lags, spacing policy and every graph of the
   communication timeline). Raise :class:`platoon.errors.DesignError` when the
   law cannot be designed for the scenario, naming the field to change.
3. Register it: ``register_controller("my-law", params="pkg.mod:Params",
   design="pkg.mod:design")`` (:func:`platoon.controllers.register_controller`),
   in your package's ``platoon.plugins`` entry point or before loading a
   scenario that names it.

Every backend then runs it the same way: at each stage of its on-board
integrator it calls :meth:`PlatoonController.law` with the vehicles' own
states and a :class:`~platoon.controllers.neighbours.NeighbourView` of what
communication delivers of the neighbours (exact states, or received V2V
packets). A law never reads another vehicle's entry of ``p, v, a``: the view
is its only window on the neighbours, so that one implementation serves
every communication model.

A law of the form of Theorem 6.3.1's (a linear projection of every
vehicle's state, one adaptive weight per follower, Eq. (6.6)) may also offer
``compiled_law() -> AdaptiveLawArrays``
(:class:`platoon.controllers.hu2020.AdaptiveLawArrays`): the backends then
run the compiled kernel (:mod:`platoon.apps.platoon.kernel`) instead of
calling :meth:`PlatoonController.law` at every stage, and the tests hold the
two to rounding. Every other law runs on numpy through :meth:`law`.

A law that feeds a neighbour's command forward (Ploeg's CACC) reads it with
``view.commands(...)`` and sets ``reads_commands = True``; the SUMO bridge
then sends every vehicle's command with its V2V packets. A law may also set
``policy`` (a :class:`platoon.controllers.spacing.SpacingPolicy`): its own
gap target, which then replaces the scenario's ``spacing`` section in the
run's initial formation and errors.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

from pydantic import BaseModel, ConfigDict, Field

if TYPE_CHECKING:
    import numpy as np

    from platoon.controllers.neighbours import NeighbourView
    from platoon.core.graph import CommGraph

DEFAULT_LAW = "hu2020-adaptive"


class ControllerParams(BaseModel):
    """Base of every controller's parameters: the ``controller`` section of a platoon scenario.

    Unknown fields are errors, every float must be finite and every number a number, as everywhere in a scenario.
    """

    model_config = ConfigDict(extra="forbid", populate_by_name=True, allow_inf_nan=False, strict=True)

    law: str = Field(DEFAULT_LAW, description="the control law, a name of the controller registry")


class PlatoonController(Protocol):
    """A designed platoon controller, as every backend calls it.

    Attributes
    ----------
    state_size : int
        Controller states per follower (the thesis's coupling weight xi_i: 1;
        a static law: 0). The controller's part of a backend's state vector
        is quantity-major: ``state_size`` blocks of one entry per follower.
    panels : sequence of (str, str, str, str)
        ``(column, file name, y label, title)`` of each plot the controller
        adds beside positions, velocities and spacing errors.
    """

    state_size: int
    panels: Sequence[tuple[str, str, str, str]]

    def initial_state(self) -> np.ndarray:
        """The controller's states at t = 0, ``(state_size * N,)``."""
        ...

    def law(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, state: np.ndarray, view: NeighbourView
    ) -> tuple[np.ndarray, np.ndarray]:
        """Commanded accelerations of the followers and the rates of the controller's states.

        Parameters
        ----------
        t
            Time [s].
        p, v, a : (n,) ndarray
            Every vehicle's position [m], speed [m/s] and acceleration [m/s^2];
            a follower uses its own entries only.
        state : (state_size * N,) ndarray
            The controller's states.
        view
            What each follower knows of its neighbours.

        Returns
        -------
        u : (N,) ndarray
            The followers' inputs u_i [m/s^2] of the linearised model, Eq. (6.3).
        state_dot : (state_size * N,) ndarray
            The states' rates.
        """
        ...

    def design_summary(self) -> list[dict]:
        """The designed parameters of each platoon, JSON-ready (what ``platoon gains`` prints)."""
        ...

    def columns(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """Time series the controller adds: name to (K, N), from its states over time (K, state_size * N)."""
        ...

    def metrics(self, state: np.ndarray) -> tuple[dict, list[dict]]:
        """Figures from its states over time (K, state_size * N): the run's, and one dict per follower."""
        ...

    def closed_loop_poles(self, graphs: Sequence[CommGraph]) -> np.ndarray | None:
        """Poles of the linearised closed loop over ``graphs`` [rad/s], for the RK4 step check; None if unknown."""
        ...
