"""The full default truss study (the default draw and 5 realisations, 20 test sets per configuration
each: 13,560 test sets): `python -m pytest -m slow`."""

import pytest

from frfdd.studies.fte import FteStudySettings
from frfdd.studies.fte_report import run_fte_study


@pytest.mark.slow
def test_full_default_study(tmp_path):
    summary = run_fte_study(tmp_path, FteStudySettings())
    detection = summary["detection"]
    assert detection["n_test_sets"] == 113 * 20 * 6
    assert detection["realisations"]["k"] == 5 and len(detection["realisations"]["per_realisation"]) == 5
    accuracy = detection["accuracy"]  # means over the realisations
    # the spec's calibration setup (clamped, E_L fitted): 90.6–93.2 % overall, 100 % on removals
    calibration = accuracy["curve-fit, 2 driving points, calibration catalogue"]
    assert calibration["overall"] > 85.0 and calibration["100%"] > 98.0 and calibration["double"] > 99.0
    # a detector beyond the paper's method beats it on the 50 % category on the same test sets
    paper_method = accuracy["curve-fit, 2 driving points"]["50%"]
    beyond = [accuracy[name]["50%"] for name in accuracy if not name.startswith("curve-fit, 2 driving points")]
    assert max(beyond) > paper_method
    # every figure has its spread over the realisations; the default draw is reported beside them
    spread = detection["realisations"]["summary_pct"]["curve-fit, 2 driving points"]["overall"]
    assert spread["min"] <= spread["mean"] <= spread["max"] and spread["low"] <= spread["mean"] <= spread["high"]
    assert detection["default_draw"]["accuracy"]["curve-fit, 2 driving points"]["overall"] > 80.0
    assert (tmp_path / "table3_default_draw.md").is_file() and (tmp_path / "table3_spread.csv").is_file()
    # physics-based training (the default): the classifier on 16 FRFs beats the paper's method overall and on
    # the 50 % cases on every realisation; the healthy-first one trades missed damage for false alarms
    assert detection["settings"]["training"] == "physics"
    per = detection["realisations"]["per_realisation"]
    for r in per:
        assert r["accuracy"]["classifier, 16 FRFs"]["overall"] > r["accuracy"]["curve-fit, 2 driving points"]["overall"]
        assert r["accuracy"]["classifier, 16 FRFs"]["50%"] > r["accuracy"]["curve-fit, 2 driving points"]["50%"]
    rates = detection["error_rates_pct"]
    assert rates["healthy-first classifier, 16 FRFs"]["false_alarm"] <= rates["classifier, 16 FRFs"]["false_alarm"]
