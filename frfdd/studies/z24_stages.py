"""One updating stage of the bridge study: the fit, the functions the data can resolve, the posterior.

:func:`run_stage` updates the girder's E and G (and optionally two soil values) from a start
state to measured modes by trust-region Gauss–Newton on damage functions.  Before the fit it
can hold at zero the damage functions the data cannot determine (:func:`select_functions`,
the criterion of :mod:`frfdd.updating.uncertainty`); after it, :func:`stage_uncertainty` gives
the posterior covariance of the multipliers from the final Jacobian and the data's stated
accuracy, with the error of a previous stage propagated (:func:`upstream_jacobian`).
The coarse-to-fine refinement is :mod:`frfdd.studies.z24_refinement`.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from frfdd.dynamics.modes import normal_modes
from frfdd.errors import UpdateError
from frfdd.fe.model import ElementMatrices
from frfdd.structures.z24_states import BridgeSetup, BridgeState
from frfdd.studies.z24_settings import Z24StudySettings
from frfdd.system import System
from frfdd.ties import peak_index
from frfdd.updating import (
    DamageFunctions,
    MeasuredMode,
    ModalFitProblem,
    TrustRegionResult,
    correction_model,
    staged,
    trust_region_gauss_newton,
)
from frfdd.updating.modal_fit import ProductCorrectionModel
from frfdd.updating.staged import free_mask
from frfdd.updating.uncertainty import (
    ParameterUncertainty,
    gauss_newton_covariance,
    residual_noise_covariance,
    shape_whitening,
)
from frfdd.updating.variance_weights import FIXED, fit_with_weight_rule, whiten_at

__all__ = [
    "FIELD_GRID",
    "PROPERTIES",
    "VERTICAL_MODES",
    "StageResult",
    "damage_peaks",
    "free_parameters",
    "posterior_accuracy",
    "run_joint",
    "run_stage",
    "select_functions",
    "simulated_modes",
    "stage_uncertainty",
    "upstream_jacobian",
]

VERTICAL_MODES = (0, 2, 3, 4)  # the bending and bending-torsion modes among the first five
#: Positions along the girder (m) where damage fields are evaluated and drawn.
FIELD_GRID = np.linspace(0.0, 58.0, 581)
PROPERTIES = ("E", "G")


def simulated_modes(system: System, observation, count_or_index, *, freq_noise: float, shape_noise: float,
                    rng: np.random.Generator) -> list[MeasuredMode]:
    """Noisy "measured" modes of ``system`` on the grid ``observation``: modes by index (or the first n).

    Frequencies carry relative Gaussian noise ``freq_noise``; every shape component carries
    ``shape_noise`` times the shape's largest component.
    """
    index = list(range(int(count_or_index))) if np.ndim(count_or_index) == 0 else [int(k) for k in count_or_index]
    true = normal_modes(system, n=max(index) + 1)
    measured = []
    for k in index:
        shape = np.asarray(observation @ true.shapes[:, k]).ravel()
        noisy = shape + shape_noise * np.abs(shape).max() * rng.standard_normal(shape.size)
        measured.append(MeasuredMode(float(true.freqs[k] * (1.0 + freq_noise * rng.standard_normal())), noisy,
                                     label=f"mode {k + 1}"))
    return measured


@dataclass(frozen=True, eq=False)
class StageResult:
    """One updating stage: the solver's result, the updated state and the modal comparison.

    Attributes
    ----------
    name, result, names, state
        Stage name, the trust-region result, parameter names (E multipliers, G multipliers,
        soil-factor changes) and the updated state.
    comparison
        Rows ``mode, measured_hz, before_hz, after_hz, before_error, after_error, mac_before,
        mac_after``.
    fields
        ``"E"`` / ``"G"`` → the damage functions of that property.
    cost_function
        ``½‖r‖²`` (prior included) at any parameter vector.
    problem, start, n_prior
        The residual problem, the start state and the number of prior rows.
    dropped
        The functions held at zero because the data cannot determine them: rows ``parameter,
        x_m, gauss_markov_std``.
    weights
        How the shape weight of the final fit was chosen (:class:`frfdd.updating.variance_weights.WeightEstimate`).
    """

    name: str
    result: TrustRegionResult
    names: list[str]
    state: BridgeState
    comparison: list[dict]
    fields: dict
    cost_function: Callable[[np.ndarray], float] | None = None
    problem: ModalFitProblem | None = None
    start: BridgeState | None = None
    n_prior: int = 0
    dropped: list = field(default_factory=list)
    weights: object = None  # a WeightEstimate

    @property
    def functions(self) -> DamageFunctions:
        """The bending (E) damage functions."""
        return self.fields["E"]

    def columns(self, prop: str) -> list[int]:
        """Indices into ``p`` of the multipliers of property ``prop``."""
        start = 0 if prop == "E" else self.fields["E"].n_functions
        return list(range(start, start + self.fields[prop].n_functions))

    def multipliers(self, prop: str) -> np.ndarray:
        """The identified multipliers of ``prop``."""
        return self.result.p[self.columns(prop)]

    def field(self, prop: str, x: Sequence[float]) -> np.ndarray:
        """The identified correction of ``prop`` at coordinates ``x`` (m)."""
        return self.fields[prop].field(self.multipliers(prop), x)


def _as_fields(functions) -> dict:
    if isinstance(functions, Mapping):
        return {prop: functions[prop] for prop in PROPERTIES}
    return {prop: functions for prop in PROPERTIES}


def shape_transforms(measured: Sequence[MeasuredMode], settings: Z24StudySettings) -> list[np.ndarray] | None:
    """The whitening of each mode's shape ratios (``settings.whiten_shapes``) at the measured
    shapes, references at the largest measured component (the first of equal ones,
    ``numpy.argmax``), else None.  With ``whiten_from = "model"`` :func:`_setup` replaces it by
    the model's (:func:`frfdd.updating.variance_weights.whiten_at`)."""
    if not settings.whiten_shapes:
        return None
    return shape_whitening([m.shape for m in measured], reference_points(measured))


def reference_points(measured: Sequence[MeasuredMode]) -> list[int]:
    """Per mode, the index of its largest measured component (the first of equal ones)."""
    return [int(np.argmax(np.abs(m.shape))) for m in measured]


def _setup(bridge: BridgeSetup, start: BridgeState, measured, fields, *, update_soil: bool, shapes: bool,
           settings: Z24StudySettings, shape_weight: float | None = None):
    parts = {prop: [ElementMatrices(em.dofs, (1.0 - a) * em.K, em.M) for em, a in zip(bridge.parts[prop], alpha)]
             for prop, alpha in (("E", start.a_E), ("G", start.a_G))}
    extra = {key: bridge.soil[key] * (start.soil[key] / getattr(bridge.params, key)) for key in bridge.soil} \
        if update_soil else {}
    linear, names = correction_model(start.system, parts, fields, extra)
    problem = ModalFitProblem(linear, names, bridge.observation, measured, shapes=shapes,
                              shape_weight=settings.shape_weight_value if shape_weight is None else shape_weight,
                              references=reference_points(measured),
                              shape_transforms=shape_transforms(measured, settings) if shapes else None)
    if shapes and settings.whiten_shapes and settings.whiten_from == "model":
        whiten_at(problem, np.zeros(len(names)))
    return problem, names, extra


def select_functions(bridge: BridgeSetup, start: BridgeState, measured: Sequence[MeasuredMode], fields: dict, *,
                     update_soil: bool, settings: Z24StudySettings,
                     refined: Mapping[str, Sequence[float]] | None = None) -> tuple[dict, list[dict]]:
    """Hold at zero the damage functions the data cannot determine, worst first.

    At the stage's start (``p = 0``) the Gauss–Markov standard deviation of every multiplier is
    computed from the whitened Jacobian (the data's stated accuracy ``data_freq_std``,
    ``data_shape_std``: it does not depend on ``shape_weight``).  While the largest exceeds
    ``settings.resolution`` that function is held and the rest recomputed: a function of the
    coarse mesh at zero (the reference value); a function a refinement added (its node in
    ``refined[prop]``, m) is taken out of the mesh, so the field is interpolated across its node
    as on the coarser mesh (the refinement there is not resolved by the data).  Tie rule:
    among standard deviations within a relative 1e-6 of the largest, the first in parameter
    order (E before G, along the girder) is held (:func:`frfdd.updating.staged.select_functions`).

    Returns
    -------
    fields, dropped
        The reduced functions and one row per held function (``parameter``, ``x_m``,
        ``property``, ``gauss_markov_std``, ``held``: ``"zero"`` or ``"coarse"``, the latter
        for a refinement taken out) in the order held.
    """
    refined = {prop: list((refined or {}).get(prop, ())) for prop in PROPERTIES}

    def evaluate(current: dict):
        problem, names, _ = _setup(bridge, start, measured, current, update_soil=update_soil, shapes=True,
                                   settings=settings)
        _, J = problem(np.zeros(len(names)))
        sigma = residual_noise_covariance(problem, freq_std=settings.data_freq_std, shape_std=settings.data_shape_std)
        return J, sigma, names, range(sum(current[prop].n_functions for prop in PROPERTIES))

    def hold(current: dict, worst: int, std: float):
        prop = "E" if worst < current["E"].n_functions else "G"
        local = worst if prop == "E" else worst - current["E"].n_functions
        node = current[prop].free_nodes[local]
        x_node = float(current[prop].nodes[node])
        added = any(abs(x_node - x) <= 1e-9 for x in refined[prop])
        row = {"parameter": f"{prop} at {x_node:g} m", "x_m": x_node, "property": prop, "gauss_markov_std": std,
               "held": "coarse" if added else "zero"}
        return {**current, prop: current[prop].without([node]) if added else current[prop].holding([node])}, row

    return staged.select_functions(dict(fields), evaluate, hold, resolution=settings.resolution)


def run_stage(bridge: BridgeSetup, start: BridgeState, measured: Sequence[MeasuredMode], *, update_soil: bool,
              settings: Z24StudySettings, name: str, shapes: bool = True, tikhonov: float = 0.0,
              functions: DamageFunctions | Mapping[str, DamageFunctions] | None = None, select: bool | None = None,
              initial: Mapping[str, Callable[[np.ndarray], np.ndarray]] | None = None,
              refined: Mapping[str, Sequence[float]] | None = None, shape_weight: float | None = None,
              weight_rule: str | None = None, p_start: np.ndarray | None = None,
              progress: Callable[[str], None] | None = None) -> StageResult:
    """Update the girder (and optionally the soil) from ``start`` to the measured modes.

    The reference values of the stage are ``start``'s: the identified multipliers ``p`` give
    ``X = X_start (1 − N p)``.  With ``tikhonov > 0`` the residual gains ``√w · p`` (a zero
    prior on the multipliers and on the soil factors' changes ``K/K_start − 1``).
    ``functions``: one set for both properties or ``{"E": ..., "G": ...}`` (default: the
    bridge's hats on ``n_damage_elements``).  ``select`` (default: ``settings.select_functions``
    for a fit with shapes and no prior) holds the functions the data cannot determine
    (:func:`select_functions`).  ``initial``: per property a field ``x → loss`` (e.g. a coarser
    fit's, :meth:`StageResult.field`) whose values at the free mesh nodes start the fit (within
    the bounds), else it starts at ``p = 0``; the comparison's "before" is then at that start.
    ``refined``: per property the nodes (m) a refinement added (see :func:`select_functions`).
    The shape weight follows ``weight_rule`` (default ``settings.weight_rule``;
    :func:`frfdd.updating.variance_weights.fit_with_weight_rule`; a fit without shapes is fixed),
    starting at ``shape_weight`` (default ``settings.shape_weight_value``).  ``p_start``: the
    full start vector (multipliers and soil factors, in this stage's order), instead of
    ``initial``.
    """
    fields = _as_fields(functions or bridge.functions(settings.n_damage_elements))
    if select is None:
        select = settings.select_functions and shapes and tikhonov == 0.0
    dropped: list[dict] = []
    if select:
        fields, dropped = select_functions(bridge, start, measured, fields, update_soil=update_soil, settings=settings,
                                           refined=refined)
    problem, names, extra = _setup(bridge, start, measured, fields, update_soil=update_soil, shapes=shapes,
                                   settings=settings, shape_weight=shape_weight)
    n_damage = sum(fields[prop].n_functions for prop in PROPERTIES)
    lower = np.r_[np.full(n_damage, settings.lower), np.full(len(extra), settings.soil_bounds[0] - 1.0)]
    upper = np.r_[np.full(n_damage, settings.upper), np.full(len(extra), settings.soil_bounds[1] - 1.0)]
    weight = np.full(len(names), np.sqrt(tikhonov))
    pairs_at: dict[bytes, list[dict]] = {}  # the pairing of every evaluated point, for the comparison

    def fun(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, J = problem(p)
        pairs_at[np.asarray(p, dtype=float).tobytes()] = problem.last["pairs"]
        if tikhonov > 0.0:
            return np.r_[r, weight * p], np.vstack([J, np.diag(weight)])
        return r, J

    p0 = np.zeros(len(names))
    if initial is not None:
        for prop in PROPERTIES:
            if prop in initial:
                start_of = sum(fields[q].n_functions for q in PROPERTIES[:PROPERTIES.index(prop)])
                nodes = fields[prop].nodes[fields[prop].free_nodes]
                p0[start_of:start_of + nodes.size] = np.asarray(initial[prop](nodes), dtype=float)
        p0 = np.clip(p0, lower, upper)
    if p_start is not None:
        p0 = np.clip(np.asarray(p_start, dtype=float), lower, upper)
    if shapes and settings.whiten_shapes and settings.whiten_from == "model" and np.any(p0 != 0.0):
        whiten_at(problem, p0)
    say = (lambda line: progress(f"  {name}: {line}")) if progress else None
    result, weights = fit_with_weight_rule(
        [problem], lambda p: trust_region_gauss_newton(fun, p, lower=lower, upper=upper, radius=0.2, ftol=1e-10,
                                                       max_iter=settings.max_iter, progress=say),
        p0, rule=(weight_rule or settings.weight_rule) if shapes else FIXED, start=problem.w_s,
        free=lambda p: free_mask(p, lower, upper), progress=say)
    before, after = pairs_at[p0.tobytes()], pairs_at[result.p.tobytes()]
    n_E = fields["E"].n_functions
    d_E = fields["E"].corrections(result.p[:n_E])
    d_G = fields["G"].corrections(result.p[n_E:n_damage])
    a_E = 1.0 - (1.0 - start.a_E) * (1.0 - d_E)
    a_G = 1.0 - (1.0 - start.a_G) * (1.0 - d_G)
    soil = dict(start.soil)
    for k, key in enumerate(extra):
        soil[key] = start.soil[key] * (1.0 + result.p[n_damage + k])
    state = bridge.state(a_E, a_G, soil, name=name)
    comparison = []
    for m, b, a in zip(measured, before, after):
        comparison.append({"mode": m.label, "measured_hz": m.freq, "before_hz": b["model_hz"], "after_hz": a["model_hz"],
                           "before_error": b["model_hz"] / m.freq - 1.0, "after_error": a["model_hz"] / m.freq - 1.0,
                           "mac_before": b["mac"], "mac_after": a["mac"]})

    def cost_function(p: np.ndarray) -> float:
        r, _ = fun(np.asarray(p, dtype=float))
        return 0.5 * float(r @ r)

    return StageResult(name, result, names, state, comparison, fields, cost_function, problem, start,
                       len(names) if tikhonov > 0.0 else 0, dropped, weights)


def free_parameters(stage: StageResult, settings: Z24StudySettings) -> np.ndarray:
    """Multipliers not held at a bound (soil factors: their own bounds;
    :func:`frfdd.updating.staged.free_mask`)."""
    n_damage = sum(stage.fields[prop].n_functions for prop in PROPERTIES)
    lower, upper = _bounds(stage.fields, stage.result.p.size - n_damage, settings)
    return free_mask(stage.result.p, lower, upper)


def upstream_jacobian(bridge: BridgeSetup, previous: StageResult, stage: StageResult) -> np.ndarray:
    """``∂r/∂p_previous``: how ``stage``'s final residuals move with the previous stage's parameters.

    ``stage`` starts from ``previous``'s state, so its element stiffness is
    ``K₀ (1 − a_start)(1 − N_previous p_previous)(1 − d)``: the derivative
    (:func:`frfdd.updating.staged.upstream_jacobian`) is that of a correction model at
    ``stage``'s final state with parts ``K₀ (1 − a_start)(1 − d)`` and the previous stage's
    functions (and its soil groups).  Prior rows of ``stage`` get zeros.
    """
    final = {prop: stage.fields[prop].corrections(stage.multipliers(prop)) for prop in PROPERTIES}
    before = previous.start
    parts = {prop: [ElementMatrices(em.dofs, (1.0 - a0) * (1.0 - d) * em.K, em.M)
                    for em, a0, d in zip(bridge.parts[prop], getattr(before, f"a_{prop}"), final[prop])]
             for prop in PROPERTIES}
    n_damage = sum(previous.fields[prop].n_functions for prop in PROPERTIES)
    soil_names = previous.names[n_damage:]
    extra = {key: bridge.soil[key] * (before.soil[key] / getattr(bridge.params, key)) for key in soil_names}
    return staged.upstream_jacobian(stage.problem, stage.state.system, parts, previous.fields, extra,
                                    n_prior=stage.n_prior)


def posterior_accuracy(stage: StageResult, settings: Z24StudySettings) -> tuple[float, float]:
    """``(σ_f, σ_s)`` the posterior of ``stage`` is computed with.

    With a weight estimated from the data (``stage.weights`` has variance components):
    ``posterior_noise = "larger"`` takes per group the larger of the stated accuracy and the
    misfit's own (the band never narrower than the stated accuracy gives, wider where the
    misfit shows noisier data: the scale-factor convention ``max(1, σ̂/σ)``); ``"misfit"`` the
    misfit's own.  Otherwise, and for ``"stated"``, the stated ``data_freq_std``, ``data_shape_std``.
    """
    estimate = stage.weights
    stated = (settings.data_freq_std, settings.data_shape_std)
    if settings.posterior_noise == "stated" or getattr(estimate, "components", None) is None:
        return stated
    misfit = (float(estimate.freq_std), float(estimate.shape_std))
    return misfit if settings.posterior_noise == "misfit" else (max(stated[0], misfit[0]), max(stated[1], misfit[1]))


def stage_uncertainty(stage: StageResult, settings: Z24StudySettings, *,
                      upstream: tuple[np.ndarray, ParameterUncertainty] | None = None) -> ParameterUncertainty:
    """Posterior covariance of ``stage``'s parameters from its final Jacobian and the data's accuracy
    (:func:`posterior_accuracy`).

    ``upstream``: ``(∂r/∂p_previous, the previous stage's uncertainty)`` to add the previous
    stage's error (:func:`upstream_jacobian`).
    """
    freq_std, shape_std = posterior_accuracy(stage, settings)
    sigma = residual_noise_covariance(stage.problem, freq_std=freq_std, shape_std=shape_std, n_prior=stage.n_prior)
    extra = None if upstream is None else (upstream[0], upstream[1].covariance)
    return gauss_newton_covariance(stage.result.jacobian, sigma, stage.names, free=free_parameters(stage, settings),
                                   resolution=settings.resolution, upstream=extra)


def _bounds(fields: dict, n_soil: int, settings: Z24StudySettings) -> tuple[np.ndarray, np.ndarray]:
    n_damage = sum(fields[prop].n_functions for prop in PROPERTIES)
    return (np.r_[np.full(n_damage, settings.lower), np.full(n_soil, settings.soil_bounds[0] - 1.0)],
            np.r_[np.full(n_damage, settings.upper), np.full(n_soil, settings.soil_bounds[1] - 1.0)])


def _joint_stage(bridge: BridgeSetup, stage: StageResult, p: np.ndarray, r: np.ndarray, J: np.ndarray,
                 joint: TrustRegionResult, start: BridgeState, problem: ModalFitProblem,
                 weights=None) -> StageResult:
    """``stage`` with the jointly refined multipliers ``p`` (residuals ``r``, Jacobian ``J``)."""
    n_E = stage.fields["E"].n_functions
    n_damage = n_E + stage.fields["G"].n_functions
    d = {"E": stage.fields["E"].corrections(p[:n_E]), "G": stage.fields["G"].corrections(p[n_E:n_damage])}
    soil = dict(start.soil)
    for k, key in enumerate(stage.names[n_damage:]):
        soil[key] = start.soil[key] * (1.0 + p[n_damage + k])
    state = bridge.state(1.0 - (1.0 - start.a_E) * (1.0 - d["E"]), 1.0 - (1.0 - start.a_G) * (1.0 - d["G"]), soil,
                         name=stage.name)
    comparison = [{**row, "after_hz": pair["model_hz"], "after_error": pair["model_hz"] / row["measured_hz"] - 1.0,
                   "mac_after": pair["mac"]} for row, pair in zip(stage.comparison, problem.last["pairs"])]
    result = TrustRegionResult(p, 0.5 * float(r @ r), joint.converged, joint.iterations, joint.history, r, J,
                               joint.wall_time, f"joint refinement: {joint.message}")
    return StageResult(stage.name, result, list(stage.names), state, comparison, stage.fields, None, problem, start,
                       0, stage.dropped, weights)


def run_joint(bridge: BridgeSetup, stage1: StageResult, stage2: StageResult, settings: Z24StudySettings, *,
              progress: Callable[[str], None] | None = None) -> tuple[StageResult, StageResult, TrustRegionResult]:
    """Both stages refined together: ``min ½‖r₁(p₁)‖² + ½‖r₂(p₁, p₂)‖²`` from the sequential result.

    ``r₁`` is stage 1's residual (reference data, reference model ``p₁``); ``r₂`` that of the
    damaged data against the damaged model ``a = 1 − (1 − a₀)(1 − N₁p₁)(1 − N₂p₂)``
    (:class:`~frfdd.updating.modal_fit.ProductCorrectionModel`, the soil of ``p₁``), with the
    stages' own functions, weights and bounds.  The damaged data thereby inform the reference
    (the soil, which stage 2 alone keeps fixed, in particular), and the Jacobian
    ``[[J₁, 0], [J₂₁, J₂]]`` gives the posterior of both together.

    Returns
    -------
    stage1, stage2, joint
        The stages with the refined multipliers (``result.jacobian``: each stage's block) and
        the joint trust-region result (parameters ``p₁`` then ``p₂``).
    """
    n_damage2 = sum(stage2.fields[prop].n_functions for prop in PROPERTIES)
    if stage1.n_prior or stage2.n_prior or stage2.start is not stage1.state or len(stage2.names) != n_damage2:
        raise UpdateError("run_joint: needs two stages without a prior, the second started from the first's state "
                          "and without soil factors of its own")
    start = stage1.start
    p1, p2 = stage1.result.p, stage2.result.p
    n1, n2 = p1.size, p2.size
    n_damage1 = sum(stage1.fields[prop].n_functions for prop in PROPERTIES)
    soil_names = stage1.names[n_damage1:]
    extra = {key: bridge.soil[key] * (start.soil[key] / getattr(bridge.params, key)) for key in soil_names}
    base = bridge.state(np.zeros_like(start.a_E), np.zeros_like(start.a_G), start.soil).system
    model = ProductCorrectionModel(base, bridge.parts, {"E": 1.0 - start.a_E, "G": 1.0 - start.a_G},
                                   [("", stage1.fields), ("d", stage2.fields)], extra)
    names = list(stage1.names) + [f"d{name}" for name in stage2.names]
    if sorted(names) != sorted(model.names):
        raise UpdateError(f"run_joint: the stages' parameters {names} differ from the model's {model.names}")
    problem1 = copy.copy(stage1.problem)  # its weight is set here: the sequential stage 1 keeps its own
    problem2 = ModalFitProblem(model, names, bridge.observation, stage2.problem.measured, shapes=stage2.problem.shapes,
                               shape_weight=stage2.problem.w_s, references=stage2.problem.references,
                               shape_transforms=stage2.problem.shape_transforms)
    problem2.noise_shapes = stage2.problem.noise_shapes

    def fun(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r1, J1 = problem1(p[:n1])
        r2, J2 = problem2(p)
        return np.r_[r1, r2], np.block([[J1, np.zeros((J1.shape[0], n2))], [J2]])

    lower1, upper1 = _bounds(stage1.fields, len(soil_names), settings)
    lower2, upper2 = _bounds(stage2.fields, 0, settings)
    lower, upper = np.r_[lower1, lower2], np.r_[upper1, upper2]
    say = (lambda line: progress(f"  joint: {line}")) if progress else None
    joint, weights = fit_with_weight_rule(
        [problem1, problem2], lambda p: trust_region_gauss_newton(fun, p, lower=lower, upper=upper, radius=0.05,
                                                                  max_iter=settings.max_iter, ftol=1e-10, progress=say),
        np.r_[p1, p2], rule=settings.weight_rule, start=problem2.w_s,
        free=lambda p: free_mask(p, lower, upper), progress=say,
        reweight=(lambda p: (whiten_at(problem1, p[:n1]), whiten_at(problem2, p)))
        if settings.whiten_shapes and settings.whiten_from == "model" else None)
    p = joint.p
    r1, J1 = problem1(p[:n1])  # both evaluated at the result: their pairings for the comparison
    r2, J2 = problem2(p)
    one = _joint_stage(bridge, stage1, p[:n1], r1, J1, joint, start, problem1, weights)
    two = _joint_stage(bridge, stage2, p[n1:], r2, J2[:, n1:], joint, one.state, problem2, weights)
    return one, two, joint


def joint_uncertainty(stage1: StageResult, stage2: StageResult, joint: TrustRegionResult,
                      settings: Z24StudySettings) -> tuple[ParameterUncertainty, ParameterUncertainty]:
    """Posterior of the joint estimate (:func:`run_joint`), split into its two stages' parameters."""
    sigma = [residual_noise_covariance(stage.problem, **dict(zip(("freq_std", "shape_std"),
                                                                 posterior_accuracy(stage, settings))))
             for stage in (stage1, stage2)]
    m1 = sigma[0].shape[0]
    total = np.zeros((m1 + sigma[1].shape[0],) * 2)
    total[:m1, :m1], total[m1:, m1:] = sigma
    free = np.r_[free_parameters(stage1, settings), free_parameters(stage2, settings)]
    full = gauss_newton_covariance(joint.jacobian, total, stage1.names + [f"d{n}" for n in stage2.names], free=free,
                                   resolution=settings.resolution)
    n1 = len(stage1.names)
    return full.subset(range(n1), stage1.names), full.subset(range(n1, len(full.names)), stage2.names)


def damage_peaks(stage: StageResult, grid: np.ndarray = FIELD_GRID) -> dict:
    """Largest identified loss of each property and where it lies (m).

    Tie rule: the first grid point (smallest x) whose loss lies within a relative 1e-6 of the
    field's range of the largest (:func:`frfdd.ties.peak_index` on ``loss − min loss``).
    """
    peaks = {}
    for prop, label in (("E", "bending"), ("G", "torsion")):
        values = stage.field(prop, grid)
        k = int(peak_index(values - values.min()))
        peaks[f"{label}_peak_x"] = float(grid[k])
        peaks[f"{label}_peak"] = float(values[k])
    return peaks
