"""Test sets of the as-built truss through trained detectors, and test sets measured ahead in the background.

* :func:`run_test_sets`: test sets of the given draws of the as-built structure
  (:class:`~frfdd.studies.fte_realisations.Draw`, from the virtual rig) through trained
  detectors (:func:`~frfdd.studies.fte_detectors.train_detectors`) → :class:`EvaluatedDraws`
  (every detector's label for every set and its :class:`~frfdd.detect.evaluation.Evaluation`
  on each draw).
* :class:`BackgroundSets`: one worker process measures the sets' features while the caller
  does other work (the study: the update and the training, which the test sets do not depend
  on); :func:`run_test_sets` then measures only the rest.

Every set's seed depends on the draw, the configuration and the set only, and a configuration's
features are the same wherever they are computed (one BLAS thread), so results do not depend
on ``n_jobs``, the chunking, on what was measured ahead, or on which other draws are run in the
same call.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass

import numpy as np

from frfdd.detect import evaluate, pair_indices
from frfdd.detect.classifier import NearestRegionClassifier
from frfdd.detect.evaluation import Evaluation
from frfdd.errors import OptionError
from frfdd.measure import MeasuredFRF
from frfdd.parallel import map_tasks, one_blas_thread, pinned_call, watch_parent
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from frfdd.studies.fte_detect_settings import CATEGORIES, SENSOR_SETS
from frfdd.studies.fte_detectors import Detector, TrainedDetectors, sensor_features
from frfdd.studies.fte_realisations import Draw

__all__ = ["EvaluatedDraws", "BackgroundSets", "run_test_sets", "baseline_features", "measured_features"]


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


def measured_features(rigs: Sequence[RigSettings], seeds: Sequence[int], index: int, n_sets: int
                      ) -> dict[str, np.ndarray]:
    """Features of ``n_sets`` test sets of configuration number ``index`` on every draw, stacked in draw order.

    Sensor set → ``(len(rigs) · n_sets, n_features)`` float64 ``log10|H₁|``; every set's seed
    depends on the draw, the configuration and the set only (wherever this runs).
    """
    state = fte.damage_states()[index]
    parts = []
    for rig_settings, seed in zip(rigs, seeds):
        rig = _rig(rig_settings)
        parts.append(sensor_features(rig.measure_data(state, n_sets, seed=seed)))  # row by row: the same bits
        rig.forget(state)  # each (draw, configuration) is visited once
    return {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}


def _predict(detectors: Mapping[str, Detector], baseline: dict[str, np.ndarray], features: dict[str, np.ndarray]
             ) -> dict[str, list[str]]:
    """Every detector's label for each set of ``features`` (sensor set → rows).

    ``baseline``: sensor set → the shift method's measured baseline features, one row per set
    (or one row for all).
    """
    shared = {id(m): m for d in detectors.values() for m in (d.model, getattr(d.model, "fitted", None),
                                                              getattr(d.model, "classifier", None))
              if isinstance(m, NearestRegionClassifier)}
    with ExitStack() as stack:  # detectors sharing a classifier share its distances of the same features
        for classifier in shared.values():
            stack.enter_context(classifier.reused_distances())
        return {name: detector.predict(features, baseline) for name, detector in detectors.items()}


def _test_task(rigs: list[RigSettings], seeds: list[int], baselines: list[dict[str, np.ndarray]],
               state_indices: list[int], n_sets: int, detectors: Mapping[str, Detector],
               premeasured: Mapping[int, dict[str, np.ndarray]] | None = None
               ) -> list[tuple[int, int, dict[str, list[str]]]]:
    """Test sets of some configurations on every draw: ``(draw, configuration, predictions)``.

    Configuration by configuration, so that its model is built once for all draws
    (:class:`~frfdd.structures.fte_rig.VirtualRig` shares it); the features of a configuration
    in ``premeasured`` (:func:`measured_features`, e.g. from :class:`BackgroundSets`) are used
    as they are.
    """
    results = []
    for index in state_indices:
        features = (premeasured or {}).get(index)
        if features is None:
            features = measured_features(rigs, seeds, index, n_sets)
        # one prediction per detector for the sets of all draws (each set against its draw's baseline)
        per_set = {k: np.repeat(np.stack([np.asarray(b[k]) for b in baselines]), n_sets, axis=0) for k in baselines[0]}
        predicted = _predict(detectors, per_set, features)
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
                  progress: Callable[[str], None] | None = None,
                  background: "BackgroundSets | None" = None) -> EvaluatedDraws:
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
    background
        A :class:`BackgroundSets` of the same draws and ``n_sets``, started before this call: it is
        stopped, and the configurations it measured are not measured again (the same numbers).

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
    if background is not None and (background.n_sets != n_sets or [_draw_key(d) for d in background.draws]
                                   != [_draw_key(d) for d in draws]):
        raise OptionError("background: its draws and n_sets must be those of this call (it measured other sets)")
    states = fte.damage_states()
    baselines = baseline_features(draws, baseline_set)
    premeasured = {} if background is None else background.stop()
    if premeasured:
        say(f"  {len(premeasured)}/{len(states)} configurations measured in the background meanwhile")
    todo = [i for i in range(len(states)) if i not in premeasured]
    chunks = [todo[k:k + configurations_per_task] for k in range(0, len(todo), configurations_per_task)]
    ahead = sorted(premeasured)
    args = ([d.rig for d in draws], [d.test_seed for d in draws], baselines)
    tasks = [(*args, chunk, n_sets, trained.detectors) for chunk in chunks]
    tasks += [(*args, ahead[k:k + 2 * configurations_per_task], n_sets, trained.detectors,
               {i: premeasured[i] for i in ahead[k:k + 2 * configurations_per_task]})
              for k in range(0, len(ahead), 2 * configurations_per_task)]  # prediction only
    results = map_tasks(_test_task, tasks, n_jobs, unordered=True)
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


def _draw_key(draw: Draw) -> tuple:
    return (repr(draw.rig), draw.test_seed)


class BackgroundSets:
    """Test sets measured ahead by one worker process, configuration by configuration, while the caller works on.

    The test sets do not depend on the model or the detectors, so the study starts measuring
    them before its update and training; :func:`run_test_sets` (``background=``) stops the
    worker and measures only the configurations it has not reached.  The features are held
    in this process, at most ``budget_mb`` of them: the worker stops at the budget (the full
    protocol's 600 sets per configuration fill it sooner) and the rest is measured as usual.

    Parameters
    ----------
    draws
        The draws :func:`run_test_sets` will be given, in the same order.
    n_sets
        Test sets per configuration in each draw, ≥ 1.
    budget_mb
        Most features (float64) held, MB (> 0).
    enabled
        ``False``: start nothing (an empty :meth:`stop`; for a caller with one worker).

    Raises
    ------
    OptionError
        For no draws, ``n_sets`` < 1 or a budget that is not a positive number (before any process starts).

    Notes
    -----
    The worker is a process of its own (loky), not of the pool :func:`~frfdd.parallel.map_tasks`
    uses: joblib's shared executor may not be used from two threads at once.  It pins BLAS to one
    thread and ends with this process (:func:`~frfdd.parallel.watch_parent`).
    """

    def __init__(self, draws: Sequence[Draw], n_sets: int, *, budget_mb: float = 512.0, enabled: bool = True):
        self.draws = list(draws)
        if not self.draws:
            raise OptionError("draws: give at least one draw of the as-built structure")
        if isinstance(n_sets, bool) or not isinstance(n_sets, (int, np.integer)) or n_sets < 1:
            raise OptionError(f"n_sets = {n_sets!r}: must be an integer >= 1")
        if isinstance(budget_mb, bool) or not isinstance(budget_mb, (int, float)) or not 0 < budget_mb < np.inf:
            raise OptionError(f"budget_mb = {budget_mb!r}: must be a positive number of megabytes")
        self.n_sets = int(n_sets)
        n_lines = self.draws[0].rig.n_lines
        per_configuration = 8 * n_lines * self.n_sets * len(self.draws) * sum(  # float64 features of every sensor set
            len(pair_indices(fte.OUTPUTS, fte.INPUTS, pairs)) for pairs in SENSOR_SETS.values())
        self.limit = min(len(fte.damage_states()), int(budget_mb * 2**20 // per_configuration)) if enabled else 0
        self._done: dict[int, dict[str, np.ndarray]] = {}
        self._error: BaseException | None = None
        self._stop = threading.Event()
        self._executor = self._thread = None
        if not self.limit:
            return
        from joblib.externals.loky import ProcessPoolExecutor

        self._executor = ProcessPoolExecutor(max_workers=1, initializer=watch_parent, initargs=(os.getpid(),))
        self._thread = threading.Thread(target=self._run, name="frfdd-background-sets", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        rigs, seeds = [d.rig for d in self.draws], [d.test_seed for d in self.draws]
        try:
            for index in range(self.limit):
                if self._stop.is_set():
                    return
                self._done[index] = self._executor.submit(  # one BLAS thread, as on the pool's workers: the same bits
                    pinned_call, measured_features, (rigs, seeds, index, self.n_sets)).result()
        except BaseException as error:  # raised again by stop()
            self._error = error

    @property
    def measured(self) -> int:
        """Configurations measured so far."""
        return len(self._done)

    def stop(self) -> dict[int, dict[str, np.ndarray]]:
        """Stop after the configuration in hand; configuration index → its features (:func:`measured_features`)."""
        self.close()
        if self._error is not None:
            raise self._error
        return dict(self._done)

    def close(self) -> None:
        """Stop the worker after the configuration in hand (idempotent; what was measured is kept)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._executor.shutdown(wait=True)
            self._thread = self._executor = None

    def __enter__(self) -> "BackgroundSets":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
