"""Catalogues of your own structure from the command line: ``structure = "matrices"`` specifications.

The structure comes as a matrix file with named (and tagged) element contributions, as
:func:`frfdd.io.save_matrices` writes it for a :class:`frfdd.fe.Model` (via
:func:`frfdd.io.matrices.matrix_model_from_fe`) or for matrices of another FE code::

    [catalogue]
    structure = "matrices"
    model = "frame.npz"              # relative to this file
    inputs = ["8:uy"]
    outputs = ["4:uy", "8:uy"]

    [scenarios]
    targets = ["E1", "E2", "braces"] # element names or tags: one case each per level
    pairs = [["E1", "E2", "E3"]]     # every pair within each group, per level
    stiffness = [0.0, 0.5]           # stiffness factors (0 removes the stiffness)
    mass = [0.0, 1.0]                # mass factor at each level (default 1: the mass stays)

    [lines]
    n = 200
    fmin = 1.0
    fmax = 100.0

A level ``(s, m)`` gives cases labelled ``E1`` (when there is one level) or ``E1@s``; the
category is the stiffness loss in percent (``100%``, ``50%``), pairs ``double`` (or ``double
50%``).  The undamaged case comes first unless ``undamaged = false``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from frfdd.catalogue.scenarios import Case, Change, TaggedModelCatalogue
from frfdd.catalogue.spec_fields import Field, boolean, factors, groups, strings
from frfdd.errors import FrfddError, SpecError
from frfdd.io.matrices import load_matrices

__all__ = ["SPEC_SECTIONS", "from_spec", "scenario_cases"]

#: ``[scenarios]`` of a matrix-model specification.
SPEC_SECTIONS = {
    "scenarios": {
        "targets": Field(strings),
        "pairs": Field(groups),
        "stiffness": Field(factors, (0.0,)),
        "mass": Field(factors),
        "undamaged": Field(boolean, True),
    },
}


def _levels(stiffness: tuple[float, ...], mass: tuple[float, ...] | None) -> list[tuple[float, float]]:
    if mass is None:
        mass = (1.0,) * len(stiffness)
    elif len(mass) == 1:
        mass = mass * len(stiffness)
    if len(mass) != len(stiffness):
        raise SpecError(f"[scenarios] mass has {len(mass)} factors for {len(stiffness)} stiffness factors; "
                        f"give one, or one per stiffness factor")
    levels = list(zip(stiffness, mass))
    if len(set(levels)) != len(levels):
        raise SpecError(f"[scenarios] the levels (stiffness, mass) {levels} repeat")
    if (1.0, 1.0) in levels:
        raise SpecError("[scenarios] the level stiffness = 1, mass = 1 changes nothing (it is the undamaged case)")
    return levels


def scenario_cases(targets=(), pairs=(), stiffness=(0.0,), mass=None, undamaged: bool = True) -> list[Case]:
    """The cases of a ``[scenarios]`` section (see the module notes).

    Examples
    --------
    >>> [c.label for c in scenario_cases(["E1"], [["E1", "E2"]], stiffness=[0.0, 0.5])]
    ['undamaged', 'E1@0', 'E1@0.5', 'E1+E2@0', 'E1+E2@0.5']
    >>> scenario_cases(["E1"], stiffness=[0.2], mass=[1.0])[1].category
    '80%'
    """
    levels = _levels(tuple(stiffness), None if mass is None else tuple(mass))
    cases = [Case("undamaged", "undamaged")] if undamaged else []
    for s, m in levels:
        suffix = "" if len(levels) == 1 else f"@{s:g}"
        loss = f"{100 * (1 - s):.3g}%"
        cases += [Case(f"{t}{suffix}", loss, (Change(t, s, m),)) for t in targets]
    for s, m in levels:
        suffix = "" if len(levels) == 1 else f"@{s:g}"
        category = "double" if len(levels) == 1 else f"double {100 * (1 - s):.3g}%"
        for group in pairs:
            cases += [Case(f"{a}+{b}{suffix}", category, (Change(a, s, m), Change(b, s, m)))
                      for a, b in itertools.combinations(group, 2)]
    labels = [c.label for c in cases]
    repeated = sorted({x for x in labels if labels.count(x) > 1})
    if repeated:
        raise SpecError(f"[scenarios] cases repeat: {repeated} (a target in targets and in a pair label, "
                        f"or a pair in two groups)")
    return cases


def check_required(values: Mapping[str, Mapping[str, object]], structure: str, model_hint: str) -> None:
    """The keys a model-with-scenarios specification must give (``structure = "matrices"`` or ``"python"``).

    Raises
    ------
    SpecError
        Naming the missing key: ``[catalogue] model`` (with ``model_hint``), ``inputs``,
        ``outputs``, ``[lines] fmin``/``fmax``, or ``[scenarios] targets``/``pairs``.
    """
    head, lines, scenarios = values["catalogue"], values["lines"], values["scenarios"]
    if head["model"] is None:
        raise SpecError(f"[catalogue] model is missing: structure = {structure!r} needs {model_hint}")
    for key in ("inputs", "outputs"):
        if head[key] is None:
            raise SpecError(f"[catalogue] {key} is missing: give the DOF labels, e.g. {key} = [\"8:uy\"]")
    if lines["fmin"] is None or lines["fmax"] is None:  # (their order is a rule of the spec itself)
        raise SpecError(f"[lines] fmin and fmax are needed for structure = {structure!r} (Hz, above 0)")
    if scenarios["targets"] is None and scenarios["pairs"] is None:
        raise SpecError("[scenarios] needs targets or pairs (element names or tags of the model)")


def from_spec(values: Mapping[str, Mapping[str, object]], path: Path) -> dict:
    """The model, sensors and lines of a ``structure = "matrices"`` specification."""
    head, lines, scenarios = values["catalogue"], values["lines"], values["scenarios"]
    check_required(values, "matrices", "a matrix file with element contributions (.npz or .mat, e.g. written by "
                                       "frfdd.io.save_matrices)")
    model_path = Path(head["model"])
    if not model_path.is_absolute():
        model_path = path.parent / model_path
    try:
        model = load_matrices(model_path)
    except FrfddError as error:
        raise SpecError(f"[catalogue] model = {head['model']!r}: {error}") from None
    except (OSError, ValueError) as error:
        raise SpecError(f"[catalogue] model = {head['model']!r} cannot be read: {error}") from None
    if not model.elements:
        raise SpecError(f"[catalogue] model = {head['model']!r} holds no element contributions, so no scenario "
                        f"can change it (save a frfdd.fe.Model with frfdd.io.save_matrices(matrix_model_from_fe(...)))")
    known = set(model.system.labels)
    for key in ("inputs", "outputs"):
        unknown = [d for d in head[key] if d not in known]
        if unknown:
            nodes = sorted({int(label.split(":")[0]) for label in known})
            raise SpecError(f"[catalogue] {key}: {unknown} are not DOFs of the model "
                            f"(its nodes: {nodes[:20]}{' …' if len(nodes) > 20 else ''})")
    cases = scenario_cases(scenarios["targets"] or (), scenarios["pairs"] or (), scenarios["stiffness"],
                           scenarios["mass"], scenarios["undamaged"])
    return {"model": TaggedModelCatalogue(model, cases),
            "freqs": np.linspace(lines["fmin"], lines["fmax"], lines["n"]),
            "inputs": list(head["inputs"]), "outputs": list(head["outputs"])}
