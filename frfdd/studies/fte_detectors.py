"""The truss detectors as library pieces: train them, then run test sets of any draws through them.

Two calls make the detection study's numbers (:mod:`frfdd.studies.fte_detect` strings them
together and adds the tables), and other studies can make their own from them:

* :func:`train_detectors`: the catalogue of an (updated) model (113 configurations, Woodbury),
  then the curve-fit matcher (eq 11), the shift method, the pattern classifier and the
  healthy-first classifier on each sensor set of
  ``SENSOR_SETS`` (``frfdd.studies.fte_detect_settings``), and optionally the curve-fit
  matcher on a calibration catalogue → :class:`TrainedDetectors`;
* :func:`~frfdd.studies.fte_test_sets.run_test_sets` (:mod:`frfdd.studies.fte_test_sets`): test
  sets of the given draws of the as-built structure (:class:`~frfdd.studies.fte_realisations.Draw`,
  from the virtual rig) through trained detectors →
  :class:`~frfdd.studies.fte_test_sets.EvaluatedDraws`.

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
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frfdd.catalogue import CatalogueSpec
from frfdd.detect import (
    CurveFitMatcher,
    NearestOnly,
    augment_log_magnitudes,
    log_magnitude_features,
    pair_indices,
)
from frfdd.detect.baseline import BaselineCheckedClassifier
from frfdd.detect.recipe import fit_detector
from frfdd.dynamics import ModalDamping
from frfdd.errors import OptionError
from frfdd.parallel import one_blas_thread
from frfdd.variants import VariantEngine, remeasured_differences, variant_features
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import FteCatalogue, case_of
from frfdd.structures.fte_rig import RigSettings
from frfdd.structures.fte_variants import truss_engine, truss_variability
from frfdd.studies.fte_detect_catalogue import (
    CALIBRATION_FILE,
    CATALOGUE_FILE,
    BuiltCatalogue,
    build_detection_catalogue,
)
from frfdd.studies.fte_detect_settings import SENSOR_SETS, DetectionSettings

__all__ = ["BuiltCatalogue", "Detector", "TrainedDetectors", "CATALOGUE_FILE", "CALIBRATION_FILE",
           "build_detection_catalogue", "sensor_features", "train_detectors", "training_engine"]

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
        Sensor set → the detector a user keeps (:class:`~frfdd.detect.TrainedDetector`: the healthy-first
        classifier, its change test and novelty threshold; ``save``/``load``, ``frfdd detect --detector
        [--baseline]``), the one the table's classifiers on that sensor set are.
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


def training_engine(settings: DetectionSettings, rig: RigSettings, params: fte.Parameters, damping: ModalDamping,
                    lines: np.ndarray) -> VariantEngine:
    """The variant engine of the detectors' training: the (updated) truss with the settings' nuisance ranges."""
    variability = truss_variability(settings.training_diagonal_std, settings.training_joint_std,
                                    settings.training_base_stiffness, modulus_std=settings.training_modulus_std,
                                    damping_std=settings.training_damping_std, noise=rig.noise, n_avg=rig.n_avg)
    return truss_engine(params, damping, lines, variability)


def _training_data(settings: DetectionSettings, rig: RigSettings, params: fte.Parameters, damping: ModalDamping,
                   lines: np.ndarray, data: np.ndarray, labels: list[str]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The classifiers' training features (sensor set → rows, float32) and labels, case-major."""
    states = fte.damage_states()
    counts = [settings.training_healthy if s.label == "undamaged" else settings.training_per_case for s in states]
    y = np.repeat(np.array([s.label for s in states], dtype=object), counts)
    pairs = {name: pair_indices(fte.OUTPUTS, fte.INPUTS, p) for name, p in SENSOR_SETS.items()}
    if settings.training == "physics":
        engine = training_engine(settings, rig, params, damping, lines)
        features = variant_features(engine, [case_of(s) for s in states], counts, settings.training_seed, pairs,
                                    n_jobs=settings.n_jobs, cases_per_task=settings.configurations_per_task)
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
    engine = training_engine(settings, rig, params, damping, lines)
    pairs = {name: pair_indices(fte.OUTPUTS, fte.INPUTS, p) for name, p in SENSOR_SETS.items()}
    with one_blas_thread():
        return remeasured_differences(engine, settings.baseline_pairs, settings.training_seed, pairs,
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
        pairs = pair_indices(fte.OUTPUTS, fte.INPUTS, SENSOR_SETS[sensors])
        kept[sensors] = fit_detector(training.pop(sensors), y, differences[sensors], freqs=lines, outputs=fte.OUTPUTS,
                                     inputs=fte.INPUTS, pairs=[(fte.OUTPUTS[o], fte.INPUTS[i]) for o, i in pairs],
                                     categories=catalogue.categories, n_components=settings.n_components,
                                     false_alarm=settings.false_alarm,
                                     training={"training": settings.training, "seed": settings.training_seed})
        classifier, change = kept[sensors].classifier, kept[sensors].change_test
        detectors[f"classifier, {sensors}"] = Detector("direct", sensors, NearestOnly(classifier))
        detectors[f"healthy-first classifier, {sensors}"] = Detector("direct", sensors, classifier)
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
