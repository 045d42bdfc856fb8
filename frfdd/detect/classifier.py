"""The pattern classifier: features condensed to a few dimensions, nearest region.

A scikit-learn estimator: centring and a principal-component projection to
``n_components`` dimensions, then class regions as Gaussians with a pooled, shrunk
covariance; a sample belongs to the region of least Mahalanobis distance, and
``predict_proba`` is the softmax of ``−d²/2``.

*Distances.*  With the precision ``P = R Rᵀ``, ``d²_c(x) = ‖y − ν_c‖²`` for the whitened
coordinates ``y = x A − b`` (``A = Cᵀ R``, ``b = x̄ A``, ``C`` the components) and centroids
``ν_c = μ_c R``: one matrix product with the features per call, ``‖y‖² − 2 y·ν_c + ‖ν_c‖²``
with the norms of the centroids precomputed.  Float64 features take this path; other types
(float32 training rows) the reference three-term form in the components' precision, which
the fit's healthy threshold uses.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.extmath import randomized_svd
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from frfdd.measure.features import scratch_array
from frfdd.errors import OptionError
from frfdd.ties import first_minimum

__all__ = ["NearestRegionClassifier"]


class NearestRegionClassifier(ClassifierMixin, BaseEstimator):
    """Nearest class region in a principal-component space.

    Parameters
    ----------
    n_components
        Dimensions kept (the paper used 40); capped by the data's rank.
    shrinkage
        Weight of the identity (scaled by the mean variance) in the pooled covariance, in [0, 1].

    Attributes
    ----------
    classes_, mean_, components_, centroids_, precision_
        Fitted state.
    projection_, offset_, whitened_centroids_, centroid_norms_
        The whitened form of the regions (``A``, ``b``, ``ν_c``, ``‖ν_c‖²`` of the module's note).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(0, 1, (20, 5)), rng.normal(4, 1, (20, 5))])
    >>> y = np.array(["a"] * 20 + ["b"] * 20)
    >>> NearestRegionClassifier(n_components=2).fit(X, y).predict([[4, 4, 4, 4, 4]]).tolist()
    ['b']
    """

    def __init__(self, n_components: int = 40, shrinkage: float = 0.1):
        self.n_components = n_components
        self.shrinkage = shrinkage

    def fit(self, X, y):
        """Learn the projection and the class regions from ``X`` (n_samples × n_features) and labels ``y``."""
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        if not (0.0 <= self.shrinkage <= 1.0):
            raise OptionError(f"shrinkage must lie in [0, 1], got {self.shrinkage!r}")
        if int(self.n_components) < 1:
            raise OptionError(f"n_components must be a positive integer, got {self.n_components!r}")
        self.classes_, codes = np.unique(y, return_inverse=True)
        self.mean_ = X.mean(axis=0)
        centred = np.subtract(X, self.mean_, out=scratch_array(X.shape, np.result_type(X, self.mean_)))
        wanted = int(self.n_components)
        if 4 * (wanted + 10) < min(X.shape):
            # large problems: a randomised truncated SVD (fixed seed: the fit stays deterministic)
            _, singular, vt = randomized_svd(centred, wanted + 10, n_iter=7, random_state=0)
        else:
            _, singular, vt = np.linalg.svd(centred, full_matrices=False)
        rank = int(np.count_nonzero(singular > 1e-12 * max(singular.max(initial=0.0), 1e-300)))
        k = max(1, min(wanted, rank if rank else 1))
        self.components_ = vt[:k]
        Z = centred @ self.components_.T
        self.centroids_ = np.vstack([Z[codes == c].mean(axis=0) for c in range(self.classes_.size)])
        within = Z - self.centroids_[codes]
        dof = max(Z.shape[0] - self.classes_.size, 1)
        covariance = within.T @ within / dof
        scale = np.trace(covariance) / k if np.trace(covariance) > 0 else 1.0
        covariance = (1.0 - self.shrinkage) * covariance + self.shrinkage * scale * np.eye(k)
        precision = np.linalg.pinv(covariance)
        self.precision_ = 0.5 * (precision + precision.T)  # symmetric, as the expanded distance assumes
        values, vectors = np.linalg.eigh(self.precision_)
        root = vectors * np.sqrt(np.clip(values, 0.0, None))  # P = R Rᵀ (P is positive semi-definite)
        self.projection_ = self.components_.T.astype(np.float64) @ root
        self.offset_ = self.mean_.astype(np.float64) @ self.projection_
        self.whitened_centroids_ = self.centroids_.astype(np.float64) @ root
        self.centroid_norms_ = np.einsum("ck,ck->c", self.whitened_centroids_, self.whitened_centroids_)
        return self

    @contextmanager
    def reused_distances(self) -> Iterator["NearestRegionClassifier"]:
        """A block in which the distances of one array object are computed once.

        For several rules on the same features (a study's detectors sharing this classifier: the
        nearest class, the healthy-first rule): the second asks for the first's numbers, the
        same bits.  The array must not be changed inside the block.
        """
        previous = self.__dict__.get("_distance_memo")
        self._distance_memo: dict[int, tuple[object, np.ndarray]] = {}
        try:
            yield self
        finally:
            if previous is None:
                del self._distance_memo
            else:
                self._distance_memo = previous

    def distances(self, X) -> np.ndarray:
        """Squared Mahalanobis distances ``(n_samples, n_classes)`` of the rows of ``X`` to the class centroids
        (in the whitened subspace of the fit): what every rule built on the classifier reads."""
        memo = self.__dict__.get("_distance_memo")
        if memo is not None and id(X) in memo and memo[id(X)][0] is X:
            return memo[id(X)][1].copy()
        d = self._computed_distances(X)
        if memo is not None:
            memo[id(X)] = (X, d.copy())  # the array held: its id is not reused meanwhile
        return d

    def _computed_distances(self, X) -> np.ndarray:
        check_is_fitted(self, "centroids_")
        X = validate_data(self, X, reset=False)
        if X.dtype != np.float64 or not hasattr(self, "projection_"):
            return self._reference_distances(X)
        y = X @ self.projection_  # the whitened coordinates: one matrix product
        y -= self.offset_
        d = y @ self.whitened_centroids_.T
        d *= -2.0
        d += np.einsum("nk,nk->n", y, y)[:, None]
        d += self.centroid_norms_[None, :]
        return np.maximum(d, 0.0, out=d)

    def _reference_distances(self, X: np.ndarray) -> np.ndarray:
        """``(z − μ)ᵀ P (z − μ)`` in the three-term form, ``z`` projected in the precision of ``X`` and the components."""
        Z = (X - self.mean_) @ self.components_.T
        zp = Z @ self.precision_
        centroid_terms = np.einsum("ck,ck->c", self.centroids_ @ self.precision_, self.centroids_)
        d = np.einsum("nk,nk->n", zp, Z)[:, None] - 2.0 * zp @ self.centroids_.T + centroid_terms[None, :]
        return np.maximum(d, 0.0)

    def decision_function(self, X):
        """``−d²/2`` per class (binary problems: the second class's minus the first's)."""
        scores = -0.5 * self.distances(X)
        return scores[:, 1] - scores[:, 0] if scores.shape[1] == 2 else scores

    def predict_proba(self, X):
        """Softmax of ``−d²/2`` over the classes, rows summing to 1."""
        scores = -0.5 * self.distances(X)
        scores -= scores.max(axis=1, keepdims=True)
        p = np.exp(scores)
        return p / p.sum(axis=1, keepdims=True)

    def predict(self, X):
        """The class of least Mahalanobis distance for each row of ``X``."""
        nearest = first_minimum(self.distances(X), axis=1)  # ties to round-off: the class listed first
        return self.classes_[nearest]
