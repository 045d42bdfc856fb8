"""A specification's ``[variability]`` as a variant engine: the route of ``frfdd catalogue train-detector SPEC.toml``.

:func:`training_from_spec` reads a catalogue specification (:mod:`frfdd.catalogue.spec`) and
its ``[variability]`` section (:mod:`frfdd.catalogue.variability_fields`) and returns the
:class:`~frfdd.variants.VariantEngine` of the specification's model, lines, sensors, quantity and
damping, with the cases the catalogue holds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from frfdd.catalogue.scenarios import Case
from frfdd.catalogue.spec import load_spec, spec_values
from frfdd.errors import FrfddError, OptionError, SpecError
from frfdd.variants.engine import VariantEngine
from frfdd.variants.variability import Remeasure, Scatter, Variability

__all__ = ["TrainingSpec", "training_from_spec", "variability_from_values"]


@dataclass(frozen=True, eq=False)
class TrainingSpec:
    """What a specification gives for training a detector.

    Attributes
    ----------
    engine
        The variant engine of the specification's model.
    cases
        The catalogue's cases.
    remeasure
        What a second test of one assembly draws again.
    false_alarm
        The stated false-alarm rate.
    """

    engine: VariantEngine
    cases: list[Case]
    remeasure: Remeasure
    false_alarm: float


def variability_from_values(table: dict) -> tuple[Variability, Remeasure, float]:
    """The :class:`~frfdd.variants.Variability`, :class:`~frfdd.variants.Remeasure` and false-alarm rate of a
    checked ``[variability]`` table (keys left out take the defaults).

    Raises
    ------
    SpecError
        Naming ``[variability]``, the key and the valid values.
    """
    try:
        groups = tuple(Scatter(**g) for g in table.get("groups") or ())
        given = {k: table[k] for k in ("boundary", "boundary_range", "modulus_std", "damping_std", "noise", "n_avg")
                 if table.get(k) is not None}
        variability = Variability(groups, **given)
        remeasure = Remeasure(table["remeasure"]) if table.get("remeasure") else Remeasure()
    except OptionError as error:
        raise SpecError(f"[variability] {error}") from None
    return variability, remeasure, float(table.get("false_alarm") or 0.01)


def training_from_spec(path: str | Path, *, n_basis: int | None = None) -> TrainingSpec:
    """The variant engine and cases of a catalogue specification with a ``[variability]`` section.

    Raises
    ------
    SpecError
        A specification without ``[variability]``, or with values the model refuses (a group
        that names no element, a boundary without stiffness), naming the file and the key.
    """
    path = Path(path)
    values, sections = spec_values(path)
    if "variability" not in sections:
        raise SpecError(f"{path}: no [variability] section: say what a test may differ in from the model "
                        f"(element groups' std, boundary, modulus, damping, noise; see frfdd.catalogue."
                        f"variability_fields), or train on the catalogue's FRFs with train-detector CATALOGUE.h5")
    variability, remeasure, false_alarm = variability_from_values(values["variability"])
    spec, _, _ = load_spec(path)
    try:
        engine = VariantEngine(spec.model, variability, spec.damping, spec.freqs, spec.outputs, spec.inputs,
                               quantity=spec.quantity, n_basis=n_basis)
    except OptionError as error:
        raise SpecError(f"{path}: [variability] {error}") from None
    except FrfddError as error:
        raise SpecError(f"{path}: the model cannot make variants: {error}") from None
    return TrainingSpec(engine, list(spec.model.cases), remeasure, false_alarm)
