"""A structure re-assembled between its tests: each test fitted on its own, the member the softest beyond its prior.

When every test is of a new assembly (the truss paper's protocol: each damage configuration a new
re-assembly of its members), the change since a baseline holds the re-assembly scatter of every
member, and a member's loss is known only against the spread of all of them.  What the data can
still tell is each member's stiffness *in this test*: :func:`identify_softest` fits the analyst's
model to the test alone (:func:`~frfdd.monitor.fit_baseline`, every varying factor, the modulus,
the support and the band's damping, with the variability as prior) and names the member whose
log factor lies farthest below its prior,

    ``z_m = (log f̂_m − μ_m) / s_m``,  ``m̂ = argmin_m z_m``,

with the severity ``1 − exp(log f̂_m − μ_m)``.  Knowing every factor exactly, this is the rule of
:func:`~frfdd.detect.severity.known_factor_bound` (the largest likelihood ratio of a loss) for
equal priors and a loss well beyond them; no detector of the FRFs does better than that bound.
The change test is the least ``z`` against its quantile under no damage, ``Φ⁻¹(α/n)`` over the
``n`` members (Bonferroni).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import norm

from frfdd.errors import OptionError
from frfdd.monitor.baseline import BaselineFit, FeatureNoise, fit_baseline
from frfdd.variants import VariantEngine

__all__ = ["SoftestMember", "identify_softest"]


@dataclass(frozen=True)
class SoftestMember:
    """What one test, fitted on its own, says.

    Attributes
    ----------
    state
        ``"damaged"`` when the least ``z`` is below the change threshold, else ``"no change"``.
    member
        The softest member beyond its prior (reported whatever the state).
    severity, severity_std
        Its loss ``1 − f̂/exp(μ)`` and the std from its posterior and its prior (the member's
        healthy factor is known only to its prior).
    z
        ``(n_members,)`` each member's standardised log factor.
    threshold
        The change threshold on the least ``z``.
    fit
        The test's fit.
    """

    state: str
    member: str
    severity: float
    severity_std: float
    z: np.ndarray = field(repr=False)
    threshold: float = float("nan")
    fit: BaselineFit | None = field(default=None, repr=False)


def identify_softest(engine: VariantEngine, test: np.ndarray, members: Sequence[str], pairs, noise: FeatureNoise, *,
                     start: BaselineFit | None = None, false_alarm: float = 0.01,
                     max_iterations: int = 40) -> SoftestMember:
    """Fit one test on its own and name its softest member (see the module notes).

    Parameters
    ----------
    engine
        The :class:`~frfdd.variants.VariantEngine` of the analyst's model.
    test
        The test's FRF sets ``(n_sets, n_freq, n_out, n_in)`` (or one set).
    members
        Candidate members: names of factors of their own (``per_element`` groups).
    pairs, noise
        The FRFs used and one test's :class:`~frfdd.monitor.FeatureNoise`.
    start
        A fit the iteration starts from (e.g. the baseline's: its modulus, support and damping);
        the prior is the variability's whatever the start.
    false_alarm
        The change test's level over the members.
    max_iterations
        Levenberg–Marquardt steps of the fit.

    Raises
    ------
    OptionError
        A member without a factor of its own, or a level outside (0, 0.5).
    """
    index = {name: k for k, name in enumerate(engine.parts.factor_names)}
    unknown = [m for m in members if m not in index]
    if unknown or not members:
        raise OptionError(f"members: names of the model's own factors ({list(index)[:4]} …), got {unknown or members}")
    if not 0.0 < false_alarm < 0.5:
        raise OptionError(f"false_alarm = {false_alarm!r}: a level in (0, 0.5)")
    fit = fit_baseline(engine, test, pairs, noise, max_iterations=max_iterations,
                       start=None if start is None else start.values)
    k = np.array([index[m] for m in members])
    mean, std = fit.parameters.mean[k], fit.parameters.std[k]
    offset = fit.values[k] - mean
    z = offset / std
    best = int(np.argmin(z))
    posterior = float(np.sqrt(max(fit.covariance[k[best], k[best]], 0.0)))
    severity = float(-np.expm1(offset[best]))
    severity_std = float((1.0 - severity) * np.hypot(posterior, std[best]))
    threshold = float(norm.ppf(false_alarm / len(members)))
    state = "damaged" if z[best] < threshold else "no change"
    return SoftestMember(state, members[best], severity, severity_std, z, threshold, fit)
