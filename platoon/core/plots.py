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
) -> None:
    """Draw one line per column of ``values`` (K, M) against ``t`` [s].

    ``marks`` are ``(time, label)`` pairs drawn as dashed vertical lines
    (topology events, input steps), labelled when ``label_marks``.
    """
    for k, label in enumerate(labels):
        ax.plot(t, values[:, k], label=label, linewidth=1.2)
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
) -> Path:
    """One figure with a panel per ``(ylabel, values, labels)``, stacked, sharing t."""
    fig, axes = plt.subplots(len(panels_spec), 1, figsize=(8, 2.6 * len(panels_spec)), sharex=True)
    axes = np.atleast_1d(axes)
    for k, (ax, (ylabel, values, labels)) in enumerate(zip(axes, panels_spec, strict=True)):
        time_series(ax, t, values, labels, ylabel, marks=marks, label_marks=k == 0)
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
) -> Path:
    """One figure with one panel."""
    fig, ax = plt.subplots(figsize=(8, 3.4))
    time_series(ax, t, values, labels, ylabel, marks=marks)
    ax.set_title(title)
    return save(fig, path)
