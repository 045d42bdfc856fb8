"""The nuisances of a later test, fitted without linearising: temperature and the band's damping.

Between two tests of one assembly the common modulus moves by tenths of a percent and each mode's
damping by tens of percent.  Both move sharp peaks by a fair part of their width, where
``log|H|`` is far from linear in them (a 0.7 % modulus change, linearised, leaves ~100× the noise
on the flanks; a 20 % damping change of one of two close modes, ~10×).  :class:`NuisanceFit`
fits them to a change with the variant engine itself: Levenberg–Marquardt on

    ``‖(Δ − (g(p̂ + q) − g(p̂)))/σ_Δ‖² + Σ_r (q_r / s_r)²``

over ``q`` = (log modulus, log damping of each band mode) offsets from the fitted assembly
``p̂`` (the damping ones with their prior ``s_r``; the modulus free), one batched engine
evaluation per step.
"""

from __future__ import annotations

import numpy as np

from frfdd.measure.features import log_magnitude_features
from frfdd.monitor.baseline import _STEP, BaselineFit
from frfdd.variants import UNDAMAGED_CASE, VariantEngine

__all__ = ["NuisanceFit"]


class NuisanceFit:
    """Fit a later test's temperature and damping to a change, through the engine (see the module notes).

    Parameters
    ----------
    engine, fit, pairs
        The variant engine, the baseline's fit, the FRFs used.
    damping_std
        Prior std of each band mode's log damping change between two tests.
    factor_std
        Prior std of each factor's log change (one for all, or one per factor): a structure
        re-assembled since its baseline (``None``: the factors stay, as for a monitored structure).
    max_iterations
        Levenberg–Marquardt steps per fit.
    """

    def __init__(self, engine: VariantEngine, fit: BaselineFit, pairs, damping_std: float, *,
                 factor_std: float | np.ndarray | None = None, max_iterations: int = 6):
        p = fit.parameters
        self.engine, self.fit, self.pairs = engine, fit, list(pairs)
        self.columns = np.array([p.n_factors] + [p.n_factors + 1 + int(p.has_boundary) + r for r in range(p.n_damping)])
        self.precision = np.r_[0.0, np.full(p.n_damping, 1.0 / float(damping_std) ** 2)]
        if factor_std is not None:  # a re-assembly: every factor too, with its prior
            self.columns = np.r_[self.columns, np.arange(p.n_factors)]
            self.precision = np.r_[self.precision, 1.0 / np.broadcast_to(np.asarray(factor_std, float), (p.n_factors,)) ** 2]
        self.damping_std, self.factor_std = float(damping_std), factor_std
        self.max_iterations = int(max_iterations)

    def _change(self, q: np.ndarray) -> np.ndarray:
        """``g(p̂ + q) − g(p̂)`` for offset rows ``q`` ``(n, n_q)``."""
        values = np.repeat(self.fit.values[None], q.shape[0], axis=0)
        values[:, self.columns] += q
        with np.errstate(over="ignore"):  # a far trial step (refused by its cost), as in fit_baseline
            H = self.engine.noise_free(UNDAMAGED_CASE, self.fit.parameters.draws(values, self.engine),
                                       self.engine.kept_modes(UNDAMAGED_CASE))
        return log_magnitude_features(H, self.pairs) - self.fit.features[None]

    def __call__(self, target: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(c, q)``: the fitted change ``c = g(p̂ + q) − g(p̂)`` ``(n_features,)`` of ``target``, and ``q``."""
        n_q = self.columns.size
        q, model = np.zeros(n_q), np.zeros_like(target)

        def cost(q_, model_):
            return float(np.sum(((target - model_) / sigma) ** 2) + np.sum(self.precision * q_**2))

        current, damping = cost(q, model), 1e-3
        for _ in range(self.max_iterations):
            shifted = self._change(np.vstack([q[None], q[None] + _STEP * np.eye(n_q)]))
            model = shifted[0]
            J = ((shifted[1:] - model[None]) / _STEP / sigma[None]).T
            r = (target - model) / sigma
            normal = J.T @ J + np.diag(self.precision)
            gradient = J.T @ r - self.precision * q
            step = np.linalg.solve(normal + damping * np.diag(np.diag(normal) + 1e-12), gradient)
            candidate = q + step
            candidate_model = self._change(candidate[None])[0]
            new = cost(candidate, candidate_model)
            if new < current:
                decrease = (current - new) / max(current, 1e-300)
                q, model, current, damping = candidate, candidate_model, new, max(damping / 3.0, 1e-9)
                if decrease < 1e-4:
                    break
            else:
                damping *= 10.0
        return model, q
