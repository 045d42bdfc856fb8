"""The shape weight of the bridge study chosen from the data (variance-component estimation).

``weight_rule = "discrepancy"`` (the default of :class:`~frfdd.studies.z24_settings.Z24StudySettings`).
The criterion: each group of residuals — the frequencies and the (whitened) shape ratios — has a
weighted sum of squares equal to its share of the redundancy, in units of one common variance
(Helmert/Förstner variance-component estimation,
:func:`frfdd.updating.uncertainty.variance_components`): with ``w_f = 1`` the shape weight is
``w_s = σ̂_f / σ̂_s``, ``σ̂_g² = ‖e_g‖² / (m_g − tr H_gg)`` of the unweighted residuals ``e_g``.
The weight is a fixed point of the fit: :func:`linearised_weight` finds the fixed point of the fit
linearised at the current estimate (no model evaluations), the fit is repeated with it from the
previous estimate, and this stops when the weight changes by less than :data:`WEIGHT_TOL`
(relative; 1–3 fits from any start).  The start is the user's ``shape_weight`` (``"noise"``:
the stated accuracies' ``2 σ_f / σ_s``); the fixed point does not depend on it.  The misfit's
own accuracies, ``σ̂_f / 2`` (relative frequency std) and ``σ̂_s`` (shape std, of the largest
component), are a check of the stated ones.

One stage's 4–5 frequencies leave only 2–3 degrees of freedom for their variance, too few for
a stable estimate (seed 1: stage 1 alone 0.23, stage 2 alone 1.4, both together 0.68), so the
weight is estimated from both stages as one fit: :func:`settle_sequential_weight` for the
sequential stages (residuals ``[r₁; r₂]``, Jacobian ``[[J₁, 0], [∂r₂/∂p₁, J₂]]``, about 6
degrees of freedom), then again in the joint fit (``run_joint`` of :mod:`frfdd.studies.z24_stages`).

``weight_rule = "fixed"``: ``shape_weight`` as given (the behaviour before the rule).

:func:`whiten_at` evaluates the shape ratios' whitening at the model's shapes instead of the
noisy measured ones (``whiten_from = "model"``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from frfdd.updating import ModalFitProblem, TrustRegionResult
from frfdd.updating.uncertainty import VarianceComponents, shape_whitening, variance_components

__all__ = ["DISCREPANCY", "FIXED", "MAX_ROUNDS", "STEP_TOL", "WEIGHT_RULES", "WEIGHT_TOL", "WeightEstimate",
           "fit_with_weight_rule", "linearised_weight", "pair_weight", "settle_sequential_weight", "stacked_groups",
           "whiten_at"]

DISCREPANCY, FIXED = "discrepancy", "fixed"
WEIGHT_RULES = (DISCREPANCY, FIXED)
#: Stop when the shape weight changes by less than this (relative) between two rounds.
WEIGHT_TOL = 2e-3
#: Stop reweighting when no multiplier moves by more than this between two fits.
STEP_TOL = 2e-3
#: Largest number of fits per weight estimate.
MAX_ROUNDS = 8


@dataclass(frozen=True, eq=False)
class WeightEstimate:
    """The shape weight a fit used and how it was found.

    Attributes
    ----------
    rule
        ``"discrepancy"`` or ``"fixed"``.
    start, shape_weight
        The shape weight of the first round and of the final fit (``w_f = 1``).
    components
        Variance components at the final fit (both stages' residuals where estimated for the
        pair or the joint fit), or None for a fixed weight.
    rounds
        The shape weight of every round (the last is ``shape_weight``).
    converged
        The weight changed by less than :data:`WEIGHT_TOL` in the last round (always True for ``"fixed"``).
    """

    rule: str
    start: float
    shape_weight: float
    components: VarianceComponents | None = None
    rounds: list = field(default_factory=list)
    converged: bool = True

    @property
    def freq_std(self) -> float:
        """The data's relative frequency std estimated from the misfit (``σ̂_f / 2``, as ``λ ∝ f²``)."""
        return 0.5 * self.components.std("frequencies") if self.components is not None else float("nan")

    @property
    def shape_std(self) -> float:
        """The data's shape std (fraction of the largest component) estimated from the misfit
        (whitened shape ratios; without whitening a mean over the ratios' unequal noise)."""
        return self.components.std("shapes") if self.components is not None else float("nan")


def whiten_at(problem: ModalFitProblem, p: np.ndarray) -> None:
    """Whiten ``problem``'s shape ratios at the model's shapes at ``p`` (:meth:`~frfdd.updating.ModalFitProblem.model_shapes`):
    its ``shape_transforms`` and ``noise_shapes`` (the ratios' noise covariance ``ρ²(I + q qᵀ)``
    from a noise-free shape, so the weights do not correlate with the noise they weight)."""
    shapes = problem.model_shapes(p)
    problem.shape_transforms = shape_whitening(shapes, problem.references)
    problem.noise_shapes = shapes


def stacked_groups(problems: Sequence[ModalFitProblem]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The frequency rows of all ``problems`` (stacked in order) one group, their shape rows
    another: ``{"frequencies": (rows, weights), "shapes": (rows, weights)}``."""
    rows = {"frequencies": ([], []), "shapes": ([], [])}
    offset = 0
    for problem in problems:
        for name, (index, weight) in problem.residual_groups(offset).items():
            rows[name][0].append(index)
            rows[name][1].append(np.full(index.size, weight))
        offset += problem.n_residuals
    return {name: (np.concatenate(index), np.concatenate(weight)) for name, (index, weight) in rows.items()}


def linearised_weight(residual: np.ndarray, jacobian: np.ndarray, groups: dict, *,
                      free: np.ndarray | None = None, tol: float = 0.1 * WEIGHT_TOL,
                      max_iter: int = 200) -> tuple[float, VarianceComponents]:
    """The fixed point of variance-component estimation on the fit linearised at ``residual``, ``jacobian``.

    The residual rows are proportional to their weights, so the fit with another shape weight
    ``w`` is, to first order, the Gauss–Newton step from the current estimate with the shape rows
    scaled by ``w / w_used``; its components give the next ``w = w_f σ̂_f / σ̂_s``, repeated until
    it changes by less than ``tol`` (relative).  At a self-consistent fit (the components of the
    fit give its own weight back) it returns that weight: only a nonlinear fit can move it.

    Parameters
    ----------
    residual, jacobian
        At the estimate, made with the weights of ``groups``.
    groups
        ``{"frequencies": (rows, w_f), "shapes": (rows, w_used)}`` (:func:`stacked_groups`);
        ``w_used`` one value for all shape rows.
    free
        Parameters not held at a bound (default all).

    Returns
    -------
    weight, components
        The shape weight (``w_f`` as in ``groups``) and the components of the linearised fit with it.
    """
    r0 = np.asarray(residual, dtype=float)
    J0 = np.asarray(jacobian, dtype=float)
    if free is not None:
        J0 = J0[:, np.asarray(free, dtype=bool)]
    freq_rows, w_f = groups["frequencies"]
    shape_rows, used = groups["shapes"]
    used = float(np.atleast_1d(used)[0])
    weight = used
    for _ in range(max_iter):
        scale = np.ones(r0.size)
        scale[shape_rows] = weight / used
        J, r = scale[:, None] * J0, scale * r0
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        components = variance_components(r + J @ step, J, {"frequencies": (freq_rows, w_f),
                                                           "shapes": (shape_rows, weight)})
        new = components.weight("shapes", "frequencies", float(np.atleast_1d(w_f)[0]))
        if abs(new / weight - 1.0) < tol:
            return new, components
        weight = new
    return weight, components


def fit_with_weight_rule(problems: Sequence[ModalFitProblem], solve: Callable[[np.ndarray], TrustRegionResult],
                         p0: np.ndarray, *, rule: str, start: float,
                         free: Callable[[np.ndarray], np.ndarray] | None = None,
                         reweight: Callable[[np.ndarray], None] | None = None,
                         progress: Callable[[str], None] | None = None) -> tuple[TrustRegionResult, WeightEstimate]:
    """Fit ``problems`` (their shape weights set alike) by ``solve`` under the weight rule.

    ``"discrepancy"``: fit with ``w``, take the weight of :func:`linearised_weight` at the fit,
    refit with it from the previous estimate, until the weight changes by less than
    :data:`WEIGHT_TOL` (the final fit is then its own variance components' fixed point).
    ``reweight`` (e.g. :func:`whiten_at` on each problem) is called at every fit's estimate
    and the fit repeated until the estimate moves by less than :data:`STEP_TOL` (iteratively
    reweighted least squares); the final fit keeps the weighting it was made with.

    Parameters
    ----------
    problems
        The modal fits whose stacked residuals ``solve`` minimises (any prior rows after them);
        their ``w_s`` is set each round.
    solve
        ``p_start → TrustRegionResult`` with the problems' current weights.
    p0
        Start of the first round; each further round starts at the previous result.
    rule
        ``"discrepancy"`` or ``"fixed"`` (the weight ``start`` throughout).
    start
        The shape weight of the first round.
    free
        ``p → mask`` of the parameters not held at a bound (default: all free).
    reweight
        ``p → None``: updates the problems' shape weighting at an estimate.
    progress
        Called with one line per round.

    Returns
    -------
    result, estimate
        The final fit (made with ``estimate.shape_weight``) and the :class:`WeightEstimate`.
    """
    weight = float(start)
    rounds: list[float] = []
    p = np.asarray(p0, dtype=float)
    previous = None
    done = False
    for _ in range(1 if rule == FIXED and reweight is None else MAX_ROUNDS):
        for problem in problems:
            problem.w_s = weight
        result = solve(p)
        rounds.append(weight)
        moved = np.inf if previous is None else float(np.max(np.abs(result.p - previous), initial=0.0))
        saved = [(problem.shape_transforms, problem.noise_shapes) for problem in problems]
        new = weight
        if rule != FIXED:
            new, _ = linearised_weight(result.residual, result.jacobian, stacked_groups(problems),
                                       free=None if free is None else free(result.p))
        done = abs(new / weight - 1.0) < WEIGHT_TOL and (reweight is None or moved < STEP_TOL)
        if progress:
            progress(f"weights: w_s {weight:.4g} → {new:.4g}, estimate moved {moved:.2g}")
        if done or reweight is None and rule == FIXED:
            break
        if reweight is not None:
            reweight(result.p)
        weight, p, previous = new, result.p, result.p
    for problem, (transforms, shapes) in zip(problems, saved):  # the weighting the final fit was made with
        problem.shape_transforms, problem.noise_shapes = transforms, shapes
    if rule == FIXED:
        return result, WeightEstimate(rule, float(start), weight, None, rounds, done or reweight is None)
    components = variance_components(result.residual, result.jacobian, stacked_groups(problems),
                                     free=None if free is None else free(result.p))
    return result, WeightEstimate(rule, float(start), rounds[-1], components, rounds, done)


def pair_weight(bridge, stage1, stage2, settings) -> tuple[float, VarianceComponents]:
    """:func:`linearised_weight` of two sequential stages as one fit: residuals ``[r₁; r₂]``,
    Jacobian ``[[J₁, 0], [∂r₂/∂p₁, J₂]]`` (:func:`~frfdd.studies.z24_stages.upstream_jacobian`),
    the frequencies of both stages one group and their shapes another.  Both stages must have
    been fitted with the same shape weight."""
    from frfdd.studies.z24_stages import _free, upstream_jacobian

    J1, J2 = stage1.result.jacobian, stage2.result.jacobian
    J = np.block([[J1, np.zeros((J1.shape[0], J2.shape[1]))], [upstream_jacobian(bridge, stage1, stage2), J2]])
    r = np.r_[stage1.result.residual, stage2.result.residual]
    free = np.r_[_free(stage1, settings), _free(stage2, settings)]
    return linearised_weight(r, J, stacked_groups([stage1.problem, stage2.problem]), free=free)


def settle_sequential_weight(bridge, stage1, stage2, measured1, measured2, settings, *,
                             progress: Callable[[str], None] | None = None):
    """Refit two sequential stages (stage 1 with soil factors, stage 2 from its state) with the
    shape weight of :func:`pair_weight` until it changes by less than :data:`WEIGHT_TOL`.

    Each refit starts at the previous estimate on the same damage functions (the ones held as
    not determined stay held: that choice does not depend on the weight).  Returns the two
    stages, each with the :class:`WeightEstimate` of the pair.
    """
    from dataclasses import replace

    from frfdd.studies.z24_stages import run_stage

    def refit(stage, start, measured, weight, update_soil):
        new = run_stage(bridge, start, measured, update_soil=update_soil, settings=settings, name=stage.name,
                        functions=stage.fields, select=False, p_start=stage.result.p, shape_weight=weight,
                        weight_rule=FIXED, progress=progress)
        comparison = [{**row, **{key: old[key] for key in ("before_hz", "before_error", "mac_before")}}
                      for row, old in zip(new.comparison, stage.comparison)]
        return replace(new, comparison=comparison, dropped=stage.dropped)

    start = weight = stage1.problem.w_s
    rounds = [weight]
    converged = False
    for _ in range(MAX_ROUNDS):
        new, components = pair_weight(bridge, stage1, stage2, settings)
        if progress:
            progress(f"  stages 1 + 2, weights: w_s {weight:.4g} → {new:.4g}")
        if abs(new / weight - 1.0) < WEIGHT_TOL:
            converged = True
            break
        weight = new
        stage1 = refit(stage1, stage1.start, measured1, weight, True)
        stage2 = refit(stage2, stage1.state, measured2, weight, False)
        rounds.append(weight)
    if not converged:
        _, components = pair_weight(bridge, stage1, stage2, settings)
    estimate = WeightEstimate(DISCREPANCY, float(start), float(weight), components, rounds, converged)
    return replace(stage1, weights=estimate), replace(stage2, weights=estimate)
