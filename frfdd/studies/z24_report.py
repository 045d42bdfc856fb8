"""The bridge study's report: tables, the figures of the paper's Figs 6, 8 and 9, and ``z24_report.md``.

The computations live in :mod:`frfdd.studies.z24`; these helpers only turn their results into
rows, plots and text.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from frfdd.structures import z24
from frfdd.studies.tables import markdown_table
from frfdd.studies.z24 import FIELD_GRID

if TYPE_CHECKING:
    from frfdd.structures.z24_states import BridgeState
    from frfdd.studies.z24 import PaperUpdate, SimulatedStudy, StageResult  # noqa: F401

__all__ = ["stage_rows", "parameter_rows", "plot_distributions", "plot_modal_bars", "plot_paper_fields",
           "write_report"]

def stage_rows(stage: StageResult) -> list[dict]:
    return [{"stage": stage.name, **row} for row in stage.comparison]


def parameter_rows(stage: StageResult, start: BridgeState) -> list[dict]:
    rows = []
    for k, name in enumerate(stage.names):
        row = {"stage": stage.name, "parameter": name, "value": float(stage.result.p[k])}
        if name in start.soil:
            row["meaning"] = f"{name} = {start.soil[name] * (1 + stage.result.p[k]):.4g} N/m³"
        else:
            row["meaning"] = "correction-factor multiplier (X = X_start (1 − N p))"
        rows.append(row)
    return rows


def plot_distributions(study: SimulatedStudy, path: Path) -> Path:
    """Paper Fig 6: bending and torsional stiffness along the girder, and the damage factors."""
    from frfdd.plot.bridge import plot_girder_fields

    x = z24.girder_element_centres()
    steps = {"drawstyle": "steps-mid"}
    ratios, losses = [], []
    n = study.stage2.functions.n_functions
    for k, (prop, label) in enumerate((("E", "bending stiffness EI / EI₀"), ("G", "torsional stiffness GJ / GJ₀"))):
        reference, damaged = (1 - getattr(state, f"a_{prop}") for state in (study.reference_truth, study.damaged_truth))
        ratios.append((label, {
            "initial": (x, np.ones_like(x), {"color": "0.5", "ls": "-.", **steps}),
            "as-built truth": (x, reference, {"color": "C0", "lw": 1, "alpha": 0.6}),
            "damaged truth": (x, damaged, {"color": "C3", "lw": 1, "alpha": 0.6}),
            "updated, reference": (x, 1 - getattr(study.stage1.state, f"a_{prop}"), {"color": "C0", "ls": "--", **steps}),
            "updated, damaged": (x, 1 - getattr(study.stage2.state, f"a_{prop}"), {"color": "C3", **steps}),
        }))
        p = study.stage2.result.p[k * n:(k + 1) * n]
        nodes = study.stage2.functions.nodes
        losses.append((f"a_{prop},dam", {
            "identified a (damage functions)": (FIELD_GRID, study.stage2.functions.field(p, FIELD_GRID), {"color": "C3"}),
            "damage-mesh nodes": (nodes, study.stage2.functions.field(p, nodes), {"color": "C3", "ls": "", "marker": "o", "ms": 4}),
            "true loss": (x, 1 - damaged / reference, {"color": "k", "ls": ":"}),
            "_zero": (FIELD_GRID, np.zeros_like(FIELD_GRID), {"color": "0.7", "lw": 0.8}),
        }))
    return plot_girder_fields(ratios + losses, path, columns=2, marks=z24.PIER_X,
                              title="Z24-type bridge, simulated: identified vs true stiffness (cf. paper Fig 6)")


def plot_modal_bars(stages: Sequence[StageResult], path: Path, title: str) -> Path:
    """Paper Figs 8–9: frequency errors and MACs before and after updating, per stage."""
    from frfdd.plot.bridge import plot_modal_comparison

    return plot_modal_comparison({stage.name: stage.comparison for stage in stages}, path, title)


def plot_paper_fields(paper: PaperUpdate, path: Path) -> Path:
    """The damage fields of the frequency-only fits: the 14-function fit and the two single hats."""
    from frfdd.plot.bridge import plot_girder_fields

    stage = paper.damaged
    n = stage.functions.n_functions
    curves = {"a_E (7 functions, zero prior)": (FIELD_GRID, stage.functions.field(stage.result.p[:n], FIELD_GRID)),
              "a_G (7 functions, zero prior)": (FIELD_GRID, stage.functions.field(stage.result.p[n:2 * n], FIELD_GRID))}
    for node, mirrored in paper.mirror.items():
        curves[f"a_E, one hat at {node:g} m (cost {mirrored.result.cost:.4g})"] = (
            FIELD_GRID, mirrored.functions.field(mirrored.result.p[:1], FIELD_GRID), {"ls": "--"})
    return plot_girder_fields([("identified loss a", curves)], path, marks=z24.PIER_X,
                              title="paper frequencies only: damage fields (the two piers fit equally)")


def write_report(out: Path, summary: dict, check, modal_rows, peaks, paper_rows, paper_params) -> None:
    sim = summary["simulated"]
    paper = summary["paper"]
    lines = [
        "# Z24-type bridge: damage functions and trust-region Gauss–Newton",
        "",
        "## Initial model check (spec: mode order and ±10 % of the paper's initial model)",
        "",
        markdown_table(check, 3),
        "## Simulated study",
        "",
        f"Bending loss peak {100 * sim['bending_peak']:.1f} % at {sim['bending_peak_x']:.1f} m, torsional "
        f"{100 * sim['torsion_peak']:.1f} % at {sim['torsion_peak_x']:.1f} m (truth: "
        f"{100 * summary['settings']['bending_loss']:.0f} % and {100 * summary['settings']['torsion_loss']:.0f} % at "
        f"{summary['settings']['crack_centre']:g} m). "
        f"Largest frequency error after updating {100 * sim['max_frequency_error_after']:.2f} %, smallest MAC "
        f"{sim['min_mac_after']:.4f}.",
        "",
        markdown_table(peaks, 4),
        markdown_table(modal_rows, 4),
        "![stiffness](z24_stiffness.png)",
        "",
        "![modal](z24_simulated_modal.png)",
        "",
        "## Paper data (frequencies only)",
        "",
        "Five undamaged frequencies fix four global unknowns (uniform E and G factors, K_v,p, K_h,a) "
        "only with a prior; four damaged frequencies cannot localise damage. The bridge is symmetric under a "
        "half-turn about the vertical axis through mid-span (both piers skewed alike), so a crack over either "
        "pier gives the same frequencies: the single-hat fits over the two piers reach costs "
        f"{paper['mirror_costs'][0]:.6g} and {paper['mirror_costs'][-1]:.6g} "
        f"(relative difference {paper['mirror_relative_difference']:.1e}). "
        "The 14-function fit (zero prior) has two mirror-image minima: its solution reversed about "
        f"mid-span costs {paper['P2_mirrored_cost']:.8g} against {paper['P2_cost']:.8g}, so the pier it "
        "picks is decided by round-off.",
        "",
        markdown_table(paper_rows, 4),
        markdown_table(paper_params, 4),
        "![paper damage](z24_paper_damage.png)",
        "",
        "![paper modal](z24_paper_modal.png)",
        "",
        f"Wall time {summary['wall_time_s']:.1f} s.",
        "",
    ]
    (out / "z24_report.md").write_text("\n".join(lines))
