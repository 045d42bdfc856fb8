"""The shape weight chosen from the data: variance-component estimation (issue 20)."""

from __future__ import annotations

import numpy as np
import pytest

from frfdd.errors import FrfddError
from frfdd.studies import z24 as study
from frfdd.updating.variance_weights import linearised_weight
from frfdd.updating.uncertainty import VarianceComponents, variance_components

import z24_runs  # the bridge runs shared by the bridge test modules (once per session)

SIGMA = {"frequencies": 0.014, "shapes": 0.02}  # the bridge's: 2 σ_f and σ_s
ROWS = {"frequencies": 12, "shapes": 300}


def _draw(seed: int, n: int = 6):
    """A linear problem with two groups of known noise: few precise-ish rows and many noisier."""
    rng = np.random.default_rng(seed)
    A = {name: rng.normal(size=(m, n)) * (1.0 if name == "frequencies" else 0.1) for name, m in ROWS.items()}
    x = rng.normal(size=n)
    y = {name: A[name] @ x + SIGMA[name] * rng.normal(size=ROWS[name]) for name in ROWS}
    return A, y


def _iterate(A, y, w_s: float, rounds: int = 200):
    """Förstner's iteration on the exact linear fit: w_s ← σ̂_f / σ̂_s (w_f = 1) to its fixed point."""
    rows = np.arange(sum(ROWS.values()))
    groups_rows = {"frequencies": rows[:ROWS["frequencies"]], "shapes": rows[ROWS["frequencies"]:]}
    for _ in range(rounds):
        J = np.vstack([A["frequencies"], w_s * A["shapes"]])
        b = np.r_[y["frequencies"], w_s * y["shapes"]]
        r = J @ np.linalg.lstsq(J, b, rcond=None)[0] - b
        vc = variance_components(r, J, {"frequencies": (groups_rows["frequencies"], 1.0),
                                        "shapes": (groups_rows["shapes"], w_s)})
        new = vc.weight("shapes", "frequencies")
        if abs(new / w_s - 1.0) < 1e-10:
            return new, vc, r, J, groups_rows
        w_s = new
    raise AssertionError("no fixed point")


def test_variance_components_recover_known_variances_of_a_linear_fit():
    """Two groups, σ = 0.014 (12 rows) and 0.02 (300 rows), 6 parameters, 400 fixed seeds: the
    iterated estimate's variances are unbiased (mean ratio to the truth within 0.04 of 1:
    measured 1.011 and 1.004; the 12-row group's ratio has the chance spread of χ² on its 7.1
    degrees of freedom, measured std 0.55 against √(2/7.1) = 0.53), and the fixed point does not
    depend on the start (w_s 0.01 or 10).  The weight w_s = σ̂_f/σ̂_s: median 0.684 (truth 0.7),
    std 0.19 — the price of estimating the frequencies' accuracy from 12 rows."""
    ratios = {name: [] for name in ROWS}
    redundancy = []
    for seed in range(400):
        A, y = _draw(seed)
        w, vc, *_ = _iterate(A, y, 0.7)
        for name in ROWS:
            ratios[name].append(vc.variances[vc.groups.index(name)] / SIGMA[name] ** 2)
        redundancy.append(vc.redundancy[0])
        assert vc.redundancy.sum() == pytest.approx(sum(ROWS.values()) - 6, abs=1e-9)  # m − n in all
        if seed < 5:
            assert _iterate(A, y, 0.01)[0] == pytest.approx(w, rel=1e-8)
            assert _iterate(A, y, 10.0)[0] == pytest.approx(w, rel=1e-8)
    assert np.mean(ratios["frequencies"]) == pytest.approx(1.0, abs=0.04)
    assert np.mean(ratios["shapes"]) == pytest.approx(1.0, abs=0.04)
    dof = np.mean(redundancy)
    assert 5.0 < dof < 9.0
    assert np.std(ratios["frequencies"]) == pytest.approx(np.sqrt(2.0 / dof), rel=0.2)
    # the weight itself: σ_f/σ_s = 0.7 on average (the estimate of a ratio of variances is skewed)
    weights = [np.sqrt(f / s) * SIGMA["frequencies"] / SIGMA["shapes"]
               for f, s in zip(ratios["frequencies"], ratios["shapes"])]
    assert np.median(weights) == pytest.approx(0.7, rel=0.1)


def test_linearised_weight_is_the_fixed_point_for_a_linear_fit():
    """On a linear problem the linearised iteration from any weight's fit gives the exact fixed point."""
    A, y = _draw(3)
    w, vc, *_ = _iterate(A, y, 0.7)
    J = np.vstack([A["frequencies"], 0.1 * A["shapes"]])  # the fit with another weight
    b = np.r_[y["frequencies"], 0.1 * y["shapes"]]
    r = J @ np.linalg.lstsq(J, b, rcond=None)[0] - b
    rows = np.arange(r.size)
    groups = {"frequencies": (rows[:12], np.ones(12)), "shapes": (rows[12:], np.full(300, 0.1))}
    got, components = linearised_weight(r, J, groups, tol=1e-10)
    assert got == pytest.approx(w, rel=1e-6)
    np.testing.assert_allclose(components.variances, vc.variances, rtol=1e-6)


def test_variance_components_check_their_input():
    J = np.ones((4, 1))
    with pytest.raises(FrfddError, match="do not match"):
        variance_components(np.zeros(3), J, {"a": ([0], 1.0)})
    with pytest.raises(FrfddError, match="weight <= 0"):
        variance_components(np.zeros(4), J, {"a": ([0, 1], 0.0)})
    a = VarianceComponents(("f", "s"), np.ones(2), np.ones(2), np.ones(2, dtype=int))
    assert (a + a).variances.tolist() == [1.0, 1.0]
    with pytest.raises(FrfddError, match="cannot pool"):
        a + VarianceComponents(("s", "f"), np.ones(2), np.ones(2), np.ones(2, dtype=int))


def test_weight_rule_setting_is_checked():
    s = study.Z24StudySettings()
    assert s.weight_rule == "discrepancy"
    assert s.with_values(weight_rule="fixed").weight_rule == "fixed"
    with pytest.raises(FrfddError, match="weight_rule"):
        s.with_values(weight_rule="l-curve")


@pytest.mark.slow  # three bridge studies (40-50 s): the default suite keeps the other weight tests
def test_bridge_weight_does_not_depend_on_the_start():
    """Seed 1 (refinement kept): from the stated accuracies' weight (0.7) or from 0.05 the
    estimate reaches the same weight (0.715, measured: the misfit says 0.70 % frequencies and
    1.96 % shapes against the stated 0.7 % and 2 %) and the same identified fields (peaks equal
    within 1e-6); a fixed 0.05 gives another fit (bending 46.3 % at 47.1 m, torsion 33.7 %)."""
    default = z24_runs.simulated(1)
    low = z24_runs.simulated(1, shape_weight=0.05)
    fixed = z24_runs.simulated(1, shape_weight=0.05, weight_rule="fixed")
    for run in (default, low):
        weights = run.stage2.weights
        assert weights.rule == "discrepancy" and weights.converged
        assert weights.shape_weight == pytest.approx(0.715, abs=0.005)
        assert weights.freq_std == pytest.approx(0.0070, abs=0.0003)
        assert weights.shape_std == pytest.approx(0.0196, abs=0.0003)
        assert run.stage2.problem.w_s == weights.shape_weight == run.stage1.problem.w_s
    assert low.sequential[0].weights.rounds[0] == 0.05
    for key, value in default.peaks.items():
        assert low.peaks[key] == pytest.approx(value, abs=2e-3), key
    assert fixed.stage2.problem.w_s == 0.05 and fixed.stage2.weights.rule == "fixed"
    assert abs(fixed.peaks["torsion_peak"] - default.peaks["torsion_peak"]) > 0.01


def test_shape_ratios_are_whitened_at_the_model_shapes():
    """whiten_from = "model": the whitening and the ratios' noise covariance come from the fitted
    model's shapes, not the noisy measured ones, so the posterior's noise model is the whitened
    identity (w_s σ_s)² I and the weights do not correlate with the noise."""
    from frfdd.dynamics.mac import mac
    from frfdd.updating.uncertainty import residual_noise_covariance

    run = z24_runs.simulated(1)
    problem = run.stage2.problem
    assert study.Z24StudySettings().whiten_from == "model" and problem.noise_shapes is not None
    for measured, model in zip(problem.measured, problem.noise_shapes):
        assert not np.allclose(measured.shape, model)
        assert mac(measured.shape[:, None], model[:, None])[0, 0] > 0.99
    sigma = residual_noise_covariance(problem, freq_std=0.007, shape_std=0.02)
    groups = problem.residual_groups()
    shapes = groups["shapes"][0]
    np.testing.assert_allclose(sigma[np.ix_(shapes, shapes)], (problem.w_s * 0.02) ** 2 * np.eye(shapes.size),
                               atol=1e-12)
    np.testing.assert_allclose(np.diag(sigma)[groups["frequencies"][0]], (2 * 0.007) ** 2)


@pytest.mark.slow  # two more bridge studies (~20 s): for the suite's time
def test_posterior_uses_the_misfits_accuracy_when_the_weight_is_estimated():
    """posterior_noise: with the weight from the data the posterior assumes per group the larger
    of the stated accuracy and the misfit's own (default "larger"; seed 1: 0.70 % and 1.96 %
    estimated, so the stated 0.7 % and 2 % stand) or the misfit's own ("misfit"); with a fixed
    weight the stated ones.  The band scales with them."""
    from frfdd.studies.z24_stages import posterior_accuracy, stage_uncertainty

    s = study.Z24StudySettings()
    assert s.posterior_noise == "larger"
    with pytest.raises(FrfddError, match="posterior_noise"):
        s.with_values(posterior_noise="estimated")
    run = z24_runs.simulated(1)
    estimate = (run.stage2.weights.freq_std, run.stage2.weights.shape_std)
    assert posterior_accuracy(run.stage2, s) == (max(0.007, estimate[0]), max(0.02, estimate[1]))
    s = s.with_values(posterior_noise="misfit")
    f, sh = posterior_accuracy(run.stage2, s)
    assert (f, sh) == estimate
    assert posterior_accuracy(run.stage2, s.with_values(posterior_noise="stated")) == (0.007, 0.02)
    fixed = z24_runs.simulated(1, shape_weight=0.05, weight_rule="fixed")
    assert posterior_accuracy(fixed.stage2, s) == (0.007, 0.02)
    sequential = run.sequential[1]  # the sequential stage 2: the pair's estimate
    f, sh = posterior_accuracy(sequential, s)
    ratio = stage_uncertainty(sequential, s).std / stage_uncertainty(sequential, s.with_values(
        posterior_noise="stated")).std
    assert min(f / 0.007, sh / 0.02) - 1e-9 <= np.nanmin(ratio) <= np.nanmax(ratio) <= max(f / 0.007, sh / 0.02) + 1e-9
