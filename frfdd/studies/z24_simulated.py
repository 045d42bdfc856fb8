"""The simulated two-stage study of the bridge (truth known): the truths, the noisy data, both
stages, the coarse-to-fine refinement, the joint refinement and the posteriors.

Its pieces and their order are described in :mod:`frfdd.studies.z24`, which re-exports
:func:`run_simulated_study`, :class:`SimulatedStudy`, :func:`reference_pattern` and
:func:`crack_pattern`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.structures import z24
from frfdd.structures.z24_states import BridgeSetup, BridgeState
from frfdd.studies.z24_refinement import CoarseToFine, run_coarse_to_fine
from frfdd.studies.z24_settings import Z24StudySettings
from frfdd.studies.z24_stages import (
    FIELD_GRID,
    PROPERTIES,
    VERTICAL_MODES,
    StageResult,
    damage_peaks,
    joint_uncertainty,
    run_joint,
    run_stage,
    simulated_modes,
    stage_uncertainty,
    upstream_jacobian,
)
from frfdd.studies.z24_weights import settle_sequential_weight
from frfdd.updating.trust_region import TrustRegionResult
from frfdd.updating.uncertainty import ParameterUncertainty
from frfdd.updating.variance_weights import DISCREPANCY, FIXED

__all__ = ["SimulatedStudy", "band_at", "crack_pattern", "reference_pattern", "run_simulated_study"]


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
    """Losses of the simulated damaged state relative to the as-built state, ``(d_E, d_G)``: the
    crack zone and, with ``secondary_bending_loss``, a secondary bending loss (its own taper)."""
    s = settings or Z24StudySettings()
    taper = _hat(x, s.crack_centre, s.crack_half_width)
    d_E, d_G = s.bending_loss * taper, s.torsion_loss * taper
    if s.secondary_bending_loss:
        d_E = 1.0 - (1.0 - d_E) * (1.0 - s.secondary_bending_loss * _hat(x, s.secondary_centre, s.secondary_half_width))
    return d_E, d_G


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
    joint
        With ``settings.joint``: the joint trust-region result (parameters ``p₁`` then ``p₂``,
        its Jacobian ``[[J₁, 0], [J₂₁, J₂]]``); else None.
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
    joint: TrustRegionResult | None = None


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
    sequential = joint = None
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
                          uncertainty2, band, sequential, refinement, joint)


def band_at(study: SimulatedStudy, prop: str) -> float:
    """The posterior std of the identified loss at its peak (the peak lies on :data:`~frfdd.studies.z24_stages.FIELD_GRID`)."""
    x = study.peaks[f"{'bending' if prop == 'E' else 'torsion'}_peak_x"]
    return float(np.interp(x, FIELD_GRID, study.band[prop]))


