"""The robustness study's report: tables (Markdown and CSV), plots and a JSON summary.

Only writes what :func:`frfdd.studies.fte_robustness.compute_robustness` computed.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from frfdd.plot.backend import pyplot
from frfdd.studies.fte_robustness import RobustnessResult
from frfdd.io.tables import markdown_table, write_table

__all__ = ["write_robustness_report", "run_robustness_study", "plot_robustness", "plot_unseen_severities"]


def _pivot(rows: list[dict], column: str) -> list[dict]:
    """One row per (nuisance, level), one column per detector: ``column``'s value."""
    out: dict[tuple[str, str], dict] = {}
    for row in rows:
        key = (row["nuisance"], row["level"])
        out.setdefault(key, {"nuisance": row["nuisance"], "level": row["level"]})[row["detector"]] = row[column]
    return list(out.values())


def plot_robustness(rows: list[dict], path: str | Path) -> Path:
    """Overall accuracy (solid) and false-alarm rate (dotted) against each nuisance's level, per detector."""
    plt = pyplot()
    nuisances = list(dict.fromkeys(r["nuisance"] for r in rows))
    detectors = list(dict.fromkeys(r["detector"] for r in rows))
    fig, axes = plt.subplots(1, len(nuisances), figsize=(3.6 * len(nuisances), 3.8), sharey=True, squeeze=False)
    colours = plt.get_cmap("tab10")
    for ax, nuisance in zip(axes[0], nuisances):
        levels = list(dict.fromkeys(r["level"] for r in rows if r["nuisance"] == nuisance))
        x = np.arange(len(levels))
        for k, detector in enumerate(detectors):
            sel = {r["level"]: r for r in rows if r["nuisance"] == nuisance and r["detector"] == detector}
            ax.plot(x, [sel[lv]["overall %"] for lv in levels], "-o", color=colours(k % 10), ms=3,
                    label=detector if ax is axes[0][0] else None)
            ax.plot(x, [sel[lv]["false alarm %"] for lv in levels], ":", color=colours(k % 10), lw=1)
        ax.set_xticks(x, levels, rotation=30, fontsize=7)
        ax.set_title(nuisance, fontsize=9)
        ax.set_ylim(-2, 102)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("overall accuracy % (solid), false alarm % (dotted)")
    fig.legend(loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_unseen_severities(estimates: list[dict], path: str | Path) -> Path:
    """Estimated against true area loss of every located set, with the intervals; the ±10-point band."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 4.4))
    rules = list(dict.fromkeys(e.get("rule", "classifier") for e in estimates))
    rule = "baseline-checked" if "baseline-checked" in rules else rules[0]
    located = [e for e in estimates if e["located"] and e.get("rule", "classifier") == rule]
    rng = np.random.default_rng(0)  # horizontal jitter only, for legibility
    x = np.array([100 * e["loss"] for e in located]) + rng.uniform(-1.5, 1.5, len(located))
    y = np.array([100 * e["severity"] for e in located])
    err = np.array([[100 * (e["severity"] - e["low"]) for e in located], [100 * (e["high"] - e["severity"]) for e in located]])
    ax.errorbar(x, y, yerr=err, fmt=".", ms=3, lw=0.5, alpha=0.5, label="estimate ± interval (member located)")
    grid = np.array([0.0, 100.0])
    ax.plot(grid, grid, "k-", lw=1, label="truth")
    ax.fill_between(grid, grid - 10, grid + 10, color="k", alpha=0.08, label="±10 points")
    for s in (50, 100):
        ax.axvline(s, color="grey", lw=0.5, ls="--")
    ax.set_xlabel("true area loss of the damaged diagonal, %")
    ax.set_ylabel("estimated severity, %")
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 105)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"Severities the catalogue does not hold ({rule}; dashed: the catalogue's)", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_robustness_report(output_dir: str | Path, result: RobustnessResult) -> Path:
    """Write ``robustness*.md/csv``, ``unseen_severities.md/csv``, two plots and ``robustness_summary.json``.

    Returns
    -------
    pathlib.Path
        The report, ``robustness_report.md``.
    """
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_table(result.nuisance_rows, out / "robustness", "Accuracy against each nuisance", digits=1)
    accuracy = _pivot(result.nuisance_rows, "overall %")
    alarms = _pivot(result.nuisance_rows, "false alarm %")
    write_table(accuracy, out / "robustness_accuracy", "Overall accuracy %, per detector", digits=1)
    write_table(alarms, out / "robustness_false_alarm", "False-alarm rate %, per detector", digits=1)
    write_table(result.severity.rows, out / "unseen_severities", "Severities not in the catalogue", digits=1)
    plot_robustness(result.nuisance_rows, out / "robustness.png")
    plot_unseen_severities(result.severity.estimates, out / "unseen_severities.png")
    s = result.settings
    lines = [
        "# Robustness of the truss detectors",
        "",
        f"Each nuisance level is one as-built structure with {s.sets_per_configuration} test sets of each of the "
        "113 configurations; the detectors are those of Table 3 (trained once on the updated model). "
        "The spec's values: noise 1 %, re-assembly scatter 10 %, base 5e7 N/m, temperature 0.2 %.",
        "",
        "## Overall accuracy, %",
        "",
        markdown_table(accuracy, digits=1),
        "## False-alarm rate (healthy sets called damaged), %",
        "",
        "Each level has one healthy structure, so a level's rate is that structure's: 0 or 100 % mostly.",
        "",
        markdown_table(alarms, digits=1),
        "## Severities the catalogue does not hold",
        "",
        f"Each of the 32 diagonals at each area loss, {s.severity_sets} set(s) on every realisation; the member "
        "and the severity from the 16-FRF classifier's ladder of classes (intact, the mean of physics variants at "
        f"10 … 90 % loss, {s.ladder_variants} variants per step, half area, removed), the severity read in a metric "
        f"mixing the pooled covariance with the scatter of the member's variants (weight {s.severity_local_weight:g}); "
        f"interval ± 2σ with σ = {100 * result.severity.sigma:.1f} points calibrated on held-out "
        "physics variants of the catalogue's 50 % and removed classes. Rule `classifier`: the member is the nearest "
        "damaged class unless the healthy class is nearer; `baseline-checked`: a set that changed since its "
        "structure's measured baseline always gets a member. The `best possible` columns are what a detector "
        "that knew every diagonal's stiffness exactly could reach (`frfdd.detect.severity.known_factor_bound`, the "
        "rig's member and re-assembly scatter): below ~40 % loss the damaged member is often not the softest one.",
        "",
        markdown_table(result.severity.rows, digits=1),
        "![accuracy against nuisances](robustness.png)",
        "",
        "![unseen severities](unseen_severities.png)",
        "",
        f"Time: {result.elapsed_s:.1f} s.",
        "",
    ]
    report = out / "robustness_report.md"
    report.write_text("\n".join(lines))
    summary = {"settings": asdict(s), "nuisances": result.nuisance_rows, "unseen_severities": result.severity.rows,
               "severity_sigma": result.severity.sigma, "elapsed_s": result.elapsed_s}
    (out / "robustness_summary.json").write_text(json.dumps(summary, indent=1, default=float))
    return report


def run_robustness_study(output_dir: str | Path, settings=None, *, n_jobs: int = 2, progress=None) -> Path:
    """The update, the detectors of Table 3, then :func:`~frfdd.studies.fte_robustness.compute_robustness` and its report.

    Parameters
    ----------
    output_dir
        Folder of the report (``robustness_report.md`` and its tables and plots).
    settings
        :class:`~frfdd.studies.fte_robustness.RobustnessSettings` (default: its defaults).
    n_jobs
        Worker processes (training, test sets, ladders).
    progress
        Called with a short message at each stage.

    Returns
    -------
    pathlib.Path
        The report.
    """
    import time

    from frfdd.studies.fte_detect_settings import DetectionSettings
    from frfdd.studies.fte_detectors import train_detectors
    from frfdd.studies.fte_robustness import RobustnessSettings, compute_robustness
    from frfdd.studies.fte_update import UpdateStudySettings, compute_update

    say = progress or (lambda message: None)
    started = time.perf_counter()
    settings = settings or RobustnessSettings()
    update_settings = UpdateStudySettings()
    say("[1/3] the update of the truss model (antiresonances)")
    update = compute_update(update_settings)
    detection = DetectionSettings(n_jobs=n_jobs)
    say("[2/3] the detectors of Table 3")
    trained = train_detectors(detection, update_settings.rig, update.ar_params, update.ar_damping,
                              progress=lambda m: say("  " + m))
    say("[3/3] robustness")
    result = compute_robustness(settings, update_settings.rig, detection, trained, update.ar_params,
                                update.ar_damping, n_jobs=n_jobs, progress=lambda m: say("  " + m))
    report = write_robustness_report(output_dir, result)
    say(f"done in {time.perf_counter() - started:.1f} s; report in {report}")
    return report
