"""Figures of the bridge study: fields along the girder (paper Fig 6) and modal comparisons (Figs 8–9)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from frfdd.plot.backend import pyplot

__all__ = ["plot_girder_fields", "plot_modal_comparison"]

#: A curve: ``(x, values)`` or ``(x, values, matplotlib line keywords)``.
Curve = tuple


def plot_girder_fields(panels: Sequence[tuple[str, Mapping[str, Curve]]], path: str | Path, *, columns: int = 1,
                       marks: Sequence[float] = (), xlabel: str = "x along the girder (m)", title: str = "") -> Path:
    """Panels of curves along the girder (stiffness ratios, correction factors) as one PNG.

    Parameters
    ----------
    panels
        Per panel, in row-major order: its y-axis label and legend label → curve.  Keywords pass
        to ``Axes.plot``, e.g. ``{"drawstyle": "steps-mid"}`` for per-element values; a curve
        whose keywords hold ``fill_to`` (an array like ``values``) is drawn as the band between
        the two (``Axes.fill_between``), e.g. a 5–95 % range or ±2 standard deviations.
    path
        PNG file to write.
    columns
        Panels per row.
    marks
        Positions (m) marked by light vertical lines, e.g. the supports.
    xlabel, title
        Axis label of the bottom row and the figure title.
    """
    plt = pyplot()
    rows = -(-len(panels) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(5.5 * columns, 3.5 * rows), constrained_layout=True,
                             sharex=True, squeeze=False)
    for ax, (ylabel, curves) in zip(axes.ravel(), panels):
        for label, curve in curves.items():
            x, values, *style = curve
            style = dict(style[0]) if style else {}
            upper = style.pop("fill_to", None)
            if upper is not None:  # a band between values and fill_to
                ax.fill_between(x, values, upper, label=label, **{"alpha": 0.3, "lw": 0, **style})
            else:
                ax.plot(x, values, label=label, **style)
        for position in marks:
            ax.axvline(position, color="0.85", lw=0.8, zorder=0)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_modal_comparison(comparisons: Mapping[str, Sequence[Mapping]], path: str | Path, title: str = "") -> Path:
    """Frequency errors (%) and MACs before and after updating, one column per stage.

    ``comparisons``: stage name → rows with ``mode``, ``before_error``, ``after_error``
    (relative), ``mac_before``, ``mac_after``.
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, len(comparisons), figsize=(5 * len(comparisons), 6), constrained_layout=True,
                             squeeze=False)
    for col, (name, rows) in enumerate(comparisons.items()):
        labels = [str(row["mode"]).replace("mode ", "") for row in rows]
        x = np.arange(len(labels))
        for ax, (before, after, scale, ylabel) in zip(axes[:, col], (("before_error", "after_error", 100.0, "frequency error (%)"),
                                                                     ("mac_before", "mac_after", 1.0, "MAC"))):
            ax.bar(x - 0.2, [scale * row[before] for row in rows], 0.4, label="before", color="0.6")
            ax.bar(x + 0.2, [scale * row[after] for row in rows], 0.4, label="after", color="C0")
            ax.set_xticks(x, labels)
            ax.set_ylabel(ylabel)
        axes[0, col].axhline(0.0, color="k", lw=0.8)
        axes[0, col].set_title(name)
        axes[0, col].legend(fontsize=8)
        axes[1, col].set_ylim(min(0.5, min(row["mac_before"] for row in rows) - 0.05), 1.0)
        axes[1, col].set_xlabel("mode")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
