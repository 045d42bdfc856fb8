"""The curve-fit matcher (truss paper eq 11): least squared log-magnitude difference."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.errors import OptionError
from frfdd.ties import MINIMUM_TIE, first_minimum

__all__ = ["CurveFitMatcher", "Match", "log_magnitude_misfit"]


def log_magnitude_misfit(measured_logs: np.ndarray, model_logs: np.ndarray) -> float:
    """``Σ (log10|H_e| − log10|H_m|)²`` over every entry: the log-magnitude misfit of the truss
    paper's eq 10 (a model against measured FRFs) and eq 11 (a catalogue case against a test set).

    :meth:`CurveFitMatcher.costs` evaluates the same sum for many pairs at once in expanded form
    (``‖t‖² + ‖f‖² − 2 t·f``); this direct form is the reference (and the more accurate one).

    Examples
    --------
    >>> import numpy as np
    >>> float(log_magnitude_misfit(np.array([0.0, 1.0]), np.array([0.5, 1.0])))
    0.25
    """
    a, b = np.asarray(measured_logs, dtype=float), np.asarray(model_logs, dtype=float)
    if a.shape != b.shape:
        raise OptionError(f"log-magnitudes of shapes {a.shape} and {b.shape} cannot be compared")
    return float(np.sum((a - b) ** 2))


@dataclass(frozen=True)
class Match:
    """Ranked candidates for one test set: labels and costs, best first."""

    labels: list[str]
    costs: np.ndarray

    @property
    def best(self) -> str:
        return self.labels[0]


class CurveFitMatcher:
    """Match test sets against catalogue cases by ``J = Σ (log|H_e| − log|H_cat|)²``
    (:func:`log_magnitude_misfit`, evaluated for all pairs at once).

    Parameters
    ----------
    catalogue
        Catalogue features ``(n_case, n_features)`` (see
        :func:`~frfdd.measure.features.log_magnitude_features`).
    labels
        Case labels.
    reference
        Optional features subtracted from every catalogue row (the shift method: the
        undamaged model's features); the tests must then be given as shifts too.

    Examples
    --------
    >>> import numpy as np
    >>> m = CurveFitMatcher(np.array([[0.0, 0.0], [1.0, 1.0]]), ["a", "b"])
    >>> m.predict(np.array([[0.9, 1.2]])).tolist()
    ['b']
    >>> m.costs(np.array([[0.9, 1.2]])).round(2).tolist()
    [[2.25, 0.05]]
    """

    def __init__(self, catalogue: np.ndarray, labels: Sequence[str], reference: np.ndarray | None = None):
        features = np.asarray(catalogue, dtype=float)
        if features.ndim != 2 or features.shape[0] != len(labels):
            raise OptionError(f"catalogue features {features.shape} do not match {len(labels)} labels")
        if reference is not None:
            features = features - np.asarray(reference, dtype=float)[None, :]
        self.features = features
        self.labels = list(labels)
        self._norms = np.einsum("ij,ij->i", features, features)

    def costs(self, tests: np.ndarray) -> np.ndarray:
        """Cost of every test against every case, ``(n_test, n_case)`` (vectorised)."""
        return self._costs(tests)[0]

    def _costs(self, tests: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The costs ``‖t‖² + ‖f‖² − 2 t·f`` (one matrix product, in place) and each test's ``‖t‖²``."""
        tests = np.atleast_2d(np.asarray(tests, dtype=float))
        if tests.shape[1] != self.features.shape[1]:
            raise OptionError(f"test features have {tests.shape[1]} columns, the catalogue {self.features.shape[1]} "
                             "(different FRFs or frequency lines?)")
        product = tests @ self.features.T
        product *= 2.0
        norms = np.einsum("ij,ij->i", tests, tests)
        cost = np.add.outer(norms, self._norms)
        cost -= product
        return np.maximum(cost, 0.0, out=cost), norms

    def _scale(self, tests: np.ndarray) -> np.ndarray:
        """Per test, ``‖t‖² + max ‖f‖²``: the size of the round-off in its expanded costs."""
        tests = np.atleast_2d(np.asarray(tests, dtype=float))
        return np.einsum("ij,ij->i", tests, tests) + self._norms.max(initial=0.0)

    def predict(self, tests: np.ndarray) -> np.ndarray:
        """Best case label per test; costs equal to round-off go to the case listed first."""
        cost, norms = self._costs(tests)
        best = first_minimum(cost, axis=1, scale=norms + self._norms.max(initial=0.0))
        return np.array(self.labels, dtype=object)[best]

    def rank(self, tests: np.ndarray, top: int = 5) -> list[Match]:
        """The ``top`` candidates per test with their costs (costs tied to round-off in catalogue order)."""
        cost = self.costs(tests)
        grid = MINIMUM_TIE * self._scale(tests)[:, None]
        order = np.argsort(np.round(cost / grid), axis=1, kind="stable")[:, :top]
        return [Match([self.labels[j] for j in row], cost[k, row]) for k, row in enumerate(order)]
