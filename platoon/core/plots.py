"""Matplotlib figures that every application composes (headless, PNG)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes


def time_series(
    ax: Axes,
    t: np.ndarray,
    values: np.ndarray,
    labels: Sequence[str],
    ylabel: str,
    *,
    marks: Sequence[tuple[float, str]] = (),
    label_marks: bool = True,
    colors: Sequence[str] | None = None,
    shade: Sequence[tuple[float, float]] = (),
) -> None:
    """Draw one line per column of ``values`` (K, M) against ``t`` [s].

    ``marks`` are ``(time, label)`` pairs drawn as dashed vertical lines
    (topology events, input steps), labelled when ``label_marks``;
    ``colors`` give each column its colour (so that an agent keeps its colour
    from panel to panel); ``shade`` are ``(start, end)`` intervals drawn as
    grey bands (a fallback mode, say).
    """
    for a, b in shade:
        ax.axvspan(a, b, color="0.85", alpha=0.6, linewidth=0)
    for k, label in enumerate(labels):
        ax.plot(t, values[:, k], label=label, linewidth=1.2, color=None if colors is None else colors[k])
    for tm, text in marks:
        ax.axvline(tm, color="0.5", linestyle="--", linewidth=0.8)
        if label_marks:
            ax.annotate(
                text,
                (tm, 1.0),
                xycoords=("data", "axes fraction"),
                fontsize=7,
                rotation=90,
                va="top",
                ha="right",
                color="0.3",
            )
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.4, alpha=0.6)
    if len(labels) <= 12:
        ax.legend(fontsize=7, ncol=min(len(labels), 6), loc="best")


def save(fig: plt.Figure, path: Path) -> Path:
    """Write ``fig`` as PNG (to a temporary name, then renamed) and close it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    plt.close(fig)
    tmp.replace(path)
    return path


def panels(
    path: Path,
    t: np.ndarray,
    panels_spec: Sequence[tuple[str, np.ndarray, Sequence[str]]],
    title: str,
    marks: Sequence[tuple[float, str]] = (),
    colors: dict[str, str] | None = None,
    shade: Sequence[tuple[float, float]] = (),
) -> Path:
    """One figure with a panel per ``(ylabel, values, labels)``, stacked, sharing t.

    ``colors`` maps a label to its colour in every panel; ``shade`` as :func:`time_series`.
    """
    fig, axes = plt.subplots(len(panels_spec), 1, figsize=(8, 2.6 * len(panels_spec)), sharex=True)
    axes = np.atleast_1d(axes)
    for k, (ax, (ylabel, values, labels)) in enumerate(zip(axes, panels_spec, strict=True)):
        palette = None if colors is None else [colors[label] for label in labels]
        time_series(ax, t, values, labels, ylabel, marks=marks, label_marks=k == 0, colors=palette, shade=shade)
    axes[0].set_title(title)
    return save(fig, path)


def single(
    path: Path,
    t: np.ndarray,
    values: np.ndarray,
    labels: Sequence[str],
    ylabel: str,
    title: str,
    marks: Sequence[tuple[float, str]] = (),
    colors: dict[str, str] | None = None,
    shade: Sequence[tuple[float, float]] = (),
) -> Path:
    """One figure with one panel; ``colors`` and ``shade`` as :func:`panels`."""
    fig, ax = plt.subplots(figsize=(8, 3.4))
    palette = None if colors is None else [colors[label] for label in labels]
    time_series(ax, t, values, labels, ylabel, marks=marks, colors=palette, shade=shade)
    ax.set_title(title)
    return save(fig, path)


def palette(names: Sequence[str]) -> dict[str, str]:
    """One colour per name, in order, from matplotlib's default cycle and then tab20."""
    base = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    extra = [matplotlib.colors.to_hex(c) for c in plt.get_cmap("tab20").colors]
    cycle = base + [c for c in extra if c not in base]
    return {name: cycle[k % len(cycle)] for k, name in enumerate(names)}


def intervals(t: np.ndarray, on: np.ndarray) -> list[tuple[float, float]]:
    """The ``(start, end)`` times [s] over which the boolean series ``on`` (K,) holds."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    return [(float(t[a]), float(t[min(b, t.size - 1)])) for a, b in zip(edges[::2], edges[1::2], strict=True)]
