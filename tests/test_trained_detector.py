"""A trained detector: one Python call from a catalogue, a plain .npz file, the same predictions after loading,
and `frfdd detect --detector` with class probabilities and the verdict."""

from __future__ import annotations

import numpy as np
import pytest

from frfdd.catalogue import Catalogue
from frfdd.cli import main
from frfdd.detect import TrainedDetector, train_detector
from frfdd.dynamics import FRF
from frfdd.errors import DetectorFileError, FrfddError
from frfdd.io import write_uff
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from test_io import fte_catalogue_toml


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("detector")
    spec = folder / "cat.toml"
    spec.write_text(fte_catalogue_toml().replace("n = 400", "n = 80").replace('output = "fte.h5"', 'output = "cat.h5"'))
    assert main(["catalogue", "build", str(spec)]) == 0
    catalogue = Catalogue.open(folder / "cat.h5")
    detector = train_detector(catalogue, n_per_case=8, n_healthy=120, n_components=30, seed=3)
    return folder, catalogue, detector


def _measured(label: str, seed: int):
    rig = VirtualRig(RigSettings(n_lines=80, base=None, reassembly_std=0.0, scatter_std=0.0, as_built=fte.INITIAL,
                                 damping_std=0.0))  # the variability the FRF variants cover: modulus and noise
    return rig.measure(next(s for s in fte.damage_states() if s.label == label), 1, seed=seed)[0]


def test_saved_detector_round_trips_with_the_same_predictions(built, tmp_path):
    folder, catalogue, detector = built
    path = detector.save(tmp_path / "det.npz")
    with np.load(path, allow_pickle=False) as archive:  # plain arrays: no pickle needed to read it
        assert str(archive["format"]) == "frfdd-detector" and int(archive["version"]) == 2
    loaded = TrainedDetector.load(path)
    data = np.asarray(catalogue.load())
    sets = np.stack([_measured(label, 7 + k).frf.data for k, label in enumerate(["undamaged", "D4F2", "D3F1-50"])])
    for X in (data, sets):
        assert loaded.predict(X) == detector.predict(X)
        np.testing.assert_array_equal(loaded.predict_proba(X), detector.predict_proba(X))
    assert loaded.classes == detector.classes and loaded.pairs == detector.pairs
    assert loaded.novelty_threshold == detector.novelty_threshold
    assert loaded.predict(data) == list(catalogue.labels)  # every noise-free case is its own class
    # rig sets (its reduced model and noise): the right class; the catalogue's own FRFs: not novel either
    verdicts = loaded.verdicts(sets)
    assert [v.label for v in verdicts] == ["undamaged", "D4F2", "D3F1-50"] and verdicts[0].state == "healthy"
    own = loaded.verdicts(data[[catalogue.labels.index("D4F2"), catalogue.labels.index("D3F1-50")]])
    assert [(v.label, v.state) for v in own] == [("D4F2", "damaged"), ("D3F1-50", "damaged")]
    assert all(len(v.probabilities) == 3 and v.probabilities[0][0] == v.label for v in verdicts)


def test_a_structure_unlike_every_case_is_not_in_the_catalogue(built):
    _, catalogue, detector = built
    far = np.asarray(catalogue.load())[:1] * np.linspace(0.2, 5.0, 80)[None, :, None, None]  # no case looks like it
    assert detector.verdicts(far)[0].state == "damaged, not in the catalogue"


def test_detect_with_a_detector_file_prints_the_verdict(built, tmp_path, capsys):
    folder, _, _ = built
    assert main(["catalogue", "train-detector", str(folder / "cat.h5"), "-o", str(tmp_path / "d.npz"),
                 "--per-case", "6", "--seed", "1"]) == 0
    catalogue = Catalogue.open(folder / "cat.h5")
    case = FRF(catalogue.freqs, np.asarray(catalogue.load())[catalogue.labels.index("D4F2")], catalogue.outputs,
               catalogue.inputs, "accelerance")
    run = tmp_path / "run"
    run.mkdir()
    for k, column in enumerate(fte.INPUTS):
        write_uff(case.select(inputs=[column]), run / f"input{k + 1}.uff", binary=bool(k))
    capsys.readouterr()
    assert main(["detect", "--detector", str(tmp_path / "d.npz"), "--measured", str(run), "--top", "2"]) == 0
    out = capsys.readouterr().out
    assert "verdict: damaged — D4F2" in out and "16 FRFs × 80 lines, 113 classes" in out
    assert main(["detect", "--detector", str(tmp_path / "missing.npz"), "--measured", str(run)]) == 2
    assert "no such detector file" in capsys.readouterr().err


def test_bad_files_and_inputs_are_refused(built, tmp_path):
    _, catalogue, detector = built
    (tmp_path / "not.npz").write_bytes(b"not a zip")
    with pytest.raises(DetectorFileError, match="not a detector file"):
        TrainedDetector.load(tmp_path / "not.npz")
    np.savez(tmp_path / "other.npz", format=np.array("something else"), version=np.array(1))
    with pytest.raises(DetectorFileError, match="format"):
        TrainedDetector.load(tmp_path / "other.npz")
    with pytest.raises(FrfddError, match="n_freq, n_out, n_in"):
        detector.predict(np.ones((2, 79, 8, 2), complex))
    with pytest.raises(FrfddError, match="frfs"):
        train_detector(catalogue, frfs="some")
    with pytest.raises(FrfddError, match="n_per_case"):
        train_detector(catalogue, n_per_case=1)
