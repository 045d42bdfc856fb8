"""The detector recipe: physics-based variants of the analyst's model → a baseline-checked detector with a
severity reading, for any structure.

:func:`train_physics_detector` is what ``frfdd catalogue train-detector SPEC.toml`` runs:

1. *training rows*: ``n_per_case`` measured variants of every case of the catalogue model
   (``n_healthy`` of the undamaged one) from a :class:`~frfdd.variants.VariantEngine`, whose
   :class:`~frfdd.variants.Variability` states what the test may differ in;
2. *the classifier*: a :class:`~frfdd.detect.HealthyFirstClassifier` on their log-magnitude
   features (its pooled covariance *is* the nuisances' covariance) and the novelty threshold;
3. *the change test*: a :class:`~frfdd.detect.baseline.BaselineChangeTest` calibrated on
   ``n_pairs`` variants measured twice as :class:`~frfdd.variants.Remeasure` states;
4. *held-out variants* (another seed) for the probabilities' temperature and the groups of cases
   the data cannot tell apart (:mod:`frfdd.detect.calibration`);
5. *the severity reading*, when the cases hold one member at two or more levels: each member's
   ladder from the intact class through its levels, with steps between them from variants at
   ``ladder_losses``, and the interval calibrated on the held-out variants
   (:class:`~frfdd.detect.severity.SeverityInterpolator`);
6. *the change reader*: steps 2, 4 and 5 again on the change since a baseline
   (:func:`~frfdd.variants.change_features`: each row one assembly measured healthy, then in the
   case, with the nuisances a second test redraws).  The assembly's own scatter cancels in the
   change, so its classes are far tighter than the absolute ones: with a baseline it names the case
   and reads the severity (:class:`~frfdd.detect.detector.Reader`).

:func:`fit_detector` is steps 2–5 on absolute rows already made (a study that made them itself).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from frfdd.catalogue.scenarios import Case
from frfdd.detect.baseline import BaselineChangeTest
from frfdd.detect.calibration import fit_residual, fit_temperature, indistinguishable_groups
from frfdd.detect.detector import Reader, TrainedDetector
from frfdd.detect.healthy_first import HealthyFirstClassifier
from frfdd.detect.severity import SeverityInterpolator, ladder_scatter
from frfdd.detect.trained import check_training_memory, frf_pairs, novelty_threshold
from frfdd.errors import OptionError
from frfdd.measure.features import pair_indices
from frfdd.parallel import one_blas_thread
from frfdd.variants import Remeasure, VariantEngine, change_features, remeasured_differences, variant_features
from frfdd.variants.ladders import ladder_variants

__all__ = ["fit_detector", "train_physics_detector", "case_levels", "DEFAULT_LADDER_LOSSES"]

#: Losses of the ladder steps made between a member's catalogue levels (fractions of its stiffness).
DEFAULT_LADDER_LOSSES = (0.1, 0.2, 0.3, 0.4, 0.6, 0.7, 0.8, 0.9)


def case_levels(cases_model, cases: Sequence[Case]) -> dict[str, list[tuple[float, str]]]:
    """Member → ``[(severity, case label), …]`` of the single-member cases, ascending (two or more levels only).

    A case's severity is the catalogue model's ``severity_of(change)`` when it has one (the truss:
    area lost), else the stiffness lost ``1 − change.stiffness``.
    """
    severity_of = getattr(cases_model, "severity_of", None) or (lambda change: 1.0 - float(change.stiffness))
    levels: dict[str, list[tuple[float, str]]] = {}
    for case in cases:
        if len(case.changes) == 1:
            change = case.changes[0]
            levels.setdefault(change.target, []).append((float(severity_of(change)), case.label))
    return {m: sorted(v) for m, v in levels.items() if len({s for s, _ in v}) >= 2}


def _severity_reader(engine: VariantEngine, classifier, levels, healthy: str, losses, n_variants: int, seed: int,
                     pairs, held_out: tuple[np.ndarray, np.ndarray], n_jobs: int, *, change: bool = False,
                     remeasure: Remeasure | None = None) -> SeverityInterpolator | None:
    """The ladders of every member with levels, their variants' scatter, σ fitted on held-out rows."""
    if not levels or getattr(engine.cases_model, "case_at", None) is None:
        return None
    index = pair_indices(engine.outputs, engine.inputs, pairs)
    ladders, scatter = {}, {}
    for member, variants in ladder_variants(engine, list(levels), losses, n_variants, seed, index, n_jobs=n_jobs,
                                            change=change, remeasure=remeasure):
        steps = {s: label for s, label in levels[member]}
        steps.update({loss: v.mean(axis=0, dtype=float) for loss, v in zip(losses, variants) if loss not in steps})
        ladders[member] = [(0.0, healthy), *sorted(steps.items(), key=lambda item: item[0])]
        if n_variants > 1:
            scatter[member] = ladder_scatter(classifier, list(variants))
    reader = SeverityInterpolator(classifier, ladders, scatter=scatter)
    return reader.fit(*held_out)


def _fit_reader(X: np.ndarray, y: np.ndarray, held_out, *, healthy: str, n_components: int, shrinkage: float,
                false_alarm: float, group_error: float) -> Reader:
    """A :class:`~frfdd.detect.detector.Reader`: the classifier of ``X``, its groups, and, on the ``held_out`` rows, its
    novelty threshold and the temperature of its damaged classes' probabilities (``None``: the novelty threshold
    of the training rows and a temperature of 1)."""
    with one_blas_thread():  # the same fit whatever the threads
        classifier = HealthyFirstClassifier(n_components=n_components, shrinkage=shrinkage, healthy_class=healthy,
                                            false_alarm=false_alarm).fit(X, y)
        novelty = novelty_threshold(classifier, X, y, false_alarm)
    groups = indistinguishable_groups(classifier, error_rate=group_error, exclude=[healthy])
    temperature = 1.0
    if held_out is not None:
        Xh, yh = held_out
        with one_blas_thread():  # rows the fit has not seen: not optimistic
            novelty = novelty_threshold(classifier, np.asarray(Xh, dtype=float), np.asarray(yh).astype(str), false_alarm)
        classes = [str(c) for c in classifier.classes_]
        damaged = np.array([c != healthy for c in classes])
        rows = np.array([str(label) != healthy for label in yh])
        if rows.any():
            d = classifier.distances(np.asarray(Xh, dtype=float)[rows])[:, damaged]
            truth = np.searchsorted(np.array(classes)[damaged], np.asarray(yh).astype(str)[rows])
            temperature = fit_temperature(d, truth)
    return Reader(classifier, novelty, None, groups, temperature)


def fit_detector(X: np.ndarray, y: np.ndarray, differences: np.ndarray | None, *, freqs, outputs, inputs, pairs,
                 categories: Mapping[str, str], quantity: str = "accelerance", healthy: str = "undamaged",
                 n_components: int = 40, shrinkage: float = 0.1, false_alarm: float = 0.01,
                 held_out: tuple[np.ndarray, np.ndarray] | None = None, group_error: float = 0.05,
                 severity: SeverityInterpolator | None = None, training: dict | None = None) -> TrainedDetector:
    """A :class:`~frfdd.detect.TrainedDetector` from training rows already made (steps 2–4 of the module notes).

    Parameters
    ----------
    X, y
        Training features ``(n, len(pairs)·n_freq)`` and class labels.
    differences
        Remeasured pairs' feature differences for the change test (``None``: no baseline mode).
    freqs, outputs, inputs, pairs, quantity
        What the features mean.
    categories
        Class label → category.
    healthy
        The healthy class.
    n_components, shrinkage, false_alarm
        Of the classifier; ``false_alarm`` also of the change test and of the novelty threshold.
    held_out
        Held-out rows and labels for the temperature (``None``: ``T = 1``).
    group_error
        The pairwise confusion above which cases are one group.
    severity
        A fitted severity reading on the same classifier, if any (made after the fit: see
        :func:`train_physics_detector`).
    training
        The training record.
    """
    reader = _fit_reader(X, y, held_out, healthy=healthy, n_components=n_components, shrinkage=shrinkage,
                         false_alarm=false_alarm, group_error=group_error)
    with one_blas_thread():
        change = None if differences is None else BaselineChangeTest(false_alarm=false_alarm).fit(differences)
    return TrainedDetector(reader.classifier, np.asarray(freqs, float), tuple(outputs), tuple(inputs),
                           tuple((str(o), str(i)) for o, i in pairs), quantity, dict(categories), reader.novelty_threshold,
                           change, severity, reader.groups, reader.temperature, dict(training or {}))


def train_physics_detector(engine: VariantEngine, cases: Sequence[Case], *, frfs="all", n_per_case: int = 30,
                           n_healthy: int = 400, n_pairs: int = 400, remeasure: Remeasure | None = None,
                           n_held_out: int = 10, severity: bool = True, change_reader: bool = True,
                           ladder_losses: Sequence[float] = DEFAULT_LADDER_LOSSES, ladder_variants: int = 20,
                           n_components: int = 40, shrinkage: float = 0.1, false_alarm: float = 0.01,
                           group_error: float = 0.05, seed: int = 0, n_jobs: int = 1) -> TrainedDetector:
    """The baseline-checked detector of a catalogue model's cases, trained on physics variants (see the module).

    Parameters
    ----------
    engine
        The variant engine of the analyst's model (its lines, sensors, quantity and variability).
    cases
        The catalogue's cases; the one without changes is the healthy class.
    frfs
        ``"all"``, ``"driving"`` or ``(output, input)`` pairs: the FRFs the features read.
    n_per_case, n_healthy
        Training variants of each damaged case and of the healthy one.
    n_pairs, remeasure
        Remeasured pairs of the change test and what a second test draws again.
    n_held_out
        Held-out variants per case (temperature, severity interval).
    severity, ladder_losses, ladder_variants
        Whether to make severity readings, the losses of their steps between the levels, and
        variants per step.
    change_reader
        Whether to train the reader of the change since a baseline
        (:func:`~frfdd.variants.change_features`: one assembly measured healthy and in the case): with
        a baseline it names the case and reads the severity instead of the absolute classifier.
    n_components, shrinkage, false_alarm, group_error
        See :func:`fit_detector`.
    seed
        Absolute rows from ``seed`` (held out ``seed + 1``, ladders ``seed + 2``), change rows from
        ``seed + 3`` (held out ``seed + 4``, ladders ``seed + 5``), remeasured pairs from ``seed`` on
        their own stream.
    n_jobs
        Worker processes (the result does not depend on them).

    Returns
    -------
    TrainedDetector
        Healthy-first, baseline-checked, with a change reader, and (with levels) severity readings.

    Raises
    ------
    OptionError
        For bad cases or counts, or counts whose rows would not fit in memory (checked before any
        variant is made: ``frfdd.resources``).
    """
    cases = list(cases)
    healthy = [c for c in cases if not c.changes]
    if len(healthy) != 1:
        raise OptionError(f"cases: need exactly one case without changes (the healthy class), got {len(healthy)}")
    if len(cases) < 2:
        raise OptionError("cases: need damaged cases besides the healthy one")
    for n, name in ((n_per_case, "n_per_case"), (n_healthy, "n_healthy"), (n_pairs, "n_pairs"),
                    (n_held_out, "n_held_out"), (ladder_variants, "ladder_variants")):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise OptionError(f"{name} = {n!r}: must be an integer >= 2")
    pairs = frf_pairs(engine.outputs, engine.inputs, frfs)
    index = {"f": pair_indices(engine.outputs, engine.inputs, pairs)}
    counts = [n_healthy if not c.changes else n_per_case for c in cases]
    check_training_memory(sum(counts), n_held_out * len(cases), n_pairs, len(pairs) * len(engine.freqs), len(cases))
    labels = np.array([c.label for c in cases], dtype=object)
    y, yh = np.repeat(labels, counts), np.repeat(labels, n_held_out)
    levels = case_levels(engine.cases_model, cases) if severity else {}
    losses = [float(x) for x in ladder_losses]
    fit = dict(healthy=healthy[0].label, n_components=n_components, shrinkage=shrinkage, false_alarm=false_alarm,
               group_error=group_error)

    def reader(make, offset: int, change: bool) -> Reader:
        X = make(engine, cases, counts, seed + offset, index, n_jobs=n_jobs)["f"]
        Xh = make(engine, cases, n_held_out, seed + offset + 1, index, n_jobs=n_jobs)["f"]
        fitted = _fit_reader(X, y, (Xh, yh), **fit)
        # (held-out rows: the components were fitted to the training rows, whose residuals are optimistic)
        scale, threshold = fit_residual(fitted.classifier, Xh, false_alarm) if change else (None, float("inf"))
        del X
        reading = _severity_reader(engine, fitted.classifier, levels, healthy[0].label, losses, int(ladder_variants),
                                   seed + offset + 2, pairs, (Xh, yh), n_jobs, change=change, remeasure=remeasure)
        return Reader(fitted.classifier, fitted.novelty_threshold, reading, fitted.groups, fitted.temperature,
                      scale, threshold)

    absolute = reader(variant_features, 0, False)
    changes = None
    if change_reader:
        changes = reader(lambda *a, **k: change_features(*a, remeasure=remeasure, **k), 3, True)
    with one_blas_thread():
        differences = remeasured_differences(engine, n_pairs, seed, index, remeasure=remeasure, n_jobs=n_jobs)["f"]
        change_test = BaselineChangeTest(false_alarm=false_alarm).fit(differences)
    record = {"training": "physics", "variability": engine.variability.as_dict(), "frfs": frfs if isinstance(frfs, str)
              else [list(p) for p in pairs], "n_per_case": n_per_case, "n_healthy": n_healthy, "n_pairs": n_pairs,
              "remeasure": list((remeasure or Remeasure()).redrawn), "n_held_out": n_held_out, "seed": seed,
              "ladder_losses": losses if levels else [], "ladder_variants": int(ladder_variants)}
    return TrainedDetector(absolute.classifier, np.asarray(engine.freqs, float), tuple(engine.outputs),
                           tuple(engine.inputs), tuple(pairs), engine.quantity, {c.label: c.category for c in cases},
                           absolute.novelty_threshold, change_test, absolute.severity, absolute.groups,
                           absolute.temperature, record, changes)
