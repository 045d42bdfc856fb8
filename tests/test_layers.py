"""The package's layers, enforced: the import-linter contracts of ``pyproject.toml`` hold, every
top-level module has a layer, no two modules import each other (directly or round a circle),
``import frfdd`` loads no structure or study, structures come in through entry points (frfdd's
own and a third party's alike), and a Ctrl-C while the command loads ends in one line."""

from __future__ import annotations

import os
import pkgutil
import signal
import subprocess
import sys
import tomllib
import types
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

import frfdd
from frfdd.catalogue import spec as spec_module
from frfdd.catalogue.spec import ENTRY_POINT_GROUP, STRUCTURES, load_spec
from frfdd.catalogue.spec_fields import Field, integer
from frfdd.errors import FrfddError, SpecError

grimp = pytest.importorskip("grimp")
importlinter_cli = pytest.importorskip("importlinter.cli")

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = ROOT / "pyproject.toml"

def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


# ------------------------------------------------------------------ import frfdd stays light
def test_import_frfdd_loads_no_structure_study_or_numerical_code():
    result = _run("import frfdd, sys; print(sorted(m for m in sys.modules if m.startswith('frfdd')));"
                  "print('numpy' in sys.modules)")
    assert result.returncode == 0, result.stderr
    loaded, numpy_loaded = result.stdout.splitlines()
    assert not [m for m in eval(loaded) if m.startswith(("frfdd.structures", "frfdd.studies"))], loaded
    assert numpy_loaded == "False"


@pytest.mark.parametrize("module", ["frfdd.errors", "frfdd.fe", "frfdd.dynamics", "frfdd.catalogue", "frfdd.io",
                                    "frfdd.detect", "frfdd.variants", "frfdd.cli"])
def test_lower_layers_load_no_structure_or_study(module):
    result = _run(f"import {module}, sys; "
                  "print([m for m in sys.modules if m.startswith(('frfdd.structures', 'frfdd.studies'))])")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]", f"import {module} loads {result.stdout.strip()}"


def test_the_public_face_loads_on_first_use():
    import frfdd as fd

    assert fd.structures.fte.build is not None  # fd.structures, on first access (PEP 562)
    assert fd.frf is frfdd.dynamics.frf and fd.System is frfdd.system.System
    assert fd.__version__ == frfdd._version.__version__
    assert set(frfdd.__all__) <= set(dir(fd))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        fd.nope  # noqa: B018


# ------------------------------------------------------------------ layer contracts and circles
def test_the_layer_contracts_hold(capsys):
    status = importlinter_cli.lint_imports(config_filename=str(PYPROJECT), no_cache=True, no_logo=True)
    assert status == 0, capsys.readouterr().out[-4000:]


def _layered_names() -> set[str]:
    config = tomllib.loads(PYPROJECT.read_text())["tool"]["importlinter"]
    layers = next(c for c in config["contracts"] if c["id"] == "layers")["layers"]
    return {name.strip() for layer in layers for name in layer.replace(":", "|").split("|")}


def test_every_top_level_module_has_a_layer():
    modules = {f"frfdd.{info.name}" for info in pkgutil.iter_modules(frfdd.__path__)}
    missing = sorted(modules - _layered_names())
    assert not missing, (f"{missing} belong to no layer: add each to the layers contract in pyproject.toml "
                         f"([tool.importlinter], the layer whose modules it may import lie below it)")


def _strongly_connected(graph) -> list[list[str]]:
    """Tarjan's strongly connected components of more than one module (iterative: no recursion limit)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for root in sorted(graph.modules):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.find_modules_directly_imported_by(child)))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def test_the_circle_finder_finds_circles():
    graph = grimp.ImportGraph()
    for name in ("p", "p.a", "p.b", "p.c", "p.d"):
        graph.add_module(name)
    for importer, imported in (("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.d", "p.a")):
        graph.add_import(importer=importer, imported=imported)
    assert _strongly_connected(graph) == [["p.a", "p.b", "p.c"]]


@pytest.fixture(scope="module")
def graph():
    """frfdd's import graph (grimp): every import, at module level, inside functions or for type checking."""
    return grimp.build_graph("frfdd", cache_dir=None)


def test_no_import_circle_among_frfdd_modules(graph):
    """Imports inside functions count: a circle closed by a deferred import is still a circle."""
    circles = _strongly_connected(graph)
    assert not circles, "import circles: " + "; ".join(" ⇄ ".join(circle) for circle in circles)


@pytest.mark.parametrize("study", ["fte", "fte_update", "fte_detect"])
def test_a_study_compute_module_never_imports_its_report(graph, study):
    assert not graph.chain_exists(importer=f"frfdd.studies.{study}", imported=f"frfdd.studies.{study}_report")


@pytest.mark.parametrize("study, name", [("fte", "run_fte_study"), ("fte", "write_fte_report"),
                                         ("fte_update", "run_update_study"), ("fte_update", "PAPER_COSTS"),
                                         ("fte_detect", "run_detection_study")])
def test_a_moved_study_name_still_reads_with_a_deprecation_warning(study, name):
    import importlib

    compute = importlib.import_module(f"frfdd.studies.{study}")
    report = importlib.import_module(f"frfdd.studies.{study}_report")
    with pytest.warns(DeprecationWarning, match=f"{name} moved to frfdd.studies.{study}_report.{name}"):
        assert getattr(compute, name) is getattr(report, name)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        compute.nope  # noqa: B018


# ------------------------------------------------------------------ structures through entry points
def test_frfdds_own_structures_are_entry_points():
    assert list(STRUCTURES) == ["fte", "matrices", "nbay", "python"]
    assert STRUCTURES["fte"] == "frfdd.structures.fte_catalogue"
    config = tomllib.loads(PYPROJECT.read_text())["project"]["entry-points"][ENTRY_POINT_GROUP]
    assert config == dict(STRUCTURES)


def _plugin(calls: list) -> types.ModuleType:
    """A third party's structure module: its own section, and a catalogue model of the truss."""
    module = types.ModuleType("frfdd_test_plugin")
    module.SPEC_SECTIONS = {"plate": {"bays": Field(integer(1), 3)}}

    def from_spec(values, path):
        from frfdd.structures import fte
        from frfdd.structures.fte_catalogue import FteCatalogue

        calls.append((values["plate"]["bays"], path))
        return {"model": FteCatalogue(), "freqs": np.linspace(5.0, 50.0, 8), "inputs": fte.INPUTS,
                "outputs": fte.OUTPUTS}

    module.from_spec = from_spec
    return module


def _register(monkeypatch, *points: EntryPoint) -> None:
    real = spec_module.entry_points
    monkeypatch.setattr(spec_module, "entry_points",
                        lambda group: [*real(group=group), *(p for p in points if p.group == group)])


def test_a_third_party_structure_is_found_and_used(tmp_path, monkeypatch):
    calls: list = []
    monkeypatch.setitem(sys.modules, "frfdd_test_plugin", _plugin(calls))
    _register(monkeypatch, EntryPoint("plate", "frfdd_test_plugin", ENTRY_POINT_GROUP),
              EntryPoint("ignored", "frfdd_test_plugin", "another.group"))
    assert "plate" in STRUCTURES and "ignored" not in STRUCTURES
    path = tmp_path / "plate.toml"
    path.write_text('[catalogue]\nstructure = "plate"\n\n[plate]\nbays = 5\n')
    spec, output, _ = load_spec(path)
    assert calls == [(5, path)]
    assert spec.name == "plate" and output == tmp_path / "plate.h5" and len(spec.freqs) == 8
    path.write_text('[catalogue]\nstructure = "plate"\n\n[plate]\nbays = 0\n')  # its own section is checked
    with pytest.raises(SpecError, match=r"\[plate\] bays = 0: must be an integer >= 1"):
        load_spec(path)


def test_an_unknown_or_broken_structure_is_refused_naming_the_registered_ones(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "frfdd_test_empty", types.ModuleType("frfdd_test_empty"))
    _register(monkeypatch, EntryPoint("plate", "frfdd_test_missing_module", ENTRY_POINT_GROUP),
              EntryPoint("shell", "frfdd_test_empty", ENTRY_POINT_GROUP))
    path = tmp_path / "s.toml"
    path.write_text('[catalogue]\nstructure = "plates"\n')
    with pytest.raises(SpecError, match=r"structure = \"plates\": not supported \(did you mean 'plate'\?\); "
                                        r"supported: 'fte', 'matrices', 'nbay', 'plate', 'python', 'shell'"):
        load_spec(path)
    path.write_text('[catalogue]\nstructure = "plate"\n')
    with pytest.raises(SpecError, match=r"structure 'plate': its entry point 'frfdd_test_missing_module' .*cannot "
                                        r"be loaded: ModuleNotFoundError"):
        load_spec(path)
    path.write_text('[catalogue]\nstructure = "shell"\n')
    with pytest.raises(SpecError, match=r"'frfdd_test_empty' lacks SPEC_SECTIONS and from_spec"):
        load_spec(path)


# ------------------------------------------------------------------ errors in one hierarchy
def test_spec_value_errors_and_settings_errors_are_frfdd_errors():
    from frfdd.catalogue.spec_fields import SpecValueError
    from frfdd.errors import ModelError, OptionError
    from frfdd.settings_checks import check_settings, integer_at_least

    assert issubclass(SpecValueError, SpecError) and issubclass(SpecValueError, FrfddError)
    settings = types.SimpleNamespace(n=0)
    with pytest.raises(OptionError, match="s.n = 0: must be an integer >= 1") as refused:
        check_settings(settings, "s", {"n": integer_at_least(1)})
    assert not isinstance(refused.value, ModelError)


# ------------------------------------------------------------------ Ctrl-C while the command loads
def _launchers() -> dict[str, list[str]]:
    launchers = {"python-m": [sys.executable, "-m", "frfdd"]}
    script = Path(sys.executable).with_name("frfdd")
    if script.is_file():  # the console script (frfdd.__main__:main)
        launchers["console-script"] = [str(script)]
    return launchers


#: (arguments, the import whose end triggers the SIGINT, the status of a run the signal missed).
#: ``info`` loads only the command's modules (SIGINT once the version is read, while the command's
#: own modules load); ``catalogue info`` loads numpy, scipy and h5py (SIGINT once numpy is in).
_CTRL_C_CASES = {"info": (["info"], "frfdd._version", 0),
                 "catalogue-info": (["catalogue", "info", "missing.h5"], "numpy", 2)}


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process")
@pytest.mark.parametrize("case", sorted(_CTRL_C_CASES))
@pytest.mark.parametrize("launcher", sorted(_launchers()))
def test_ctrl_c_while_the_command_loads_ends_in_one_line(launcher, case, tmp_path):
    """SIGINT as soon as a given import has ended (``PYTHONPROFILEIMPORTTIME`` reports each import as it
    ends), i.e. in the middle of the command's imports: one line ``frfdd: interrupted`` and status 130.
    Should the command have finished first (a fast machine), its own status; never a traceback."""
    arguments, trigger, missed = _CTRL_C_CASES[case]
    env = {**os.environ, "PYTHONPROFILEIMPORTTIME": "1"}
    child = subprocess.Popen(_launchers()[launcher] + arguments, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=env, cwd=tmp_path)
    lines: list[str] = []
    try:
        for line in child.stderr:
            lines.append(line)
            if line.startswith("import time:") and line.rsplit("|", 1)[-1].strip() == trigger:
                child.send_signal(signal.SIGINT)
                break
        else:
            pytest.fail(f"the command ended before {trigger} was imported: " + "".join(lines[-5:]))
        lines += child.stderr.read().splitlines(keepends=True)
        child.wait(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    said = [line.rstrip("\n") for line in lines if not line.startswith("import time:")]
    assert not any("Traceback" in line for line in said), "\n".join(said)[-3000:]
    if child.returncode == 130:
        assert said == ["frfdd: interrupted"], said
    else:
        assert child.returncode == missed and len(said) <= 1, (child.returncode, said)
