"""Catalogues of the N-bay truss from a TOML specification (``structure = "nbay"``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import frfdd as fd
from frfdd.catalogue import Baseline, Catalogue, CatalogueSpec, build_catalogue, load_spec
from frfdd.catalogue.spec import SpecError
from frfdd.cli import main
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import FteCatalogue
from frfdd.structures.nbay_catalogue import select_states, sensors

SPEC = """\
[catalogue]
structure = "nbay"
output = "truss2.h5"
quantity = "accelerance"

[nbay]
n_bays = 2

[parameters]
E_L = 68e9

[damping]
zeta = [0.012, 0.010]
default = 0.01

[lines]
n = 40
fmin = 5.0
fmax = 200.0
"""


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    (tmp_path / "truss2.toml").write_text(SPEC)
    return tmp_path


def test_an_n_bay_catalogue_from_the_command_line_equals_the_python_one(folder, capsys):
    assert main(["catalogue", "build", str(folder / "truss2.toml")]) == 0
    assert "29 cases" in capsys.readouterr().out  # 1 + 4·2 + 4·2 + 6·2
    built = Catalogue.open(folder / "truss2.h5")
    inputs, outputs = sensors(2)
    assert list(built.inputs) == inputs and list(built.outputs) == outputs
    model = FteCatalogue(fte.INITIAL.with_values(E_L=68e9), n_bays=2)
    assert [c.label for c in built.cases] == [c.label for c in model.cases]
    spec = CatalogueSpec(model=model, freqs=np.linspace(5.0, 200.0, 40), inputs=inputs, outputs=outputs,
                         damping=fd.ModalDamping([0.012, 0.010], default=0.01), quantity="accelerance")
    report = build_catalogue(spec, folder / "python.h5", progress=None)
    assert report.n_failed == 0
    reference = Catalogue.open(folder / "python.h5")
    data, expected = built.load(), reference.load()
    assert np.allclose(built.freqs, reference.freqs, rtol=0, atol=0)
    for k, case in enumerate(built.cases):
        assert np.abs(data[k] - expected[k]).max() <= 1e-10 * np.abs(expected[k]).max(), case.label
    # and the fast path agrees with a re-solve of the rebuilt truss for a removed and a half-area case
    base = Baseline(model.baseline(), built.freqs, inputs, outputs, spec.damping, quantity="accelerance")
    for label in ("D2F1", "D1F3-50", "D1F0+D1F2"):
        k = built.labels.index(label)
        slow = base.run(model, built.cases[k], "resolve").data
        assert np.abs(data[k] - slow).max() <= 1e-8 * np.abs(slow).max(), label


def test_the_choice_of_states_and_sensors(folder):
    text = SPEC.replace("n_bays = 2", 'n_bays = 3\ncategories = ["100%", "double"]\nbays = [2]')
    text = text.replace('output = "truss2.h5"', 'outputs = ["31:ux", "12:uz"]')
    (folder / "some.toml").write_text(text)
    spec, output, _ = load_spec(folder / "some.toml")
    assert output.name == "some.h5"
    assert [c.label for c in spec.cases] == ["D2F0", "D2F1", "D2F2", "D2F3", "D2F0+D2F1", "D2F0+D2F2",
                                             "D2F0+D2F3", "D2F1+D2F2", "D2F1+D2F3", "D2F2+D2F3"]
    assert spec.model.n_bays == 3 and list(spec.outputs) == ["31:ux", "12:uz"] and list(spec.inputs) == ["31:ux", "32:uy"]
    assert sensors(8) == (list(fte.INPUTS), list(fte.OUTPUTS))
    assert sensors(1) == (["11:ux", "12:uy"], ["11:ux", "12:uy", "13:ux", "14:uy"])
    assert len(select_states(4)) == len(fte.damage_states(4)) == 1 + 14 * 4


NBAY_CASES = [
    ("n-bays-zero", ("n_bays = 2", "n_bays = 0"), "[nbay] n_bays = 0: must be an integer >= 1"),
    ("n-bays-float", ("n_bays = 2", "n_bays = 2.0"), "must be an integer >= 1, not a float"),
    ("n-bays-text", ("n_bays = 2", 'n_bays = "two"'), "must be an integer >= 1, not a string"),
    ("n-bays-missing", ("n_bays = 2", ""), "[nbay] n_bays is missing"),
    ("section-missing", ("[nbay]\nn_bays = 2\n", ""), "[nbay] n_bays is missing"),
    ("n-bays-typo", ("n_bays = 2", "nbays = 2"), "unknown key 'nbays' (did you mean 'n_bays'?)"),
    ("category-unknown", ("n_bays = 2", 'n_bays = 2\ncategories = ["75%"]'),
     "is not a category; valid categories: 'undamaged', '50%', '100%', 'double'"),
    ("categories-empty", ("n_bays = 2", "n_bays = 2\ncategories = []"),
     "must be a non-empty array of categories ('undamaged', '50%', '100%', 'double'), not an empty array"),
    ("category-repeats", ("n_bays = 2", 'n_bays = 2\ncategories = ["50%", "50%"]'), "item 2 (\"50%\") repeats"),
    ("bay-beyond", ("n_bays = 2", "n_bays = 2\nbays = [1, 3]"), "[3] are not bays of a 2-bay truss (valid: 1 … 2)"),
    ("bay-zero", ("n_bays = 2", "n_bays = 2\nbays = [0]"), "item 1 (0) must be an integer >= 1"),
    ("model-given", ('output = "truss2.h5"', 'output = "truss2.h5"\nmodel = "x.npz"'),
     "[catalogue] model is for structure = 'matrices' or 'python'"),
    ("output-not-a-dof", ('output = "truss2.h5"', 'output = "truss2.h5"\noutputs = ["81:ux"]'),
     "['81:ux'] are not DOFs of the 2-bay truss"),
    ("parameter-negative", ("E_L = 68e9", "E_L = -1.0"), "[parameters] E_L = -1.0: must be a finite number > 0"),
    ("scenarios-are-not-truss", ("[damping]", "[scenarios]\ntargets = [\"D1F0\"]\n\n[damping]"),
     "unknown section 'scenarios'"),
]


@pytest.mark.parametrize("old_new, fragment", [c[1:] for c in NBAY_CASES], ids=[c[0] for c in NBAY_CASES])
def test_malformed_nbay_spec_is_refused_before_anything_is_written(folder, old_new, fragment):
    old, new = old_new
    assert old in SPEC
    path = folder / "bad.toml"
    path.write_text(SPEC.replace(old, new))
    with pytest.raises(SpecError) as refused:
        load_spec(path)
    assert fragment in str(refused.value) and str(path) in str(refused.value)
    assert sorted(p.name for p in folder.iterdir()) == ["bad.toml", "truss2.toml"]


def test_the_cli_refuses_a_bad_n_bays_with_one_line(folder, capsys):
    (folder / "bad.toml").write_text(SPEC.replace("n_bays = 2", "n_bays = -3"))
    assert main(["catalogue", "build", str(folder / "bad.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "[nbay] n_bays = -3: must be an integer >= 1" in err
    assert not (folder / "truss2.h5").exists() and not list(folder.glob("*.partial"))
