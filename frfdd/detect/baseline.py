"""Has the structure changed since its baseline?  A test of a set against the same structure's healthy measurement.

A catalogue's healthy class must cover every healthy structure that could be built (the scatter
of re-seated members, the base, temperature), so its region overlaps mild damage.  A structure
that is monitored has a measured baseline: the healthy structure *as assembled*.  Between the
baseline and a later set of the unchanged structure only the measurement varies (noise,
temperature, damping), far less than the assembly scatter, so "changed or not" can be decided at
a stated false-alarm rate before any class is chosen.

The statistic of a difference ``D = x − b`` of log-magnitude features (test set minus baseline)
is the mean squared standardised difference

    t = (1/p) Σ_j (D_j / s_j)²,

with ``s_j`` the std of feature ``j``'s difference between two measurements of one unchanged
structure, estimated from calibration pairs (e.g. physics-based variants of the analyst's model
measured twice with different temperature, damping and noise).  The threshold ``τ`` is the
conformal quantile ``⌈(n + 1)(1 − α)⌉``-th smallest of ``n`` held-out calibration statistics, so a
new unchanged pair exceeds it with probability at most ``α`` (for pairs exchangeable with the
calibration ones).  The standardisation is per feature (correlated changes such as a common
temperature shift are not whitened): the empirical threshold keeps the false-alarm rate, at some
cost in power, and no 6,400-dimensional covariance is estimated.
"""

from __future__ import annotations

import math

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted, validate_data

from frfdd.errors import OptionError
from frfdd.ties import first_minimum

__all__ = ["BaselineChangeTest", "BaselineCheckedClassifier"]


class BaselineChangeTest(BaseEstimator):
    """Changed or not since the baseline, at a stated false-alarm rate.

    Parameters
    ----------
    false_alarm
        α in (0, 1): the rate of unchanged structures the test calls changed.
    calibration_fraction
        Share of the calibration rows that estimate ``s_j``; the rest set ``τ`` (held out, so that
        ``τ`` is not optimistic), in (0, 1).

    Attributes
    ----------
    scale_
        ``s_j``, the std of each feature's difference between two measurements.
    threshold_
        ``τ``.
    n_held_out_
        Calibration rows that set ``τ``.
    held_out_statistics_
        Their statistics, ascending (the reference of :meth:`p_value`).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> test = BaselineChangeTest(false_alarm=0.05).fit(rng.normal(0, 0.1, (400, 20)))
    >>> test.predict(np.vstack([rng.normal(0, 0.1, 20), rng.normal(0, 0.1, 20) + 0.3])).tolist()
    [False, True]
    """

    def __init__(self, false_alarm: float = 0.01, calibration_fraction: float = 0.5):
        self.false_alarm = false_alarm
        self.calibration_fraction = calibration_fraction

    def fit(self, D, y=None) -> "BaselineChangeTest":
        """Calibrate on differences ``D`` ``(n_pairs, n_features)`` of unchanged structures (``y`` is ignored)."""
        D = validate_data(self, D)
        if not 0.0 < float(self.false_alarm) < 1.0:
            raise OptionError(f"false_alarm must lie in (0, 1), got {self.false_alarm!r}")
        if not 0.0 < float(self.calibration_fraction) < 1.0:
            raise OptionError(f"calibration_fraction must lie in (0, 1), got {self.calibration_fraction!r}")
        n = D.shape[0]
        n_scale = min(max(int(round(self.calibration_fraction * n)), 1), n - 1) if n > 1 else 1
        scale = np.sqrt(np.mean(D[:n_scale] ** 2, axis=0))
        floor = max(float(np.median(scale)), 1e-300) * 1e-3
        self.scale_ = np.maximum(scale, floor)  # a feature that never varied still counts, but not infinitely
        held = D[n_scale:] if n > 1 else D
        statistics = np.sort(self._statistic(held))
        self.held_out_statistics_ = statistics
        self.n_held_out_ = held.shape[0]
        rank = math.ceil((self.n_held_out_ + 1) * (1.0 - float(self.false_alarm)))
        self.threshold_ = float(statistics[min(rank, self.n_held_out_) - 1])
        return self

    def _statistic(self, D: np.ndarray) -> np.ndarray:
        return np.mean((D / self.scale_) ** 2, axis=1)

    def statistic(self, D) -> np.ndarray:
        """``t`` of each difference row (test minus baseline features)."""
        check_is_fitted(self, "threshold_")
        return self._statistic(validate_data(self, D, reset=False))

    def predict(self, D) -> np.ndarray:
        """``True`` where the structure changed since its baseline (``t > τ``)."""
        return self.statistic(D) > self.threshold_

    def p_value(self, D) -> np.ndarray:
        """The conformal p-value of "unchanged" per row: ``(1 + #{held-out t_i ≥ t}) / (n + 1)``.

        For a pair exchangeable with the calibration pairs it is uniform (valid), so a small value
        means the difference is unlike two measurements of one unchanged structure.
        """
        t = self.statistic(D)
        above = self.held_out_statistics_.size - np.searchsorted(self.held_out_statistics_, t, side="left")
        return (1.0 + above) / (self.held_out_statistics_.size + 1.0)


class BaselineCheckedClassifier:
    """Healthy while unchanged since the baseline; once changed, the nearest damaged class.

    Parameters
    ----------
    change_test
        A fitted :class:`BaselineChangeTest` (its false-alarm rate is this detector's).
    classifier
        A fitted :class:`~frfdd.detect.classifier.NearestRegionClassifier` (or subclass) on the
        same features.
    healthy_class
        The healthy label among the classifier's classes.

    Notes
    -----
    The baseline must be the structure *as it is assembled* for the test: a structure taken
    apart and put back after its baseline was measured has changed, and is reported as damaged
    (the nearest damaged class) even when healthy.

    Examples
    --------
    >>> import numpy as np
    >>> from frfdd.detect.classifier import NearestRegionClassifier
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(0, 1, (50, 4)), rng.normal(3, 1, (50, 4))])
    >>> y = np.array(["ok"] * 50 + ["bad"] * 50)
    >>> clf = NearestRegionClassifier(n_components=4).fit(X, y)
    >>> test = BaselineChangeTest(false_alarm=0.05).fit(rng.normal(0, 0.05, (200, 4)))
    >>> model = BaselineCheckedClassifier(test, clf, "ok")
    >>> b = np.zeros(4)
    >>> model.predict(np.vstack([b + 0.01, b + 1.4]), b).tolist()  # unchanged; changed (nearer "ok", but changed)
    ['ok', 'bad']
    """

    def __init__(self, change_test: BaselineChangeTest, classifier, healthy_class: str):
        check_is_fitted(change_test, "threshold_")
        check_is_fitted(classifier, "centroids_")
        classes = [str(c) for c in classifier.classes_]
        if str(healthy_class) not in classes:
            raise OptionError(f"healthy_class {healthy_class!r} is not a class of the classifier ({classes[:5]} …)")
        if len(classes) < 2:
            raise OptionError("the classifier needs a damaged class besides the healthy one")
        self.change_test = change_test
        self.classifier = classifier
        self.healthy_class = str(healthy_class)
        self._healthy = classes.index(self.healthy_class)

    def changed(self, X, baseline) -> np.ndarray:
        """``True`` where a set ``X`` row differs from its baseline (one row per set, or one for all)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return self.change_test.predict(X - np.atleast_2d(np.asarray(baseline, dtype=float)))

    def predict(self, X, baseline) -> np.ndarray:
        """The healthy label for unchanged sets, else the nearest damaged class (ties: the first)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        changed = self.changed(X, baseline)
        out = np.full(X.shape[0], self.healthy_class, dtype=object)
        if changed.any():
            damaged = np.delete(np.arange(len(self.classifier.classes_)), self._healthy)
            d = self.classifier.distances(X[changed])[:, damaged]
            out[changed] = self.classifier.classes_[damaged[first_minimum(d, axis=1)]]
        return out
