"""Figures of the detection study: accuracy by category, confusion matrix, the truss with members marked."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from frfdd.plot.backend import pyplot

__all__ = ["plot_accuracy_by_category", "plot_confusion", "plot_members_3d"]


def plot_accuracy_by_category(accuracy: Mapping[str, Mapping[str, float]], path: str | Path,
                              paper: Mapping[str, Mapping[str, float]] | None = None, *,
                              intervals: Mapping[str, Mapping[str, tuple[float, float]]] | None = None,
                              points: Mapping[str, Mapping[str, Sequence[float]]] | None = None,
                              title: str = "") -> Path:
    """Grouped bars: detector → category → % of tests correct (paper values as black ticks).

    Parameters
    ----------
    accuracy
        Detector → category → % of test sets correct (the bars; over realisations: the mean).
    path
        PNG file to write.
    paper
        Detector → category → the paper's %, drawn as black ticks where given.
    intervals
        Detector → category → ``(low, high)`` %, drawn as whiskers (``nan`` ends are left out).
    points
        Detector → category → the % of each realisation, drawn as dots on the bar.
    title
        Figure title (default: a description of the bars and ticks).
    """
    plt = pyplot()
    detectors = list(accuracy)
    categories = list(next(iter(accuracy.values())))
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    width = 0.8 / len(detectors)
    x = np.arange(len(categories))
    for k, name in enumerate(detectors):
        xs = x + (k - (len(detectors) - 1) / 2) * width
        values = [accuracy[name][c] for c in categories]
        ax.bar(xs, values, width, label=name)
        if intervals and name in intervals:
            ends = np.array([intervals[name].get(c, (np.nan, np.nan)) for c in categories], dtype=float)
            shown = np.all(np.isfinite(ends), axis=1)
            if np.any(shown):
                mean = np.array(values)[shown]
                ax.errorbar(xs[shown], mean, yerr=[mean - ends[shown, 0], ends[shown, 1] - mean], fmt="none",
                            ecolor="k", elinewidth=0.8, capsize=2)
        if points and name in points:
            for j, c in enumerate(categories):
                ys = np.asarray(points[name].get(c, ()), dtype=float)
                ax.plot(np.full(ys.size, xs[j]), ys, ".", color="0.25", ms=3)
    for k, name in enumerate(detectors):
        if paper and name in paper:
            for j, c in enumerate(categories):
                if c in paper[name]:
                    xpos = x[j] + (k - (len(detectors) - 1) / 2) * width
                    ax.plot([xpos - width / 2, xpos + width / 2], [paper[name][c]] * 2, color="k", lw=2)
    ax.set_xticks(x, categories)
    ax.set_ylabel("test sets identified correctly [%]")
    ax.set_ylim(0, 105)
    ax.set_title(title or "Damage detection accuracy by category (black: the paper's, where it gives one)",
                 fontsize=9)
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.1))
    ax.grid(True, axis="y", alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_confusion(true: Sequence[str], predicted: Sequence[str], labels: Sequence[str], path: str | Path,
                   title: str = "") -> Path:
    """Counts of predicted vs true configuration (rows true, columns predicted), log colour scale."""
    plt = pyplot()
    where = {label: i for i, label in enumerate(labels)}
    counts = np.zeros((len(labels), len(labels)))
    for t, p in zip(true, predicted):
        counts[where[t], where[p]] += 1
    fig, ax = plt.subplots(figsize=(8, 7.5), constrained_layout=True)
    image = ax.imshow(np.log10(1 + counts), cmap="viridis", interpolation="nearest")
    step = max(1, len(labels) // 16)
    ax.set_xticks(range(0, len(labels), step), labels[::step], rotation=90, fontsize=6)
    ax.set_yticks(range(0, len(labels), step), labels[::step], fontsize=6)
    ax.set_xlabel("identified configuration")
    ax.set_ylabel("true configuration")
    ax.set_title(title or "confusion matrix")
    fig.colorbar(image, ax=ax, label="log10(1 + count)")
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_members_3d(members: Mapping[str, tuple[np.ndarray, np.ndarray]], true: Sequence[str],
                    identified: Sequence[str], path: str | Path, title: str = "") -> Path:
    """The structure's members as lines; the true damaged ones red, the identified ones dashed blue."""
    plt = pyplot()
    fig = plt.figure(figsize=(5, 8), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    for name, (a, b) in members.items():
        xyz = np.vstack([a, b]).T
        if name in true:
            ax.plot(*xyz, color="tab:red", lw=4, label="true damage" if name == true[0] else None)
        if name in identified:
            ax.plot(*xyz, color="tab:blue", lw=2, ls="--", label="identified" if name == identified[0] else None)
        if name not in true and name not in identified:
            ax.plot(*xyz, color="0.7", lw=0.8)
    ax.set_box_aspect((1, 1, 6))
    ax.set_xticks([-0.25, 0.25])
    ax.set_yticks([-0.25, 0.25])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
