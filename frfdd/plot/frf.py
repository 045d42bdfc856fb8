"""FRF magnitude plots."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from frfdd.dynamics.response import FRF
from frfdd.plot.backend import pyplot

__all__ = ["plot_frf_overlay"]


def plot_frf_overlay(curves: Mapping[str, FRF], output: str, input: str, path: str | Path, *,
                     markers: Mapping[str, Sequence[float]] | None = None, title: str = "") -> Path:
    """Overlay ``|H(output, input)|`` of several FRF sets on a log scale and save a PNG.

    Parameters
    ----------
    curves
        Legend label → FRF set (each must hold ``output`` and ``input``).
    output, input
        The FRF to draw.
    path
        PNG file to write.
    markers
        Legend label → frequencies (Hz) to mark with vertical ticks (e.g. antiresonances).
    title
        Figure title.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    unit = ""
    for label, H in curves.items():
        ax.semilogy(H.freqs, np.abs(H.get(output, input)), label=label, lw=1.2)
        unit = H.unit
    for label, freqs in (markers or {}).items():
        for k, f in enumerate(freqs):
            ax.axvline(f, color="0.4", ls=":", lw=0.8, label=label if k == 0 else None)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"|H({output}, {input})| [{unit}]")
    ax.set_title(title or f"H({output}, {input})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
