"""The monitoring study's report: the detection curve, its table and figure, and the run function."""

from __future__ import annotations

import json
from dataclasses import asdict
import time
from collections.abc import Callable
from pathlib import Path

from frfdd.io.tables import markdown_table, write_rows_csv, write_table
from frfdd.studies.fte_monitor import MonitorResult, MonitorSettings, compute_monitor, curve_rows, settings_record
from frfdd.studies.fte_monitor_spec import SpecProtocolSettings, compute_spec_protocol, spec_protocol_rows
from frfdd.studies.fte_update import compute_update

__all__ = ["run_monitor_study", "write_monitor_report", "run_spec_protocol_study"]


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def write_monitor_report(result: MonitorResult, output_dir: str | Path) -> dict:
    """Write ``monitor_curve.{csv,md}``, ``monitor_realisations.csv``, ``monitor_sets.csv`` (every damaged
    set: the truth, the located member, the severity and its std), ``monitor_curve.png`` and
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
    located = [{"realisation": r.index, "member": m, "loss": loss, "located": found, "severity": severity,
                "severity_std": std, "noise_std": noise}
               for r in result.realisations for m, loss, found, severity, std, noise in r.sets]
    write_rows_csv(located, out / "monitor_sets.csv")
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


def run_spec_protocol_study(output_dir: str | Path, settings: SpecProtocolSettings | None = None, *, n_jobs: int = 1,
                            progress: Callable[[str], None] | None = None) -> dict:
    """The model-based identifier on the paper's protocol (:mod:`frfdd.studies.fte_monitor_spec`): the analyst's
    update, every realisation, then ``monitor_spec_curve.{csv,md}``, ``monitor_spec_summary.json`` and
    ``monitor_spec_report.md`` in ``output_dir``."""
    say = progress or (lambda message: None)
    settings = settings or SpecProtocolSettings()
    started = time.perf_counter()
    update = compute_update(progress=lambda message: say("  " + message))
    realisations = compute_spec_protocol(settings, update.ar_params, update.ar_damping, n_jobs=n_jobs, progress=say)
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = spec_protocol_rows(settings, realisations)
    write_table(rows, out / "monitor_spec_curve", "Re-assembled per configuration: each test fitted on its own")
    summary = {"settings": asdict(settings), "curve": rows,
               "per_test_s": [round(r["per_test_s"], 3) for r in realisations],
               "elapsed_s": round(time.perf_counter() - started, 1)}
    (out / "monitor_spec_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "monitor_spec_report.md").write_text(
        "# The truss re-assembled per configuration (the paper's protocol)\n\n"
        "Each damaged set is fitted on its own and its softest diagonal named (`frfdd.monitor.reassembled`); "
        "`bound_*` is what a detector that knew every diagonal's stiffness exactly would reach "
        "(`frfdd.detect.severity.known_factor_bound`).\n\n" + markdown_table(rows, 1)
        + f"\nTotal time: {summary['elapsed_s']:.0f} s.\n")
    say(f"[monitor, spec protocol] written to {output_dir}")
    return summary
