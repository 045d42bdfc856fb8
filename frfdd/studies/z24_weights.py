"""The shape weight of the bridge study chosen from the data, for its two sequential stages.

``weight_rule = "discrepancy"`` (the default of :class:`~frfdd.studies.z24_settings.Z24StudySettings`):
variance-component estimation (:mod:`frfdd.updating.variance_weights`).  One stage's 4–5
frequencies leave only 2–3 degrees of freedom for their variance, too few for a stable estimate,
so the weight is estimated from both stages as one fit: :func:`settle_sequential_weight` for the
sequential stages (residuals ``[r₁; r₂]``, Jacobian ``[[J₁, 0], [∂r₂/∂p₁, J₂]]``,
:func:`frfdd.updating.staged.sequential_jacobian`), then again in the joint fit (``run_joint``
of :mod:`frfdd.studies.z24_stages`).  ``weight_rule = "fixed"``: ``shape_weight`` as given.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from frfdd.structures.z24_states import BridgeSetup
from frfdd.studies.z24_settings import Z24StudySettings
from frfdd.studies.z24_stages import (
    StageResult,
    free_parameters,
    run_stage,
    upstream_jacobian,
)
from frfdd.updating.staged import sequential_jacobian
from frfdd.updating.uncertainty import VarianceComponents
from frfdd.updating.variance_weights import (
    FIXED,
    linearised_weight,
    settle_weight,
    stacked_groups,
)

__all__ = ["pair_weight", "settle_sequential_weight"]


def pair_weight(bridge: BridgeSetup, stage1: StageResult, stage2: StageResult,
                settings: Z24StudySettings) -> tuple[float, VarianceComponents]:
    """:func:`~frfdd.updating.variance_weights.linearised_weight` of two sequential stages as one
    fit: residuals ``[r₁; r₂]``, Jacobian ``[[J₁, 0], [∂r₂/∂p₁, J₂]]``
    (:func:`~frfdd.studies.z24_stages.upstream_jacobian`), the frequencies of both stages one
    group and their shapes another.  Both stages must have been fitted with the same shape weight."""
    J = sequential_jacobian(stage1.result.jacobian, stage2.result.jacobian, upstream_jacobian(bridge, stage1, stage2))
    r = np.r_[stage1.result.residual, stage2.result.residual]
    free = np.r_[free_parameters(stage1, settings), free_parameters(stage2, settings)]
    return linearised_weight(r, J, stacked_groups([stage1.problem, stage2.problem]), free=free)


def settle_sequential_weight(bridge: BridgeSetup, stage1: StageResult, stage2: StageResult, measured1, measured2,
                             settings: Z24StudySettings, *,
                             progress: Callable[[str], None] | None = None) -> tuple[StageResult, StageResult]:
    """Refit two sequential stages (stage 1 with soil factors, stage 2 from its state) with the
    shape weight of :func:`pair_weight` until it changes by less than
    :data:`~frfdd.updating.variance_weights.WEIGHT_TOL`
    (:func:`~frfdd.updating.variance_weights.settle_weight`).

    Each refit starts at the previous estimate on the same damage functions (the ones held as
    not determined stay held: that choice does not depend on the weight).  Returns the two
    stages, each with the :class:`~frfdd.updating.variance_weights.WeightEstimate` of the pair.
    """
    def refit_one(stage, start, measured, weight, update_soil):
        new = run_stage(bridge, start, measured, update_soil=update_soil, settings=settings, name=stage.name,
                        functions=stage.fields, select=False, p_start=stage.result.p, shape_weight=weight,
                        weight_rule=FIXED, progress=progress)
        comparison = [{**row, **{key: old[key] for key in ("before_hz", "before_error", "mac_before")}}
                      for row, old in zip(new.comparison, stage.comparison)]
        return replace(new, comparison=comparison, dropped=stage.dropped)

    def refit(pair, weight):
        one = refit_one(pair[0], pair[0].start, measured1, weight, True)
        return one, refit_one(pair[1], one.state, measured2, weight, False)

    (stage1, stage2), estimate = settle_weight(
        (stage1, stage2), lambda pair: pair_weight(bridge, pair[0], pair[1], settings), refit, stage1.problem.w_s,
        progress=(lambda line: progress(f"  stages 1 + 2, {line}")) if progress else None)
    return replace(stage1, weights=estimate), replace(stage2, weights=estimate)
