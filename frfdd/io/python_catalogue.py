"""Catalogues of a structure built by your own Python function: ``structure = "python"`` specifications.

``[catalogue] model`` names a function that returns the undamaged structure — a
:class:`frfdd.fe.Model` with named or tagged elements, or a :class:`frfdd.io.matrices.MatrixModel`
with element contributions — either in a Python file (relative to the specification) or in an
importable module::

    [catalogue]
    structure = "python"
    model = "frame.py:build_frame"   # or "mypackage.frames:build_frame"
    inputs = ["23:uz"]
    outputs = ["21:uz", "23:uz"]

    [python]
    arguments = { girder_depth = 0.25 }   # keyword arguments of the function (optional)

    [scenarios]                      # as for structure = "matrices"
    targets = ["girder"]
    each = ["braces"]                # one case per (named) brace
    stiffness = [0.5]
    mass = [1.0]

    [lines]
    n = 200
    fmin = 2.0
    fmax = 80.0

The ``[scenarios]`` section and its cases are those of :mod:`frfdd.io.matrix_catalogue`
(:func:`~frfdd.io.matrix_catalogue.scenario_cases`); the catalogue model is a
:class:`~frfdd.catalogue.TaggedModelCatalogue` of the returned structure.  A file is loaded
under a private module name and leaves no bytecode cache behind; a module is imported from
``sys.path``.  A module or file that does not import, a function that is missing or raises, and
a return value of another type are refused with a :class:`~frfdd.errors.SpecError` before any
file is made.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import inspect
import re
import sys
import traceback
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType

import numpy as np

from frfdd.catalogue.scenarios import TaggedModelCatalogue
from frfdd.catalogue.spec_fields import Field, SpecValueError, toml_text, type_name
from frfdd.errors import CatalogueError, FrfddError, SpecError
from frfdd.io.matrix_catalogue import SPEC_SECTIONS as _MATRIX_SECTIONS
from frfdd.io.matrix_catalogue import check_required, describe_targets, spec_cases
from frfdd.system import System

__all__ = ["SPEC_SECTIONS", "from_spec", "load_model"]

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _arguments(value: object) -> dict:
    """A TOML table of keyword arguments (keys are Python identifiers)."""
    if not isinstance(value, dict):
        raise SpecValueError(f"must be a table of keyword arguments (e.g. {{ n_elements = 8 }}), not {type_name(value)}")
    for key in value:
        if not _IDENTIFIER.fullmatch(key):
            raise SpecValueError(f"key {key!r} is not a Python argument name")
    return dict(value)


#: ``[python]`` (the function's keyword arguments) and ``[scenarios]`` (the same table as
#: ``structure = "matrices"``).
SPEC_SECTIONS = {
    "python": {"arguments": Field(_arguments)},
    "scenarios": _MATRIX_SECTIONS["scenarios"],
}

#: What a returned structure must offer (the interface of :class:`frfdd.fe.Model` and
#: :class:`frfdd.io.matrices.MatrixModel` that :class:`~frfdd.catalogue.TaggedModelCatalogue` uses).
_MODEL_INTERFACE = ("assemble", "element_id", "group", "element_matrices", "elements")
_WANTED = "a frfdd.fe.Model or a frfdd.io.MatrixModel with named or tagged elements"


class _NoBytecodeLoader(importlib.machinery.SourceFileLoader):
    """Loads a source file without writing ``__pycache__`` next to it."""

    def set_data(self, path, data, *, _mode=0o666):  # (no cache file is written)
        return None


def _where(target: str) -> str:
    return f"[catalogue] model = {toml_text(target)}"


def _raised(target: str, what: str, error: BaseException, origin: str | None = None) -> SpecError:
    """The refusal of a user's code that raised, with the line of ``origin`` (the user's file) where it did."""
    frames = [f for f in traceback.extract_tb(error.__traceback__) if f.filename != __file__]
    own = [f for f in frames if origin is not None and Path(f.filename).resolve() == Path(origin).resolve()]
    frames = own or frames
    at = f" (at {Path(frames[-1].filename).name}, line {frames[-1].lineno})" if frames else ""
    message = str(error).strip()
    return SpecError(f"{_where(target)}: {what} raised {type(error).__name__}{': ' + message if message else ''}{at}")


def _split(target: str) -> tuple[str, str]:
    source, colon, name = target.rpartition(":")
    if not colon or not source or not name:
        raise SpecError(f"{_where(target)}: must be \"module:function\" (an importable module) or "
                        f"\"file.py:function\" (a file relative to the specification)")
    if not all(_IDENTIFIER.fullmatch(part) for part in name.split(".")):
        raise SpecError(f"{_where(target)}: {name!r} is not a function name")
    if not source.endswith(".py") and not all(_IDENTIFIER.fullmatch(part) for part in source.split(".")):
        raise SpecError(f"{_where(target)}: {source!r} is neither a module name (dotted identifiers) nor a "
                        f"Python file (ending in .py)")
    return source, name


def _load_file(target: str, file: Path) -> ModuleType:
    if not file.is_file():
        raise SpecError(f"{_where(target)}: the file {file.name!r} does not exist in {file.resolve().parent} "
                        f"(a file is relative to the specification's folder)")
    file = file.resolve()
    digest = hashlib.sha256(str(file).encode()).hexdigest()[:12]
    name = f"_frfdd_spec_{re.sub(r'[^A-Za-z0-9_]', '_', file.stem)}_{digest}"
    loader = _NoBytecodeLoader(name, str(file))
    module = importlib.util.module_from_spec(importlib.util.spec_from_file_location(name, file, loader=loader))
    sys.modules[name] = module  # (dataclasses and pickling look their module up while it runs)
    try:
        loader.exec_module(module)
    except (Exception, SystemExit) as error:  # the user's code may raise anything
        sys.modules.pop(name, None)
        raise _raised(target, f"loading {file.name}", error, str(file)) from None
    return module


def _import(target: str, source: str) -> ModuleType:
    try:
        return importlib.import_module(source)
    except ModuleNotFoundError as error:
        if error.name and (source == error.name or source.startswith(error.name + ".")):
            raise SpecError(f"{_where(target)}: no module named {source!r} can be imported (for a file next to "
                            f"the specification, write \"{source.rpartition('.')[2]}.py:...\")") from None
        raise _raised(target, f"importing {source}", error) from None
    except (Exception, SystemExit) as error:  # the user's code may raise anything
        raise _raised(target, f"importing {source}", error) from None


def _function(target: str, module: ModuleType, name: str):
    found: object = module
    for part in name.split("."):
        if not hasattr(found, part):
            functions = sorted(n for n, v in vars(module).items() if inspect.isfunction(v)
                               and v.__module__ == module.__name__ and not n.startswith("_"))
            listed = ", ".join(functions) if functions else "none"
            raise SpecError(f"{_where(target)}: {name!r} is not defined there; its functions: {listed}")
        found = getattr(found, part)
    if not callable(found):
        raise SpecError(f"{_where(target)}: {name!r} is {type_name(found)}, not a function")
    return found


def load_model(target: str, folder: Path, arguments: Mapping[str, object] | None = None) -> tuple[object, System]:
    """Call the function ``target`` names and check that it returns a structure a catalogue can change.

    Parameters
    ----------
    target
        ``"module:function"`` (imported from ``sys.path``) or ``"file.py:function"`` (a file
        relative to ``folder``, or absolute).
    folder
        The specification's folder.
    arguments
        Keyword arguments of the function.

    Returns
    -------
    model
        The returned :class:`frfdd.fe.Model` or :class:`frfdd.io.matrices.MatrixModel`.
    system
        Its undamaged assembled system (for the DOF labels).

    Raises
    ------
    SpecError
        Naming ``[catalogue] model`` and its value, for a module or file that does not import, a
        missing function, a function that raises, a return value of another type, a model without
        elements or one that does not assemble.
    """
    source, name = _split(target)
    loaded = None
    if source.endswith(".py"):
        file = Path(source)
        module = _load_file(target, file if file.is_absolute() else folder / file)
        loaded = module.__name__
    else:
        module = _import(target, source)
    try:
        function = _function(target, module, name)
        try:
            model = function(**dict(arguments or {}))
        except (Exception, SystemExit) as error:  # the user's code may raise anything
            raise _raised(target, f"{name}()", error, getattr(module, "__file__", None)) from None
    finally:
        if loaded is not None:
            sys.modules.pop(loaded, None)
    if isinstance(model, System):
        raise SpecError(f"{_where(target)}: {name}() returned an assembled System, which has no element "
                        f"contributions for scenarios to change; return {_WANTED} (the Model before assemble())")
    if not all(hasattr(model, attribute) for attribute in _MODEL_INTERFACE):
        raise SpecError(f"{_where(target)}: {name}() returned {type_name(model) if model is not None else 'None'}; "
                        f"it must return {_WANTED}")
    if not model.elements:
        raise SpecError(f"{_where(target)}: {name}() returned a model without elements, so no scenario can change it")
    try:
        system = model.assemble()
    except FrfddError as error:
        raise SpecError(f"{_where(target)}: the model {name}() returned does not assemble: {error}") from None
    return model, system


def from_spec(values: Mapping[str, Mapping[str, object]], path: Path) -> dict:
    """The model, sensors and lines of a ``structure = "python"`` specification (see the module notes).

    Parameters
    ----------
    values
        The checked specification (:func:`frfdd.catalogue.spec.check_spec`).
    path
        The specification file (a Python file in ``[catalogue] model`` is relative to its folder).

    Returns
    -------
    dict
        ``model`` (a :class:`~frfdd.catalogue.TaggedModelCatalogue`), ``freqs`` (Hz), ``inputs``
        and ``outputs`` (DOF labels).

    Raises
    ------
    SpecError
        For missing keys (``model``, ``inputs``, ``outputs``, ``[lines] fmin``/``fmax``, scenario
        targets), a function that cannot be loaded or called or returns another type (see
        :func:`load_model`), sensors that are not DOFs of the model, scenario targets that
        are neither element names nor tags, ``each`` tags with unnamed elements and case labels
        that repeat (see :func:`~frfdd.io.matrix_catalogue.scenario_cases`).
    """
    head, lines, scenarios = values["catalogue"], values["lines"], values["scenarios"]
    check_required(values, "python", "the function that builds the structure, \"file.py:function\" (relative to "
                                     "the specification) or \"module:function\"")
    model, system = load_model(head["model"], path.parent, values["python"]["arguments"])
    known = set(system.labels)
    for key in ("inputs", "outputs"):
        unknown = [d for d in head[key] if d not in known]
        if unknown:
            nodes = sorted({int(label.split(":")[0]) for label in known})
            raise SpecError(f"[catalogue] {key}: {unknown} are not DOFs of the model "
                            f"(its nodes: {nodes[:20]}{' …' if len(nodes) > 20 else ''})")
    cases = spec_cases(scenarios, model)  # (every target is checked against the model first)
    try:
        catalogue_model = TaggedModelCatalogue(model, cases)
    except CatalogueError as error:
        raise SpecError(f"[scenarios] {error} ({describe_targets(model)})") from None
    return {"model": catalogue_model, "freqs": np.linspace(lines["fmin"], lines["fmax"], lines["n"]),
            "inputs": list(head["inputs"]), "outputs": list(head["outputs"])}
