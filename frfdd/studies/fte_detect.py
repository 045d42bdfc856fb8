"""The truss damage-detection study (``shared/specs/fte-study.md`` §3; the paper's Table 3).

Catalogue of the updated model (113 configurations, identified damping) → test sets
from the virtual rig (independent seeds) → detectors on the two driving-point FRFs and
on all 16: the curve-fit matcher (eq 11), the shift method (test minus a measured
undamaged baseline against catalogue minus undamaged model), the pattern classifier (nearest
region, trained on physics variants of the updated model, :mod:`frfdd.structures.fte_training`)
and the same regions with a healthy test first at a stated false-alarm rate
(:class:`~frfdd.detect.HealthyFirstClassifier`) → Table 3, confusions and plots."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from frfdd.catalogue import Catalogue, CatalogueSpec, build_catalogue
from frfdd.detect import (
    CurveFitMatcher,
    HealthyFirstClassifier,
    NearestOnly,
    augment_log_magnitudes,
    evaluate,
    log_magnitude_features,
    pair_indices,
)
from frfdd.detect.intervals import INTERVAL_METHOD
from frfdd.dynamics import ModalDamping
from frfdd.parallel import map_tasks, one_blas_thread
from frfdd.studies.tables import markdown_table, write_table
from frfdd.structures import fte
from frfdd.settings_checks import (
    SettingCheck,
    check_settings,
    increasing_pair,
    integer_at_least,
    number_in,
)
from frfdd.structures.fte_catalogue import FteCatalogue
from frfdd.structures.fte_rig import RigSettings, VirtualRig, damage_labels
from frfdd.structures.fte_training import PhysicsVariability, TrainingGenerator, training_features
from frfdd.studies.fte_realisations import (
    Outcome,
    confusion_rows,
    default_draw,
    detection_summary,
    draw_rows,
    per_draw_table,
    pooled_confusions,
    realisation_draws,
    realisation_table,
    spread_table,
    summarise,
)

__all__ = ["DetectionSettings", "run_detection_study", "PAPER_TABLE3"]

CATEGORIES = ["undamaged", "50%", "100%", "double"]
#: The paper's Table 3 (configurations correct) and its overall % of tests.
PAPER_TABLE3 = {
    "curve-fit, 2 driving points": {"undamaged": "1/1", "50%": "16/32", "100%": "32/32", "double": "48/48",
                                    "overall_tests_pct": 92.6},
    "classifier, 2 driving points": {"undamaged": "1/1", "50%": "2/32", "100%": "31/32", "double": "45/48",
                                     "overall_tests_pct": 76.1},
}
SENSOR_SETS = {"2 driving points": list(fte.DRIVING_POINTS), "16 FRFs": None}


#: The rules of :class:`DetectionSettings` (one per field).
_DETECTION_CHECKS: dict[str, SettingCheck] = {
    "sets_per_configuration": integer_at_least(1),
    "realisations": integer_at_least(1),
    "test_seed": integer_at_least(0),
    "training_seed": integer_at_least(0),
    "training_per_case": integer_at_least(2),  # the classifier's within-case scatter needs two samples
    "n_components": integer_at_least(1),
    "training_modulus_std": number_in(0.0),
    "training": SettingCheck("'physics' (variants of the updated model) or 'frf' (catalogue FRFs stretched, with noise)",
                             lambda v: v in ("physics", "frf")),
    "training_healthy": integer_at_least(2),
    "training_diagonal_std": number_in(0.0, 1.0, upper_open=True),
    "training_joint_std": number_in(0.0, 1.0, upper_open=True),
    "training_base_stiffness": increasing_pair(0.0),
    "training_damping_std": number_in(0.0, 1.0, upper_open=True),
    "false_alarm": number_in(0.0, 1.0, lower_open=True, upper_open=True),
    "n_jobs": integer_at_least(1),
    "configurations_per_task": integer_at_least(1),
    "shown_configuration": damage_labels(single=True),
}


@dataclass(frozen=True)
class DetectionSettings:
    """Settings of the detection study.

    Attributes
    ----------
    sets_per_configuration
        Test sets per configuration in each draw of the as-built structure (the paper: 100 on its
        one structure, 11,300 in all).  The default, 20, spreads the paper's 100 over the five
        realisations to keep the study's time; ``sets_per_configuration=100, realisations=5`` is
        the full protocol of ``shared/specs/fte-study.md`` §3.
    realisations
        K, the independent realisations of the as-built structure (scatter and re-assembly
        seeds derived from the rig's, ``frfdd.studies.fte_realisations.realisation_draws``)
        over which every figure of Table 3 is reported as mean, min and a 95 % interval.  The
        rig's own draw (the *default draw*) is tested too, with as many sets, and reported as a
        detail outside the statistics.
    test_seed, training_seed
        Seeds of the test sets (of the default draw; each realisation derives its own) and of
        the classifier's training variability (independent).
    training
        ``"physics"``: the classifiers learn from variants of the updated model
        (:mod:`frfdd.structures.fte_training`: member, joint, base, modulus, damping and noise
        variability, ranges below); ``"frf"``: from the catalogue's FRFs stretched for
        temperature and given noise (:func:`frfdd.detect.augment_log_magnitudes`).
    training_per_case
        Training samples per damaged configuration.
    training_healthy
        Training samples of the undamaged configuration (the healthy test's threshold is a
        quantile of theirs: at least ``1/false_alarm − 1``).
    n_components
        Dimensions of the classifier's feature space (the paper: 40).
    training_modulus_std
        Relative std of the common modulus factor (temperature and the update's accuracy).
    training_diagonal_std, training_joint_std
        Relative std of each diagonal's stiffness, and of each bay's longerons and level's battens.
    training_base_stiffness
        ``(low, high)`` of the log-uniform base-spring stiffness, N/m (rotational × 1e-3 m²/rad).
    training_damping_std
        Relative std of each modal damping ratio.
    false_alarm
        α of the healthy test of the healthy-first classifiers (healthy training variants called damaged).
    n_jobs
        Worker processes for the test sets.
    configurations_per_task
        Configurations per parallel task.
    shown_configuration
        Configuration whose first test set is drawn on the 3-D truss.

    Raises
    ------
    ModelError
        At construction (also by :meth:`with_values` and ``dataclasses.replace``), for a value
        out of its range: the message names it as ``detection.<name>``, with the value and the range.
    """

    sets_per_configuration: int = 20
    realisations: int = 5
    test_seed: int = 1000
    training_seed: int = 2000
    training_per_case: int = 30
    n_components: int = 120
    training_modulus_std: float = 0.005
    training: str = "physics"
    training_healthy: int = 400
    training_diagonal_std: float = 0.12
    training_joint_std: float = 0.03
    training_base_stiffness: tuple[float, float] = (2e7, 1e9)
    training_damping_std: float = 0.15
    false_alarm: float = 0.01
    n_jobs: int = 2
    configurations_per_task: int = 8
    shown_configuration: str = "D3F1-50"

    def __post_init__(self) -> None:
        check_settings(self, "detection", _DETECTION_CHECKS)

    def with_values(self, **values) -> "DetectionSettings":
        """A copy with some settings replaced (validated like a new instance)."""
        return replace(self, **values)


#: Rigs of the draws a worker measures on (one per draw; dropped all at once past the limit).
_RIGS: dict[str, VirtualRig] = {}
_RIGS_KEPT = 64


def fit_longeron_modulus(first_frequency: float, params: fte.Parameters = fte.INITIAL) -> fte.Parameters:
    """The clamped model with ``E_L`` set so that its first natural frequency equals ``first_frequency`` (Hz).

    The spec's calibration catalogue (fte-study.md §3).
    """
    from scipy.optimize import brentq

    from frfdd.dynamics import modes

    def gap(e_l: float) -> float:
        return modes(fte.build(params.with_values(E_L=e_l)).assemble(), n=1).freqs[0] - first_frequency

    return params.with_values(E_L=brentq(gap, 0.3 * params.E_L, 2.0 * params.E_L, xtol=1e3))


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


def _rig(settings: RigSettings) -> VirtualRig:
    key = repr(settings)
    if key not in _RIGS:
        if len(_RIGS) >= _RIGS_KEPT:
            _RIGS.clear()
        _RIGS[key] = VirtualRig(settings)
    return _RIGS[key]


def _features(data: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for name, pairs in SENSOR_SETS.items():
        out[name] = log_magnitude_features(data, pair_indices(fte.OUTPUTS, fte.INPUTS, pairs))
    return out


def _predict(detectors: dict, baseline: dict[str, np.ndarray], data: np.ndarray) -> dict[str, list[str]]:
    """Every detector's label for each set of ``data`` ``(n_sets, n_freq, n_out, n_in)``.

    ``baseline``: sensor set → the shift method's measured baseline features, one row per set
    (or one row for all).
    """
    features = _features(data)
    out = {}
    for name, (kind, sensors, detector) in detectors.items():
        x = features[sensors]
        if kind == "shift":
            x = x - np.atleast_2d(baseline[sensors])
        out[name] = [str(p) for p in detector.predict(x)]
    return out


def _test_task(rigs: list[RigSettings], seeds: list[int], baselines: list[dict[str, np.ndarray]],
               state_indices: list[int], n_sets: int, detectors: dict) -> list[tuple[int, int, dict[str, list[str]]]]:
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


def run_detection_study(output_dir: str | Path, rig_settings: RigSettings, params: fte.Parameters,
                        damping: ModalDamping, baseline_set, settings: DetectionSettings | None = None,
                        progress: Callable[[str], None] | None = None,
                        calibration_params: fte.Parameters | None = None) -> dict:
    """Build the catalogue of ``params``, test every detector on K realisations of the structure, write Table 3.

    Test sets come from the default draw (``rig_settings`` as given) and from
    ``settings.realisations`` realisations (``frfdd.studies.fte_realisations``), each with
    ``settings.sets_per_configuration`` sets per configuration; every figure of Table 3 is
    reported as mean, min, max and a 95 % interval over the realisations
    (``frfdd.detect.intervals``), the default draw's table beside it as a detail.
    Outputs: ``table3`` (over the realisations), ``table3_spread`` (every figure, numbers),
    ``table3_per_realisation``, ``table3_default_draw``, ``confusions`` (over the realisations,
    with the count in each), ``confusions_default_draw`` (CSV and Markdown each),
    ``accuracy_by_category.png``, ``confusion_curve_fit_2dp.png``, ``truss_<shown>.png``,
    ``detection_report.md`` and ``detection_summary.json``.

    Parameters
    ----------
    output_dir
        Folder for ``fte_catalogue.h5``, ``table3.*``, plots and ``detection_summary.json``.
    rig_settings
        The virtual test (the same rig as the update's).
    params, damping
        The updated model and its identified damping (catalogue).
    baseline_set
        A measured undamaged set (:class:`~frfdd.measure.MeasuredFRF`) of the default draw, the shift
        method's baseline there (each realisation measures its own).
    settings
        :class:`DetectionSettings`.
    calibration_params
        If given, a second catalogue of this model (the spec's calibration: clamped, ``E_L``
        fitted to the first frequency) is matched by the paper's method as a check of the
        virtual test and the matcher.

    Returns
    -------
    dict
        What ``detection_summary.json`` holds: top-level ``accuracy``, ``configurations_correct``
        and ``error_rates_pct`` are means over the realisations (%); ``realisations`` holds their
        seeds, the spread of every figure (``summary_pct``: mean, min, max, low, high, values) and
        each realisation's figures; ``default_draw`` the default draw's.
    """
    settings = settings or DetectionSettings()
    say = progress or (lambda message: None)
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    lines = fte.frequency_lines(rig_settings.n_lines, rig_settings.fmin, rig_settings.fmax)

    say("[detect 1/4] catalogue of the updated model (113 configurations, Woodbury)")
    spec = CatalogueSpec(FteCatalogue(params), lines, list(fte.INPUTS), list(fte.OUTPUTS), damping, name="fte-updated")
    cat_path = out / "fte_catalogue.h5"
    if cat_path.exists():
        cat_path.unlink()  # a study builds its own; resuming is for `frfdd catalogue build`
    report = build_catalogue(spec, cat_path, progress=None)
    catalogue = Catalogue.open(cat_path)
    data = catalogue.load()
    labels = catalogue.labels
    category_of = {c.label: c.category for c in catalogue.cases}
    undamaged = labels.index("undamaged")
    t_catalogue = time.perf_counter() - started

    say(f"[detect 2/4] detectors: curve fit, shift method, pattern classifiers (training: {settings.training})")
    cat_features = _features(data)
    baseline = _features(baseline_set.frf.data)
    baseline = {k: v[0] for k, v in baseline.items()}
    training, y = _training_data(settings, rig_settings, params, damping, lines, data, labels)
    detectors = {}
    for sensors, pairs in SENSOR_SETS.items():
        feats = cat_features[sensors]
        detectors[f"curve-fit, {sensors}"] = ("direct", sensors, CurveFitMatcher(feats, labels))
        detectors[f"shift, {sensors}"] = ("shift", sensors, CurveFitMatcher(feats, labels, reference=feats[undamaged]))
        with one_blas_thread():  # the same fit whatever the threads
            classifier = HealthyFirstClassifier(n_components=settings.n_components, healthy_class="undamaged",
                                                false_alarm=settings.false_alarm).fit(training.pop(sensors), y)
        detectors[f"classifier, {sensors}"] = ("direct", sensors, NearestOnly(classifier))
        detectors[f"healthy-first classifier, {sensors}"] = ("direct", sensors, classifier)
    if calibration_params is not None:
        calibration = CatalogueSpec(FteCatalogue(calibration_params), lines, list(fte.INPUTS), list(fte.OUTPUTS),
                                    damping, name="fte-calibration")
        calibration_path = out / "fte_catalogue_calibration.h5"
        if calibration_path.exists():
            calibration_path.unlink()
        build_catalogue(calibration, calibration_path, progress=None)
        calibration_features = _features(Catalogue.open(calibration_path).load())["2 driving points"]
        detectors["curve-fit, 2 driving points, calibration catalogue"] = (
            "direct", "2 driving points", CurveFitMatcher(calibration_features, labels))
    t_training = time.perf_counter() - started - t_catalogue

    n_sets = settings.sets_per_configuration
    states = fte.damage_states()
    draws = [default_draw(rig_settings, settings.test_seed),
             *realisation_draws(rig_settings, settings.test_seed, settings.realisations)]
    baselines = [baseline]
    with one_blas_thread():  # as in the workers: the same numbers whatever the threads
        for draw in draws[1:]:  # the shift method's baseline: a measured undamaged set of that structure
            measured = VirtualRig(draw.rig).measure(fte.UNDAMAGED, 1, seed=draw.baseline_seed)[0]
            baselines.append({k: v[0] for k, v in _features(measured.frf.data).items()})
    say(f"[detect 3/4] {n_sets} test sets × {len(labels)} configurations × {len(draws)} draws of the as-built "
        f"structure (the default draw and {settings.realisations} realisations) on {settings.n_jobs} worker(s)")
    chunks = [list(range(k, min(k + settings.configurations_per_task, len(states))))
              for k in range(0, len(states), settings.configurations_per_task)]
    args = ([d.rig for d in draws], [d.test_seed for d in draws], baselines)
    results = map_tasks(_test_task, [(*args, chunk, n_sets, detectors) for chunk in chunks], settings.n_jobs,
                        unordered=True)
    predictions: dict[tuple[int, int], dict[str, list[str]]] = {}
    t0 = time.perf_counter()
    for batch in results:
        for d, index, per_detector in batch:
            predictions[(d, index)] = per_detector
        done = len(predictions) // len(draws)
        rate = len(predictions) * n_sets / (time.perf_counter() - t0)
        say(f"  configurations {done}/{len(states)} ({rate:.0f} test sets/s)")
    t_tests = time.perf_counter() - t0

    say("[detect 4/4] Table 3 over the realisations, the default draw, confusions, plots")
    true = [states[i].label for i in range(len(states)) for _ in range(n_sets)]
    predicted = [{name: [p for i in range(len(states)) for p in predictions[(d, i)][name]] for name in detectors}
                 for d in range(len(draws))]
    evaluations = [{name: evaluate(true, by_detector[name], category_of, CATEGORIES) for name in detectors}
                   for by_detector in predicted]
    outcome = Outcome(draws, evaluations, summarise(evaluations[1:]))
    table = realisation_table(outcome.summary, CATEGORIES, PAPER_TABLE3)
    k = settings.realisations
    title = (f"Table 3 over {k} realisations of the as-built structure ({n_sets} test sets per configuration "
             f"each): % of test sets, mean [95 % interval] and min (error rates: max)")
    write_table(table, out / "table3", title, digits=1)
    write_table(spread_table(outcome.summary, CATEGORIES, PAPER_TABLE3), out / "table3_spread",
                f"Every figure of Table 3 over {k} realisations, per cent ({INTERVAL_METHOD})", digits=2)
    write_table(per_draw_table(draws, evaluations, CATEGORIES), out / "table3_per_realisation",
                "Table 3 of each draw: the default draw (a detail, outside the statistics) and each realisation",
                digits=1)
    default_rows = draw_rows(evaluations[0], CATEGORIES, PAPER_TABLE3)
    write_table(default_rows, out / "table3_default_draw",
                f"Table 3 of the default draw alone (scatter seed {rig_settings.scatter_seed}, re-assembly seed "
                f"{rig_settings.reassembly_seed}, {n_sets} test sets per configuration)", digits=1)
    write_table(pooled_confusions(evaluations[1:]), out / "confusions",
                f"Most frequent mistakes per detector over {k} realisations (top 10; count per realisation)")
    write_table(confusion_rows(evaluations[0]), out / "confusions_default_draw",
                "Most frequent mistakes per detector, default draw (top 10)")
    _plots(out, outcome, predicted, true, labels, params, settings, predictions)

    elapsed = time.perf_counter() - started
    summary = detection_summary(outcome, asdict(settings), n_sets, table, CATEGORIES, PAPER_TABLE3)
    summary.update({
        "catalogue": {"path": cat_path.name, "size_mb": cat_path.stat().st_size / 1e6,
                      "cases_per_s": report.cases_per_second},
        "calibration_E_L": None if calibration_params is None else calibration_params.E_L,
        "times_s": {"catalogue": t_catalogue, "training": t_training, "tests": t_tests, "total": elapsed},
    })
    (out / "detection_summary.json").write_text(json.dumps(summary, indent=2, default=float))
    report_lines = [
        "# FTE truss: damage detection (Table 3)",
        "",
        f"{len(states) * n_sets} test sets ({n_sets} per configuration) on each of {k} realisations of the "
        f"as-built structure and on the default draw, {summary['n_test_sets']} in all; classifiers trained on "
        f"{settings.training_per_case} samples per configuration ({settings.training_healthy} undamaged; "
        f"training '{settings.training}', seed {settings.training_seed}); healthy test at α = {settings.false_alarm}.",
        "",
        f"## Over {k} realisations: mean [95 % interval] min (false alarm and missed damage: max), % of test sets",
        "",
        markdown_table(table, digits=1),
        f"Interval: {INTERVAL_METHOD}. Realisations (scatter, re-assembly, test seeds): "
        + "; ".join(f"{d.name} {d.rig.scatter_seed}, {d.rig.reassembly_seed}, {d.test_seed}" for d in draws[1:]) + ".",
        "",
        "Paper (curve fit / classifier, configurations correct): undamaged 1/1 and 1/1, 50 % 16/32 and 2/32, "
        "100 % 32/32 and 31/32, double 48/48 and 45/48; 92.6 % and 76.1 % of tests.",
        "",
        f"## Detail: the default draw alone (scatter seed {rig_settings.scatter_seed}, re-assembly seed "
        f"{rig_settings.reassembly_seed}, test seed {settings.test_seed})",
        "",
        markdown_table(default_rows, digits=1),
        f"Times: catalogue {t_catalogue:.1f} s, training {t_training:.1f} s, test sets {t_tests:.1f} s.",
    ]
    (out / "detection_report.md").write_text("\n".join(report_lines) + "\n")
    return summary


def _plots(out: Path, outcome: Outcome, predicted: list[dict[str, list[str]]], true: list[str], labels: list[str],
           params: fte.Parameters, settings: DetectionSettings, predictions: dict) -> None:
    """Accuracy by category over the realisations, the paper method's pooled confusions, the truss of one set."""
    from frfdd.plot import plot_accuracy_by_category, plot_confusion, plot_members_3d

    keys = [*CATEGORIES, "overall"]
    accuracy = {name: {c: 100 * f[c].mean for c in keys} for name, f in outcome.summary.items()}
    intervals = {name: {c: (100 * f[c].low, 100 * f[c].high) for c in keys} for name, f in outcome.summary.items()}
    points = {name: {c: [100 * v for v in f[c].values] for c in keys} for name, f in outcome.summary.items()}
    paper = {name: {"overall": v["overall_tests_pct"]} for name, v in PAPER_TABLE3.items()}
    plot_accuracy_by_category(accuracy, out / "accuracy_by_category.png", paper, intervals=intervals, points=points,
                              title=f"Detection accuracy over {settings.realisations} realisations "
                                    "(bars: mean, whiskers: 95 % interval, dots: realisations, black: the paper)")
    paper_method = "curve-fit, 2 driving points"
    pooled_predicted = [p for by_detector in predicted[1:] for p in by_detector[paper_method]]
    plot_confusion(true * (len(predicted) - 1), pooled_predicted, labels, out / "confusion_curve_fit_2dp.png",
                   title=f"{paper_method}: identified vs true configuration, {settings.realisations} realisations")
    states = fte.damage_states()
    shown = settings.shown_configuration  # a configuration label: checked by DetectionSettings
    k = labels.index(shown)
    best = max(outcome.summary, key=lambda name: outcome.summary[name]["overall"].mean)
    identified = predictions[(0, k)][best][0]
    model = fte.build(params)
    members = {}
    for eid, element in model.elements.items():
        if hasattr(element, "n2"):
            members[element.name] = (model.coords(element.n1), model.coords(element.n2))
    by_label = {s.label: s for s in states}
    plot_members_3d(members, list(by_label[shown].members), list(by_label[identified].members) if identified in by_label
                    else [], out / f"truss_{shown}.png",
                    title=f"{best}: test set 1 of {shown} (default draw) identified as {identified}")
