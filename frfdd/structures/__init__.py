"""Ready-made models: the FTE truss (:mod:`frfdd.structures.fte`) and simple beams."""

from frfdd.structures import beams, fte

__all__ = ["beams", "fte"]
