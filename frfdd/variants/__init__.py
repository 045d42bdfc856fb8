"""Physics-based variants of any grouped model: the stated uncertainty of a test, by a reduced basis.

* :class:`Variability`, :class:`Scatter`, :class:`Remeasure`: what the variants differ in, per
  element group, and what a second test of the same assembly draws again;
* :class:`VariantEngine`: variants of any case of a model, measured like the test (H1 with noise);
* :func:`variant_features`, :func:`remeasured_differences`, :func:`change_features`: training
  features of many cases, the calibration pairs of a baseline change test, and the change since a
  baseline of each case (a monitored structure), in parallel.

Knows nothing of which structure it is: a model reaches it through its element contributions
(:mod:`frfdd.variants.parts`).
"""

from frfdd.variants.batch import change_features, remeasured_differences, variant_features
from frfdd.variants.engine import UNDAMAGED_CASE, VariantDraws, VariantEngine, case_stream
from frfdd.variants.variability import DISTRIBUTIONS, NUISANCES, Remeasure, Scatter, Variability

__all__ = [
    "Variability",
    "Scatter",
    "Remeasure",
    "DISTRIBUTIONS",
    "NUISANCES",
    "VariantEngine",
    "VariantDraws",
    "UNDAMAGED_CASE",
    "case_stream",
    "variant_features",
    "remeasured_differences",
    "change_features",
]
