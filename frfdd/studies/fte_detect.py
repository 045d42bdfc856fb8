"""The truss damage-detection study (``shared/specs/fte-study.md`` §3; the paper's Table 3).

Catalogue of the updated model (113 configurations, identified damping) → test sets
from the virtual rig (independent seeds) → detectors on the two driving-point FRFs and
on all 16: the curve-fit matcher (eq 11), the shift method (test minus a measured
undamaged baseline against catalogue minus undamaged model), the pattern classifier (nearest
region, trained on physics variants of the updated model, :mod:`frfdd.structures.fte_variants`)
and the same regions with a healthy test first at a stated false-alarm rate
(:class:`~frfdd.detect.HealthyFirstClassifier`) → Table 3, confusions and plots.

The study is a compute step and a report: :func:`compute_detection` returns a
:class:`DetectionStudyResult` and writes nothing;
:func:`~frfdd.studies.fte_detect_report.write_detection_report` writes its tables, plots, catalogues
and ``detection_summary.json``; :func:`~frfdd.studies.fte_detect_report.run_detection_study` does
both.  This module never imports its report.
The compute step is two library calls another study can make on its own:
:func:`train_detectors` and :func:`run_test_sets` (``frfdd.studies.fte_detectors``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from frfdd.moved import moved_names
from frfdd.dynamics import ModalDamping
from frfdd.measure import MeasuredFRF
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings
from frfdd.studies.fte_detect_settings import (  # noqa: F401  (_DETECTION_CHECKS: the settings' rules, also here)
    _DETECTION_CHECKS,
    CATEGORIES,
    PAPER_TABLE3,
    SENSOR_SETS,
    DetectionSettings,
)
from frfdd.studies.fte_detectors import (
    BuiltCatalogue,
    Detector,
    TrainedDetectors,
    build_detection_catalogue,
    sensor_features,
    train_detectors,
)
from frfdd.studies.fte_test_sets import BackgroundSets, EvaluatedDraws, run_test_sets
from frfdd.studies.fte_realisations import Outcome, default_draw, realisation_draws, summarise

__all__ = ["DetectionSettings", "DetectionStudyResult", "study_draws", "compute_detection", "train_detectors", "run_test_sets", "TrainedDetectors",
           "EvaluatedDraws", "Detector", "BuiltCatalogue", "build_detection_catalogue", "sensor_features",
           "fit_longeron_modulus", "CATEGORIES", "PAPER_TABLE3", "SENSOR_SETS"]


def fit_longeron_modulus(first_frequency: float, params: fte.Parameters = fte.INITIAL) -> fte.Parameters:
    """The clamped model with ``E_L`` set so that its first natural frequency equals ``first_frequency`` (Hz).

    The spec's calibration catalogue (fte-study.md §3).
    """
    from scipy.optimize import brentq

    from frfdd.dynamics import modes

    def gap(e_l: float) -> float:
        return modes(fte.build(params.with_values(E_L=e_l)).assemble(), n=1).freqs[0] - first_frequency

    return params.with_values(E_L=brentq(gap, 0.3 * params.E_L, 2.0 * params.E_L, xtol=1e3))


@dataclass(frozen=True, eq=False)
class DetectionStudyResult:
    """Everything the detection study computed, and all its report needs.

    Attributes
    ----------
    settings
        The :class:`DetectionSettings` of the run.
    rig_settings
        The virtual rig of the default draw (the update's).
    params
        The model of the catalogue (the updated one).
    calibration_params
        The calibration catalogue's model, or ``None``.
    trained
        The catalogues and the trained detectors (:func:`train_detectors`).
    tests
        The test sets of every draw through them (:func:`run_test_sets`): the default draw
        first, then the realisations ``R1`` … ``RK``.
    outcome
        The draws' evaluations and the spread of every figure over the realisations (the
        default draw left out of the statistics).
    times_s
        Wall times, s: ``catalogue``, ``training``, ``tests`` and ``total``.
    """

    settings: DetectionSettings
    rig_settings: RigSettings
    params: fte.Parameters
    calibration_params: fte.Parameters | None
    trained: TrainedDetectors
    tests: EvaluatedDraws
    outcome: Outcome
    times_s: dict[str, float]


def study_draws(rig_settings: RigSettings, settings: DetectionSettings) -> list:
    """The study's draws of the as-built structure: the default draw, then ``settings.realisations`` realisations."""
    return [default_draw(rig_settings, settings.test_seed),
            *realisation_draws(rig_settings, settings.test_seed, settings.realisations)]


def compute_detection(rig_settings: RigSettings, params: fte.Parameters, damping: ModalDamping,
                      baseline_set: MeasuredFRF, settings: DetectionSettings | None = None,
                      progress: Callable[[str], None] | None = None,
                      calibration_params: fte.Parameters | None = None, *,
                      catalogue_dir: str | Path | None = None,
                      background: BackgroundSets | None = None) -> DetectionStudyResult:
    """Train every detector on the catalogue of ``params`` and test them on the default draw and K realisations.

    Nothing is written (unless ``catalogue_dir`` is given) and nothing is plotted; the numbers
    are those of :func:`~frfdd.studies.fte_detect_report.run_detection_study` with the same arguments.

    Parameters
    ----------
    rig_settings
        The virtual test (the same rig as the update's); its own draw is the *default draw*.
    params, damping
        The updated model and its identified damping (catalogue).
    baseline_set
        A measured undamaged set (:class:`~frfdd.measure.MeasuredFRF`) of the default draw, the shift
        method's baseline there (each realisation measures its own).
    settings
        :class:`DetectionSettings`.
    progress
        Called with the ``[detect i/4]`` lines and the test sets' rate.
    calibration_params
        If given, a second catalogue of this model (the spec's calibration: clamped, ``E_L``
        fitted to the first frequency) is matched by the paper's method as a check of the
        virtual test and the matcher.
    catalogue_dir
        Folder to build the catalogues in as HDF5 files (see :func:`train_detectors`); ``None``:
        in memory.
    background
        Test sets of :func:`study_draws` being measured ahead
        (:class:`~frfdd.studies.fte_test_sets.BackgroundSets`, started by the caller); the
        numbers are the same with or without.

    Returns
    -------
    DetectionStudyResult
    """
    settings = settings or DetectionSettings()
    say = progress or (lambda message: None)
    started = time.perf_counter()
    trained = train_detectors(settings, rig_settings, params, damping, calibration_params=calibration_params,
                              catalogue_dir=catalogue_dir, progress=say)
    n_sets = settings.sets_per_configuration
    draws = study_draws(rig_settings, settings)
    say(f"[detect 3/4] {n_sets} test sets × {len(trained.labels)} configurations × {len(draws)} draws of the as-built "
        f"structure (the default draw and {settings.realisations} realisations) on {settings.n_jobs} worker(s)")
    tests = run_test_sets(trained, draws, n_sets, baseline_set=baseline_set, n_jobs=settings.n_jobs,
                          configurations_per_task=settings.configurations_per_task, progress=say,
                          background=background)
    say("[detect 4/4] Table 3 over the realisations, the default draw, confusions, plots")
    outcome = Outcome(draws, tests.evaluations, summarise(tests.evaluations[1:]))
    times = {"catalogue": trained.catalogue_s, "training": trained.training_s, "tests": tests.elapsed_s,
             "total": time.perf_counter() - started}
    return DetectionStudyResult(settings, rig_settings, params, calibration_params, trained, tests, outcome, times)


#: Deprecated aliases of names the report module defines.
__getattr__ = moved_names(__name__, ("run_detection_study", "write_detection_report", "detection_study_summary"),
                          "frfdd.studies.fte_detect_report")
