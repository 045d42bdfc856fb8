"""The ``[variability]`` section of a catalogue specification: what a test may differ in from the model.

``frfdd catalogue train-detector SPEC.toml`` makes physics-based variants of the specification's
model with it (:class:`frfdd.variants.Variability`)::

    [variability]
    boundary = "base"              # tag or name of the boundary springs
    boundary_range = [0.2, 5.0]    # log-uniform factor on them
    modulus_std = 0.005            # temperature, the accuracy of the moduli
    damping_std = 0.15             # each modal damping ratio
    noise = 0.01                   # the test's noise ratio
    n_avg = 20                     # H1 averages
    remeasure = ["modulus", "damping", "noise"]   # what a second test of one assembly draws again
    false_alarm = 0.01             # of the change, healthy and novelty tests

    [[variability.groups]]         # one table per element group (tag or element name)
    target = "braces"
    std = 0.07
    per_element = true             # one factor per brace (default false: one per group)

    [[variability.groups]]
    target = "base-plates"
    distribution = "log-uniform"
    low = 0.5
    high = 2.0

The checks here are of form and type; the ranges are those of :class:`frfdd.variants.Scatter` and
:class:`frfdd.variants.Variability`, applied when the specification is turned into them.
"""

from __future__ import annotations

from frfdd.catalogue.spec_fields import Field, SpecValueError, boolean, integer, number, text, toml_text, type_name

__all__ = ["VARIABILITY_FIELDS", "GROUP_KEYS"]

_UNIT = number(low=0.0, low_open=False, high=1.0)
_POSITIVE = number(low=0.0, low_open=True)
_NUISANCES = ("factors", "boundary", "modulus", "damping", "noise")
_DISTRIBUTIONS = ("normal", "log-uniform")

#: The keys of one ``[[variability.groups]]`` table and their checks.
GROUP_KEYS = {"target": text, "std": _UNIT, "distribution": None, "low": _POSITIVE, "high": _POSITIVE,
              "per_element": boolean, "shapes": integer(0)}


def _distribution(value: object) -> str:
    if value not in _DISTRIBUTIONS:
        raise SpecValueError(f"must be one of {', '.join(map(repr, _DISTRIBUTIONS))}, not {toml_text(value)}")
    return str(value)


def _groups(value: object) -> tuple[dict, ...]:
    """An array of group tables (``[[variability.groups]]``), each with a ``target``."""
    if not isinstance(value, list) or not value or not all(isinstance(v, dict) for v in value):
        raise SpecValueError(f"must be an array of tables ([[variability.groups]] with target = ...), "
                             f"not {type_name(value)}")
    out = []
    for k, table in enumerate(value, start=1):
        unknown = sorted(set(table) - set(GROUP_KEYS))
        if unknown:
            raise SpecValueError(f"group {k}: unknown key {unknown[0]!r}; valid keys: {', '.join(GROUP_KEYS)}")
        if "target" not in table:
            raise SpecValueError(f"group {k}: target is missing (an element name or tag)")
        checked = {}
        for key, item in table.items():
            check = _distribution if key == "distribution" else GROUP_KEYS[key]
            try:
                checked[key] = check(item)
            except SpecValueError as error:
                raise SpecValueError(f"group {k} ({table['target']!r}): {key} = {toml_text(item)}: {error}") from None
        out.append(checked)
    return tuple(out)


def _range(value: object) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise SpecValueError(f"must be [low, high] (two numbers above 0), not {toml_text(value)}")
    low, high = (_POSITIVE(v) for v in value)
    if not low <= high:
        raise SpecValueError(f"low ({low:g}) must not exceed high ({high:g})")
    return low, high


def _nuisances(value: object) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(v in _NUISANCES for v in value):
        raise SpecValueError(f"must be an array of {', '.join(map(repr, _NUISANCES))}, not {toml_text(value)}")
    return tuple(value)


def _false_alarm(value: object) -> float:
    rate = _UNIT(value)
    if not 0.0 < rate < 1.0:
        raise SpecValueError("must lie in (0, 1)")
    return rate


#: ``[variability]``: every key optional (``None``: the default of :class:`frfdd.variants.Variability`).
VARIABILITY_FIELDS = {
    "groups": Field(_groups),
    "boundary": Field(text),
    "boundary_range": Field(_range),
    "modulus_std": Field(_UNIT),
    "damping_std": Field(_UNIT),
    "noise": Field(_UNIT),
    "n_avg": Field(integer(1)),
    "remeasure": Field(_nuisances),
    "false_alarm": Field(_false_alarm),
}
