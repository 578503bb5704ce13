"""Integration of one flat state vector for all agents, piecewise between events.

A model supplies ``piece(t_start, t_end) -> f(t, y, out=None)``: the
right-hand side valid on one piece of time where the graph and the inputs are smooth.
Integration restarts at every breakpoint, so that topology switches, link
failures and input steps take effect exactly at their times.

Two families of methods sit behind :func:`integrate` (see :data:`METHODS`):

* ``rk4``: the classical fixed-step Runge-Kutta method, needed to run in
  lockstep with a simulator. Use :func:`rk4_stability_limit` to refuse a
  step outside its stability region before starting, and :class:`Substeps`
  to halve it wherever a bound on the poles that follows the state says the
  step has left the region since.
* ``etdrk4``: the exponential integrator of :mod:`platoon.core.expint`,
  for a piece that returns a :class:`platoon.core.expint.SplitRHS` (the
  right-hand side with its exact linear part): the linear part's poles no
  longer bound the step. Steps where the split stops holding (a limit
  binds) run RK4 at a small step instead (:class:`platoon.core.expint.Fallback`).
* scipy's adaptive ``solve_ivp`` methods (``RK45``, ``LSODA``, ...), for
  stiff or fast-growing systems and for checks.
"""

from __future__ import annotations

import bisect
import functools
import itertools
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from platoon.core.expint import Fallback, etdrk4_steps
from platoon.errors import RunStopped, StepSizeError, StepSizeWarning
from platoon.statuses import RunStatus

RHS = Callable[..., np.ndarray]
"""``f(t, y, out=None) -> dy/dt``; writes into ``out`` when given (RK4 passes its stage buffers).

A right-hand side may also offer ``advance(t, y, target, h, substeps) -> (t_reached, nfev)``: whole RK4
steps of ``h`` taken in place on ``y`` by compiled code, stopping where ``substeps`` would split a step
(:class:`platoon.apps.platoon.kernel.CompiledPiece`); :func:`integrate` then takes that step itself."""
Piece = Callable[[float, float], RHS]
Check = Callable[[float, np.ndarray], str | None]
Progress = Callable[[float], None]

ADAPTIVE_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
IMPLICIT_METHODS = ("Radau", "BDF", "LSODA")  # LSODA switches to BDF where the problem is stiff
FIXED_STEP_METHODS = ("rk4", "etdrk4")
METHODS: tuple[str, ...] = (*FIXED_STEP_METHODS, *ADAPTIVE_METHODS)

RK4_REACH = 2.6155
"""Shortest reach of RK4's stability region along a ray of the left half-plane [-]: any pole with
``h |lambda|`` below it is stable, whatever its direction (near 123 degrees; 2.785 on the negative real axis)."""
SUBSTEP_SAFETY = 0.9
"""Fraction of :data:`RK4_REACH` that ``h`` times a pole bound may reach before the step is halved [-]."""
MAX_HALVINGS = 6
"""The smallest sub-step is the step / 2**6; a bound that asks for less gets it, and the run may diverge."""
ANNOUNCED_EPISODES = 5
"""How many sub-stepping episodes of a run each get their own warning; later ones are counted in one."""


class StageTimes:
    """A function of time alone, evaluated once per distinct time of the last two asked.

    RK4 asks a right-hand side at each step's midpoint twice and at its end
    again at the next step's start; a time-only term inside it (a formation
    reference, say) then costs two evaluations per step instead of four. The
    values are shared: callers must not modify them.
    """

    def __init__(self, fn: Callable[[float], object]) -> None:
        self._fn = fn
        self._kept: dict[float, object] = {}

    def __call__(self, t: float):
        kept = self._kept
        if t not in kept:
            if len(kept) >= 2:
                kept.pop(next(iter(kept)))
            kept[t] = self._fn(t)
        return kept[t]


class PoleBound(Protocol):
    """An upper bound on the magnitude of the right-hand side's poles at a state, cheap enough for every step."""

    def __call__(self, t: float, y: np.ndarray) -> float:
        """The bound at ``(t, y)`` [rad/s]."""
        ...

    def explain(self, t: float, y: np.ndarray) -> str:
        """What makes the bound what it is at ``(t, y)``, for the warning."""
        ...


class Substeps:
    """Halve the RK4 step wherever ``h`` times a pole bound leaves a safe part of the stability region.

    The step check before a run (:func:`check_rk4_step`) holds at the
    initial state; a state-dependent law (coupling weights that grow, a
    graph that changes) can move the poles past it later. Before every step
    of ``h`` the bound ``B(t, y)`` is compared with
    ``SUBSTEP_SAFETY * RK4_REACH / h``; past it, the step is split into
    ``2**k`` sub-steps with the least ``k`` that brings ``h / 2**k * B`` back
    under it, which end where the step would have: the step grid stays. A
    step that stays under it runs unchanged, bit for bit.

    One :class:`platoon.errors.StepSizeWarning` starts each episode (a run of
    consecutive sub-stepped steps), saying when, why and at what sub-step;
    after :data:`ANNOUNCED_EPISODES` of them one more says that later ones
    go unannounced.

    Parameters
    ----------
    bound
        The model's pole bound.

    Attributes
    ----------
    episodes : list of dict
        ``{"t_s", "bound_rad_s", "step_s"}`` of each episode's first step:
        its time [s], the bound [rad/s] and the sub-step used [s].
    smallest_step_s : float
        The smallest sub-step used so far [s] (``inf``: none).
    """

    def __init__(self, bound: PoleBound) -> None:
        self.bound = bound
        self.limit = SUBSTEP_SAFETY * RK4_REACH
        self.episodes: list[dict] = []
        self.smallest_step_s = np.inf
        self._open = False

    def halvings(self, t: float, y: np.ndarray, dt: float) -> int:
        """How many times to halve the step ``dt`` [s] about to be taken from ``(t, y)``: 0 to run it as it is."""
        rate = self.bound(t, y)
        # Written so that a NaN bound (a state already non-finite) asks for nothing: the run reports that itself.
        if not dt * rate > self.limit:
            self._open = False
            return 0
        k = 1
        while k < MAX_HALVINGS and dt / 2**k * rate > self.limit:
            k += 1
        sub = dt / 2**k
        self.smallest_step_s = min(self.smallest_step_s, sub)
        if not self._open:
            self._open = True
            self._announce(t, y, dt, rate, k)
        return k

    def settle(self) -> None:
        """A step ran whole (a compiled loop checked the bound itself): any sub-stepping episode has ended."""
        self._open = False

    def _announce(self, t: float, y: np.ndarray, dt: float, rate: float, k: int) -> None:
        self.episodes.append({"t_s": t, "bound_rad_s": rate, "step_s": dt / 2**k})
        count = len(self.episodes)
        if count > ANNOUNCED_EPISODES + 1:
            return
        if count == ANNOUNCED_EPISODES + 1:
            warnings.warn(
                f"t = {t:.6g} s: RK4 sub-steps again; further sub-stepping episodes go unannounced",
                StepSizeWarning,
                stacklevel=3,
            )
            return
        short = dt / 2**k * rate > self.limit
        deepest = " (the deepest allowed, still short of the bound: the run may diverge)" if short else ""
        warnings.warn(
            f"t = {t:.6g} s: {self.bound.explain(t, y)}; a step of {dt:g} s x {rate:.4g} rad/s = {dt * rate:.3g} "
            f"passes {SUBSTEP_SAFETY:g} x RK4's reach {RK4_REACH:.4g}, so RK4 sub-steps at {dt / 2**k:.4g} s "
            f"({dt:g} s / {2**k}){deepest} until the bound allows the step again",
            StepSizeWarning,
            stacklevel=3,
        )


@dataclass
class IntegrationResult:
    """Recorded trajectory and how the integration ended.

    Attributes
    ----------
    t : (K,) ndarray
        Record times actually reached [s].
    y : (K, n) ndarray
        State at each record time.
    status : RunStatus
        ``succeeded``, ``diverged`` or ``failed``.
    message : str
        Why it stopped, empty on success.
    t_end : float
        Last time the state is known at [s].
    nfev : int
        Number of right-hand side evaluations.
    """

    t: np.ndarray
    y: np.ndarray
    status: RunStatus
    message: str
    t_end: float
    nfev: int


def _rk4_steps(
    f: RHS, t: float, y: np.ndarray, target: float, h: float, substeps: Substeps | None = None
) -> tuple[float, np.ndarray, int]:
    """Advance ``y`` in place from ``t`` to ``target`` with steps of ``h``, the last one shortened to land on it.

    With ``substeps``, a step its bound refuses is taken as ``2**k`` equal sub-steps instead.
    """
    nfev = 0
    advance = getattr(f, "advance", None)
    if advance is not None:
        # Whole steps in one call, up to the first one the bound refuses: most calls end here.
        t, nfev = advance(t, y, target, h, substeps)
    if not t < target:
        return target, y, nfev
    # Stages and their sums live in buffers allocated once per call: for
    # large platoons, faulting in fresh state-sized arrays every stage costs
    # as much as the arithmetic.
    k1, k2, k3, k4, stage = (np.empty_like(y) for _ in range(5))
    while t < target:
        dt = target - t if target - t < h * (1 + 1e-9) else h
        count = 1 if substeps is None else 2 ** substeps.halvings(t, y, dt)
        # Sub-steps end where the step would have, so that the steps after them keep the grid of h; one
        # "sub-step" is the step itself, bit for bit (t + 0 * dt is t, dt / 1 is dt).
        sub = dt / count
        for j in range(count):
            ts = t + j * sub
            f(ts, y, out=k1)
            np.multiply(k1, 0.5 * sub, out=stage)
            stage += y
            f(ts + 0.5 * sub, stage, out=k2)
            np.multiply(k2, 0.5 * sub, out=stage)
            stage += y
            f(ts + 0.5 * sub, stage, out=k3)
            np.multiply(k3, sub, out=stage)
            stage += y
            f(ts + sub, stage, out=k4)
            k2 += k3
            k2 *= 2.0
            k2 += k1
            k2 += k4
            k2 *= sub / 6.0
            y += k2
        nfev += 4 * count
        t = target if dt != h else t + h
        if advance is not None and t < target:
            t, n = advance(t, y, target, h, substeps)
            nfev += n
    return target, y, nfev


def integrate(
    piece: Piece,
    t_span: tuple[float, float],
    y0: np.ndarray,
    record_times: np.ndarray,
    *,
    method: str = "rk4",
    step: float | None = None,
    breakpoints: Sequence[float] = (),
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float = np.inf,
    check: Check | None = None,
    progress: Progress | None = None,
    substeps: Substeps | None = None,
    fallback: Fallback | None = None,
    max_solver_steps: int | None = None,
) -> IntegrationResult:
    """Integrate ``y' = f(t, y)`` over ``t_span``, restarting at ``breakpoints``.

    Parameters
    ----------
    piece
        ``piece(a, b)`` returns the right-hand side valid on ``[a, b)``; for
        ``etdrk4`` a :class:`platoon.core.expint.SplitRHS`.
    t_span
        ``(t0, t1)`` [s].
    y0
        Initial state, flat.
    record_times
        Sorted times in ``[t0, t1]`` at which to record the state [s]. The
        fixed steps are shortened to land on them exactly.
    method
        One of :data:`METHODS`.
    step
        Fixed step for ``rk4`` and ``etdrk4`` [s]; required for them.
    breakpoints
        Times [s] where the right-hand side may change discontinuously.
    rtol, atol, max_step
        Tolerances and largest step for the adaptive methods.
    check
        Called at every record time; a returned message ends the run as
        ``diverged``. A non-finite state always does.
    progress
        Called with the time reached at every record time, after the sample is
        recorded, and with an adaptive method also after each solver step that
        reaches no record time; raising :class:`platoon.errors.RunStopped` ends
        the run there as ``cancelled``, with the samples recorded up to there.
    substeps
        For ``rk4`` (and ``etdrk4``'s RK4 fallback): halves the step wherever
        its pole bound says the step has left the stability region
        (:class:`Substeps`); None runs every step as it is.
    fallback
        For ``etdrk4``: takes again with RK4 at its step every step in which
        the piece says a limit bound (:class:`platoon.core.expint.Fallback`);
        None keeps every ETDRK4 step.
    max_solver_steps
        For the adaptive methods: the most steps their solver may take over
        the whole span; past it the run ends ``failed`` with what it
        recorded (a stiff or chattering system its steps shrink to nothing
        on). None: no bound.

    Returns
    -------
    IntegrationResult
        Everything recorded up to the end, also when the run failed, diverged or was stopped.
    """
    t0, t1 = map(float, t_span)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {METHODS}")
    if not t1 > t0:
        raise ValueError(f"t_span must be increasing, got {t_span}")
    if method in FIXED_STEP_METHODS and (step is None or not step > 0):
        raise ValueError(f"{method} needs a positive step, got {step}")
    rec = np.asarray(record_times, dtype=float)
    if rec.size == 0 or rec[0] < t0 or rec[-1] > t1 or (rec.size > 1 and np.any(np.diff(rec) <= 0)):
        raise ValueError("record_times must be strictly increasing inside t_span")
    cuts = [t0, *sorted({float(b) for b in breakpoints if t0 < b < t1}), t1]
    stops = rec.tolist()

    y = np.array(y0, dtype=float)
    t = t0
    ts: list[float] = []
    # Written in place: a list of copies stacked at the end holds every record twice at its peak.
    ys = np.empty((rec.size, y.size))
    nfev = 0

    def record(tr: float, yr: np.ndarray) -> str | None:
        ys[len(ts)] = yr
        ts.append(tr)
        if progress is not None:
            progress(tr)
        if not np.all(np.isfinite(yr)):
            return f"state became non-finite at t = {tr:.6g} s"
        return check(tr, yr) if check is not None else None

    def result(status: RunStatus, message: str) -> IntegrationResult:
        return IntegrationResult(np.array(ts), ys[: len(ts)], status, message, t, nfev)

    k_rec = 0
    taken = 0  # the adaptive solvers' steps, over every piece
    try:
        if rec[0] == t0:
            msg = record(t0, y)
            k_rec = 1
            if msg:
                return result(RunStatus.DIVERGED, msg)
        for a, b in itertools.pairwise(cuts):
            f = piece(a, b)
            # The record times in (a, b], found by bisection: a mask over all of them costs a pass per piece.
            seg_rec = stops[bisect.bisect_right(stops, a) : bisect.bisect_right(stops, b)]
            if method in FIXED_STEP_METHODS:
                # A handful of stops, often one: a set in Python costs a fraction of np.unique's call.
                for s in sorted({*seg_rec, b}):
                    if method == "rk4":
                        t, y, n = _rk4_steps(f, t, y, float(s), float(step), substeps)  # type: ignore[arg-type]
                    else:
                        # Its RK4 fallback sub-steps like RK4 itself where the weights have moved the poles.
                        rk4 = functools.partial(_rk4_steps, substeps=substeps)
                        t, y, n = etdrk4_steps(f, t, y, float(s), float(step), fallback, rk4)  # type: ignore
                    nfev += n
                    if k_rec < rec.size and s == rec[k_rec]:
                        k_rec += 1
                        msg = record(t, y)
                        if msg:
                            return result(RunStatus.DIVERGED, msg)
            else:
                # Imported here: scipy.integrate takes half of `import platoon` (0.6 s), and only these
                # methods need it, not the fixed-step runs, the service's API process or the CLI's lists.
                import scipy.integrate

                # solve_ivp's own loop over its solver, step by step, so that each record is checked and
                # reported when its step is taken, not once the whole piece is solved: a long piece shows
                # progress, can be stopped, and ends where it diverged. The numbers are solve_ivp's.
                solver = getattr(scipy.integrate, method)(f, a, y, b, rtol=rtol, atol=atol, max_step=max_step)
                t_eval = np.unique([*seg_rec, b])
                done, msg, why = 0, None, ""
                try:
                    while msg is None and solver.status == "running":
                        if max_solver_steps is not None and taken >= max_solver_steps:
                            cure = (
                                "it stiffens or switches faster than the solver resolves: a boundary layer, or "
                                "looser rtol and atol"
                                if method in IMPLICIT_METHODS
                                else "it is stiff there: an implicit method (LSODA, BDF, Radau) steps it"
                            )
                            # A piece that begins at the bound has taken no step of its own yet: no size.
                            size = "" if solver.step_size is None else f", at steps of {solver.step_size:.3g} s"
                            return result(
                                RunStatus.FAILED,
                                f"solver {method} took {taken} steps by t = {solver.t:.6g} s, the most this run "
                                f"allows{size}: {cure}",
                            )
                        why = solver.step()
                        taken += 1
                        if solver.status == "failed":
                            break
                        reached = int(np.searchsorted(t_eval, solver.t, side="right"))
                        if reached == done:
                            if progress is not None:
                                # A stiff piece can take millions of steps between two records: it too must
                                # be seen to move, and be stoppable (a service's cancel, Ctrl-C).
                                progress(float(solver.t))
                            continue
                        dense = solver.dense_output()(t_eval[done:reached])
                        for tk, yk in zip(t_eval[done:reached], dense.T, strict=True):
                            t, y = float(tk), yk
                            if k_rec < rec.size and tk == rec[k_rec]:
                                k_rec += 1
                                if msg := record(t, y):
                                    break
                        done = reached
                finally:
                    nfev += solver.nfev
                if msg:
                    return result(RunStatus.DIVERGED, msg)
                if solver.status == "failed":
                    return result(RunStatus.FAILED, f"solver {method} stopped at t = {t:.6g} s: {why}")
    except RunStopped as exc:
        return result(RunStatus.CANCELLED, str(exc))
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        return result(RunStatus.FAILED, f"integration failed at t = {t:.6g} s: {exc}")
    return result(RunStatus.SUCCEEDED, "")


def _rk4_amplification(z: np.ndarray) -> np.ndarray:
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def rk4_stability_limit(eigenvalues: np.ndarray) -> tuple[float, complex]:
    r"""Largest RK4 step that keeps every eigenvalue in the stability region.

    RK4 applied to :math:`y' = \lambda y` multiplies the state by
    :math:`R(h\lambda) = 1 + z + z^2/2 + z^3/6 + z^4/24`; the step is stable
    while :math:`|R(h\lambda)| \le 1`. Eigenvalues in the open right
    half-plane (an unstable system) and at zero are ignored: no step makes
    them decay.

    Parameters
    ----------
    eigenvalues
        Closed-loop poles [rad/s].

    Returns
    -------
    max_step : float
        Largest stable step [s]; ``inf`` when nothing limits it.
    limiting : complex
        The eigenvalue that sets the limit (0 if none).
    """
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    mag = np.abs(lam)
    keep = (mag > 0) & (lam.real <= 1e-12 * mag)
    lam, mag = lam[keep], mag[keep]
    if lam.size == 0:
        return np.inf, 0j
    # The region's reach along any ray of the left half-plane lies within
    # [2.5, 2.9], so only the largest poles can bind.
    top = np.argsort(mag)[::-1][:512]
    top = top[mag[top] >= 0.5 * mag[top[0]]]
    lam, mag = lam[top], mag[top]
    direction = lam / mag
    s = np.linspace(0.0, 3.0, 3001)[1:]
    amp = _rk4_amplification(np.outer(direction, s))
    bad = amp > 1 + 1e-12
    first = np.where(bad.any(axis=1), bad.argmax(axis=1), s.size - 1)
    lo = np.where(first > 0, s[np.maximum(first - 1, 0)], 0.0)
    hi = s[first]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        ok = _rk4_amplification(direction * mid) <= 1 + 1e-12
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    h_max = lo / mag
    k = int(np.argmin(h_max))
    return float(h_max[k]), complex(lam[k])


def check_rk4_step(step: float, eigenvalues: np.ndarray) -> float:
    """Refuse an RK4 step outside the stability region; return the largest safe step [s].

    Raises
    ------
    StepSizeError
        With the largest safe step and the limiting pole in its message.
    """
    h_max, pole = rk4_stability_limit(eigenvalues)
    if step > h_max:
        raise StepSizeError(step, h_max, pole)
    return h_max
