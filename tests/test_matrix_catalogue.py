"""Catalogues of a user's own structure from a TOML specification (``structure = "matrices"``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import frfdd as fd
from frfdd.catalogue import Baseline, Catalogue, TaggedModelCatalogue, load_spec
from frfdd.catalogue.spec import SpecError
from frfdd.cli import main
from frfdd.io import save_matrices
from frfdd.io.matrices import matrix_model_from_fe
from frfdd.io.matrix_catalogue import scenario_cases
from frfdd.structures import beams

SPEC = """\
[catalogue]
structure = "matrices"
model = "beam.npz"
inputs = ["8:uy"]
outputs = ["4:uy", "8:uy"]
quantity = "receptance"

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


def tagged_beam():
    model = beams.cantilever(n_elements=8)
    for eid in (2, 3):
        object.__setattr__(model.elements[eid], "tags", frozenset({"beam", "middle"}))
    return model


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    save_matrices(matrix_model_from_fe(tagged_beam()), tmp_path / "beam.npz")
    (tmp_path / "beam.toml").write_text(SPEC)
    return tmp_path


def test_a_catalogue_of_your_own_structure_builds_from_the_command_line(folder, capsys):
    """The CLI build of a saved FE model equals a direct re-solve of the FE model, case by case."""
    assert main(["catalogue", "build", str(folder / "beam.toml"), "--n-jobs", "auto"]) == 0
    out = capsys.readouterr().out
    assert "11 cases" in out  # undamaged + 2 levels × (2 targets + 3 pairs)
    assert "workers chosen: 1 worker: 3 cases" in out  # 8 timed in the first batch
    built = Catalogue.open(folder / "beam.h5")
    labels = [c.label for c in built.cases]
    assert labels[:3] == ["undamaged", "E3@0.2", "middle@0.2"] and "E5+E7@0.6" in labels
    assert built.cases[1].category == "80%" and built.attrs["quantity"] == "receptance"
    reference = TaggedModelCatalogue(tagged_beam(), built.cases)
    base = Baseline(reference.baseline(), built.freqs, ["8:uy"], ["4:uy", "8:uy"], fd.ModalDamping(0.02),
                    quantity="receptance")
    data = built.load()
    for k, case in enumerate(built.cases):
        slow = base.run(reference, case, "resolve").data
        assert np.abs(data[k] - slow).max() <= 1e-8 * np.abs(slow).max(), case.label


def test_scenario_levels_and_labels():
    cases = scenario_cases(["E1"], stiffness=[0.0], mass=[0.0])
    assert [c.label for c in cases] == ["undamaged", "E1"] and cases[1].category == "100%"
    assert cases[1].changes[0].mass == 0.0
    assert [c.category for c in scenario_cases(pairs=[["a", "b"]], stiffness=[0.5, 0.7], undamaged=False)] == \
        ["double 50%", "double 30%"]


MATRIX_CASES = [
    ("model-missing", ('model = "beam.npz"\n', ""), "[catalogue] model is missing"),
    ("model-not-there", ('model = "beam.npz"', 'model = "other.npz"'), "matrix file"),
    ("inputs-missing", ('inputs = ["8:uy"]\n', ""), "[catalogue] inputs is missing"),
    ("input-not-a-dof", ('inputs = ["8:uy"]', 'inputs = ["8:up"]'), "inputs = [\"8:up\"]"),
    ("output-not-in-model", ('outputs = ["4:uy", "8:uy"]', 'outputs = ["40:uy"]'), "are not DOFs of the model"),
    ("target-unknown", ('targets = ["E3", "middle"]', 'targets = ["E33"]'), "'E33' is neither an element name nor a tag"),
    ("targets-empty", ('targets = ["E3", "middle"]', "targets = []"), "must be a non-empty array of strings"),
    ("targets-repeat", ('targets = ["E3", "middle"]', 'targets = ["E3", "E3"]'), "item 2 (\"E3\") repeats"),
    ("pair-of-one", ('pairs = [["E5", "E6", "E7"]]', 'pairs = [["E5"]]'), "needs at least two targets"),
    ("factor-negative", ("stiffness = [0.2, 0.6]", "stiffness = [-0.2]"), "must be a finite number >= 0"),
    ("mass-length", ("stiffness = [0.2, 0.6]", "stiffness = [0.2, 0.6]\nmass = [1.0, 1.0, 1.0]"),
     "mass has 3 factors for 2 stiffness factors"),
    ("no-change-level", ("stiffness = [0.2, 0.6]", "stiffness = [1.0]"), "changes nothing"),
    ("nothing-to-change", ('targets = ["E3", "middle"]\npairs = [["E5", "E6", "E7"]]\n', ""), "needs targets or pairs"),
    ("lines-without-band", ("fmin = 2.0\n", ""), "[lines] fmin and fmax are needed"),
    ("parameters-are-truss-only", ("[damping]", "[parameters]\nE_L = 7e10\n\n[damping]"), "unknown section 'parameters'"),
    ("undamaged-not-bool", ("stiffness = [0.2, 0.6]", "stiffness = [0.2, 0.6]\nundamaged = 1"), "must be true or false"),
]


@pytest.mark.parametrize("old_new, fragment", [c[1:] for c in MATRIX_CASES], ids=[c[0] for c in MATRIX_CASES])
def test_malformed_matrix_spec_is_refused_before_anything_is_written(folder, old_new, fragment):
    old, new = old_new
    assert old in SPEC
    path = folder / "bad.toml"
    path.write_text(SPEC.replace(old, new))
    with pytest.raises(SpecError) as refused:
        load_spec(path)
    assert fragment in str(refused.value) and str(path) in str(refused.value)
    assert sorted(p.name for p in folder.iterdir()) == ["bad.toml", "beam.npz", "beam.toml"]


def test_truss_specs_refuse_the_matrix_keys(tmp_path):
    text = '[catalogue]\nstructure = "fte"\n\n[scenarios]\ntargets = ["D1F0"]\n'
    (tmp_path / "a.toml").write_text(text)
    with pytest.raises(SpecError, match="unknown section 'scenarios'"):
        load_spec(tmp_path / "a.toml")
    (tmp_path / "b.toml").write_text('[catalogue]\nstructure = "fte"\nmodel = "x.npz"\n')
    with pytest.raises(SpecError, match="model is for structure = 'matrices'"):
        load_spec(tmp_path / "b.toml")
    (tmp_path / "c.toml").write_text('[catalogue]\nstructure = "fte"\ninputs = ["1:ux"]\n')
    with pytest.raises(SpecError, match="are not truss inputs"):
        load_spec(tmp_path / "c.toml")


def test_detect_from_raw_time_histories_ranks_the_true_case_first(folder, capsys):
    """Periodic random forces through the exact FRFs of a damaged case, written as UFF time files:
    ``frfdd detect --measured-time`` estimates H1 on the catalogue's lines and ranks that case first."""
    from frfdd.io import TimeHistories, write_uff_time

    (folder / "beam.toml").write_text(SPEC.replace("fmin = 2.0", "fmin = 5.0"))
    assert main(["catalogue", "build", str(folder / "beam.toml")]) == 0
    built = Catalogue.open(folder / "beam.h5")
    # FFT lines of the test coincide with the catalogue's 60 lines (5–300 Hz in steps of 5 Hz)
    step = float(built.freqs[1] - built.freqs[0])
    nperseg = 256
    fs = step * nperseg
    true = next(c for c in built.cases if c.label == "middle@0.6")
    reference = TaggedModelCatalogue(tagged_beam(), built.cases)
    lines = np.fft.rfftfreq(nperseg, 1 / fs)[1:]
    base = Baseline(reference.baseline(), lines, ["8:uy"], ["4:uy", "8:uy"], fd.ModalDamping(0.02), quantity="receptance")
    H = base.resolve(reference.case_system(true))  # (n_lines, 2, 1) receptance at every FFT line but 0 Hz
    rng = np.random.default_rng(4)
    periods = 12
    spectrum = np.zeros(nperseg // 2 + 1, complex)
    spectrum[1:] = np.exp(2j * np.pi * rng.random(lines.size))
    force = np.tile(np.fft.irfft(spectrum, nperseg), periods)
    response = np.stack([np.tile(np.fft.irfft(np.concatenate([[0], H[:, o, 0]]) * spectrum, nperseg), periods)
                         for o in range(2)], axis=1)
    start = lines.searchsorted(built.freqs[0] - 1e-9)
    assert np.allclose(lines[start:start + built.freqs.size], built.freqs)
    histories = TimeHistories(force[:, None], response, fs, inputs=["8:uy"], outputs=["4:uy", "8:uy"],
                              quantity="receptance")
    (folder / "run").mkdir()
    write_uff_time(histories, folder / "run" / "test.uff", binary=True)
    capsys.readouterr()
    assert main(["detect", "--catalogue", str(folder / "beam.h5"), "--measured-time", str(folder / "run"),
                 "--nperseg", str(nperseg), "--window", "boxcar", "--overlap", "0", "--top", "3"]) == 0
    out = capsys.readouterr().out
    assert "H1 from 1 force(s) and 2 response(s)" in out and "12 averages" in out
    first = next(line for line in out.splitlines() if line.strip().startswith("1 "))
    assert "middle@0.6" in first
    for extra, message in (([], "--measured-time needs --nperseg"),
                           (["--nperseg", "64"], "is coarser than the catalogue's line spacing 5 Hz; use --nperseg 256 or more")):
        with pytest.raises(SystemExit) as refused:
            main(["detect", "--catalogue", str(folder / "beam.h5"), "--measured-time", str(folder / "run"), *extra])
        assert refused.value.code == 2 and message in capsys.readouterr().err


# ------------------------------------------------ each (a tag expanded to its elements) and combinations
EACH_SPEC = SPEC.replace('targets = ["E3", "middle"]\npairs = [["E5", "E6", "E7"]]\nstiffness = [0.2, 0.6]',
                         'each = ["middle", "E6"]\ncombinations = [["E1", "E5"], ["E0", "beam"]]\nstiffness = [0.5]')


def braced_beam():
    """The tagged beam with a point mass at the tip also tagged "middle" (it has no stiffness)."""
    model = tagged_beam()
    model.add_mass(8, 0.05, tags=("middle", "masses"))
    return model


@pytest.fixture()
def braced(tmp_path: Path) -> Path:
    save_matrices(matrix_model_from_fe(braced_beam()), tmp_path / "beam.npz")
    return tmp_path


def _spec_labels(folder: Path, text: str) -> list[tuple[str, str]]:
    (folder / "each.toml").write_text(text)
    spec, _, _ = load_spec(folder / "each.toml")
    return [(c.label, c.category) for c in spec.cases]


def test_each_expands_a_tag_to_its_elements_and_combinations_change_groups_together(braced):
    """``each`` gives one case per element with stiffness (the tagged point mass E8 gets none), in the
    model's order; ``combinations`` one case per listed group; with several levels the labels get ``@s``."""
    assert EACH_SPEC != SPEC
    assert _spec_labels(braced, EACH_SPEC) == [
        ("undamaged", "undamaged"), ("E2", "50%"), ("E3", "50%"), ("E6", "50%"),
        ("E1+E5", "combination"), ("E0+beam", "combination")]
    two_levels = EACH_SPEC.replace("stiffness = [0.5]", "stiffness = [0.0, 0.5]\nundamaged = false")
    assert _spec_labels(braced, two_levels) == [
        ("E2@0", "100%"), ("E3@0", "100%"), ("E6@0", "100%"), ("E2@0.5", "50%"), ("E3@0.5", "50%"),
        ("E6@0.5", "50%"), ("E1+E5@0", "combination 100%"), ("E0+beam@0", "combination 100%"),
        ("E1+E5@0.5", "combination 50%"), ("E0+beam@0.5", "combination 50%")]
    only_combinations = EACH_SPEC.replace('each = ["middle", "E6"]\n', "")
    assert [label for label, _ in _spec_labels(braced, only_combinations)] == ["undamaged", "E1+E5", "E0+beam"]


def test_an_each_case_changes_the_element_alone_and_a_combination_all_of_its_members(braced):
    (braced / "each.toml").write_text(EACH_SPEC)
    spec, _, _ = load_spec(braced / "each.toml")
    by_label = {c.label: c for c in spec.cases}
    assert by_label["E3"].changes == (fd.catalogue.Change("E3", 0.5, 1.0),)
    assert [c.target for c in by_label["E0+beam"].changes] == ["E0", "beam"]
    changed = spec.model.case_elements(by_label["E1+E5"])
    assert sorted(changed) == [1, 5]


EACH_CASES = [
    ("each-unknown", ('each = ["middle", "E6"]', 'each = ["midle"]'),
     ["[scenarios] scenario target 'midle' is neither an element name nor a tag of the model (element names: E0, ",
      "tags: beam, masses, middle", "it is given in each"]),
    ("each-empty", ('each = ["middle", "E6"]', "each = []"), ["[scenarios] each = []: must be a non-empty array"]),
    ("each-only-masses", ('each = ["middle", "E6"]', 'each = ["masses"]'),
     ["[scenarios] each: the tag 'masses' has no element with stiffness"]),
    ("combination-of-one", ('combinations = [["E1", "E5"], ["E0", "beam"]]', 'combinations = [["E1", "E5"], ["E1"]]'),
     ['[scenarios] combinations = [["E1", "E5"], ["E1"]]: combination 2 (["E1"]) needs at least two targets']),
    ("combination-repeats-a-name", ('combinations = [["E1", "E5"], ["E0", "beam"]]', 'combinations = [["E1", "E1"]]'),
     ['[scenarios] combinations = [["E1", "E1"]]: combination 1: item 2 ("E1") repeats']),
    ("combination-unknown", ('combinations = [["E1", "E5"], ["E0", "beam"]]', 'combinations = [["E1", "E55"]]'),
     ["scenario target 'E55' is neither", "it is given in combinations, combination 1"]),
    ("pair-unknown", ('each = ["middle", "E6"]', 'pairs = [["E1", "E2"], ["E3", "E44"]]'),
     ["scenario target 'E44' is neither", "it is given in pairs, group 2"]),
    ("several-unknown", ('each = ["middle", "E6"]', 'targets = ["E33"]\neach = ["girder"]'),
     ["[scenarios] scenario targets 'E33' (in targets), 'girder' (in each) are neither element names nor tags"]),
    ("target-and-each", ('each = ["middle", "E6"]', 'targets = ["E3"]\neach = ["middle"]'),
     ["[scenarios] cases repeat: 'E3' (from targets and each 'middle')"]),
    ("overlapping-tags", ('each = ["middle", "E6"]', 'each = ["middle", "beam"]'),
     ["[scenarios] cases repeat: 'E2' (from each 'middle' and each 'beam'); "
      "'E3' (from each 'middle' and each 'beam')"]),
    ("pair-and-combination", ('each = ["middle", "E6"]', 'pairs = [["E1", "E5", "E6"]]'),
     ["[scenarios] cases repeat: 'E1+E5' (from pairs, group 1 and combinations, combination 1)"]),
    ("nothing-to-change", ('each = ["middle", "E6"]\ncombinations = [["E1", "E5"], ["E0", "beam"]]\n', ""),
     ["[scenarios] needs targets or pairs (or each, or combinations)"]),
]


@pytest.mark.parametrize("old_new, fragments", [c[1:] for c in EACH_CASES], ids=[c[0] for c in EACH_CASES])
def test_malformed_each_and_combinations_are_refused(braced, old_new, fragments):
    old, new = old_new
    assert old in EACH_SPEC
    path = braced / "bad.toml"
    path.write_text(EACH_SPEC.replace(old, new))
    with pytest.raises(SpecError) as refused:
        load_spec(path)
    for fragment in fragments:
        assert fragment in str(refused.value)
    assert sorted(p.name for p in braced.iterdir()) == ["bad.toml", "beam.npz"]


def _bar_model(unnamed: bool = False) -> fd.io.MatrixModel:
    """Springs B1, B2 tagged "braces" and a tip mass tagged "braces" (``unnamed``: B2 has no name)."""
    k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    parts = [("B1", ("braces",), ["1:ux", "2:ux"], k, np.zeros((2, 2))),
             ("" if unnamed else "B2", ("braces",), ["2:ux", "3:ux"], k, np.zeros((2, 2))),
             ("m3", ("braces",), ["3:ux"], np.zeros((1, 1)), np.ones((1, 1)))]
    return fd.io.MatrixModel(np.eye(3), np.eye(3), ["1:ux", "2:ux", "3:ux"], elements=parts)


def test_scenario_cases_expand_each_with_the_model_and_stay_backward_compatible():
    from frfdd.io.matrix_catalogue import expand_tags

    model = _bar_model()
    assert expand_tags(model, ["braces", "m3"]) == ("B1", "B2", "m3")  # a name stands for itself, mass or not
    cases = scenario_cases(["m3"], [["B1", "B2"]], stiffness=[0.5], mass=[0.9], each=["braces"],
                           combinations=[["B1", "m3"]], model=model)
    assert [(c.label, c.category) for c in cases] == [
        ("undamaged", "undamaged"), ("m3", "50%"), ("B1", "50%"), ("B2", "50%"), ("B1+B2", "double"),
        ("B1+m3", "combination")]
    assert cases[-1].changes[1].mass == 0.9
    assert [c.label for c in scenario_cases(["E1"], [["E1", "E2"]], [0.5], None, False)] == ["E1", "E1+E2"]


def test_scenario_cases_refuse_each_without_a_model_unnamed_elements_and_short_combinations():
    with pytest.raises(SpecError, match=r"\[scenarios\] each = \['braces'\] needs the model"):
        scenario_cases(each=["braces"])
    with pytest.raises(SpecError, match=r"each: 1 element\(s\) of the tag 'braces' have no name \(element ids 1\)"):
        scenario_cases(each=["braces"], model=_bar_model(unnamed=True))
    with pytest.raises(SpecError, match=r"combination 2 \(\['B2'\]\) needs at least two distinct targets"):
        scenario_cases(combinations=[("B1", "B2"), ("B2",)])
    with pytest.raises(SpecError, match=r"target 'B9' is neither .* \(element names: B1, B2, m3; tags: braces\); "
                                        r"it is given in targets"):
        scenario_cases(["B9"], model=_bar_model())
