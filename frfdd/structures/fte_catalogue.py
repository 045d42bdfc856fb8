"""The FTE truss as a catalogue model: its 113 damage configurations as low-rank matrix changes.

A :class:`~frfdd.catalogue.Case` of the truss says everything about its damage in its changes:
``Change(name, 0, 0, "removed")`` takes a diagonal out with its two end masses, ``Change(name,
kind="half-area")`` gives it the half-area tube (``I`` and ``J`` from the tube formula, its own mass
following the area; the end masses stay).  Nothing is looked up by label.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path

from frfdd.catalogue.scenarios import Case, CaseDelta, Change, combine_blocks, system_hash
from frfdd.catalogue.spec_fields import _POSITIVE, Field
from frfdd.errors import CatalogueError, FrfddError, SpecError
from frfdd.structures import fte
from frfdd.system import System

__all__ = ["FteCatalogue", "REMOVED", "HALF_AREA", "case_of", "damage_of", "from_spec", "SPEC_SECTIONS"]

#: Change kinds of truss cases.
REMOVED, HALF_AREA, AREA = "removed", "half-area", "area"


def case_of(damage: fte.Damage) -> Case:
    """The case of a truss damage configuration (removed, half-area and thinner diagonals)."""
    return Case(damage.label, damage.category, tuple([Change(n, 0.0, 0.0, REMOVED) for n in damage.removed]
                                                     + [Change(n, 1.0, 1.0, HALF_AREA) for n in damage.half_area]
                                                     + [Change(n, 1.0 - loss, 1.0 - loss, AREA)
                                                        for n, loss in damage.area_loss]))


def damage_of(case: Case) -> fte.Damage:
    """The truss damage configuration a case describes (its changes must be truss kinds)."""
    removed, half, area = [], [], []
    for change in case.changes:
        if change.kind == REMOVED:
            removed.append(change.target)
        elif change.kind == HALF_AREA:
            half.append(change.target)
        elif change.kind == AREA:
            area.append((change.target, 1.0 - float(change.stiffness)))
        else:
            raise CatalogueError(f"case {case.label!r}: change kind {change.kind!r} is not a truss change "
                                 f"(valid: {REMOVED!r}, {HALF_AREA!r}, {AREA!r})")
    return fte.Damage(tuple(removed), tuple(half), case.label, case.category, tuple(area))


@dataclass
class FteCatalogue:
    """The truss's configurations (spec ``fte-truss.md``; default: all 113) on a model of given parameters.

    Parameters
    ----------
    params
        Truss parameters (SI).
    states
        Damage configurations (default :func:`frfdd.structures.fte.damage_states`).
    n_bays
        Bays of the truss (8 is the FTE truss; others for the scale benchmarks).
    base
        ``None``: the clamped base of the spec; a :class:`~frfdd.structures.fte.FlexibleBase`: springs
        and plates at the four corners (the variants' model, whose base varies).
    """

    params: fte.Parameters = fte.INITIAL
    states: list | None = None
    n_bays: int = fte.N_BAYS
    base: fte.FlexibleBase | None = None

    def __post_init__(self) -> None:
        if self.states is None:
            self.states = fte.damage_states(self.n_bays)
        self._base = fte.build(self.params, n_bays=self.n_bays, base=self.base)
        self.cases = [case_of(s) for s in self.states]
        self._system: System | None = None
        self._fingerprint: dict | None = None

    def baseline(self) -> System:
        """The undamaged truss of these parameters (assembled once)."""
        if self._system is None:
            self._system = self._base.assemble()
        return self._system

    @property
    def model(self):
        """The undamaged truss model (elements named and tagged as :func:`frfdd.structures.fte.build` makes them)."""
        return self._base

    def case_system(self, case: Case) -> System:
        """The damaged truss of a case, rebuilt and assembled (the re-solve path)."""
        return fte.build(self.params, damage_of(case), n_bays=self.n_bays, base=self.base).assemble(name=case.label)

    def case_elements(self, case: Case) -> dict:
        """The case's changed elements, element id → contribution (``None``: out), as
        :class:`frfdd.variants.VariantEngine` reads them: a removed diagonal's tube and end masses out, a
        thinner one's tube swapped (half area or any area fraction)."""
        damage = damage_of(case)
        base, out = self._base, {}
        for name in damage.removed:
            for element in (name, f"{name}:m1", f"{name}:m2"):
                try:
                    out[base.element_id(element)] = None
                except ValueError:
                    continue  # base ends of level-1 diagonals carry no mass
        for name in (*damage.half_area, *(n for n, _ in damage.area_loss)):
            eid = base.element_id(name)
            out[eid] = fte.thinner_tube_part(base, eid, damage.area_fraction(name))
        return out

    def case_at(self, target: str, loss: float, category: str = "ladder") -> Case:
        """Diagonal ``target`` keeping the area fraction ``1 − loss`` (labelled ``target-{100 loss}``), a
        severity ladder's step."""
        damage = fte.Damage(area_loss=((target, float(loss)),), label=f"{target}-{round(100 * float(loss))}",
                            category=category) if float(loss) < 1.0 else fte.Damage(removed=(target,), label=target,
                                                                                 category=category)
        return case_of(damage)

    def delta(self, case: Case) -> CaseDelta:
        """The case's change of K and M (:meth:`case_elements` as blocks): removed diagonals and end masses, or
        thinner sections."""
        blocks = []
        for eid, new in self.case_elements(case).items():
            blocks.append((self._base.element_matrices(eid), -1.0, -1.0))
            if new is not None:
                blocks.append((new, 1.0, 1.0))
        return combine_blocks(blocks)

    def fingerprint(self) -> dict:
        """The parameters and a hash of the baseline."""
        if self._fingerprint is None:
            self._fingerprint = {"kind": "fte", "params": self.params.as_dict(), "n_bays": self.n_bays,
                                 "model": system_hash(self.baseline())}
            if self.base is not None:
                self._fingerprint["base"] = repr(self.base)
        return dict(self._fingerprint)


#: The truss's own section of a specification: ``[parameters]``, truss parameters in SI units
#: (missing ones stay initial).
SPEC_SECTIONS = {"parameters": {f.name: Field(_POSITIVE) for f in fields(fte.Parameters)}}


def from_spec(values: Mapping[str, Mapping[str, object]], path: Path) -> dict:
    """The model, sensors and lines of a ``structure = "fte"`` specification (see
    :mod:`frfdd.catalogue.spec`): ``[parameters]`` on the initial truss, the truss's sensors
    (or ``[catalogue] inputs``/``outputs`` among them), its lines (``[lines] n``, ``fmin``,
    ``fmax``; default 400 lines over 2–56 Hz)."""
    head, lines = values["catalogue"], values["lines"]
    if head["model"] is not None:
        raise SpecError("[catalogue] model is for structure = 'matrices' or 'python'; the truss is built from [parameters]")
    for key, sensors in (("inputs", fte.INPUTS), ("outputs", fte.OUTPUTS)):
        unknown = [d for d in head[key] or () if d not in sensors]
        if unknown:
            raise SpecError(f"[catalogue] {key}: {unknown} are not truss {key} (valid: {list(sensors)})")
    given = {k: v for k, v in values["parameters"].items() if v is not None}
    fmin = lines["fmin"] if lines["fmin"] is not None else 2.0
    fmax = lines["fmax"] if lines["fmax"] is not None else 56.0
    if not fmin < fmax:
        raise SpecError(f"[lines] fmin ({fmin:g}) must be below fmax ({fmax:g})")
    try:
        model = FteCatalogue(fte.INITIAL.with_values(**given))
    except FrfddError as error:
        raise SpecError(f"[parameters]: {error}") from None
    return {"model": model, "freqs": fte.frequency_lines(lines["n"], fmin, fmax),
            "inputs": list(head["inputs"] or fte.INPUTS), "outputs": list(head["outputs"] or fte.OUTPUTS)}
