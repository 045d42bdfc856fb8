"""The virtual rig's matrices: the intact as-built truss, and each configuration's by element changes.

A configuration's matrices (:class:`_Template`) derive from the intact truss of its as-built values
and base (:func:`_intact`, built once): a removed diagonal takes its tube and end masses out, a
thinner one swaps its tube for the thinner section's; each diagonal's own stiffness is kept so
that any modulus factors make the elastic stiffness exactly (:meth:`_Template.stiffness`).
Used by :mod:`frfdd.structures.fte_rig`; held to the direct build in ``tests/test_realisations.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frfdd.fe.elements import Spring
from frfdd.fe.grouped import GroupScaling
from frfdd.structures import fte

__all__: list[str] = []


@dataclass(frozen=True, eq=False)
class _Template:
    """A configuration's matrices with every diagonal at its nominal modulus, and each diagonal's own stiffness.

    A beam's stiffness is linear in its Young's modulus (``G = E / (2 (1 + ν))`` follows it) and its
    mass does not depend on it, so the elastic stiffness with diagonal factors ``f_d`` is
    ``K_E(1) + Σ_d (f_d − 1) K_d`` exactly (``elastic``, a :class:`~frfdd.fe.grouped.GroupScaling`
    at factors 1 over the diagonals ``names``): one model build per configuration serves every
    scatter and re-assembly draw (held to the direct build in ``tests/test_realisations.py``).
    """

    elastic: GroupScaling   # dense, N/m (diagonals at factor 1, springs out) and each diagonal's part
    springs: np.ndarray     # dense, the base springs, N/m and N·m/rad
    mass: np.ndarray        # dense, kg and kg·m²
    dofs: object
    names: tuple[str, ...]

    def stiffness(self, factors: dict[str, float]) -> np.ndarray:
        """Dense elastic stiffness with diagonal ``name`` at ``factors[name]`` × its nominal modulus."""
        out = self.elastic(np.array([factors[name] for name in self.names]))
        return 0.5 * (out + out.T)


#: Templates of the configurations last used (any rig of the same as-built values and base).
_TEMPLATES: dict[tuple[str, str, str], _Template] = {}
_TEMPLATES_KEPT = 16
@dataclass(frozen=True, eq=False)
class _Intact:
    """The intact truss of one as-built value set and base, from which every configuration's template derives."""

    template: _Template            # its matrices (no per-diagonal parts)
    model: object                  # the built model (element ids, coordinates)
    tubes: dict                    # diagonal → its tube's assembled part
    ids: dict[str, int]            # diagonal → its tube's element id
    end_masses: dict[str, list]    # diagonal → its end masses' element ids (tagged with its name)


#: The intact truss of recent as-built values and bases (damaged templates derive from it).
_INTACT: dict[tuple[str, str], _Intact] = {}
_INTACT_KEPT = 8


def _intact(as_built: fte.Parameters, base: fte.FlexibleBase | None) -> _Intact:
    key = (repr(as_built), repr(base))
    if key not in _INTACT:
        model = fte.build(as_built, fte.UNDAMAGED, base=base)
        springs = [eid for eid, el in model.elements.items() if isinstance(el, Spring)]
        elastic = model.assemble(stiffness_factors={eid: 0.0 for eid in springs})
        n = elastic.n_dof
        spring_k = np.zeros((n, n))
        for eid in springs:
            part = model.element_matrices(eid)
            spring_k[np.ix_(part.dofs, part.dofs)] += part.K
        names = set(fte.diagonal_names())
        ids = {element.name: eid for eid, element in model.elements.items() if getattr(element, "name", None) in names}
        end_masses: dict[str, list] = {}
        for eid, element in model.elements.items():
            for tag in set(element.tags) & names:
                end_masses.setdefault(tag, []).append(eid)
        while len(_INTACT) >= _INTACT_KEPT:
            _INTACT.pop(next(iter(_INTACT)))
        template = _Template(GroupScaling(elastic.K.toarray(), np.zeros((0, n, n))), spring_k, elastic.M.toarray(),
                             elastic.dofs, ())
        _INTACT[key] = _Intact(template, model, {name: model.element_matrices(eid) for name, eid in ids.items()},
                               ids, end_masses)
    return _INTACT[key]


def _template(as_built: fte.Parameters, base: fte.FlexibleBase | None, damage: fte.Damage) -> _Template:
    """The configuration's template, from the intact truss's matrices with the damaged diagonals' element changes.

    A removed diagonal takes its tube and its two end masses out; a thinner one (half area, any
    area loss) swaps its tube's matrices for those of the thinner section.  Equal to the
    configuration built and assembled directly up to the order of the sums (``tests/test_realisations.py``).
    """
    key = (repr(as_built), repr(base), repr(damage))
    if key not in _TEMPLATES:
        truss = _intact(as_built, base)
        intact, model, parts = truss.template, truss.model, truss.tubes
        elastic, mass = intact.elastic.reference.copy(), intact.mass.copy()
        tubes = {}
        for name in damage.members:
            if name in damage.removed:
                for part in [parts[name], *(model.element_matrices(eid) for eid in truss.end_masses.get(name, ()))]:  # tube, end masses
                    elastic[np.ix_(part.dofs, part.dofs)] -= part.K
                    mass[np.ix_(part.dofs, part.dofs)] -= part.M
                continue
            old = parts[name]
            tubes[name] = new = fte.thinner_tube_part(model, truss.ids[name], damage.area_fraction(name))
            elastic[np.ix_(old.dofs, old.dofs)] += new.K - old.K
            mass[np.ix_(old.dofs, old.dofs)] += new.M - old.M
        names = [name for name in fte.diagonal_names() if name not in damage.removed]
        scaling = GroupScaling.from_elements([[tubes.get(name, parts[name])] for name in names],
                                             0.5 * (elastic + elastic.T), at=1.0, names=names)
        while len(_TEMPLATES) >= _TEMPLATES_KEPT:
            _TEMPLATES.pop(next(iter(_TEMPLATES)))
        _TEMPLATES[key] = _Template(scaling, intact.springs, 0.5 * (mass + mass.T), intact.dofs, tuple(names))
    else:
        _TEMPLATES[key] = _TEMPLATES.pop(key)  # most recently used last
    return _TEMPLATES[key]
