"""Integration of one flat state vector for all agents, piecewise between events.

A model supplies ``piece(t_start, t_end) -> f(t, y, out=None)``: the
right-hand side valid on one piece of time where the graph and the inputs are smooth.
Integration restarts at every breakpoint, so that topology switches, link
failures and input steps take effect exactly at their times.

Two families of methods sit behind :func:`integrate` (see :data:`METHODS`):

* ``rk4``: the classical fixed-step Runge-Kutta method, needed to run in
  lockstep with a simulator. Use :func:`rk4_stability_limit` to refuse a
  step outside its stability region before starting.
* scipy's adaptive ``solve_ivp`` methods (``RK45``, ``LSODA``, ...), for
  stiff or fast-growing systems and for checks.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from platoon.errors import StepSizeError
from platoon.statuses import RunStatus

RHS = Callable[..., np.ndarray]
"""``f(t, y, out=None) -> dy/dt``; writes into ``out`` when given (RK4 passes its stage buffers)."""
Piece = Callable[[float, float], RHS]
Check = Callable[[float, np.ndarray], str | None]
Progress = Callable[[float], None]

ADAPTIVE_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
METHODS: tuple[str, ...] = ("rk4", *ADAPTIVE_METHODS)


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


def _rk4_steps(f: RHS, t: float, y: np.ndarray, target: float, h: float) -> tuple[float, np.ndarray, int]:
    """Advance ``y`` in place from ``t`` to ``target`` with steps of ``h``, the last one shortened to land on it."""
    # Stages and their sums live in buffers allocated once per call: for
    # large platoons, faulting in fresh state-sized arrays every stage costs
    # as much as the arithmetic.
    k1, k2, k3, k4, stage = (np.empty_like(y) for _ in range(5))
    nfev = 0
    while t < target:
        dt = target - t if target - t < h * (1 + 1e-9) else h
        f(t, y, out=k1)
        np.multiply(k1, 0.5 * dt, out=stage)
        stage += y
        f(t + 0.5 * dt, stage, out=k2)
        np.multiply(k2, 0.5 * dt, out=stage)
        stage += y
        f(t + 0.5 * dt, stage, out=k3)
        np.multiply(k3, dt, out=stage)
        stage += y
        f(t + dt, stage, out=k4)
        k2 += k3
        k2 *= 2.0
        k2 += k1
        k2 += k4
        k2 *= dt / 6.0
        y += k2
        nfev += 4
        t = target if dt != h else t + h
    return target, y, nfev


def rk4_step(f: Callable[[np.ndarray], np.ndarray], y: np.ndarray, h: float) -> np.ndarray:
    """One classical RK4 step of ``y' = f(y)``: a sampled controller's inputs held over the step."""
    k1 = f(y)
    k2 = f(y + 0.5 * h * k1)
    k3 = f(y + 0.5 * h * k2)
    k4 = f(y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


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
) -> IntegrationResult:
    """Integrate ``y' = f(t, y)`` over ``t_span``, restarting at ``breakpoints``.

    Parameters
    ----------
    piece
        ``piece(a, b)`` returns the right-hand side valid on ``[a, b)``.
    t_span
        ``(t0, t1)`` [s].
    y0
        Initial state, flat.
    record_times
        Sorted times in ``[t0, t1]`` at which to record the state [s]. The
        RK4 steps are shortened to land on them exactly.
    method
        One of :data:`METHODS`.
    step
        Fixed step for ``rk4`` [s]; required for it.
    breakpoints
        Times [s] where the right-hand side may change discontinuously.
    rtol, atol, max_step
        Tolerances and largest step for the adaptive methods.
    check
        Called at every record time; a returned message ends the run as
        ``diverged``. A non-finite state always does.
    progress
        Called with the time reached at every record time.

    Returns
    -------
    IntegrationResult
        Everything recorded up to the end, also when the run failed or diverged.
    """
    t0, t1 = map(float, t_span)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {METHODS}")
    if not t1 > t0:
        raise ValueError(f"t_span must be increasing, got {t_span}")
    if method == "rk4" and (step is None or not step > 0):
        raise ValueError(f"rk4 needs a positive step, got {step}")
    rec = np.asarray(record_times, dtype=float)
    if rec.size == 0 or rec[0] < t0 or rec[-1] > t1 or np.any(np.diff(rec) <= 0):
        raise ValueError("record_times must be strictly increasing inside t_span")
    cuts = [t0, *sorted({float(b) for b in breakpoints if t0 < b < t1}), t1]

    y = np.array(y0, dtype=float)
    t = t0
    ts: list[float] = []
    ys: list[np.ndarray] = []
    nfev = 0

    def record(tr: float, yr: np.ndarray) -> str | None:
        ts.append(tr)
        ys.append(yr.copy())
        if progress is not None:
            progress(tr)
        if not np.all(np.isfinite(yr)):
            return f"state became non-finite at t = {tr:.6g} s"
        return check(tr, yr) if check is not None else None

    def result(status: RunStatus, message: str) -> IntegrationResult:
        y_arr = np.array(ys) if ys else np.empty((0, y.size))
        return IntegrationResult(np.array(ts), y_arr, status, message, t, nfev)

    k_rec = 0
    if rec[0] == t0:
        msg = record(t0, y)
        k_rec = 1
        if msg:
            return result(RunStatus.DIVERGED, msg)
    try:
        for a, b in itertools.pairwise(cuts):
            f = piece(a, b)
            seg_rec = rec[(rec > a) & (rec <= b)]
            if method == "rk4":
                stops = np.unique(np.concatenate([seg_rec, [b]]))
                for s in stops:
                    t, y, n = _rk4_steps(f, t, y, float(s), float(step))  # type: ignore[arg-type]
                    nfev += n
                    if k_rec < rec.size and s == rec[k_rec]:
                        k_rec += 1
                        msg = record(t, y)
                        if msg:
                            return result(RunStatus.DIVERGED, msg)
            else:
                t_eval = np.unique(np.concatenate([seg_rec, [b]]))
                sol = solve_ivp(f, (a, b), y, method=method, t_eval=t_eval, rtol=rtol, atol=atol, max_step=max_step)
                nfev += int(sol.nfev)
                for tk, yk in zip(sol.t, sol.y.T, strict=True):
                    t, y = float(tk), yk
                    if k_rec < rec.size and tk == rec[k_rec]:
                        k_rec += 1
                        msg = record(t, y)
                        if msg:
                            return result(RunStatus.DIVERGED, msg)
                if sol.status != 0:
                    return result(RunStatus.FAILED, f"solver {method} stopped at t = {t:.6g} s: {sol.message}")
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
