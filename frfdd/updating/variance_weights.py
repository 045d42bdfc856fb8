"""Group weights of a modal fit chosen from the data (variance-component estimation).

A modal fit (:class:`~frfdd.updating.ModalFitProblem`) weighs its frequency residuals by
``w_f`` and its shape residuals by ``w_s``.  The criterion here: each group of residuals has a
weighted sum of squares equal to its share of the redundancy, in units of one common variance
(Helmert/Förstner variance-component estimation,
:func:`frfdd.updating.uncertainty.variance_components`).  With ``w_f = 1`` the shape weight is
``w_s = σ̂_f / σ̂_s``, ``σ̂_g² = ‖e_g‖² / (m_g − tr H_gg)`` of the unweighted residuals ``e_g``.

The weight is a fixed point of the fit: :func:`linearised_weight` finds the fixed point of the
fit linearised at the current estimate (no model evaluations), :func:`fit_with_weight_rule`
repeats the nonlinear fit with it from the previous estimate until the weight changes by less
than :data:`WEIGHT_TOL` (relative).  :func:`settle_weight` is the same fixed-point loop for any
refit (e.g. several sequential stages estimated as one fit, their Jacobian from
:func:`frfdd.updating.staged.sequential_jacobian`): few frequencies per stage leave too few
degrees of freedom for a stable estimate of their variance, the stages together more.

:func:`whiten_at` evaluates the shape ratios' whitening at the model's shapes instead of the
noisy measured ones, so the weights do not correlate with the noise they weight.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from frfdd.updating.modal_fit import ModalFitProblem
from frfdd.updating.trust_region import TrustRegionResult
from frfdd.updating.uncertainty import (
    VarianceComponents,
    shape_whitening,
    variance_components,
)

__all__ = ["DISCREPANCY", "FIXED", "MAX_ROUNDS", "STEP_TOL", "WEIGHT_RULES", "WEIGHT_TOL", "WeightEstimate",
           "fit_with_weight_rule", "linearised_weight", "settle_weight", "stacked_groups", "whiten_at"]

DISCREPANCY, FIXED = "discrepancy", "fixed"
#: The weight rules: estimated from the data (variance components) or fixed as given.
WEIGHT_RULES = (DISCREPANCY, FIXED)
#: Stop when the shape weight changes by less than this (relative) between two rounds.
WEIGHT_TOL = 2e-3
#: Stop reweighting when no parameter moves by more than this (parameter units) between two fits.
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
        The shape weight of the first round and of the final fit (``w_f = 1``; dimensionless).
    components
        Variance components at the final fit, or None for a fixed weight.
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
    """Whiten ``problem``'s shape ratios at the model's shapes at ``p``.

    Sets its ``shape_transforms`` (:func:`~frfdd.updating.uncertainty.shape_whitening`) and
    ``noise_shapes`` from :meth:`~frfdd.updating.ModalFitProblem.model_shapes`: the ratios' noise
    covariance ``ρ²(I + q qᵀ)`` is then that of a noise-free shape, so the weights do not
    correlate with the noise they weight.

    Parameters
    ----------
    problem
        The modal fit (changed in place).
    p
        Parameter vector (the problem's units) at which the model's shapes are taken.
    """
    shapes = problem.model_shapes(p)
    problem.shape_transforms = shape_whitening(shapes, problem.references)
    problem.noise_shapes = shapes


def stacked_groups(problems: Sequence[ModalFitProblem]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The residual groups of problems whose residuals are stacked in order.

    Parameters
    ----------
    problems
        Modal fits; their rows follow each other (any prior rows after them all).

    Returns
    -------
    dict
        ``{"frequencies": (rows, weights), "shapes": (rows, weights)}``: the frequency rows of all
        ``problems`` one group, their shape rows another (row indices and per-row weights), as
        :func:`~frfdd.updating.uncertainty.variance_components` takes them.
    """
    rows: dict[str, tuple[list, list]] = {"frequencies": ([], []), "shapes": ([], [])}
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
        At the estimate, made with the weights of ``groups`` ((m,) and (m, n)).
    groups
        ``{"frequencies": (rows, w_f), "shapes": (rows, w_used)}`` (:func:`stacked_groups`);
        ``w_used`` one value for all shape rows.
    free
        Parameters not held at a bound (default all).
    tol
        Relative change of the weight that ends the iteration.
    max_iter
        Largest number of iterations.

    Returns
    -------
    weight, components
        The shape weight (``w_f`` as in ``groups``) and the components of the linearised fit with it.

    Examples
    --------
    A fit whose two groups already carry equal noise per weighted row keeps its weight:

    >>> J = np.array([[1.0], [1.0], [1.0], [1.0]])
    >>> r = np.array([1.0, -1.0, 1.0, -1.0])
    >>> groups = {"frequencies": (np.array([0, 1]), np.ones(2)), "shapes": (np.array([2, 3]), np.ones(2))}
    >>> round(linearised_weight(r, J, groups)[0], 6)
    1.0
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


def settle_weight(state: Any, weigh: Callable[[Any], tuple[float, VarianceComponents]],
                  refit: Callable[[Any, float], Any], start: float, *,
                  progress: Callable[[str], None] | None = None) -> tuple[Any, WeightEstimate]:
    """Refit with the weight the fit's own variance components give until it changes by less
    than :data:`WEIGHT_TOL` (at most :data:`MAX_ROUNDS` refits).

    The loop of :func:`fit_with_weight_rule` for a fit that is not one ``solve`` (e.g. two
    sequential stages judged as one fit: ``weigh`` the :func:`linearised_weight` of their
    stacked residuals and :func:`~frfdd.updating.staged.sequential_jacobian`, ``refit`` both
    stages again with the new weight).

    Parameters
    ----------
    state
        The current fit (anything ``weigh`` and ``refit`` take), made with the weight ``start``.
    weigh
        ``state → (weight, components)``: the weight the fit's misfit asks for.
    refit
        ``(state, weight) → state``: the fit made again with ``weight``.
    start
        The shape weight ``state`` was made with.
    progress
        Called with one line per round.

    Returns
    -------
    state, estimate
        The final fit and its :class:`WeightEstimate` (rule ``"discrepancy"``; ``components``
        at the final fit).
    """
    weight = float(start)
    rounds = [weight]
    converged = False
    for _ in range(MAX_ROUNDS):
        new, components = weigh(state)
        if progress:
            progress(f"weights: w_s {weight:.4g} → {new:.4g}")
        if abs(new / weight - 1.0) < WEIGHT_TOL:
            converged = True
            break
        weight = new
        state = refit(state, weight)
        rounds.append(weight)
    if not converged:
        _, components = weigh(state)
    return state, WeightEstimate(DISCREPANCY, float(start), float(weight), components, rounds, converged)
