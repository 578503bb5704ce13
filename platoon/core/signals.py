"""Exogenous signals (leader inputs) described by parameters, never by code.

A signal returns its value and time derivative at any time and lists the
times where it is not smooth, so that the integrator can stop there
(Eq. (6.20) is a piecewise-constant input). Signals are right-continuous:
at a breakpoint the value is that of the piece that starts there.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np


class Signal(Protocol):
    """What the simulators need from a signal."""

    def value(self, t: float | np.ndarray) -> np.ndarray: ...

    def derivative(self, t: float | np.ndarray) -> np.ndarray: ...

    @property
    def breakpoints(self) -> list[float]: ...


def check_pieces(times: Sequence[float], n_values: int, extra: int) -> None:
    """Refuse a piecewise signal whose ``times`` are not finite and strictly increasing, or whose
    number of values is not ``len(times) + extra``; the one place these rules live.

    Raises
    ------
    ValueError
        Naming the rule that fails.
    """
    arr = np.asarray(times, dtype=float)
    if arr.ndim != 1 or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
        raise ValueError(f"times must be finite and strictly increasing, got {arr.tolist()}")
    if n_values != len(arr) + extra or n_values < 1:
        what = "len(values) = len(times) + 1" if extra else "one value per time (at least one)"
        raise ValueError(f"a piecewise signal needs {what}, got {n_values} values for {len(arr)} times")


def check_window(start_s: float, stop_s: float) -> None:
    """Refuse a switch-off time that does not follow the switch-on time."""
    if not stop_s > start_s:
        raise ValueError(f"stop_s ({stop_s}) must exceed start_s ({start_s})")


@dataclass(frozen=True)
class PiecewiseConstant:
    """``values[k]`` on ``times[k-1] <= t < times[k]`` (``values`` has one more entry than ``times``).

    Values may be scalars or equal-length vectors (one per input channel).
    """

    times: tuple[float, ...]
    values: tuple

    def __post_init__(self) -> None:
        check_pieces(self.times, len(self.values), 1)
        # Arrays built once: value() sits inside the right-hand side.
        object.__setattr__(self, "_t", np.asarray(self.times, dtype=float))
        object.__setattr__(self, "_v", np.asarray(self.values, dtype=float))

    def value(self, t: float | np.ndarray) -> np.ndarray:
        return self._v[np.searchsorted(self._t, t, side="right")]

    @property
    def steps(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(times, values)`` as :meth:`value` looks them up, ``values[searchsorted(times, t, side="right")]``,
        for a compiled loop to look up alike; None where the values are vectors."""
        return (self._t, self._v) if self._v.ndim == 1 else None

    def derivative(self, t: float | np.ndarray) -> np.ndarray:
        return np.zeros_like(self.value(t))

    @property
    def breakpoints(self) -> list[float]:
        return [float(x) for x in self.times]


@dataclass(frozen=True)
class PiecewiseLinear:
    """Linear interpolation through ``(times[k], values[k])``, constant outside."""

    times: tuple[float, ...]
    values: tuple

    def __post_init__(self) -> None:
        check_pieces(self.times, len(self.values), 0)

    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.times, dtype=float), np.asarray(self.values, dtype=float)

    def value(self, t: float | np.ndarray) -> np.ndarray:
        ts, vs = self._table()
        if vs.ndim == 1:
            return np.interp(t, ts, vs)
        return np.stack([np.interp(t, ts, vs[:, c]) for c in range(vs.shape[1])], axis=-1)

    def derivative(self, t: float | np.ndarray) -> np.ndarray:
        ts, vs = self._table()
        slopes = np.diff(vs, axis=0) / np.diff(ts).reshape(-1, *([1] * (vs.ndim - 1)))
        slopes = np.concatenate([np.zeros((1, *vs.shape[1:])), slopes, np.zeros((1, *vs.shape[1:]))])
        k = np.searchsorted(ts, t, side="right")
        return slopes[k]

    @property
    def breakpoints(self) -> list[float]:
        return [float(x) for x in self.times]


@dataclass(frozen=True)
class Sinusoid:
    """``amplitude * sin(omega_rad_s * (t - start_s) + phase_rad)`` on ``start_s <= t < stop_s``, else 0."""

    amplitude: float | tuple[float, ...]
    omega_rad_s: float
    phase_rad: float = 0.0
    start_s: float = 0.0
    stop_s: float = float("inf")

    def __post_init__(self) -> None:
        check_window(self.start_s, self.stop_s)

    def _window(self, t: float | np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return ((t >= self.start_s) & (t < self.stop_s)).astype(float)

    def value(self, t: float | np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        arg = self.omega_rad_s * (t - self.start_s) + self.phase_rad
        return np.multiply.outer(self._window(t) * np.sin(arg), np.asarray(self.amplitude, dtype=float))

    def derivative(self, t: float | np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        arg = self.omega_rad_s * (t - self.start_s) + self.phase_rad
        dv = self._window(t) * self.omega_rad_s * np.cos(arg)
        return np.multiply.outer(dv, np.asarray(self.amplitude, dtype=float))

    @property
    def breakpoints(self) -> list[float]:
        return [b for b in (self.start_s, self.stop_s) if np.isfinite(b) and b > 0]


@dataclass(frozen=True)
class Harmonic:
    """Component-wise ``amplitudes[j] * sin(omega_rad_s * t + phase_rad + offsets[j])``.

    With amplitudes ``[r, w r, r, w r]`` and offsets ``[0, pi/2, pi/2, pi]`` it is
    the rotating circle ``[r sin, w r cos, r cos, -w r sin]`` of Sec. 3.4.2 in
    ``[x, v_x, y, v_y]`` coordinates; ``phase_rad`` places one agent on it.
    """

    amplitudes: tuple[float, ...]
    omega_rad_s: float
    phase_rad: float = 0.0
    offsets: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.offsets and len(self.offsets) != len(self.amplitudes):
            raise ValueError("offsets need one entry per amplitude")

    @cached_property
    def _constants(self) -> tuple[np.ndarray, np.ndarray]:
        """Amplitudes and offsets as arrays, built once: formation references are read at every RHS call."""
        off = np.asarray(self.offsets or (0.0,) * len(self.amplitudes), dtype=float)
        return np.asarray(self.amplitudes, dtype=float), off

    def _arg(self, t: float | np.ndarray) -> np.ndarray:
        return (np.asarray(t, dtype=float) * self.omega_rad_s + self.phase_rad)[..., None] + self._constants[1]

    def value(self, t: float | np.ndarray) -> np.ndarray:
        return self._constants[0] * np.sin(self._arg(t))

    def derivative(self, t: float | np.ndarray) -> np.ndarray:
        return self._constants[0] * self.omega_rad_s * np.cos(self._arg(t))

    @property
    def breakpoints(self) -> list[float]:
        return []


@dataclass(frozen=True)
class Constant:
    """A constant vector: static formation offsets."""

    vector: tuple[float, ...]

    def value(self, t: float | np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.vector, float), (*np.shape(t), len(self.vector))).copy()

    def derivative(self, t: float | np.ndarray) -> np.ndarray:
        return np.zeros((*np.shape(t), len(self.vector)))

    @property
    def breakpoints(self) -> list[float]:
        return []


SIGNALS: dict[str, Callable[..., Signal]] = {}


def register_signal(name: str, factory: Callable[..., Signal]) -> None:
    """Add a signal shape to the registry; a name can be registered once."""
    if name in SIGNALS:
        raise ValueError(f"signal {name!r} is already registered")
    SIGNALS[name] = factory


def make_signal(kind: str, **params: object) -> Signal:
    """Build a registered signal shape from its parameters."""
    try:
        factory = SIGNALS[kind]
    except KeyError:
        raise ValueError(f"unknown signal kind {kind!r}; known: {sorted(SIGNALS)}") from None
    return factory(**params)


register_signal("piecewise_constant", PiecewiseConstant)
register_signal("piecewise_linear", PiecewiseLinear)
register_signal("sinusoid", Sinusoid)
register_signal("harmonic", Harmonic)
register_signal("constant", Constant)
