"""Member and severity beyond a catalogue's grid: interpolation along each member's ladder of classes.

A catalogue holds each member at a few severities (the truss: intact, half area, removed).  A
structure damaged at a severity in between is nearest to one of them, but its member and
severity are still readable from where it lies between the classes.  For each member the
classes form a *ladder* ``(s_0, c_0), (s_1, c_1), …`` of severities (fractions, ascending; the
healthy class at ``s = 0``) and their centroids in the classifier's whitened principal-component
space.  A sample ``z``:

1. *member*: the member whose ladder beyond its first step (severities from ``s_1`` on) passes
   nearest (Mahalanobis distance of the fitted
   :class:`~frfdd.detect.classifier.NearestRegionClassifier`), unless the healthy centroid is
   nearer than all of them (then no member) and the sample is not known to have changed (a
   baseline change test);
2. *severity*: the nearest point of the member's polyline ``c_0 → c_1 → …``; on the segment
   ``i`` at ``t ∈ [0, 1]`` it reads ``s_i + t (s_{i+1} − s_i)``.  The distance is the pooled
   Mahalanobis one, or, given the scatter of the member's own ladder variants
   (:func:`ladder_scatter`), that of ``(1 − w) Σ_pooled + w S_member`` (``w`` =
   ``local_weight``): the scatter of a damaged member's variants differs from the classes'
   pooled one, and the reading along its ladder weighs the features by it;
3. *interval*: ``± k σ``, with ``σ`` the root-mean-square difference between the estimate and
   the nominal severity over the training rows of the ladders' damaged classes (their scatter
   about the class included), computed at :meth:`SeverityInterpolator.fit`.

Use it on sets a detector has called damaged: it answers "which member, how much", not
"healthy or not" (its healthy verdict only says the healthy centroid is nearer than every
ladder).  Nothing here knows the structure: the ladders are labels and numbers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.detect.classifier import NearestRegionClassifier
from frfdd.errors import OptionError
from frfdd.ties import first_minimum

__all__ = ["SeverityEstimate", "SeverityInterpolator", "SeverityBound", "known_factor_bound", "ladder_scatter"]


@dataclass(frozen=True)
class SeverityEstimate:
    """Member and severity of each sample.

    Attributes
    ----------
    member
        The damaged member's name per sample (``None``: the healthy class is nearest).
    severity
        Estimated severity per sample (a fraction of the ladder's scale, e.g. area lost; 0 when healthy).
    low, high
        The interval ``severity ± k σ``, clipped to the ladder's range.
    """

    member: list[str | None]
    severity: np.ndarray
    low: np.ndarray
    high: np.ndarray


class SeverityInterpolator:
    """Severity of a member's damage between the classes of a catalogue's grid.

    Parameters
    ----------
    classifier
        A fitted :class:`~frfdd.detect.classifier.NearestRegionClassifier` (or subclass) whose
        classes include every ladder's labels.
    ladders
        Member name → ``[(severity, step), …]`` with severities as fractions, strictly ascending,
        the first ``0.0`` with the healthy class (the same label in every ladder).  A step is a
        class label (its centroid) or a feature vector ``(n_features,)`` of that severity (e.g. a
        model's FRFs at a severity the catalogue does not hold), projected like a sample.
    k
        Interval half-width in units of the calibrated σ (2: about 95 % for Gaussian errors).
    scatter
        Optional member name → covariance ``(n_components, n_components)`` of that member's
        ladder variants about their steps' means, in the classifier's principal-component
        coordinates (those of ``centroids_`` and ``precision_``; :func:`ladder_scatter` computes
        it).  The severity reading of a member with a scatter uses the metric of
        ``(1 − local_weight) Σ_pooled + local_weight · scatter``; the member's choice keeps the
        pooled metric (distances of different metrics are not compared).
    local_weight
        Weight ``w ∈ [0, 1]`` of a member's scatter in its severity metric (1 needs a
        positive-definite scatter; ignored for members without one).  Measured by the robustness
        study (100 variants per ladder step, 320 sets per loss), severity within ±10 points at
        65 % loss for ``w = 0, 0.25, 0.5, 0.75, 0.9, 1``: 95.6, 98.4, 99.1, 99.4, 99.4, 99.1 % on
        its five realisations, 94.4, 96.2, 97.2, 97.5, 98.1, 98.1 % on five others; rms error
        against each set's effective stiffness loss 3.8 points at ``w = 0``, 2.7 at 0.75 (both
        sets).  The member's choice is the same for every ``w``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> centres = {"ok": [0.0, 0.0], "A-50": [2.0, 0.0], "A": [4.0, 0.0], "B-50": [0.0, 2.0], "B": [0.0, 4.0]}
    >>> X = np.vstack([rng.normal(c, 0.1, (30, 2)) for c in centres.values()])
    >>> y = np.repeat(list(centres), 30)
    >>> clf = NearestRegionClassifier(n_components=2).fit(X, y)
    >>> ladders = {"A": [(0.0, "ok"), (0.5, "A-50"), (1.0, "A")], "B": [(0.0, "ok"), (0.5, "B-50"), (1.0, "B")]}
    >>> est = SeverityInterpolator(clf, ladders).fit(X, y).estimate([[3.0, 0.0], [0.0, 1.5]])
    >>> est.member, np.round(est.severity, 2).tolist()
    (['A', 'B'], [0.75, 0.38])
    """

    def __init__(self, classifier: NearestRegionClassifier, ladders: Mapping[str, Sequence[tuple[float, str]]],
                 k: float = 2.0, *, scatter: Mapping[str, np.ndarray] | None = None, local_weight: float = 0.75):
        if not hasattr(classifier, "centroids_"):
            raise OptionError("classifier: give a fitted NearestRegionClassifier (call fit first)")
        classes = [str(c) for c in classifier.classes_]
        self.classifier = classifier
        self.k = float(k)
        if isinstance(local_weight, bool) or not isinstance(local_weight, (int, float)) or not 0.0 <= local_weight <= 1.0:
            raise OptionError(f"local_weight must be a number in [0, 1], got {local_weight!r}")
        self.local_weight = float(local_weight)
        self._ladders: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        healthy = None
        n_features = classifier.components_.shape[1]
        for member, steps in ladders.items():
            steps = list(steps)
            severities = np.array([float(s) for s, _ in steps])
            if len(steps) < 2 or severities[0] != 0.0 or np.any(np.diff(severities) <= 0):
                raise OptionError(f"ladders[{member!r}]: needs at least two (severity, step) pairs with strictly "
                                  f"ascending severities from 0.0 (the healthy class), got {len(steps)} steps "
                                  f"at {severities.tolist()}")
            rows, points = [], []
            for _, step in steps:
                if isinstance(step, str):
                    if step not in classes:
                        raise OptionError(f"ladders[{member!r}]: label {step!r} is not a class of the classifier")
                    rows.append(classes.index(step))
                    points.append(classifier.centroids_[rows[-1]])
                else:
                    vector = np.asarray(step, dtype=float)
                    if vector.shape != (n_features,):
                        raise OptionError(f"ladders[{member!r}]: a feature step must have shape ({n_features},), "
                                          f"got {vector.shape}")
                    rows.append(-1)
                    points.append(self._project_with(classifier, vector[None])[0])
            if rows[0] < 0:
                raise OptionError(f"ladders[{member!r}]: the first step must be the healthy class's label")
            if healthy is not None and classes[rows[0]] != healthy:
                raise OptionError(f"ladders[{member!r}]: the healthy class {classes[rows[0]]!r} differs from {healthy!r}")
            healthy = classes[rows[0]]
            self._ladders[member] = (severities, np.array(rows), np.array(points))
        if not self._ladders:
            raise OptionError("ladders: give at least one member's ladder")
        self.healthy_label = healthy
        self._healthy_index = classes.index(healthy)
        self._precisions = self._member_precisions(dict(scatter or {}))
        self.sigma_: float | None = None

    def _member_precisions(self, scatter: dict) -> dict[str, np.ndarray]:
        """Member → precision of its severity metric (the pooled one for members without a scatter)."""
        pooled = self.classifier.precision_
        k = pooled.shape[0]
        unknown = sorted(set(map(str, scatter)) - set(self._ladders))
        if unknown:
            raise OptionError(f"scatter: members {unknown} have no ladder")
        out = {member: pooled for member in self._ladders}
        if not scatter or self.local_weight == 0.0:
            return out
        covariance = np.linalg.inv(pooled)
        for member, S in scatter.items():
            S = np.asarray(S, dtype=float)
            if S.shape != (k, k) or not np.all(np.isfinite(S)) or not np.allclose(S, S.T, rtol=1e-8, atol=1e-12):
                raise OptionError(f"scatter[{member!r}]: give a finite symmetric ({k}, {k}) covariance, got shape {S.shape}")
            mixed = (1.0 - self.local_weight) * covariance + self.local_weight * 0.5 * (S + S.T)
            values = np.linalg.eigvalsh(mixed)
            if values[0] <= 1e-12 * max(values[-1], 1e-300):
                raise OptionError(f"scatter[{member!r}]: the mixed covariance is not positive definite "
                                  f"(local_weight {self.local_weight:g}); lower local_weight or give more variants")
            precision = np.linalg.inv(mixed)
            out[str(member)] = 0.5 * (precision + precision.T)
        return out

    def state(self) -> dict:
        """The fitted reading as plain values (for a detector file): member → severities, class rows
        (``-1`` for feature steps), projected points and the severity metric's precision; and ``k``,
        ``local_weight``, ``sigma``."""
        members = {m: {"severities": s, "rows": r, "points": c, "precision": self._precisions[m]}
                   for m, (s, r, c) in self._ladders.items()}
        return {"members": members, "k": self.k, "local_weight": self.local_weight, "sigma": self.sigma_,
                "healthy": self.healthy_label}

    @classmethod
    def from_state(cls, classifier: NearestRegionClassifier, state: Mapping) -> "SeverityInterpolator":
        """The reading :meth:`state` describes, on the same fitted ``classifier``."""
        out = cls.__new__(cls)
        out.classifier, out.k, out.local_weight = classifier, float(state["k"]), float(state["local_weight"])
        out.sigma_ = None if state["sigma"] is None else float(state["sigma"])
        out._ladders = {str(m): (np.asarray(v["severities"], float), np.asarray(v["rows"], int),
                                 np.asarray(v["points"], float)) for m, v in state["members"].items()}
        out._precisions = {str(m): np.asarray(v["precision"], float) for m, v in state["members"].items()}
        out.healthy_label = str(state["healthy"])
        out._healthy_index = [str(c) for c in classifier.classes_].index(out.healthy_label)
        return out

    @property
    def members(self) -> list[str]:
        """The members with a ladder."""
        return list(self._ladders)

    @staticmethod
    def _project_with(classifier: NearestRegionClassifier, X: np.ndarray) -> np.ndarray:
        return (np.asarray(X, dtype=float) - classifier.mean_) @ classifier.components_.T

    def _project(self, X: np.ndarray) -> np.ndarray:
        return self._project_with(self.classifier, X)

    def _nearest(self, z: np.ndarray, member: str, first: int = 0, local: bool = False) -> tuple[float, float]:
        """Severity and squared distance of the nearest point of ``member``'s polyline to ``z``,
        over its segments from ``first`` on (projected coordinates; ties: the lower severity);
        ``local``: in the member's severity metric, else the pooled one."""
        severities, _, c = self._ladders[member]
        P = self._precisions[member] if local else self.classifier.precision_
        best, best_distance = 0.0, np.inf
        for i in range(first, len(c) - 1):
            step = c[i + 1] - c[i]
            length = float(step @ P @ step)
            t = 0.0 if length <= 0 else float(np.clip((z - c[i]) @ P @ step / length, 0.0, 1.0))
            r = z - c[i] - t * step
            distance = float(r @ P @ r)
            if distance < best_distance:
                best, best_distance = severities[i] + t * (severities[i + 1] - severities[i]), distance
        return best, best_distance

    def _along(self, z: np.ndarray, member: str) -> float:
        """Severity of the nearest point of ``member``'s polyline to ``z`` (projected coordinates, its severity metric)."""
        return self._nearest(z, member, local=True)[0]

    def ladder_distances(self, X) -> np.ndarray:
        """Squared pooled Mahalanobis distance of each row of ``X`` to each member's ladder beyond its first step,
        ``(n_rows, n_members)`` in the order of :attr:`members` (a set on a ladder between its classes is near it)."""
        Z = self._project(np.atleast_2d(np.asarray(X, dtype=float)))
        return np.array([[self._nearest(z, member, first=1)[1] for member in self._ladders] for z in Z])

    def _members(self, Z: np.ndarray, changed: np.ndarray) -> list[str | None]:
        """The member whose ladder beyond its first step passes nearest (``None``: the healthy centroid is
        nearer, for rows not known to have changed); ties: the ladders' order."""
        healthy = self.classifier.centroids_[self._healthy_index]
        P = self.classifier.precision_
        out = []
        for z, known_changed in zip(Z, changed):
            r = z - healthy
            best, best_d = None, np.inf if known_changed else float(r @ P @ r)
            for member in self._ladders:
                d = self._nearest(z, member, first=1)[1]
                if d < best_d:
                    best, best_d = member, d
            out.append(best)
        return out

    def fit(self, X, y) -> "SeverityInterpolator":
        """Calibrate σ on training rows ``X`` with labels ``y`` (the rows of the ladders' damaged classes are used)."""
        X = np.asarray(X, dtype=float)
        y = np.asarray(y).astype(str)
        Z = self._project(X)
        errors = []
        for member, (severities, rows, _) in self._ladders.items():
            for s, row in zip(severities[1:], rows[1:]):
                if row < 0:
                    continue
                label = str(self.classifier.classes_[row])
                for z in Z[y == label]:
                    errors.append(self._along(z, member) - s)
        if not errors:
            raise OptionError("fit: the training rows hold none of the ladders' damaged classes")
        self.sigma_ = float(np.sqrt(np.mean(np.square(errors))))
        return self

    def estimate(self, X, changed=None) -> SeverityEstimate:
        """Member, severity and interval of each row of ``X`` (the classifier's features).

        ``changed``: per row, whether the structure is known to have changed (e.g. by
        :class:`~frfdd.detect.baseline.BaselineChangeTest` against its baseline); such rows get the
        nearest damaged member even when the healthy class is nearer.  Default: no row known.
        """
        if self.sigma_ is None:
            raise OptionError("estimate: call fit first (it calibrates the interval)")
        Z = self._project(np.atleast_2d(np.asarray(X, dtype=float)))
        known = np.zeros(Z.shape[0], bool) if changed is None else np.broadcast_to(np.asarray(changed, bool), Z.shape[:1])
        members = self._members(Z, known)
        severity = np.array([0.0 if m is None else self._along(z, m) for z, m in zip(Z, members)])
        top = max(float(s[-1]) for s, _, _ in self._ladders.values())
        half = self.k * self.sigma_
        low = np.where([m is None for m in members], 0.0, np.clip(severity - half, 0.0, top))
        high = np.where([m is None for m in members], 0.0, np.clip(severity + half, 0.0, top))
        return SeverityEstimate(members, severity, low, high)


def ladder_scatter(classifier: NearestRegionClassifier, groups: Sequence[np.ndarray]) -> np.ndarray:
    """Pooled covariance of feature rows about their groups' means, in ``classifier``'s principal-component coordinates.

    Parameters
    ----------
    classifier
        A fitted :class:`~frfdd.detect.classifier.NearestRegionClassifier`.
    groups
        Feature arrays ``(n_i, n_features)``, e.g. one member's physics variants at each ladder
        step (``n_i >= 1``; ``Σ (n_i − 1) >= 1``).

    Returns
    -------
    numpy.ndarray
        ``Σ_i Σ_rows (z − z̄_i)(z − z̄_i)ᵀ / Σ_i (n_i − 1)``, shape ``(n_components, n_components)``,
        in the units of the projected features (``log10|H|``), for ``SeverityInterpolator(scatter=…)``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(60, 3)); y = np.repeat(["a", "b"], 30)
    >>> clf = NearestRegionClassifier(n_components=3).fit(X, y)
    >>> ladder_scatter(clf, [X[:30], X[30:]]).shape
    (3, 3)
    """
    if not hasattr(classifier, "components_"):
        raise OptionError("classifier: give a fitted NearestRegionClassifier (call fit first)")
    n_features = classifier.components_.shape[1]
    k = classifier.components_.shape[0]
    total, dof = np.zeros((k, k)), 0
    for i, group in enumerate(groups):
        X = np.asarray(group, dtype=float)
        if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] != n_features:
            raise OptionError(f"groups[{i}]: give an (n >= 1, {n_features}) feature array, got shape {X.shape}")
        Z = SeverityInterpolator._project_with(classifier, X)
        R = Z - Z.mean(axis=0)
        total += R.T @ R
        dof += X.shape[0] - 1
    if dof < 1:
        raise OptionError("groups: need at least two rows in one group (Σ (n_i − 1) >= 1)")
    return total / dof


@dataclass(frozen=True)
class SeverityBound:
    """The best any detector can do when it knows every member's stiffness exactly (see :func:`known_factor_bound`).

    Attributes
    ----------
    loss
        The damaged member's loss of stiffness (fraction).
    located
        Share of structures in which the damaged member is the most likely one.
    within
        Share of structures in which ``1 − f`` of the damaged member lies within ``tolerance`` of ``loss``.
    tolerance
        The severity tolerance (fraction).
    """

    loss: float
    located: float
    within: float
    tolerance: float


def known_factor_bound(loss: float, factor_stds: Sequence[float], n_members: int, *, tolerance: float = 0.1,
                       n_draws: int = 100_000, seed: int = 0) -> SeverityBound:
    """Upper bounds of "member located" and "severity within ± tolerance" for one damaged member among scattered ones.

    Each of ``n_members`` members has the stiffness factor ``f_j = Π_k (1 + σ_k z_jk)`` (``z``
    standard normal, ``σ_k`` = ``factor_stds``: e.g. a fixed member scatter and a re-assembly
    scatter); the damaged one's is further × ``(1 − loss)``.  A detector that read every
    ``f_j`` exactly (no noise, no other nuisance) and knew ``loss`` would call the member with
    the largest likelihood ratio ``N(f; 1 − loss, (1 − loss) σ) / N(f; 1, σ)``,
    ``σ² = Σ σ_k²`` (ties: the lower index), and read the severity as ``1 − f``.  No detector
    of FRF data does better, so rates above these cannot be asked of one.

    Parameters
    ----------
    loss
        Stiffness loss of the damaged member, in (0, 1).
    factor_stds
        Relative stds of the independent factors of each member's stiffness (each >= 0).
    n_members
        Members that could be damaged (>= 1).
    tolerance, n_draws, seed
        Severity tolerance (fraction), Monte Carlo draws and their seed.

    Examples
    --------
    >>> b = known_factor_bound(0.25, (0.03, 0.10), 32)
    >>> round(b.located, 2), round(b.within, 2)
    (0.66, 0.8)
    >>> round(known_factor_bound(0.65, (0.03, 0.10), 32).located, 3)
    1.0
    """
    stds = np.asarray(factor_stds, dtype=float)
    if not 0.0 < float(loss) < 1.0:
        raise OptionError(f"loss must lie in (0, 1), got {loss!r}")
    if stds.ndim != 1 or stds.size == 0 or np.any(~np.isfinite(stds)) or np.any(stds < 0):
        raise OptionError(f"factor_stds: give one or more finite relative stds >= 0, got {factor_stds!r}")
    if int(n_members) < 1 or int(n_draws) < 1:
        raise OptionError(f"n_members and n_draws must be >= 1, got {n_members!r} and {n_draws!r}")
    rng = np.random.default_rng(seed)
    keep, sigma = 1.0 - float(loss), max(float(np.sqrt(np.sum(stds**2))), 1e-12)
    located = within = 0
    for start in range(0, int(n_draws), 10_000):  # blocks: bounded memory
        n = min(10_000, int(n_draws) - start)
        f = np.prod(1.0 + stds[:, None, None] * rng.standard_normal((stds.size, n, int(n_members))), axis=0)
        f[:, 0] *= keep
        ratio = (-0.5 * ((f - keep) / (keep * sigma)) ** 2 - np.log(keep)) + 0.5 * ((f - 1.0) / sigma) ** 2
        located += int(np.count_nonzero(np.asarray(first_minimum(-ratio, axis=1)) == 0))
        within += int(np.count_nonzero(np.abs(1.0 - f[:, 0] - float(loss)) <= tolerance))
    return SeverityBound(float(loss), located / int(n_draws), within / int(n_draws), float(tolerance))
