"""A model's element contributions sorted for variants: the factors, the boundary, the static shapes.

:func:`model_parts` reads a model through the element protocol every frfdd model offers
(:class:`frfdd.fe.Model`, :class:`frfdd.io.MatrixModel`, a structure's own): ``assemble()``,
``element_matrices(id)``, ``element_id(name)``, ``group(tag)`` and ``elements``.  It resolves a
:class:`~frfdd.variants.Variability` into the model's *factors* — one per element of a
``per_element`` group, one per shared group — the elements in no group (they follow the common
modulus only), the boundary springs, and the elements whose stiffest deformations enter the
reduced basis.  Elements without stiffness (point masses) are in no factor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frfdd.errors import OptionError
from frfdd.variants.variability import Variability

__all__ = ["ModelParts", "model_parts", "element_name", "select_elements", "stiff_elements"]


def element_name(model, eid: int) -> str:
    """The name of element ``eid`` of any frfdd model (``""`` when it has none)."""
    element = model.elements[eid]
    return element if isinstance(element, str) else str(getattr(element, "name", "") or "")


def _known(model) -> str:
    names = [n for n in (element_name(model, e) for e in model.elements) if n]
    tags = sorted({t for e in model.elements.values() for t in getattr(e, "tags", ())})
    if not tags and hasattr(model, "_elements"):
        tags = sorted({t for e in model._elements for t in e[1]})
    shown = ", ".join(names[:12]) + (" …" if len(names) > 12 else "")
    return f"element names: {shown or 'none'}; tags: {', '.join(tags[:20]) or 'none'}"


def select_elements(model, target: str, what: str) -> list[int]:
    """Element ids of ``target``: the element of that name, or the elements of that tag.

    Raises
    ------
    OptionError
        Naming ``what`` and the model's element names and tags, when ``target`` is neither.
    """
    try:
        return [model.element_id(target)]
    except ValueError:
        pass
    try:
        return list(model.group(target))
    except ValueError:
        raise OptionError(f"{what} = {target!r} is neither an element name nor a tag of the model "
                          f"({_known(model)})") from None


def stiff_elements(model, ids) -> list[int]:
    """The elements of ``ids`` with a stiffness contribution (not point masses), in the given order."""
    return [eid for eid in ids if np.any(np.asarray(model.element_matrices(eid).K) != 0.0)]


@dataclass(frozen=True, eq=False)
class ModelParts:
    """The resolved factors of a model's variants.

    Attributes
    ----------
    factor_names
        One name per factor: the element's name for ``per_element`` groups, else the group's target.
    factor_elements
        The element ids each factor multiplies.
    factor_groups
        Index into ``Variability.groups`` of each factor.
    rest_elements
        Stiff elements in no group and not boundary (they follow the modulus only).
    boundary_elements
        The boundary springs (stiff elements of ``Variability.boundary``).
    shape_elements
        ``(element id, number of shapes)`` of the elements whose stiffest deformations enter the
        basis, in factor order.
    """

    factor_names: tuple[str, ...]
    factor_elements: tuple[tuple[int, ...], ...]
    factor_groups: tuple[int, ...]
    rest_elements: tuple[int, ...]
    boundary_elements: tuple[int, ...]
    shape_elements: tuple[tuple[int, int], ...]

    @property
    def n_factors(self) -> int:
        return len(self.factor_names)

    def factor_index(self) -> dict[int, int]:
        """Element id → its factor."""
        return {eid: k for k, ids in enumerate(self.factor_elements) for eid in ids}


def model_parts(model, variability: Variability) -> ModelParts:
    """Resolve ``variability``'s groups and boundary on ``model`` (see the module notes).

    Raises
    ------
    OptionError
        A target that is neither an element name nor a tag, a group without stiff elements, or a
        boundary whose elements are also in a group.
    """
    claimed: set[int] = set()
    boundary: list[int] = []
    if variability.boundary is not None:
        boundary = stiff_elements(model, select_elements(model, variability.boundary, "variability boundary"))
        if not boundary:
            raise OptionError(f"variability boundary = {variability.boundary!r}: none of its elements has stiffness")
        claimed.update(boundary)
    names, elements, groups, shapes = [], [], [], []
    for g, scatter in enumerate(variability.groups):
        ids = [e for e in stiff_elements(model, select_elements(model, scatter.target, "variability group"))
               if e not in claimed]
        if not ids:
            raise OptionError(f"variability group {scatter.target!r}: it has no stiff elements of its own "
                              f"(point masses only, or all in earlier groups or the boundary)")
        claimed.update(ids)
        if scatter.per_element:
            for eid in ids:
                names.append(element_name(model, eid) or f"{scatter.target}#{eid}")
                elements.append((eid,))
                groups.append(g)
        else:
            names.append(scatter.target)
            elements.append(tuple(ids))
            groups.append(g)
        shapes += [(eid, scatter.element_shapes) for eid in ids if scatter.element_shapes]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise OptionError(f"variability: factor names {repeated[:5]} repeat (name the elements uniquely)")
    rest = tuple(stiff_elements(model, [e for e in model.elements if e not in claimed]))
    return ModelParts(tuple(names), tuple(elements), tuple(groups), rest, tuple(boundary), tuple(shapes))
