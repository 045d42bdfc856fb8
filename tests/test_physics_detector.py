"""The detector recipe on a structure that is not the truss: physics variants → a sealed baseline-checked detector
with a severity reading, from Python, the TOML spec and the CLI.

The test structure is the braced frame of ``tests/test_variants.py`` (frfdd.fe); its "measured" sets are
variants drawn by the engine with other seeds, so these tests check the recipe's plumbing and contracts
(the verdicts, the change test's calibration, the file). The accuracy on data from an independent FE code
is the benchmark ``scripts/bench_frame.py``.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from frfdd.catalogue import Case, Change, TaggedModelCatalogue
from frfdd.cli import main
from frfdd.detect import TrainedDetector
from frfdd.detect.calibration import indistinguishable_groups
from frfdd.detect.recipe import case_levels, train_physics_detector
from frfdd.dynamics import FRF, ModalDamping
from frfdd.errors import DetectorFileError
from frfdd.io import save_matrices, write_uff
from frfdd.io.matrices import matrix_model_from_fe
from frfdd.variants import UNDAMAGED_CASE, Remeasure, Scatter, Variability, VariantEngine
from test_variants import braced_frame

LINES = np.linspace(2.0, 60.0, 80)
OUTPUTS = ["21:ux", "21:uy", "23:ux", "23:uy", "11:ux", "13:uy"]
INPUTS = ["21:ux", "23:uy"]
VARIABILITY = Variability((Scatter("brace", 0.05, per_element=True),), boundary="base", boundary_range=(0.5, 2.0),
                          modulus_std=0.003, damping_std=0.1, noise=0.01)
BRACES = ["S1F0a", "S1F0b", "S1F1a", "S1F1b", "S2F0a", "S2F0b", "S2F1a", "S2F1b"]


def _cases() -> list[Case]:
    cases = [UNDAMAGED_CASE]
    for s, category in ((0.0, "100%"), (0.5, "50%")):
        cases += [Case(f"{b}@{s:g}", category, (Change(b, s, 1.0),)) for b in BRACES]
    return cases


@pytest.fixture(scope="module")
def trained():
    catalogue = TaggedModelCatalogue(braced_frame(), _cases())
    engine = VariantEngine(catalogue, VARIABILITY, ModalDamping(0.02), LINES, OUTPUTS, INPUTS)
    detector = train_physics_detector(engine, catalogue.cases, n_per_case=12, n_healthy=60, n_pairs=150,
                                      n_held_out=4, ladder_losses=(0.25, 0.75), ladder_variants=6, n_components=20,
                                      false_alarm=0.05, seed=5)
    return catalogue, engine, detector


def test_the_recipe_makes_every_kind_and_the_levels_become_ladders(trained):
    catalogue, _, detector = trained
    assert detector.kinds == ("healthy-first", "baseline-checked", "change-reader", "severity")
    assert sorted(detector.severity.members) == sorted(BRACES) == sorted(detector.change_reader.severity.members)
    assert [str(c) for c in detector.change_reader.classifier.classes_] == detector.classes
    assert case_levels(catalogue, catalogue.cases)["S1F0a"] == [(0.5, "S1F0a@0.5"), (1.0, "S1F0a@0")]
    assert detector.temperature > 0 and detector.training["variability"]["groups"][0]["target"] == "brace"
    assert detector.groups == indistinguishable_groups(detector.classifier, exclude=["undamaged"])
    assert detector.change_reader.groups == indistinguishable_groups(detector.change_reader.classifier,
                                                                     exclude=["undamaged"])


def test_verdicts_against_a_baseline(trained):
    """One assembly measured twice is unchanged; a removed brace since the baseline is that brace (or its group),
    with a severity near 100 %; the change statistic is far beyond its threshold."""
    catalogue, engine, detector = trained
    rng = np.random.default_rng(11)
    assembly = engine.draw(1, rng)
    second = engine.draw(6, rng)
    for name in Remeasure().kept:
        second[name] = np.repeat(assembly[name], 6, axis=0)
    baseline = engine.measure(engine.noise_free(UNDAMAGED_CASE, assembly), rng)
    healthy = engine.measure(engine.noise_free(UNDAMAGED_CASE, second), rng)
    removed = engine.measure(engine.noise_free(catalogue.cases[5], second), rng)  # S2F0a removed
    unchanged = detector.verdicts(healthy, baseline)
    assert sum(v.state == "unchanged" for v in unchanged) >= 5
    assert all(0.0 < v.change[2] <= 1.0 and v.change[1] == detector.change_test.threshold_ for v in unchanged)
    for v in detector.verdicts(removed, baseline):
        assert v.state == "damaged" and "S2F0a@0" in v.group, v
        assert v.change[0] > 10 * v.change[1] and v.change[2] <= 2 / (detector.change_test.n_held_out_ + 1)
        assert v.member in v.group[0] or any(v.member in g for g in v.group)
        assert 0.6 < v.severity[0] <= 1.0 and v.severity[1] <= v.severity[0] <= v.severity[2]
        assert abs(sum(p for _, p in v.probabilities) - 1.0) < 0.2  # the top three carry most of the mass
    assert detector.predict(removed, baseline)[0] == detector.verdicts(removed, baseline)[0].label


def test_the_file_round_trips_and_its_seal_refuses_every_tampered_entry(trained, tmp_path):
    _, engine, detector = trained
    path = detector.save(tmp_path / "det.npz")
    loaded = TrainedDetector.load(path)
    X = engine.variants(_cases()[3], 4, seed=99)
    b = engine.variants(UNDAMAGED_CASE, 1, seed=98)
    assert loaded.verdicts(X, b) == detector.verdicts(X, b) and loaded.verdicts(X) == detector.verdicts(X)
    with np.load(path, allow_pickle=False) as archive:
        entries = {k: archive[k] for k in archive.files}
    for name in sorted(entries):
        changed = dict(entries)
        value = entries[name]
        if name == "meta":
            meta = json.loads(str(value))
            meta["categories"]["S1F0a@0"] = "50%"
            changed[name] = np.array(json.dumps(meta))
        elif value.dtype.kind in "fc":
            flat = value.copy().ravel()
            flat[0] = flat[0] * 1.0001 + 1e-9
            changed[name] = flat.reshape(value.shape)
        elif value.dtype.kind in "iu":
            changed[name] = value + 1
        else:
            changed[name] = np.array(str(value) + "x") if value.ndim == 0 else value[::-1].copy()
        np.savez(tmp_path / "bad.npz", **changed)
        with pytest.raises(DetectorFileError) as error:
            TrainedDetector.load(tmp_path / "bad.npz")
        if name not in ("format", "version", "manifest", "seal"):
            assert name in str(error.value) or "manifest" in str(error.value), (name, str(error.value))
    removed = {k: v for k, v in entries.items() if k != "change.scale_"}
    np.savez(tmp_path / "short.npz", **removed)
    with pytest.raises(DetectorFileError, match="missing: change.scale_"):
        TrainedDetector.load(tmp_path / "short.npz")
    (tmp_path / "cut.npz").write_bytes(path.read_bytes()[:2000])
    with pytest.raises(DetectorFileError, match="not a detector file"):
        TrainedDetector.load(tmp_path / "cut.npz")
    np.savez(tmp_path / "v1.npz", format=np.array("frfdd-detector"), version=np.array(1))
    with pytest.raises(DetectorFileError, match="retrain"):
        TrainedDetector.load(tmp_path / "v1.npz")


def _write_set(folder, data) -> None:
    folder.mkdir()
    write_uff(FRF(LINES, data, OUTPUTS, INPUTS, "accelerance"), folder / "set.uff", binary=True)


def test_the_cli_trains_from_the_toml_and_detects_many_sets_against_a_baseline(tmp_path, capsys):
    model = braced_frame()
    save_matrices(matrix_model_from_fe(model), tmp_path / "frame.npz")
    (tmp_path / "frame.toml").write_text(f"""
[catalogue]
structure = "matrices"
model = "frame.npz"
inputs = {json.dumps(INPUTS)}
outputs = {json.dumps(OUTPUTS)}

[scenarios]
each = ["brace"]
stiffness = [0.0, 0.5]
mass = [1.0]

[damping]
zeta = 0.02

[lines]
n = {LINES.size}
fmin = {LINES[0]}
fmax = {LINES[-1]}

[variability]
boundary = "base"
boundary_range = [0.5, 2.0]
modulus_std = 0.003
damping_std = 0.1
false_alarm = 0.05

[[variability.groups]]
target = "brace"
std = 0.05
per_element = true
""")
    assert main(["catalogue", "train-detector", str(tmp_path / "frame.toml"), "-o", str(tmp_path / "d.npz"),
                 "--per-case", "8", "--healthy", "40", "--pairs", "120", "--seed", "2"]) == 0
    assert "baseline-checked, change-reader, severity" in capsys.readouterr().out
    detector = TrainedDetector.load(tmp_path / "d.npz")
    engine = VariantEngine(TaggedModelCatalogue(model, _cases()), VARIABILITY, ModalDamping(0.02), LINES, OUTPUTS,
                           INPUTS)
    rng = np.random.default_rng(4)
    assembly = engine.draw(1, rng)
    _write_set(tmp_path / "baseline", engine.measure(engine.noise_free(UNDAMAGED_CASE, assembly), rng)[0])
    again = engine.draw(1, rng)
    again["factors"], again["boundary"] = assembly["factors"], assembly["boundary"]
    (tmp_path / "sets").mkdir()
    _write_set(tmp_path / "sets" / "a-healthy", engine.measure(engine.noise_free(UNDAMAGED_CASE, again), rng)[0])
    _write_set(tmp_path / "sets" / "b-removed", engine.measure(engine.noise_free(_cases()[2], again), rng)[0])
    capsys.readouterr()
    assert main(["detect", "--detector", str(tmp_path / "d.npz"), "--baseline", str(tmp_path / "baseline"),
                 "--batch", str(tmp_path / "sets"), "--csv", str(tmp_path / "v.csv")]) == 0
    out = capsys.readouterr().out
    assert "set a-healthy: verdict: unchanged" in out and "set b-removed: verdict: damaged" in out
    rows = list(csv.DictReader(open(tmp_path / "v.csv")))
    assert [r["state"] for r in rows] == ["unchanged", "damaged"] and "S1F0b@0" in rows[1]["group"]
    assert float(rows[1]["change statistic"]) > float(rows[1]["change threshold"])
    assert detector.verdicts(np.zeros((0, LINES.size, 6, 2)) + 1.0) == []
    # refusals: a folder as --csv, --baseline with the curve fit, a missing detector
    with pytest.raises(SystemExit) as refused:
        main(["detect", "--detector", str(tmp_path / "d.npz"), "--batch", str(tmp_path / "sets"), "--csv", str(tmp_path)])
    assert refused.value.code == 2 and "is a folder" in capsys.readouterr().err
    assert main(["detect", "--detector", str(tmp_path / "nope.npz"), "--measured", str(tmp_path / "baseline")]) == 2
    assert "no such detector file" in capsys.readouterr().err
