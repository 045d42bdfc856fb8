"""The matplotlib entry point of the figure modules: a non-interactive backend unless one is set."""

from __future__ import annotations

__all__ = ["pyplot"]


def pyplot():
    """``matplotlib.pyplot``, with the file-only Agg backend unless the user chose another."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt
