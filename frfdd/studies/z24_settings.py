"""Settings of the bridge study (:mod:`frfdd.studies.z24`), checked at construction."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

from frfdd.errors import ModelError, OptionError
from frfdd.settings_checks import (
    SettingCheck,
    SettingRelation,
    check_settings,
    increasing_pair,
    instance_of,
    integer_at_least,
    number_in,
)
from frfdd.structures import z24
from frfdd.updating.uncertainty import maximum_likelihood_shape_weight
from frfdd.updating.variance_weights import DISCREPANCY, WEIGHT_RULES

__all__ = ["NOISE_WEIGHT", "SeedCountError", "Z24StudySettings", "check_seed_count", "check_worker_count", "seeds_bytes"]

NOISE_WEIGHT = "noise"
"""The ``shape_weight`` that follows from the data's stated accuracy (maximum likelihood)."""


def _as_weight(value: Any) -> float | None:
    """A finite number >= 0 from a number or its text (the CLI passes text), else None."""
    if isinstance(value, bool):
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) and number >= 0.0 else None


_SHAPE_WEIGHT = SettingCheck(f"{NOISE_WEIGHT!r} or a finite number >= 0",
                             lambda v: v == NOISE_WEIGHT or _as_weight(v) is not None,
                             lambda v: v if v == NOISE_WEIGHT else _as_weight(v))

#: The rules of :class:`Z24StudySettings` (one per field).  Multipliers act as ``X = X₀ (1 − a)``,
#: so ``a`` (and a loss) must stay below 1.
_Z24_CHECKS: dict[str, SettingCheck] = {
    "seed": integer_at_least(0),
    "freq_noise": number_in(0.0),
    "shape_noise": number_in(0.0),
    "shape_weight": _SHAPE_WEIGHT,
    "weight_rule": SettingCheck(" or ".join(repr(rule) for rule in WEIGHT_RULES), lambda v: v in WEIGHT_RULES),
    "whiten_shapes": instance_of(bool),
    "whiten_from": SettingCheck("'model' or 'data'", lambda v: v in ("model", "data")),
    "posterior_noise": SettingCheck("'larger', 'misfit' or 'stated'", lambda v: v in ("larger", "misfit", "stated")),
    "joint": instance_of(bool),
    "n_damage_elements": integer_at_least(2),  # the outer nodes are held: two elements leave one free
    "crack_centre": number_in(0.0, sum(z24.SPANS)),
    "crack_half_width": number_in(0.0, lower_open=True),
    "bending_loss": number_in(0.0, 1.0, upper_open=True),
    "torsion_loss": number_in(0.0, 1.0, upper_open=True),
    "secondary_bending_loss": number_in(0.0, 1.0, upper_open=True),
    "secondary_centre": number_in(0.0, sum(z24.SPANS)),
    "secondary_half_width": number_in(0.0, lower_open=True),
    "secondary_level": number_in(0.0, 1.0, lower_open=True, upper_open=True),
    "secondary_model_error": number_in(0.0),
    "true_K_vp": number_in(0.0, lower_open=True),
    "true_K_ha": number_in(0.0, lower_open=True),
    "lower": number_in(upper=1.0, upper_open=True),
    "upper": number_in(upper=1.0, upper_open=True),
    "soil_bounds": increasing_pair(0.0),
    "max_iter": integer_at_least(1),
    "paper_tikhonov": number_in(0.0),
    "resolution": number_in(0.0, lower_open=True),
    "select_functions": instance_of(bool),
    "refine_levels": integer_at_least(0),
    "refine_sigma": number_in(0.0, lower_open=True),
    "refine_test": instance_of(bool),
    "data_freq_std": number_in(0.0, lower_open=True),
    "data_shape_std": number_in(0.0, lower_open=True),
}
_Z24_RELATIONS = (SettingRelation(("lower", "upper"), "lower < upper", lambda s: s.lower < s.upper),)


@dataclass(frozen=True)
class Z24StudySettings:
    """Settings of the bridge study (SI; losses and noise as fractions).

    Attributes
    ----------
    seed
        Seed of the simulated noise (stage 1 uses it, stage 2 ``seed + 1``).
    freq_noise, shape_noise
        Relative frequency noise and shape noise (of the largest component) of the simulated
        data, standard deviations.
    shape_weight
        ``w_s`` of eq 21 (frequencies have ``w_f = 1``).  ``"noise"`` (the default): the
        maximum-likelihood weight of the data's stated accuracy, ``w_s = 2 σ_f / σ_s``
        (``σ_f = data_freq_std``, ``σ_s = data_shape_std``; 0.7 for 0.7 % and 2 %), which gives
        a shape residual the noise of a frequency residual (``r_f = λ/λ̃ − 1`` has ``2 σ_f``):
        with ``whiten_shapes`` every residual then carries independent noise of one standard
        deviation, the least-squares estimate is the maximum-likelihood (Gauss–Markov) one and
        the expected final cost is the discrepancy level ``½ m (2 σ_f)²``.  A number (e.g. the
        paper's 0.1) overrides it.  With ``weight_rule = "discrepancy"`` (the default) it is
        only the start of the estimate from the data.
    weight_rule
        How the shape weight of every fit with shapes is chosen (:mod:`frfdd.updating.variance_weights`;
        the two stages together: :mod:`frfdd.studies.z24_weights`).
        ``"discrepancy"`` (default): variance-component estimation from the fit's own misfit —
        refit until the frequencies and the shape ratios each have a weighted sum of squares
        equal to their share of the redundancy (``w_s = σ̂_f/σ̂_s``), starting from
        ``shape_weight``; the result does not depend on the start (measured over
        ``shape_weight`` 0.05–0.7) and the misfit estimates the data's accuracy.
        ``"fixed"``: ``shape_weight`` as given.
    whiten_shapes
        Weight each mode's shape ratios by ``T = L⁻¹``, ``L Lᵀ = ρ² (I + q qᵀ)`` (the ratios'
        noise covariance, :func:`frfdd.updating.uncertainty.shape_whitening`): the noise of the
        reference component, common to all of a mode's ratios, is taken out.  False: each ratio
        weighted alone, as the paper's eq 21.
    whiten_from
        The shapes ``q``, ``ρ`` (and the posterior's noise covariance) are evaluated at.
        ``"model"`` (default): the model's shapes — at the fit's start, then at each refit's
        previous estimate (iteratively reweighted) — noise-free, so the weights do not depend
        on the noise they weight.  ``"data"``: the measured shapes; the weights then correlate
        with the noise and bias the torsion field (measured over 150 draws on the coarse mesh:
        +0.03 at 36.25 m, −0.02 at 21.75 m, against none from the model's shapes) and widen its
        spread beyond the posterior (10–20 %).
    posterior_noise
        The noise the posterior covariance assumes, with ``weight_rule = "discrepancy"`` (a fixed
        weight: the stated accuracy).  ``"larger"`` (default): per group the larger of the stated
        accuracy and the misfit's own (its variance components), so a band is never narrower
        than the stated accuracy gives and widens when the data are noisier than stated (4 %
        shape noise stated as 2 %: the misfit reads 3.8 %, and over seeds 1, 3, …, 19 the
        torsion spread at the crack is 0.12 against a posterior 0.11, instead of 0.06).
        ``"misfit"``: the misfit's own (its frequency accuracy has ~6 degrees of freedom: seeds
        1, 3, …, 19 give 0.20–1.05 % for a true 0.7 %, so a band can come out too narrow).
        ``"stated"``: ``data_freq_std``, ``data_shape_std``.
    joint
        After the two stages, refine both together (``run_joint`` in :mod:`frfdd.studies.z24_stages`): one
        least-squares fit of the reference data by the reference model and of the damaged data
        by the damaged model (reference × damage), so the damaged data inform the reference
        (the soil in particular) and the damage's posterior carries the reference's error
        exactly rather than as a propagated first-order term.
    n_damage_elements
        Damage elements over the girder; the outer nodes are held at zero.
    crack_centre, crack_half_width, bending_loss, torsion_loss
        The simulated crack zone: centre and taper half-width (m), peak losses.
    secondary_bending_loss, secondary_centre, secondary_half_width
        A secondary loss of bending stiffness in the simulated damaged state (peak loss, centre
        and taper half-width, m; 0: none, the default), to measure the power of the secondary test.
    secondary_level
        The family-wise level of the secondary-loss test
        (:func:`frfdd.studies.z24_seeds.secondary_test`): the chance that it flags a loss away
        from the crack when there is none.
    secondary_model_error
        The model error the secondary test allows for in every tested damage function, in its
        posterior standard deviations (``model_error`` of
        :func:`frfdd.updating.familywise.familywise_test`): the reference model cannot represent
        the as-built state near the abutments, and with a crack present the damage fit absorbs
        part of that error away from the crack, which the posterior, of the noise alone, does not
        hold.  Its size lies between the root mean square and the largest of the noise-free
        fit's bias over the tested functions (``scripts/bench_z24_secondary.py``).
    true_K_vp, true_K_ha
        Soil values of the as-built truth, N/m³.
    lower, upper
        Bounds on the damage-function multipliers (correction factors ``a``).
    soil_bounds
        Bounds on the soil factors ``K/K_start`` (the stage's starting values).
    max_iter
        Trust-region iteration limit per stage.
    paper_tikhonov
        Weight of the zero prior on all unknowns (multipliers and soil-factor changes) of both
        paper-data stages.
    resolution
        Largest posterior standard deviation of a damage-function multiplier that the data
        determine (correction-factor units: 0.1 is 10 points of loss).
    select_functions
        Hold at zero, before each stage's fit, the damage functions whose Gauss–Markov standard
        deviation (from the data's stated accuracy, at the stage's start) exceeds
        ``resolution`` (reported as not determined), one at a time, worst first.
    refine_levels
        Coarse-to-fine damage functions (bridge paper, section 2.2): after the coarse stage 2,
        this many times, the damage elements on either side of every node whose identified
        loss is significant (above ``refine_sigma`` posterior standard deviations) are halved
        and stage 2 is fitted again on the refined mesh from the coarse result.  A refined
        function the data cannot determine (the ``resolution`` rule) is taken out again, so the
        coarse interpolation stands there.  0: the coarse mesh only.
    refine_sigma
        The significance of a loss that calls for refinement, in posterior standard deviations.
    refine_test
        Keep a refinement only if the data support it: its misfit, in units of the stated
        accuracy, drops by more than its added functions give by chance (p < 0.05 for
        ``χ²_k``, :func:`frfdd.studies.z24_refinement.refinement_support`); else the coarser fit
        stands.  On by default, as the model-selection rule (its measured effect over seeds is in
        the documentation's benchmarks page).
    data_freq_std, data_shape_std
        The data's stated accuracy, used for the selection, the refinement's test and (see
        ``posterior_noise``) the posterior covariance:
        relative frequency std and shape std (of the largest component).  The simulated data's
        noise is ``freq_noise``/``shape_noise``; these are what an analyst would state.

    Raises
    ------
    OptionError
        At construction (also by :meth:`with_values` and ``dataclasses.replace``), for a value
        out of its range: the message names the setting, the value and the range.
    """

    seed: int = 1
    freq_noise: float = 0.007
    shape_noise: float = 0.02
    shape_weight: float | str = NOISE_WEIGHT
    weight_rule: str = DISCREPANCY
    whiten_shapes: bool = True
    whiten_from: str = "model"
    posterior_noise: str = "larger"
    joint: bool = True
    n_damage_elements: int = 8
    crack_centre: float = 44.0
    crack_half_width: float = 6.0
    bending_loss: float = 0.35
    torsion_loss: float = 0.24
    secondary_bending_loss: float = 0.0
    secondary_centre: float = 15.0
    secondary_half_width: float = 6.0
    secondary_level: float = 0.05
    secondary_model_error: float = 0.4
    true_K_vp: float = 157e6
    true_K_ha: float = 145e6
    lower: float = -0.5
    upper: float = 0.9
    soil_bounds: tuple[float, float] = (0.2, 5.0)
    max_iter: int = 60
    paper_tikhonov: float = 0.03
    resolution: float = 0.1
    select_functions: bool = True
    refine_levels: int = 1
    refine_sigma: float = 2.0
    refine_test: bool = True
    data_freq_std: float = 0.007
    data_shape_std: float = 0.02

    def __post_init__(self) -> None:
        check_settings(self, "", _Z24_CHECKS, _Z24_RELATIONS)

    @property
    def shape_weight_value(self) -> float:
        """``w_s`` as a number: ``shape_weight``, or the maximum-likelihood weight for ``"noise"``."""
        if self.shape_weight == NOISE_WEIGHT:
            return maximum_likelihood_shape_weight(self.data_freq_std, self.data_shape_std)
        return float(self.shape_weight)

    def with_values(self, **values) -> Z24StudySettings:
        """A copy with some settings replaced."""
        unknown = set(values) - set(asdict(self))
        if unknown:
            raise OptionError(f"unknown bridge-study setting(s) {sorted(unknown)}; known: {sorted(asdict(self))}")
        return replace(self, **values)


class SeedCountError(OptionError, ModelError):
    """A count of noise realisations (``--seeds``, ``n_seeds``) that is not an integer >= 0, or
    whose realisations do not fit in memory: an :class:`~frfdd.errors.OptionError`, and a
    :class:`~frfdd.errors.ModelError` for callers that catch the study's settings errors as such."""


#: Grid points of a realisation's identified fields (``frfdd.studies.z24_stages.FIELD_GRID``: 0–58 m by 0.1 m).
_FIELD_POINTS = 581


def seeds_bytes(n_seeds: int) -> float:
    """A lower bound of the memory a seeds study of ``n_seeds`` realisations holds, bytes: the list of
    seeds (36 B each) and every realisation's identified loss of bending and torsion on the field grid."""
    return float(n_seeds) * (36.0 + 2 * 8.0 * _FIELD_POINTS)


def check_seed_count(n_seeds: int, *, name: str = "seeds") -> None:
    """Refuse a seeds study (``frfdd study z24 --seeds N``) beyond the memory, before any realisation runs.

    Parameters
    ----------
    n_seeds
        Noise realisations (0: no seeds study).
    name
        How the count is named in the message (the CLI: ``"--seeds"``).

    Raises
    ------
    SeedCountError
        For a count that is not an integer >= 0, or whose realisations do not fit
        (:func:`seeds_bytes`, ``frfdd.resources``); the message names the product and a way down.
    """
    from frfdd.resources import format_count, require_memory

    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 0:
        raise SeedCountError(f"{name} = {n_seeds!r}: must be an integer >= 0 (noise realisations; 0: none)")
    require_memory(seeds_bytes(n_seeds), f"{format_count(n_seeds)} realisations (each a simulated two-stage update) × "
                                         f"2 fields of {_FIELD_POINTS} points", f"use fewer seeds ({name})",
                   subject=f"{name} {n_seeds}: the seeds study", error=SeedCountError)


def check_worker_count(n_jobs: int, *, name: str = "n_jobs") -> None:
    """Refuse a worker count of the seeds study that is not an integer >= 1.

    Parameters
    ----------
    n_jobs
        Worker processes (1: the realisations run in this process).
    name
        How the count is named in the message (the CLI: ``"--n-jobs"``).

    Raises
    ------
    OptionError
        Naming the input and the valid values.
    """
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs < 1:
        raise OptionError(f"{name} = {n_jobs!r}: must be an integer >= 1 (worker processes; 1: none)")
