"""The truss study's report: spec check, modes, antiresonances, FRF plots, ``summary.json`` and ``report.md``.

The computations live in :mod:`frfdd.studies.fte` (:func:`~frfdd.studies.fte.compute_fte`); these
functions only turn an :class:`~frfdd.studies.fte.FteStudyResult` into rows and files, with the
reports of its update (:func:`~frfdd.studies.fte_update_report.write_update_report`) and detection
(:func:`~frfdd.studies.fte_detect_report.write_detection_report`).  :func:`run_fte_study` does
both; the report imports the compute step, never the other way round.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from frfdd.structures import fte
from frfdd.studies.fte import FteStudyResult, FteStudySettings, compute_fte
from frfdd.studies.fte_detect_report import write_detection_report
from frfdd.studies.fte_update_report import write_update_report
from frfdd.studies.study_report import StudyReport
from frfdd.io.tables import markdown_table, write_table

__all__ = ["SPEC_FREQUENCIES_HZ", "run_fte_study", "write_fte_report", "fte_summary", "spec_rows", "mode_rows",
           "zero_rows"]

#: The first six natural frequencies of the initial model in ``shared/specs/fte-truss.md``, Hz.
SPEC_FREQUENCIES_HZ = (8.031, 8.132, 11.356, 25.757, 25.790, 33.640)

STAGES_RUN = ["spec check", "as-built modes and MAC", "accelerances", "antiresonances", "FRF cost", "virtual test",
              "identification", "antiresonant and frequency-only updates", "catalogue", "test sets", "detection"]


def spec_rows(result: FteStudyResult) -> list[dict]:
    """The initial model's first frequencies against the spec's."""
    return [{"mode": i + 1, "spec_hz": s, "model_hz": float(f), "diff_pct": 100 * (f / s - 1)}
            for i, (s, f) in enumerate(zip(SPEC_FREQUENCIES_HZ, result.initial_modes.freqs))]


def mode_rows(result: FteStudyResult) -> list[dict]:
    """The modes in the band of the initial model and the as-built structure, paired by MAC."""
    a, b, pairing = result.band_initial, result.band_as_built, result.pairing
    return [{"initial_mode": i + 1, "initial_hz": float(a.freqs[i]), "as_built_mode": j + 1,
             "as_built_hz": float(b.freqs[j]), "mac": float(v)} for (i, j), v in zip(pairing.pairs, pairing.mac)]


def zero_rows(result: FteStudyResult) -> list[dict]:
    """The antiresonances of the input-1 column, initial model and as-built structure."""
    rows = []
    for output, (z_init, z_built) in result.zeros.items():
        rows.append({"output": output, "input": fte.INPUTS[0], "kind": z_init.kind,
                     "n_initial": z_init.freqs.size, "n_as_built": z_built.freqs.size,
                     "initial_hz": " ".join(f"{f:.3f}" for f in z_init.freqs),
                     "as_built_hz": " ".join(f"{f:.3f}" for f in z_built.freqs)})
    return rows


def fte_summary(result: FteStudyResult, update: dict, detection: dict) -> dict:
    """What ``summary.json`` holds, with the update's and the detection's summaries (their JSON) inside."""
    spec, zeros = spec_rows(result), zero_rows(result)
    return {
        "stages_run": list(STAGES_RUN),
        "spec_max_abs_diff_pct": max(abs(r["diff_pct"]) for r in spec),
        "n_modes_in_band": {"initial": result.band_initial.n_modes, "as_built": result.band_as_built.n_modes,
                            "paired": len(result.pairing.pairs)},
        "n_antiresonances_input1": {"initial": int(sum(r["n_initial"] for r in zeros)),
                                    "as_built": int(sum(r["n_as_built"] for r in zeros))},
        "frf_cost_initial_vs_noise_free_as_built": {"input1": result.cost_input1, "input2": result.cost_input2},
        "update": update,
        "detection": detection,
        "elapsed_s": result.elapsed_s,
    }


def write_fte_report(out_dir: str | Path, result: FteStudyResult) -> StudyReport:
    """Write the truss study's outputs for ``result`` into ``out_dir``.

    ``spec_check``, ``modes``, ``antiresonances`` (CSV and Markdown each), the driving-point FRF
    plots, everything of :func:`~frfdd.studies.fte_update.write_update_report` and
    :func:`~frfdd.studies.fte_detect.write_detection_report`, ``summary.json`` and ``report.md``.
    The figures of all three are drawn together at the end, on ``result.settings.detection.n_jobs``
    workers (:class:`~frfdd.plot.queue.FigureQueue`).

    Returns
    -------
    StudyReport
        The summary written to ``summary.json`` and the paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rig = result.settings.rig
    spec, modes_table, zeros = spec_rows(result), mode_rows(result), zero_rows(result)
    paths: list[Path] = []
    paths += write_table(spec, out / "spec_check", "Initial model vs fte-truss.md spec check")
    paths += write_table(modes_table, out / "modes", "Modes in the band: initial model vs as-built structure (MAC pairing)")
    paths += write_table(zeros, out / "antiresonances",
                         f"Antiresonances in {rig.fmin:g}–{rig.fmax:g} Hz, input {fte.INPUTS[0]}")
    from frfdd.plot import plot_frf_overlay
    from frfdd.plot.queue import FigureQueue

    figures = FigureQueue()  # every figure of the three reports, drawn at the end on the study's idle workers
    for output, input in fte.DRIVING_POINTS:
        markers = {"as-built antiresonances": result.zeros[output][1].freqs} if input == fte.INPUTS[0] else {}
        path = out / f"frf_{output.replace(':', '')}_{input.replace(':', '')}.png"
        figures.add(plot_frf_overlay, {"as-built (noise-free)": result.H_as_built, "initial model": result.H_initial},
                    output, input, path, markers=markers, title=f"Truss accelerance H({output}, {input})")
        paths.append(path)
    update_report = write_update_report(out, result.update, figures=figures)
    detection_report = write_detection_report(out, result.detection, figures=figures)
    figures.draw(result.settings.detection.n_jobs)
    paths += update_report.paths + detection_report.paths
    update, detection = update_report.summary, detection_report.summary

    summary = fte_summary(result, update, detection)
    summary_path = out / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2, default=float))
    costs = update["costs"]
    cost_rows = [{"model": name, **{k: v for k, v in row.items()}} for name, row in costs.items()]
    report = [
        "# FTE truss study",
        "",
        "Stages run: " + ", ".join(summary["stages_run"]) + ".",
        "",
        "## Spec check (initial model)",
        markdown_table(spec),
        "## Modes in the band (MAC pairing, threshold 0.7)",
        markdown_table(modes_table),
        "## Antiresonances, input 81:ux",
        markdown_table([{k: v for k, v in r.items() if k not in ("initial_hz", "as_built_hz")} for r in zeros]),
        "## FRF log-magnitude cost, initial model vs noise-free as-built structure",
        f"input 1 column (8 FRFs × {rig.n_lines} lines): {result.cost_input1:.2f}; "
        f"input 2 column: {result.cost_input2:.2f}",
        "",
        "## Updating (Tables 1–2; details in update_report.md)",
        f"AR update: {update['ar']['iterations']} iterations, {update['ar']['wall_time_s']:.1f} s; "
        f"non-AR update: {update['non_ar']['iterations']} iterations, {update['non_ar']['wall_time_s']:.1f} s.",
        f"Bounds: AR update — {update['ar']['bound_note']}; non-AR update — {update['non_ar']['bound_note']}.",
        "",
        markdown_table(cost_rows, digits=2),
        f"## Damage detection (Table 3 over {result.settings.detection.realisations} realisations of the as-built "
        "structure; details in detection_report.md)",
        "Each cell: mean [95 % interval] min over the realisations, % of test sets (false alarm and missed "
        "damage: max).",
        "",
        markdown_table(detection["table3"], digits=1),
        "Paper: curve fit 92.6 %, pattern classifier 76.1 % of tests. The default draw alone: "
        + ", ".join(f"{name} {acc['overall']:.1f} %" for name, acc in detection["default_draw"]["accuracy"].items())
        + " of tests (table3_default_draw.md).",
        "",
        f"Run time {result.elapsed_s:.1f} s.",
    ]
    report_path = out / "report.md"
    report_path.write_text("\n".join(report) + "\n")
    return StudyReport(summary, [*paths, summary_path, report_path])


def run_fte_study(output_dir: str | Path, settings: FteStudySettings | None = None,
                  progress: Callable[[str], None] | None = None) -> dict:
    """Run the stages of the truss study built so far and write tables, plots and a report.

    :func:`~frfdd.studies.fte.compute_fte` (the detection's catalogues built in ``output_dir`` directly) then
    :func:`write_fte_report`.

    Parameters
    ----------
    output_dir
        Folder for ``report.md``, ``*.csv``/``*.md`` tables, ``*.png`` plots and ``summary.json``.
    settings
        :class:`~frfdd.studies.fte.FteStudySettings` (defaults from the spec).
    progress
        Called with a short message at each stage.

    Returns
    -------
    dict
        The summary written to ``summary.json``.
    """
    say = progress or (lambda message: None)
    started = time.perf_counter()
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = compute_fte(settings, progress, catalogue_dir=out)
    summary = write_fte_report(out, result).summary
    say(f"done in {time.perf_counter() - started:.1f} s; report in {out / 'report.md'}")
    return summary
