"""Pieces of a staged modal identification: what the data can determine, how stages couple,
whether a finer parameterisation is supported.

A staged identification (e.g. a reference state from one set of measured modes, then the damage
from another, starting at the reference) fits one :class:`~frfdd.updating.ModalFitProblem` per
stage.  This module holds what any such identification needs besides the fit itself:

* :func:`select_functions`: before a fit, hold the parameters the data cannot determine (their
  Gauss–Markov standard deviation above a resolution), worst first;
* :func:`upstream_jacobian`: how a later stage's residuals move with an earlier stage's
  parameters (the earlier stage's error propagates into the later one through it, and the
  stages' stacked Jacobian :func:`sequential_jacobian` makes them one fit);
* :func:`refinement_support`: whether the data support a refinement of the parameterisation
  (nested fits, a χ² test of the misfit drop);
* :func:`free_mask`: the parameters not held at a bound;
* :func:`best_representation`: the multipliers that represent a known field best (the mesh's
  best representation of a simulated truth, which an estimate can be judged against).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from frfdd.system import System
from frfdd.ties import peak_index
from frfdd.updating.damage_functions import DamageFunctions
from frfdd.updating.modal_fit import ModalFitProblem, correction_model
from frfdd.updating.parameters import UpdateError
from frfdd.updating.uncertainty import (
    DEFAULT_RESOLUTION,
    gauss_newton_covariance,
    whitened_chi_square,
)

__all__ = ["BOUND_TOLERANCE", "best_representation", "free_mask", "refinement_support", "select_functions",
           "sequential_jacobian", "upstream_jacobian"]

#: A parameter this close to a bound (parameter units) is held there, set by the bound.
BOUND_TOLERANCE = 1e-9


def free_mask(p: np.ndarray, lower: np.ndarray, upper: np.ndarray, tol: float = BOUND_TOLERANCE) -> np.ndarray:
    """The parameters not held at a bound: ``lower + tol < p < upper − tol``.

    Parameters
    ----------
    p, lower, upper
        Estimate and bounds (parameter units, broadcastable).
    tol
        How close to a bound a parameter counts as held by it.

    Returns
    -------
    numpy.ndarray
        Boolean mask, True for a free parameter.

    Examples
    --------
    >>> free_mask(np.array([0.0, 0.9, -0.5]), np.full(3, -0.5), np.full(3, 0.9)).tolist()
    [True, False, False]
    """
    p = np.asarray(p, dtype=float)
    return (p > np.asarray(lower) + tol) & (p < np.asarray(upper) - tol)


def best_representation(functions: DamageFunctions, values: Sequence[float]) -> np.ndarray:
    """The multipliers whose field is closest to per-element ``values`` (least squares over the
    elements): the best a mesh of damage functions can represent of a known field, noise aside.

    Parameters
    ----------
    functions
        The damage functions.
    values
        The field at the elements' centres (e.g. a true loss, fraction).

    Returns
    -------
    numpy.ndarray
        ``p`` (``functions.n_functions``): ``argmin ‖N p − values‖``.

    Examples
    --------
    A hat over the middle node of two damage elements represents a linear taper exactly:

    >>> df = DamageFunctions(centres=[0.5, 1.5, 2.5, 3.5], nodes=[0.0, 2.0, 4.0], held_zero=(0, -1))
    >>> best_representation(df, [0.25, 0.75, 0.75, 0.25]).round(6).tolist()
    [1.0]
    """
    N = functions.matrix
    if N.shape[1] == 0:
        return np.zeros(0)
    return np.linalg.lstsq(N, np.asarray(values, dtype=float), rcond=None)[0]


def select_functions(state: Any, evaluate: Callable[[Any], tuple[np.ndarray, np.ndarray, Sequence[str], Sequence[int]]],
                     hold: Callable[[Any, int, float], tuple[Any, dict]], *,
                     resolution: float = DEFAULT_RESOLUTION) -> tuple[Any, list[dict]]:
    """Hold the parameters the data cannot determine, one at a time, worst first.

    For the current parameterisation ``state``, ``evaluate`` gives the Jacobian of the weighted
    residuals (at the stage's start), their noise covariance from the data's stated accuracy
    and the columns that may be held (e.g. the damage functions, not the soil factors).  The
    Gauss–Markov standard deviation of every candidate (``(Jᵀ Σ⁻¹ J)⁻¹``,
    :func:`~frfdd.updating.uncertainty.gauss_newton_covariance`: it does not depend on the fit's
    weights) is compared with ``resolution``; while the largest exceeds it, ``hold`` takes that
    one out (held at its reference value, or merged with a neighbour: the caller's choice) and
    the rest are judged again, since holding one parameter makes the others better determined.
    Tie rule: among standard deviations within a relative 1e-6 of the largest, the first
    candidate (:func:`frfdd.ties.peak_index`).  A candidate with no finite standard deviation
    (a direction without data) counts as infinitely uncertain.

    Parameters
    ----------
    state
        The parameterisation to start from (anything ``evaluate`` and ``hold`` take).
    evaluate
        ``state → (J, Σ, names, candidates)``: ``J`` (m × n), ``Σ`` (m × m), the n parameter
        names and the indices (into the n columns) of the parameters that may be held.
    hold
        ``(state, k, std) → (state, row)``: the parameterisation with candidate ``k`` (index into
        ``candidates``) held, its standard deviation ``std`` (parameter units), and a row
        describing what was held.
    resolution
        Largest standard deviation of a determined parameter (parameter units).

    Returns
    -------
    state, dropped
        The final parameterisation (every candidate's standard deviation ≤ ``resolution``, or
        none left) and the rows of ``hold`` in the order held.
    """
    dropped: list[dict] = []
    while True:
        J, sigma, names, candidates = evaluate(state)
        candidates = np.asarray(candidates, dtype=int)
        if candidates.size == 0:
            return state, dropped
        std = gauss_newton_covariance(J, sigma, names, resolution=resolution).gauss_markov_std
        candidate_std = np.nan_to_num(std[candidates], nan=np.inf)
        if candidate_std.max() <= resolution:
            return state, dropped
        worst = int(peak_index(candidate_std))
        state, row = hold(state, worst, float(candidate_std[worst]))
        dropped.append(row)


def upstream_jacobian(problem: ModalFitProblem, system: System, element_parts: Mapping[str, Sequence],
                      functions: Mapping[str, DamageFunctions], extra_parts: Mapping[str, object] | None = None, *,
                      n_prior: int = 0) -> np.ndarray:
    """``∂r/∂q``: how a fitted stage's residuals move with the parameters ``q`` of an earlier stage.

    A later stage that starts from an earlier stage's result has element stiffness
    ``K_e = K_e,0 (1 − a_start)(1 − N_earlier q)_e (1 − d_e)`` (its own corrections ``d``).  At
    its fitted state (``system``) the derivative with respect to ``q`` is that of the linear
    correction model :func:`~frfdd.updating.correction_model` around ``system`` with parts
    ``K_e,0 (1 − a_start)(1 − d_e)`` (``element_parts``) and the earlier stage's functions; an
    earlier parameter that scales a matrix (e.g. a soil group) enters through ``extra_parts``.
    The residuals are ``problem``'s: its measured modes, shapes, weights, references and shape
    transforms (the pairing by MAC at ``system``).

    Parameters
    ----------
    problem
        The later stage's modal fit.
    system
        The later stage's fitted system.
    element_parts
        Property → per element, an object with ``dofs`` and ``K``: the part of the element's
        stiffness the earlier stage's functions scale, at the fitted state (N/m).
    functions
        Property → the earlier stage's :class:`~frfdd.updating.DamageFunctions`.
    extra_parts
        Earlier parameter name → the stiffness matrix its value adds (N/m per unit).
    n_prior
        Prior rows of the later stage after its data rows (they do not depend on ``q``).

    Returns
    -------
    numpy.ndarray
        ``(problem.n_residuals + n_prior, n_q)``, the columns in the order of
        :func:`~frfdd.updating.correction_model`'s names (per property, then the extra ones).
    """
    linear, names = correction_model(system, element_parts, functions, extra_parts)
    coupled = ModalFitProblem(linear, names, problem.observation, problem.measured, shapes=problem.shapes,
                              freq_weight=problem.w_f, shape_weight=problem.w_s, references=problem.references,
                              n_model_modes=problem.n_model_modes, shape_transforms=problem.shape_transforms)
    _, J = coupled(np.zeros(len(names)))
    return np.vstack([J, np.zeros((n_prior, J.shape[1]))])


def sequential_jacobian(first: np.ndarray, second: np.ndarray, coupling: np.ndarray) -> np.ndarray:
    """The Jacobian of two sequential stages as one fit: ``[[J₁, 0], [∂r₂/∂p₁, J₂]]``.

    Parameters
    ----------
    first
        ``J₁`` (m₁ × n₁): the first stage's residuals by its parameters.
    second
        ``J₂`` (m₂ × n₂): the second stage's by its own.
    coupling
        ``∂r₂/∂p₁`` (m₂ × n₁, :func:`upstream_jacobian`).

    Returns
    -------
    numpy.ndarray
        ``(m₁ + m₂, n₁ + n₂)``.

    Raises
    ------
    UpdateError
        For blocks whose shapes do not fit together.
    """
    J1, J2, J21 = (np.asarray(a, dtype=float) for a in (first, second, coupling))
    if J21.shape != (J2.shape[0], J1.shape[1]):
        raise UpdateError(f"sequential_jacobian: coupling {J21.shape} does not fit J1 {J1.shape} and J2 {J2.shape}")
    return np.block([[J1, np.zeros((J1.shape[0], J2.shape[1]))], [J21, J2]])


def refinement_support(coarse_residual: np.ndarray, coarse_noise: np.ndarray, fine_residual: np.ndarray,
                       fine_noise: np.ndarray, added: int) -> dict:
    """Do the data support a refinement?  The misfits of a coarse and a refined fit of the same data.

    Each misfit is in units of the data's stated accuracy
    (:func:`~frfdd.updating.uncertainty.whitened_chi_square`, whatever the fits' weights).  If
    the ``added`` parameters only fit noise, the drop ``Δχ²`` is about ``χ²_k`` (``k = added``;
    exact for a linear model, Wilks' theorem otherwise); ``p_value`` is the chance of a drop at
    least as large then.  A drop below zero (the refined fit worse) counts as zero.

    Parameters
    ----------
    coarse_residual, coarse_noise
        The coarse fit's weighted residual (data rows only) and its noise covariance.
    fine_residual, fine_noise
        The same for the refined fit (the same data).
    added
        Parameters the refined fit has beyond the coarse one.

    Returns
    -------
    dict
        ``delta_chi2``, ``added`` (``k``), ``p_value`` (NaN for ``k < 1``).

    Examples
    --------
    >>> round(refinement_support(np.array([3.0]), np.eye(1), np.array([1.0]), np.eye(1), 1)["p_value"], 4)
    0.0047
    """
    from scipy.stats import chi2

    misfit = [whitened_chi_square(r, sigma) for r, sigma in ((coarse_residual, coarse_noise),
                                                             (fine_residual, fine_noise))]
    k = int(added)
    delta = misfit[0] - misfit[1]
    return {"delta_chi2": float(delta), "added": k,
            "p_value": float(chi2.sf(max(delta, 0.0), k)) if k >= 1 else float("nan")}
