"""The updating study's report: Tables 1–2, identification and pairing tables, plots and JSON.

The computations live in :mod:`frfdd.studies.fte_update` (:func:`~frfdd.studies.fte_update.compute_update`);
these functions only turn an :class:`~frfdd.studies.fte_update.UpdateStudyResult` into rows and files.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from frfdd.structures import fte
from frfdd.studies.study_report import StudyReport
from frfdd.io.tables import markdown_table, write_table
from frfdd.updating import UpdateResult

from frfdd.studies.fte_update import UpdateOutcome, UpdateStudyResult, UpdateStudySettings, compute_update

if TYPE_CHECKING:
    from frfdd.plot.queue import FigureQueue

__all__ = ["PAPER_COSTS", "run_update_study", "write_update_report", "update_summary", "cost_rows",
           "parameter_rows"]

#: The paper's Table 2 (eq 10 on the input-1 column of its measured FRFs).
PAPER_COSTS = {"initial": 76.17, "non-AR": 13.59, "AR": 7.03}


def cost_rows(result: UpdateStudyResult) -> list[dict]:
    """Table 2: one row per model, eq 10 on each column, the paper's cost beside it."""
    return [{"model": name, **costs, "paper_input1": PAPER_COSTS[name]} for name, costs in result.costs.items()]


def parameter_rows(result: UpdateStudyResult) -> list[dict]:
    """Table 1: the update parameters, initial, both updates, the AR posterior std and the rig's nominal values."""
    ar, nar = result.ar, result.non_ar
    units = {p.name: p.unit for p in result.parameters}
    return [{"parameter": name, "unit": units[name], "initial": getattr(fte.INITIAL, name),
             "non_AR": nar.values[name], "AR": ar.values[name], "AR_posterior_std": ar.std[name],
             "as_built_nominal": getattr(result.settings.rig.as_built, name), "at_bound": _bound_flags(name, ar, nar)}
            for name in fte.UPDATE_PARAMETERS]


def update_summary(result: UpdateStudyResult) -> dict:
    """What ``update_summary.json`` holds: settings, counts, both updates, the costs and the paper's."""
    settings = result.settings
    return {
        "settings": {"rig": settings.rig.as_dict(), "seed": settings.seed, "natural_std": settings.natural_std,
                     "antiresonance_std": settings.antiresonance_std,
                     "frequency_only_weight": settings.frequency_only_weight, "held_out": list(settings.held_out)},
        "measured_seed": result.measured.meta["seed"],
        "n_identified_modes": len(result.identified), "n_antiresonance_targets": len(result.zeros),
        "first_identified_hz": result.first_identified_hz,
        "n_minima_found": len(result.all_zeros),
        "ar": _result_summary(result.ar), "non_ar": _result_summary(result.non_ar),
        "costs": {row["model"]: {k: v for k, v in row.items() if k != "model"} for row in cost_rows(result)},
        "paper_costs": PAPER_COSTS, "elapsed_s": result.elapsed_s,
    }


def write_update_report(out_dir: str | Path, result: UpdateStudyResult, *,
                        figures: FigureQueue | None = None) -> StudyReport:
    """Write the updating study's outputs for ``result`` into ``out_dir``.

    ``identified_modes``, ``identified_antiresonances``, ``table2_frf_cost``, ``table1_parameters``,
    ``pairs_ar``, ``pairs_non_ar`` (CSV and Markdown each), ``update_frf_41ux.png``,
    ``update_frf_81ux.png``, ``update_summary.json`` and ``update_report.md``.
    ``figures``: a :class:`~frfdd.plot.queue.FigureQueue` to record the figures in (the caller
    draws them); ``None``: drawn here before returning.

    Returns
    -------
    StudyReport
        The summary written to ``update_summary.json`` and the paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rig_settings, ar, nar = result.settings.rig, result.ar, result.non_ar
    identified, zeros, all_zeros = result.identified, result.zeros, result.all_zeros
    paths: list[Path] = []
    paths += write_table([{"mode": i + 1, "freq_hz": m.freq, "freq_std_hz": m.freq_std, "zeta_pct": 100 * m.zeta,
                           "zeta_std_pct": 100 * m.zeta_std, "fit_error": m.fit_error}
                          for i, m in enumerate(identified)],
                         out / "identified_modes", "Identified modes (undamaged set)")
    paths += write_table([{"output": z.output, "input": z.input, "freq_hz": z.freq, "freq_std_hz": z.freq_std,
                           "depth_decades": z.depth, "coherence": z.coherence, "quality": z.quality}
                          for z in all_zeros],
                         out / "identified_antiresonances",
                         "Minima of |H|, input 1 column (good ones are update targets)")
    costs = cost_rows(result)
    paths += write_table(costs, out / "table2_frf_cost", "Table 2: FRF log-magnitude cost (eq 10); lower is better")
    table1 = parameter_rows(result)
    paths += write_table(table1, out / "table1_parameters",
                         "Table 1: update parameters (the as-built values are nominal: the rig adds model-form error)")
    paths += write_table(ar.pair_table(), out / "pairs_ar", "Antiresonant update: paired targets at the final iterate")
    paths += write_table(nar.pair_table(), out / "pairs_non_ar",
                         "Frequency-only update: paired targets at the final iterate")

    from frfdd.plot import plot_frf_overlay
    from frfdd.plot.queue import FigureQueue

    queue = FigureQueue() if figures is None else figures
    curves = {"measured": result.measured.frf, **{f"{k} model": v for k, v in result.model_frfs.items()}}
    for output in ("41:ux", "81:ux"):
        path = out / f"update_frf_{output.replace(':', '')}.png"
        queue.add(plot_frf_overlay, curves, output, fte.INPUTS[0], path,
                  title=f"Measured vs models, H({output}, {fte.INPUTS[0]})")
        paths.append(path)
    if figures is None:
        queue.draw()

    summary = update_summary(result)
    summary_path = out / "update_summary.json"
    summary_path.write_text(json.dumps(summary, indent=2, default=float))
    report = [
        "# FTE truss: antiresonant vs frequency-only update",
        "",
        f"Measured set seed {result.measured.meta['seed']}, noise ε = {rig_settings.noise:g}; "
        f"{len(identified)} modes and {len(zeros)} antiresonances identified "
        f"({len(all_zeros)} minima found, the rest flagged poor).",
        "",
        "## Table 1 — parameters",
        markdown_table(table1, digits=5),
        f"AR update: {ar.summary()}.  Non-AR update: {nar.summary()}.",
        "",
        f"Bounds (0.05–3 × initial): AR update — {ar.bound_note()}; non-AR update — {nar.bound_note()}.",
        "",
        "## Table 2 — FRF cost (eq 10)",
        markdown_table(costs, digits=2),
        "The input-2 column and the damaged configurations were not used in either update.",
        "",
        "The paper's costs come from its measured FRFs (its noise floor, damping and lines), these from the "
        "virtual rig's, so only the ratios between the rows compare: initial/non-AR/AR = "
        + _ratios([row["input1_used"] for row in costs]) + " here, "
        + _ratios([PAPER_COSTS[row["model"]] for row in costs]) + " in the paper.",
        "",
        "Lowest cost per column: " + "; ".join(
            f"{column}: {min(costs, key=lambda r: r[column])['model']}"
            for column in costs[0] if column not in ("model", "paper_input1")) + ".",
        "",
        f"Unpaired at the AR update's end: {', '.join(ar.unpaired) if ar.unpaired else 'none'}.",
        "",
        f"Run time {result.elapsed_s:.1f} s.",
    ]
    report_path = out / "update_report.md"
    report_path.write_text("\n".join(report) + "\n")
    return StudyReport(summary, [*paths, summary_path, report_path])


def _ratios(costs: Sequence[float]) -> str:
    """Costs relative to the last one, e.g. ``10.8 : 1.9 : 1``."""
    return " : ".join(f"{c / costs[-1]:.3g}" for c in costs[:-1]) + " : 1"


def _bound_flags(name: str, ar: UpdateResult, nar: UpdateResult) -> str:
    """``"AR lower"``, ``"non-AR upper"``… for a parameter that ends at a bound in an update."""
    flags = [f"{label} {result.at_bounds()[name]}" for label, result in (("AR", ar), ("non-AR", nar))
             if name in result.at_bounds()]
    return ", ".join(flags)


def _result_summary(result: UpdateResult) -> dict:
    return {"values": result.values, "std": result.std, "iterations": result.iterations,
            "at_bounds": result.at_bounds(), "bound_note": result.bound_note(),
            "converged": result.converged, "cost": result.cost, "wall_time_s": result.wall_time,
            "n_paired": len(result.pairs), "unpaired": result.unpaired}


def run_update_study(output_dir: str | Path, settings: UpdateStudySettings | None = None,
                     progress: Callable[[str], None] | None = None) -> UpdateOutcome:
    """Run the updating study and write Tables 1–2, pairing tables, plots and ``update_summary.json``.

    :func:`~frfdd.studies.fte_update.compute_update` then :func:`write_update_report`.

    Returns
    -------
    ~frfdd.studies.fte_update.UpdateOutcome
        The summary (parameters, costs, iterations, times, counts), the measured set, and the
        antiresonant-updated parameters with their identified damping.
    """
    result = compute_update(settings, progress)
    return result.outcome(write_update_report(output_dir, result).summary)
