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
    each = ["girder"]                # tags: one case per element of the tag, per level
    pairs = [["E1", "E2", "E3"]]     # every pair within each group, per level
    combinations = [["E1", "E7"], ["E2", "E5", "E6"]]  # each group changed together, per level
    stiffness = [0.0, 0.5]           # stiffness factors (0 removes the stiffness)
    mass = [0.0, 1.0]                # mass factor at each level (default 1: the mass stays)

    [lines]
    n = 200
    fmin = 1.0
    fmax = 100.0

``[scenarios]`` needs at least one of ``targets``, ``each``, ``pairs`` and ``combinations``.  A
tag in ``targets`` is one case for the whole group; ``each`` expands a tag to its elements with
stiffness, in the model's order (point masses carrying the tag are left out; the elements must
be named, as the cases are labelled by their names; an element name in ``each`` stands for
itself).  Every target is checked against the model before any case is made.

A level ``(s, m)`` gives cases labelled ``E1`` (when there is one level) or ``E1@s``, pairs and
combinations ``E1+E7`` (or ``E1+E7@s``); the category is the stiffness loss in percent (``100%``,
``50%``), pairs ``double`` (or ``double 50%``), combinations ``combination`` (or ``combination
50%``).  The undamaged case comes first unless ``undamaged = false``.  Labels must not repeat
(e.g. an element in ``targets`` and in a tag of ``each``).

This module is the structure ``"matrices"`` of the ``frfdd.structures`` entry-point group (frfdd's
``pyproject.toml``), registered the way a user's package registers its own; it builds on the
catalogue layer, which never imports it.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
import numpy as np

from frfdd.catalogue.scenarios import Case, Change, TaggedModelCatalogue
from frfdd.catalogue.spec_fields import Field, boolean, combination_groups, factors, groups, strings
from frfdd.errors import FrfddError, SpecError
from frfdd.fe import Model
from frfdd.io.matrices import MatrixModel, load_matrices

__all__ = ["SPEC_SECTIONS", "check_targets", "describe_targets", "expand_tags", "from_spec", "scenario_cases"]

#: The ``[scenarios]`` keys that give cases (at least one is needed).
SCENARIO_KEYS = ("targets", "each", "pairs", "combinations")

#: ``[scenarios]`` of a matrix-model specification.
SPEC_SECTIONS = {
    "scenarios": {
        "targets": Field(strings),
        "each": Field(strings),
        "pairs": Field(groups),
        "combinations": Field(combination_groups),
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


def _element_name(element: object) -> str | None:
    """An element's name (a :class:`frfdd.fe.Model` element's ``name``, a MatrixModel's string), or ``None``."""
    name = getattr(element, "name", element)
    return name if isinstance(name, str) and name.strip() else None


def _model_tags(model: Model | MatrixModel) -> list[str]:
    """The tags of a model's elements, sorted."""
    tags = {t for e in model.elements.values() for t in getattr(e, "tags", ())}
    if isinstance(model, MatrixModel):  # (a MatrixModel keeps its tags in its element records)
        tags |= {t for record in model._elements for t in record[1]}
    return sorted(tags)


def describe_targets(model: Model | MatrixModel, limit: int = 20) -> str:
    """The element names and tags of ``model``, for messages (at most ``limit`` of each).

    Examples
    --------
    >>> describe_targets(_example_model())
    'element names: B1, B2, m3; tags: braces'
    """
    names = [n for n in map(_element_name, model.elements.values()) if n]
    tags = _model_tags(model)
    shown = ", ".join(names[:limit]) + (" …" if len(names) > limit else "")
    listed = ", ".join(tags[:limit]) + (" …" if len(tags) > limit else "")
    return f"element names: {shown or 'none'}" + (f"; tags: {listed}" if tags else "")


def _did_you_mean(model: Model | MatrixModel, target: str) -> str:
    """``"; did you mean 'braces'?"`` for the closest element names and tags of ``target``, or ``""``."""
    import difflib

    candidates = [n for n in map(_element_name, model.elements.values()) if n] + list(_model_tags(model))
    close = difflib.get_close_matches(target, candidates, n=3, cutoff=0.6)
    return f"; did you mean {' or '.join(map(repr, close))}?" if close else ""


def _lookup(model: Model | MatrixModel, target: str) -> tuple[str, list[int]] | None:
    """``("name", [id])`` for an element name, ``("tag", ids)`` for a tag, ``None`` for neither."""
    try:
        return "name", [model.element_id(target)]
    except ValueError:
        pass
    try:
        return "tag", list(model.group(target))
    except ValueError:
        return None


def _given(targets: Sequence[str], each: Sequence[str], pairs: Sequence[Sequence[str]],
           combinations: Sequence[Sequence[str]]) -> list[tuple[str, str]]:
    """Every target of a ``[scenarios]`` section with where it is given (``"pairs, group 2"``)."""
    given = [(t, "targets") for t in targets] + [(t, "each") for t in each]
    given += [(t, f"pairs, group {k + 1}") for k, group in enumerate(pairs) for t in group]
    given += [(t, f"combinations, combination {k + 1}") for k, group in enumerate(combinations) for t in group]
    return given


def check_targets(model: Model | MatrixModel, targets: Sequence[str] = (), each: Sequence[str] = (),
                  pairs: Sequence[Sequence[str]] = (), combinations: Sequence[Sequence[str]] = ()) -> None:
    """Check that every scenario target is an element name or a tag of ``model``.

    Raises
    ------
    SpecError
        Naming the unknown targets, the keys that give them and the model's element names and tags.

    Examples
    --------
    >>> check_targets(_example_model(), each=["braces"], combinations=[["B1", "B3"]])
    Traceback (most recent call last):
    ...
    frfdd.errors.SpecError: [scenarios] scenario target 'B3' is neither an element name nor a tag of the
    model (element names: B1, B2, m3; tags: braces); it is given in combinations, combination 1
    """
    unknown = list(dict.fromkeys((target, where) for target, where in _given(targets, each, pairs, combinations)
                                 if _lookup(model, target) is None))
    if unknown:
        raise _unknown_targets(model, unknown)


def _unknown_targets(model: Model | MatrixModel, unknown: Sequence[tuple[str, str]]) -> SpecError:
    """The refusal of ``(target, where given)`` that are neither element names nor tags of ``model``."""
    if len(unknown) == 1:
        (target, where), = unknown
        return SpecError(f"[scenarios] scenario target {target!r} is neither an element name nor a tag of the model "
                         f"({describe_targets(model)}); it is given in {where}{_did_you_mean(model, target)}")
    listed = ", ".join(f"{t!r} (in {w})" for t, w in unknown[:10]) + (" …" if len(unknown) > 10 else "")
    return SpecError(f"[scenarios] scenario targets {listed} are neither element names nor tags of the model "
                     f"({describe_targets(model)})")


def _has_stiffness(model: Model | MatrixModel, element_id: int) -> bool:
    """Whether any entry of the element's stiffness matrix is non-zero (a point mass has none)."""
    K = model.element_matrices(element_id).K
    return bool(np.any((K.toarray() if hasattr(K, "toarray") else np.asarray(K)) != 0))


def _expand(model: Model | MatrixModel, target: str, elements: Mapping[int, object]) -> list[str]:
    """The element names one ``each`` entry stands for (see :func:`expand_tags`)."""
    found = _lookup(model, target)
    if found is None:
        raise _unknown_targets(model, [(target, "each")])
    kind, ids = found
    if kind == "name":
        return [target]
    order = {eid: k for k, eid in enumerate(elements)}
    stiff = sorted((eid for eid in ids if _has_stiffness(model, eid)), key=lambda eid: order.get(eid, len(order)))
    if not stiff:
        raise SpecError(f"[scenarios] each: the tag {target!r} has no element with stiffness (its {len(ids)} "
                        f"element(s) have K = 0, e.g. point masses); list it in targets for one case of the group")
    unnamed = [eid for eid in stiff if _element_name(elements[eid]) is None]
    if unnamed:
        ids_shown = ", ".join(map(str, unnamed[:10])) + (" …" if len(unnamed) > 10 else "")
        raise SpecError(f"[scenarios] each: {len(unnamed)} element(s) of the tag {target!r} have no name (element "
                        f"ids {ids_shown}), so their cases cannot be labelled; name them (name=... when the model "
                        f"is built), or list {target!r} in targets for one case of the whole group")
    return [_element_name(elements[eid]) for eid in stiff]


def expand_tags(model: Model | MatrixModel, tags: Iterable[str]) -> tuple[str, ...]:
    """The element names of ``tags`` (the ``each`` key): each tag's elements with stiffness, in the model's order.

    An element name stands for itself (with or without stiffness); a tag for its elements whose
    stiffness matrix has a non-zero entry (point masses carrying the tag are left out), which
    must be named.

    Raises
    ------
    SpecError
        For a target that is neither an element name nor a tag, a tag without an element with
        stiffness, and unnamed elements of a tag (their cases cannot be labelled).

    Examples
    --------
    >>> expand_tags(_example_model(), ["braces"])  # m3, a point mass tagged "braces", is left out
    ('B1', 'B2')
    """
    elements = model.elements
    return tuple(name for tag in tags for name in _expand(model, tag, elements))


def _check_combinations(combinations: Sequence[Sequence[str]]) -> None:
    """Refuse a combination of fewer than two distinct targets (the TOML key is checked by its field too)."""
    for k, group in enumerate(combinations):
        if isinstance(group, str) or len(set(group)) < 2 or len(set(group)) != len(group):
            raise SpecError(f"[scenarios] combinations: combination {k + 1} ({list(group)!r}) needs at least two "
                            f"distinct targets to change together")


def _single_cases(singles: Sequence[tuple[str, str]], levels: list[tuple[float, float]]) -> list[tuple[Case, str]]:
    """One case per target per level, with where each comes from."""
    out = []
    for s, m in levels:
        suffix = "" if len(levels) == 1 else f"@{s:g}"
        loss = f"{100 * (1 - s):.3g}%"
        out += [(Case(f"{t}{suffix}", loss, (Change(t, s, m),)), origin) for t, origin in singles]
    return out


def _multi_cases(sets: Sequence[tuple[tuple[str, ...], str]], levels: list[tuple[float, float]],
                 word: str) -> list[tuple[Case, str]]:
    """One case per set of targets per level (labelled ``a+b``, category ``word`` or ``word 50%``)."""
    out = []
    for s, m in levels:
        suffix = "" if len(levels) == 1 else f"@{s:g}"
        category = word if len(levels) == 1 else f"{word} {100 * (1 - s):.3g}%"
        out += [(Case("+".join(members) + suffix, category, tuple(Change(t, s, m) for t in members)), origin)
                for members, origin in sets]
    return out


def _check_repeats(built: Sequence[tuple[Case, str]]) -> None:
    """Refuse case labels that repeat, naming where each repeated label comes from."""
    origins: dict[str, list[str]] = {}
    for case, origin in built:
        origins.setdefault(case.label, []).append(origin)
    repeated = sorted((label, where) for label, where in origins.items() if len(where) > 1)
    if repeated:
        listed = "; ".join(f"{label!r} (from {' and '.join(where)})" for label, where in repeated[:10])
        raise SpecError(f"[scenarios] cases repeat: {listed}{' …' if len(repeated) > 10 else ''} "
                        f"(give each element, pair or combination once)")


def scenario_cases(targets: Iterable[str] = (), pairs: Sequence[Sequence[str]] = (),
                   stiffness: Iterable[float] = (0.0,), mass: Iterable[float] | None = None, undamaged: bool = True,
                   *, each: Iterable[str] = (), combinations: Sequence[Sequence[str]] = (),
                   model: Model | MatrixModel | None = None) -> list[Case]:
    """The cases of a ``[scenarios]`` section (see the module notes).

    Parameters
    ----------
    targets
        Element names or tags: one case each per level.
    pairs
        Groups of targets: one case per pair within each group, per level.
    stiffness, mass
        The levels' stiffness factors and mass factors (one, or one per stiffness factor; default 1).
    undamaged
        Whether the undamaged case comes first.
    each
        Tags (or element names) expanded to one case per element with stiffness (``expand_tags``);
        needs ``model``.
    combinations
        Groups of at least two targets: one case per group (all of them changed together), per level.
    model
        The :class:`frfdd.fe.Model` or :class:`frfdd.io.matrices.MatrixModel`; when given, every
        target is checked against it first (``check_targets``).

    Raises
    ------
    SpecError
        For levels that repeat or change nothing, unknown targets, ``each`` without ``model``, a
        combination of fewer than two targets and case labels that repeat.

    Examples
    --------
    >>> [c.label for c in scenario_cases(["E1"], [["E1", "E2"]], stiffness=[0.0, 0.5])]
    ['undamaged', 'E1@0', 'E1@0.5', 'E1+E2@0', 'E1+E2@0.5']
    >>> scenario_cases(["E1"], stiffness=[0.2], mass=[1.0])[1].category
    '80%'
    >>> cases = scenario_cases(each=["braces"], combinations=[["B1", "m3"]], stiffness=[0.5], model=_example_model())
    >>> [(c.label, c.category) for c in cases]
    [('undamaged', 'undamaged'), ('B1', '50%'), ('B2', '50%'), ('B1+m3', 'combination')]
    >>> [c.category for c in scenario_cases(combinations=[["B1", "B2"]], stiffness=[0.0, 0.5], undamaged=False)]
    ['combination 100%', 'combination 50%']
    """
    levels = _levels(tuple(stiffness), None if mass is None else tuple(mass))
    targets, each = tuple(targets), tuple(each)
    pairs = tuple(tuple(g) for g in pairs)
    combinations = tuple(combinations)
    _check_combinations(combinations)
    combinations = tuple(tuple(g) for g in combinations)
    if model is not None:
        check_targets(model, targets, each, pairs, combinations)
    elif each:
        raise SpecError(f"[scenarios] each = {list(each)!r} needs the model to expand its tags to elements "
                        f"(scenario_cases(..., each=..., model=model))")
    singles = [(t, "targets") for t in targets]
    if each:
        elements = model.elements
        singles += [(name, f"each {tag!r}") for tag in each for name in _expand(model, tag, elements)]
    sets = [(pair, f"pairs, group {k + 1}") for k, group in enumerate(pairs)
            for pair in itertools.combinations(group, 2)]
    built = [(Case("undamaged", "undamaged"), "undamaged = true")] if undamaged else []
    built += _single_cases(singles, levels) + _multi_cases(sets, levels, "double")
    built += _multi_cases([(g, f"combinations, combination {k + 1}") for k, g in enumerate(combinations)], levels,
                          "combination")
    _check_repeats(built)
    return [case for case, _ in built]


def _example_model() -> MatrixModel:
    """A three-DOF model: springs ``B1``, ``B2`` and a point mass ``m3``, all tagged ``braces``, on ground
    springs and masses (the rest part; for the examples)."""
    k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    parts = [("B1", "braces", ["1:ux", "2:ux"], k, np.zeros((2, 2))),
             ("B2", "braces", ["2:ux", "3:ux"], k, np.zeros((2, 2))),
             ("m3", "braces", ["3:ux"], np.zeros((1, 1)), np.ones((1, 1)))]
    K = np.eye(3) + np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    return MatrixModel(K, np.eye(3), ["1:ux", "2:ux", "3:ux"], elements=parts, rest_K=np.eye(3),
                       rest_M=np.diag([1.0, 1.0, 0.0]))


def spec_cases(scenarios: Mapping[str, object], model: Model | MatrixModel) -> list[Case]:
    """The cases of a checked ``[scenarios]`` section on ``model`` (:func:`scenario_cases`)."""
    return scenario_cases(scenarios["targets"] or (), scenarios["pairs"] or (), scenarios["stiffness"],
                          scenarios["mass"], scenarios["undamaged"], each=scenarios["each"] or (),
                          combinations=scenarios["combinations"] or (), model=model)


def check_required(values: Mapping[str, Mapping[str, object]], structure: str, model_hint: str) -> None:
    """The keys a model-with-scenarios specification must give (``structure = "matrices"`` or ``"python"``).

    Raises
    ------
    SpecError
        Naming the missing key: ``[catalogue] model`` (with ``model_hint``), ``inputs``,
        ``outputs``, ``[lines] fmin``/``fmax``, or all of ``[scenarios] targets``, ``each``,
        ``pairs`` and ``combinations``.
    """
    head, lines, scenarios = values["catalogue"], values["lines"], values["scenarios"]
    if head["model"] is None:
        raise SpecError(f"[catalogue] model is missing: structure = {structure!r} needs {model_hint}")
    for key in ("inputs", "outputs"):
        if head[key] is None:
            raise SpecError(f"[catalogue] {key} is missing: give the DOF labels, e.g. {key} = [\"8:uy\"]")
    if lines["fmin"] is None or lines["fmax"] is None:  # (their order is a rule of the spec itself)
        raise SpecError(f"[lines] fmin and fmax are needed for structure = {structure!r} (Hz, above 0)")
    if all(scenarios[key] is None for key in SCENARIO_KEYS):
        raise SpecError("[scenarios] needs targets or pairs (or each, or combinations): the element names or "
                        "tags of the model to change")


def from_spec(values: Mapping[str, Mapping[str, object]], path: Path) -> dict:
    """The model, sensors and lines of a ``structure = "matrices"`` specification.

    The model file is checked against itself when it is loaded (:func:`frfdd.io.load_matrices`:
    element contributions symmetric positive semi-definite, adding up to K and M to
    ``frfdd.io.matrix_checks.SUM_RTOL`` of their largest entry), and M must be positive
    definite; all before any file is made.

    Raises
    ------
    SpecError
        Naming ``[catalogue] model`` and the file, for missing keys, a file that cannot be read or is
        refused by those checks, sensors that are not DOFs of the model and scenario targets that
        are neither element names nor tags.
    """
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
    try:  # (before any file is made: the solvers need M positive definite)
        model.system.check_mass()
    except FrfddError as error:
        raise SpecError(f"[catalogue] model = {head['model']!r} ({model_path}): {error}") from None
    known = set(model.system.labels)
    for key in ("inputs", "outputs"):
        unknown = [d for d in head[key] if d not in known]
        if unknown:
            nodes = sorted({int(label.split(":")[0]) for label in known})
            raise SpecError(f"[catalogue] {key}: {unknown} are not DOFs of the model "
                            f"(its nodes: {nodes[:20]}{' …' if len(nodes) > 20 else ''})")
    return {"model": TaggedModelCatalogue(model, spec_cases(scenarios, model)),
            "freqs": np.linspace(lines["fmin"], lines["fmax"], lines["n"]),
            "inputs": list(head["inputs"]), "outputs": list(head["outputs"])}
