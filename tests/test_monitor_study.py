"""The monitoring study: its settings are refused by name, and its reduced run through the CLI."""

from __future__ import annotations

import json

import pytest

from frfdd.cli import main
from frfdd.errors import ModelError
from frfdd.studies.fte_monitor import MonitorSettings


@pytest.mark.parametrize("name, value", [("losses", (0.0, 0.5)), ("losses", (0.97,)), ("members", ("D9F0",)),
                                         ("retests", 5), ("baseline_period", 1), ("realisations", 0)])
def test_bad_settings_are_refused_naming_the_setting(name, value):
    with pytest.raises(ModelError, match=f"monitor.{name}"):
        MonitorSettings(**{name: value})


@pytest.mark.slow
def test_the_quick_study_locates_and_sizes_every_damaged_set_without_false_alarms(tmp_path):
    assert main(["study", "fte-monitor", "--quick", "-o", str(tmp_path), "--n-jobs", "1"]) == 0
    summary = json.loads((tmp_path / "monitor_summary.json").read_text())
    for row in summary["curve"]:
        assert row["located_pct"] == 100.0 and row["within_10_pct"] == 100.0
    assert summary["realisations"][0]["false_alarms_pct"] == 0.0
    assert (tmp_path / "monitor_curve.png").stat().st_size > 0
