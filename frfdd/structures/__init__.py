"""Ready-made models: the FTE truss (:mod:`frfdd.structures.fte`), the Z24-type bridge
(:mod:`frfdd.structures.z24`) and simple beams.

Their catalogue adapters (:mod:`frfdd.structures.fte_catalogue`, :mod:`frfdd.structures.nbay_catalogue`)
are the structures ``"fte"`` and ``"nbay"`` of the ``frfdd.structures`` entry-point group, registered
in frfdd's ``pyproject.toml`` the way a user's package registers its own.  ``import frfdd`` does
not import this package; ``frfdd.structures`` does on first access.
"""

from frfdd.structures import beams, fte, z24

__all__ = ["beams", "fte", "z24"]
