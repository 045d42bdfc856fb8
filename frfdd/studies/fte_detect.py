"""The truss damage-detection study (``shared/specs/fte-study.md`` §3; the paper's Table 3).

Catalogue of the updated model (113 configurations, identified damping) → test sets
from the virtual rig (independent seeds) → detectors on the two driving-point FRFs and
on all 16: the curve-fit matcher (eq 11), the shift method (test minus a measured
undamaged baseline against catalogue minus undamaged model), and the pattern classifier
(trained on the catalogue with applied variability) → Table 3, confusions and plots.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from frfdd.catalogue import Catalogue, CatalogueSpec, FteCatalogue, build_catalogue
from frfdd.detect import (
    CurveFitMatcher,
    NearestRegionClassifier,
    augment_log_magnitudes,
    evaluate,
    log_magnitude_features,
    pair_indices,
)
from frfdd.dynamics import ModalDamping
from frfdd.studies.tables import markdown_table, write_table
from frfdd.structures import fte
from frfdd.settings_checks import (
    SettingCheck,
    check_settings,
    integer_at_least,
    number_in,
)
from frfdd.structures.fte_rig import RigSettings, VirtualRig, damage_labels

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
    "test_seed": integer_at_least(0),
    "training_seed": integer_at_least(0),
    "training_per_case": integer_at_least(2),  # the classifier's within-case scatter needs two samples
    "n_components": integer_at_least(1),
    "training_modulus_std": number_in(0.0),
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
        Test sets per configuration (the paper: 100, so 11,300 in all).
    test_seed, training_seed
        Seeds of the test sets and of the classifier's training variability (independent).
    training_per_case
        Augmented training samples per catalogue case.
    n_components
        Dimensions of the classifier's feature space (the paper: 40).
    training_modulus_std
        Temperature-like modulus variability of the training data.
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

    sets_per_configuration: int = 100
    test_seed: int = 1000
    training_seed: int = 2000
    training_per_case: int = 30
    n_components: int = 40
    training_modulus_std: float = 0.002
    n_jobs: int = 2
    configurations_per_task: int = 8
    shown_configuration: str = "D3F1-50"

    def __post_init__(self) -> None:
        check_settings(self, "detection", _DETECTION_CHECKS)

    def with_values(self, **values) -> "DetectionSettings":
        """A copy with some settings replaced (validated like a new instance)."""
        return replace(self, **values)


_RIGS: dict[str, VirtualRig] = {}


def fit_longeron_modulus(first_frequency: float, params: fte.Parameters = fte.INITIAL) -> fte.Parameters:
    """The clamped model with ``E_L`` set so that its first natural frequency equals ``first_frequency`` (Hz).

    The spec's calibration catalogue (fte-study.md §3).
    """
    from scipy.optimize import brentq

    from frfdd.dynamics import modes

    def gap(e_l: float) -> float:
        return modes(fte.build(params.with_values(E_L=e_l)).assemble(), n=1).freqs[0] - first_frequency

    return params.with_values(E_L=brentq(gap, 0.3 * params.E_L, 2.0 * params.E_L, xtol=1e3))


def _rig(settings: RigSettings) -> VirtualRig:
    key = repr(settings)
    if key not in _RIGS:
        _RIGS.clear()
        _RIGS[key] = VirtualRig(settings)
    return _RIGS[key]


def _features(data: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for name, pairs in SENSOR_SETS.items():
        out[name] = log_magnitude_features(data, pair_indices(fte.OUTPUTS, fte.INPUTS, pairs))
    return out


def _predict(detectors: dict, baseline: dict[str, np.ndarray], data: np.ndarray) -> dict[str, list[str]]:
    features = _features(data)
    out = {}
    for name, (kind, sensors, detector) in detectors.items():
        x = features[sensors]
        if kind == "shift":
            x = x - baseline[sensors][None, :]
        out[name] = [str(p) for p in detector.predict(x)]
    return out


def _test_task(rig_settings: RigSettings, state_indices: list[int], n_sets: int, seed: int, detectors: dict,
               baseline: dict[str, np.ndarray]) -> list[tuple[int, dict[str, list[str]]]]:
    from threadpoolctl import threadpool_limits

    states = fte.damage_states()
    with threadpool_limits(limits=1):
        rig = _rig(rig_settings)
        results = []
        for index in state_indices:
            sets = rig.measure(states[index], n_sets, seed=seed)
            data = np.stack([s.frf.data for s in sets])
            results.append((index, _predict(detectors, baseline, data)))
        return results


def run_detection_study(output_dir: str | Path, rig_settings: RigSettings, params: fte.Parameters,
                        damping: ModalDamping, baseline_set, settings: DetectionSettings | None = None,
                        progress: Callable[[str], None] | None = None,
                        calibration_params: fte.Parameters | None = None) -> dict:
    """Build the catalogue of ``params``, test every detector on virtual test sets, write Table 3.

    Parameters
    ----------
    output_dir
        Folder for ``fte_catalogue.h5``, ``table3.*``, plots and ``detection_summary.json``.
    rig_settings
        The virtual test (the same rig as the update's).
    params, damping
        The updated model and its identified damping (catalogue).
    baseline_set
        A measured undamaged set (:class:`~frfdd.measure.MeasuredFRF`), the shift method's baseline.
    settings
        :class:`DetectionSettings`.
    calibration_params
        If given, a second catalogue of this model (the spec's calibration: clamped, ``E_L``
        fitted to the first frequency) is matched by the paper's method as a check of the
        virtual test and the matcher.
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

    say("[detect 2/4] detectors: curve fit, shift method, pattern classifier (training on augmented catalogue)")
    cat_features = _features(data)
    baseline = _features(baseline_set.frf.data)
    baseline = {k: v[0] for k, v in baseline.items()}
    augmented = augment_log_magnitudes(data, lines, settings.training_per_case,
                                       np.random.default_rng(settings.training_seed),
                                       modulus_std=settings.training_modulus_std, noise=rig_settings.noise,
                                       n_avg=rig_settings.n_avg, undamaged_index=undamaged)
    detectors = {}
    for sensors, pairs in SENSOR_SETS.items():
        idx = pair_indices(fte.OUTPUTS, fte.INPUTS, pairs)
        feats = cat_features[sensors]
        detectors[f"curve-fit, {sensors}"] = ("direct", sensors, CurveFitMatcher(feats, labels))
        detectors[f"shift, {sensors}"] = ("shift", sensors, CurveFitMatcher(feats, labels, reference=feats[undamaged]))
        o, i = np.array([p[0] for p in idx]), np.array([p[1] for p in idx])
        train = augmented[:, :, :, o, i].transpose(0, 1, 3, 2).reshape(len(labels) * settings.training_per_case, -1)
        y = np.repeat(np.array(labels, dtype=object), settings.training_per_case)
        classifier = NearestRegionClassifier(n_components=settings.n_components).fit(train, y)
        detectors[f"classifier, {sensors}"] = ("direct", sensors, classifier)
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
    say(f"[detect 3/4] {n_sets} test sets × {len(labels)} configurations on {settings.n_jobs} worker(s)")
    states = fte.damage_states()
    chunks = [list(range(k, min(k + settings.configurations_per_task, len(states))))
              for k in range(0, len(states), settings.configurations_per_task)]
    args = (n_sets, settings.test_seed, detectors, baseline)
    predictions: dict[int, dict[str, list[str]]] = {}
    if settings.n_jobs == 1:
        results = (_test_task(rig_settings, chunk, *args) for chunk in chunks)
    else:
        from joblib import Parallel, delayed

        results = Parallel(n_jobs=settings.n_jobs, return_as="generator_unordered")(
            delayed(_test_task)(rig_settings, chunk, *args) for chunk in chunks)
    t0 = time.perf_counter()
    for batch in results:
        for index, per_detector in batch:
            predictions[index] = per_detector
        done = len(predictions)
        rate = done * n_sets / (time.perf_counter() - t0)
        say(f"  configurations {done}/{len(states)} ({rate:.0f} test sets/s)")
    t_tests = time.perf_counter() - t0

    say("[detect 4/4] Table 3, confusions, plots")
    true = [states[i].label for i in range(len(states)) for _ in range(n_sets)]
    evaluations = {}
    predicted_all = {}
    for name in detectors:
        predicted = [p for i in range(len(states)) for p in predictions[i][name]]
        predicted_all[name] = predicted
        evaluations[name] = evaluate(true, predicted, category_of, CATEGORIES)
    table = []
    for name, e in evaluations.items():
        row = {"detector": name}
        for c in CATEGORIES:
            row[f"{c} tests %"] = 100 * e.category_accuracy(c)
            row[f"{c} configs"] = f"{e.configs_correct[c]}/{e.configs_total[c]}"
        row["overall tests %"] = 100 * e.accuracy
        row["false alarm %"] = 100 * e.false_alarm_rate
        row["missed damage %"] = 100 * e.missed_damage_rate
        row["paper overall %"] = PAPER_TABLE3.get(name, {}).get("overall_tests_pct", "")
        row["paper configs (u/50/100/double)"] = " ".join(PAPER_TABLE3[name][c] for c in CATEGORIES) \
            if name in PAPER_TABLE3 else ""
        table.append(row)
    write_table(table, out / "table3", f"Table 3: detection accuracy, {n_sets} test sets per configuration", digits=1)
    confusion_rows = []
    for name, e in evaluations.items():
        for t, p, n in e.confusions[:10]:
            confusion_rows.append({"detector": name, "true": t, "identified": p, "count": n})
    write_table(confusion_rows, out / "confusions", "Most frequent mistakes per detector (top 10)")

    from frfdd.plot import plot_accuracy_by_category, plot_confusion, plot_members_3d

    accuracy = {name: {**{c: 100 * e.category_accuracy(c) for c in CATEGORIES}, "overall": 100 * e.accuracy}
                for name, e in evaluations.items()}
    paper = {name: {"overall": v["overall_tests_pct"]} for name, v in PAPER_TABLE3.items()}
    plot_accuracy_by_category(accuracy, out / "accuracy_by_category.png", paper)
    paper_method = "curve-fit, 2 driving points"
    plot_confusion(true, predicted_all[paper_method], labels, out / "confusion_curve_fit_2dp.png",
                   title=f"{paper_method}: identified vs true configuration")
    shown = settings.shown_configuration  # a configuration label: checked by DetectionSettings
    k = labels.index(shown)
    best = max(evaluations, key=lambda name: evaluations[name].accuracy)
    identified = predictions[k][best][0]
    model = fte.build(params)
    members = {}
    for eid, element in model.elements.items():
        if hasattr(element, "n2"):
            members[element.name] = (model.coords(element.n1), model.coords(element.n2))
    by_label = {s.label: s for s in states}
    plot_members_3d(members, list(by_label[shown].members), list(by_label[identified].members) if identified in by_label
                    else [], out / f"truss_{shown}.png",
                    title=f"{best}: test set 1 of {shown} identified as {identified}")

    elapsed = time.perf_counter() - started
    summary = {
        "settings": asdict(settings), "n_test_sets": len(true), "catalogue": {
            "path": cat_path.name, "size_mb": cat_path.stat().st_size / 1e6, "cases_per_s": report.cases_per_second},
        "accuracy": accuracy,
        "configurations_correct": {name: {c: f"{e.configs_correct[c]}/{e.configs_total[c]}" for c in CATEGORIES}
                                   for name, e in evaluations.items()},
        "error_rates_pct": {name: {"false_alarm": 100 * e.false_alarm_rate, "missed_damage": 100 * e.missed_damage_rate}
                            for name, e in evaluations.items()},
        "paper": PAPER_TABLE3,
        "calibration_E_L": None if calibration_params is None else calibration_params.E_L,
        "times_s": {"catalogue": t_catalogue, "training": t_training, "tests": t_tests, "total": elapsed},
    }
    (out / "detection_summary.json").write_text(json.dumps(summary, indent=2, default=float))
    report_lines = [
        "# FTE truss: damage detection (Table 3)",
        "",
        f"{len(true)} test sets ({n_sets} per configuration, seed {settings.test_seed}); classifier trained on "
        f"{settings.training_per_case} augmented samples per case (seed {settings.training_seed}).",
        "",
        markdown_table(table, digits=1),
        "Paper (curve fit / classifier, configurations correct): undamaged 1/1 and 1/1, 50 % 16/32 and 2/32, "
        "100 % 32/32 and 31/32, double 48/48 and 45/48; 92.6 % and 76.1 % of tests.",
        "",
        f"Times: catalogue {t_catalogue:.1f} s, training {t_training:.1f} s, test sets {t_tests:.1f} s.",
    ]
    (out / "detection_report.md").write_text("\n".join(report_lines) + "\n")
    return summary
