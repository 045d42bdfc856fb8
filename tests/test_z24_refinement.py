"""Coarse-to-fine damage functions of the bridge study (bridge paper, section 2.2; issue 20)."""

from __future__ import annotations

import numpy as np
import pytest

from frfdd.errors import OptionError, UpdateError
from frfdd.studies import z24 as study
from frfdd.studies.z24_stages import FIELD_GRID, damage_peaks
from frfdd.updating import DamageFunctions

import z24_runs  # the bridge runs shared with test_z24 and test_z24_seeds (once per session)


def test_bisection_keeps_every_coarse_field_and_can_be_undone():
    centres = np.arange(0.25, 58.0, 0.5)
    coarse = DamageFunctions(centres, np.linspace(0.0, 58.0, 9), held_zero=(0, -1))
    fine = coarse.bisected([6], min_length=1.0)  # around 43.5 m
    np.testing.assert_allclose(fine.nodes[5:10], [36.25, 39.875, 43.5, 47.125, 50.75])
    assert fine.nodes.size == 11 and fine.held_zero == (0, 10)
    # the refined mesh represents the coarse field exactly: its multipliers are the field at its nodes
    p = np.random.default_rng(3).uniform(-0.1, 0.4, coarse.n_functions)
    p_fine = coarse.field(p, fine.nodes[fine.free_nodes])
    np.testing.assert_allclose(fine.field(p_fine, FIELD_GRID), coarse.field(p, FIELD_GRID), atol=1e-12)
    np.testing.assert_allclose(fine.corrections(p_fine), coarse.corrections(p), atol=1e-12)
    # held nodes stay held (by position); elements shorter than 2 min_length are not halved
    held = coarse.holding([7]).bisected([6])
    assert held.nodes[list(held.held_zero)].tolist() == [0.0, 50.75, 58.0]
    assert coarse.bisected([6], min_length=4.0).nodes.size == coarse.nodes.size
    # taking the new nodes out again gives the coarse mesh back
    back = fine.without([6, 8])
    np.testing.assert_array_equal(back.nodes, coarse.nodes)
    assert back.held_zero == coarse.held_zero
    with pytest.raises(UpdateError, match="end nodes"):
        fine.without([0])


def test_refinement_settings_are_checked():
    assert study.Z24StudySettings().refine_levels == 1
    with pytest.raises(OptionError, match="refine_levels"):
        study.Z24StudySettings(refine_levels=-1)
    with pytest.raises(OptionError, match="refine_sigma"):
        study.Z24StudySettings(refine_sigma=0.0)


def test_significant_losses_are_refined_and_unresolved_refinements_taken_out():
    """Seed 1: on the coarse mesh the losses at 43.5 m (bending 40 % ± 3 %, torsion 17 % ± 3 %)
    and the bending at 21.75 m (11 % ± 5 %) exceed 2σ; the damage elements next to them are
    halved.  The new torsion function at 47.125 m lies in the side span the vertical modes barely
    twist (Gauss–Markov std 0.70): it is taken out again, not held at zero."""
    single = z24_runs.simulated(1)
    c2f = single.refinement
    assert len(c2f.coarse) == len(c2f.steps) == len(c2f.posteriors) == 1  # one level (the default)
    rows = c2f.steps[0]
    assert [(r["property"], r["x_m"]) for r in rows] == [("E", 21.75), ("E", 43.5), ("G", 43.5)]
    assert all(r["loss"] > 2.0 * r["std"] for r in rows)
    coarse, posterior = c2f.coarse[0], c2f.posteriors[0]
    for prop in ("E", "G"):  # no other coarse loss is significant
        p, std = coarse.multipliers(prop), posterior.std[coarse.columns(prop)]
        x = coarse.fields[prop].nodes[coarse.fields[prop].free_nodes]
        flagged = {r["x_m"] for r in rows if r["property"] == prop}
        assert all((p[k] > 2.0 * std[k]) == (x[k] in flagged) for k in range(p.size))
    assert c2f.refined == {"E": [18.125, 25.375, 39.875, 47.125], "G": [39.875]}
    fine = single.sequential[1]
    assert set(coarse.fields["G"].nodes) <= set(fine.fields["G"].nodes)
    assert 47.125 not in fine.fields["G"].nodes
    # the refined fit's "before" is the reference model's, as the coarse fit's
    for a, b in zip(fine.comparison, coarse.comparison):
        assert a["before_hz"] == b["before_hz"] and a["mac_before"] == b["mac_before"]


def test_coarse_to_fine_removes_the_torsion_mesh_bias_on_noise_free_data():
    """Noise-free data: the coarse mesh's 7.25-m hats give the 6-m taper's torsion peak as
    20.9 % (truth 24 %; 22.0 % is the best the coarse mesh can represent), the refined mesh
    23.1 % (measured); bending 35.9 % and 35.0 % (without noise the variance components weigh
    the model error alone, w_s = 16.8; with w_s fixed at 0.7: 35.0 % and 34.4 %)."""
    clean = z24_runs.simulated(1, freq_noise=0.0, shape_noise=0.0)
    before = damage_peaks(clean.refinement.coarse[0])
    after = clean.peaks
    assert before["torsion_peak"] == pytest.approx(0.209, abs=0.005)
    assert after["torsion_peak"] == pytest.approx(0.24, abs=0.015)
    assert abs(after["torsion_peak"] - 0.24) < 0.5 * abs(before["torsion_peak"] - 0.24)
    assert after["bending_peak"] == pytest.approx(0.35, abs=0.01)
    for key in ("bending_peak_x", "torsion_peak_x"):
        assert before[key] == after[key] == 43.5


def test_the_data_do_not_demand_the_refinement_at_the_stated_accuracy():
    """Δχ² of the refinement in units of the stated accuracy: seed 1, 5.4 for 5 more functions
    (p = 0.36); noise-free, 0.7 for 3 (p = 0.88).  The coarse mesh's bias at the peak (3 points
    of torsion) moves the misfit far less than the data's noise: the refinement shows what the
    coarse mesh cannot represent, not what these data require (``refine_test`` would keep the
    coarse fit; measured over seeds 1, 3, …, 19: kept once, seed 15, p = 0.03)."""
    from frfdd.studies.z24_refinement import refinement_support

    s = study.Z24StudySettings()
    for run, k, low, high in ((z24_runs.simulated(1), 5, 5.0, 8.0),
                              (z24_runs.simulated(1, freq_noise=0.0, shape_noise=0.0), 3, 0.5, 2.0)):
        support = refinement_support(run.refinement.coarse[0], run.sequential[1], s)
        assert support["added"] == k and low < support["delta_chi2"] < high and support["p_value"] > 0.05


@pytest.mark.slow  # two bridge studies with refinement (~18 s): for the suite's time
def test_by_default_a_refinement_the_data_do_not_support_is_dropped():
    """The default keeps a refinement only if its misfit drop beats chance (p < 0.05): on seed 1 it
    does not, so the coarse mesh's fit stands and the report says why."""
    assert study.Z24StudySettings().refine_test is True
    default = z24_runs.simulated(1, refine_test=True)
    refined = z24_runs.simulated(1)
    rejected = default.refinement.rejected
    assert rejected and rejected[0]["level"] == 1 and not rejected[0]["p_value"] < 0.05
    assert default.refinement.coarse == [] or len(default.refinement.coarse) <= len(refined.refinement.coarse)
    assert all(not nodes for nodes in default.refinement.refined.values())
