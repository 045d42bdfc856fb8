"""The monitoring study: its settings are refused by name, and its reduced run through the CLI."""

from __future__ import annotations

import json

import pytest

from frfdd.cli import main
from frfdd.errors import OptionError
from frfdd.studies.fte_monitor import MonitorSettings


@pytest.mark.parametrize("name, value", [("losses", (0.0, 0.5)), ("losses", (0.97,)), ("members", ("D9F0",)),
                                         ("retests", 5), ("baseline_period", 1), ("realisations", 0)])
def test_bad_settings_are_refused_naming_the_setting(name, value):
    with pytest.raises(OptionError, match=f"monitor.{name}"):
        MonitorSettings(**{name: value})


@pytest.mark.slow
def test_the_quick_study_locates_and_sizes_every_damaged_set_without_false_alarms(tmp_path):
    assert main(["study", "fte-monitor", "--quick", "-o", str(tmp_path), "--n-jobs", "1"]) == 0
    summary = json.loads((tmp_path / "monitor_summary.json").read_text())
    for row in summary["curve"]:
        assert row["located_pct"] == 100.0 and row["within_10_pct"] == 100.0
    assert summary["realisations"][0]["false_alarms_pct"] == 0.0
    assert (tmp_path / "monitor_curve.png").stat().st_size > 0
    sets = (tmp_path / "monitor_sets.csv").read_text().splitlines()
    assert sets[0] == "realisation,member,loss,located,severity,severity_std,noise_std" and len(sets) == 1 + 4 * 2


@pytest.mark.slow
def test_the_spec_protocol_run_reports_each_loss_beside_its_known_factor_bound(tmp_path):
    assert main(["study", "fte-monitor", "--protocol", "spec", "--quick", "-o", str(tmp_path), "--n-jobs", "1"]) == 0
    summary = json.loads((tmp_path / "monitor_spec_summary.json").read_text())
    assert [row["loss_pct"] for row in summary["curve"]] == [25, 35]
    assert [row["bound_located_pct"] for row in summary["curve"]] == [66.3, 94.6]  # known_factor_bound's doctest
    assert "known_factor_bound" in (tmp_path / "monitor_spec_report.md").read_text()


@pytest.mark.parametrize("extra", [["--sets", "1000000000"], ["--realisations", "1000000000"],
                                   ["--protocol", "spec", "--sets", "1000000000"]])
def test_huge_counts_are_refused_at_once_in_one_line(extra, tmp_path, capsys):
    assert main(["study", "fte-monitor", "-o", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "needs ~" in err and "use fewer" in err, err
