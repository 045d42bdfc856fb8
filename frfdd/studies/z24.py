"""The bridge study (``shared/specs/z24-bridge.md``): two-stage damage-function updating of the
Z24-type bridge by trust-region Gauss–Newton, on simulated data and on the paper's frequencies.

Simulated study (truth known):

* *as-built (reference) truth* = the initial model with the reference pattern of
  :func:`reference_pattern` (stiffer above both piers, torsion 8 % softer) and the soil
  values the paper identified (``K_v,p = 157e6``, ``K_h,a = 145e6`` N/m³);
* *damaged truth* = the as-built state with a crack zone over the pier at 44 m
  (:func:`crack_pattern`: bending −35 %, torsion −24 %, tapering to zero 6 m either side);
* data: the truths' modes on the 148-quantity grid, frequencies with 0.7 % and shapes with
  2 % (of the largest component) Gaussian noise;
* stage 1: the five modes of the as-built truth, up to 16 unknowns (7 + 7 damage functions on
  8 damage elements, ends held, plus ``K_v,p`` and ``K_h,a``), from the initial model;
* stage 2: the four vertical modes (1, 3, 4, 5) of the damaged truth, up to 14 unknowns, from
  the stage-1 model (its E and G are the reference values).

Before each fit the damage functions the data cannot determine (Gauss–Markov standard
deviation above ``resolution``; the torsion hats over the side spans, see
:func:`frfdd.studies.z24_stages.select_functions`) are held at zero and reported as such;
after it the posterior covariance of the multipliers follows from the final Jacobian and the
data's stated accuracy, stage 1's error propagated into stage 2.  Stage 2 is then refined
coarse-to-fine (the paper's section 2.2, ``refine_levels``): the damage elements next to every
loss above ``refine_sigma`` posterior std are halved and stage 2 fitted again, a refined function
the data cannot determine being taken out again
(:func:`frfdd.studies.z24_refinement.run_coarse_to_fine`), and the refinement kept only if the data
support it (``refine_test``, on by default: its misfit drop must beat chance).  With ``joint``
both stages are finally refined together.  A family-wise test then asks whether any damage
function away from the crack shows a loss (:func:`frfdd.studies.z24_seeds.secondary_test`).
The generic pieces (the selection, the coupling of the stages, the weights from the data, the
refinement's support, the family-wise test) are library code in :mod:`frfdd.updating.staged`,
:mod:`frfdd.updating.variance_weights` and :mod:`frfdd.updating.familywise`.

Paper data: the five and four frequencies of the paper's Table 2, with no shapes
(:mod:`frfdd.studies.z24_paper`).  Many realisations of the noise: :mod:`frfdd.studies.z24_seeds`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

from frfdd.dynamics.modes import normal_modes
from frfdd.io.tables import write_table
from frfdd.structures import z24
from frfdd.structures.z24_states import BridgeSetup, BridgeState, bridge_state
from frfdd.studies import z24_report as report
from frfdd.studies.z24_paper import PaperUpdate, run_paper_update
from frfdd.studies.z24_seeds import run_seeds_study, secondary_test
from frfdd.studies.z24_settings import (
    Z24StudySettings,
    check_seed_count,
    check_worker_count,
)
from frfdd.studies.z24_simulated import (
    SimulatedStudy,
    band_at,
    crack_pattern,
    reference_pattern,
    run_simulated_study,
)
from frfdd.studies.z24_stages import (
    FIELD_GRID,
    VERTICAL_MODES,
    StageResult,
    damage_peaks,
    posterior_accuracy,
    run_stage,
    simulated_modes,
)
from frfdd.updating import UniformFunction

__all__ = [
    "FIELD_GRID",
    "VERTICAL_MODES",
    "BridgeSetup",
    "BridgeState",
    "PaperUpdate",
    "SimulatedStudy",
    "StageResult",
    "UniformFunction",
    "Z24StudySettings",
    "bridge_state",
    "crack_pattern",
    "reference_pattern",
    "run_paper_update",
    "run_simulated_study",
    "run_stage",
    "run_z24_study",
    "simulated_modes",
]


def run_z24_study(output_dir: str | Path, settings: Z24StudySettings | None = None, *, seeds: int = 0,
                  n_jobs: int = 1, progress: Callable[[str], None] | None = None) -> dict:
    """``frfdd study z24``: the initial-model check, the simulated two-stage study and the
    frequency-only update on the paper's data; writes tables (Markdown, CSV), plots and
    ``z24_report.md`` into ``output_dir``; returns a summary dict.

    ``seeds > 0`` adds the seeds study (:func:`frfdd.studies.z24_seeds.run_seeds_study`) on that
    many noise realisations: ``z24_seeds`` (per node), ``z24_seeds_peaks`` (per seed) and the
    band plot ``z24_seeds_bands.png``.  A ``seeds`` that is not an integer >= 0, or whose
    realisations do not fit in memory, is refused before any work
    (:func:`~frfdd.studies.z24_settings.check_seed_count`).  ``n_jobs``: worker processes of the
    seeds study (the results do not depend on it).
    """
    check_seed_count(seeds, name="seeds")
    check_worker_count(n_jobs)
    s = settings or Z24StudySettings()
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda message: None)
    started = time.perf_counter()
    bridge = BridgeSetup()
    initial_modes = normal_modes(bridge.system, n=8)
    check = z24.initial_check(bridge.system, initial_modes)
    write_table(check, out / "z24_initial_check", "Initial model: mode types and frequencies vs the paper's")
    say("bridge: initial check " + ", ".join(f"{r['model_hz']:.2f} Hz {r['type']}{'' if r['ok'] else ' (FAILS)'}"
                                            for r in check))
    simulated = run_simulated_study(s, bridge=bridge, progress=progress)
    modal_rows = report.stage_rows(simulated.stage1) + report.stage_rows(simulated.stage2)
    write_table(modal_rows, out / "z24_simulated_modes", "Simulated study: frequencies and MACs before/after")
    parameter_rows = report.parameter_rows(simulated.stage1, simulated.stage1.state) + \
        report.parameter_rows(simulated.stage2, simulated.stage1.state)
    soil_start = bridge.initial_soil
    write_table(parameter_rows, out / "z24_simulated_parameters", "Simulated study: identified parameters")
    peaks = [{"quantity": key, "identified": simulated.peaks[key], "truth": simulated.true_peaks[key]}
             for key in simulated.peaks]
    peaks += [{"quantity": f"{key} (stage 1)", "identified": float(simulated.stage1.state.soil[key]),
               "truth": float(simulated.reference_truth.soil[key])} for key in soil_start]
    write_table(peaks, out / "z24_simulated_damage", "Simulated study: identified damage vs truth")
    report.plot_distributions(simulated, out / "z24_stiffness.png")
    uncertainty = report.uncertainty_rows(simulated)
    write_table(uncertainty, out / "z24_simulated_uncertainty",
                "Simulated study: posterior std of the multipliers; functions the data cannot determine")
    found = report.findings(simulated, s)
    seeds_lines: list[str] = []
    seeds_counts = None
    if seeds:
        say(f"bridge: seeds study, {seeds} realisations")
        seeds_study = run_seeds_study(s, seeds, bridge=bridge, progress=progress, first=simulated, n_jobs=n_jobs)
        write_table(seeds_study.node_rows(), out / "z24_seeds",
                    f"Identified loss per damage-mesh node over {seeds} noise seeds")
        write_table(seeds_study.peak_rows(), out / "z24_seeds_peaks", f"Loss peaks per seed ({seeds} seeds)")
        report.plot_seed_bands(seeds_study, out / "z24_seeds_bands.png", single=simulated)
        seeds_lines = report.seeds_section(seeds_study)
        seeds_counts = seeds_study.counts()
    report.plot_modal_bars([simulated.stage1, simulated.stage2], out / "z24_simulated_modal.png",
                     "Simulated: frequency errors and MACs (cf. paper Figs 8-9)")
    paper = run_paper_update(s, bridge=bridge, progress=progress)
    paper_rows = report.stage_rows(paper.reference) + report.stage_rows(paper.damaged) + \
        [row for stage in paper.mirror.values() for row in report.stage_rows(stage)]
    write_table(paper_rows, out / "z24_paper_modes", "Paper data (frequencies only): before/after")
    paper_params = report.parameter_rows(paper.reference, paper.reference.state)
    for row in paper_params:
        if row["parameter"] not in soil_start:
            row["meaning"] = f"uniform: {row['parameter'][0]} × {1 - row['value']:.4f}"
    paper_params += report.parameter_rows(paper.damaged, paper.reference.state)
    paper_params += [{"stage": stage.name, "parameter": name, "value": float(value),
                      "meaning": f"cost {stage.result.cost:.6g}"}
                     for stage in paper.mirror.values() for name, value in zip(stage.names, stage.result.p)]
    write_table(paper_params, out / "z24_paper_parameters", "Paper data: identified parameters")
    report.plot_paper_fields(paper, out / "z24_paper_damage.png")
    report.plot_modal_bars([paper.reference, paper.damaged], out / "z24_paper_modal.png",
                     "Paper frequencies: errors before/after (MAC against the tracked model shapes)")
    mirror_costs = [stage.result.cost for stage in paper.mirror.values()]
    summary = {
        "initial_check_ok": all(r["ok"] for r in check),
        "initial_hz": [r["model_hz"] for r in check],
        "simulated": {**simulated.peaks,
                      "max_frequency_error_after": max(abs(r["after_error"]) for r in modal_rows),
                      "min_mac_after": min(r["mac_after"] for r in modal_rows),
                      "stage1_iterations": simulated.stage1.result.iterations,
                      "stage2_iterations": simulated.stage2.result.iterations,
                      "K_vp": float(simulated.stage1.state.soil["K_vp"]),
                      "K_ha": float(simulated.stage1.state.soil["K_ha"]),
                      "not_determined": [f"{stage.name}: {row['parameter']}" for stage in (simulated.stage1,
                                                                                     simulated.stage2)
                                         for row in stage.dropped if row.get("held") != "coarse"],
                      "refinements_not_resolved": [row["parameter"] for row in simulated.stage2.dropped
                                                   if row.get("held") == "coarse"],
                      "coarse_peaks": (damage_peaks(simulated.refinement.coarse[0])
                                       if simulated.refinement is not None and simulated.refinement.coarse else None),
                      "refined_nodes": simulated.refinement.refined if simulated.refinement is not None else None,
                      "bending_peak_std": band_at(simulated, "E"), "torsion_peak_std": band_at(simulated, "G"),
                      "shape_weight": float(simulated.stage2.problem.w_s),
                      "posterior_accuracy": posterior_accuracy(simulated.stage2, s),
                      "secondary_test": secondary_test(simulated.stage2, simulated.uncertainty2, s)},
        "seeds": seeds_counts,
        "paper": {"P1_max_frequency_error": max(abs(r["after_error"]) for r in paper.reference.comparison),
                  "P2_max_frequency_error": max(abs(r["after_error"]) for r in paper.damaged.comparison),
                  "mirror_costs": mirror_costs,
                  "P2_cost": paper.damaged.result.cost, "P2_mirrored_cost": paper.mirrored_cost,
                  "P1_converged": paper.reference.result.converged, "P2_converged": paper.damaged.result.converged,
                  "mirror_relative_difference": abs(mirror_costs[0] - mirror_costs[-1]) / max(mirror_costs)},
        "settings": asdict(s),
        "wall_time_s": time.perf_counter() - started,
    }
    report.write_report(out, summary, check, modal_rows, peaks, paper_rows, paper_params, uncertainty=uncertainty,
                        found=found, seeds=seeds_lines)
    (out / "z24_summary.json").write_text(json.dumps(summary, indent=2, default=float))
    say(f"bridge study done in {summary['wall_time_s']:.1f} s; report in {out / 'z24_report.md'}")
    return summary
