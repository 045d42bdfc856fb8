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
    timeout = 120                         # seconds for loading the file, the call and assemble() (optional)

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
a return value of another type (or a model whose ``assemble()`` does not return a
:class:`~frfdd.System`) are refused with a :class:`~frfdd.errors.SpecError` before any file is
made, as are a returned :class:`~frfdd.io.matrices.MatrixModel` whose contributions do not add up
to its K and M (``frfdd.io.matrix_checks.check_matrix_model``) and a mass matrix that is not
positive definite.

Loading the file, calling the function and assembling its model must end within ``[python]
timeout`` seconds (default :data:`DEFAULT_TIMEOUT`); a model that takes longer is stopped and
refused, naming the line it had reached.  The limit is a ``SIGALRM`` timer, so it needs a POSIX
system and the main thread: elsewhere the default applies no limit and a stated ``timeout`` is
refused.  It interrupts Python code (a loop that does not end, ``time.sleep``); a single call into
compiled code that does not return is stopped only when it returns.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import inspect
import re
import signal
import sys
import threading
import time
import traceback
from contextlib import contextmanager
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType

import numpy as np

from frfdd.catalogue.scenarios import TaggedModelCatalogue
from frfdd.catalogue.spec_fields import Field, SpecValueError, number, toml_text, type_name
from frfdd.errors import CatalogueError, FrfddError, SpecError
from frfdd.io.matrices import MatrixModel
from frfdd.io.matrix_checks import check_matrix_model
from frfdd.io.matrix_catalogue import SPEC_SECTIONS as _MATRIX_SECTIONS
from frfdd.io.matrix_catalogue import check_required, describe_targets, spec_cases
from frfdd.system import System

__all__ = ["SPEC_SECTIONS", "DEFAULT_TIMEOUT", "from_spec", "load_model"]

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
    "python": {"arguments": Field(_arguments), "timeout": Field(number(low=0.0, low_open=True))},
    "scenarios": _MATRIX_SECTIONS["scenarios"],
}

#: What a returned structure must offer (the interface of :class:`frfdd.fe.Model` and
#: :class:`frfdd.io.matrices.MatrixModel` that :class:`~frfdd.catalogue.TaggedModelCatalogue` uses).
_MODEL_INTERFACE = ("assemble", "element_id", "group", "element_matrices", "elements")
_WANTED = "a frfdd.fe.Model or a frfdd.io.MatrixModel with named or tagged elements"

#: Seconds that loading a model file, calling its function and assembling the model may take when
#: ``[python] timeout`` is not given (where a timer can be set: POSIX, the main thread).
DEFAULT_TIMEOUT = 600.0


class _TimedOut(BaseException):
    """Raised in the user's code by the timer (a BaseException, so that ``except Exception`` there
    does not swallow it)."""


def _timer_available() -> bool:
    return hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()


@contextmanager
def _time_limit(seconds: float | None, target: str):
    """Raise :class:`_TimedOut` in the code run inside after ``seconds`` (``None``: the default where available)."""
    if seconds is None and not _timer_available():
        yield
        return
    if not _timer_available():
        raise SpecError(f"[python] timeout = {seconds:g}: a time limit needs a POSIX system and the main thread "
                        f"(signal.SIGALRM); leave timeout out to run {_where(target)} without one")
    seconds = DEFAULT_TIMEOUT if seconds is None else float(seconds)

    def alarm(signum, frame):
        raise _TimedOut()

    previous = signal.signal(signal.SIGALRM, alarm)
    outer, _ = signal.setitimer(signal.ITIMER_REAL, seconds)
    started = time.monotonic()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
        if outer > 0.0:  # (a timer of the caller's: it goes on with what was left of it)
            signal.setitimer(signal.ITIMER_REAL, max(outer - (time.monotonic() - started), 1e-3))


def _timed_out(target: str, seconds: float | None, error: BaseException, origin: str | None) -> SpecError:
    frames = [f for f in traceback.extract_tb(error.__traceback__) if f.filename != __file__]
    own = [f for f in frames if origin is not None and Path(f.filename).resolve() == Path(origin).resolve()]
    frames = own or frames
    at = f" (it was at {Path(frames[-1].filename).name}, line {frames[-1].lineno})" if frames else ""
    limit = f"[python] timeout = {seconds:g} s" if seconds is not None else \
        f"the default time limit of {DEFAULT_TIMEOUT:g} s ([python] timeout)"
    return SpecError(f"{_where(target)}: loading, calling and assembling the model did not end within {limit}{at}; "
                     f"look for a loop that does not end, or give a longer [python] timeout")


def _shown(value: object) -> str:
    """A returned value for a message: its type and a short repr."""
    text = repr(value)
    return f"{type(value).__name__} {text[:60] + ('…' if len(text) > 60 else '')}"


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
    except BaseException:  # (the time limit, an interrupt: the module is not left behind)
        sys.modules.pop(name, None)
        raise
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


def load_model(target: str, folder: Path, arguments: Mapping[str, object] | None = None, *,
               timeout: float | None = None) -> tuple[object, System]:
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
    timeout
        Seconds that loading, the call and ``assemble()`` may take together (``None``:
        :data:`DEFAULT_TIMEOUT` where a timer can be set, see the module notes).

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
        missing function, a function that raises or does not end within ``timeout``, a return value
        of another type, a model without elements, one that does not assemble or whose
        ``assemble()`` returns something other than a :class:`~frfdd.System`, a
        :class:`~frfdd.io.matrices.MatrixModel` that is inconsistent with itself and a mass matrix
        that is not positive definite.
    """
    source, name = _split(target)
    origin = None
    try:
        with _time_limit(timeout, target):
            model, system, origin = _call(target, folder, source, name, arguments)
    except _TimedOut as error:
        if origin is None and source.endswith(".py"):
            origin = str(Path(source) if Path(source).is_absolute() else folder / source)
        raise _timed_out(target, timeout, error, origin) from None
    if isinstance(model, MatrixModel):
        try:
            check_matrix_model(model, f"the MatrixModel {name}() returned")
        except FrfddError as error:
            raise SpecError(f"{_where(target)}: {error}") from None
    try:
        system.check_mass()
    except FrfddError as error:
        raise SpecError(f"{_where(target)}: the model {name}() returned: {error}") from None
    return model, system


def _call(target: str, folder: Path, source: str, name: str, arguments: Mapping[str, object] | None):
    """The model ``target`` returns, its assembled system and the file of its module (see :func:`load_model`)."""
    loaded = None
    if source.endswith(".py"):
        file = Path(source)
        module = _load_file(target, file if file.is_absolute() else folder / file)
        loaded = module.__name__
    else:
        module = _import(target, source)
    origin = getattr(module, "__file__", None)
    try:
        function = _function(target, module, name)
        try:
            model = function(**dict(arguments or {}))
        except (Exception, SystemExit) as error:  # the user's code may raise anything
            refused = _raised(target, f"{name}()", error, origin)
            if arguments:
                given = ", ".join(f"{k} = {v!r}" for k, v in dict(arguments).items())
                refused = SpecError(f"{refused}; called with [python] arguments = {{ {given} }}")
            raise refused from None
    finally:
        if loaded is not None:
            sys.modules.pop(loaded, None)
    if isinstance(model, System):
        raise SpecError(f"{_where(target)}: {name}() returned an assembled System, which has no element "
                        f"contributions for scenarios to change; return {_WANTED} (the Model before assemble())")
    try:
        interface = all(hasattr(model, attribute) for attribute in _MODEL_INTERFACE)
        if not interface:
            raise SpecError(f"{_where(target)}: {name}() returned "
                            f"{type_name(model) if model is not None else 'None'}; it must return {_WANTED}")
        if not model.elements:
            raise SpecError(f"{_where(target)}: {name}() returned a model without elements, so no scenario can "
                            f"change it")
        system = model.assemble()
    except FrfddError as error:
        if isinstance(error, SpecError):
            raise
        raise SpecError(f"{_where(target)}: the model {name}() returned does not assemble: {error}") from None
    except (Exception, SystemExit) as error:  # a model class of the user's may raise anything
        raise _raised(target, f"the model {name}() returned ({type(model).__name__}): its elements or assemble()",
                      error, origin) from None
    if not isinstance(system, System):
        raise SpecError(f"{_where(target)}: the model {name}() returned ({type(model).__name__}) has an assemble() "
                        f"that returned {_shown(system)}, not a frfdd.System with K and M; return {_WANTED}")
    return model, system, origin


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
    model, system = load_model(head["model"], path.parent, values["python"]["arguments"],
                               timeout=values["python"]["timeout"])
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
