"""A family-wise test of many identified parameters at once: the max-z test.

An identification gives estimates ``p̂`` of many parameters (e.g. the damage functions along a
structure) with a posterior covariance ``C`` (:mod:`frfdd.updating.uncertainty`).  Asking of
each one alone whether it differs from zero (``|p̂_j| > 2 σ_j``) flags some parameter by chance
far more often than the pointwise level: with ten parameters about four times as often.  The
max-z test asks of the family: the statistic is ``max_j z_j`` (one-sided, a loss) or
``max_j |z_j|`` (two-sided) with ``z_j = p̂_j / σ_j``, and its distribution under "no change
anywhere" follows from the posterior: ``z ~ N(0, R)``, ``R`` the posterior correlation of the
tested parameters.  The threshold is the ``(1 − α)`` quantile of that distribution, drawn with
a fixed seed (:func:`max_z_threshold`); it accounts for the correlation between neighbouring
parameters, which Bonferroni's ``Φ⁻¹(1 − α/k)`` ignores (and is therefore conservative).
Every parameter above the threshold is flagged; the chance that any is flagged when none has
changed is ``α`` (to the accuracy of the posterior and of the draws).

The posterior holds the data's noise only.  An estimator biased by model error (e.g. a reference
model that cannot represent the structure exactly, whose error a damage fit partly absorbs)
flags more often; ``model_error`` treats that error as a further random term of standard
deviation ``γ σ_j`` per tested estimate: the covariance is ``C (1 + γ²)``, the correlation
unchanged, and the threshold on ``z`` is ``√(1 + γ²)`` times the noise-only one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.updating.parameters import UpdateError

__all__ = ["ALTERNATIVES", "FamilywiseTest", "familywise_test", "max_z_statistic", "max_z_threshold"]

#: ``"greater"``: a change of one sign (e.g. a loss, ``p > 0``); ``"two-sided"``: of either sign.
ALTERNATIVES = ("greater", "two-sided")
#: Draws of the null distribution by default.
N_DRAWS = 200_000


def _check(alternative: str, level: float) -> None:
    if alternative not in ALTERNATIVES:
        raise UpdateError(f"alternative = {alternative!r}: must be one of {', '.join(map(repr, ALTERNATIVES))}")
    if not 0.0 < level < 1.0:
        raise UpdateError(f"level = {level!r}: must lie in (0, 1) (the family-wise false-flag rate)")


def max_z_statistic(z: np.ndarray, alternative: str = "two-sided") -> np.ndarray:
    """``max_j z_j`` (``"greater"``) or ``max_j |z_j|`` (``"two-sided"``) along the last axis."""
    z = np.asarray(z, dtype=float)
    return z.max(axis=-1) if alternative == "greater" else np.abs(z).max(axis=-1)


def _null_draws(correlation: np.ndarray, n_draws: int, seed: int) -> np.ndarray:
    """``n_draws`` draws of ``z ~ N(0, R)`` (rows), by the symmetric square root of ``R``
    (a semi-definite ``R``, e.g. of parameters that move together, is allowed)."""
    values, vectors = np.linalg.eigh(np.asarray(correlation, dtype=float))
    root = vectors * np.sqrt(np.clip(values, 0.0, None))
    return np.random.default_rng(seed).standard_normal((int(n_draws), root.shape[0])) @ root.T


def max_z_threshold(correlation: np.ndarray, level: float = 0.05, *, alternative: str = "two-sided",
                    n_draws: int = N_DRAWS, seed: int = 0) -> float:
    """The ``(1 − level)`` quantile of the max-z statistic when no parameter has changed.

    Parameters
    ----------
    correlation
        ``R`` (k × k): the tested estimates' posterior correlation.
    level
        The family-wise false-flag rate ``α``.
    alternative
        ``"greater"`` or ``"two-sided"`` (:data:`ALTERNATIVES`).
    n_draws, seed
        Draws of ``z ~ N(0, R)`` and their seed (the threshold is the same on every run).

    Returns
    -------
    float
        The threshold in standard deviations.

    Raises
    ------
    UpdateError
        For an unknown ``alternative``, a ``level`` outside (0, 1) or a non-square ``correlation``.

    Examples
    --------
    Perfectly correlated parameters are one test; independent ones need a higher threshold
    (Šidák: 2.57 for five at 5 %, two-sided):

    >>> round(max_z_threshold(np.ones((5, 5))), 2), round(max_z_threshold(np.eye(5)), 2)
    (1.96, 2.57)
    """
    _check(alternative, level)
    R = np.asarray(correlation, dtype=float)
    if R.ndim != 2 or R.shape[0] != R.shape[1] or R.shape[0] == 0:
        raise UpdateError(f"correlation: need a non-empty square matrix, got shape {R.shape}")
    return float(np.quantile(max_z_statistic(_null_draws(R, n_draws, seed), alternative), 1.0 - level))


@dataclass(frozen=True)
class FamilywiseTest:
    """The outcome of :func:`familywise_test`.

    Attributes
    ----------
    tested
        Indices (into the estimate) of the parameters tested: the requested ones with a finite,
        positive posterior standard deviation.
    z
        ``p̂_j / σ_j`` of each tested parameter (standard deviations).
    threshold
        The max-z threshold at ``level`` (standard deviations).
    flagged
        Indices (into the estimate) of the tested parameters beyond the threshold.
    p_value
        The family-wise p-value of the observed max-z (the share of the null draws at least as
        large).
    level, alternative
        As requested.
    bonferroni
        Bonferroni's threshold ``Φ⁻¹(1 − α/k)`` (one-sided; ``α/2k`` two-sided), for comparison
        (times ``√(1 + γ²)`` as ``threshold``).
    model_error
        ``γ``: the model error allowed for, in posterior standard deviations.
    """

    tested: tuple
    z: np.ndarray
    threshold: float
    flagged: tuple
    p_value: float
    level: float
    alternative: str
    bonferroni: float
    model_error: float = 0.0

    @property
    def rejected(self) -> bool:
        """Some tested parameter is flagged: the family's "no change" is rejected at ``level``."""
        return bool(self.flagged)


def familywise_test(estimate: np.ndarray, covariance: np.ndarray, tested: Sequence[int], *, level: float = 0.05,
                    alternative: str = "two-sided", model_error: float = 0.0, n_draws: int = N_DRAWS,
                    seed: int = 0) -> FamilywiseTest:
    """Test whether any of the ``tested`` parameters differs from zero, at the family-wise ``level``.

    Parameters
    ----------
    estimate
        ``p̂`` (n,): the identified parameters (deviations from their reference values, e.g.
        damage-function multipliers).
    covariance
        ``C`` (n × n): their posterior covariance (NaN rows for parameters held at a bound).
    tested
        Indices of the parameters in the family (e.g. the damage functions away from a known
        damage); those without a finite, positive variance are left out.
    level
        The family-wise false-flag rate ``α``.
    alternative
        ``"greater"`` (a positive change, e.g. a loss) or ``"two-sided"``.
    model_error
        ``γ ≥ 0``: a model error of standard deviation ``γ σ_j`` allowed for in every tested
        estimate (the module's notes); 0: the posterior alone.
    n_draws, seed
        Draws of the null distribution and their seed (:func:`max_z_threshold`).

    Returns
    -------
    FamilywiseTest

    Raises
    ------
    UpdateError
        For mismatched shapes, an index out of range, an unknown ``alternative``, a ``level``
        outside (0, 1) or a ``model_error`` < 0.

    Examples
    --------
    Two independent parameters, one at 3.5 standard deviations:

    >>> t = familywise_test(np.array([0.035, 0.005]), np.diag([1e-4, 1e-4]), [0, 1])
    >>> t.flagged, round(t.threshold, 2)
    ((0,), 2.24)
    """
    _check(alternative, level)
    if not (np.isfinite(model_error) and model_error >= 0.0):
        raise UpdateError(f"model_error = {model_error!r}: must be a finite number >= 0 (posterior std)")
    p = np.asarray(estimate, dtype=float)
    C = np.asarray(covariance, dtype=float)
    if p.ndim != 1 or C.shape != (p.size, p.size):
        raise UpdateError(f"familywise_test: estimate of shape {p.shape} and covariance {C.shape} do not match")
    index = [int(j) for j in tested]
    if any(j < 0 or j >= p.size for j in index):
        raise UpdateError(f"familywise_test: tested indices {index} out of range for {p.size} parameters")
    variance = np.diag(C)
    index = [j for j in index if np.isfinite(variance[j]) and variance[j] > 0.0 and np.isfinite(p[j])]
    from scipy.stats import norm

    if not index:
        return FamilywiseTest((), np.empty(0), float("nan"), (), float("nan"), level, alternative, float("nan"),
                              float(model_error))
    std = np.sqrt(variance[index])
    z = p[index] / std
    block = C[np.ix_(index, index)]
    R = block / np.outer(std, std)
    inflation = float(np.sqrt(1.0 + model_error**2))
    draws = inflation * max_z_statistic(_null_draws(R, n_draws, seed), alternative)
    threshold = float(np.quantile(draws, 1.0 - level))
    observed = float(max_z_statistic(z, alternative))
    score = z if alternative == "greater" else np.abs(z)
    flagged = tuple(j for j, s in zip(index, score) if s > threshold)
    k = len(index)
    bonferroni = inflation * float(norm.isf(level / k if alternative == "greater" else level / (2 * k)))
    return FamilywiseTest(tuple(index), z, threshold, flagged, float(np.mean(draws >= observed)), level, alternative,
                          bonferroni, float(model_error))
