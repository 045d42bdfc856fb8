"""The bridge study's report: tables, the figures of the paper's Figs 6, 8 and 9, and ``z24_report.md``.

The computations live in :mod:`frfdd.studies.z24`; these helpers only turn their results into
rows, plots and text.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from frfdd.io.tables import markdown_table
from frfdd.structures import z24
from frfdd.studies.z24_refinement import refinement_support
from frfdd.studies.z24_seeds import TARGETS, secondary_losses, secondary_test
from frfdd.studies.z24_settings import NOISE_WEIGHT
from frfdd.studies.z24_simulated import crack_pattern
from frfdd.studies.z24_stages import FIELD_GRID
from frfdd.updating.staged import best_representation

if TYPE_CHECKING:
    from frfdd.structures.z24_states import BridgeState
    from frfdd.studies.z24_paper import PaperUpdate
    from frfdd.studies.z24_simulated import SimulatedStudy
    from frfdd.studies.z24_stages import StageResult

__all__ = ["parameter_rows", "plot_distributions", "plot_modal_bars", "plot_paper_fields", "stage_rows",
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
    for prop, label in (("E", "bending stiffness EI / EI₀"), ("G", "torsional stiffness GJ / GJ₀")):
        reference, damaged = (1 - getattr(state, f"a_{prop}") for state in (study.reference_truth, study.damaged_truth))
        ratios.append((label, {
            "initial": (x, np.ones_like(x), {"color": "0.5", "ls": "-.", **steps}),
            "as-built truth": (x, reference, {"color": "C0", "lw": 1, "alpha": 0.6}),
            "damaged truth": (x, damaged, {"color": "C3", "lw": 1, "alpha": 0.6}),
            "updated, reference": (x, 1 - getattr(study.stage1.state, f"a_{prop}"), {"color": "C0", "ls": "--", **steps}),
            "updated, damaged": (x, 1 - getattr(study.stage2.state, f"a_{prop}"), {"color": "C3", **steps}),
        }))
        stage = study.stage2
        nodes = stage.fields[prop].nodes
        identified = stage.field(prop, FIELD_GRID)
        curves = {}
        if study.band is not None:
            sigma = study.band[prop]
            curves["±2σ posterior (stage 1 error included)"] = (FIELD_GRID, identified - 2 * sigma,
                                                                 {"fill_to": identified + 2 * sigma, "color": "C3"})
        curves.update({
            "identified a (damage functions)": (FIELD_GRID, identified, {"color": "C3"}),
            "damage-mesh nodes": (nodes, stage.field(prop, nodes), {"color": "C3", "ls": "", "marker": "o", "ms": 4}),
            "true loss": (x, 1 - damaged / reference, {"color": "k", "ls": ":"}),
            "_zero": (FIELD_GRID, np.zeros_like(FIELD_GRID), {"color": "0.7", "lw": 0.8}),
        })
        losses.append((f"a_{prop},dam", curves))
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
    curves = {"a_E (7 functions, zero prior)": (FIELD_GRID, stage.field("E", FIELD_GRID)),
              "a_G (7 functions, zero prior)": (FIELD_GRID, stage.field("G", FIELD_GRID))}
    for node, mirrored in paper.mirror.items():
        curves[f"a_E, one hat at {node:g} m (cost {mirrored.result.cost:.4g})"] = (
            FIELD_GRID, mirrored.field("E", FIELD_GRID), {"ls": "--"})
    return plot_girder_fields([("identified loss a", curves)], path, marks=z24.PIER_X,
                              title="paper frequencies only: damage fields (the two piers fit equally)")


def write_report(out: Path, summary: dict, check, modal_rows, peaks, paper_rows, paper_params, *,
                 uncertainty: Sequence[dict] = (), found: Sequence[str] = (), seeds: Sequence[str] = ()) -> None:
    """Write ``z24_report.md``: the check, the simulated study with its posterior and findings,
    the seeds study (if run) and the paper-data update."""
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
        "### What the data resolve, and what the run finds",
        "",
        "Posterior std of each multiplier from the final Jacobian and the data's accuracy "
        f"({100 * sim['posterior_accuracy'][0]:.3g} % frequencies, {100 * sim['posterior_accuracy'][1]:.3g} % shapes: "
        f"posterior_noise {summary['settings']['posterior_noise']!r} of the stated and the misfit's own accuracy), "
        "the Gauss–Newton sandwich for the weights used; stage 2 includes stage 1's error "
        "(from the joint fit's Jacobian, or propagated to first order when the stages are fitted apart). "
        f"A function whose Gauss–Markov std exceeds {summary['settings']['resolution']:g} is held and reported as "
        "not determined.",
        "",
        *found,
        "",
        markdown_table(list(uncertainty), 4),
        *seeds,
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


def uncertainty_rows(study: SimulatedStudy) -> list[dict]:
    """Per stage and parameter: value, posterior std (stage 2: stage 1's error included), the
    Gauss–Markov std of the stage's data alone, whether the data determine it, and whether it
    exceeds twice its std; then one row per function held as not determined (no value)."""
    rows = []
    for stage, uncertainty in ((study.stage1, study.uncertainty1), (study.stage2, study.uncertainty2)):
        if uncertainty is None:
            continue
        for k, name in enumerate(stage.names):
            std = float(uncertainty.std[k])
            x_m = float("nan")
            for prop in ("E", "G"):
                if k in stage.columns(prop):
                    functions = stage.fields[prop]
                    x_m = float(functions.nodes[functions.free_nodes[stage.columns(prop).index(k)]])
            rows.append({"stage": stage.name, "parameter": name, "x_m": x_m, "value": float(stage.result.p[k]),
                         "posterior_std": std, "gauss_markov_std": float(uncertainty.gauss_markov_std[k]),
                         "determined": bool(uncertainty.determined[k]),
                         "significant": bool(np.isfinite(std) and abs(stage.result.p[k]) > 2.0 * std)})
        for held in stage.dropped:
            rows.append({"stage": stage.name, "parameter": held["parameter"], "x_m": held["x_m"], "value": "not determined",
                         "posterior_std": float("nan"), "gauss_markov_std": held["gauss_markov_std"],
                         "determined": False, "significant": False})
    return rows


def findings(study: SimulatedStudy, settings) -> list[str]:
    """Sentences on what the single run finds: where the loss exceeds twice its posterior std,
    secondary losses, the functions the data cannot determine and the fit's discrepancy."""
    lines = []
    stage = study.stage2
    for prop, label in (("E", "bending"), ("G", "torsion")):
        loss, sigma = stage.field(prop, FIELD_GRID), study.band[prop]
        significant = loss > 2.0 * sigma
        if significant.any():
            spans = _stretches(FIELD_GRID, significant)
            where = ", ".join(f"{a:.1f}–{b:.1f} m" for a, b in spans)
            lines.append(f"- {label}: the loss exceeds twice its posterior std over {where}; "
                         f"peak {100 * loss.max():.1f} % ± {100 * sigma[int(np.argmax(loss >= loss.max()))]:.1f} % (1σ).")
        else:
            lines.append(f"- {label}: nowhere does the loss exceed twice its posterior std.")
        for row in secondary_losses(FIELD_GRID, loss, sigma, settings):
            verdict = ("significant (beyond 2σ): the data support it" if row["significant"]
                       else "within 2σ: not significant, noise can produce it")
            lines.append(f"  - secondary loss {100 * row['loss']:.0f} % ± {100 * row['std']:.0f} % at "
                         f"{row['peak_x_m']:.1f} m: {verdict}.")
    lines.append(secondary_sentence(secondary_test(stage, study.uncertainty2, settings)))
    lines += weighting_lines(study, settings)
    lines += refinement_lines(study, settings)
    for stage_ in (study.stage1, study.stage2):
        for held in stage_.dropped:
            if held.get("held") == "coarse":
                lines.append(f"- {stage_.name}: the refined function {held['parameter']} is not determined by the data "
                             f"(Gauss–Markov std {held['gauss_markov_std']:.2f} > {settings.resolution:g}): taken out "
                             "again, the coarser mesh's interpolation stands there.")
                continue
            lines.append(f"- {stage_.name}: {held['parameter']} not determined by the data (Gauss–Markov std "
                         f"{held['gauss_markov_std']:.2f} > {settings.resolution:g}): held at the reference value, "
                         "no loss can be claimed or excluded there.")
    return lines


def secondary_sentence(test: dict) -> str:
    """One line on the family-wise secondary-loss test (:func:`~frfdd.studies.z24_seeds.secondary_test`)."""
    if not test["tested"]:
        return "- family-wise secondary-loss test: no damage function lies wholly outside the crack zone."
    verdict = (f"a secondary loss at {', '.join(test['flagged'])}" if test["rejected"]
               else "no secondary loss")
    return (f"- family-wise secondary-loss test at {100 * test['level']:g} % (max z over the {len(test['tested'])} "
            f"functions wholly outside the crack zone, {', '.join(test['tested'])}; its null distribution from the "
            f"posterior correlation, a model error of {test['model_error']:g} posterior std allowed for): "
            f"max z {test['max_z']:.2f} against {test['threshold']:.2f} "
            f"(Bonferroni {test['bonferroni']:.2f}), p = {test['p_value']:.3f}: {verdict}.")


def mesh_representation(functions, x: np.ndarray, truth: np.ndarray, grid: np.ndarray = FIELD_GRID) -> float:
    """The peak of the best (least-squares over the elements at ``x``) representation of the
    field ``truth`` by ``functions``: what the mesh can show of it at all, noise aside."""
    return float(functions.field(best_representation(functions, truth), grid).max())


def _peak_std(stage, uncertainty, prop: str, x: float) -> float:
    return float(uncertainty.field_std(stage.fields[prop].field_matrix([x]), stage.columns(prop))[0])


def refinement_lines(study: SimulatedStudy, settings) -> list[str]:
    """What the coarse-to-fine step did and what it bought: significant losses, nodes added and
    taken out, the peaks and their posterior std on each mesh, and (the truth being known) the
    peak of the true loss the coarse and the refined meshes can represent at all."""

    c2f = study.refinement
    if c2f is None:
        return ["- damage functions: the coarse mesh only (refine_levels = 0)."]
    if not c2f.coarse and c2f.rejected:
        tried = c2f.rejected[0]
        where = ", ".join(f"{row['property']} at {row['x_m']:g} m" for row in tried["rows"])
        return [f"- coarse-to-fine: refining next to the significant losses ({where}) lowers the misfit by "
                f"Δχ² = {tried['delta_chi2']:.2f} with {tried['added']} more functions (p = {tried['p_value']:.2f} ≥ 0.05): "
                "not supported by the data (refine_test), the coarse fit stands."]
    if not c2f.coarse:
        return ["- coarse-to-fine: no loss on the coarse mesh exceeds "
                f"{settings.refine_sigma:g} posterior std: no refinement."]
    lines = []
    x = study.stage2.fields["E"].centres
    truth = dict(zip(("E", "G"), crack_pattern(x, settings)))
    peak_truth = {"E": settings.bending_loss, "G": settings.torsion_loss}
    for level, (rows, stage, posterior) in enumerate(zip(c2f.steps, c2f.coarse, c2f.posteriors)):
        where = "; ".join(f"{row['property']} at {row['x_m']:g} m ({100 * row['loss']:.1f} % ± {100 * row['std']:.1f} %"
                          f" → new nodes {row['added']} m, kept {row.get('kept', 'all')})" for row in rows)
        lines.append(f"- coarse-to-fine, step {level + 1} (a loss above {settings.refine_sigma:g} posterior std calls "
                     f"for halving the damage elements next to it): {where}.")

    coarse, posterior = c2f.coarse[0], c2f.posteriors[0]
    fine_fit = study.sequential[1] if study.sequential is not None else study.stage2  # the stages apart, as coarse
    for prop, label in (("E", "bending"), ("G", "torsion")):
        v0, v1 = coarse.field(prop, FIELD_GRID), study.stage2.field(prop, FIELD_GRID)
        k0, k1 = int(np.argmax(v0 >= v0.max())), int(np.argmax(v1 >= v1.max()))
        s0 = _peak_std(coarse, posterior, prop, FIELD_GRID[k0])
        s1 = float(study.band[prop][k1])
        v2 = fine_fit.field(prop, FIELD_GRID)
        k2 = int(np.argmax(v2 >= v2.max()))
        final = "final (both stages refined jointly)" if study.sequential is not None else "final"
        lines.append(f"  - {label} peak: coarse mesh {100 * v0[k0]:.1f} % ± {100 * s0:.1f} % at {FIELD_GRID[k0]:.1f} m "
                     f"(stages apart), refined mesh {100 * v2[k2]:.1f} % at {FIELD_GRID[k2]:.1f} m (stages apart), "
                     f"{final} {100 * v1[k1]:.1f} % ± {100 * s1:.1f} % at {FIELD_GRID[k1]:.1f} m; the "
                     f"true loss's best representation on the coarse mesh peaks at "
                     f"{100 * mesh_representation(coarse.fields[prop], x, truth[prop]):.1f} %, on the refined one at "
                     f"{100 * mesh_representation(study.stage2.fields[prop], x, truth[prop]):.1f} % (truth "
                     f"{100 * peak_truth[prop]:.0f} %). The refinement trades the coarse mesh's bias at the peak "
                     f"for a posterior std {s1 / s0:.1f} times the coarse fit's.")
    lines.append("  - " + support_sentence(refinement_support(coarse, fine_fit, settings)))
    return lines


def support_sentence(support: dict) -> str:
    """Whether the misfit drop of a refinement exceeds what its added functions give by chance."""
    verdict = ("more than chance gives (p < 0.05): the data support the refinement" if support["p_value"] < 0.05
               else "no more than chance gives (p ≥ 0.05): at the stated accuracy the data do not tell the "
                    "refined field from the coarse one; the refinement shows what the coarse mesh cannot "
                    "represent, not what the data require")
    return (f"the refined fit lowers the misfit (in units of the stated accuracy) by Δχ² = "
            f"{support['delta_chi2']:.2f} with {support['added']} more functions (p = {support['p_value']:.2f}), "
            f"{verdict}.")


def weighting_lines(study: SimulatedStudy, settings) -> list[str]:
    """How the residuals were weighted and, for the data's own weights, the discrepancy check:
    the final cost of each stage against ``½ m (2 σ_f)²``, its expected value when the noise
    model holds (chi-square, relative std ``√(2/m)``)."""

    w = settings.shape_weight_value
    how = (f"the maximum-likelihood weight w_s = 2σ_f/σ_s = {w:.3g} of the stated accuracy"
           if settings.shape_weight == NOISE_WEIGHT else f"w_s = {w:g} as set (the data's own weight is "
           f"{2 * settings.data_freq_std / settings.data_shape_std:.3g})")
    estimate = study.stage2.weights
    if estimate is not None and estimate.rule == "discrepancy" and estimate.components is not None:
        dof = estimate.components.redundancy
        how = (f"w_s = {estimate.shape_weight:.3g} chosen from the data (weight_rule \"discrepancy\": variance "
               f"components — refitted until the frequencies and the shape ratios each have a weighted sum of "
               f"squares equal to their share of the redundancy, {dof[0]:.1f} and {dof[1]:.0f} degrees of freedom; "
               f"started from {how}); the misfit's own accuracy: frequencies {100 * estimate.freq_std:.2f} %, "
               f"shapes {100 * estimate.shape_std:.2f} % (stated {100 * settings.data_freq_std:g} % and "
               f"{100 * settings.data_shape_std:g} %)")
    lines = [f"- weighting: {how}; shape ratios {'whitened for their common reference noise' if settings.whiten_shapes else 'weighted one by one (eq 21)'}"
             f"{(' at the ' + ('model' if settings.whiten_from == 'model' else 'measured') + ' shapes') if settings.whiten_shapes else ''}"
             f"; {'both stages refined jointly (the damaged data inform the reference)' if settings.joint else 'stages fitted one after the other'}."]
    if study.uncertainty2 is not None and study.uncertainty2.gauss_markov_covariance is not None:
        parts = []
        for prop, label in (("E", "bending"), ("G", "torsion")):
            x = study.peaks[f"{label}_peak_x"]
            M = study.stage2.fields[prop].field_matrix([x])
            used = float(study.uncertainty2.field_std(M, study.stage2.columns(prop))[0])
            best = float(study.uncertainty2.field_std(M, study.stage2.columns(prop), gauss_markov=True)[0])
            parts.append(f"{label} {100 * used:.1f} % against {100 * best:.1f} % (×{used / best:.2f})")
        lines.append("  - posterior std of the loss at its peak with these weights against the least the data allow "
                     "(Gauss–Markov, the data's own weights): " + "; ".join(parts)
                     + (". Weights other than the data's own give a noisier estimate by these factors."
                        if settings.shape_weight != NOISE_WEIGHT and settings.weight_rule == "fixed" else "."))
    if (settings.shape_weight == NOISE_WEIGHT or settings.weight_rule != "fixed") and settings.whiten_shapes:
        for stage in (study.stage1, study.stage2):
            m = stage.result.residual.size
            expected = 0.5 * m * (2.0 * settings.data_freq_std) ** 2
            lines.append(f"  - {stage.name}: final cost {stage.result.cost:.4g} against {expected:.4g} expected from "
                         f"the noise model (ratio {stage.result.cost / expected:.2f}; ±{np.sqrt(2.0 / m):.2f} by chance)"
                         ": the stated accuracy and the misfit agree." if abs(stage.result.cost / expected - 1.0)
                         <= 3.0 * np.sqrt(2.0 / m) else
                         f"  - {stage.name}: final cost {stage.result.cost:.4g} against {expected:.4g} expected "
                         f"(ratio {stage.result.cost / expected:.2f}): the stated accuracy does not describe the misfit.")
    return lines


def _stretches(x: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    spans, k = [], 0
    while k < x.size:
        if mask[k]:
            end = k
            while end + 1 < x.size and mask[end + 1]:
                end += 1
            spans.append((float(x[k]), float(x[end])))
            k = end + 1
        else:
            k += 1
    return spans


def plot_seed_bands(seeds, path: Path, single=None) -> Path:
    """Fig 6 with uncertainty: per property the truth, the mean over the realisations, their
    5–95 % range and (optionally) one run's ±2σ posterior band."""
    from frfdd.plot.bridge import plot_girder_fields

    panels = []
    fields = {prop: np.array([run.fields[prop] for run in seeds.runs]) for prop in ("E", "G")}
    for prop, label in (("E", "bending loss a_E,dam"), ("G", "torsion loss a_G,dam")):
        f = fields[prop]
        curves = {f"5–95 % of {len(seeds.runs)} seeds": (FIELD_GRID, np.percentile(f, 5, axis=0),
                                                         {"fill_to": np.percentile(f, 95, axis=0), "color": "C0"})}
        if single is not None:
            loss, sigma = single.stage2.field(prop, FIELD_GRID), single.band[prop]
            curves[f"seed {seeds.runs[0].seed}: ±2σ posterior"] = (FIELD_GRID, loss - 2 * sigma,
                                                                   {"fill_to": loss + 2 * sigma, "color": "C3",
                                                                    "alpha": 0.15})
            curves[f"seed {seeds.runs[0].seed}"] = (FIELD_GRID, loss, {"color": "C3", "lw": 1})
        curves["mean over seeds"] = (FIELD_GRID, f.mean(axis=0), {"color": "C0", "lw": 2})
        curves["truth"] = (FIELD_GRID, seeds.truth[prop], {"color": "k", "ls": ":"})
        curves["_zero"] = (FIELD_GRID, np.zeros_like(FIELD_GRID), {"color": "0.7", "lw": 0.8})
        panels.append((label, curves))
    return plot_girder_fields(panels, path, marks=z24.PIER_X,
                              title="identified loss over noise seeds (cf. paper Fig 6)")


def seeds_section(seeds) -> list[str]:
    """The report's section on the seeds study."""
    counts = seeds.counts()
    n = counts["runs"]
    node_rows = seeds.node_rows()
    peak = {prop: next(r for r in node_rows if r["property"] == prop and r["x_m"] == max(
        (q for q in node_rows if q["property"] == prop), key=lambda q: q["truth"])["x_m"]) for prop in ("E", "G")}
    lines = [
        f"## Noise seeds ({n} realisations, seeds {seeds.runs[0].seed}, {seeds.runs[0].seed + 2}, …)",
        "",
        f"Bending peak within ±5 points of {100 * seeds.settings.bending_loss:.0f} % and ±3 m of "
        f"{seeds.settings.crack_centre:g} m in {counts['bending_ok']} of {n}; torsion peak within ±6 points of "
        f"{100 * seeds.settings.torsion_loss:.0f} % and ±3 m in {counts['torsion_ok']} of {n} (value alone, "
        f"wherever the peak lies: {counts['torsion_value_ok']} of {n}; the largest torsion loss within ±3 m of the "
        f"crack: {counts['torsion_at_crack_ok']} of {n}); no significant secondary loss above 10 % in "
        f"{counts['no_uncovered_secondary']} of {n}; both stages converged in {counts['converged']} of {n}.",
        "",
        "At the node nearest the crack the spread over the seeds against the median single-run posterior std: "
        + "; ".join(f"{'bending' if prop == 'E' else 'torsion'} at {peak[prop]['x_m']:g} m: {peak[prop]['std']:.3f} vs "
                    f"{peak[prop]['posterior_std']:.3f} (ratio {peak[prop]['std_ratio']:.2f})" for prop in ("E", "G"))
        + ".",
        "",
        *_seeds_comment(seeds, peak),
        *_judged_lines(seeds, peak, counts),
        "",
        "Per node of the coarse mesh (a refined mesh differs between seeds; the values are those of each seed's "
        "identified field at the node):",
        "",
        markdown_table(node_rows, 4),
        markdown_table(seeds.peak_rows(), 4),
        "![seeds](z24_seeds_bands.png)",
        "",
    ]
    return lines


def _judged_lines(seeds, peak: dict, counts: dict) -> list[str]:
    """The crack node judged against the mesh's best representation (bias in posterior σ, spread
    against the Cramér–Rao std, coverage of the ±2σ band) and the family-wise secondary test's count."""
    s, n = seeds.settings, counts["runs"]
    lines = []
    for prop, label, true_peak in (("E", "bending", s.bending_loss), ("G", "torsion", s.torsion_loss)):
        row = peak[prop]
        if "best" not in row:
            continue
        lines.append(f"- {label} at {row['x_m']:g} m against the mesh's best representation {100 * row['best']:.1f} % "
                     f"(the truth's {100 * true_peak:.0f} % at {s.crack_centre:g} m: representation error "
                     f"{100 * (true_peak - row['best']):.1f} points; the seeds' mean {100 * row['mean']:.1f} % is "
                     f"{100 * (row['mean'] - true_peak):+.1f} points from the truth's pattern): bias "
                     f"{row['bias_sigma']:+.2f} posterior σ, spread {100 * row['std']:.2f} points against the best "
                     f"achievable (Cramér–Rao) {100 * row['cramer_rao_std']:.2f} (ratio {row['std_over_cr']:.2f}), "
                     f"the ±2σ band covers it in {100 * row['coverage_2sigma']:.0f} % of the runs.")
    simulated = (f"a secondary bending loss of {100 * s.secondary_bending_loss:g} % at {s.secondary_centre:g} m "
                 "simulated: the test's power" if s.secondary_bending_loss else
                 f"none simulated: at most {100 * s.secondary_level:g} % expected")
    lines.append(f"- family-wise secondary-loss test ({100 * s.secondary_level:g} %, max z over the functions wholly "
                 f"outside the crack zone, model error {s.secondary_model_error:g} σ): a loss flagged in "
                 f"{counts['secondary_flagged']} of {n} runs ({simulated}).")
    return lines


def _seeds_comment(seeds, peak: dict) -> list[str]:
    """What the seeds say about each target: the mean and spread at the crack node against the
    truth there, and the share of runs a ±tolerance window around the true peak could hold
    with that spread even without any bias (normal errors)."""
    from math import erf, sqrt

    s = seeds.settings
    lines = []
    for prop, label, true_peak in (("E", "bending", s.bending_loss), ("G", "torsion", s.torsion_loss)):
        row, tol = peak[prop], TARGETS[prop][0]
        best = erf(tol / (row["std"] * sqrt(2.0))) if row["std"] > 0 else 1.0
        lines.append(f"- {label} at {row['x_m']:g} m: mean {100 * row['mean']:.1f} % (truth there "
                     f"{100 * row['truth']:.1f} %, peak {100 * true_peak:.0f} %), spread {100 * row['std']:.1f} points: "
                     f"with this spread and no bias a ±{100 * tol:.0f}-point window holds about {100 * best:.0f} % "
                     "of the runs" + (" — the target of 9 in 10 asks for less noise than the data leave at this "
                                      "mesh's resolution." if best < 0.9 else "."))
    refined = [run for run in seeds.runs if run.refinement is not None]
    if refined:
        supported = sum(run.refinement["p_value"] < 0.05 for run in refined)
        kept = sum(any(run.refinement["added_nodes"].values()) for run in refined)
        lines.append(f"- coarse-to-fine: a refinement was made in {len(refined)} of {len(seeds.runs)} runs and kept in "
                     f"{kept}; its misfit drop exceeds "
                     f"chance (p < 0.05) in {supported} of them (about {0.05 * len(refined):.1f} expected if the "
                     "refinement fits noise only): " + ("the data support the refined fields." if supported > 0.5 * len(refined)
                                                          else "at the stated accuracy the data do not, as a rule, "
                                                               "tell the refined fields from the coarse ones."))
    uncovered = [row for row in seeds.peak_rows()
                 if row["bending_secondary_uncovered"] + row["torsion_secondary_uncovered"]]
    if uncovered:
        lines.append(f"- secondary losses above 10 % beyond twice their posterior std in {len(uncovered)} of "
                     f"{len(seeds.runs)} runs: " + "; ".join(
                         f"seed {row['seed']}: " + ", ".join(
                             text for prop in ("bending", "torsion")
                             for text in [f"{prop} {part}" for part in row[f"{prop}_secondary"].split("; ")
                                          if "significant" in part]) for row in uncovered)
                     + ". Elsewhere the secondary losses lie within their bands (noise can make them).")
    else:
        lines.append("- no run has a secondary loss above 10 % beyond twice its posterior std.")
    return lines
