"""The truss studies as a compute step and a report: the compute functions write nothing, a
result's report is what the ``run_*_study`` wrapper writes, and the detection pieces
(``train_detectors``, ``run_test_sets``) can be called on their own."""

import json
import time

import numpy as np
import pytest

from frfdd.catalogue import Catalogue
from frfdd.dynamics import ModalDamping
from frfdd.errors import OptionError
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from frfdd.studies import fte_detect_report, fte_update_report
from frfdd.studies.fte_detect import (
    DetectionSettings,
    DetectionStudyResult,
    compute_detection,
    run_test_sets,
)
from frfdd.studies.fte_detect_report import run_detection_study, write_detection_report
from frfdd.studies.fte_update import (
    UpdateStudyResult,
    UpdateStudySettings,
    compute_update,
)
from frfdd.studies.fte_update_report import run_update_study, write_update_report

@pytest.fixture(scope="module")
def detection(tmp_path_factory):
    """A small detection study (1 set per configuration, 1 realisation) computed in an empty folder."""
    folder = tmp_path_factory.mktemp("compute")
    rig = RigSettings()
    baseline = VirtualRig(rig).measure(fte.UNDAMAGED, 1, seed=1)[0]
    settings = DetectionSettings(sets_per_configuration=1, realisations=1, training_per_case=2, training_healthy=20,
                                 false_alarm=0.1, training="frf", n_jobs=1)
    lines = []
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(folder)
        result = compute_detection(rig, fte.INITIAL, ModalDamping(0.01), baseline, settings, progress=lines.append)
    return result, folder, baseline, lines


def test_compute_detection_writes_nothing(detection):
    result, folder, _, lines = detection
    assert isinstance(result, DetectionStudyResult)
    assert list(folder.iterdir()) == []
    assert result.trained.catalogue.path is None and result.trained.calibration is None
    assert [d.name for d in result.tests.draws] == ["default", "R1"]
    assert list(result.tests.evaluations[0]) == list(result.trained.detectors)
    assert result.trained.catalogue.data.shape == (113, 400, 8, 2)
    assert [line.split("]")[0] for line in lines if line.startswith("[")] == [f"[detect {i}/4" for i in range(1, 5)]
    assert any(line.startswith("  configurations 113/113 (") and line.endswith(" test sets/s)") for line in lines)


def test_the_report_of_a_result_is_what_the_wrapper_writes(detection, tmp_path, monkeypatch):
    result, _, baseline, _ = detection
    written = write_detection_report(tmp_path / "report", result)
    assert all(p.is_file() and p.parent == tmp_path / "report" for p in written.paths)
    summary_json = (tmp_path / "report" / "detection_summary.json").read_text()
    assert json.loads(summary_json) == json.loads(json.dumps(written.summary, default=float))
    # the catalogue the report writes holds the numbers computed in memory, bit for bit
    assert np.array_equal(Catalogue.open(tmp_path / "report" / "fte_catalogue.h5").load(), result.trained.catalogue.data)

    seen = {}

    def computed(*args, **kwargs):
        seen.update(kwargs)
        return result

    monkeypatch.setattr(fte_detect_report, "compute_detection", computed)
    summary = run_detection_study(tmp_path / "wrapper", RigSettings(), fte.INITIAL, ModalDamping(0.01), baseline,
                                  result.settings)
    assert seen["catalogue_dir"] == tmp_path / "wrapper"
    assert (tmp_path / "wrapper" / "detection_summary.json").read_text() == summary_json
    assert json.dumps(summary, default=float) == json.dumps(written.summary, default=float)
    names = sorted(p.name for p in (tmp_path / "report").iterdir() if p.suffix in (".csv", ".md", ".json"))
    assert names == sorted(p.name for p in (tmp_path / "wrapper").iterdir() if p.suffix in (".csv", ".md", ".json"))
    for name in names:
        assert (tmp_path / "report" / name).read_text() == (tmp_path / "wrapper" / name).read_text(), name


def test_the_test_sets_of_a_draw_do_not_depend_on_the_other_draws(detection):
    result, _, _, _ = detection
    trained, draws = result.trained, result.tests.draws
    alone = run_test_sets(trained, [draws[1]], 1)
    assert alone.predicted[0] == result.tests.predicted[1]
    assert alone.true == result.tests.true
    for name, evaluation in alone.evaluations[0].items():
        assert evaluation.counts() == result.tests.evaluations[1][name].counts()
    k = trained.labels.index("D3F1-50")
    assert alone.identified(0, k, "curve-fit, 16 FRFs") == result.tests.predicted[1]["curve-fit, 16 FRFs"][k:k + 1]
    with pytest.raises(OptionError, match="baseline_set"):  # the default draw's baseline is the caller's set
        run_test_sets(trained, [draws[0]], 1)
    with pytest.raises(OptionError, match="n_sets"):
        run_test_sets(trained, draws, 0)


def test_sets_measured_in_the_background_give_the_same_results_and_are_checked(detection):
    """A background worker measures configurations ahead (here within a budget of 5 of them); the rest are measured
    by the call; every label is the same as without it."""
    from frfdd.studies.fte_test_sets import BackgroundSets, measured_features

    result, _, _, _ = detection
    trained, draws = result.trained, result.tests.draws[1:]
    per_configuration = sum(measured_features([d.rig for d in draws], [d.test_seed for d in draws], 0, 1)[k].nbytes
                            for k in ("2 driving points", "16 FRFs"))
    background = BackgroundSets(draws, 1, budget_mb=5.5 * per_configuration / 2**20)
    assert background.limit == 5
    deadline = time.monotonic() + 120
    while background.measured < 5 and time.monotonic() < deadline:  # the worker reaches its budget, then stops
        time.sleep(0.05)
    time.sleep(0.3)
    assert background.measured == 5
    lines = []
    ahead = run_test_sets(trained, draws, 1, n_jobs=2, background=background, progress=lines.append)
    assert ahead.predicted[0] == result.tests.predicted[1]
    assert "  5/113 configurations measured in the background meanwhile" in lines
    with BackgroundSets(draws, 1, enabled=False) as idle:
        assert idle.limit == 0 and idle.stop() == {}
    with pytest.raises(OptionError, match="background"):
        run_test_sets(trained, draws, 1, background=BackgroundSets(draws, 2, enabled=False))
    for bad in [dict(draws=[]), dict(n_sets=0), dict(budget_mb=0.0), dict(budget_mb=float("nan"))]:
        with pytest.raises(OptionError):
            BackgroundSets(**{"draws": draws, "n_sets": 1, "enabled": False, **bad})


def test_compute_update_writes_nothing_and_its_report_is_the_wrappers(tmp_path, monkeypatch):
    work = tmp_path / "compute"
    work.mkdir()
    monkeypatch.chdir(work)
    result = compute_update(UpdateStudySettings(held_out=("D2F1",), max_iter=2))  # short: the contract, not the numbers
    assert isinstance(result, UpdateStudyResult) and list(work.iterdir()) == []
    assert result.first_identified_hz == result.identified[0].freq and list(result.costs) == ["initial", "non-AR", "AR"]
    assert list(result.costs["AR"]) == ["input1_used", "input2_held_out", "D2F1_held_out"]
    written = write_update_report(tmp_path / "report", result)
    assert all(p.is_file() and p.parent == tmp_path / "report" for p in written.paths)
    summary_json = (tmp_path / "report" / "update_summary.json").read_text()
    assert json.loads(summary_json) == json.loads(json.dumps(written.summary, default=float))

    monkeypatch.setattr(fte_update_report, "compute_update", lambda settings=None, progress=None: result)
    outcome = run_update_study(tmp_path / "wrapper", result.settings)
    assert (tmp_path / "wrapper" / "update_summary.json").read_text() == summary_json
    assert json.dumps(outcome.summary, default=float) == json.dumps(written.summary, default=float)
    assert outcome.ar_params == result.ar_params and outcome.measured is result.measured
    assert np.array_equal(outcome.ar_damping.zeta, result.ar_damping.zeta)
    names = sorted(p.name for p in (tmp_path / "report").iterdir() if p.suffix in (".csv", ".md", ".json"))
    assert names == sorted(p.name for p in (tmp_path / "wrapper").iterdir() if p.suffix in (".csv", ".md", ".json"))
    for name in names:
        assert (tmp_path / "report" / name).read_text() == (tmp_path / "wrapper" / name).read_text(), name
