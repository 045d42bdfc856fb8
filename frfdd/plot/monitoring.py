"""The monitoring study's figure: the detection curve against the loss."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from frfdd.plot.backend import pyplot

__all__ = ["plot_detection_curve"]

_SERIES = (("located", "located (member or group)"), ("within_5", "severity within ±5 points"),
           ("covered", "±2σ interval covers the truth"))


def plot_detection_curve(rows: Sequence[dict], path: str | Path, title: str = "") -> Path:
    """Located %, severity within ±5 points and interval coverage against the loss, with the
    realisations' range as a band (``rows`` of :func:`frfdd.studies.fte_monitor.curve_rows`)."""
    plt = pyplot()
    loss = [r["loss_pct"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for key, label in _SERIES:
        ax.plot(loss, [r[f"{key}_pct"] for r in rows], marker="o", label=label)
        ax.fill_between(loss, [r[f"{key}_min_pct"] for r in rows], [r[f"{key}_max_pct"] for r in rows], alpha=0.2)
    ax.set_xlabel("area loss of one diagonal, %")
    ax.set_ylabel("% of test sets")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(title or "Monitoring: the change since the baseline, located and sized")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
