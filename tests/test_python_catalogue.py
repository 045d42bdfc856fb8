"""Catalogues of a structure built by a Python function, from a TOML specification (``structure = "python"``)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import frfdd as fd
from frfdd.catalogue import Baseline, Catalogue, TaggedModelCatalogue, load_spec
from frfdd.catalogue.spec import SpecError
from frfdd.cli import main
from frfdd.io import save_matrices
from frfdd.io.matrices import matrix_model_from_fe

MODULE = '''\
"""A small cantilever with tagged elements (a user's model script)."""
from frfdd.fe import Material, Model, Section
from frfdd.io.matrices import matrix_model_from_fe


def frame(n_elements=8, length=1.0):
    steel = Material(E=210e9, rho=7850.0, nu=0.3)
    bar = Section.rectangle(0.02, 0.01)
    model = Model("cantilever")
    for i in range(n_elements + 1):
        model.add_node(i, (length * i / n_elements, 0.0, 0.0))
    for i in range(n_elements):
        tags = ("beam", "middle") if i in (2, 3) else ("beam",)
        model.add_beam(i, i + 1, steel, bar, name=f"E{i}", tags=tags)
    model.fix(0)
    return model


def as_matrices(n_elements=8):
    return matrix_model_from_fe(frame(n_elements))


def assembled(n_elements=8):
    return frame(n_elements).assemble()


def nothing(n_elements=8):
    return None


def broken(n_elements=8):
    return {"E1": 1.0}["E2"]


LENGTH = 1.0
'''

SPEC = """\
[catalogue]
structure = "python"
model = "beam_model.py:frame"
inputs = ["8:uy"]
outputs = ["4:uy", "8:uy"]
quantity = "receptance"

[python]
arguments = { n_elements = 8 }

[scenarios]
targets = ["E3", "middle"]
pairs = [["E5", "E6", "E7"]]
stiffness = [0.2, 0.6]

[damping]
zeta = 0.02

[lines]
n = 60
fmin = 2.0
fmax = 300.0
"""


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    (tmp_path / "beam_model.py").write_text(MODULE)
    (tmp_path / "beam.toml").write_text(SPEC)
    return tmp_path


def _user_model(folder: Path):
    """The user's model, built by importing the user's file here (the reference)."""
    spec = importlib.util.spec_from_file_location("beam_model_reference", folder / "beam_model.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.frame()


def test_a_catalogue_of_a_python_model_builds_from_the_command_line(folder, capsys):
    """The CLI build equals a direct re-solve of the user's model, and the same model through the matrices path."""
    assert main(["catalogue", "build", str(folder / "beam.toml")]) == 0
    assert "11 cases" in capsys.readouterr().out  # undamaged + 2 levels × (2 targets + 3 pairs)
    assert not (folder / "__pycache__").exists()  # the user's file was loaded without a bytecode cache
    assert not [name for name in sys.modules if name.startswith("_frfdd_spec_")]
    built = Catalogue.open(folder / "beam.h5")
    data = built.load()
    reference = TaggedModelCatalogue(_user_model(folder), built.cases)
    base = Baseline(reference.baseline(), built.freqs, ["8:uy"], ["4:uy", "8:uy"], fd.ModalDamping(0.02),
                    quantity="receptance")
    for k, case in enumerate(built.cases):
        slow = base.run(reference, case, "resolve").data
        assert np.abs(data[k] - slow).max() <= 1e-8 * np.abs(slow).max(), case.label
    # the same structure saved as a matrix file and built with structure = "matrices"
    save_matrices(matrix_model_from_fe(_user_model(folder)), folder / "beam.npz")
    text = SPEC.replace('structure = "python"', 'structure = "matrices"').replace("beam_model.py:frame", "beam.npz")
    (folder / "matrices.toml").write_text(text.replace("[python]\narguments = { n_elements = 8 }\n\n", ""))
    assert main(["catalogue", "build", str(folder / "matrices.toml")]) == 0
    via_matrices = Catalogue.open(folder / "matrices.h5")
    assert via_matrices.labels == built.labels
    other = via_matrices.load()
    assert np.abs(other - data).max() <= 1e-8 * np.abs(data).max()


def test_a_function_may_return_a_matrix_model_and_a_module_may_be_imported(folder, monkeypatch):
    (folder / "mat.toml").write_text(SPEC.replace("beam_model.py:frame", "beam_model.py:as_matrices"))
    spec, _, _ = load_spec(folder / "mat.toml")
    assert len(spec.cases) == 11 and spec.model.baseline().n_dof == 48
    monkeypatch.syspath_prepend(str(folder))
    (folder / "mod.toml").write_text(SPEC.replace("beam_model.py:frame", "beam_model:frame")
                                     .replace("n_elements = 8", "n_elements = 10"))
    spec, _, _ = load_spec(folder / "mod.toml")
    assert spec.model.baseline().n_dof == 60
    sys.modules.pop("beam_model", None)


PYTHON_CASES = [
    ("model-missing", ('model = "beam_model.py:frame"\n', ""), "[catalogue] model is missing"),
    ("no-colon", ("beam_model.py:frame", "beam_model.py"), 'model = "beam_model.py": must be "module:function"'),
    ("file-missing", ("beam_model.py:frame", "other.py:frame"),
     "model = \"other.py:frame\": the file 'other.py' does not exist"),
    ("module-missing", ("beam_model.py:frame", "no_such_package.models:frame"),
     "model = \"no_such_package.models:frame\": no module named 'no_such_package.models' can be imported"),
    ("not-a-module-name", ("beam_model.py:frame", "my-models:frame"), "is neither a module name"),
    ("function-missing", ("beam_model.py:frame", "beam_model.py:build"),
     ("model = \"beam_model.py:build\": 'build' is not defined there; its functions: as_matrices, assembled, "
      "broken, frame, nothing")),
    ("not-a-function", ("beam_model.py:frame", "beam_model.py:LENGTH"), "'LENGTH' is a float, not a function"),
    ("function-raises", ("beam_model.py:frame", "beam_model.py:broken"),
     "model = \"beam_model.py:broken\": broken() raised KeyError: 'E2' (at beam_model.py, line"),
    ("bad-argument", ("n_elements = 8", "n_elemnts = 8"), "frame() raised TypeError"),
    ("model-error", ("n_elements = 8", "n_elements = -1"), "frame() raised UnknownNodeError: support: node 0 does not exist in the model (at beam_model.py, line 15)"),
    ("returns-none", ("beam_model.py:frame", "beam_model.py:nothing"),
     "nothing() returned None; it must return a frfdd.fe.Model or a frfdd.io.MatrixModel"),
    ("returns-system", ("beam_model.py:frame", "beam_model.py:assembled"), "returned an assembled System"),
    ("arguments-not-a-table", ("arguments = { n_elements = 8 }", "arguments = 8"),
     "[python] arguments = 8: must be a table of keyword arguments"),
    ("output-not-in-model", ('outputs = ["4:uy", "8:uy"]', 'outputs = ["40:uy"]'), "are not DOFs of the model"),
    ("inputs-missing", ('inputs = ["8:uy"]\n', ""), "[catalogue] inputs is missing"),
    ("target-unknown", ('targets = ["E3", "middle"]', 'targets = ["E33"]'),
     "[scenarios] scenario target 'E33' is neither an element name nor a tag of the model (element names: E0, "),
    ("nothing-to-change", ('targets = ["E3", "middle"]\npairs = [["E5", "E6", "E7"]]\n', ""), "needs targets or pairs"),
    ("lines-without-band", ("fmin = 2.0\n", ""), "[lines] fmin and fmax are needed for structure = 'python'"),
    ("python-section-typo", ("arguments = {", "argument = {"), "unknown key 'argument' (did you mean 'arguments'?)"),
]


@pytest.mark.parametrize("old_new, fragment", [c[1:] for c in PYTHON_CASES], ids=[c[0] for c in PYTHON_CASES])
def test_malformed_python_spec_is_refused_before_anything_is_written(folder, old_new, fragment):
    old, new = old_new
    assert old in SPEC
    path = folder / "bad.toml"
    path.write_text(SPEC.replace(old, new))
    with pytest.raises(SpecError) as refused:
        load_spec(path)
    assert fragment in str(refused.value) and str(path) in str(refused.value)
    assert sorted(p.name for p in folder.iterdir()) == ["bad.toml", "beam.toml", "beam_model.py"]


def test_a_file_that_does_not_load_is_refused_with_one_line(folder, capsys):
    (folder / "beam_model.py").write_text(MODULE + "\nraise RuntimeError('no licence for the solver')\n")
    assert main(["catalogue", "build", str(folder / "beam.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "model = \"beam_model.py:frame\": loading beam_model.py raised RuntimeError: no licence" in err
    assert sorted(p.name for p in folder.iterdir()) == ["beam.toml", "beam_model.py"]


BRACED = '''\
"""A cantilever with two braces, their end masses tagged with them (and a variant with unnamed braces)."""
from frfdd.fe import Material, Model, Section


def frame(named=True):
    steel = Material(E=210e9, rho=7850.0, nu=0.3)
    bar = Section.rectangle(0.02, 0.01)
    model = Model("braced")
    for i in range(5):
        model.add_node(i, (0.25 * i, 0.0, 0.0))
    for i in range(4):
        tags = ("braces",) if i in (1, 3) else ("girder",)
        model.add_beam(i, i + 1, steel, bar, name=f"S1F0B{i}" if named or i not in (1, 3) else "", tags=tags)
    for node in (2, 4):
        model.add_mass(node, 0.1, tags=("braces",))  # unnamed, no stiffness: no case of its own
    model.fix(0)
    return model
'''

BRACED_SPEC = SPEC.replace("beam_model.py:frame", "braced.py:frame").replace(
    'inputs = ["8:uy"]', 'inputs = ["4:uy"]').replace('outputs = ["4:uy", "8:uy"]', 'outputs = ["2:uy", "4:uy"]').replace(
    "arguments = { n_elements = 8 }", "arguments = { named = true }").replace(
    'targets = ["E3", "middle"]\npairs = [["E5", "E6", "E7"]]',
    'targets = ["girder"]\neach = ["braces"]\ncombinations = [["S1F0B1", "S1F0B3"], ["S1F0B0", "S1F0B2", "braces"]]')


def test_each_and_combinations_of_a_python_model(tmp_path):
    """``each`` labels the braces' cases by their names (their point masses get none); combinations
    are one case per group; unnamed braces and unknown targets are refused, naming the key."""
    (tmp_path / "braced.py").write_text(BRACED)
    (tmp_path / "braced.toml").write_text(BRACED_SPEC)
    spec, _, _ = load_spec(tmp_path / "braced.toml")
    assert [(c.label, c.category) for c in spec.cases] == [
        ("undamaged", "undamaged"), ("girder@0.2", "80%"), ("S1F0B1@0.2", "80%"), ("S1F0B3@0.2", "80%"),
        ("girder@0.6", "40%"), ("S1F0B1@0.6", "40%"), ("S1F0B3@0.6", "40%"),
        ("S1F0B1+S1F0B3@0.2", "combination 80%"), ("S1F0B0+S1F0B2+braces@0.2", "combination 80%"),
        ("S1F0B1+S1F0B3@0.6", "combination 40%"), ("S1F0B0+S1F0B2+braces@0.6", "combination 40%")]
    unnamed = BRACED_SPEC.replace("named = true", "named = false").replace('"S1F0B1", "S1F0B3"', '"S1F0B0", "S1F0B2"')
    refusals = [(unnamed, ["[scenarios] each: 2 element(s) of the tag 'braces' have no name (element ids 1, 3)",
                  "so their cases cannot be labelled"]),
                (BRACED_SPEC.replace('each = ["braces"]', 'each = ["brace"]'),
                 ["scenario target 'brace' is neither an element name nor a tag of the model (element names: S1F0B0, ",
                  "tags: braces, girder", "it is given in each"]),
                (BRACED_SPEC.replace('targets = ["girder"]', 'targets = ["S1F0B1"]'),
                 ["cases repeat: 'S1F0B1@0.2' (from targets and each 'braces'); 'S1F0B1@0.6' (from targets and each"])]
    for text, fragments in refusals:
        assert text != BRACED_SPEC
        (tmp_path / "bad.toml").write_text(text)
        with pytest.raises(SpecError) as refused:
            load_spec(tmp_path / "bad.toml")
        assert all(f in str(refused.value) for f in fragments), str(refused.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "braced.py", "braced.toml"]
