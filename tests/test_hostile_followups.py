"""Follow-ups of issue 33 ("Nothing wrong gets through, part 2"): ``frfdd detect`` reports UFF records
outside the catalogue's FRFs, ``build_catalogue`` checks a Python caller's MatrixModel before any
file is made, and the seeds and training entry points check their counts before any work."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from frfdd.catalogue import Catalogue, CatalogueSpec, TaggedModelCatalogue, build_catalogue
from frfdd.cli import main
from frfdd.dynamics import ModalDamping
from frfdd.dynamics.response import FRF
from frfdd.errors import MatrixError, ModelError, OptionError
from frfdd.io import MatrixModel, write_uff
from frfdd.io.matrix_catalogue import scenario_cases

LABELS = ["1:ux", "2:ux", "3:ux"]


def _chain(scale: float = 1.0) -> MatrixModel:
    """Three DOFs: springs B1, B2 and a point mass m3 on ground springs (B1's K_e at ``scale`` × its share)."""
    k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    parts = [("B1", "braces", LABELS[:2], scale * k, np.zeros((2, 2))),
             ("B2", "braces", LABELS[1:], k, np.zeros((2, 2))),
             ("m3", "braces", LABELS[2:], np.zeros((1, 1)), np.ones((1, 1)))]
    K = np.eye(3) + np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    return MatrixModel(K, np.eye(3), LABELS, elements=parts, rest_K=np.eye(3), rest_M=np.diag([1.0, 1.0, 0.0]))


def _spec(model: MatrixModel) -> CatalogueSpec:
    return CatalogueSpec(TaggedModelCatalogue(model, scenario_cases(["B1"], model=model)), np.linspace(0.05, 0.5, 12),
                         LABELS[:2], LABELS, ModalDamping((0.02,), default=0.02), name="chain")


def test_detect_reports_records_whose_reference_is_not_in_the_catalogue_on_one_line(tmp_path, capsys):
    build_catalogue(_spec(_chain()), tmp_path / "cat.h5", progress=None)
    catalogue = Catalogue.open(tmp_path / "cat.h5")
    measured = catalogue.frf(1)
    (tmp_path / "set").mkdir()
    write_uff(measured, tmp_path / "set" / "a.uff", binary=True)
    other = FRF(measured.freqs, measured.data[:, :, :1], LABELS, ["9:ux"], measured.quantity)
    write_uff(other, tmp_path / "set" / "b.uff", binary=True)
    capsys.readouterr()
    assert main(["detect", "--catalogue", str(tmp_path / "cat.h5"), "--measured", str(tmp_path / "set")]) == 0
    out, err = capsys.readouterr()
    assert err.startswith("frfdd: warning: ") and err.count("\n") == 1
    assert "3 dataset 58 record(s) read but not used" in err and "not among the 6 FRFs expected" in err
    assert "6 FRFs × 12 lines against 2 cases" in out and out.splitlines()[2].split()[1] == "B1"


def test_a_python_callers_matrix_model_is_checked_before_any_file_is_made(tmp_path):
    with pytest.raises(MatrixError, match=r"the catalogue's MatrixModel .*element 'B1'.* whole difference"):
        build_catalogue(_spec(_chain(3.0)), tmp_path / "cat.h5", progress=None)
    assert list(tmp_path.iterdir()) == []


def test_seed_counts_are_checked_before_any_realisation(tmp_path):
    from frfdd.studies.z24 import run_z24_study
    from frfdd.studies.z24_seeds import run_seeds_study

    with pytest.raises(ModelError, match=r"n_seeds = -1: must be an integer >= 0"):
        run_seeds_study(n_seeds=-1)
    with pytest.raises(ModelError, match=r"n_seeds 1000000000: the seeds study needs .*use fewer seeds \(n_seeds\)"):
        run_seeds_study(n_seeds=10**9)
    with pytest.raises(ModelError, match=r"seeds = 2.5: must be an integer"):
        run_z24_study(tmp_path / "out", seeds=2.5)
    with pytest.raises(ModelError, match=r"the seeds study"):
        run_z24_study(tmp_path / "out", seeds=10**9)
    assert not (tmp_path / "out").exists()


def test_train_detector_checks_its_rows_against_the_memory_before_loading(monkeypatch):
    from frfdd.detect import train_detector

    def load():
        raise AssertionError("the catalogue was loaded before the memory check")

    catalogue = SimpleNamespace(outputs=LABELS, inputs=LABELS[:2], freqs=np.linspace(1.0, 10.0, 400),
                                failed=[False, False], labels=["undamaged", "B1"], load=load,
                                cases=[SimpleNamespace(label="undamaged", category="undamaged"),
                                       SimpleNamespace(label="B1", category="100%")])
    with pytest.raises(OptionError, match=r"training.*n_per_case"):
        train_detector(catalogue, n_per_case=10**9, n_healthy=10**9)


@pytest.mark.parametrize("study", ["fte", "fte-update", "fte-robustness", "fte-monitor", "z24"])
def test_a_study_refuses_an_output_folder_it_cannot_write_before_any_work(study, tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    for folder, message in (("/proc/frfdd-x", "cannot be written"), (str(tmp_path / "file"), "is a file")):
        with pytest.raises(SystemExit) as refused:
            main(["study", study, "-o", folder])
        err = capsys.readouterr().err
        assert refused.value.code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_a_huge_batch_size_is_not_refused_by_the_spec_a_batch_holds_at_most_every_case(tmp_path):
    from frfdd.catalogue import load_spec

    spec = Path(__file__).resolve().parent.parent / "catalogues" / "fte.toml"
    text = spec.read_text().replace("batch_size = 8", "batch_size = 1000000000")
    assert "batch_size = 1000000000" in text
    (tmp_path / "big.toml").write_text(text)
    _, _, options = load_spec(tmp_path / "big.toml")
    assert options["batch_size"] == 10**9


def test_a_misspelt_scenario_target_gets_a_did_you_mean_and_the_fe_converter_is_exported():
    import frfdd.io
    from frfdd.errors import SpecError
    from frfdd.io.matrix_catalogue import _example_model, check_targets

    with pytest.raises(SpecError, match=r"'brace' is neither .*; did you mean 'braces'\?"):
        check_targets(_example_model(), each=["brace"])
    assert frfdd.io.matrix_model_from_fe.__module__ == "frfdd.io.matrices"
