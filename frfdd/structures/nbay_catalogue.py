"""The N-bay truss as a catalogue model from the command line: ``structure = "nbay"`` specifications.

The FTE truss with any number of bays (:func:`frfdd.structures.fte.build` with ``n_bays``; the
mid-plate at level ``n_bays // 2``), its damage configurations :func:`~frfdd.structures.fte.damage_states`
(1 + 4n half-area, 4n removed, 6n pairs within a bay) or a choice of them::

    [catalogue]
    structure = "nbay"
    output = "truss4.h5"           # relative to this file

    [nbay]
    n_bays = 4                     # integer >= 1
    categories = ["undamaged", "100%", "double"]   # default: all four
    bays = [1, 2]                  # diagonals of these bays only (default: every bay)

    [parameters]                   # truss parameters (SI); missing ones stay initial
    E_L = 70e9

The catalogue model is :class:`~frfdd.structures.fte_catalogue.FteCatalogue` (``n_bays``,
``states``), so a file built from this specification equals one built from Python.  Without
``[catalogue] inputs``/``outputs`` the sensors are placed as on the FTE truss, at this truss's
own levels (:func:`sensors`): inputs ``ux`` at corner 0 and ``uy`` at corner 1 of the top level,
outputs at the four corners of the mid level ``n_bays // 2`` (when above the base) and of the
top level.  ``[catalogue] inputs``/``outputs`` may name any DOF of the truss.  The lines are the
truss's (``[lines] n``, ``fmin``, ``fmax``; defaults of :func:`frfdd.structures.fte.frequency_lines`).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from frfdd.catalogue.spec_fields import Field, SpecValueError, integer, strings, toml_text, type_name
from frfdd.errors import FrfddError, SpecError
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import SPEC_SECTIONS as _FTE_SECTIONS
from frfdd.structures.fte_catalogue import FteCatalogue

__all__ = ["SPEC_SECTIONS", "CATEGORIES", "from_spec", "sensors", "select_states"]

#: The categories of :func:`frfdd.structures.fte.damage_states`, in their order.
CATEGORIES: tuple[str, ...] = ("undamaged", "50%", "100%", "double")

_BAY = integer(1)


def _categories(value: object) -> tuple[str, ...]:
    """A non-empty array of distinct categories among :data:`CATEGORIES`."""
    listed = ", ".join(repr(c) for c in CATEGORIES)
    if not isinstance(value, list) or not value:
        raise SpecValueError(f"must be a non-empty array of categories ({listed}), not "
                             f"{'an empty array' if value == [] else type_name(value)}")
    chosen = strings(value)
    for k, item in enumerate(chosen):
        if item not in CATEGORIES:
            raise SpecValueError(f"item {k + 1} ({toml_text(item)}) is not a category; valid categories: {listed}")
    return chosen


def _bays(value: object) -> tuple[int, ...]:
    """A non-empty array of distinct bay numbers (integers >= 1)."""
    if not isinstance(value, list) or not value:
        raise SpecValueError(f"must be a non-empty array of bay numbers (integers >= 1), not "
                             f"{'an empty array' if value == [] else type_name(value)}")
    out: list[int] = []
    for k, item in enumerate(value):
        try:
            bay = _BAY(item)
        except SpecValueError as error:
            raise SpecValueError(f"item {k + 1} ({toml_text(item)}) {error}") from None
        if bay in out:
            raise SpecValueError(f"item {k + 1} ({toml_text(item)}) repeats")
        out.append(bay)
    return tuple(out)


#: The N-bay truss's sections: ``[nbay]`` (its size and which configurations) and the truss's
#: ``[parameters]`` (the same table as ``structure = "fte"``).
SPEC_SECTIONS = {
    "nbay": {
        "n_bays": Field(integer(1), required=True),
        "categories": Field(_categories, CATEGORIES),
        "bays": Field(_bays),
    },
    "parameters": _FTE_SECTIONS["parameters"],
}


def sensors(n_bays: int) -> tuple[list[str], list[str]]:
    """The default inputs and outputs of an ``n_bays``-bay truss (the FTE truss's, at its levels).

    Parameters
    ----------
    n_bays
        Bays of the truss (>= 1).

    Returns
    -------
    inputs, outputs
        DOF labels: inputs ``ux`` at corner 0 and ``uy`` at corner 1 of the top level; outputs
        ``ux, uy, ux, uy`` at corners 0–3 of the mid level ``n_bays // 2`` (left out when it is the
        base) and of the top level.  For 8 bays these are ``fte.INPUTS`` and ``fte.OUTPUTS``.

    Examples
    --------
    >>> sensors(2)
    (['21:ux', '22:uy'], ['11:ux', '12:uy', '13:ux', '14:uy', '21:ux', '22:uy', '23:ux', '24:uy'])
    """
    comps = ("ux", "uy", "ux", "uy")
    inputs = [f"{fte.node_id(n_bays, 0)}:ux", f"{fte.node_id(n_bays, 1)}:uy"]
    levels = sorted({level for level in (n_bays // 2, n_bays) if level > 0})
    outputs = [f"{fte.node_id(level, c)}:{comps[c]}" for level in levels for c in range(4)]
    return inputs, outputs


def _bay_of(diagonal: str) -> int:
    return int(diagonal[1:diagonal.index("F")])


def select_states(n_bays: int, categories=CATEGORIES, bays=None) -> list[fte.Damage]:
    """The configurations of :func:`frfdd.structures.fte.damage_states` of the given categories whose
    diagonals all lie in ``bays`` (default: every bay), in their original order.

    Parameters
    ----------
    n_bays
        Bays of the truss.
    categories
        Categories to keep (among :data:`CATEGORIES`).
    bays
        Bay numbers (1 … ``n_bays``) whose diagonals may be damaged; ``None`` for all.

    Examples
    --------
    >>> [s.label for s in select_states(2, ["100%"], bays=[2])]
    ['D2F0', 'D2F1', 'D2F2', 'D2F3']
    """
    keep = set(categories)
    allowed = None if bays is None else set(bays)
    return [s for s in fte.damage_states(n_bays) if s.category in keep
            and (allowed is None or all(_bay_of(m) in allowed for m in s.members))]


def _lines(lines: Mapping[str, object]) -> np.ndarray:
    defaults = inspect.signature(fte.frequency_lines).parameters
    fmin = lines["fmin"] if lines["fmin"] is not None else defaults["fmin"].default
    fmax = lines["fmax"] if lines["fmax"] is not None else defaults["fmax"].default
    if not fmin < fmax:
        raise SpecError(f"[lines] fmin ({fmin:g}) must be below fmax ({fmax:g}) (Hz)")
    return fte.frequency_lines(lines["n"], fmin, fmax)


def from_spec(values: Mapping[str, Mapping[str, object]], path: Path) -> dict:
    """The model, sensors and lines of a ``structure = "nbay"`` specification (see the module notes).

    Parameters
    ----------
    values
        The checked specification (:func:`frfdd.catalogue.spec.check_spec`).
    path
        The specification file (unused: the truss needs no other file).

    Returns
    -------
    dict
        ``model`` (a :class:`~frfdd.structures.fte_catalogue.FteCatalogue`), ``freqs`` (Hz),
        ``inputs`` and ``outputs`` (DOF labels).

    Raises
    ------
    SpecError
        For a missing ``[nbay] n_bays``, ``bays`` beyond the truss, ``[catalogue] model`` given,
        sensors that are not DOFs of the truss, or parameters the truss refuses.
    """
    head, nbay = values["catalogue"], values["nbay"]
    if head["model"] is not None:
        raise SpecError("[catalogue] model is for structure = 'matrices' or 'python'; the N-bay truss is built "
                        "from [nbay] n_bays and [parameters]")
    n_bays = nbay["n_bays"]
    if n_bays is None:
        raise SpecError("[nbay] n_bays is missing: structure = 'nbay' needs the number of bays "
                        "(an integer >= 1, e.g. [nbay] n_bays = 4)")
    bays = nbay["bays"]
    if bays is not None:
        beyond = [b for b in bays if b > n_bays]
        if beyond:
            raise SpecError(f"[nbay] bays = {toml_text(list(bays))}: {beyond} are not bays of a {n_bays}-bay truss "
                            f"(valid: 1 … {n_bays})")
    states = select_states(n_bays, nbay["categories"], bays)  # (never empty: each category is in every bay)
    freqs = _lines(values["lines"])
    given = {k: v for k, v in values["parameters"].items() if v is not None}
    try:
        model = FteCatalogue(fte.INITIAL.with_values(**given), states=states, n_bays=n_bays)
        labels = set(model.baseline().labels)
    except FrfddError as error:
        raise SpecError(f"[parameters]: {error}") from None
    default_inputs, default_outputs = sensors(n_bays)
    chosen = {"inputs": list(head["inputs"] or default_inputs), "outputs": list(head["outputs"] or default_outputs)}
    for key, dofs in chosen.items():
        unknown = [d for d in dofs if d not in labels]
        if unknown:
            nodes = sorted({int(label.split(":")[0]) for label in labels})
            raise SpecError(f"[catalogue] {key}: {unknown} are not DOFs of the {n_bays}-bay truss "
                            f"(its nodes: {nodes[0]} … {nodes[-1]}, node 10·level + corner + 1; "
                            f"components ux uy uz rx ry rz)")
    return {"model": model, "freqs": freqs, **chosen}
