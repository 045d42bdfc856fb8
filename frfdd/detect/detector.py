"""The detector a user keeps: a trained classifier with the meaning of its features, its change test, its
severity reading and the groups of cases its data cannot tell apart.

A :class:`TrainedDetector` reads FRF arrays ``(n_sets, n_freq, n_out, n_in)`` on its lines and
gives, per measured set, a :class:`Verdict`:

* **with a baseline** (the structure's own healthy measurement, and a detector with a change
  test): "unchanged" when the change statistic is within its threshold (the calibrated
  false-alarm rate), else the nearest damaged case, or "changed, not in the catalogue" when even
  that case — and, with a severity reading, every member's ladder between its cases — is farther
  than the novelty threshold;
* **without one**: the healthy-first rule ("healthy" when the set lies within the healthy class's
  region at its false-alarm rate), else the nearest damaged case or "damaged, not in the
  catalogue".

Each verdict carries the decided case, its group of indistinguishable cases, the change statistic
with its threshold and p-value, class probabilities calibrated on held-out variants, and the
severity with its interval where the detector has a severity reading.  One protocol:
``verdicts(X, baseline=None)``, ``predict(X, baseline=None)``.  :meth:`TrainedDetector.save` and
:meth:`TrainedDetector.load` (:mod:`frfdd.detect.detector_file`) keep it in a sealed file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frfdd.detect.baseline import BaselineChangeTest
from frfdd.detect.calibration import subspace_residual
from frfdd.detect.detector_file import check_detector, read_detector, save_detector
from frfdd.detect.healthy_first import HealthyFirstClassifier
from frfdd.detect.severity import SeverityInterpolator
from frfdd.dynamics.response import FRF
from frfdd.errors import OptionError
from frfdd.measure.features import frf_sets, log_magnitude_features, measured_array, pair_indices
from frfdd.ties import first_minimum

__all__ = ["TrainedDetector", "Verdict", "Reader", "STATES"]

#: The states of a verdict.
STATES = ("unchanged", "healthy", "damaged", "changed, not in the catalogue", "damaged, not in the catalogue")


@dataclass(frozen=True)
class Verdict:
    """What a detector says of one measured set.

    Attributes
    ----------
    state
        One of :data:`STATES`.
    label
        The decided class: the healthy label, or the nearest damaged case.
    group
        The decided class's group of cases the data cannot tell apart (``(label,)`` when alone).
    probabilities
        The most probable classes (groups summed, named ``"A or B"``) and their probabilities, best
        first; conditional on a change in the baseline mode (empty when unchanged).
    change
        ``(statistic, threshold, p-value)`` of the change test (baseline mode), else ``None``.  With a
        change reader the p-value is that of two tests each at half the false-alarm rate (the change
        test's, and the change reader's distance to its healthy class), Bonferroni-combined: the set is
        changed when it is at most the rate, whatever the statistic says.
    severity
        ``(estimate, low, high)`` of the damaged member's severity (a fraction), else ``None``.
    member
        The member the severity is read along (``None`` without a reading).
    """

    state: str
    label: str
    group: tuple[str, ...]
    probabilities: tuple[tuple[str, float], ...]
    change: tuple[float, float, float] | None = None
    severity: tuple[float, float, float] | None = None
    member: str | None = None

    @property
    def group_label(self) -> str:
        """The group as text, ``"S1F0a or S1F0b"``."""
        return " or ".join(self.group)

    @property
    def changed(self) -> bool:
        """Whether the set is called damaged or changed."""
        return self.state not in ("unchanged", "healthy")


@dataclass(frozen=True, eq=False)
class Reader:
    """What names the case of a set that is called damaged: the classes, and what the classes mean.

    Attributes
    ----------
    classifier
        A fitted :class:`~frfdd.detect.healthy_first.HealthyFirstClassifier` on the reader's features
        (absolute log-magnitudes, or their change since a baseline).
    novelty_threshold
        Squared distance beyond which the nearest damaged case is "not in the catalogue".
    severity
        A severity reading on the same classifier (``None``: none).
    groups
        Groups of classes the features cannot tell apart.
    temperature
        The probabilities' temperature.
    residual_scale, residual_threshold
        The scale and threshold of the residual outside the classifier's components
        (:func:`~frfdd.detect.calibration.subspace_residual`; ``None``: not checked): a set beyond it
        is not like any case either.
    """

    classifier: HealthyFirstClassifier
    novelty_threshold: float
    severity: SeverityInterpolator | None = None
    groups: tuple[tuple[str, ...], ...] = ()
    temperature: float = 1.0
    residual_scale: np.ndarray | None = None
    residual_threshold: float = float("inf")


@dataclass(frozen=True, eq=False)
class TrainedDetector:
    """A fitted detector and the meaning of its features.

    Attributes
    ----------
    classifier
        The fitted :class:`~frfdd.detect.healthy_first.HealthyFirstClassifier`.
    freqs
        Spectral lines of the features, Hz.
    outputs, inputs
        DOF labels of the FRF arrays it reads (their axes 2 and 3).
    pairs
        ``(output, input)`` of the FRFs its features are made of, in feature order.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``.
    categories
        Class label → category (``undamaged``, …).
    novelty_threshold
        Squared distance beyond which the nearest damaged case is "not in the catalogue".
    change_test
        The fitted :class:`~frfdd.detect.baseline.BaselineChangeTest` (``None``: no baseline mode).
    severity
        The fitted :class:`~frfdd.detect.severity.SeverityInterpolator` (``None``: no severity reading).
    groups
        Groups of classes the data cannot tell apart (:func:`~frfdd.detect.calibration.indistinguishable_groups`).
    temperature
        The probabilities' temperature (:func:`~frfdd.detect.calibration.fit_temperature`; 1: none fitted).
    training
        The training settings (for the record).
    change_reader
        A :class:`Reader` of the change since the baseline (classes of ``later − baseline`` features
        of variants of one assembly); with a baseline it names the case instead of the absolute
        classifier.  ``None``: the absolute classifier names it.
    """

    classifier: HealthyFirstClassifier
    freqs: np.ndarray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    pairs: tuple[tuple[str, str], ...]
    quantity: str
    categories: dict[str, str]
    novelty_threshold: float
    change_test: BaselineChangeTest | None = None
    severity: SeverityInterpolator | None = None
    groups: tuple[tuple[str, ...], ...] = ()
    temperature: float = 1.0
    training: dict = field(default_factory=dict)
    change_reader: Reader | None = None

    # --- what it reads ---------------------------------------------------------------------------------------------
    @property
    def classes(self) -> list[str]:
        """The class labels."""
        return [str(c) for c in self.classifier.classes_]

    @property
    def kinds(self) -> tuple[str, ...]:
        """What the detector can do: ``healthy-first``, ``baseline-checked``, ``severity``."""
        severity = self.severity is not None or (self.change_reader is not None and self.change_reader.severity)
        return ("healthy-first", *(("baseline-checked",) if self.change_test is not None else ()),
                *(("change-reader",) if self.change_reader is not None else ()), *(("severity",) if severity else ()))

    @property
    def absolute_reader(self) -> Reader:
        """The :class:`Reader` of the absolute features (the healthy-first rule's classes)."""
        return Reader(self.classifier, self.novelty_threshold, self.severity, self.groups, self.temperature)

    @property
    def healthy_label(self) -> str | None:
        h = getattr(self.classifier, "healthy_index_", None)
        return None if h is None else self.classes[h]

    def features(self, data) -> np.ndarray:
        """Log-magnitude features of FRF arrays ``(n_sets, n_freq, n_out, n_in)`` (or one set) on its lines ``freqs``."""
        data = frf_sets(data, (self.freqs.size, len(self.outputs), len(self.inputs)), "data",
                        f"the detector's lines, outputs {list(self.outputs)} and inputs {list(self.inputs)}")
        if not np.all(np.isfinite(data)) or np.any(np.abs(data) == 0):
            raise OptionError("data: FRFs must be finite and non-zero (their log-magnitudes are the features)")
        return log_magnitude_features(data, pair_indices(list(self.outputs), list(self.inputs), list(self.pairs)))

    def measured_data(self, measured: FRF, *, resample_lines: bool = False) -> np.ndarray:
        """A measured set as the array ``(1, n_freq, n_out, n_in)`` this detector reads.

        The quantity is converted; the lines must be the detector's (or, with ``resample_lines``,
        are interpolated onto them); the outputs and inputs are taken in the detector's order.

        Raises
        ------
        FrequencyGridError
            Other lines without ``resample_lines``.
        OptionError
            A DOF of the detector that the measured set does not hold.
        """
        return measured_array(measured, self.freqs, self.outputs, self.inputs, self.quantity, reader="the detector",
                              resample_lines=resample_lines)

    # --- what it says ----------------------------------------------------------------------------------------------
    def _group_of(self, reader: Reader) -> dict[str, tuple[str, ...]]:
        out = {label: (label,) for label in self.classes}
        for group in reader.groups:
            for label in group:
                out[label] = tuple(group)
        return out

    def _probabilities(self, reader: Reader, scores: np.ndarray, keep: np.ndarray, top: int
                       ) -> tuple[tuple[str, float], ...]:
        """Softmax of ``scores / T`` over the classes ``keep``, groups summed, the ``top`` best."""
        s = scores[keep] / reader.temperature
        p = np.exp(s - s.max())
        p /= p.sum()
        groups = self._group_of(reader)
        summed: dict[str, float] = {}
        for k, prob in zip(np.flatnonzero(keep), p):
            name = " or ".join(groups[self.classes[k]])
            summed[name] = summed.get(name, 0.0) + float(prob)
        order = sorted(summed.items(), key=lambda item: -item[1])  # stable: ties keep the classes' order
        return tuple(order[:top])

    def _decide(self, reader: Reader, d: np.ndarray, damaged: np.ndarray, groups: dict) -> int:
        """The decided damaged class of one row: the most probable group of cases (probabilities summed over
        each group), and in it the nearest class (ties: the first)."""
        index = np.flatnonzero(damaged)
        nearest = int(index[first_minimum(d[damaged][None], axis=1)[0]])
        if not reader.groups:
            return nearest
        s = -0.5 * d[damaged] / reader.temperature
        p = np.exp(s - s.max())
        mass: dict[tuple[str, ...], float] = {}
        for k, prob in zip(index, p):
            key = groups[self.classes[k]]
            mass[key] = mass.get(key, 0.0) + float(prob)
        best = max(mass.items(), key=lambda item: item[1])[0]  # (dict order: the classes' order breaks ties)
        members = [k for k in index if groups[self.classes[k]] == best]
        return int(members[first_minimum(d[members][None], axis=1)[0]])

    def _check_baseline(self, X: np.ndarray, baseline) -> np.ndarray:
        if self.change_test is None:
            raise OptionError("this detector has no change test (trained without remeasured pairs): use it without "
                              "a baseline, or retrain it with frfdd catalogue train-detector on a [variability] spec")
        B = self.features(baseline)
        if B.shape[0] not in (1, X.shape[0]):
            raise OptionError(f"baseline: give one baseline set for all, or one per measured set ({X.shape[0]}), "
                              f"got {B.shape[0]}")
        return B

    def verdicts(self, data, baseline=None, *, top: int = 3) -> list[Verdict]:
        """Per measured set, the :class:`Verdict` (see the module notes).

        Parameters
        ----------
        data
            FRF arrays ``(n_sets, n_freq, n_out, n_in)`` (or one set) on the detector's lines.
        baseline
            The structure's healthy baseline: one set for all, or one per set (``None``: the
            healthy-first rule).
        top
            How many probabilities to keep.
        """
        X = self.features(data)
        if X.shape[0] == 0:
            return []
        h = getattr(self.classifier, "healthy_index_", None)
        healthy = self.healthy_label
        if baseline is not None:
            B = self._check_baseline(X, baseline)
            D = X - B
            statistic, p_value = self.change_test.statistic(D), self.change_test.p_value(D)
            changed = statistic > self.change_test.threshold_
            reader = self.change_reader or self.absolute_reader
            Z = D if self.change_reader is not None else X
            if self.change_reader is not None:  # two tests of "unchanged", each at α/2 (Bonferroni)
                alpha = float(self.change_test.false_alarm)
                p_value = np.minimum(1.0, 2.0 * np.minimum(p_value, reader.classifier.healthy_p_value(D)))
                changed = p_value <= alpha
        else:
            reader, Z = self.absolute_reader, X
        d = reader.classifier.distances(Z)
        if baseline is None:
            scores = self.classifier.class_scores(X, d)
            decided = first_minimum(-scores, axis=1)
            changed = np.array([h is None or k != h for k in decided])
        damaged = np.ones(len(self.classes), bool)
        if h is not None:
            damaged[h] = False
        groups = self._group_of(reader)
        ladder = None if reader.severity is None else reader.severity.ladder_distances(Z).min(axis=1)
        outside = np.zeros(X.shape[0], bool) if reader.residual_scale is None else \
            subspace_residual(reader.classifier, Z, reader.residual_scale) > reader.residual_threshold
        out = []
        for row in range(X.shape[0]):
            change = None if baseline is None else (float(statistic[row]), float(self.change_test.threshold_),
                                                    float(p_value[row]))
            if not changed[row]:
                state = "unchanged" if baseline is not None else "healthy"
                probabilities = () if baseline is not None else \
                    self._probabilities(reader, scores[row], np.ones_like(damaged), top)
                out.append(Verdict(state, healthy, (healthy,), probabilities, change))
                continue
            nearest = self._decide(reader, d[row], damaged, groups)
            label = self.classes[nearest]
            nearest_distance = d[row, nearest] if ladder is None else min(d[row, nearest], ladder[row])
            novel = nearest_distance > reader.novelty_threshold or bool(outside[row])
            if baseline is not None:
                state = "changed, not in the catalogue" if novel else "damaged"
            else:
                state = "damaged, not in the catalogue" if novel else "damaged"
            probabilities = self._probabilities(reader, -0.5 * d[row], damaged, top)
            severity = member = None
            if reader.severity is not None and not novel:
                estimate = reader.severity.estimate(Z[row:row + 1], changed=[True])
                member = estimate.member[0]
                if member is not None:
                    severity = (float(estimate.severity[0]), float(estimate.low[0]), float(estimate.high[0]))
            out.append(Verdict(state, label, groups[label], probabilities, change, severity, member))
        return out

    def predict(self, data, baseline=None) -> list[str]:
        """The decided class of each set (the healthy label, or the nearest damaged case)."""
        return [v.label for v in self.verdicts(data, baseline, top=1)]

    def predict_proba(self, data) -> np.ndarray:
        """Class probabilities ``(n_sets, n_classes)`` of the healthy-first rule, in the order of :attr:`classes`."""
        scores = self.classifier.class_scores(self.features(data)) / self.temperature
        scores -= scores.max(axis=1, keepdims=True)
        p = np.exp(scores)
        return p / p.sum(axis=1, keepdims=True)

    # --- the file --------------------------------------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write the detector to a sealed ``.npz`` file (:func:`frfdd.detect.detector_file.save_detector`)."""
        return save_detector(self, path)

    @classmethod
    def load(cls, path) -> "TrainedDetector":
        """Read a detector file, checking its seal, its entries and their shapes
        (:func:`frfdd.detect.detector_file.read_detector`, :func:`~frfdd.detect.detector_file.check_detector`).

        Raises
        ------
        DetectorFileError
            Naming the file and what is wrong.
        """
        parts = read_detector(path)
        reader = None if parts["reader"] is None else Reader(**parts["reader"])
        detector = cls(**parts["detector"], change_reader=reader)
        check_detector(path, detector)
        return detector
