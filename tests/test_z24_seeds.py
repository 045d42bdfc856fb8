"""Posterior uncertainty, resolution and the seeds study of the bridge (issue 20)."""

from __future__ import annotations

import numpy as np
import pytest

from frfdd.errors import FrfddError, OptionError, UpdateError
from frfdd.studies import z24 as study
from frfdd.studies.z24_seeds import realisation_seeds, run_seeds_study, secondary_losses, secondary_test
from frfdd.updating import MeasuredMode
from frfdd.updating.uncertainty import (
    gauss_newton_covariance,
    maximum_likelihood_shape_weight,
    residual_noise_covariance,
    shape_whitening,
)

import z24_runs  # the bridge runs shared with test_z24 (once per session)


def test_sandwich_covariance_matches_monte_carlo_of_a_weighted_linear_fit():
    """A linear least-squares fit with weights that are not the data's: the sandwich covariance
    predicts the spread of the estimate (2000 draws: within 10 %), and with the data's own
    weights it is (Jᵀ Σ⁻¹ J)⁻¹."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(40, 3))
    noise_std = np.r_[np.full(20, 0.1), np.full(20, 0.02)]
    weights = np.r_[np.full(20, 1.0), np.full(20, 0.3)]  # not 1/σ
    J = weights[:, None] * A
    sigma = np.diag((weights * noise_std) ** 2)
    u = gauss_newton_covariance(J, sigma, ["a", "b", "c"])
    draws = rng.normal(size=(2000, 40)) * noise_std
    estimates = np.linalg.lstsq(J, (weights * draws).T, rcond=None)[0].T
    np.testing.assert_allclose(estimates.std(axis=0), u.std, rtol=0.1)
    whitened = A / noise_std[:, None]
    np.testing.assert_allclose(u.gauss_markov_covariance, np.linalg.inv(whitened.T @ whitened), rtol=1e-10)
    assert np.all(u.gauss_markov_std <= u.std + 1e-15)  # Gauss–Markov is the least variance
    # a parameter held at a bound is left out; an upstream error adds its propagated variance
    held = gauss_newton_covariance(J, sigma, ["a", "b", "c"], free=[True, False, True])
    assert np.isnan(held.std[1]) and not held.determined[1]
    upstream = gauss_newton_covariance(J, sigma, ["a", "b", "c"], upstream=(J[:, :1], np.array([[0.01]])))
    assert upstream.std[0] == pytest.approx(np.hypot(u.std[0], 0.1), rel=1e-9)
    with pytest.raises(UpdateError, match="do not match"):
        gauss_newton_covariance(J, sigma[:-1, :-1], ["a", "b", "c"])


def test_shape_ratio_noise_covariance_matches_monte_carlo():
    """Ratios to a noisy reference component: σ² (I + q qᵀ), checked by simulation."""

    class Problem:  # the attributes of a ModalFitProblem the covariance reads
        shape = np.array([1.0, 0.5, -0.8, 0.2])
        measured = [MeasuredMode(3.0, shape)]
        references = [0]
        shapes, w_f, w_s = True, 1.0, 0.1

    sigma = residual_noise_covariance(Problem, freq_std=0.007, shape_std=0.02)
    assert sigma[0, 0] == pytest.approx((2 * 0.007) ** 2)
    rng = np.random.default_rng(2)
    noisy = Problem.shape + 0.02 * rng.normal(size=(20000, 4))
    ratios = 0.1 * noisy[:, 1:] / noisy[:, :1]
    np.testing.assert_allclose(np.cov(ratios.T), sigma[1:, 1:], atol=0.05 * sigma[1:, 1:].max())
    # whitened, the ratios' noise is independent with std σ_s (the maximum-likelihood weighting)
    (T,) = shape_whitening([Problem.shape], [0])
    np.testing.assert_allclose(np.cov(T @ (ratios / 0.1).T), 0.02**2 * np.eye(3), atol=0.05 * 0.02**2)
    Problem.shape_transforms = [T]
    whitened = residual_noise_covariance(Problem, freq_std=0.007, shape_std=0.02)
    np.testing.assert_allclose(whitened[1:, 1:], (0.1 * 0.02) ** 2 * np.eye(3), atol=1e-15)
    assert maximum_likelihood_shape_weight(0.007, 0.02) == pytest.approx(0.7)
    with pytest.raises(UpdateError, match="> 0"):
        maximum_likelihood_shape_weight(0.007, 0.0)


def test_realisation_seeds_are_deterministic_and_share_no_noise_draw():
    seeds = realisation_seeds(1, 10)
    assert seeds == list(range(1, 21, 2))
    draws = set(seeds) | {s + 1 for s in seeds}  # stage 1 and stage 2 of every realisation
    assert len(draws) == 20
    with pytest.raises(FrfddError, match="integer >= 1"):
        realisation_seeds(1, 0)


def test_secondary_losses_are_judged_against_their_band():
    s = study.Z24StudySettings()
    x = np.linspace(0.0, 58.0, 581)
    loss = 0.3 * np.clip(1 - np.abs(x - 44.0) / 6, 0, 1) + 0.15 * np.clip(1 - np.abs(x - 10.0) / 3, 0, 1)
    wide, narrow = np.full_like(x, 0.1), np.full_like(x, 0.02)
    assert [round(r["peak_x_m"], 1) for r in secondary_losses(x, loss, wide, s)] == [10.0]
    assert not secondary_losses(x, loss, wide, s)[0]["significant"]  # 15 % ± 10 %: noise can do it
    assert secondary_losses(x, loss, narrow, s)[0]["significant"]


@pytest.fixture(scope="module")
def single():
    return z24_runs.simulated(1)


def test_side_span_torsion_is_not_determined_and_is_reported(single):
    """The cause of the torsion peaks at 50.75 m: the 4 vertical modes barely twist the side spans
    (the pier walls and the abutment columns hold the twist), so the torsion hats at 7.25 and
    50.75 m have a Gauss–Markov std of 0.25–0.30 (measured, seed 1) against 0.02–0.09 elsewhere:
    they are held, not given a value.  On the refined mesh of stage 2 the torsion function at
    47.125 m (std 0.70) is taken out again: the coarse interpolation stands there."""
    for stage in (single.sequential[0], single.sequential[1]):
        held = {row["parameter"]: row["gauss_markov_std"] for row in stage.dropped if row["held"] == "zero"}
        assert set(held) == {"G at 7.25 m", "G at 50.75 m"}
        assert min(held.values()) > 0.2
    taken_out = {row["parameter"]: row["gauss_markov_std"] for row in single.stage2.dropped if row["held"] == "coarse"}
    assert set(taken_out) == {"G at 47.125 m"} and taken_out["G at 47.125 m"] > 0.5
    u = single.uncertainty2
    # what is left the data determine at the start, but, once the reference's error is included
    # (joint posterior, seed 1), not the torsion at 29 m (0.12) nor the refined bending function
    # at 18.125 m (0.14; 0.03–0.09 elsewhere): they are reported as such
    names = single.stage2.names
    undetermined = [name for name, ok in zip(names, u.determined) if not ok]
    assert undetermined == ["E3", "G3"]
    assert single.stage2.fields["E"].nodes[single.stage2.fields["E"].free_nodes[2]] == 18.125
    assert 0.1 < u.gauss_markov_std[names.index("G3")] < 0.15 and 0.1 < u.gauss_markov_std[names.index("E3")] < 0.2
    assert np.nanmax(np.delete(u.gauss_markov_std, [names.index("E3"), names.index("G3")])) < 0.1
    # the posterior band at the crack: the loss exceeds it (seed 1, refined mesh: 38.4 % ± 3.4 %,
    # 25.7 % ± 5.6 %; on the coarse mesh 38.4 % ± 2.8 %, 18.0 % ± 3.3 %)
    for prop, top in (("E", 0.045), ("G", 0.07)):
        loss, band = single.stage2.field(prop, study.FIELD_GRID), single.band[prop]
        k = int(np.argmax(loss))
        assert 0.015 < band[k] < top and loss[k] > 2 * band[k]


@pytest.mark.slow
def test_posterior_std_agrees_with_the_spread_over_ten_seeds():
    """Issue 20: the single-run posterior std (joint fit: the reference's error included) against
    the empirical std over 10 seeds, within a factor of 2 at the crack node and for every node the
    data determine (posterior std ≤ 0.1).  Measured (seeds 1, 3, …, 19, default pipeline: the
    coarse-to-fine test keeps the coarse fit in 9 of 10, the shape weight from the data):
    bending 0.031 vs 0.027, torsion 0.033 vs 0.054 at 43.5 m (posterior vs spread; with a 10-seed
    spread's own uncertainty of ±24 %; measured over 150 draws of the fit linearised at the
    noise-free estimate, coarse mesh, shape noise only: posterior 0.031 against spread 0.033 at
    43.5 m, 0.066 against 0.066 at 21.75 m).  About 80 s."""
    seeds = run_seeds_study(study.Z24StudySettings(seed=1), 10)
    rows = seeds.node_rows()
    crack = [r for r in rows if r["x_m"] == 43.5]
    assert len(crack) == 2 and all(0.5 <= r["std_ratio"] <= 2.0 for r in crack), crack
    determined = [r for r in rows if r["posterior_std"] <= 0.1]
    assert len(determined) >= 4 and all(0.5 <= r["std_ratio"] <= 2.0 for r in determined), determined
    counts = seeds.counts()
    # measured: bending 10, torsion 7 (value alone 9, of which seed 13 by a secondary peak; at the
    # crack 7) of 10 (fixed w_s = 0.7 with the measured-shape whitening, before: 9, 7 and 8;
    # w_s = 0.1, stages apart: 6 and 5; before issue 20: 4 and 0 on seeds 1-10).  The torsion
    # target is out of the data's reach: even at the Cramér–Rao std (3.3 points on the coarse
    # mesh, whose noise-free torsion peak is 20.9 %) a ±6-point window holds 81 % of the runs
    assert counts["bending_ok"] >= 8 and counts["torsion_ok"] >= 6 and counts["converged"] == 10


def test_seed_and_worker_counts_are_option_errors(tmp_path):
    with pytest.raises(OptionError, match=r"n_seeds = 0: must be an integer >= 1"):
        realisation_seeds(1, 0)
    with pytest.raises(OptionError, match=r"n_seeds = -1: must be an integer >= 0"):
        run_seeds_study(n_seeds=-1)
    with pytest.raises(OptionError, match=r"n_jobs = 0: must be an integer >= 1 \(worker processes"):
        run_seeds_study(n_seeds=2, n_jobs=0)
    with pytest.raises(OptionError, match=r"n_jobs = 1.5"):
        study.run_z24_study(tmp_path / "out", seeds=2, n_jobs=1.5)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # four realisations (~60 s)
def test_seeds_study_does_not_depend_on_the_worker_count():
    """Two realisations in this process and on two loky workers: the same numbers (each runs
    with one BLAS thread wherever it runs)."""
    s = study.Z24StudySettings(seed=5, weight_rule="fixed", refine_levels=0, joint=False)
    one, two = (run_seeds_study(s, 2, n_jobs=n_jobs) for n_jobs in (1, 2))
    assert [run.seed for run in one.runs] == [run.seed for run in two.runs] == [5, 7]
    for a, b in zip(one.runs, two.runs):
        assert a.peaks == b.peaks and a.secondary == b.secondary
        for prop in ("E", "G"):
            np.testing.assert_array_equal(a.fields[prop], b.fields[prop])
            np.testing.assert_array_equal(a.node_std[prop], b.node_std[prop])
    for ra, rb in zip(one.node_rows(), two.node_rows(), strict=True):
        assert ra.keys() == rb.keys()
        for key, value in ra.items():
            assert value == rb[key] or (isinstance(value, float) and np.isnan(value) and np.isnan(rb[key])), key


def test_secondary_test_judges_the_functions_away_from_the_crack(single):
    """Seed 1 (refined mesh): the family is every free function whose hat lies wholly outside
    38–50 m, the threshold the posterior's max-z quantile widened by the model error, and no
    secondary loss is flagged."""
    s = study.Z24StudySettings()
    test = secondary_test(single.stage2, single.uncertainty2, s)
    stage = single.stage2
    for name in test["tested"]:
        prop, x = name.split(" at ")[0], float(name.split(" at ")[1].rstrip(" m"))
        nodes = stage.fields[prop].nodes
        j = int(np.argmin(np.abs(nodes - x)))
        assert nodes[j + 1] <= s.crack_centre - s.crack_half_width or nodes[j - 1] >= s.crack_centre + s.crack_half_width
    assert "E at 7.25 m" in test["tested"] and not any("43.5" in name for name in test["tested"])
    assert test["model_error"] == 0.4 and test["threshold"] > 2.0 * np.sqrt(1.16)
    assert not test["rejected"] and test["flagged"] == [] and test["max_z"] < test["threshold"]
