"""The monitoring study's report: the detection curve, its table and figure, and the run function."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from frfdd.io.tables import markdown_table, write_table
from frfdd.studies.fte_monitor import MonitorResult, MonitorSettings, compute_monitor, curve_rows, settings_record
from frfdd.studies.fte_update import compute_update

__all__ = ["run_monitor_study", "write_monitor_report"]


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def write_monitor_report(result: MonitorResult, output_dir: str | Path) -> dict:
    """Write ``monitor_curve.{csv,md}``, ``monitor_realisations.csv``, ``monitor_curve.png`` and
    ``monitor_summary.json`` into ``output_dir``; returns the summary."""
    from frfdd.plot.monitoring import plot_detection_curve

    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = curve_rows(result)
    write_table(rows, out / "monitor_curve", "Monitoring: located and sized from the change since the baseline")
    per = [{"realisation": r.index, "false_alarms_pct": round(100 * r.false_alarms, 1),
            "later_false_alarms_pct": round(100 * r.later_false_alarms, 1),
            "factor_error_pct": round(100 * r.factor_error, 2), "model_form_pct": round(100 * r.model_form, 2),
            "setup_s": round(r.setup_s, 1), "per_test_s": round(r.per_test_s, 3)} for r in result.realisations]
    write_table(per, out / "monitor_realisations", "Monitoring: per realisation")
    plot_detection_curve(rows, out / "monitor_curve.png")
    summary = {"settings": settings_record(result.settings), "curve": rows, "realisations": per,
               "elapsed_s": round(result.elapsed_s, 1)}
    (out / "monitor_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    healthy = ", ".join(f"{_pct(r.false_alarms)} / {_pct(r.later_false_alarms)}" for r in result.realisations)
    (out / "monitor_report.md").write_text(
        "# Monitoring the truss\n\n"
        "Each realisation is one assembly with its own baseline; every damaged set is located alone "
        "against that baseline (`frfdd.monitor`).\n\n" + markdown_table(rows, 1)
        + f"\nHealthy re-tests called changed (rig's / later temperature spread), %: {healthy}.\n\n"
        + markdown_table(per, 3) + f"\nTotal time: {result.elapsed_s:.0f} s.\n")
    return summary


def run_monitor_study(output_dir: str | Path, settings: MonitorSettings | None = None, *, n_jobs: int = 1,
                      progress: Callable[[str], None] | None = None) -> dict:
    """The monitoring study end to end: the analyst's update (as the truss study's), then
    :func:`~frfdd.studies.fte_monitor.compute_monitor`, then the report."""
    say = progress or (lambda message: None)
    settings = settings or MonitorSettings()
    started = time.perf_counter()
    update = compute_update(progress=lambda message: say("  " + message))
    result = compute_monitor(settings, update.ar_params, update.ar_damping, n_jobs=n_jobs, progress=say)
    summary = write_monitor_report(result, output_dir)
    say(f"[monitor] written to {output_dir} in {time.perf_counter() - started:.0f} s")
    return summary
