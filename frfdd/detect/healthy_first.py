"""A nearest-region classifier that asks "healthy or not" first, at a stated false-alarm rate.

The class regions are those of :class:`~frfdd.detect.classifier.NearestRegionClassifier`: a
principal-component space, class centroids, and one pooled, shrunk within-class covariance.
Trained on physics-based variants (:mod:`frfdd.variants`), that covariance *is*
the nuisance covariance (member scatter, base, temperature, damping, noise), and the
Mahalanobis distance whitens by it.

The healthy test: a sample is called healthy when its squared distance to the healthy class,
``d²_h``, is at most the threshold ``τ``, the ``⌈(n + 1)(1 − α)⌉``-th smallest of the ``n``
healthy training variants' distances (a conformal quantile: for a new sample exchangeable with
them the probability of a false alarm is at most ``α``; it needs ``n ≥ 1/α − 1`` healthy rows,
and with fewer ``τ`` is the largest distance).  The training distances are computed
leave-one-out for the centroid — ``z_i − μ_{−i} = n/(n − 1) (z_i − μ)`` — so that ``τ`` is not
optimistic.  Otherwise the sample goes to the nearest *damaged* class.
"""

from __future__ import annotations

import math

import numpy as np
from sklearn.utils.validation import check_is_fitted, validate_data

from frfdd.detect.classifier import NearestRegionClassifier
from frfdd.errors import OptionError
from frfdd.ties import first_minimum

__all__ = ["HealthyFirstClassifier"]


class HealthyFirstClassifier(NearestRegionClassifier):
    """Nearest region with a healthy-state test whose threshold is set for a false-alarm rate.

    Parameters
    ----------
    n_components
        Dimensions of the principal-component space.
    shrinkage
        Weight of the identity (scaled by the mean variance) in the pooled covariance, in [0, 1].
    healthy_class
        The label of the healthy (undamaged) class; ``None`` or a label the training data do not
        hold: no healthy test (a plain nearest-region rule).
    false_alarm
        α, the rate of healthy samples called damaged that the threshold allows, in (0, 1).

    Attributes
    ----------
    threshold_
        τ, the squared Mahalanobis distance below which a sample is healthy (``inf`` without a test).
    healthy_index_
        Index of the healthy class in ``classes_`` (``None`` without a test).
    healthy_distances_
        The healthy training rows' ``d²_h`` (leave-one-out), ascending: the reference of
        :meth:`healthy_p_value`.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(0, 1, (200, 3)), rng.normal(5, 1, (200, 3))])
    >>> y = np.array(["ok"] * 200 + ["bad"] * 200)
    >>> model = HealthyFirstClassifier(n_components=3, healthy_class="ok", false_alarm=0.05).fit(X, y)
    >>> model.predict([[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]]).tolist()
    ['ok', 'bad']
    """

    def __init__(self, n_components: int = 40, shrinkage: float = 0.1, healthy_class=None,
                 false_alarm: float = 0.01):
        super().__init__(n_components=n_components, shrinkage=shrinkage)
        self.healthy_class = healthy_class
        self.false_alarm = false_alarm

    def fit(self, X, y):
        """Learn the regions (as :class:`NearestRegionClassifier`) and the healthy threshold τ."""
        if not (isinstance(self.false_alarm, (int, float)) and 0.0 < float(self.false_alarm) < 1.0):
            raise OptionError(f"false_alarm must lie in (0, 1), got {self.false_alarm!r}")
        X, y = validate_data(self, X, y)  # y as a 1-D array (a column is raveled, with the usual warning)
        super().fit(X, y)
        self.healthy_index_ = None
        self.threshold_ = math.inf
        if self.healthy_class is None:
            return self
        found = np.flatnonzero(self.classes_ == self.healthy_class)
        if found.size == 0:
            return self
        h = int(found[0])
        rows = X[y == self.classes_[h]]
        n = rows.shape[0]
        if n < 2:
            return self
        self.healthy_index_ = h
        distances = self.distances(rows)
        self.healthy_distances_ = np.sort(distances[:, h] * (n / (n - 1.0)) ** 2)  # leave-one-out d²_h
        statistic = self._statistic(distances, loo=n)
        rank = math.ceil((n + 1) * (1.0 - float(self.false_alarm)))
        self.threshold_ = float(np.sort(statistic)[min(rank, n) - 1])  # α < 1/(n + 1) is not attainable: the largest
        return self

    def _statistic(self, d: np.ndarray, loo: int | None = None) -> np.ndarray:
        """``d²_h − min_{c ≠ h} d²_c`` per row (``loo``: the rows are the ``loo`` healthy training rows,
        their ``d²_h`` taken leave-one-out)."""
        h = self.healthy_index_
        healthy = d[:, h] * ((loo / (loo - 1.0)) ** 2 if loo else 1.0)
        return healthy - np.delete(d, h, axis=1).min(axis=1)

    def class_scores(self, X, d: np.ndarray | None = None) -> np.ndarray:
        """Per class: ``(m − d²_c)/2`` for the damaged classes (``m`` the least of them, so the best is 0)
        and ``(τ − d²_h)/2`` for the healthy one — the largest score is the decision (``d``: the
        distances of ``X`` if already known)."""
        d = self.distances(X) if d is None else d
        h = getattr(self, "healthy_index_", None)
        if h is None or d.shape[1] < 2:
            return -0.5 * d
        least = np.delete(d, h, axis=1).min(axis=1, keepdims=True)
        scores = 0.5 * (least - d)
        scores[:, h] = 0.5 * (self.threshold_ - self._statistic(d))
        return scores

    def healthy_distance(self, X) -> np.ndarray:
        """``d²_h``, the squared Mahalanobis distance of each row of ``X`` to the healthy class (nan without a test)."""
        check_is_fitted(self, "centroids_")
        h = getattr(self, "healthy_index_", None)
        if h is None:
            return np.full(np.asarray(X).shape[0], np.nan)
        return self.distances(X)[:, h]

    def healthy_p_value(self, X) -> np.ndarray:
        """The conformal p-value of "like the healthy class" per row: ``(1 + #{healthy d²_h ≥ d²_h(x)}) / (n + 1)``
        (uniform for a row exchangeable with the healthy training rows; nan without a test)."""
        d = self.healthy_distance(X)
        reference = getattr(self, "healthy_distances_", None)
        if reference is None:
            return np.full(d.shape, np.nan)
        above = reference.size - np.searchsorted(reference, d, side="left")
        return (1.0 + above) / (reference.size + 1.0)

    def decision_function(self, X):
        """The class scores (binary problems: the second class's minus the first's)."""
        scores = self.class_scores(X)
        return scores[:, 1] - scores[:, 0] if scores.shape[1] == 2 else scores

    def predict_proba(self, X):
        """Softmax of the scores, rows summing to 1 (its largest entry is the decision of :meth:`predict`)."""
        scores = self.class_scores(X)
        scores = scores - scores.max(axis=1, keepdims=True)
        p = np.exp(scores)
        return p / p.sum(axis=1, keepdims=True)

    def predict(self, X):
        """Healthy if ``d²_h ≤ τ``, else the nearest damaged class (ties: the class listed first)."""
        scores = self.class_scores(X)
        return self.classes_[first_minimum(-scores, axis=1)]

    def predict_with_nearest(self, X) -> tuple[np.ndarray, np.ndarray]:
        """``(predict(X), NearestOnly(self).predict(X))`` from one evaluation of the distances.

        The two detectors of a study that share these regions (the healthy-first rule and the
        plain nearest-region rule) cost one matrix product with the features instead of two.
        """
        d = self.distances(X)
        nearest = self.classes_[first_minimum(d, axis=1)]
        return self.classes_[first_minimum(-self.class_scores(X, d), axis=1)], nearest


class NearestOnly:
    """The plain nearest-region rule of a fitted :class:`HealthyFirstClassifier` (no healthy test).

    Shares its regions (one fit serves both detectors of the study).

    Parameters
    ----------
    fitted
        A fitted :class:`HealthyFirstClassifier` (or :class:`NearestRegionClassifier`).
    """

    def __init__(self, fitted: NearestRegionClassifier):
        check_is_fitted(fitted, "centroids_")
        self.fitted = fitted

    def predict(self, X) -> np.ndarray:
        """The class of least Mahalanobis distance for each row of ``X``."""
        return NearestRegionClassifier.predict(self.fitted, X)
