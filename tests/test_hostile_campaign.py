"""The hostile campaign (``scripts/hostile_campaign.py``, issue 33): a fast subset of its cases, each one clear,
and the robustness study's counts refused by a memory estimate before any work."""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from frfdd.cli import main
from frfdd.errors import DetectorFileError, FrfddError, MatrixError, ModelError

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


@pytest.fixture(scope="module")
def campaign():
    sys.path.insert(0, str(SCRIPTS))
    try:
        import hostile_campaign
    finally:
        sys.path.remove(str(SCRIPTS))
    return hostile_campaign


# ------------------------------------------------------------------ fte-robustness counts
def test_huge_robustness_set_counts_are_refused_at_once_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("FRFDD_MEMORY_LIMIT", raising=False)
    out = tmp_path / "robust"
    started = time.monotonic()
    assert main(["study", "fte-robustness", "-o", str(out), "--sets", str(10**9)]) == 2
    assert time.monotonic() - started < 10.0  # nothing was trained or drawn
    captured = capsys.readouterr()
    err = captured.err
    assert err.count("\n") == 1 and err.startswith("frfdd: robustness.sets_per_configuration = 1000000000: the "
                                                    "nuisance test needs ~"), err
    assert "10**9 sets × 113 configurations × 15 nuisance levels × 10 detectors" in err
    assert "use fewer sets (--sets, robustness.sets_per_configuration)" in err
    assert captured.out == "" and not out.exists()


def test_every_count_of_the_robustness_study_is_estimated_and_the_cap_applies(monkeypatch):
    from frfdd.studies.fte_robustness import RobustnessSettings, robustness_bytes

    monkeypatch.delenv("FRFDD_MEMORY_LIMIT", raising=False)
    for name, way in (("severity_sets", "use fewer severity sets"), ("ladder_variants", "use fewer ladder variants")):
        with pytest.raises(ModelError, match=rf"^robustness\.{name} = 1000000000: .* needs ~.*: {way} "
                                             rf"\(robustness\.{name}\)$"):
            RobustnessSettings(**{name: 10**9})
    settings = RobustnessSettings(sets_per_configuration=100, ladder_variants=400)  # a large run that fits
    assert len(robustness_bytes(settings)) == 3
    monkeypatch.setenv("FRFDD_MEMORY_LIMIT", "1MiB")  # the defaults' ladders hold more than a 1 MiB cap
    with pytest.raises(ModelError, match=r"robustness\.ladder_variants = 100: .*the cap FRFDD_MEMORY_LIMIT is 1\.0 MiB"):
        RobustnessSettings()
    with pytest.raises(FrfddError, match="robustness.sets_per_configuration = 0: must be an integer"):
        RobustnessSettings(sets_per_configuration=0)  # (the range check comes first)


# ------------------------------------------------------------------ what the campaign found, in files of this change
@pytest.fixture(scope="module")
def fixtures(campaign, tmp_path_factory) -> Path:
    """The campaign's small inputs: beam.npz and beam.toml, cat.h5 built from them, det.npz trained on it."""
    import hostile_cases

    folder = tmp_path_factory.mktemp("fixtures")
    hostile_cases.make_fixtures(folder, folder / "shared")
    return folder


def _arrays(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as data:
        return dict(data)


def test_matrix_files_with_arrays_read_and_not_used_or_of_the_wrong_kind_are_refused(fixtures, tmp_path):
    from frfdd.io import load_matrices

    arrays = _arrays(fixtures / "beam.npz")
    path = tmp_path / "beam.npz"
    labels = list(arrays["dofs"])
    for changed, message in (
            ({k: v for k, v in arrays.items() if k != "element_names"}, r"element arrays \(element_K_0, .*\) without "
                                                                       r"'element_names'"),
            ({**arrays, "element_K_9": np.eye(2)}, r"arrays element_K_9 belong to no element: 'element_names' holds 6"),
            ({**arrays, "K": arrays["K"].astype(str)}, r"array 'K' holds <U\d+ values, not numbers"),
            ({**arrays, "dofs": np.array([*labels[:-1], labels[0]])}, rf"'dofs': the DOF label {labels[0]} appears more "
                                                                      r"than once"),
            ({**arrays, "dofs": np.array(labels[:-1])}, rf"array 'dofs': {len(labels) - 1} DOF labels given for "
                                                        rf"matrices of size {len(labels)}"),
            ({**arrays, "element_names": np.array(["E0", "E0", "E2", "E3", "E4", "E5"])},
             r"element names repeat in the matrix model \(element_names\): 'E0'")):
        np.savez(path, **changed)
        with pytest.raises((MatrixError, ModelError), match=message) as refused:
            load_matrices(path)
        assert str(path) in str(refused.value)


def _resealed(entries: dict) -> dict:
    """A detector file's entries with a fresh manifest and seal (past the seal: the deeper checks)."""
    from frfdd.detect.detector_file import KIND
    from frfdd.sealed import entry_record, seal_digest

    arrays = {k: v for k, v in entries.items() if k not in ("manifest", "seal")}
    manifest = {name: entry_record(value) for name, value in sorted(arrays.items())}
    return {**arrays, "manifest": np.array(json.dumps(manifest, sort_keys=True)),
            "seal": np.array(seal_digest(KIND, manifest, str(arrays["meta"])))}


def test_a_resealed_detector_file_with_a_bad_meta_or_shape_is_refused_naming_it(fixtures, tmp_path):
    from frfdd.detect import TrainedDetector

    entries = _arrays(fixtures / "det.npz")
    meta = json.loads(str(entries["meta"]))
    path = tmp_path / "det.npz"
    for change, message in (
            ({"meta": np.array("{not json")}, r"the detector file's meta entry is not JSON"),
            ({"meta": np.array(json.dumps({**meta, "quantity": "speed"}))}, r"meta quantity 'speed' \(valid: "),
            ({"meta": np.array(json.dumps({**meta, "pairs": [["99:uy", "6:uy"], *meta["pairs"][1:]]}))},
             r"meta pairs 99:uy/6:uy not on its outputs × inputs"),
            ({"meta": np.array(json.dumps({**meta, "temperature": "hot"}))}, r"meta temperature 'hot' \(a number\)"),
            ({"freqs": entries["freqs"][:-1]}, r"lines \(freqs\)"),
            ({"classifier.components_": entries["classifier.components_"][:-1]},
             r"taking k = \d+ components from classifier.components_")):
        np.savez(path, **_resealed({**entries, **change}))
        with pytest.raises(DetectorFileError, match=message):
            TrainedDetector.load(path)
    detector = TrainedDetector.load(fixtures / "det.npz")
    with pytest.raises(DetectorFileError, match=r"cannot write the detector file /proc/d\.npz"):
        detector.save("/proc/d.npz")


def test_a_build_never_replaces_a_file_that_is_not_a_catalogue(fixtures, tmp_path, capsys):
    for name in ("beam.npz", "beam.toml"):
        shutil.copyfile(fixtures / name, tmp_path / name)
    before = (tmp_path / "beam.npz").read_bytes()
    assert main(["catalogue", "build", str(tmp_path / "beam.toml"), "-o", str(tmp_path / "beam.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the file exists and is not a frfdd catalogue" in err
    assert (tmp_path / "beam.npz").read_bytes() == before and not list(tmp_path.glob("*.partial"))
    assert main(["catalogue", "build", str(tmp_path / "beam.toml"), "-o", str(tmp_path / "cat.h5")]) == 0
    assert main(["catalogue", "build", str(tmp_path / "beam.toml"), "-o", str(tmp_path / "cat.h5")]) == 0  # a catalogue


# ------------------------------------------------------------------ the campaign
#: Every fast group, one case in ``_STRIDE`` of each (the controls always).
_FAST_GROUPS = ("spec-matrices", "spec-python", "spec-truss", "matrices-file", "catalogue-file", "detector-file",
                "uff", "cli-options", "mismatch")
_STRIDE = 12
#: Cases whose fix lies in a file of another owner (named in the campaign's report); left out of the assertion.
OPEN = {("spec-python", "[python] arguments = {n = -1}"), ("spec-python", "[python] arguments = {bogus = 1}"),
        ("spec-python", "[python] arguments = {bogus = 1} (CLI build)"), ("cli-options", "study fte -o /proc/x"),
        ("cli-options", "an unknown option")}


def _fast_selector():
    """One case in ``_STRIDE`` of each fast group and its first controls (not the truss builds)."""
    counter: dict[str, int] = {}

    def fast(case) -> bool:
        if case.group not in _FAST_GROUPS or case.kind == "proc" or case.memory or (case.group, case.name) in OPEN \
                or case.name.endswith("(CLI build)") and case.group == "spec-truss":
            return False
        k = counter[case.group] = counter.get(case.group, -1) + 1
        return case.expect == "ok" and k < 3 or k % _STRIDE == 0

    return fast


def test_a_fast_subset_of_the_campaign_is_all_clear(campaign, tmp_path):
    started = time.monotonic()
    said: list[str] = []
    cases = campaign.run_campaign(tmp_path, groups=list(_FAST_GROUPS), select=_fast_selector(), say=said.append)
    assert len(cases) >= 40 and {c.group for c in cases} == set(_FAST_GROUPS)
    assert [f"{c.group}: {c.name}: {c.outcome}: {c.detail}" for c in cases if c.outcome != "CLEAR"] == []
    assert time.monotonic() - started < 60.0
    report = campaign.summary(cases, time.monotonic() - started)
    assert report["total"] == {"CLEAR": len(cases)} and str(tmp_path) not in campaign.markdown(report)


def test_the_classes_of_outcomes(campaign):
    Case = campaign.Case
    refuse = Case("g", "n", "cli", [], names="x.toml")
    assert campaign.classify(refuse, {"code": 2, "err": "frfdd: x.toml: bad\n"})[0] == "CLEAR"
    assert campaign.classify(refuse, {"code": 2, "err": "frfdd: warning: y\nfrfdd: x.toml: bad\n"})[0] == "CLEAR"
    assert campaign.classify(refuse, {"code": 2, "err": "frfdd: bad\n"})[0] == "UNNAMED"
    assert campaign.classify(refuse, {"code": 0, "err": ""})[0] == "SILENT"
    assert campaign.classify(refuse, {"code": 1, "err": "Traceback (most recent call last):\nKeyError: 1\n"})[0] == \
        "TRACEBACK"
    assert campaign.classify(refuse, {"code": 2, "err": "frfdd: x.toml\nmore\n"})[0] == "MESSY"
    assert campaign.classify(refuse, {"hang": True})[0] == "HANG"
    api = Case("g", "n", "api", None, names="beam.npz")
    assert campaign.classify(api, {"exc": "KeyError", "frfdd": False, "message": "K"})[0] == "FOREIGN"
    assert campaign.classify(api, {"exc": "MatrixError", "frfdd": True, "message": "beam.npz: K"})[0] == "CLEAR"
    assert campaign.classify(Case("g", "n", "cli", [], expect="warn"), {"code": 0, "err": "frfdd: warning: 3 "
                                                                          "records not used\n"})[0] == "CLEAR"
    assert campaign.classify(Case("g", "n", "cli", [], expect="ok"), {"code": 2, "err": "frfdd: no\n"})[0] == "REFUSED"


@pytest.mark.slow
def test_the_quick_campaign_with_interrupts_races_and_huge_counts(campaign, tmp_path):
    cases = campaign.run_campaign(tmp_path, quick=True, groups=["huge-counts", "sigint", "race"], say=lambda m: None)
    assert {c.group for c in cases} == {"huge-counts", "sigint", "race"}
    open_cases = {("huge-counts", "study fte-monitor --sets 10**9"), ("huge-counts", "study fte-monitor --realisations "
                  "10**9"), ("huge-counts", "batch_size = 10**9 (a control)")}  # (fixes in other owners' files)
    assert [(c.group, c.name, c.outcome, c.detail) for c in cases
            if c.outcome != "CLEAR" and (c.group, c.name) not in open_cases] == []
