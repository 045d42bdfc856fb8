"""Coarse-to-fine damage functions of the bridge study (the bridge paper's section 2.2).

After the coarse stage 2, :func:`refine_fields` halves the damage elements next to every node
whose identified loss is significant; :func:`run_coarse_to_fine` fits stage 2 again on the
refined mesh (a refined function the data cannot determine is taken out again) and, with
``refine_test``, keeps the refinement only if :func:`refinement_support` says the data support
it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from frfdd.structures.z24_states import BridgeSetup
from frfdd.studies.z24_settings import Z24StudySettings
from frfdd.studies.z24_stages import (
    PROPERTIES,
    StageResult,
    run_stage,
    stage_uncertainty,
    upstream_jacobian,
)
from frfdd.updating import DamageFunctions, MeasuredMode, staged
from frfdd.updating.uncertainty import ParameterUncertainty, residual_noise_covariance
from frfdd.updating.variance_weights import FIXED

__all__ = ["CoarseToFine", "refine_fields", "refinement_support", "run_coarse_to_fine"]


def refine_fields(bridge: BridgeSetup, stage: StageResult, uncertainty: ParameterUncertainty,
                  settings: Z24StudySettings, refined: Mapping[str, Sequence[float]] | None = None,
                  rejected: Mapping[str, Sequence[float]] | None = None) -> tuple[dict, list[dict], dict]:
    """One coarse-to-fine step: halve the damage elements next to every significant loss.

    Criterion: a free function whose multiplier (the loss at its node) exceeds
    ``settings.refine_sigma`` times its posterior standard deviation (``uncertainty``) is a
    significant loss; the damage elements on either side of its node are halved
    (:meth:`~frfdd.updating.DamageFunctions.bisected`), unless a half would span fewer than
    two finite elements.  The refined meshes hold only their ends: the
    functions held as not determined on the coarser mesh are judged again on the refined one
    (:func:`~frfdd.studies.z24_stages.select_functions`).  Nodes in ``rejected`` (per property, m: refinements the data
    did not resolve before) are not added again.

    Returns
    -------
    fields, rows, refined
        The refined functions per property; one row per significant node (``property``,
        ``x_m``, ``loss``, ``std``, ``new_nodes`` and, as text, ``added``: the new nodes, m); and per property every node
        added by refinement so far (``refined`` and this step's), m.
    """
    length = 2.0 * float(np.diff(bridge.centres).max())  # a damage element spans two finite elements at least
    refined = {prop: list((refined or {}).get(prop, ())) for prop in PROPERTIES}
    fields, rows = {}, []
    for prop in PROPERTIES:
        functions = stage.fields[prop]
        open_mesh = DamageFunctions(functions.centres, functions.nodes, held_zero=(0, -1))
        p, std = stage.multipliers(prop), uncertainty.std[stage.columns(prop)]
        no = [float(x) for x in (rejected or {}).get(prop, ())]

        def bisect(nodes: list[int], mesh: DamageFunctions = open_mesh, no: list[float] = no) -> DamageFunctions:
            fine = mesh.bisected(nodes, min_length=length)
            again = [j for j, x in enumerate(fine.nodes) if any(abs(x - r) <= 1e-9 for r in no)]
            return fine.without(again) if again else fine

        around = []
        for k, node in enumerate(functions.free_nodes):
            if np.isfinite(std[k]) and p[k] > settings.refine_sigma * std[k]:
                around.append(node)
                added = sorted(set(bisect([node]).nodes.tolist()) - set(open_mesh.nodes.tolist()))
                rows.append({"property": prop, "x_m": float(functions.nodes[node]), "loss": float(p[k]),
                             "std": float(std[k]), "new_nodes": added,
                             "added": ", ".join(f"{x:g}" for x in added) or "none"})
        fine = bisect(around)
        refined[prop] = sorted(set(refined[prop]) | (set(fine.nodes.tolist()) - set(functions.nodes.tolist())))
        fields[prop] = fine
    return fields, rows, refined


@dataclass(frozen=True, eq=False)
class CoarseToFine:
    """The coarse-to-fine stage 2 (:func:`run_coarse_to_fine`).

    Attributes
    ----------
    stage
        The final (finest) stage 2.
    coarse
        The stage-2 fit on each mesh before the last, coarsest first.
    steps
        Per refinement step, the rows of :func:`refine_fields` (significant nodes and the nodes
        added next to them).
    refined
        Per property, the nodes (m) added by refinement that the final mesh keeps.
    posteriors
        The posterior (stage 1's error propagated) of each fit in ``coarse``, on which its
        significant losses were judged.
    rejected
        With ``settings.refine_test``: the refinement the data did not support (``level``,
        :func:`refinement_support`'s values and the step's ``rows``), if any.
    """

    stage: StageResult
    coarse: list
    steps: list
    refined: dict
    posteriors: list = field(default_factory=list)
    rejected: list = field(default_factory=list)


def run_coarse_to_fine(bridge: BridgeSetup, stage1: StageResult, stage2: StageResult,
                       measured: Sequence[MeasuredMode], settings: Z24StudySettings, *,
                       progress: Callable[[str], None] | None = None) -> CoarseToFine:
    """Refine stage 2's damage functions where its loss is significant (bridge paper, section 2.2).

    Up to ``settings.refine_levels`` times: the posterior of the current stage 2 (stage 1's
    error propagated, :func:`stage_uncertainty`), the significant losses and the refined
    meshes (:func:`refine_fields`), and stage 2 fitted again on them from stage 1's state,
    starting at the current field (the refined mesh represents it exactly) with the
    ``resolution`` rule: a refined function the data cannot determine is taken out, a coarse
    one held at zero (:func:`~frfdd.studies.z24_stages.select_functions`).  Stops early when no loss is significant or
    the mesh cannot be refined further.  The refined stage's "before" columns are those of the
    reference model (the coarse stage's, which started there).  Each step's rows (those of
    :func:`refine_fields`) gain ``kept``: the new nodes the resolution rule kept.  With
    ``settings.refine_test`` a refinement whose misfit drop the data do not support
    (:func:`refinement_support`, p ≥ 0.05) is dropped and the refinement stops.
    """
    u1 = stage_uncertainty(stage1, settings)
    coarse, steps, posteriors, rejections = [], [], [], []
    refined: dict = {prop: [] for prop in PROPERTIES}
    rejected: dict = {prop: [] for prop in PROPERTIES}
    current = stage2
    for level in range(settings.refine_levels):
        u2 = stage_uncertainty(current, settings, upstream=(upstream_jacobian(bridge, stage1, current), u1))
        fields, rows, candidate = refine_fields(bridge, current, u2, settings, refined, rejected)
        grew = any(set(fields[prop].nodes.tolist()) - set(current.fields[prop].nodes.tolist()) for prop in PROPERTIES)
        if not grew:
            break
        if progress:
            progress(f"  stage 2, refinement {level + 1}: significant loss at "
                     + ", ".join(f"{r['property']} {r['x_m']:g} m" for r in rows))
        initial = {prop: (lambda x, st=current, prop=prop: st.field(prop, x)) for prop in PROPERTIES}
        fine = run_stage(bridge, stage1.state, measured, update_soil=False, settings=settings, name=current.name,
                         functions=fields, initial=initial, refined=candidate, shape_weight=current.problem.w_s,
                         weight_rule=FIXED, progress=progress)
        fine = replace(fine, weights=current.weights)
        comparison = [{**row, **{key: first[key] for key in ("before_hz", "before_error", "mac_before")}}
                      for row, first in zip(fine.comparison, stage2.comparison)]
        fine = replace(fine, comparison=comparison)
        kept = {prop: [x for x in candidate[prop] if np.any(np.abs(fine.fields[prop].nodes - x) <= 1e-9)]
                for prop in PROPERTIES}
        for prop in PROPERTIES:
            rejected[prop] = sorted(set(rejected[prop]) | (set(candidate[prop]) - set(kept[prop])))
        for row in rows:
            row["kept"] = ", ".join(f"{x:g}" for x in row["new_nodes"]
                                    if any(abs(x - k) <= 1e-9 for k in kept[row["property"]])) or "none"
        if settings.refine_test:
            support = refinement_support(current, fine, settings)
            if not support["p_value"] < 0.05:  # the data do not support it: the coarser fit stands
                if progress:
                    progress(f"  stage 2, refinement {level + 1} not supported by the data "
                             f"(Δχ² {support['delta_chi2']:.2f} for {support['added']} functions, "
                             f"p = {support['p_value']:.2f}): the coarser fit stands")
                rejections.append({"level": level + 1, **support, "rows": rows})
                break
        coarse.append(current)
        posteriors.append(u2)
        steps.append(rows)
        refined, current = kept, fine
    return CoarseToFine(current, coarse, steps, refined, posteriors, rejections)


def refinement_support(coarse: StageResult, fine: StageResult, settings: Z24StudySettings) -> dict:
    """Do the data support a refinement?  The misfit of the coarse and the refined fit of the
    same data from the same start, in units of the stated accuracy
    (:func:`frfdd.updating.staged.refinement_support`): if the added functions only fit noise,
    the drop ``Δχ²`` is about ``χ²_k`` (``k`` added functions); ``p_value`` is the chance of a
    drop at least as large then.

    Returns
    -------
    dict
        ``delta_chi2``, ``added`` (``k``), ``p_value`` (NaN for ``k < 1``).
    """
    misfits = []
    for stage in (coarse, fine):
        misfits += [stage.result.residual[:stage.result.residual.size - stage.n_prior],
                    residual_noise_covariance(stage.problem, freq_std=settings.data_freq_std,
                                              shape_std=settings.data_shape_std)]
    return staged.refinement_support(*misfits, len(fine.names) - len(coarse.names))
