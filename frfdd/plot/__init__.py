"""Matplotlib figures (imported only by studies and users, never by numerical layers)."""

from frfdd.plot.frf import plot_frf_overlay

__all__ = ["plot_frf_overlay"]
