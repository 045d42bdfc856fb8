"""Catalogue specifications in TOML (``frfdd catalogue build SPEC.toml``).

Example (a structure of your own, as a matrices file with element contributions)::

    [catalogue]
    structure = "matrices"
    model = "frame.npz"        # relative to this file
    output = "frame.h5"        # relative to this file
    inputs = ["8:uy"]
    outputs = ["4:uy", "8:uy"]
    quantity = "accelerance"
    method = "woodbury"        # or "resolve"
    batch_size = 8
    n_jobs = 2

    [scenarios]
    each = ["braces"]          # one case per element of the tag
    stiffness = [0.0, 0.5]     # stiffness factors (0 removes it)
    mass = [0.0, 1.0]

    [damping]                  # modal ratios of the baseline, kept as a fixed C
    zeta = [0.012, 0.010]
    default = 0.01

    [lines]
    n = 400
    fmin = 2.0
    fmax = 56.0

``structure`` names the model: ``"fte"`` (the 6-m truss, with ``[parameters]``), ``"nbay"``
(the same truss with ``[nbay] n_bays``; :mod:`frfdd.structures.nbay_catalogue`), ``"matrices"``
(your own structure: a matrix file with element contributions, ``inputs``, ``outputs`` and a
``[scenarios]`` section; see :mod:`frfdd.io.matrix_catalogue`) or ``"python"`` (a function
``model = "file.py:function"`` returning an frfdd model or a matrix model, with the same
``[scenarios]``; :mod:`frfdd.io.python_catalogue`).  The structures are adapters outside the
catalogue layer, registered as entry points of the group ``frfdd.structures``
(``ENTRY_POINT_GROUP``; :data:`STRUCTURES` lists them) and imported when a file names
them.  frfdd's own structures are registered the same way as a user's package registers one,
in its ``pyproject.toml``::

    [project.entry-points."frfdd.structures"]
    plate = "mypackage.plate_catalogue"     # a module with SPEC_SECTIONS and from_spec(values, path)

Every section, key and value is checked by :func:`check_spec` before anything is built:
the rules live in one table (:data:`SPEC_FIELDS`, one :class:`Field` per key) and a short
list of rules that tie two keys together (``fmin < fmax``; ``scheduler`` only with the dask
backend; ``[lines] n`` within the memory, ``frfdd.resources``).  A refused specification
raises one :class:`SpecError` that names the file, the section, the key, the value given and
the values that are valid, so a bad file never gets as far as ``NAME.partial``.
"""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Callable, Iterator, Mapping
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path

from frfdd.catalogue.build import CatalogueSpec
from frfdd.catalogue.spec_fields import (
    _POSITIVE,
    _RATIO,
    Field,
    SpecValueError,
    choice,
    dof_labels,
    integer,
    ratios,
    text,
    toml_text,
    type_name,
    workers,
)
from frfdd.catalogue.variability_fields import VARIABILITY_FIELDS
from frfdd.dynamics import ModalDamping
from frfdd.dynamics.response import QUANTITIES
from frfdd.errors import FrfddError, SpecError
from frfdd.resources import format_count, memory_problem

__all__ = ["load_spec", "spec_values", "check_spec", "SpecError", "Field", "SPEC_FIELDS", "STRUCTURES",
           "ENTRY_POINT_GROUP", "structure_fields"]

#: The entry-point group that registers structures: ``NAME = "package.module"``, where the module has
#: ``SPEC_SECTIONS`` (its own sections, like :data:`SPEC_FIELDS`) and ``from_spec(values, path)``
#: returning ``model``, ``freqs``, ``inputs`` and ``outputs``.
ENTRY_POINT_GROUP = "frfdd.structures"


def _entry_points() -> dict[str, list[EntryPoint]]:
    """The registered structures by name (a name that two distributions register holds both)."""
    found: dict[str, list[EntryPoint]] = {}
    for point in entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(point.name, [])
        if all(point.value != other.value for other in found[point.name]):
            found[point.name].append(point)
    return dict(sorted(found.items()))


class _Structures(Mapping[str, str]):
    """``structure = NAME`` → the module registered for it, read from the installed entry points on
    every access (so a package installed into a running session is seen)."""

    def __getitem__(self, name: str) -> str:
        return ", ".join(point.value for point in _entry_points()[name])

    def __iter__(self) -> Iterator[str]:
        return iter(_entry_points())

    def __len__(self) -> int:
        return len(_entry_points())

    def __repr__(self) -> str:
        return repr(dict(self))


#: ``structure = NAME`` → the module that turns a checked specification into a catalogue model:
#: every entry point of the group ``"frfdd.structures"`` (frfdd's own ``fte``, ``matrices``,
#: ``nbay`` and ``python``, and any installed package's).  The modules live outside the catalogue
#: layer and are imported only when a specification names them.
STRUCTURES: Mapping[str, str] = _Structures()


def _structure_name(value: object) -> str:
    """The ``[catalogue] structure`` check: a registered structure's name."""
    valid = list(STRUCTURES)
    listed = ", ".join(repr(v) for v in valid) or f"none (no package registers a {ENTRY_POINT_GROUP!r} entry point)"
    if not isinstance(value, str):
        raise SpecValueError(f"must be a string; supported: {listed}")
    if value not in valid:
        close = difflib.get_close_matches(value, valid, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise SpecValueError(f"not supported{hint}; supported: {listed}")
    return value


#: The keys every specification may have, and how their values are checked.  ``None`` defaults
#: are filled in by :func:`load_spec` (the name and file of the spec) or by the structure.
SPEC_FIELDS: dict[str, dict[str, Field]] = {
    "catalogue": {
        "structure": Field(_structure_name, required=True),
        "name": Field(text),
        "output": Field(text),
        "model": Field(text),
        "inputs": Field(dof_labels),
        "outputs": Field(dof_labels),
        "quantity": Field(choice(*QUANTITIES), "accelerance"),
        "method": Field(choice("woodbury", "resolve"), "woodbury"),
        "backend": Field(choice("loky", "dask"), "loky"),
        "scheduler": Field(text),
        "n_jobs": Field(workers, 1),
        "batch_size": Field(integer(1), 8),
    },
    "damping": {
        "zeta": Field(ratios, 0.01),
        "default": Field(_RATIO),
    },
    "lines": {
        "n": Field(integer(1), 400),
        "fmin": Field(_POSITIVE),
        "fmax": Field(_POSITIVE),
    },
    "variability": VARIABILITY_FIELDS,  # (frfdd.catalogue.variability_fields: for train-detector)
}


def _structure_module(name: str):
    """The module registered as structure ``name``, loaded from its entry point and checked for the protocol."""
    points = _entry_points().get(name)
    if not points:
        raise SpecError(f"unknown structure {name!r}; registered structures ({ENTRY_POINT_GROUP!r} entry points): "
                        f"{', '.join(map(repr, STRUCTURES)) or 'none'}")
    if len(points) > 1:
        raise SpecError(f"structure {name!r} is registered twice, as {' and '.join(repr(p.value) for p in points)} "
                        f"({ENTRY_POINT_GROUP!r} entry points of {_distributions(points)}); uninstall one")
    point = points[0]
    try:
        module = point.load()
    except Exception as error:  # a third party's module: any failure to import it is named, with its cause
        raise SpecError(f"structure {name!r}: its entry point {point.value!r} ({_distributions(points)}) cannot be "
                        f"loaded: {type(error).__name__}: {error}") from error
    missing = [attr for attr in ("SPEC_SECTIONS", "from_spec") if not hasattr(module, attr)]
    if missing:
        raise SpecError(f"structure {name!r}: {point.value!r} lacks {' and '.join(missing)}; a structure's module "
                        f"has SPEC_SECTIONS and from_spec(values, path)")
    return module


def _distributions(points: list[EntryPoint]) -> str:
    names = sorted({p.dist.name for p in points if getattr(p, "dist", None) is not None})
    return f"distribution {', '.join(names)}" if names else "an unnamed distribution"


def structure_fields(name: str) -> dict[str, dict[str, Field]]:
    """Every section of a specification of ``structure = name``: :data:`SPEC_FIELDS` and the structure's own."""
    return {**SPEC_FIELDS, **_structure_module(name).SPEC_SECTIONS}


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


def _lines_fit_in_memory(values: dict[str, dict[str, object]]) -> str | None:
    """``[lines] n`` multiplied out before any line is made (``frfdd.resources``; the build checks again
    with the model's size).  Per line at least: the line, ω², the quantity's factor and one mode's modal
    inverse (8 + 8 + 16 + 16 B), and the baseline's FRFs and one case's (16 B per FRF each; a batch of
    ``batch_size`` cases is checked by the build, which knows how many cases there are); the sensors
    count one each when the structure chooses them."""
    head, n = values["catalogue"], values["lines"]["n"]
    n_frf = len(head["outputs"] or ("",)) * len(head["inputs"] or ("",))
    per_line = 48.0 + 16.0 * n_frf * 2  # the baseline's FRFs and one case's; a batch is checked by the build
    frfs = f"{n_frf} FRFs" if head["outputs"] and head["inputs"] else "at least 1 FRF"
    problem = memory_problem(n * per_line, f"{format_count(n)} lines × {frfs}", "use fewer lines",
                             subject="the catalogue")
    return None if problem is None else f"[lines] n = {n}: {problem}"


#: Rules across keys, run once every key has a valid value.
_CROSS_RULES: tuple[Callable[[dict[str, dict[str, object]]], str | None], ...] = (
    _lines_increase,
    _scheduler_needs_dask,
    _lines_fit_in_memory,
)


def _unknown(kind: str, name: str, valid: Mapping[str, object]) -> str:
    close = difflib.get_close_matches(name, list(valid), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {kind} {name!r}{hint}; valid {kind}s: {', '.join(valid)}"


def check_spec(data: Mapping[str, object]) -> dict[str, dict[str, object]]:
    """Check a parsed specification against :data:`SPEC_FIELDS` and its structure's sections.

    Parameters
    ----------
    data
        The TOML document as a mapping of section name to table.

    Returns
    -------
    dict
        Every section of :func:`structure_fields` with every key: the checked value, or the
        field's default when the key is left out.

    Raises
    ------
    SpecError
        Naming every problem found (unknown sections or keys, missing keys, values of the
        wrong type or range), each with the valid values.
    """
    problems: list[str] = []
    values: dict[str, dict[str, object]] = {}
    head = data.get("catalogue")
    structure = head.get("structure") if isinstance(head, dict) else None
    tables = structure_fields(structure) if isinstance(structure, str) and structure in STRUCTURES else SPEC_FIELDS
    for section in data:
        if section not in tables:
            problems.append(_unknown("section", section, tables))
    for section, table_fields in tables.items():
        table = data.get(section)
        values[section] = {key: f.default for key, f in table_fields.items()}
        if table is None:
            if section in _REQUIRED_SECTIONS:
                problems.append(f"the section [{section}] is missing")
            continue
        if not isinstance(table, dict):
            problems.append(f"{section} = {toml_text(table)}: must be a table ([{section}]), not {type_name(table)}")
            continue
        for key, value in table.items():
            if key not in table_fields:
                problems.append(f"[{section}] {_unknown('key', key, table_fields)}")
                continue
            try:
                values[section][key] = table_fields[key].check(value)
            except SpecValueError as error:
                problems.append(f"[{section}] {key} = {toml_text(value)}: {error}")
                values[section][key] = None
        for key, f in table_fields.items():
            if f.required and key not in table:
                try:
                    f.check(None)
                    reason = ""
                except SpecValueError as error:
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


def spec_values(path: str | Path) -> tuple[dict[str, dict[str, object]], frozenset[str]]:
    """The checked values of a specification (:func:`check_spec`) and the sections the file gives.

    Raises
    ------
    SpecError
        As :func:`load_spec`.
    """
    path = Path(path)
    data = _read(path)
    try:
        return check_spec(data), frozenset(data)
    except SpecError as error:
        raise SpecError(f"{path}: {error}") from None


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
    head, damping_table = values["catalogue"], values["damping"]
    output = Path(head["output"] if head["output"] is not None else path.with_suffix(".h5").name)
    if not output.is_absolute():
        output = path.parent / output
    if output.is_dir():
        raise SpecError(f"{path}: [catalogue] output = {str(head['output'])!r} is a folder; it must name a file")
    try:
        built = _structure_module(head["structure"]).from_spec(values, path)
    except SpecError as error:
        raise SpecError(f"{path}: {error}") from None
    except FrfddError as error:
        raise SpecError(f"{path}: structure = {head['structure']!r}: {error}") from None
    damping = ModalDamping(damping_table["zeta"], default=damping_table["default"])
    spec = CatalogueSpec(model=built["model"], freqs=built["freqs"], inputs=list(built["inputs"]),
                         outputs=list(built["outputs"]), damping=damping,
                         quantity=head["quantity"], method=head["method"],
                         name=head["name"] if head["name"] is not None else path.stem)
    options = {"n_jobs": head["n_jobs"], "batch_size": head["batch_size"], "backend": head["backend"],
               "scheduler": head["scheduler"]}
    return spec, output, options
