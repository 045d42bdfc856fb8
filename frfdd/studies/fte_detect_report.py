"""The detection study's report: Table 3 and its details, confusions, plots, catalogues and JSON.

The computations live in :mod:`frfdd.studies.fte_detect` (:func:`~frfdd.studies.fte_detect.compute_detection`)
and ``frfdd.studies.fte_detectors``; these functions only turn a
:class:`~frfdd.studies.fte_detect.DetectionStudyResult` into files.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

from frfdd.catalogue import build_catalogue
from frfdd.dynamics import ModalDamping
from frfdd.detect.intervals import INTERVAL_METHOD
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings
from frfdd.studies.fte_detect_settings import CATEGORIES, PAPER_TABLE3
from frfdd.studies.fte_detect_catalogue import CALIBRATION_FILE, CATALOGUE_FILE, BuiltCatalogue
from frfdd.studies.fte_realisations import (
    confusion_rows,
    detection_summary,
    draw_rows,
    per_draw_table,
    pooled_confusions,
    realisation_table,
    spread_table,
)
from frfdd.studies.study_report import StudyReport
from frfdd.io.tables import markdown_table, write_table

from frfdd.studies.fte_detect import DetectionSettings, DetectionStudyResult, compute_detection

if TYPE_CHECKING:
    from frfdd.plot.queue import FigureQueue

#: Every test set's label by every detector (draw, configuration, set, true label, detectors' labels).
LABELS_FILE = "test_set_labels.csv"

#: The files of the kept detectors (``frfdd detect --detector FILE``), by sensor set.
DETECTOR_FILES = {"2 driving points": "detector_2dp.npz", "16 FRFs": "detector_16frfs.npz"}

__all__ = ["run_detection_study", "write_detection_report", "detection_study_summary", "write_catalogue"]


def write_catalogue(catalogue: BuiltCatalogue, path: str | Path) -> Path:
    """The HDF5 file of a computed catalogue at ``path``.

    Kept if it is the file the catalogue was built to, copied if it was built to another file,
    else built from its specification (the same numbers: the build is deterministic).
    """
    path = Path(path)
    if catalogue.path is not None and Path(catalogue.path).exists():
        if not (path.exists() and os.path.samefile(catalogue.path, path)):
            shutil.copyfile(catalogue.path, path)
        return path
    if path.exists():
        path.unlink()
    build_catalogue(catalogue.spec, path, progress=None)
    return path


def detection_study_summary(result: DetectionStudyResult, catalogue_file: str | Path) -> dict:
    """What ``detection_summary.json`` holds (see :func:`~frfdd.studies.fte_detect_report.run_detection_study`).

    ``catalogue_file``: the catalogue's HDF5 file (its name and size are reported).
    """
    catalogue_file = Path(catalogue_file)
    settings = result.settings
    table = realisation_table(result.outcome.summary, CATEGORIES, PAPER_TABLE3)
    summary = detection_summary(result.outcome, asdict(settings), settings.sets_per_configuration, table, CATEGORIES,
                                PAPER_TABLE3)
    summary.update({
        "catalogue": {"path": catalogue_file.name, "size_mb": catalogue_file.stat().st_size / 1e6,
                      "cases_per_s": result.trained.catalogue.cases_per_second},
        "calibration_E_L": None if result.calibration_params is None else result.calibration_params.E_L,
        "times_s": dict(result.times_s),
    })
    return summary


def _write_labels(path: Path, tests) -> Path:
    """Every test set's true label and each detector's label, one row per set (draw-major, in the sets' order)."""
    import csv

    names = list(tests.predicted[0])
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["draw", "set", "true", *names])
        for d, draw in enumerate(tests.draws):
            for k, true in enumerate(tests.true):
                writer.writerow([draw.name, k % tests.n_sets, true, *(tests.predicted[d][name][k] for name in names)])
    return path


def write_detection_report(out_dir: str | Path, result: DetectionStudyResult, *,
                           figures: FigureQueue | None = None) -> StudyReport:
    """Write the detection study's outputs for ``result`` into ``out_dir``.

    ``fte_catalogue.h5`` (and ``fte_catalogue_calibration.h5``), ``table3``, ``table3_spread``,
    ``table3_per_realisation``, ``table3_default_draw``, ``confusions``, ``confusions_default_draw``
    (CSV and Markdown each), ``accuracy_by_category.png``, ``confusion_curve_fit_2dp.png``,
    ``truss_<shown>.png``, ``detection_summary.json`` and ``detection_report.md``.
    ``figures``: a :class:`~frfdd.plot.queue.FigureQueue` to record the figures in (the caller
    draws them); ``None``: drawn here, on ``result.settings.n_jobs`` workers, before returning.

    Returns
    -------
    StudyReport
        The summary written to ``detection_summary.json`` and the paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    settings, rig_settings = result.settings, result.rig_settings
    outcome, draws = result.outcome, result.outcome.draws
    evaluations = outcome.evaluations
    n_sets, k = settings.sets_per_configuration, settings.realisations
    paths: list[Path] = [write_catalogue(result.trained.catalogue, out / CATALOGUE_FILE)]
    if result.trained.calibration is not None:
        paths.append(write_catalogue(result.trained.calibration, out / CALIBRATION_FILE))

    table = realisation_table(outcome.summary, CATEGORIES, PAPER_TABLE3)
    title = (f"Table 3 over {k} realisations of the as-built structure ({n_sets} test sets per configuration "
             f"each): % of test sets, mean [95 % interval] and min (error rates: max)")
    paths += write_table(table, out / "table3", title, digits=1)
    paths += write_table(spread_table(outcome.summary, CATEGORIES, PAPER_TABLE3), out / "table3_spread",
                         f"Every figure of Table 3 over {k} realisations, per cent ({INTERVAL_METHOD})", digits=2)
    paths += write_table(per_draw_table(draws, evaluations, CATEGORIES), out / "table3_per_realisation",
                         "Table 3 of each draw: the default draw (a detail, outside the statistics) and each "
                         "realisation", digits=1)
    default_rows = draw_rows(evaluations[0], CATEGORIES, PAPER_TABLE3)
    paths += write_table(default_rows, out / "table3_default_draw",
                         f"Table 3 of the default draw alone (scatter seed {rig_settings.scatter_seed}, re-assembly "
                         f"seed {rig_settings.reassembly_seed}, {n_sets} test sets per configuration)", digits=1)
    paths += write_table(pooled_confusions(evaluations[1:]), out / "confusions",
                         f"Most frequent mistakes per detector over {k} realisations (top 10; count per realisation)")
    paths += write_table(confusion_rows(evaluations[0]), out / "confusions_default_draw",
                         "Most frequent mistakes per detector, default draw (top 10)")
    from frfdd.plot.queue import FigureQueue

    queue = FigureQueue() if figures is None else figures
    paths += _plots(out, result, queue)
    if figures is None:
        queue.draw(settings.n_jobs)
    for sensors, kept in result.trained.kept.items():  # the study's detectors as files, for frfdd detect
        paths.append(kept.save(out / DETECTOR_FILES.get(sensors, f"detector_{sensors.replace(' ', '_')}.npz")))
    paths.append(_write_labels(out / LABELS_FILE, result.tests))

    summary = detection_study_summary(result, paths[0])
    summary_path = out / "detection_summary.json"
    summary_path.write_text(json.dumps(summary, indent=2, default=float))
    times = result.times_s
    n_states = len(result.tests.true) // n_sets
    report_lines = [
        "# FTE truss: damage detection (Table 3)",
        "",
        f"{n_states * n_sets} test sets ({n_sets} per configuration) on each of {k} realisations of the "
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
        f"Times: catalogue {times['catalogue']:.1f} s, training {times['training']:.1f} s, "
        f"test sets {times['tests']:.1f} s.",
    ]
    report_path = out / "detection_report.md"
    report_path.write_text("\n".join(report_lines) + "\n")
    return StudyReport(summary, [*paths, summary_path, report_path])


def _plots(out: Path, result: DetectionStudyResult, figures: FigureQueue) -> list[Path]:
    """Accuracy by category over the realisations, the paper method's pooled confusions, the truss of one set
    (recorded in ``figures``)."""
    from frfdd.plot import plot_accuracy_by_category, plot_confusion, plot_members_3d

    settings, outcome, tests = result.settings, result.outcome, result.tests
    labels = result.trained.labels
    keys = [*CATEGORIES, "overall"]
    accuracy = {name: {c: 100 * f[c].mean for c in keys} for name, f in outcome.summary.items()}
    intervals = {name: {c: (100 * f[c].low, 100 * f[c].high) for c in keys} for name, f in outcome.summary.items()}
    points = {name: {c: [100 * v for v in f[c].values] for c in keys} for name, f in outcome.summary.items()}
    paper = {name: {"overall": v["overall_tests_pct"]} for name, v in PAPER_TABLE3.items()}
    accuracy_path = out / "accuracy_by_category.png"
    figures.add(plot_accuracy_by_category, accuracy, accuracy_path, paper, intervals=intervals, points=points,
                title=f"Detection accuracy over {settings.realisations} realisations "
                      "(bars: mean, whiskers: 95 % interval, dots: realisations, black: the paper)")
    paper_method = "curve-fit, 2 driving points"
    pooled_predicted = [p for by_detector in tests.predicted[1:] for p in by_detector[paper_method]]
    confusion_path = out / "confusion_curve_fit_2dp.png"
    figures.add(plot_confusion, tests.true * (len(tests.predicted) - 1), pooled_predicted, labels, confusion_path,
                title=f"{paper_method}: identified vs true configuration, {settings.realisations} realisations")
    states = fte.damage_states()
    shown = settings.shown_configuration  # a configuration label: checked by DetectionSettings
    best = max(outcome.summary, key=lambda name: outcome.summary[name]["overall"].mean)
    identified = tests.identified(0, labels.index(shown), best)[0]
    model = fte.build(result.params)
    members = {}
    for element in model.elements.values():
        if hasattr(element, "n2"):
            members[element.name] = (model.coords(element.n1), model.coords(element.n2))
    by_label = {s.label: s for s in states}
    truss_path = out / f"truss_{shown}.png"
    figures.add(plot_members_3d, members, list(by_label[shown].members),
                list(by_label[identified].members) if identified in by_label else [], truss_path,
                title=f"{best}: test set 1 of {shown} (default draw) identified as {identified}")
    return [accuracy_path, confusion_path, truss_path]


def run_detection_study(output_dir: str | Path, rig_settings: RigSettings, params: fte.Parameters,
                        damping: ModalDamping, baseline_set, settings: DetectionSettings | None = None,
                        progress: Callable[[str], None] | None = None,
                        calibration_params: fte.Parameters | None = None) -> dict:
    """Build the catalogue of ``params``, test every detector on K realisations of the structure, write Table 3.

    :func:`~frfdd.studies.fte_detect.compute_detection` then :func:`write_detection_report`.  Test sets come from the
    default draw (``rig_settings`` as given) and from ``settings.realisations`` realisations
    (``frfdd.studies.fte_realisations``), each with ``settings.sets_per_configuration`` sets per
    configuration; every figure of Table 3 is reported as mean, min, max and a 95 % interval
    over the realisations (``frfdd.detect.intervals``), the default draw's table beside it as a detail.
    Outputs: ``table3`` (over the realisations), ``table3_spread`` (every figure, numbers),
    ``table3_per_realisation``, ``table3_default_draw``, ``confusions`` (over the realisations,
    with the count in each), ``confusions_default_draw`` (CSV and Markdown each),
    ``accuracy_by_category.png``, ``confusion_curve_fit_2dp.png``, ``truss_<shown>.png``,
    ``detection_report.md`` and ``detection_summary.json``.

    Parameters
    ----------
    output_dir
        Folder for ``fte_catalogue.h5``, ``table3.*``, plots and ``detection_summary.json``
        (the catalogues are built there directly).
    rig_settings
        The virtual test (the same rig as the update's).
    params, damping
        The updated model and its identified damping (catalogue).
    baseline_set
        A measured undamaged set (:class:`~frfdd.measure.MeasuredFRF`) of the default draw, the shift
        method's baseline there (each realisation measures its own).
    settings
        :class:`~frfdd.studies.fte_detect.DetectionSettings`.
    progress
        Called with a short message at each stage.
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
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = compute_detection(rig_settings, params, damping, baseline_set, settings, progress, calibration_params,
                               catalogue_dir=out)
    return write_detection_report(out, result).summary
