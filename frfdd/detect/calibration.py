"""What a detector's classes can tell apart, and probabilities that mean what they say.

*Indistinguishable cases.*  Two classes of a nearest-region classifier with centroids a
Mahalanobis distance ``Δ`` apart (its pooled covariance: the nuisances and the noise) are
confused, by the best rule for two equal Gaussian classes, at the rate ``Φ(−Δ/2)``.  Where that
rate exceeds a stated level the data cannot tell the cases apart (the two diagonals of an X,
mirror bays of a symmetric structure), and a detector reports them as one group ("S1F0a or
S1F0b") instead of a coin toss.  A group is a set of cases every two of which are confused so
(complete linkage, joined from the most confused pair down): a chain of pairwise confusions does
not make a group of cases that are told apart at its ends.

*Outside the classes' subspace.*  A nearest-region classifier sees a set only through its
principal components; a change unlike every case can lie mostly outside them.  The residual
statistic ``q = mean_j (r_j / s_j)²`` of the part ``r`` of the features the components do not
hold, each feature scaled by its residual std over the training rows, flags it; its threshold is
the conformal quantile of the training rows' ``q`` at the stated rate (:func:`fit_residual`).

*Temperature.*  The softmax of ``−d²/2`` over the classes treats the class regions as exact
Gaussians; in many dimensions it is 1.0000 for the nearest class even where the classes
overlap.  :func:`fit_temperature` finds the ``T`` for which ``softmax(−d²/(2T))`` gives held-out
variants of known class the highest likelihood (temperature scaling): the probabilities then
match the rate at which the named class is right.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp, ndtr

from frfdd.errors import OptionError

__all__ = ["indistinguishable_groups", "fit_temperature", "pairwise_error", "subspace_residual", "fit_residual"]


def pairwise_error(classifier) -> np.ndarray:
    """``Φ(−Δ_ij/2)`` for every pair of classes of a fitted nearest-region classifier, ``(n_classes, n_classes)``."""
    nu = np.asarray(classifier.whitened_centroids_, dtype=float)
    gram = nu @ nu.T
    norms = np.diag(gram)
    delta2 = np.maximum(norms[:, None] + norms[None, :] - 2.0 * gram, 0.0)
    return ndtr(-0.5 * np.sqrt(delta2))


def indistinguishable_groups(classifier, *, error_rate: float = 0.05, exclude: Sequence[str] = ()
                             ) -> tuple[tuple[str, ...], ...]:
    """Groups of classes the classifier's features cannot tell apart (see the module notes).

    Parameters
    ----------
    classifier
        A fitted :class:`~frfdd.detect.classifier.NearestRegionClassifier`.
    error_rate
        The pairwise confusion ``Φ(−Δ/2)`` above which two classes are one group, in (0, 0.5).
    exclude
        Classes never grouped (e.g. the healthy one).

    Returns
    -------
    tuple
        The groups of two or more labels, each in the classes' order, ordered by their first member.

    Examples
    --------
    >>> from frfdd.detect.classifier import NearestRegionClassifier
    >>> rng = np.random.default_rng(0)
    >>> centres = {"ok": [0, 0], "A": [6, 0], "B": [6.3, 0], "C": [0, 6]}
    >>> X = np.vstack([rng.normal(c, 1.0, (200, 2)) for c in centres.values()])
    >>> clf = NearestRegionClassifier(n_components=2, shrinkage=0.0).fit(X, np.repeat(list(centres), 200))
    >>> indistinguishable_groups(clf, exclude=["ok"])
    (('A', 'B'),)
    """
    if not (isinstance(error_rate, (int, float)) and 0.0 < error_rate < 0.5):
        raise OptionError(f"error_rate = {error_rate!r}: must be a number in (0, 0.5)")
    labels = [str(c) for c in classifier.classes_]
    skip = {str(e) for e in exclude}
    error = pairwise_error(classifier)
    confused = error > error_rate
    group = {i: (i,) for i in range(len(labels)) if labels[i] not in skip}
    where = {i: i for i in group}  # class → the key of its group
    order = sorted(((float(error[i, j]), i, j) for i, j in zip(*np.nonzero(np.triu(confused, 1)))
                    if i in where and j in where), key=lambda item: (-item[0], item[1], item[2]))
    for _, i, j in order:  # complete linkage: join two groups only if every pair across them is confused
        a, b = where[int(i)], where[int(j)]
        if a == b or not all(confused[p, q] for p in group[a] for q in group[b]):
            continue
        keep, gone = min(a, b), max(a, b)
        group[keep] = tuple(sorted(group[keep] + group.pop(gone)))
        for member in group[keep]:
            where[member] = keep
    return tuple(tuple(labels[k] for k in g) for _, g in sorted(group.items()) if len(g) > 1)


def fit_temperature(distances: np.ndarray, truth: np.ndarray) -> float:
    """The temperature ``T`` maximising the likelihood of ``truth`` under ``softmax(−d²/(2T))``.

    Parameters
    ----------
    distances
        ``(n, n_classes)`` squared Mahalanobis distances of held-out rows to the classes.
    truth
        ``(n,)`` index of each row's true class.

    Returns
    -------
    float
        ``T`` in [1e-3, 1e6] (1: the classifier's own Gaussian posterior).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> d = rng.chisquare(4, (500, 3)); truth = np.argmin(d, axis=1)
    >>> 0.0 < fit_temperature(d, truth) < 10.0
    True
    """
    d = np.asarray(distances, dtype=float)
    truth = np.asarray(truth, dtype=int)
    if d.ndim != 2 or truth.shape != (d.shape[0],) or d.shape[0] < 1:
        raise OptionError(f"distances {d.shape} and truth {truth.shape}: give (n, n_classes) and (n,)")
    own = d[np.arange(d.shape[0]), truth]

    def loss(log_t: float) -> float:
        scale = 0.5 / np.exp(log_t)
        return float(np.mean(logsumexp(-scale * d, axis=1) + scale * own))

    best = minimize_scalar(loss, bounds=(np.log(1e-3), np.log(1e6)), method="bounded", options={"xatol": 1e-4})
    return float(np.exp(best.x))


def subspace_residual(classifier, X, scale: np.ndarray) -> np.ndarray:
    """``q = mean_j (r_j / s_j)²`` per row of ``X``: ``r`` the part of ``X − mean_`` outside the classifier's
    components, ``s`` = ``scale`` (see the module notes)."""
    X = np.atleast_2d(np.asarray(X))
    C = np.asarray(classifier.components_, dtype=float)
    out = np.empty(X.shape[0])
    for start in range(0, X.shape[0], 256):  # bounded temporaries
        centred = np.asarray(X[start:start + 256], dtype=float) - classifier.mean_
        residual = centred - (centred @ C.T) @ C
        out[start:start + 256] = np.mean((residual / scale) ** 2, axis=1)
    return out


def fit_residual(classifier, X, false_alarm: float) -> tuple[np.ndarray, float]:
    """The per-feature residual scale of rows ``X`` and the conformal ``(1 − α)`` threshold of their ``q``.

    ``X`` should be rows the classifier was not fitted on (held-out variants of its classes): the
    components fit their own training rows, whose residuals are optimistic.

    Examples
    --------
    >>> from frfdd.detect.classifier import NearestRegionClassifier
    >>> rng = np.random.default_rng(2)
    >>> X = rng.normal(size=(400, 6)) * [3, 2, 1, 0.1, 0.1, 0.1]
    >>> clf = NearestRegionClassifier(n_components=3).fit(X, np.repeat(["a", "b"], 200))
    >>> scale, tau = fit_residual(clf, X, 0.05)
    >>> q = subspace_residual(clf, np.array([[0, 0, 0, 0.1, 0.1, 0.1], [0, 0, 0, 1.0, 0, 0]]), scale)
    >>> (q <= tau).tolist()
    [True, False]
    """
    X = np.asarray(X)
    C = np.asarray(classifier.components_, dtype=float)
    total = np.zeros(X.shape[1])
    for start in range(0, X.shape[0], 256):
        centred = np.asarray(X[start:start + 256], dtype=float) - classifier.mean_
        total += np.sum((centred - (centred @ C.T) @ C) ** 2, axis=0)
    scale = np.sqrt(total / max(X.shape[0] - C.shape[0] - 1, 1))
    scale = np.maximum(scale, max(float(np.median(scale)), 1e-300) * 1e-3)
    q = np.sort(subspace_residual(classifier, X, scale))
    rank = int(np.ceil((q.size + 1) * (1.0 - float(false_alarm))))
    return scale, float(q[min(rank, q.size) - 1])
