"""The generic pieces of a staged modal identification (frfdd.updating.staged, variance_weights,
familywise), each checked on a model that is not the bridge against an independent path:
a spring chain with finite differences, linear least squares with their closed forms, and
normal draws with the Šidák threshold."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from frfdd.dynamics.modes import normal_modes
from frfdd.errors import FrfddError
from frfdd.fe.model import ElementMatrices
from frfdd.system import System
from frfdd.updating import (
    DamageFunctions,
    MeasuredMode,
    ModalFitProblem,
    TrustRegionResult,
    correction_model,
)
from frfdd.updating.familywise import familywise_test, max_z_threshold
from frfdd.updating.staged import (
    free_mask,
    refinement_support,
    select_functions,
    sequential_jacobian,
    upstream_jacobian,
)
from frfdd.updating.uncertainty import residual_noise_covariance, shape_ratio_covariance
from frfdd.updating.variance_weights import (
    FIXED,
    WEIGHT_TOL,
    fit_with_weight_rule,
    linearised_weight,
    settle_weight,
    stacked_groups,
    whiten_at,
)

N = 8  # springs (the first to ground) and masses of the chain
CENTRES = np.arange(N) + 0.5  # element centres, m
UNIT = np.array([[1.0, -1.0], [-1.0, 1.0]])


def _parts(stiffness: np.ndarray) -> list[ElementMatrices]:
    """Per spring, its stiffness block in the chain's DOFs (spring 0 grounds mass 0)."""
    parts = [ElementMatrices(np.array([0]), np.array([[stiffness[0]]]), np.zeros((1, 1)))]
    parts += [ElementMatrices(np.array([e - 1, e]), stiffness[e] * UNIT, np.zeros((2, 2))) for e in range(1, N)]
    return parts


def _chain(stiffness: np.ndarray) -> System:
    K = np.zeros((N, N))
    for part in _parts(stiffness):
        K[np.ix_(part.dofs, part.dofs)] += part.K
    return System(M=np.diag(np.linspace(1.0, 2.0, N)), K=K, dofs=[f"{j + 1}:ux" for j in range(N)])


K0 = 1000.0 * (1.0 + 0.1 * np.cos(np.arange(N)))  # N/m
FIRST = DamageFunctions(CENTRES, np.linspace(0.0, N, 5))  # the earlier stage's 5 functions
SECOND = DamageFunctions(CENTRES, np.linspace(0.0, N, 3), held_zero=(0,))  # the later stage's 2
OBSERVE = np.eye(N)[::2]  # four of the eight masses measured


def _measured(stiffness: np.ndarray, n_modes: int, seed: int) -> list[MeasuredMode]:
    rng = np.random.default_rng(seed)
    modes = normal_modes(_chain(stiffness), n=n_modes)
    out = []
    for k in range(n_modes):
        shape = OBSERVE @ modes.shapes[:, k]
        out.append(MeasuredMode(float(modes.freqs[k] * (1 + 0.003 * rng.standard_normal())),
                                shape + 0.01 * np.abs(shape).max() * rng.standard_normal(shape.size)))
    return out


def _second_stage(a_start: np.ndarray, p1: np.ndarray, measured, transforms=None) -> ModalFitProblem:
    """The later stage's fit: it starts at the earlier stage's result ``K₀ (1 − a)(1 − N₁ p₁)``."""
    start = K0 * (1 - a_start) * (1 - FIRST.corrections(p1))
    linear, names = correction_model(_chain(start), {"k": _parts(start)}, {"k": SECOND})
    return ModalFitProblem(linear, names, OBSERVE, measured, shape_weight=0.5, shape_transforms=transforms)


def test_upstream_jacobian_matches_finite_differences_of_the_later_stage():
    """∂r₂/∂p₁ of the later stage's residuals at its estimate p₂, against central differences of
    r₂ with the earlier stage's result moved (the later stage rebuilt on it), and the stacked
    Jacobian of both stages."""
    a_start = 0.05 * np.sin(np.arange(N))
    p1, p2 = np.array([0.02, -0.05, 0.1, 0.0, 0.04]), np.array([0.15, -0.05])
    measured = _measured(K0 * (1 - FIRST.corrections(p1)) * (1 - SECOND.corrections(p2)) * (1 - a_start), 3, 1)
    problem = _second_stage(a_start, p1, measured)
    whiten_at(problem, p2)  # the weighting is part of the residual: differences keep it fixed
    final = K0 * (1 - a_start) * (1 - FIRST.corrections(p1)) * (1 - SECOND.corrections(p2))
    parts = _parts(K0 * (1 - a_start) * (1 - SECOND.corrections(p2)))
    J21 = upstream_jacobian(problem, _chain(final), {"k": parts}, {"k": FIRST}, n_prior=2)
    assert J21.shape == (problem.n_residuals + 2, FIRST.n_functions) and not J21[-2:].any()
    h = 1e-6
    for j in range(FIRST.n_functions):
        step = np.eye(FIRST.n_functions)[j] * h
        plus = _second_stage(a_start, p1 + step, measured, problem.shape_transforms)(p2)[0]
        minus = _second_stage(a_start, p1 - step, measured, problem.shape_transforms)(p2)[0]
        np.testing.assert_allclose(J21[:-2, j], (plus - minus) / (2 * h), rtol=1e-5, atol=1e-7)
    J1, J2 = np.ones((4, 5)), problem(p2)[1]
    J = sequential_jacobian(J1, J2, J21[:-2])
    assert J.shape == (4 + J2.shape[0], 7) and not J[:4, 5:].any()
    np.testing.assert_array_equal(J[4:, :5], J21[:-2])
    with pytest.raises(FrfddError, match="does not fit"):
        sequential_jacobian(J1, J2, J21[:-2, :4])


def test_whiten_at_gives_the_ratios_unit_noise_at_the_model_shapes():
    """Whitened at the model's shapes, the ratios' noise covariance evaluated there is
    (w_s σ_s)² I; the transforms whiten the hand-computed ρ²(I + q qᵀ) of those shapes."""
    measured = _measured(K0, 3, 2)
    problem = _second_stage(np.zeros(N), np.zeros(5), measured)
    whiten_at(problem, np.zeros(2))
    modes = normal_modes(_chain(K0), n=3)
    for k, (T, shape) in enumerate(zip(problem.shape_transforms, problem.noise_shapes)):
        true_shape = OBSERVE @ modes.shapes[:, k]
        assert abs(abs(shape @ true_shape) / (np.linalg.norm(shape) * np.linalg.norm(true_shape)) - 1) < 1e-12
        np.testing.assert_allclose(T @ shape_ratio_covariance(shape, problem.references[k]) @ T.T, np.eye(N // 2 - 1),
                                   atol=1e-10)
    sigma = residual_noise_covariance(problem, freq_std=0.003, shape_std=0.01)
    rows = problem.residual_groups()["shapes"][0]
    np.testing.assert_allclose(sigma[np.ix_(rows, rows)], (0.5 * 0.01) ** 2 * np.eye(rows.size), atol=1e-14)


def test_select_functions_holds_the_undetermined_against_the_closed_form():
    """A linear fit whose last two columns nearly coincide: the Gauss–Markov std from
    (Jᵀ Σ⁻¹ J)⁻¹ by hand names the one to hold; after it the rest are determined."""
    rng = np.random.default_rng(4)
    A = rng.normal(size=(12, 4))
    A[:, 3] = A[:, 2] + 1e-3 * rng.normal(size=12)
    sigma = 0.05**2 * np.eye(12)

    def evaluate(active):
        return A[:, active], sigma, [f"c{j}" for j in active], range(len(active))

    def hold(active, k, std):
        return [j for i, j in enumerate(active) if i != k], {"column": active[k], "std": std}

    def by_hand(active):
        return np.sqrt(np.diag(np.linalg.inv(A[:, active].T @ np.linalg.inv(sigma) @ A[:, active])))

    state, rows = select_functions([0, 1, 2, 3], evaluate, hold, resolution=0.1)
    expected = int(np.argmax(by_hand([0, 1, 2, 3])))
    assert [row["column"] for row in rows] == [expected] and state == [j for j in range(4) if j != expected]
    assert rows[0]["std"] == pytest.approx(by_hand([0, 1, 2, 3])[expected], rel=1e-8) and rows[0]["std"] > 1.0
    assert by_hand(state).max() <= 0.1
    # only the candidates may be held; none left: nothing to hold
    assert select_functions([0, 1, 2, 3], lambda a: (A[:, a], sigma, list(map(str, a)), []), hold)[1] == []
    np.testing.assert_array_equal(free_mask(np.array([-0.5, 0.0, 0.9 - 1e-12]), -0.5, 0.9), [False, True, False])


def test_refinement_support_is_the_chi_square_of_nested_linear_fits():
    """Nested linear fits, the finer with 3 more columns that only fit noise: Δχ² is exactly the
    projection of the noise on the added columns (closed form), its mean 3 and p < 0.05 in 5 %
    of 4000 draws (measured 5.5 %, mean 3.04)."""
    rng = np.random.default_rng(7)
    coarse, extra = rng.normal(size=(30, 2)), rng.normal(size=(30, 3))
    fine = np.hstack([coarse, extra])
    sigma = 0.2
    noise = sigma**2 * np.eye(30)
    deltas, small = [], 0
    for _ in range(4000):
        y = coarse @ np.array([1.0, -2.0]) + sigma * rng.normal(size=30)
        residual = [X @ np.linalg.lstsq(X, y, rcond=None)[0] - y for X in (coarse, fine)]
        support = refinement_support(residual[0], noise, residual[1], noise, 3)
        deltas.append(support["delta_chi2"])
        small += support["p_value"] < 0.05
    P = [X @ np.linalg.pinv(X) for X in (coarse, fine)]
    np.testing.assert_allclose(deltas[-1], y @ (P[1] - P[0]) @ y / sigma**2, rtol=1e-9)
    assert np.mean(deltas) == pytest.approx(3.0, abs=0.15)
    assert small / 4000 == pytest.approx(0.05, abs=0.01)
    assert np.isnan(refinement_support(residual[0], noise, residual[0], noise, 0)["p_value"])


class _LinearGroups:
    """A linear least-squares problem with a frequency and a shape group, the attributes of a
    ModalFitProblem the weight rule reads."""

    def __init__(self, seed: int):
        rng = np.random.default_rng(seed)
        self.A_f, self.A_s = rng.normal(size=(12, 6)), 0.1 * rng.normal(size=(300, 6))
        x = rng.normal(size=6)
        self.y_f = self.A_f @ x + 0.014 * rng.normal(size=12)
        self.y_s = self.A_s @ x + 0.02 * rng.normal(size=300)
        self.w_f, self.w_s = 1.0, 0.1
        self.shape_transforms = self.noise_shapes = None
        self.n_residuals = 312

    def residual_groups(self, offset: int = 0):
        rows = offset + np.arange(312)
        return {"frequencies": (rows[:12], self.w_f), "shapes": (rows[12:], self.w_s)}

    def solve(self, p0: np.ndarray) -> TrustRegionResult:
        J = np.vstack([self.A_f, self.w_s * self.A_s])
        b = np.r_[self.y_f, self.w_s * self.y_s]
        p = np.linalg.lstsq(J, b, rcond=None)[0]
        r = J @ p - b
        return TrustRegionResult(p, 0.5 * float(r @ r), True, 1, [], r, J)


def _forstner(problem: _LinearGroups, w_s: float) -> float:
    """Förstner's iteration on the exact linear fit, w_s ← σ̂_f/σ̂_s, by the closed-form hat matrix."""
    for _ in range(500):
        J = np.vstack([problem.A_f, w_s * problem.A_s])
        b = np.r_[problem.y_f, w_s * problem.y_s]
        H = J @ np.linalg.pinv(J)
        r = H @ b - b
        var_f = np.sum(r[:12] ** 2) / (12 - np.trace(H[:12, :12]))
        var_s = np.sum((r[12:] / w_s) ** 2) / (300 - np.trace(H[12:, 12:]))
        new = np.sqrt(var_f / var_s)
        if abs(new / w_s - 1) < 1e-12:
            return new
        w_s = new
    raise AssertionError("no fixed point")


def test_weight_rule_reaches_foerstners_fixed_point_on_a_linear_fit():
    """fit_with_weight_rule and settle_weight (from w_s = 0.1) end at the fixed point of the
    closed-form iteration; a fixed rule keeps the start."""
    problem = _LinearGroups(3)
    truth = _forstner(problem, 0.7)
    result, estimate = fit_with_weight_rule([problem], problem.solve, np.zeros(6), rule="discrepancy", start=0.1)
    assert estimate.converged and estimate.rounds[0] == 0.1
    assert estimate.shape_weight == pytest.approx(truth, rel=WEIGHT_TOL)
    assert estimate.freq_std == pytest.approx(0.5 * np.sqrt(estimate.components.variances[0]))
    problem.w_s = 0.1

    def weigh(fit):
        return linearised_weight(fit.residual, fit.jacobian, stacked_groups([problem]))

    def refit(fit, weight):
        problem.w_s = weight
        return problem.solve(fit.p)

    fit, settled = settle_weight(problem.solve(np.zeros(6)), weigh, refit, 0.1)
    assert settled.converged and settled.shape_weight == pytest.approx(truth, rel=WEIGHT_TOL)
    problem.w_s = 0.1
    _, fixed = fit_with_weight_rule([problem], problem.solve, np.zeros(6), rule=FIXED, start=0.3)
    assert fixed.shape_weight == 0.3 and fixed.components is None and np.isnan(fixed.freq_std)


def test_max_z_threshold_is_sidaks_for_independent_and_one_for_identical_parameters():
    """Independent: Φ⁻¹(1 − (1 − (1 − α)^(1/k))/2) two-sided, Φ⁻¹((1 − α)^(1/k)) one-sided
    (Šidák, exact); identical parameters are one test; correlated ones lie between and the
    Bonferroni threshold above."""
    for k in (3, 10):
        sidak = norm.isf((1 - 0.95 ** (1 / k)) / 2)
        assert max_z_threshold(np.eye(k)) == pytest.approx(sidak, abs=0.02)
        assert max_z_threshold(np.eye(k), alternative="greater") == pytest.approx(norm.ppf(0.95 ** (1 / k)), abs=0.02)
    assert max_z_threshold(np.ones((6, 6))) == pytest.approx(1.96, abs=0.02)
    assert max_z_threshold(np.ones((6, 6)), alternative="greater") == pytest.approx(1.645, abs=0.02)
    R = 0.6 ** np.abs(np.subtract.outer(np.arange(8), np.arange(8)))
    c = max_z_threshold(R)
    assert norm.isf(0.025) < c < max_z_threshold(np.eye(8))
    t = familywise_test(np.zeros(8), R, range(8))
    assert t.threshold == pytest.approx(c) and t.bonferroni > c and not t.rejected
    for bad in (dict(alternative="less"), dict(level=1.5)):
        with pytest.raises(FrfddError, match="alternative|level"):
            max_z_threshold(R, **bad)


def test_familywise_test_flags_by_chance_at_its_level():
    """Correlated estimates (AR(1), ρ = 0.6, unequal std) drawn without any change: the family is
    flagged in 5 % of 4000 draws (measured 5.3 % two-sided, 4.9 % one-sided), against 25 % for
    the pointwise 2σ rule; a parameter held (NaN) is left out; a shift of 4σ is found."""
    rng = np.random.default_rng(11)
    std = np.linspace(0.02, 0.06, 8)
    R = 0.6 ** np.abs(np.subtract.outer(np.arange(8), np.arange(8)))
    C = R * np.outer(std, std)
    draws = rng.multivariate_normal(np.zeros(8), C, size=4000)
    for alternative in ("two-sided", "greater"):
        c = familywise_test(np.zeros(8), C, range(8), alternative=alternative).threshold
        score = draws / std if alternative == "greater" else np.abs(draws / std)
        assert np.mean(score.max(axis=1) > c) == pytest.approx(0.05, abs=0.01)
    assert np.mean(np.abs(draws / std).max(axis=1) > 2.0) > 0.2
    held = C.copy()
    held[2, :] = held[:, 2] = np.nan
    shifted = draws[0] + 4 * std * (np.arange(8) == 5)
    t = familywise_test(shifted, held, range(8), alternative="greater")
    assert 2 not in t.tested and 5 in t.flagged and t.p_value < 0.05
    with pytest.raises(FrfddError, match="out of range"):
        familywise_test(np.zeros(8), C, [8])


def test_model_error_scales_the_threshold_and_bounds_a_bias():
    """model_error γ: the covariance C (1 + γ²), so the threshold on z is √(1 + γ²) times the
    noise-only one; a bias of γ/2 σ in one of eight independent estimates is then flagged less
    often than α (measured over 4000 draws)."""
    R = np.eye(8)
    plain = familywise_test(np.zeros(8), R, range(8), alternative="greater")
    wide = familywise_test(np.zeros(8), R, range(8), alternative="greater", model_error=0.5)
    assert wide.threshold == pytest.approx(np.sqrt(1.25) * plain.threshold, rel=1e-12)
    assert wide.bonferroni == pytest.approx(np.sqrt(1.25) * plain.bonferroni, rel=1e-12) and wide.model_error == 0.5
    z = np.random.default_rng(5).standard_normal((4000, 8)) + 0.25 * (np.arange(8) == 0)
    assert np.mean(z.max(axis=1) > wide.threshold) < 0.05 < np.mean(z.max(axis=1) > plain.threshold)
    with pytest.raises(FrfddError, match="model_error"):
        familywise_test(np.zeros(8), R, range(8), model_error=-0.1)
