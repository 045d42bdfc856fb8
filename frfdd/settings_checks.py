"""Checks of settings dataclasses: one table of field → rule per class, checked at construction.

A study's settings (:class:`~frfdd.structures.fte_rig.RigSettings`,
:class:`~frfdd.studies.fte_detect.DetectionSettings`, …) name a :class:`SettingCheck` for every
field and relations between fields (:class:`SettingRelation`); :func:`check_settings` (called from
``__post_init__``) raises one :class:`~frfdd.errors.OptionError` naming the setting, its value and
the valid range before any work is done.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from frfdd.errors import OptionError

__all__ = ["SettingCheck", "SettingRelation", "check_settings", "integer_at_least", "number_in", "ratios",
           "instance_of", "increasing_pair", "is_sequence"]


@dataclass(frozen=True)
class SettingCheck:
    """The rule of one setting: a test of its value and the valid range in words.

    Attributes
    ----------
    valid
        The valid values in words, completing "must be ..." (e.g. ``"an integer >= 1"``).
    test
        True when a value is valid.
    normalise
        Applied to a valid value (e.g. a list to a tuple, a numpy scalar to a Python one);
        ``None`` keeps it as given.
    """

    valid: str
    test: Callable[[Any], bool]
    normalise: Callable[[Any], Any] | None = None


@dataclass(frozen=True)
class SettingRelation:
    """A rule between settings, checked once each of them has passed its own :class:`SettingCheck`.

    Attributes
    ----------
    names
        The settings involved, in the order they are reported.
    valid
        The relation in words, completing "must satisfy ..." (e.g. ``"fmin < fmax"``).
    test
        True when the settings object satisfies the relation.
    """

    names: tuple[str, ...]
    valid: str
    test: Callable[[Any], bool]


def _is_integer(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _is_number(value: Any) -> bool:
    return (isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
            and math.isfinite(float(value)))


def is_sequence(value: Any) -> bool:
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes))


def integer_at_least(minimum: int) -> SettingCheck:
    """An integer (not a bool) ``>= minimum``."""
    return SettingCheck(f"an integer >= {minimum}", lambda v: _is_integer(v) and v >= minimum, int)


def _interval(lower: float | None, upper: float | None, lower_open: bool, upper_open: bool) -> str:
    if lower is not None and upper is not None:
        return f"in {'(' if lower_open else '['}{lower:g}, {upper:g}{')' if upper_open else ']'}"
    if lower is not None:
        return f"{'>' if lower_open else '>='} {lower:g}"
    if upper is not None:
        return f"{'<' if upper_open else '<='} {upper:g}"
    return ""


def _inside(value: float, lower: float | None, upper: float | None, lower_open: bool, upper_open: bool) -> bool:
    above = lower is None or (value > lower if lower_open else value >= lower)
    below = upper is None or (value < upper if upper_open else value <= upper)
    return above and below


def number_in(lower: float | None = None, upper: float | None = None, *, lower_open: bool = False,
              upper_open: bool = False) -> SettingCheck:
    """A finite real number within the bounds (``None``: unbounded; ``*_open``: the bound excluded)."""
    where = _interval(lower, upper, lower_open, upper_open)
    return SettingCheck(f"a finite number {where}".rstrip(),
                        lambda v: _is_number(v) and _inside(float(v), lower, upper, lower_open, upper_open), float)


def ratios(lower: float = 0.0, upper: float = 1.0) -> SettingCheck:
    """A sequence of finite numbers in ``[lower, upper)`` (damping ratios), kept as a tuple of floats."""
    return SettingCheck(f"a sequence of ratios, each {_interval(lower, upper, False, True)}",
                        lambda v: is_sequence(v) and all(_is_number(x) and lower <= float(x) < upper for x in v),
                        lambda v: tuple(float(x) for x in v))


def instance_of(kind: type, *, none_ok: bool = False) -> SettingCheck:
    """An instance of ``kind`` (or ``None`` if ``none_ok``)."""
    valid = f"an instance of {kind.__name__}" + (" or None" if none_ok else "")
    return SettingCheck(valid, lambda v: isinstance(v, kind) or (none_ok and v is None))


def increasing_pair(lower: float, *, lower_open: bool = True) -> SettingCheck:
    """Two finite numbers ``(low, high)`` with ``lower < low < high`` (``<=`` if not ``lower_open``)."""
    sign = "<" if lower_open else "<="
    return SettingCheck(f"two finite numbers (low, high) with {lower:g} {sign} low < high",
                        lambda v: (is_sequence(v) and len(v) == 2 and all(_is_number(x) for x in v)
                                   and _inside(float(v[0]), lower, None, lower_open, False)
                                   and float(v[0]) < float(v[1])),
                        lambda v: (float(v[0]), float(v[1])))


def check_settings(settings: Any, section: str, checks: Mapping[str, SettingCheck],
                   relations: Sequence[SettingRelation] = ()) -> None:
    """Refuse a settings dataclass with a bad value; normalise the valid ones in place.

    Call it from the ``__post_init__`` of a (frozen) dataclass.  Normalised values are set with
    ``object.__setattr__``; nothing else is changed.

    Parameters
    ----------
    settings
        The dataclass instance.
    section
        The prefix that names its settings in messages (``"rig"`` gives ``rig.noise``), as
        ``frfdd study fte --set SECTION.NAME=VALUE`` spells them; ``""`` for none.
    checks
        Field name → its :class:`SettingCheck`, in the order they are checked.
    relations
        Rules between fields, checked after every field has passed its own.

    Raises
    ------
    OptionError
        The first bad setting: ``"<section>.<name> = <value>: must be <valid>"``.
    """
    prefix = f"{section}." if section else ""
    for name, check in checks.items():
        value = getattr(settings, name)
        try:
            good = bool(check.test(value))
        except (TypeError, ValueError):
            good = False
        if not good:
            raise OptionError(f"{prefix}{name} = {value!r}: must be {check.valid}")
        if check.normalise is not None:
            object.__setattr__(settings, name, check.normalise(value))
    for relation in relations:
        if not relation.test(settings):
            shown = ", ".join(f"{prefix}{name} = {getattr(settings, name)!r}" for name in relation.names)
            raise OptionError(f"{shown}: must satisfy {relation.valid}")
