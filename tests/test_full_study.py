"""The full default truss study (11,300 test sets): `python -m pytest -m slow`."""

import pytest

from frfdd.studies.fte import FteStudySettings, run_fte_study


@pytest.mark.slow
def test_full_default_study(tmp_path):
    summary = run_fte_study(tmp_path, FteStudySettings())
    detection = summary["detection"]
    assert detection["n_test_sets"] == 11300
    accuracy = detection["accuracy"]
    # the spec's calibration setup (clamped, E_L fitted): 90.6–93.2 % overall, 100 % on removals
    calibration = accuracy["curve-fit, 2 driving points, calibration catalogue"]
    assert calibration["overall"] > 85.0 and calibration["100%"] > 99.0 and calibration["double"] > 99.0
    # a detector beyond the paper's method beats it on the 50 % category on the same test sets
    paper_method = accuracy["curve-fit, 2 driving points"]["50%"]
    beyond = [accuracy[name]["50%"] for name in accuracy if not name.startswith("curve-fit, 2 driving points")]
    assert max(beyond) > paper_method
