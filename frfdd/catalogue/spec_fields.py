"""Value checks of catalogue specifications: one :class:`Field` per key, each with a check that
returns the value to use or raises ``SpecValueError`` saying what is valid."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from frfdd.dofs import format_dof, parse_dof
from frfdd.errors import FrfddError, SpecValueError

__all__ = ["Field", "SpecValueError", "integer", "number", "choice", "text", "ratios", "boolean", "strings",
           "groups", "combination_groups", "factors", "dof_labels", "workers", "toml_text", "type_name"]


Check = Callable[[object], object]


@dataclass(frozen=True)
class Field:
    """One key of a specification section.

    Attributes
    ----------
    check
        Takes the TOML value and returns the value to use (raises when it is not valid).
    default
        The value of a key that is left out (``None``: no value, or decided by :func:`load_spec`).
    required
        Whether the key must be given.
    """

    check: Check
    default: object = None
    required: bool = False


# ------------------------------------------------------------------ value checks
_TYPE_NAMES = {bool: "a boolean", str: "a string", int: "an integer", float: "a float", list: "an array",
               dict: "a table"}


def type_name(value: object) -> str:
    return _TYPE_NAMES.get(type(value), f"a {type(value).__name__}")


def toml_text(value: object) -> str:
    """A value as it is written in TOML (strings in double quotes, ``true``/``false``)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_text(v)}" for k, v in value.items()) + "}"
    return str(value)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def integer(minimum: int) -> Check:
    """An integer >= ``minimum`` (a TOML float such as ``2.0`` is refused)."""
    wanted = f"must be an integer >= {minimum}"

    def check(value: object) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SpecValueError(f"{wanted}, not {type_name(value)}")
        if value < minimum:
            raise SpecValueError(wanted)
        return value

    return check


def number(*, low: float, low_open: bool, high: float | None = None) -> Check:
    """A finite number in ``(low, high)`` or ``[low, high)`` (integers are taken as floats)."""
    bound = f"> {low:g}" if low_open else f">= {low:g}"
    wanted = f"must be a finite number {bound}" + (f" and < {high:g}" if high is not None else "")

    def check(value: object) -> float:
        if not _is_number(value):
            raise SpecValueError(f"{wanted}, not {type_name(value)}")
        value = float(value)
        if not math.isfinite(value) or value < low or (low_open and value == low) \
                or (high is not None and value >= high):
            raise SpecValueError(wanted)
        return value

    return check


def choice(*valid: str) -> Check:
    """One of the strings ``valid``."""
    listed = ", ".join(repr(v) for v in valid)

    def check(value: object) -> str:
        if not isinstance(value, str):
            raise SpecValueError(f"must be a string; supported: {listed}")
        if value not in valid:
            raise SpecValueError(f"not supported; supported: {listed}")
        return value

    return check


def text(value: object) -> str:
    """A non-empty string."""
    if not isinstance(value, str):
        raise SpecValueError(f"must be a non-empty string, not {type_name(value)}")
    if not value.strip():
        raise SpecValueError("must be a non-empty string")
    return value


_RATIO = number(low=0.0, low_open=False, high=1.0)


def _each(check: Check, items: list, listed: bool, wanted: str) -> list:
    """``check`` on every item of a one-or-many value; an error names the item of an array."""
    if not items:
        raise SpecValueError(f"must be {wanted} or a non-empty array of them")
    out = []
    for k, item in enumerate(items):
        try:
            out.append(check(item))
        except SpecValueError as error:
            raise SpecValueError((f"item {k + 1} ({toml_text(item)}) " if listed else "") + str(error)) from None
    return out


def ratios(value: object) -> float | list[float]:
    """A damping ratio in [0, 1), or a non-empty array of them (one per elastic mode)."""
    if not isinstance(value, list):
        return _RATIO(value)
    return _each(_RATIO, value, True, "a ratio (a finite number >= 0 and < 1)")


_POSITIVE = number(low=0.0, low_open=True)


def boolean(value: object) -> bool:
    """``true`` or ``false``."""
    if not isinstance(value, bool):
        raise SpecValueError(f"must be true or false, not {type_name(value)}")
    return value


def strings(value: object) -> tuple[str, ...]:
    """A non-empty array of distinct non-empty strings."""
    if not isinstance(value, list) or not value:
        raise SpecValueError(f"must be a non-empty array of strings, not {type_name(value) if value != [] else 'an empty array'}")
    out = []
    for k, item in enumerate(value):
        if not isinstance(item, str) or not item.strip():
            raise SpecValueError(f"item {k + 1} ({toml_text(item)}) must be a non-empty string")
        if item in out:
            raise SpecValueError(f"item {k + 1} ({toml_text(item)}) repeats")
        out.append(item)
    return tuple(out)


def _groups(value: object, noun: str, purpose: str) -> tuple[tuple[str, ...], ...]:
    """A non-empty array of arrays of at least two distinct strings; a refusal names the ``noun`` and its number."""
    if not isinstance(value, list) or not value:
        raise SpecValueError("must be a non-empty array of arrays of strings (e.g. [[\"E1\", \"E2\", \"E3\"]])")
    out = []
    for k, item in enumerate(value):
        try:
            group = strings(item)
        except SpecValueError as error:
            raise SpecValueError(f"{noun} {k + 1}: {error}") from None
        if len(group) < 2:
            raise SpecValueError(f"{noun} {k + 1} ({toml_text(item)}) needs at least two targets {purpose}")
        out.append(group)
    return tuple(out)


def groups(value: object) -> tuple[tuple[str, ...], ...]:
    """A non-empty array of groups, each an array of at least two distinct strings."""
    return _groups(value, "group", "to pair")


def combination_groups(value: object) -> tuple[tuple[str, ...], ...]:
    """A non-empty array of combinations, each an array of at least two distinct strings (changed together)."""
    return _groups(value, "combination", "to change together")


_FACTOR = number(low=0.0, low_open=False)


def factors(value: object) -> tuple[float, ...]:
    """A factor on stiffness or mass (finite, >= 0), or a non-empty array of them."""
    listed = isinstance(value, list)
    return tuple(_each(_FACTOR, value if listed else [value], listed, "a factor (a finite number >= 0)"))


def dof_labels(value: object) -> tuple[str, ...]:
    """A non-empty array of distinct DOF labels ``"node:comp"`` (comp in ux uy uz rx ry rz)."""
    labels = strings(value)
    out = []
    for k, label in enumerate(labels):
        try:
            out.append(format_dof(parse_dof(label)))
        except FrfddError as error:
            raise SpecValueError(f"item {k + 1} ({toml_text(label)}): {error}") from None
    if len(set(out)) != len(out):
        raise SpecValueError("the same DOF is given twice")
    return tuple(out)


def workers(value: object) -> int | str:
    """A worker count: an integer >= 1, or ``"auto"`` (chosen from the first batch's measured cost)."""
    if value == "auto":
        return "auto"
    wanted = 'must be an integer >= 1 or "auto"'
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise SpecValueError(f'{wanted} (the number of worker processes; "auto" chooses it from the first '
                                 f'batch), not {value}')
        return value
    raise SpecValueError(f"{wanted}, not {toml_text(value) if isinstance(value, str) else type_name(value)}")
