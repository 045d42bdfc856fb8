"""Measured data: containers, the simulated test (H1 with noise), H1 from raw time histories, and extraction of
modes and antiresonances.

Knows nothing of updating or catalogues.
"""

from frfdd.measure.data import MeasuredFRF
from frfdd.measure.estimation import (
    H1Draws,
    complex_normal,
    h1_draws,
    h1_estimate,
    h1_estimate_sampled,
    h1_from_draws,
    noise_levels,
)
from frfdd.measure.features import log_magnitude_features, measured_array, pair_indices
from frfdd.measure.extraction import (
    IdentifiedAntiresonance,
    IdentifiedMode,
    cmif_peaks,
    identify_antiresonances,
    identify_modes,
)
from frfdd.measure.time_data import ExcitationError, TimeDataError, h1_from_time, random_error  # noqa: F401  (errors: frfdd.errors)

__all__ = [
    "MeasuredFRF",
    "log_magnitude_features",
    "measured_array",
    "pair_indices",
    "h1_estimate",
    "h1_estimate_sampled",
    "h1_draws",
    "h1_from_draws",
    "H1Draws",
    "noise_levels",
    "complex_normal",
    "IdentifiedMode",
    "IdentifiedAntiresonance",
    "identify_modes",
    "identify_antiresonances",
    "cmif_peaks",
    "h1_from_time",
    "random_error",
]
