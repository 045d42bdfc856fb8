"""The ``frfdd`` command and the stages of the truss study built so far."""

import json
import subprocess
import sys

import numpy as np
import pytest

from frfdd.cli import main
from frfdd.dynamics import FRF
from frfdd.studies.fte_update import frf_cost
from frfdd.structures.fte_rig import member_scatter
from frfdd.structures import fte
from frfdd.errors import FrequencyGridError


def test_info_lists_commands(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "frfdd" in out and "study fte" in out


def test_version_flag():
    result = subprocess.run([sys.executable, "-m", "frfdd.cli", "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.startswith("frfdd ")


def test_frf_cost_counts_decades_squared():
    freqs = np.linspace(1, 10, 5)
    a = FRF(freqs, np.full((5, 2, 1), 1 + 1j), ["1:ux", "2:ux"], ["1:ux"])
    b = FRF(freqs, 10 * a.data, a.outputs, a.inputs)
    assert frf_cost(a, a) == 0.0
    assert frf_cost(a, b) == pytest.approx(10.0, rel=1e-12)  # 10 values, each one decade off
    with pytest.raises(FrequencyGridError, match="grids differ"):
        frf_cost(a, FRF(freqs * 2, a.data, a.outputs, a.inputs))


def test_member_scatter_follows_the_spec_draw():
    factors = member_scatter(2002, 0.03)
    z = np.random.default_rng(2002).standard_normal(32)
    assert list(factors)[:2] == ["D1F0", "D1F1"] and list(factors)[-1] == "D8F3"
    assert factors["D1F0"] == pytest.approx(1 + 0.03 * z[0], rel=1e-15)
    assert factors["D8F3"] == pytest.approx(1 + 0.03 * z[31], rel=1e-15)


@pytest.fixture(scope="module")
def fte_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("fte")
    assert main(["study", "fte", "--quick", "--output", str(out)]) == 0
    return out


def test_study_fte_writes_report_tables_and_plots(fte_study):
    for name in ("report.md", "spec_check.csv", "spec_check.md", "modes.csv", "antiresonances.csv",
                 "frf_81ux_81ux.png", "frf_82uy_82uy.png", "summary.json", "table1_parameters.csv",
                 "table1_parameters.md", "table2_frf_cost.csv", "table2_frf_cost.md", "update_report.md",
                 "identified_modes.csv", "identified_antiresonances.csv", "pairs_ar.csv", "update_frf_41ux.png",
                 "fte_catalogue.h5", "table3.csv", "table3.md", "confusions.csv", "accuracy_by_category.png",
                 "confusion_curve_fit_2dp.png", "truss_D3F1-50.png", "detection_report.md", "detection_summary.json",
                 "table3_spread.csv", "table3_spread.md", "table3_per_realisation.csv", "table3_default_draw.md",
                 "confusions_default_draw.csv"):
        assert (fte_study / name).is_file(), name
    summary = json.loads((fte_study / "summary.json").read_text())
    assert summary["spec_max_abs_diff_pct"] < 0.01
    assert summary["n_modes_in_band"] == {"initial": 11, "as_built": 11, "paired": 11}
    report = (fte_study / "report.md").read_text()
    assert "Damage detection" in report and "curve fit 92.6 %" in report


def test_quick_study_scores_every_detector_on_every_test_set(fte_study):
    detection = json.loads((fte_study / "summary.json").read_text())["detection"]
    assert detection["n_test_sets"] == 113 * 3 * 3  # the default draw and 2 realisations (--quick)
    assert detection["n_test_sets_per_draw"] == 113 * 3
    names = set(detection["accuracy"])
    for sensors in ("2 driving points", "16 FRFs"):
        assert {f"curve-fit, {sensors}", f"shift, {sensors}", f"classifier, {sensors}"} <= names
    for accuracy in detection["accuracy"].values():
        assert set(accuracy) == {"undamaged", "50%", "100%", "double", "overall"}
        assert 0.0 <= accuracy["overall"] <= 100.0
    # removals are easy for every detector of this study (a loose, honest floor on 3 sets per case)
    assert detection["accuracy"]["curve-fit, 2 driving points, calibration catalogue"]["100%"] >= 90.0
    table = (fte_study / "table3.md").read_text()
    assert "92.6" in table and "76.1" in table  # the paper's numbers beside ours


def test_table3_is_reported_over_realisations_with_the_default_draw_as_a_detail(fte_study):
    detection = json.loads((fte_study / "detection_summary.json").read_text())
    realisations = detection["realisations"]
    assert realisations["k"] == 2 and len(realisations["per_realisation"]) == 2
    assert "t-interval" in realisations["interval"] and "Wilson" in realisations["interval"]
    seeds = {(r["scatter_seed"], r["reassembly_seed"]) for r in realisations["per_realisation"]}
    assert len(seeds) == 2 and (2002, 2003) not in seeds
    assert (detection["default_draw"]["scatter_seed"], detection["default_draw"]["reassembly_seed"]) == (2002, 2003)
    for name, figures in realisations["summary_pct"].items():
        assert set(figures) >= {"overall", "undamaged", "50%", "100%", "double", "false alarm", "missed damage"}
        for figure, spread in figures.items():
            assert len(spread["values"]) == 2
            assert spread["min"] <= spread["mean"] <= spread["max"]
            assert spread["low"] <= spread["mean"] <= spread["high"] and 0.0 <= spread["low"]
            assert spread["high"] <= 100.0
        per = realisations["per_realisation"]
        overall = [r["accuracy"][name]["overall"] for r in per]
        assert figures["overall"]["values"] == pytest.approx(overall)
        false_alarm = [r["error_rates_pct"][name]["false_alarm"] for r in per]
        assert figures["false alarm"]["mean"] == pytest.approx(sum(false_alarm) / 2)
        assert detection["accuracy"][name]["overall"] == pytest.approx(figures["overall"]["mean"])
    table = (fte_study / "table3.md").read_text()
    assert "over 2 realisations" in table and "95 % interval" in table
    header = table.splitlines()[2]
    for column in ("overall tests %", "50% tests %", "false alarm %", "missed damage %", "paper overall %"):
        assert column in header
    row = next(line for line in table.splitlines() if line.startswith("| classifier, 2 driving points |"))
    assert " min " in row and " max " in row and "[" in row
    report = (fte_study / "detection_report.md").read_text()
    assert "Over 2 realisations" in report and "Detail: the default draw alone" in report
    assert "Table 3 over 2 realisations" in (fte_study / "report.md").read_text()
    confusions = (fte_study / "confusions.csv").read_text().splitlines()
    assert confusions[0] == "detector,true,identified,count,realisations,per realisation"


def test_both_updates_beat_the_initial_model_on_used_and_held_out_data(fte_study):
    update = json.loads((fte_study / "summary.json").read_text())["update"]
    assert update["ar"]["converged"] and update["non_ar"]["converged"]
    assert update["n_identified_modes"] == 11 and update["n_antiresonance_targets"] >= 15
    costs = update["costs"]
    columns = [c for c in costs["initial"] if c != "paper_input1"]
    assert "input2_held_out" in columns and sum(c.endswith("_held_out") for c in columns) == 4
    for model in ("non-AR", "AR"):
        for column in columns:
            assert costs[model][column] < costs["initial"][column], (model, column)
    # the antiresonant update fits the data it used better than the frequency-only one
    assert costs["AR"]["input1_used"] < costs["non-AR"]["input1_used"]
    assert "Lowest cost per column" in (fte_study / "update_report.md").read_text()


def test_update_study_runs_with_other_as_built_values_and_noise(tmp_path, capsys):
    args = ["study", "fte-update", "--output", str(tmp_path), "--as-built", "E_L=58e9", "--as-built", "d_TP=0.08",
            "--noise", "0.02", "--seed", "5"]
    assert main(args) == 0
    summary = json.loads((tmp_path / "update_summary.json").read_text())
    assert summary["settings"]["rig"]["noise"] == 0.02
    assert summary["settings"]["rig"]["as_built"]["E_L"] == 58e9
    assert summary["settings"]["rig"]["as_built"]["d_TP"] == 0.08
    assert summary["measured_seed"][0] == 5
    costs = summary["costs"]
    assert costs["AR"]["input1_used"] < costs["initial"]["input1_used"]
    # E_L is well identified by the natural frequencies: it moves from 70 GPa toward the truth
    assert abs(summary["ar"]["values"]["E_L"] - 58e9) < abs(fte.INITIAL.E_L - 58e9)
    assert "[update 5/5]" in capsys.readouterr().out


def test_bad_as_built_option_is_refused():
    with pytest.raises(SystemExit, match="E_X"):
        main(["study", "fte-update", "--as-built", "E_X=1"])
    with pytest.raises(SystemExit, match="NAME=VALUE"):
        main(["study", "fte-update", "--as-built", "E_L"])


def test_every_setting_can_be_overridden_from_the_command_line():
    from frfdd.cli import _apply_overrides
    from frfdd.studies.fte import FteStudySettings

    settings = _apply_overrides(FteStudySettings(), ["detection.training_per_case=20", "rig.temperature_std=0.005",
                                                      "update.held_out=D1F0,D2F2-50", "rig.damping=0.01,0.02"])
    assert settings.detection.training_per_case == 20
    assert settings.update.rig.temperature_std == 0.005
    assert settings.update.held_out == ("D1F0", "D2F2-50")
    assert settings.update.rig.damping == (0.01, 0.02)
    for bad, message in (("detection.foo=1", "no setting 'foo'"), ("plot.x=1", "section must be"),
                         ("detection.n_jobs=two", "invalid literal"), ("detection", "SECTION.NAME=VALUE")):
        with pytest.raises(SystemExit, match=message):
            _apply_overrides(FteStudySettings(), [bad])


def test_sets_and_realisations_options_reach_the_study(monkeypatch, tmp_path):
    import frfdd.studies.fte_report as fte_report

    seen = {}
    monkeypatch.setattr(fte_report, "run_fte_study", lambda output, settings, progress=None: seen.update(s=settings))
    assert main(["study", "fte", "--realisations", "3", "--sets", "7", "-o", str(tmp_path / "out")]) == 0
    assert seen["s"].detection.realisations == 3 and seen["s"].detection.sets_per_configuration == 7
    assert main(["study", "fte", "--quick", "--realisations", "4", "-o", str(tmp_path / "out")]) == 0
    assert seen["s"].detection.realisations == 4 and seen["s"].detection.sets_per_configuration == 3


def test_study_keeps_its_physics_trained_detectors_for_frfdd_detect(fte_study):
    """The study's detectors are saved (sealed .npz, no pickles), each with its change test."""
    from frfdd.detect import TrainedDetector

    for name, n_pairs in (("detector_2dp.npz", 2), ("detector_16frfs.npz", 16)):
        detector = TrainedDetector.load(fte_study / name)
        assert len(detector.pairs) == n_pairs and len(detector.classes) == 113 and detector.novelty_threshold > 0
        assert detector.kinds[:2] == ("healthy-first", "baseline-checked")


def _study_sets_through_the_cli(fte_study, tmp_path, capsys, every: int) -> None:
    """Test sets of the quick study's realisations (every ``every``-th configuration) written as UFF, through
    ``frfdd detect --detector detector_16frfs.npz --baseline --batch --csv``: the study's labels, set by set."""
    import csv

    from frfdd.dynamics import FRF
    from frfdd.io import write_uff
    from frfdd.structures.fte_rig import VirtualRig
    from frfdd.studies.fte import FteStudySettings
    from frfdd.studies.fte_detect import study_draws

    settings = FteStudySettings.quick()
    rows = list(csv.DictReader(open(fte_study / "test_set_labels.csv")))
    n_sets = settings.detection.sets_per_configuration
    states = fte.damage_states()[::every]
    for draw in study_draws(settings.update.rig, settings.detection)[1:]:
        rig = VirtualRig(draw.rig)
        folder = tmp_path / draw.name
        baseline = rig.measure(fte.UNDAMAGED, 1, seed=draw.baseline_seed)[0].frf
        (folder / "baseline").mkdir(parents=True)
        write_uff(baseline, folder / "baseline" / "set.uff", binary=True)
        expected = {}
        for state in states:
            data = rig.measure_data(state, n_sets, seed=draw.test_seed)
            for k in range(n_sets):
                name = f"{fte.damage_states().index(state):03d}-{k}"
                (folder / "sets" / name).mkdir(parents=True)
                write_uff(FRF(rig.lines, data[k], fte.OUTPUTS, fte.INPUTS, "accelerance"),
                          folder / "sets" / name / "set.uff", binary=True)
                row = [r for r in rows if r["draw"] == draw.name and r["true"] == state.label][k]
                expected[name] = row["baseline-checked classifier, 16 FRFs"]
        assert main(["detect", "--detector", str(fte_study / "detector_16frfs.npz"), "--baseline",
                     str(folder / "baseline"), "--batch", str(folder / "sets"), "--csv", str(folder / "v.csv")]) == 0
        found = {r["set"]: r["case"] for r in csv.DictReader(open(folder / "v.csv"))}
        assert found == expected, draw.name


def test_the_saved_detector_gives_the_studys_labels_through_the_cli(fte_study, tmp_path, capsys):
    _study_sets_through_the_cli(fte_study, tmp_path, capsys, every=16)


@pytest.mark.slow
def test_the_saved_detector_gives_the_studys_labels_for_every_set(fte_study, tmp_path, capsys):
    _study_sets_through_the_cli(fte_study, tmp_path, capsys, every=1)
