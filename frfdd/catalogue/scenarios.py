"""Damage scenarios and the models that turn them into low-rank matrix changes.

A :class:`Case` names a damage configuration.  A *catalogue model* gives the undamaged
system, and for each case the change of K and M on the few DOFs it touches (for the
Woodbury path) and the whole damaged system (for the re-solve reference path).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from frfdd.errors import CatalogueError
from frfdd.fe import Model
from frfdd.structures import fte
from frfdd.system import System

__all__ = ["Case", "Change", "CaseDelta", "CatalogueError", "TaggedModelCatalogue", "FteCatalogue",
           "single_cases", "pair_cases", "system_hash"]


@dataclass(frozen=True)
class Change:
    """A factor on the stiffness and mass of the elements named or tagged ``target``.

    ``stiffness=0, mass=0`` removes them; the truss's half-area state is a ``kind``.
    """

    target: str
    stiffness: float = 0.0
    mass: float = 0.0
    kind: str = "factor"


@dataclass(frozen=True)
class Case:
    """One damage configuration.

    Attributes
    ----------
    label
        Unique name, e.g. ``"D3F1"`` or ``"D3F1+D3F2"``.
    category
        Group for accuracy tables (``undamaged``, ``50%``, ``100%``, ``double``, …).
    changes
        What is changed (empty for the undamaged case).
    """

    label: str
    category: str
    changes: tuple[Change, ...] = ()

    @property
    def members(self) -> tuple[str, ...]:
        return tuple(c.target for c in self.changes)

    def to_json(self) -> str:
        """The case as JSON (stored in the catalogue file)."""
        return json.dumps({"label": self.label, "category": self.category,
                           "changes": [[c.target, c.stiffness, c.mass, c.kind] for c in self.changes]})

    @classmethod
    def from_json(cls, text: str) -> "Case":
        data = json.loads(text)
        return cls(data["label"], data["category"], tuple(Change(*c) for c in data["changes"]))


@dataclass(frozen=True, eq=False)
class CaseDelta:
    """The change of a case on the DOFs it touches: ``K_d = K + P ΔK Pᵀ`` (P selects ``dofs``)."""

    dofs: np.ndarray
    dK: np.ndarray
    dM: np.ndarray


def system_hash(system: System) -> str:
    """SHA-256 of a system's matrices and DOF labels (identifies a catalogue's baseline)."""
    digest = hashlib.sha256()
    for matrix in (system.K, system.M):
        csr = matrix.tocsr()
        csr.sort_indices()
        for part in (csr.indptr, csr.indices, csr.data):
            digest.update(np.ascontiguousarray(part).tobytes())
    digest.update(json.dumps(system.labels).encode())
    return digest.hexdigest()


def single_cases(targets: Sequence[str], stiffness: float = 0.0, mass: float = 0.0, category: str = "single",
                 suffix: str = "") -> list[Case]:
    """One case per target with the given factors."""
    return [Case(f"{t}{suffix}", category, (Change(t, stiffness, mass),)) for t in targets]


def pair_cases(groups: Iterable[Sequence[str]], stiffness: float = 0.0, mass: float = 0.0,
               category: str = "double") -> list[Case]:
    """All pairs of targets within each group (e.g. the diagonals of one bay)."""
    cases = []
    for group in groups:
        for a, b in itertools.combinations(group, 2):
            cases.append(Case(f"{a}+{b}", category, (Change(a, stiffness, mass), Change(b, stiffness, mass))))
    return cases


class TaggedModelCatalogue:
    """Scenarios on any :class:`frfdd.fe.Model`: factors on named or tagged elements.

    Parameters
    ----------
    model
        The undamaged finite-element model.
    cases
        The scenarios; each change's ``target`` is an element name or a tag.
    """

    def __init__(self, model: Model, cases: Sequence[Case]):
        self.model = model
        self.cases = list(cases)
        labels = [c.label for c in self.cases]
        if len(set(labels)) != len(labels):
            raise CatalogueError("case labels repeat: " + ", ".join(sorted({x for x in labels if labels.count(x) > 1})))
        for case in self.cases:
            for change in case.changes:
                self._elements(change.target)

    def _elements(self, target: str) -> list[int]:
        try:
            return [self.model.element_id(target)]
        except ValueError:
            pass
        try:
            return self.model.group(target)
        except ValueError:
            raise CatalogueError(f"scenario target {target!r} is neither an element name nor a tag of the model") from None

    def baseline(self) -> System:
        """The undamaged system."""
        return self.model.assemble()

    def _factors(self, case: Case) -> tuple[dict[int, float], dict[int, float]]:
        k, m = {}, {}
        for change in case.changes:
            if change.kind != "factor":
                raise CatalogueError(f"case {case.label!r}: change kind {change.kind!r} needs a structure-specific model")
            for eid in self._elements(change.target):
                k[eid] = k.get(eid, 1.0) * change.stiffness
                m[eid] = m.get(eid, 1.0) * change.mass
        return k, m

    def case_system(self, case: Case) -> System:
        """The damaged system of a case, fully assembled (the re-solve path)."""
        k, m = self._factors(case)
        return self.model.assemble(stiffness_factors=k, mass_factors=m, name=case.label)

    def delta(self, case: Case) -> CaseDelta:
        """The case's change of K and M on the DOFs its elements touch (the Woodbury path)."""
        k, m = self._factors(case)
        blocks = [(self.model.element_matrices(eid), k[eid] - 1.0, m[eid] - 1.0) for eid in k]
        return _combine(blocks)

    def fingerprint(self) -> dict:
        """What identifies the model in a catalogue file (a hash of the baseline)."""
        return {"kind": "tagged-model", "model": system_hash(self.baseline())}


def _combine(blocks) -> CaseDelta:
    if not blocks:
        return CaseDelta(np.zeros(0, dtype=int), np.zeros((0, 0)), np.zeros((0, 0)))
    dofs = np.unique(np.concatenate([b[0].dofs for b in blocks]))
    where = {d: i for i, d in enumerate(dofs)}
    dK = np.zeros((dofs.size, dofs.size))
    dM = np.zeros((dofs.size, dofs.size))
    for em, k_factor, m_factor in blocks:
        idx = np.array([where[d] for d in em.dofs])
        dK[np.ix_(idx, idx)] += k_factor * em.K
        dM[np.ix_(idx, idx)] += m_factor * em.M
    return CaseDelta(dofs, dK, dM)


@dataclass
class FteCatalogue:
    """The truss's 113 configurations (spec ``fte-truss.md``) on a model of given parameters.

    A removed diagonal loses its element and its two end masses; a half-area diagonal its
    section (I and J from the tube formula), its end masses staying.
    """

    params: fte.Parameters = fte.INITIAL
    states: list | None = None
    n_bays: int = fte.N_BAYS

    def __post_init__(self) -> None:
        if self.states is None:
            self.states = fte.damage_states(self.n_bays)
        self._base = fte.build(self.params, n_bays=self.n_bays)
        self.cases = [Case(s.label, s.category, tuple([Change(n, 0.0, 0.0, "removed") for n in s.removed]
                                                      + [Change(n, 1.0, 1.0, "half-area") for n in s.half_area]))
                      for s in self.states]
        self._by_label = {s.label: s for s in self.states}
        self._half_section = fte.diagonal_section(half_area=True)
        self._system: System | None = None
        self._fingerprint: dict | None = None

    def baseline(self) -> System:
        """The undamaged truss of these parameters (assembled once)."""
        if self._system is None:
            self._system = self._base.assemble()
        return self._system

    def _damage(self, case: Case) -> fte.Damage:
        return self._by_label[case.label]

    def case_system(self, case: Case) -> System:
        """The damaged truss of a case, rebuilt and assembled (the re-solve path)."""
        return fte.build(self.params, self._damage(case), n_bays=self.n_bays).assemble(name=case.label)

    def delta(self, case: Case) -> CaseDelta:
        """The case's change of K and M: removed diagonals and end masses, or half-area sections."""
        damage = self._damage(case)
        base = self._base
        blocks = []
        for name in damage.removed:
            for element in (name, f"{name}:m1", f"{name}:m2"):
                try:
                    eid = base.element_id(element)
                except ValueError:
                    continue  # base ends of level-1 diagonals carry no mass
                blocks.append((base.element_matrices(eid), -1.0, -1.0))
        for name in damage.half_area:  # the same member with the half-area tube: no rebuild of the truss
            eid = base.element_id(name)
            thinner = replace(base.elements[eid], section=self._half_section)
            blocks.append((base.element_matrices(eid), -1.0, -1.0))
            blocks.append((base.element_part(eid, *thinner.matrices(base.coordinates)), 1.0, 1.0))
        return _combine(blocks)

    def fingerprint(self) -> dict:
        """The parameters and a hash of the baseline."""
        if self._fingerprint is None:
            self._fingerprint = {"kind": "fte", "params": self.params.as_dict(), "n_bays": self.n_bays,
                                 "model": system_hash(self.baseline())}
        return dict(self._fingerprint)
