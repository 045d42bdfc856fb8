"""Ready-made models: the FTE truss (:mod:`frfdd.structures.fte`), the Z24-type bridge
(:mod:`frfdd.structures.z24`) and simple beams."""

from frfdd.structures import beams, fte, z24

__all__ = ["beams", "fte", "z24"]
