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
both stages are finally refined together.

Paper data: the five and four frequencies of the paper's Table 2, with no shapes
(:mod:`frfdd.studies.z24_paper`).  Many realisations of the noise: :mod:`frfdd.studies.z24_seeds`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from frfdd.dynamics.modes import normal_modes
from frfdd.structures import z24
from frfdd.structures.z24_states import BridgeSetup, BridgeState, bridge_state
from frfdd.io.tables import write_table
from frfdd.studies.z24_paper import PaperUpdate, run_paper_update
from frfdd.studies.z24_refinement import CoarseToFine, run_coarse_to_fine
from frfdd.studies.z24_settings import Z24StudySettings, check_seed_count
from frfdd.studies.z24_weights import DISCREPANCY, FIXED, settle_sequential_weight
from frfdd.studies.z24_stages import (
    FIELD_GRID,
    PROPERTIES,
    VERTICAL_MODES,
    StageResult,
    damage_peaks,
    run_stage,
    simulated_modes,
    joint_uncertainty,
    posterior_accuracy,
    run_joint,
    stage_uncertainty,
    upstream_jacobian,
)
from frfdd.updating import UniformFunction
from frfdd.updating.uncertainty import ParameterUncertainty

__all__ = [
    "Z24StudySettings",
    "BridgeSetup",
    "BridgeState",
    "StageResult",
    "reference_pattern",
    "crack_pattern",
    "bridge_state",
    "simulated_modes",
    "run_stage",
    "run_simulated_study",
    "run_paper_update",
    "run_z24_study",
    "SimulatedStudy",
    "PaperUpdate",
    "UniformFunction",
    "FIELD_GRID",
    "VERTICAL_MODES",
]


def _hat(x: np.ndarray, centre: float, half_width: float) -> np.ndarray:
    return np.clip(1.0 - np.abs(np.asarray(x, dtype=float) - centre) / half_width, 0.0, 1.0)


def reference_pattern(x: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Correction factors of the simulated as-built state relative to the initial model.

    ``a_E = −0.05 − 0.12 (hat(14 m) + hat(44 m))`` (bending 5 % stiffer everywhere and up to
    17 % above the piers, hats of ±7 m) and ``a_G = 0.08`` (torsion 8 % softer).  Negative
    ``a`` is a stiffening, as ``X = X₀ (1 − a)``.  The uniform parts reach the abutments, where
    the damage functions are held at zero: the truth is not exactly representable, as a real
    bridge's would not be, and stage 1 is biased near the ends.
    """
    x = np.asarray(x, dtype=float)
    piers = sum(_hat(x, px, 7.0) for px in z24.PIER_X)
    return -0.05 - 0.12 * piers, np.full(x.shape, 0.08)


def crack_pattern(x: Sequence[float], settings: Z24StudySettings | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Losses of the simulated crack zone relative to the as-built state, ``(d_E, d_G)``."""
    s = settings or Z24StudySettings()
    taper = _hat(x, s.crack_centre, s.crack_half_width)
    return s.bending_loss * taper, s.torsion_loss * taper


@dataclass(frozen=True, eq=False)
class SimulatedStudy:
    """The simulated two-stage study: truths, measured data, both stages, damage peaks, posteriors.

    Attributes
    ----------
    reference_truth, damaged_truth
        The truths.
    stage1, stage2
        The two stages.
    peaks, true_peaks
        Identified and true largest losses (fractions) and their positions (m).
    uncertainty1, uncertainty2
        Posterior of each stage's parameters (stage 2's with stage 1's error propagated).
    band
        ``"E"`` / ``"G"`` → posterior standard deviation of the identified loss on
        :data:`~frfdd.studies.z24_stages.FIELD_GRID` (fraction).
    sequential
        With ``settings.joint``: the two stages as fitted one after the other, before the joint
        refinement (``stage1``/``stage2`` are then the refined ones); else None.
    refinement
        With ``settings.refine_levels``: the coarse-to-fine stage 2 (its coarse fits, the
        significant losses and the nodes added); ``sequential[1]`` and ``stage2`` are on its
        final mesh.  Else None.
    """

    reference_truth: BridgeState
    damaged_truth: BridgeState
    stage1: StageResult
    stage2: StageResult
    peaks: dict
    true_peaks: dict
    uncertainty1: ParameterUncertainty | None = None
    uncertainty2: ParameterUncertainty | None = None
    band: dict | None = None
    sequential: tuple[StageResult, StageResult] | None = None
    refinement: CoarseToFine | None = None


def run_simulated_study(settings: Z24StudySettings | None = None, *, bridge: BridgeSetup | None = None,
                        progress: Callable[[str], None] | None = None) -> SimulatedStudy:
    """Stage 1 (reference, 16 unknowns) and stage 2 (damaged, 14 unknowns) on simulated data.

    The damage identified in stage 2 is relative to the stage-1 model; the truth's is relative
    to the as-built truth, so the two compare directly (``peaks`` vs ``true_peaks``).  ``bridge``
    defaults to the default bridge model.
    """
    s = settings or Z24StudySettings()
    bridge = bridge or BridgeSetup()
    x = bridge.centres
    a_E, a_G = reference_pattern(x)
    reference = bridge.state(a_E, a_G, {"K_vp": s.true_K_vp, "K_ha": s.true_K_ha}, name="as-built truth")
    d_E, d_G = crack_pattern(x, s)
    damaged = bridge.state(1 - (1 - a_E) * (1 - d_E), 1 - (1 - a_G) * (1 - d_G), reference.soil, name="damaged truth")
    initial = bridge.initial_state()
    noise = dict(freq_noise=s.freq_noise, shape_noise=s.shape_noise)
    measured_reference = simulated_modes(reference.system, bridge.observation, 5, rng=np.random.default_rng(s.seed), **noise)
    measured_damaged = simulated_modes(damaged.system, bridge.observation, VERTICAL_MODES, rng=np.random.default_rng(s.seed + 1),
                                       **noise)
    if progress:
        progress("bridge, simulated stage 1: 5 modes, up to 16 unknowns (7 E + 7 G functions, K_vp, K_ha)")
    stage1 = run_stage(bridge, initial, measured_reference, update_soil=True, settings=s, name="stage 1",
                       weight_rule=FIXED, progress=progress)
    if progress:
        progress("bridge, simulated stage 2: 4 vertical modes, up to 14 unknowns")
    stage2 = run_stage(bridge, stage1.state, measured_damaged, update_soil=False, settings=s, name="stage 2",
                       weight_rule=FIXED, progress=progress)
    if s.weight_rule == DISCREPANCY:
        if progress:
            progress("bridge, simulated stages 1 + 2: the shape weight from the data (variance components)")
        stage1, stage2 = settle_sequential_weight(bridge, stage1, stage2, measured_reference, measured_damaged, s,
                                                  progress=progress)
    refinement = None
    if s.refine_levels:
        if progress:
            progress("bridge, simulated stage 2: coarse-to-fine damage functions where the loss is significant")
        refinement = run_coarse_to_fine(bridge, stage1, stage2, measured_damaged, s, progress=progress)
        stage2 = refinement.stage
    sequential = None
    if s.joint:
        if progress:
            progress("bridge, simulated stages 1 + 2 refined jointly")
        sequential = (stage1, stage2)
        stage1, stage2, joint = run_joint(bridge, stage1, stage2, s, progress=progress)
        uncertainty1, uncertainty2 = joint_uncertainty(stage1, stage2, joint, s)
    else:
        uncertainty1 = stage_uncertainty(stage1, s)
        uncertainty2 = stage_uncertainty(stage2, s, upstream=(upstream_jacobian(bridge, stage1, stage2),
                                                              uncertainty1))
    band = {prop: uncertainty2.field_std(stage2.fields[prop].field_matrix(FIELD_GRID), stage2.columns(prop))
            for prop in PROPERTIES}
    true_peaks = {"bending_peak_x": s.crack_centre, "bending_peak": s.bending_loss,
                  "torsion_peak_x": s.crack_centre, "torsion_peak": s.torsion_loss}
    return SimulatedStudy(reference, damaged, stage1, stage2, damage_peaks(stage2), true_peaks, uncertainty1,
                          uncertainty2, band, sequential, refinement)


def _band_at(study: SimulatedStudy, prop: str) -> float:
    """The posterior std of the identified loss at its peak (the peak lies on :data:`~frfdd.studies.z24_stages.FIELD_GRID`)."""
    x = study.peaks[f"{'bending' if prop == 'E' else 'torsion'}_peak_x"]
    return float(np.interp(x, FIELD_GRID, study.band[prop]))


def run_z24_study(output_dir: str | Path, settings: Z24StudySettings | None = None, *, seeds: int = 0,
                  progress: Callable[[str], None] | None = None) -> dict:
    """``frfdd study z24``: the initial-model check, the simulated two-stage study and the
    frequency-only update on the paper's data; writes tables (Markdown, CSV), plots and
    ``z24_report.md`` into ``output_dir``; returns a summary dict.

    ``seeds > 0`` adds the seeds study (:func:`frfdd.studies.z24_seeds.run_seeds_study`) on that
    many noise realisations: ``z24_seeds`` (per node), ``z24_seeds_peaks`` (per seed) and the
    band plot ``z24_seeds_bands.png``.  A ``seeds`` that is not an integer >= 0, or whose
    realisations do not fit in memory, is refused before any work
    (:func:`~frfdd.studies.z24_settings.check_seed_count`).
    """
    from frfdd.studies import z24_report as report

    check_seed_count(seeds, name="seeds")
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
        from frfdd.studies.z24_seeds import run_seeds_study

        say(f"bridge: seeds study, {seeds} realisations")
        seeds_study = run_seeds_study(s, seeds, bridge=bridge, progress=progress, first=simulated)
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
                      "bending_peak_std": _band_at(simulated, "E"), "torsion_peak_std": _band_at(simulated, "G"),
                      "shape_weight": float(simulated.stage2.problem.w_s),
                      "posterior_accuracy": posterior_accuracy(simulated.stage2, s)},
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
