"""Variants along each member's ladder of severities, between the levels a catalogue holds.

A catalogue holds each member at a few levels (removed; half its stiffness).  A severity
reading (:class:`frfdd.detect.severity.SeverityInterpolator`) needs points in between: for each
member and loss, the mean features of variants of the model with that member at that loss,
so that the steps lie where the catalogue's classes (means of the same kind of variants) lie.
The case of a member at a loss comes from the catalogue model's ``case_at(member, loss)``
(:meth:`frfdd.catalogue.TaggedModelCatalogue.case_at`: stiffness lost, mass kept; a structure's
own model may define its own, e.g. the truss's area loss).
"""

from __future__ import annotations

from collections.abc import Sequence

from frfdd.errors import OptionError
from frfdd.variants.batch import change_features, variant_features
from frfdd.variants.engine import VariantEngine
from frfdd.variants.variability import Remeasure

__all__ = ["ladder_variants"]


def ladder_variants(engine: VariantEngine, members: Sequence[str], losses: Sequence[float], n_variants: int,
                    seed: int, pairs: list[tuple[int, int]], *, n_jobs: int = 1,
                    members_per_task: int = 4, change: bool = False, remeasure: Remeasure | None = None):
    """Features of ``n_variants`` variants of each member at each loss, member by member.

    Parameters
    ----------
    engine
        The variant engine; its cases model must offer ``case_at(member, loss)``.
    members
        Element names or tags (the members of the ladders).
    losses
        The losses of the steps (fractions in (0, 1]).
    n_variants, seed
        Variants per step and their seed (each step's stream depends on its case's label).
    pairs
        ``(output index, input index)`` of the features' FRFs.
    n_jobs, members_per_task
        Workers; members whose variants are made together (bounded memory).
    change, remeasure
        ``True``: the features of the change since a baseline (:func:`~frfdd.variants.change_features`,
        with ``remeasure``) instead of the absolute ones.

    Yields
    ------
    (str, numpy.ndarray)
        A member and its float32 features ``(len(losses), n_variants, n_features)``.
    """
    case_at = getattr(engine.cases_model, "case_at", None)
    if case_at is None:
        raise OptionError("ladder_variants: the engine's model has no case_at(member, loss) to make a ladder step")
    losses = [float(x) for x in losses]
    if not losses or any(not 0.0 < x <= 1.0 for x in losses):
        raise OptionError(f"losses = {losses!r}: give fractions in (0, 1]")
    members = list(members)
    step = max(1, int(members_per_task))
    for k in range(0, len(members), step):
        group = members[k:k + step]
        cases = [case_at(member, loss) for member in group for loss in losses]
        if change:
            X = change_features(engine, cases, int(n_variants), seed, {"f": pairs}, remeasure=remeasure,
                                n_jobs=n_jobs)["f"]
        else:
            X = variant_features(engine, cases, int(n_variants), seed, {"f": pairs}, n_jobs=n_jobs)["f"]
        X = X.reshape(len(group), len(losses), int(n_variants), -1)
        for member, rows in zip(group, X):
            yield member, rows
        del X
