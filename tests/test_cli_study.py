"""The ``frfdd`` command and the stages of the truss study built so far."""

import json
import subprocess
import sys

import numpy as np
import pytest

from frfdd.cli import main
from frfdd.dynamics import FRF
from frfdd.studies.fte import frf_cost, member_scatter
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


def test_study_fte_writes_report_tables_and_plots(tmp_path, capsys):
    assert main(["study", "fte", "--output", str(tmp_path)]) == 0
    for name in ("report.md", "spec_check.csv", "spec_check.md", "modes.csv", "antiresonances.csv",
                 "frf_81ux_81ux.png", "frf_82uy_82uy.png", "summary.json"):
        assert (tmp_path / name).is_file(), name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["spec_max_abs_diff_pct"] < 0.01
    assert summary["n_modes_in_band"] == {"initial": 11, "as_built": 11, "paired": 11}
    assert summary["frf_cost_initial_vs_as_built"]["input1"] > 0
    report = (tmp_path / "report.md").read_text()
    assert "not built yet" in report and "detection" in report
    assert "[4/4]" in capsys.readouterr().out
