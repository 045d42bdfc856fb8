"""The truss detectors as library pieces: train them, then run test sets of any draws through them.

Two calls make the detection study's numbers (:mod:`frfdd.studies.fte_detect` strings them
together and adds the tables), and other studies can make their own from them:

* :func:`train_detectors`: the catalogue of an (updated) model (113 configurations, Woodbury),
  then the curve-fit matcher (eq 11), the shift method, the pattern classifier and the
  healthy-first classifier on each sensor set of
  ``SENSOR_SETS`` (``frfdd.studies.fte_detect_settings``), and optionally the curve-fit
  matcher on a calibration catalogue → :class:`TrainedDetectors`;
* :func:`run_test_sets`: test sets of the given draws of the as-built structure
  (:class:`~frfdd.studies.fte_realisations.Draw`, from the virtual rig) through trained
  detectors → :class:`EvaluatedDraws` (every detector's label for every set and its
  :class:`~frfdd.detect.evaluation.Evaluation` on each draw).

Neither writes a file unless asked to (``catalogue_dir``).  Every set's seed depends on the draw,
the configuration and the set only, so results do not depend on ``n_jobs``, the chunking, or on
which other draws are run in the same call.

Examples
--------
A second test of the study's detectors on realisations 6 and 7 of the structure::

    trained = train_detectors(DetectionSettings(), rig, params, damping)
    draws = realisation_draws(rig, 1000, 7)[5:]
    evaluations = run_test_sets(trained, draws, n_sets=20, n_jobs=2).evaluations
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frfdd.catalogue import CatalogueSpec
from frfdd.detect import (
    CurveFitMatcher,
    HealthyFirstClassifier,
    NearestOnly,
    augment_log_magnitudes,
    evaluate,
    log_magnitude_features,
    pair_indices,
)
from frfdd.detect.baseline import BaselineChangeTest, BaselineCheckedClassifier
from frfdd.detect.classifier import NearestRegionClassifier
from frfdd.detect.evaluation import Evaluation
from frfdd.detect.trained import TrainedDetector, novelty_threshold
from frfdd.dynamics import ModalDamping
from frfdd.errors import OptionError
from frfdd.measure import MeasuredFRF
from frfdd.parallel import map_tasks, one_blas_thread
from frfdd.structures import fte
from frfdd.structures.fte_baseline import remeasured_differences
from frfdd.structures.fte_catalogue import FteCatalogue
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from frfdd.structures.fte_training import PhysicsVariability, TrainingGenerator, training_features
from frfdd.studies.fte_detect_catalogue import (
    CALIBRATION_FILE,
    CATALOGUE_FILE,
    BuiltCatalogue,
    build_detection_catalogue,
)
from frfdd.studies.fte_detect_settings import CATEGORIES, SENSOR_SETS, DetectionSettings
from frfdd.studies.fte_realisations import Draw

__all__ = ["BuiltCatalogue", "Detector", "TrainedDetectors", "EvaluatedDraws", "CATALOGUE_FILE", "CALIBRATION_FILE",
           "build_detection_catalogue", "sensor_features", "train_detectors", "run_test_sets", "baseline_features"]

@dataclass(frozen=True, eq=False)
class Detector:
    """One trained detector: which features it reads and the fitted model.

    Attributes
    ----------
    kind
        ``"direct"`` (the test set's features), ``"shift"`` (the test set's features minus those
        of its draw's measured undamaged baseline) or ``"baseline"`` (the features and the
        baseline's, for :class:`~frfdd.detect.baseline.BaselineCheckedClassifier`).
    sensors
        The sensor set, a key of ``SENSOR_SETS`` (``frfdd.studies.fte_detect_settings``).
    model
        A fitted :class:`~frfdd.detect.CurveFitMatcher`, :class:`~frfdd.detect.NearestOnly` or
        :class:`~frfdd.detect.HealthyFirstClassifier` (anything with ``predict(X) → labels``), or
        for ``"baseline"`` a :class:`~frfdd.detect.baseline.BaselineCheckedClassifier`
        (``predict(X, baseline) → labels``).
    """

    kind: str
    sensors: str
    model: object

    def predict(self, features: Mapping[str, np.ndarray], baseline: Mapping[str, np.ndarray] | None = None
                ) -> list[str]:
        """Labels of the sets whose features (sensor set → ``(n_sets, n_features)``) are given.

        ``baseline``: sensor set → the baseline features, one row per set or one for all
        (needed by ``"shift"`` and ``"baseline"`` detectors).
        """
        x = features[self.sensors]
        if self.kind == "baseline":
            if baseline is None:
                raise OptionError("a baseline-checked detector needs the measured undamaged baseline of the test sets' "
                                  "structure")
            return [str(p) for p in self.model.predict(x, np.atleast_2d(baseline[self.sensors]))]
        if self.kind == "shift":
            if baseline is None:
                raise OptionError("a shift detector needs the measured undamaged baseline of the test sets' structure")
            x = x - np.atleast_2d(baseline[self.sensors])
        return [str(p) for p in self.model.predict(x)]


@dataclass(frozen=True, eq=False)
class TrainedDetectors:
    """What :func:`train_detectors` makes.

    Attributes
    ----------
    detectors
        Detector name (e.g. ``"curve-fit, 2 driving points"``) → :class:`Detector`, in table order.
    catalogue
        The catalogue of the model the detectors were trained on.
    calibration
        The calibration catalogue, if one was given (its matcher is the last detector).
    lines
        Spectral lines of the catalogues and of the test sets, Hz.
    catalogue_s, training_s
        Wall times of the catalogue, and of the training (with the calibration catalogue), s.
    kept
        Sensor set → the healthy-first classifier as a :class:`~frfdd.detect.TrainedDetector` a user
        keeps (``save``/``load``, ``frfdd detect --detector``), with its novelty threshold.
    """

    detectors: dict[str, Detector]
    catalogue: BuiltCatalogue
    calibration: BuiltCatalogue | None
    lines: np.ndarray
    catalogue_s: float
    training_s: float
    kept: dict = field(default_factory=dict)

    @property
    def labels(self) -> list[str]:
        """Configuration labels of the catalogue (the classes every detector chooses from)."""
        return self.catalogue.labels


def sensor_features(data: np.ndarray) -> dict[str, np.ndarray]:
    """Log-magnitude features of FRF data ``(n_sets, n_freq, 8, 2)`` on every sensor set (name → rows)."""
    out = {}
    for name, pairs in SENSOR_SETS.items():
        out[name] = log_magnitude_features(data, pair_indices(fte.OUTPUTS, fte.INPUTS, pairs))
    return out


def _training_data(settings: DetectionSettings, rig: RigSettings, params: fte.Parameters, damping: ModalDamping,
                   lines: np.ndarray, data: np.ndarray, labels: list[str]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The classifiers' training features (sensor set → rows, float32) and labels, case-major."""
    states = fte.damage_states()
    counts = [settings.training_healthy if s.label == "undamaged" else settings.training_per_case for s in states]
    y = np.repeat(np.array([s.label for s in states], dtype=object), counts)
    pairs = {name: pair_indices(fte.OUTPUTS, fte.INPUTS, p) for name, p in SENSOR_SETS.items()}
    if settings.training == "physics":
        variability = PhysicsVariability(settings.training_diagonal_std, settings.training_joint_std,
                                         settings.training_base_stiffness, modulus_std=settings.training_modulus_std,
                                         damping_std=settings.training_damping_std, noise=rig.noise, n_avg=rig.n_avg)
        generator = TrainingGenerator(params, damping, lines, variability)
        features = training_features(generator, states, counts, settings.training_seed, pairs,
                                     n_jobs=settings.n_jobs, configurations_per_task=settings.configurations_per_task)
        return features, y
    rng = np.random.default_rng(settings.training_seed)
    undamaged = labels.index("undamaged")
    kw = dict(modulus_std=settings.training_modulus_std, noise=rig.noise, n_avg=rig.n_avg, undamaged_index=undamaged)
    augmented = augment_log_magnitudes(data, lines, settings.training_per_case, rng, **kw)
    healthy = augment_log_magnitudes(data, lines, settings.training_healthy, rng, **kw)[undamaged]
    features = {}
    for name, p in pairs.items():
        o, i = np.array([q[0] for q in p]), np.array([q[1] for q in p])
        rows = [healthy[None] if k == undamaged else augmented[k:k + 1] for k in range(len(labels))]
        features[name] = np.concatenate([r[:, :, :, o, i].transpose(0, 1, 3, 2).reshape(r.shape[1], -1) for r in rows]
                                        ).astype(np.float32)
    return features, y


def _baseline_differences(settings: DetectionSettings, rig: RigSettings, params: fte.Parameters,
                          damping: ModalDamping, lines: np.ndarray) -> dict[str, np.ndarray]:
    """Calibration of the change test: healthy physics variants measured twice (sensor set → differences)."""
    variability = PhysicsVariability(settings.training_diagonal_std, settings.training_joint_std,
                                     settings.training_base_stiffness, modulus_std=settings.training_modulus_std,
                                     damping_std=settings.training_damping_std, noise=rig.noise, n_avg=rig.n_avg)
    generator = TrainingGenerator(params, damping, lines, variability)
    pairs = {name: pair_indices(fte.OUTPUTS, fte.INPUTS, p) for name, p in SENSOR_SETS.items()}
    with one_blas_thread():
        return remeasured_differences(generator, settings.baseline_pairs, settings.training_seed, pairs,
                                      n_jobs=settings.n_jobs)


def train_detectors(settings: DetectionSettings, rig_settings: RigSettings, params: fte.Parameters,
                    damping: ModalDamping, *, calibration_params: fte.Parameters | None = None,
                    catalogue_dir: str | Path | None = None,
                    progress: Callable[[str], None] | None = None) -> TrainedDetectors:
    """The catalogue of ``params`` and every detector of Table 3 trained on it.

    Parameters
    ----------
    settings
        :class:`~frfdd.studies.fte_detect_settings.DetectionSettings`: the training (``training``,
        ``training_seed``, ``training_per_case``, ``training_healthy``, the ``training_*_std``
        ranges, ``n_components``, ``false_alarm``) and its workers (``n_jobs``,
        ``configurations_per_task``); the test-set settings are not read.
    rig_settings
        The virtual rig (:class:`~frfdd.structures.fte_rig.RigSettings`): its lines (``n_lines``,
        ``fmin``, ``fmax``), noise and averages shape the training data.
    params, damping
        The (updated) model of the catalogue and its modal damping (e.g. identified).
    calibration_params
        If given, a second catalogue of this model (the spec's calibration: clamped, ``E_L``
        fitted to the first frequency) and the paper's matcher on it,
        ``"curve-fit, 2 driving points, calibration catalogue"``.
    catalogue_dir
        Folder to build the catalogues in as HDF5 files (``fte_catalogue.h5`` and
        ``fte_catalogue_calibration.h5``, replacing files there); ``None`` (default): in memory,
        nothing is written.  The numbers are the same either way.
    progress
        Called with the study's ``[detect 1/4]`` and ``[detect 2/4]`` lines.

    Returns
    -------
    TrainedDetectors
        In table order: ``curve-fit``, ``shift``, ``classifier`` (nearest region) and
        ``healthy-first classifier`` on ``2 driving points``, the same on ``16 FRFs``, then the
        calibration matcher.
    """
    say = progress or (lambda message: None)
    started = time.perf_counter()
    lines = fte.frequency_lines(rig_settings.n_lines, rig_settings.fmin, rig_settings.fmax)
    folder = None if catalogue_dir is None else Path(catalogue_dir)
    say("[detect 1/4] catalogue of the updated model (113 configurations, Woodbury)")
    spec = CatalogueSpec(FteCatalogue(params), lines, list(fte.INPUTS), list(fte.OUTPUTS), damping, name="fte-updated")
    catalogue = build_detection_catalogue(spec, None if folder is None else folder / CATALOGUE_FILE)
    data, labels, undamaged = catalogue.data, catalogue.labels, catalogue.undamaged
    t_catalogue = time.perf_counter() - started

    say(f"[detect 2/4] detectors: curve fit, shift method, pattern classifiers (training: {settings.training})")
    cat_features = sensor_features(data)
    training, y = _training_data(settings, rig_settings, params, damping, lines, data, labels)
    differences = _baseline_differences(settings, rig_settings, params, damping, lines)
    detectors, kept = {}, {}
    for sensors in SENSOR_SETS:
        feats = cat_features[sensors]
        detectors[f"curve-fit, {sensors}"] = Detector("direct", sensors, CurveFitMatcher(feats, labels))
        detectors[f"shift, {sensors}"] = Detector("shift", sensors,
                                                  CurveFitMatcher(feats, labels, reference=feats[undamaged]))
        with one_blas_thread():  # the same fit whatever the threads
            rows = training.pop(sensors)
            classifier = HealthyFirstClassifier(n_components=settings.n_components, healthy_class="undamaged",
                                                false_alarm=settings.false_alarm).fit(rows, y)
            novelty = novelty_threshold(classifier, rows, y, settings.false_alarm)
            del rows
        pairs = pair_indices(fte.OUTPUTS, fte.INPUTS, SENSOR_SETS[sensors])
        kept[sensors] = TrainedDetector(classifier, lines, tuple(fte.OUTPUTS), tuple(fte.INPUTS),
                                        tuple((fte.OUTPUTS[o], fte.INPUTS[i]) for o, i in pairs), "accelerance",
                                        dict(catalogue.categories), novelty, {"training": settings.training,
                                                                              "seed": settings.training_seed})
        detectors[f"classifier, {sensors}"] = Detector("direct", sensors, NearestOnly(classifier))
        detectors[f"healthy-first classifier, {sensors}"] = Detector("direct", sensors, classifier)
        change = BaselineChangeTest(false_alarm=settings.false_alarm).fit(differences[sensors])
        detectors[f"baseline-checked classifier, {sensors}"] = Detector(
            "baseline", sensors, BaselineCheckedClassifier(change, classifier, "undamaged"))
    calibration = None
    if calibration_params is not None:
        calibration_spec = CatalogueSpec(FteCatalogue(calibration_params), lines, list(fte.INPUTS), list(fte.OUTPUTS),
                                         damping, name="fte-calibration")
        calibration = build_detection_catalogue(calibration_spec,
                                                None if folder is None else folder / CALIBRATION_FILE)
        calibration_features = sensor_features(calibration.data)["2 driving points"]
        detectors["curve-fit, 2 driving points, calibration catalogue"] = Detector(
            "direct", "2 driving points", CurveFitMatcher(calibration_features, labels))
    t_training = time.perf_counter() - started - t_catalogue
    return TrainedDetectors(detectors, catalogue, calibration, lines, t_catalogue, t_training, kept)


@dataclass(frozen=True, eq=False)
class EvaluatedDraws:
    """What :func:`run_test_sets` makes: every detector's labels and scores on each draw.

    Attributes
    ----------
    draws
        The draws, in the order given.
    n_sets
        Test sets per configuration in each draw.
    true
        The true label of each test set of one draw (configuration-major: ``n_sets`` sets of
        each configuration of :func:`frfdd.structures.fte.damage_states`, in its order).
    predicted
        Per draw: detector name → the label it gave each set (in the order of ``true``).
    evaluations
        Per draw: detector name → :class:`~frfdd.detect.evaluation.Evaluation`.
    elapsed_s
        Wall time of the test sets, s.
    """

    draws: list[Draw]
    n_sets: int
    true: list[str]
    predicted: list[dict[str, list[str]]]
    evaluations: list[dict[str, Evaluation]]
    elapsed_s: float

    def identified(self, draw: int, configuration: int, detector: str) -> list[str]:
        """The labels ``detector`` gave the sets of configuration number ``configuration`` in draw number ``draw``."""
        start = configuration * self.n_sets
        return self.predicted[draw][detector][start:start + self.n_sets]


#: Rigs of the draws a worker measures on (one per draw; dropped all at once past the limit).
_RIGS: dict[str, VirtualRig] = {}
_RIGS_KEPT = 64


def _rig(settings: RigSettings) -> VirtualRig:
    key = repr(settings)
    if key not in _RIGS:
        if len(_RIGS) >= _RIGS_KEPT:
            _RIGS.clear()
        _RIGS[key] = VirtualRig(settings)
    return _RIGS[key]


def _predict(detectors: Mapping[str, Detector], baseline: dict[str, np.ndarray], data: np.ndarray
             ) -> dict[str, list[str]]:
    """Every detector's label for each set of ``data`` ``(n_sets, n_freq, n_out, n_in)``.

    ``baseline``: sensor set → the shift method's measured baseline features, one row per set
    (or one row for all).
    """
    features = sensor_features(data)
    shared = {id(m): m for d in detectors.values() for m in (d.model, getattr(d.model, "fitted", None),
                                                              getattr(d.model, "classifier", None))
              if isinstance(m, NearestRegionClassifier)}
    with ExitStack() as stack:  # detectors sharing a classifier share its distances of the same features
        for classifier in shared.values():
            stack.enter_context(classifier.reused_distances())
        return {name: detector.predict(features, baseline) for name, detector in detectors.items()}


def _test_task(rigs: list[RigSettings], seeds: list[int], baselines: list[dict[str, np.ndarray]],
               state_indices: list[int], n_sets: int, detectors: Mapping[str, Detector]
               ) -> list[tuple[int, int, dict[str, list[str]]]]:
    """Test sets of some configurations on every draw: ``(draw, configuration, predictions)``.

    Configuration by configuration, so that its model is built once for all draws
    (:class:`~frfdd.structures.fte_rig.VirtualRig` shares it); every set's seed depends on the
    draw, the configuration and the set only, never on the chunking or the worker.
    """
    states = fte.damage_states()
    results = []
    for index in state_indices:
        data, rows = [], []
        for rig_settings, seed, baseline in zip(rigs, seeds, baselines):
            rig = _rig(rig_settings)
            data += [s.frf.data for s in rig.measure(states[index], n_sets, seed=seed)]
            rig.forget(states[index])  # each (draw, configuration) is visited once
            rows.append(baseline)
        # one prediction per detector for the sets of all draws (each set against its draw's baseline)
        per_set = {k: np.repeat(np.stack([np.asarray(b[k]) for b in rows]), n_sets, axis=0) for k in rows[0]}
        predicted = _predict(detectors, per_set, np.stack(data))
        for d in range(len(rigs)):
            results.append((d, index, {name: p[d * n_sets:(d + 1) * n_sets] for name, p in predicted.items()}))
    return results


def baseline_features(draws: Sequence[Draw], baseline_set: MeasuredFRF | None = None
                      ) -> list[dict[str, np.ndarray]]:
    """The measured baseline's features of each draw (sensor set → row): ``baseline_set`` for a draw
    without a baseline seed, else a measured undamaged set of that structure (seed ``baseline_seed``)."""
    baselines = []
    for draw in draws:
        if draw.baseline_seed is None:
            if baseline_set is None:
                raise OptionError(f"draw {draw.name!r} has no baseline seed: give its measured undamaged set "
                                  "as baseline_set")
            baselines.append({k: v[0] for k, v in sensor_features(baseline_set.frf.data).items()})
            continue
        with one_blas_thread():  # as in the workers: the same numbers whatever the threads
            measured = VirtualRig(draw.rig).measure(fte.UNDAMAGED, 1, seed=draw.baseline_seed)[0]
            baselines.append({k: v[0] for k, v in sensor_features(measured.frf.data).items()})
    return baselines


def run_test_sets(trained: TrainedDetectors, draws: Sequence[Draw], n_sets: int, *,
                  baseline_set: MeasuredFRF | None = None, n_jobs: int = 1, configurations_per_task: int = 8,
                  progress: Callable[[str], None] | None = None) -> EvaluatedDraws:
    """Test sets of every configuration on each draw, through every trained detector, scored.

    Parameters
    ----------
    trained
        The detectors (:func:`train_detectors`).
    draws
        The as-built structures to measure on (:class:`~frfdd.studies.fte_realisations.Draw`:
        :func:`~frfdd.studies.fte_realisations.default_draw`,
        :func:`~frfdd.studies.fte_realisations.realisation_draws`, or your own); each draw's
        sets come from its rig and ``test_seed``, its shift baseline from ``baseline_seed``.
    n_sets
        Test sets per configuration in each draw, ≥ 1.
    baseline_set
        The measured undamaged set (:class:`~frfdd.measure.MeasuredFRF`) that is the shift
        method's baseline on draws whose ``baseline_seed`` is ``None`` (the default draw).
    n_jobs
        Worker processes (1: in this process).
    configurations_per_task
        Configurations per parallel task.
    progress
        Called with ``"  configurations i/113 (r test sets/s)"`` after each task.

    Returns
    -------
    EvaluatedDraws
        The same for the same draws whatever ``n_jobs`` and ``configurations_per_task``, and a
        draw's results do not depend on the other draws of the call.

    Raises
    ------
    OptionError
        For no draws, ``n_sets`` < 1, or a draw without a baseline seed and no ``baseline_set``
        (before any test set is measured).
    """
    say = progress or (lambda message: None)
    draws = list(draws)
    if not draws:
        raise OptionError("draws: give at least one draw of the as-built structure")
    if isinstance(n_sets, bool) or not isinstance(n_sets, (int, np.integer)) or n_sets < 1:
        raise OptionError(f"n_sets = {n_sets!r}: must be an integer >= 1")
    if isinstance(configurations_per_task, bool) or not isinstance(configurations_per_task, (int, np.integer)) \
            or configurations_per_task < 1:
        raise OptionError(f"configurations_per_task = {configurations_per_task!r}: must be an integer >= 1")
    n_sets = int(n_sets)
    states = fte.damage_states()
    baselines = baseline_features(draws, baseline_set)
    chunks = [list(range(k, min(k + configurations_per_task, len(states))))
              for k in range(0, len(states), configurations_per_task)]
    args = ([d.rig for d in draws], [d.test_seed for d in draws], baselines)
    results = map_tasks(_test_task, [(*args, chunk, n_sets, trained.detectors) for chunk in chunks], n_jobs,
                        unordered=True)
    predictions: dict[tuple[int, int], dict[str, list[str]]] = {}
    t0 = time.perf_counter()
    for batch in results:
        for d, index, per_detector in batch:
            predictions[(d, index)] = per_detector
        done = len(predictions) // len(draws)
        rate = len(predictions) * n_sets / (time.perf_counter() - t0)
        say(f"  configurations {done}/{len(states)} ({rate:.0f} test sets/s)")
    elapsed = time.perf_counter() - t0
    names = list(trained.detectors)
    true = [states[i].label for i in range(len(states)) for _ in range(n_sets)]
    predicted = [{name: [p for i in range(len(states)) for p in predictions[(d, i)][name]] for name in names}
                 for d in range(len(draws))]
    categories = trained.catalogue.categories
    evaluations = [{name: evaluate(true, by_detector[name], categories, CATEGORIES) for name in names}
                   for by_detector in predicted]
    return EvaluatedDraws(draws, n_sets, true, predicted, evaluations, elapsed)
