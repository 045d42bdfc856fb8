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
from dataclasses import dataclass

import numpy as np

from frfdd.errors import CatalogueError
from frfdd.fe import Model
from frfdd.fe.model import ElementMatrices
from frfdd.system import System

__all__ = ["Case", "Change", "CaseDelta", "CatalogueError", "TaggedModelCatalogue", "combine_blocks",
           "single_cases", "pair_cases", "system_hash"]


@dataclass(frozen=True)
class Change:
    """A factor on the stiffness and mass of the elements named or tagged ``target``.

    ``stiffness=0, mass=0`` removes them; a stiffness loss that keeps the mass is
    ``stiffness=0.5, mass=1``.  ``kind`` is ``"factor"`` for any model; a structure's own
    catalogue model may define other kinds (its adapter in :mod:`frfdd.structures` names them).

    Raises
    ------
    CatalogueError
        For an empty target or kind, or a factor that is negative or not finite.
    """

    target: str
    stiffness: float = 0.0
    mass: float = 0.0
    kind: str = "factor"

    def __post_init__(self) -> None:
        if not isinstance(self.target, str) or not self.target:
            raise CatalogueError(f"a change's target must be an element name or tag, got {self.target!r}")
        if not isinstance(self.kind, str) or not self.kind:
            raise CatalogueError(f"change of {self.target!r}: kind must be a non-empty string, got {self.kind!r}")
        for what, value in (("stiffness", self.stiffness), ("mass", self.mass)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not np.isfinite(value) or value < 0:
                raise CatalogueError(f"change of {self.target!r}: {what} factor must be a finite number ≥ 0 "
                                     f"(0 removes, 1 keeps), got {value!r}")


@dataclass(frozen=True)
class Case:
    """One damage configuration.

    Attributes
    ----------
    label
        Unique name, e.g. ``"B3@0.5"`` or ``"B3@0+B7@0"``.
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
        return combine_blocks(blocks)

    def case_elements(self, case: Case) -> dict[int, ElementMatrices | None]:
        """The case's changed elements: element id → its contribution in the case (``None``: taken out).

        The protocol of :class:`frfdd.variants.VariantEngine`: with the intact contributions
        (``model.element_matrices``) it gives the case's matrices and each element group's
        stiffness in the case.
        """
        k, m = self._factors(case)
        out: dict[int, ElementMatrices | None] = {}
        for eid in k:
            em = self.model.element_matrices(eid)
            out[eid] = None if k[eid] == 0.0 and m[eid] == 0.0 else \
                ElementMatrices(dofs=em.dofs, K=k[eid] * np.asarray(em.K), M=m[eid] * np.asarray(em.M))
        return out

    def case_at(self, target: str, loss: float, category: str = "ladder") -> Case:
        """The case of ``target`` with the stiffness fraction ``loss`` lost (mass kept), labelled ``target@1-loss``.

        The steps of a severity ladder between the catalogue's levels (:mod:`frfdd.variants.ladders`).
        """
        if not 0.0 < float(loss) <= 1.0:
            raise CatalogueError(f"loss = {loss!r} of {target!r}: a fraction in (0, 1]")
        self._elements(target)
        keep = 1.0 - float(loss)
        return Case(f"{target}@{keep:g}", category, (Change(target, keep, 1.0),))

    def fingerprint(self) -> dict:
        """What identifies the model in a catalogue file: a hash of the baseline and one of the
        contributions of every element the cases change (they decide the variants)."""
        digest = hashlib.sha256()
        touched = sorted({eid for case in self.cases for change in case.changes for eid in self._elements(change.target)})
        for eid in touched:
            em = self.model.element_matrices(eid)
            for part in (em.dofs, em.K, em.M):
                digest.update(np.ascontiguousarray(part).tobytes())
        return {"kind": "tagged-model", "model": system_hash(self.baseline()), "elements": digest.hexdigest()}


def combine_blocks(blocks) -> CaseDelta:
    """One :class:`CaseDelta` from ``(ElementMatrices, stiffness factor, mass factor)`` blocks: the
    sum of ``factor · K_e`` and ``factor · M_e`` on the union of their DOFs."""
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
