"""Model updating: parameters, targets, pairing, the penalty method.

Knows nothing of element types: a model is any callable ``{name: value} → System``.  A staged
modal identification's further pieces are in :mod:`frfdd.updating.staged` (what the data
determine, the coupling of stages, refinement support), :mod:`frfdd.updating.variance_weights`
(group weights from the data) and :mod:`frfdd.updating.familywise` (a family-wise test).
"""

from frfdd.updating.damage_functions import DamageFunctions, UniformFunction
from frfdd.updating.modal_fit import MeasuredMode, ModalFitProblem, ProductCorrectionModel, correction_model
from frfdd.updating.pairing import Pair, pair_antiresonance_targets, pair_frequency_targets, paired_damping, track_pairs
from frfdd.updating.parameters import (  # noqa: F401  (UpdateError: documented in frfdd.errors)
    LinearMatrixModel,
    Parameter,
    ParametricModel,
    UpdateError,
    matrix_derivatives,
)
from frfdd.updating.penalty import CloseEigenvalueWarning, UpdateResult, penalty_update
from frfdd.updating.trust_region import TrustRegionResult, trust_region_gauss_newton
from frfdd.updating.targets import AntiresonanceTarget, FrequencyTarget, antiresonance_targets, frequency_targets

__all__ = [
    "Parameter",
    "ParametricModel",
    "LinearMatrixModel",
    "matrix_derivatives",
    "FrequencyTarget",
    "AntiresonanceTarget",
    "frequency_targets",
    "antiresonance_targets",
    "Pair",
    "pair_frequency_targets",
    "paired_damping",
    "pair_antiresonance_targets",
    "track_pairs",
    "penalty_update",
    "UpdateResult",
    "CloseEigenvalueWarning",
    "DamageFunctions",
    "UniformFunction",
    "MeasuredMode",
    "ModalFitProblem",
    "ProductCorrectionModel",
    "correction_model",
    "trust_region_gauss_newton",
    "TrustRegionResult",
]
