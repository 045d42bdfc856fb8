"""Measured FRFs against a catalogue file: the pipeline behind ``frfdd detect``, for Python users too.

The measured set is brought to the catalogue's quantity and lines (resampled only when asked),
the FRFs both hold are chosen, and every case is ranked by the curve-fit cost (truss paper eq 11)
on their log-magnitudes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.detect.curve_fit import CurveFitMatcher
from frfdd.measure.features import log_magnitude_features, pair_indices
from frfdd.dofs import format_dof
from frfdd.dynamics.response import FRF, resample, same_lines
from frfdd.errors import FrequencyGridError, OptionError

__all__ = ["Ranking", "rank_catalogue", "select_frfs", "FRF_CHOICES"]

#: Named FRF selections of :func:`select_frfs` (besides an explicit list ``OUT/IN,OUT/IN``).
FRF_CHOICES = ("common", "driving")


@dataclass(frozen=True)
class Ranking:
    """Every (computed) case of a catalogue ranked against one measured set, best first.

    Attributes
    ----------
    labels, categories
        Case labels and categories in rank order.
    costs
        Curve-fit costs ``Σ (log10|H_e| − log10|H_cat|)²`` in rank order (dimensionless).
    frfs
        The ``(output, input)`` FRFs used.
    n_lines
        Lines per FRF.
    """

    labels: list[str]
    categories: list[str]
    costs: np.ndarray
    frfs: list[tuple[str, str]]
    n_lines: int

    def rows(self, top: int | None = None) -> list[dict]:
        """``rank``, ``case``, ``category``, ``cost`` of the first ``top`` cases (all by default)."""
        n = len(self.labels) if top is None else min(top, len(self.labels))
        return [{"rank": k + 1, "case": self.labels[k], "category": self.categories[k], "cost": float(self.costs[k])}
                for k in range(n)]


def select_frfs(catalogue_pairs: Sequence[tuple[str, str]], measured: FRF, frfs: str | Sequence[tuple[str, str]]
                ) -> list[tuple[str, str]]:
    """The FRFs to match: ``"common"`` (every FRF both hold), ``"driving"`` (their driving points),
    ``"OUT/IN,OUT/IN"`` or a list of ``(output, input)`` labels (each must be in both)."""
    available = {(format_dof(o), format_dof(i)) for o, i in catalogue_pairs}
    held = [(format_dof(o), format_dof(i)) for o in measured.outputs for i in measured.inputs]
    if isinstance(frfs, str) and frfs == "common":
        pairs = [p for p in held if p in available]
    elif isinstance(frfs, str) and frfs == "driving":
        pairs = [p for p in held if p in available and p[0] == p[1]]
    else:
        items = [item.split("/") for item in frfs.split(",") if item.strip()] if isinstance(frfs, str) else list(frfs)
        try:
            pairs = [(format_dof(item[0]), format_dof(item[1])) for item in items]
        except (IndexError, ValueError):
            raise OptionError(f"FRFs {frfs!r}: give {' or '.join(repr(c) for c in FRF_CHOICES)}, or OUT/IN pairs "
                              f"such as '81:ux/81:ux,82:uy/82:uy'") from None
    missing = [p for p in pairs if p not in available or p not in held]
    if missing or not pairs:
        shown = [f"{o}/{i}" for o, i in (missing or pairs)] or [frfs]
        raise OptionError(f"FRFs {shown} are not in both the catalogue ({len(available)} FRFs) and the measured set "
                          f"({len(held)} FRFs)")
    return pairs


def rank_catalogue(catalogue, measured: FRF, *, frfs: str | Sequence[tuple[str, str]] = "common",
                   resample_lines: bool = False) -> Ranking:
    """Rank a catalogue's cases against a measured set by the curve-fit cost.

    Parameters
    ----------
    catalogue
        An open :class:`frfdd.catalogue.Catalogue` (sealed; failed cases are left out).
    measured
        The measured FRFs, any quantity (converted to the catalogue's).
    frfs
        See :func:`select_frfs`.
    resample_lines
        Interpolate the measured FRFs onto the catalogue's lines when the grids differ
        (otherwise such grids are refused).

    Raises
    ------
    FrequencyGridError
        Grids that differ (without ``resample_lines``), or measured lines that do not cover the catalogue's.
    OptionError
        FRFs that are not in both.
    """
    quantity = catalogue.attrs.get("quantity", "accelerance")
    if measured.quantity != quantity:
        measured = measured.to(quantity)
    if same_lines(measured.freqs, catalogue.freqs):
        measured = FRF(catalogue.freqs, measured.data, measured.outputs, measured.inputs, measured.quantity)
    elif resample_lines:
        measured = resample(measured, catalogue.freqs)
    else:
        raise FrequencyGridError(
            f"measured lines ({measured.freqs.size}, {measured.freqs[0]:g}–{measured.freqs[-1]:g} Hz) differ from the "
            f"catalogue's ({catalogue.freqs.size}, {catalogue.freqs[0]:g}–{catalogue.freqs[-1]:g} Hz); pass --resample "
            f"(resample_lines=True) to interpolate onto the catalogue's lines explicitly")
    pairs = select_frfs([(o, i) for o in catalogue.outputs for i in catalogue.inputs], measured, frfs)
    ok = ~catalogue.failed
    labels = [label for label, good in zip(catalogue.labels, ok) if good]
    category = {c.label: c.category for c in catalogue.cases}
    matcher = CurveFitMatcher(log_magnitude_features(catalogue.load()[ok],
                                                     pair_indices(catalogue.outputs, catalogue.inputs, pairs)), labels)
    test = log_magnitude_features(measured.data, pair_indices(measured.outputs, measured.inputs, pairs))
    ranked = matcher.rank(test, top=len(labels))[0]
    return Ranking(ranked.labels, [category[label] for label in ranked.labels], ranked.costs, pairs,
                   int(catalogue.freqs.size))
