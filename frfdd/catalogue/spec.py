"""Catalogue specifications in TOML (``frfdd catalogue build SPEC.toml``).

Example (``catalogues/fte.toml``)::

    [catalogue]
    structure = "fte"          # the truss's 113 configurations
    output = "fte.h5"          # relative to this file
    quantity = "accelerance"
    method = "woodbury"        # or "resolve"
    batch_size = 8
    n_jobs = 2

    [parameters]               # truss parameters (SI); missing ones stay initial
    E_L = 70e9

    [damping]                  # modal ratios of the baseline, kept as a fixed C
    zeta = [0.012, 0.010]
    default = 0.01

    [lines]
    n = 400
    fmin = 2.0
    fmax = 56.0

Every section, key and value is checked by :func:`check_spec` before anything is built:
the rules live in one table (:data:`SPEC_FIELDS`, one :class:`Field` per key) and a short
list of rules that tie two keys together (``fmin < fmax``; ``scheduler`` only with the dask
backend).  A refused specification raises one :class:`SpecError` that names the file, the
section, the key, the value given and the values that are valid, so a bad file never gets
as far as ``NAME.partial``.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path

from frfdd.catalogue.build import CatalogueSpec
from frfdd.catalogue.scenarios import FteCatalogue
from frfdd.dynamics import ModalDamping
from frfdd.dynamics.response import QUANTITIES
from frfdd.errors import FrfddError, SpecError
from frfdd.structures import fte

__all__ = ["load_spec", "check_spec", "SpecError", "Field", "SPEC_FIELDS"]


class _Invalid(Exception):
    """Raised by a value check; its text says what is valid and what was given."""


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


def _type_name(value: object) -> str:
    return _TYPE_NAMES.get(type(value), f"a {type(value).__name__}")


def _toml(value: object) -> str:
    """A value as it is written in TOML (strings in double quotes, ``true``/``false``)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    return str(value)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def integer(minimum: int) -> Check:
    """An integer >= ``minimum`` (a TOML float such as ``2.0`` is refused)."""
    wanted = f"must be an integer >= {minimum}"

    def check(value: object) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _Invalid(f"{wanted}, not {_type_name(value)}")
        if value < minimum:
            raise _Invalid(wanted)
        return value

    return check


def number(*, low: float, low_open: bool, high: float | None = None) -> Check:
    """A finite number in ``(low, high)`` or ``[low, high)`` (integers are taken as floats)."""
    bound = f"> {low:g}" if low_open else f">= {low:g}"
    wanted = f"must be a finite number {bound}" + (f" and < {high:g}" if high is not None else "")

    def check(value: object) -> float:
        if not _is_number(value):
            raise _Invalid(f"{wanted}, not {_type_name(value)}")
        value = float(value)
        if not math.isfinite(value) or value < low or (low_open and value == low) \
                or (high is not None and value >= high):
            raise _Invalid(wanted)
        return value

    return check


def choice(*valid: str) -> Check:
    """One of the strings ``valid``."""
    listed = ", ".join(repr(v) for v in valid)

    def check(value: object) -> str:
        if not isinstance(value, str):
            raise _Invalid(f"must be a string; supported: {listed}")
        if value not in valid:
            raise _Invalid(f"not supported; supported: {listed}")
        return value

    return check


def text(value: object) -> str:
    """A non-empty string."""
    if not isinstance(value, str):
        raise _Invalid(f"must be a non-empty string, not {_type_name(value)}")
    if not value.strip():
        raise _Invalid("must be a non-empty string")
    return value


_RATIO = number(low=0.0, low_open=False, high=1.0)


def ratios(value: object) -> float | list[float]:
    """A damping ratio in [0, 1), or a non-empty array of them (one per elastic mode)."""
    if not isinstance(value, list):
        return _RATIO(value)
    if not value:
        raise _Invalid("must be a ratio (a finite number >= 0 and < 1) or a non-empty array of them")
    out = []
    for k, item in enumerate(value):
        try:
            out.append(_RATIO(item))
        except _Invalid as error:
            raise _Invalid(f"item {k + 1} ({_toml(item)}) {error}") from None
    return out


_POSITIVE = number(low=0.0, low_open=True)

#: The valid keys of every section and how their values are checked.  ``None`` defaults are
#: filled in by :func:`load_spec` (the name and file of the spec) or mean "not given".
SPEC_FIELDS: dict[str, dict[str, Field]] = {
    "catalogue": {
        "structure": Field(choice("fte"), required=True),
        "name": Field(text),
        "output": Field(text),
        "quantity": Field(choice(*QUANTITIES), "accelerance"),
        "method": Field(choice("woodbury", "resolve"), "woodbury"),
        "backend": Field(choice("loky", "dask"), "loky"),
        "scheduler": Field(text),
        "n_jobs": Field(integer(1), 1),
        "batch_size": Field(integer(1), 8),
    },
    "parameters": {f.name: Field(_POSITIVE) for f in fields(fte.Parameters)},
    "damping": {
        "zeta": Field(ratios, 0.01),
        "default": Field(_RATIO),
    },
    "lines": {
        "n": Field(integer(1), 400),
        "fmin": Field(_POSITIVE, 2.0),
        "fmax": Field(_POSITIVE, 56.0),
    },
}

_REQUIRED_SECTIONS = ("catalogue",)


def _lines_increase(values: dict[str, dict[str, object]]) -> str | None:
    lines = values["lines"]
    if lines["fmin"] is not None and lines["fmax"] is not None and not lines["fmin"] < lines["fmax"]:
        return f"[lines] fmin ({lines['fmin']!r}) must be below fmax ({lines['fmax']!r})"
    return None


def _scheduler_needs_dask(values: dict[str, dict[str, object]]) -> str | None:
    head = values["catalogue"]
    if head["scheduler"] is not None and head["backend"] != "dask":
        return f"[catalogue] scheduler is only used with backend = 'dask' (backend is {head['backend']!r})"
    return None


#: Rules across keys, run once every key has a valid value.
_CROSS_RULES: tuple[Callable[[dict[str, dict[str, object]]], str | None], ...] = (
    _lines_increase,
    _scheduler_needs_dask,
)


def _unknown(kind: str, name: str, valid: Mapping[str, object]) -> str:
    close = difflib.get_close_matches(name, list(valid), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {kind} {name!r}{hint}; valid {kind}s: {', '.join(valid)}"


def check_spec(data: Mapping[str, object]) -> dict[str, dict[str, object]]:
    """Check a parsed specification against :data:`SPEC_FIELDS`.

    Parameters
    ----------
    data
        The TOML document as a mapping of section name to table.

    Returns
    -------
    dict
        Every section of :data:`SPEC_FIELDS` with every key: the checked value, or the
        field's default when the key is left out.

    Raises
    ------
    SpecError
        Naming every problem found (unknown sections or keys, missing keys, values of the
        wrong type or range), each with the valid values.
    """
    problems: list[str] = []
    values: dict[str, dict[str, object]] = {}
    for section in data:
        if section not in SPEC_FIELDS:
            problems.append(_unknown("section", section, SPEC_FIELDS))
    for section, table_fields in SPEC_FIELDS.items():
        table = data.get(section)
        values[section] = {key: f.default for key, f in table_fields.items()}
        if table is None:
            if section in _REQUIRED_SECTIONS:
                problems.append(f"the section [{section}] is missing")
            continue
        if not isinstance(table, dict):
            problems.append(f"{section} = {_toml(table)}: must be a table ([{section}]), not {_type_name(table)}")
            continue
        for key, value in table.items():
            if key not in table_fields:
                problems.append(f"[{section}] {_unknown('key', key, table_fields)}")
                continue
            try:
                values[section][key] = table_fields[key].check(value)
            except _Invalid as error:
                problems.append(f"[{section}] {key} = {_toml(value)}: {error}")
                values[section][key] = None
        for key, f in table_fields.items():
            if f.required and key not in table:
                try:
                    f.check(None)
                    reason = ""
                except _Invalid as error:
                    reason = f": it {error}"
                problems.append(f"[{section}] {key} is missing{reason}")
    if not problems:
        problems = [p for p in (rule(values) for rule in _CROSS_RULES) if p]
    if problems:
        raise SpecError("; ".join(problems))
    return values


def _read(path: Path) -> dict:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SpecError(f"catalogue specification {path} does not exist") from None
    except IsADirectoryError:
        raise SpecError(f"catalogue specification {path} is a folder, not a TOML file") from None
    except OSError as error:
        raise SpecError(f"catalogue specification {path} cannot be read: {error.strerror or error}") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise SpecError(f"{path} is not valid TOML: it is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as error:
        raise SpecError(f"{path} is not valid TOML: {error}") from None


def load_spec(path: str | Path) -> tuple[CatalogueSpec, Path, dict]:
    """Read and check a TOML specification.

    Parameters
    ----------
    path
        The specification file.

    Returns
    -------
    spec : CatalogueSpec
        What the catalogue holds.
    output : Path
        The catalogue file (``[catalogue] output`` relative to the spec's folder; default: the
        spec's name with ``.h5``).
    options : dict
        ``n_jobs``, ``batch_size``, ``backend`` and ``scheduler`` for :func:`build_catalogue`.

    Raises
    ------
    SpecError
        When the file is missing, not TOML, or any section, key or value is not valid
        (see :data:`SPEC_FIELDS`); nothing is built or written then.
    """
    path = Path(path)
    data = _read(path)
    try:
        values = check_spec(data)
    except SpecError as error:
        raise SpecError(f"{path}: {error}") from None
    head, lines, damping_table = values["catalogue"], values["lines"], values["damping"]
    output = Path(head["output"] if head["output"] is not None else path.with_suffix(".h5").name)
    if not output.is_absolute():
        output = path.parent / output
    if output.is_dir():
        raise SpecError(f"{path}: [catalogue] output = {str(head['output'])!r} is a folder; it must name a file")
    given = {k: v for k, v in values["parameters"].items() if v is not None}
    try:
        model = FteCatalogue(fte.INITIAL.with_values(**given))
    except FrfddError as error:
        raise SpecError(f"{path}: [parameters]: {error}") from None
    damping = ModalDamping(damping_table["zeta"], default=damping_table["default"])
    spec = CatalogueSpec(model=model, freqs=fte.frequency_lines(lines["n"], lines["fmin"], lines["fmax"]),
                         inputs=list(fte.INPUTS), outputs=list(fte.OUTPUTS), damping=damping,
                         quantity=head["quantity"], method=head["method"],
                         name=head["name"] if head["name"] is not None else path.stem)
    options = {"n_jobs": head["n_jobs"], "batch_size": head["batch_size"], "backend": head["backend"],
               "scheduler": head["scheduler"]}
    return spec, output, options
