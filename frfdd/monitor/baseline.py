"""The analyst's model fitted to a monitored structure's own baseline: its assembly's factors.

A monitored structure is measured healthy once (or a few times) and then again and again.  Its
members, joints and support are what they are; the analyst's model knows them only to within the
stated :class:`~frfdd.variants.Variability`.  :func:`fit_baseline` finds the variant of the model
that the baseline measured: the maximum a posteriori factors of every varying group, the common
modulus, the boundary and the damping ratios of the modes in the band, from the baseline's
log-magnitude FRFs.

The fit is Levenberg–Marquardt on

    ``Σ_f ((y_f − g_f(p)) / σ_f)² + Σ_k ((p_k − μ_k) / s_k)²``

with ``y`` the baseline's mean ``log10|H|`` features, ``g(p)`` the variant engine's noise-free
features of the parameters ``p`` (the logarithms of every factor), ``σ`` the features' noise std
(``FeatureNoise.spread``) over the baseline's sets, and the prior ``μ, s`` from the variability (a
normal factor: ``μ = 0``, ``s = std``; a log-uniform one: the range's middle and its std
``(log high − log low)/√12``).  The Jacobian is one batched engine evaluation per step (forward
differences); a step whose model leaves its range (an FRF not finite) is refused.  With a
support of its own, the iteration runs from the range's middle and from the best of nine points
of the range, and the lower final objective is kept (a wide range holds minima a local
iteration from one start does not leave).  The posterior covariance is the inverse of the
Gauss–Newton normal matrix at the optimum: the member factors' uncertainty, which the change
locator carries into its severities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frfdd.errors import MatrixError, OptionError
from frfdd.measure.features import frf_sets, log_magnitude_features
from frfdd.variants import UNDAMAGED_CASE, Remeasure, VariantDraws, VariantEngine, remeasured_differences

__all__ = ["AssemblyParameters", "BaselineFit", "FeatureNoise", "fit_baseline", "feature_noise", "band_modes",
           "model_form_std", "retest_changes"]

_STEP = 1e-3  # forward-difference step in every log-parameter (the engine's FRFs hold ~1e-7 in log|H|)


def engine_shape(engine: VariantEngine) -> tuple[int, int, int]:
    """``(n_freq, n_out, n_in)`` of the engine's FRFs."""
    return engine.freqs.size, len(engine.outputs), len(engine.inputs)


def band_modes(engine: VariantEngine, margin: float = 1.2) -> int:
    """How many of the undamaged model's modes lie below ``margin`` × the top line (their damping is fitted)."""
    omega2 = engine.basis(UNDAMAGED_CASE).omega2
    return max(1, int(np.searchsorted(omega2, (margin * 2.0 * np.pi * engine.freqs[-1]) ** 2)))


@dataclass(frozen=True, eq=False)
class AssemblyParameters:
    """The log-parameters of an assembly and their prior: what :func:`fit_baseline` fits.

    Attributes
    ----------
    names
        One per parameter: the engine's factor names, ``"modulus"``, ``"boundary"`` (when the
        model has one) and ``"damping {r}"`` for the band's modes ``r = 1, 2, …``.
    mean, std
        The prior of each log-parameter (``std`` > 0: a parameter of zero prior std is not fitted).
    n_factors, n_damping
        The engine's factors, and the band modes whose damping is fitted.
    """

    names: tuple[str, ...]
    mean: np.ndarray
    std: np.ndarray
    n_factors: int
    has_boundary: bool
    n_damping: int

    @classmethod
    def of(cls, engine: VariantEngine, *, damping_std: float = 0.5, n_damping: int | None = None) -> "AssemblyParameters":
        """The parameters of ``engine``'s model and their prior from its variability.

        ``damping_std`` is the prior std of each band mode's log damping factor (the identified
        ratios are known to tens of percent); ``n_damping`` the band modes fitted (default
        :func:`band_modes`).
        """
        v, parts = engine.variability, engine.parts
        names, mean, std = list(parts.factor_names), [], []
        for g in parts.factor_groups:
            s = v.groups[g]
            if s.distribution == "log-uniform":
                low, high = np.log(s.low), np.log(s.high)
                mean.append(0.5 * (low + high))
                std.append((high - low) / np.sqrt(12.0))
            else:
                mean.append(0.0)
                std.append(float(s.std))
        names.append("modulus")
        mean.append(0.0)
        std.append(float(v.modulus_std))
        has_boundary = bool(parts.boundary_elements)
        if has_boundary:
            low, high = np.log(v.boundary_range)
            names.append("boundary")
            mean.append(0.5 * (low + high))
            std.append((high - low) / np.sqrt(12.0))
        n_damping = band_modes(engine) if n_damping is None else int(n_damping)
        if not 0 <= n_damping <= engine.n_damping:
            raise OptionError(f"n_damping = {n_damping!r}: between 0 and the engine's {engine.n_damping} modes")
        if not (isinstance(damping_std, (int, float)) and 0.0 <= damping_std < np.inf):
            raise OptionError(f"damping_std = {damping_std!r}: a finite number >= 0")
        names += [f"damping {r + 1}" for r in range(n_damping)]
        mean += [0.0] * n_damping
        std += [float(damping_std)] * n_damping
        return cls(tuple(names), np.array(mean), np.array(std), parts.n_factors, has_boundary, n_damping)

    @property
    def free(self) -> np.ndarray:
        """Indices of the fitted parameters (prior std above zero)."""
        return np.flatnonzero(self.std > 0.0)

    def draws(self, p: np.ndarray, engine: VariantEngine) -> VariantDraws:
        """The engine's draws of log-parameter rows ``p`` ``(n, n_parameters)``."""
        p = np.atleast_2d(p)
        n, k = p.shape[0], self.n_factors
        damping = np.ones((n, engine.n_damping))
        start = k + 1 + int(self.has_boundary)
        damping[:, :self.n_damping] = np.exp(p[:, start:start + self.n_damping])
        return VariantDraws(factors=np.exp(p[:, :k]), modulus=np.exp(p[:, k]),
                            boundary=np.exp(p[:, k + 1]) if self.has_boundary else np.ones(n), damping=damping)


@dataclass(frozen=True, eq=False)
class BaselineFit:
    """The assembly :func:`fit_baseline` found.

    Attributes
    ----------
    parameters
        :class:`AssemblyParameters` (names, prior).
    values
        The fitted log-parameters ``(n_parameters,)``.
    covariance
        Their posterior covariance ``(n_parameters, n_parameters)`` (zero rows for the fixed ones).
    features
        The fitted model's noise-free features ``(n_features,)``.
    chi2
        The data part of the objective at the optimum (``n_features`` for a perfect model).
    n_features, iterations, converged, message
        The fit's size and how it ended.
    """

    parameters: AssemblyParameters
    values: np.ndarray
    covariance: np.ndarray
    features: np.ndarray
    chi2: float
    n_features: int
    iterations: int
    converged: bool
    message: str

    def draws(self, engine: VariantEngine) -> VariantDraws:
        """The fitted assembly as one engine draw."""
        return self.parameters.draws(self.values, engine)

    def factor_std(self) -> np.ndarray:
        """Posterior std of each factor's logarithm ``(n_factors,)``."""
        k = self.parameters.n_factors
        return np.sqrt(np.maximum(np.diag(self.covariance)[:k], 0.0))


@dataclass(frozen=True, eq=False)
class FeatureNoise:
    """The noise std of one test's ``log10|H|`` features, as it depends on the response itself.

    The H1 estimate's error has an std that is the same at every line of an FRF (white sensor
    noise over white forces), so its ``log10|H|`` std is ``κ / |H|`` with one ``κ`` per FRF: far
    larger near an antiresonance than on a peak, and it moves with them when temperature does.

    Attributes
    ----------
    scale
        ``κ`` per feature ``(n_features,)`` (the FRF's constant, repeated over its lines).
    spread
        ``(n_features,)`` the std of noise alone over assemblies drawn from the variability
        (an antiresonance at a line in some of them): the robust weights of the baseline fit,
        whose own model is not yet the assembly's.
    cap
        The largest std given (a line at a deep antiresonance: no weight, not an infinite one).
    """

    scale: np.ndarray
    spread: np.ndarray
    cap: float = 0.5

    def std(self, features: np.ndarray) -> np.ndarray:
        """The std of features measured as ``features`` (``log10|H|``)."""
        return np.minimum(self.scale / 10.0 ** np.asarray(features), self.cap)


def feature_noise(engine: VariantEngine, pairs, *, n_pairs: int = 200, seed: int = 0, n_jobs: int = 1) -> FeatureNoise:
    """The :class:`FeatureNoise` of the engine's test (its H1 noise).

    From pairs of tests that differ in their noise only (:func:`~frfdd.variants.remeasured_differences`
    with ``Remeasure(("noise",))``): at the nominal assembly, per feature ``std/√2 · |H|`` and per
    FRF the median over its lines; over drawn assemblies, the ``spread``.
    """
    nominal = engine.nominal_draws()
    differences = remeasured_differences(engine, n_pairs, seed, {"f": list(pairs)}, remeasure=Remeasure(("noise",)),
                                         assembly=nominal, n_jobs=n_jobs)["f"]
    keep = engine.kept_modes(UNDAMAGED_CASE)
    magnitude = 10.0 ** log_magnitude_features(engine.noise_free(UNDAMAGED_CASE, nominal, keep), pairs)[0]
    per_line = (differences.std(axis=0) / np.sqrt(2.0) * magnitude).reshape(len(pairs), -1)
    spread = remeasured_differences(engine, n_pairs, seed + 1, {"f": list(pairs)}, remeasure=Remeasure(("noise",)),
                                    n_jobs=n_jobs)["f"].std(axis=0) / np.sqrt(2.0)
    return FeatureNoise(np.repeat(np.median(per_line, axis=1), per_line.shape[1]),
                        np.maximum(spread, 1e-3 * np.median(spread)))


def _features(engine: VariantEngine, parameters: AssemblyParameters, p: np.ndarray, pairs) -> np.ndarray:
    """The noise-free features of log-parameter rows ``p``.  A trial step far out (a damping factor of
    1e-30) may overflow the single-precision modal denominator: its cost is then large and the step
    is refused, so the overflow is not reported."""
    with np.errstate(over="ignore"):
        H = engine.noise_free(UNDAMAGED_CASE, parameters.draws(p, engine), engine.kept_modes(UNDAMAGED_CASE))
    return log_magnitude_features(H, pairs)


def _trial_features(engine: VariantEngine, parameters: AssemblyParameters, p: np.ndarray, pairs) -> np.ndarray | None:
    """The features of one trial row ``p``, or ``None`` when the step leaves the model's range (a factor so
    far out that a mode's frequency or an FRF is zero or not finite): such a step is refused."""
    try:
        with np.errstate(divide="ignore", invalid="ignore"):
            return _features(engine, parameters, p, pairs)[0]
    except MatrixError:
        return None


#: Points of the support's log-uniform range scanned before the iteration starts.
_BOUNDARY_SCAN = 9


def _boundary_scan(engine: VariantEngine, parameters: AssemblyParameters, p: np.ndarray, pairs, objective) -> np.ndarray:
    """``p`` with the support's log factor at the best of :data:`_BOUNDARY_SCAN` points of its range.

    The support's range is wide (a factor of 25 or more): a change of it moves every mode, and the
    log-magnitude misfit has minima a local iteration from the range's middle does not leave.
    """
    k = parameters.n_factors + 1
    half = np.sqrt(3.0) * parameters.std[k]  # the log-uniform range is mean ± √3 std
    trial = np.repeat(p[None], _BOUNDARY_SCAN, axis=0)
    trial[:, k] = parameters.mean[k] + np.linspace(-half, half, _BOUNDARY_SCAN)
    costs = []
    for row in trial:
        g = _trial_features(engine, parameters, row, pairs)
        costs.append(np.inf if g is None else objective(row, g)[0])
    return trial[int(np.argmin(costs))].copy()


def fit_baseline(engine: VariantEngine, baseline: np.ndarray, pairs, noise: FeatureNoise, *,
                 parameters: AssemblyParameters | None = None, max_iterations: int = 40,
                 tolerance: float = 1e-8, start: np.ndarray | None = None) -> BaselineFit:
    """Fit the analyst's model to a structure's baseline measurement(s) (see the module notes).

    Parameters
    ----------
    engine
        The :class:`~frfdd.variants.VariantEngine` of the analyst's model (its lines and sensors
        are the baseline's).
    baseline
        Measured FRFs ``(n_sets, n_freq, n_out, n_in)`` or one set ``(n_freq, n_out, n_in)``.
    pairs
        ``(output index, input index)`` of the FRFs used.
    noise
        One test's :class:`FeatureNoise` (:func:`feature_noise`): its ``spread`` weighs the fit.
    parameters
        What is fitted and its prior (default :meth:`AssemblyParameters.of`).
    max_iterations, tolerance
        Levenberg–Marquardt steps, and the relative decrease of the objective that ends the fit.
    start
        The log-parameters the iteration starts from (default the prior's mean), e.g. an earlier
        fit's ``values``; the prior stays the same.

    Returns
    -------
    BaselineFit
    """
    baseline = frf_sets(baseline, engine_shape(engine), "baseline", "the engine's lines and sensors")
    parameters = AssemblyParameters.of(engine) if parameters is None else parameters
    y = log_magnitude_features(baseline, pairs).mean(axis=0)
    if not isinstance(noise, FeatureNoise) or noise.scale.shape != y.shape:
        raise OptionError(f"noise: a FeatureNoise of {y.size} features (frfdd.monitor.feature_noise)")
    sigma = noise.spread / np.sqrt(baseline.shape[0])
    free, n_p = parameters.free, parameters.mean.size
    precision = 1.0 / parameters.std[free] ** 2
    p = parameters.mean.copy() if start is None else np.array(start, dtype=float)
    if p.shape != parameters.mean.shape or not np.all(np.isfinite(p)):
        raise OptionError(f"start: {parameters.mean.size} finite log-parameters ({', '.join(parameters.names[:3])}, …), "
                          f"got shape {p.shape}")

    def objective(values: np.ndarray, model: np.ndarray) -> tuple[float, float]:
        data = float(np.sum(((y - model) / sigma) ** 2))
        return data + float(np.sum((values[free] - parameters.mean[free]) ** 2 * precision)), data

    if start is None and parameters.has_boundary:  # from the range's middle and from the scan's best: the better
        scanned = _boundary_scan(engine, parameters, p, pairs, objective)
        fits = [fit_baseline(engine, baseline, pairs, noise, parameters=parameters, max_iterations=max_iterations,
                             tolerance=tolerance, start=s) for s in ({0: p, 1: scanned} if not np.array_equal(p, scanned)
                                                                    else {0: p}).values()]
        return min(fits, key=lambda f: objective(f.values, f.features)[0])
    g = _features(engine, parameters, p, pairs)[0]
    cost, chi2 = objective(p, g)
    damping, converged, message, iterations = 1e-3, False, "the iteration limit was reached", 0
    for iterations in range(1, max_iterations + 1):
        trial = np.repeat(p[None], free.size, axis=0)
        trial[np.arange(free.size), free] += _STEP
        J = (_features(engine, parameters, trial, pairs) - g[None]).T / _STEP / sigma[:, None]  # (F, n_free)
        r = (y - g) / sigma
        normal = J.T @ J + np.diag(precision)
        gradient = J.T @ r - (p[free] - parameters.mean[free]) * precision
        while True:
            step = np.linalg.solve(normal + damping * np.diag(np.diag(normal)), gradient)
            candidate = p.copy()
            candidate[free] += step
            g_new = _trial_features(engine, parameters, candidate, pairs)
            new_cost, new_chi2 = (np.inf, np.inf) if g_new is None else objective(candidate, g_new)
            if new_cost <= cost:
                break
            damping *= 4.0
            if damping > 1e8:
                break
        if new_cost > cost:
            converged, message = True, "no step decreases the objective (at its minimum to the engine's precision)"
            break
        decrease = (cost - new_cost) / max(cost, 1e-300)
        p, g, cost, chi2 = candidate, g_new, new_cost, new_chi2
        damping = max(damping / 3.0, 1e-9)
        if decrease < tolerance:
            converged, message = True, f"the objective decreased by less than {tolerance:g} (relative)"
            break
    trial = np.repeat(p[None], free.size, axis=0)
    trial[np.arange(free.size), free] += _STEP
    J = (_features(engine, parameters, trial, pairs) - g[None]).T / _STEP / sigma[:, None]
    covariance = np.zeros((n_p, n_p))
    covariance[np.ix_(free, free)] = np.linalg.inv(J.T @ J + np.diag(precision))
    return BaselineFit(parameters, p, covariance, g, chi2, y.size, iterations, converged, message)


def model_form_std(engine: VariantEngine, baseline: np.ndarray, pairs, noise: FeatureNoise, *,
                   parameters: AssemblyParameters | None = None) -> float:
    """The factors' error that the model's form leaves, from two fits on halves of the FRFs.

    The posterior of :func:`fit_baseline` knows only the noise; a model that is not the
    structure (its joints, its base plates) biases the factors by more.  The two halves (the
    FRFs of each input, or alternate FRFs for one input) see that error differently: half the
    robust std (1.4826 × the median absolute value) of the difference of their log factors
    estimates the error of the whole fit.  A stated estimate, not a bound: the RMS instead was
    swung by the few factors one half hardly sees (see ``docs/benchmarks.rst``).
    """
    n_freq = engine.freqs.size
    inputs = sorted({i for _, i in pairs})
    halves = ([[k for k, (_, i) in enumerate(pairs) if i == inputs[0]],
               [k for k, (_, i) in enumerate(pairs) if i != inputs[0]]] if len(inputs) > 1
              else [list(range(0, len(pairs), 2)), list(range(1, len(pairs), 2))])
    if min(len(h) for h in halves) < 1:
        raise OptionError(f"pairs: two halves of the FRFs are needed, got {len(pairs)} FRF(s)")
    values = []
    for half in halves:
        rows = np.concatenate([np.arange(k * n_freq, (k + 1) * n_freq) for k in half])
        values.append(fit_baseline(engine, baseline, [pairs[k] for k in half],
                                   FeatureNoise(noise.scale[rows], noise.spread[rows], noise.cap),
                                   parameters=parameters).values)
    k = engine.parts.n_factors
    # robust scale of the halves' differences (a factor one half hardly sees swings far): 1.4826 × median |Δ|
    return float(1.4826 * np.median(np.abs(values[0][:k] - values[1][:k])) / 2.0)


def retest_changes(engine: VariantEngine, fit: BaselineFit, pairs, n: int, seed: int, *,
                   remeasure: Remeasure | None = None, n_jobs: int = 1) -> np.ndarray:
    """Changes ``log10|H_later| − log10|H_baseline|`` of ``n`` simulated healthy re-tests of the fitted assembly.

    The baseline test is the fitted assembly as it is; the later one redraws the nuisances of
    ``remeasure`` (default: temperature, damping, noise) around it
    (:func:`~frfdd.variants.remeasured_differences` with ``assembly``, whose rows are first − second).
    """
    differences = remeasured_differences(engine, n, seed, {"f": list(pairs)}, remeasure=remeasure,
                                         assembly=fit.draws(engine), n_jobs=n_jobs)["f"]
    return -differences
