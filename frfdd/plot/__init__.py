"""Matplotlib figures (imported only by studies and users, never by numerical layers)."""

from frfdd.plot.bridge import plot_girder_fields, plot_modal_comparison
from frfdd.plot.detection import plot_accuracy_by_category, plot_confusion, plot_members_3d
from frfdd.plot.frf import plot_frf_overlay

__all__ = ["plot_frf_overlay", "plot_accuracy_by_category", "plot_confusion", "plot_members_3d", "plot_girder_fields",
           "plot_modal_comparison"]
