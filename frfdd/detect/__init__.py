"""Damage detection: the curve-fit matcher (eq 11), the pattern classifier, the shift method, evaluation.

Knows nothing of how catalogues are built: it works on FRF arrays and labels.
"""

from frfdd.detect.augment import augment_log_magnitudes
from frfdd.detect.classifier import NearestRegionClassifier
from frfdd.detect.curve_fit import CurveFitMatcher, Match
from frfdd.detect.evaluation import Evaluation, evaluate
from frfdd.measure.features import log_magnitude_features, pair_indices
from frfdd.detect.healthy_first import HealthyFirstClassifier, NearestOnly
from frfdd.detect.detector import TrainedDetector, Verdict
from frfdd.detect.trained import train_detector

__all__ = [
    "CurveFitMatcher",
    "HealthyFirstClassifier",
    "Match",
    "NearestOnly",
    "NearestRegionClassifier",
    "augment_log_magnitudes",
    "Evaluation",
    "evaluate",
    "log_magnitude_features",
    "pair_indices",
    "TrainedDetector",
    "Verdict",
    "train_detector",
]
