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
* stage 1: the five modes of the as-built truth, 16 unknowns (7 + 7 damage functions on
  8 damage elements, ends held, plus ``K_v,p`` and ``K_h,a``), from the initial model;
* stage 2: the four vertical modes (1, 3, 4, 5) of the damaged truth, 14 unknowns, from the
  stage-1 model (its E and G are the reference values).

Paper data: the five and four frequencies of the paper's Table 2, with no shapes.  See
:func:`run_paper_update` for what they can identify.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from frfdd.dynamics.mac import mac
from frfdd.dynamics.modes import modes as compute_modes
from frfdd.errors import ModelError
from frfdd.fe.model import ElementMatrices
from frfdd.structures import z24
from frfdd.settings_checks import (
    SettingCheck,
    SettingRelation,
    check_settings,
    increasing_pair,
    integer_at_least,
    number_in,
)
from frfdd.structures.z24_states import BridgeSetup, BridgeState, bridge_state
from frfdd.studies.tables import write_table
from frfdd.system import System
from frfdd.ties import best_assignment
from frfdd.updating import (
    DamageFunctions,
    MeasuredMode,
    ModalFitProblem,
    TrustRegionResult,
    UniformFunction,
    correction_model,
    trust_region_gauss_newton,
)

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
]

VERTICAL_MODES = (0, 2, 3, 4)  # the bending and bending-torsion modes among the first five
FIELD_GRID = np.linspace(0.0, sum(z24.SPANS), 581)  # m, where damage fields are evaluated and drawn

#: The rules of :class:`Z24StudySettings` (one per field).  Multipliers act as ``X = X₀ (1 − a)``,
#: so ``a`` (and a loss) must stay below 1.
_Z24_CHECKS: dict[str, SettingCheck] = {
    "seed": integer_at_least(0),
    "freq_noise": number_in(0.0),
    "shape_noise": number_in(0.0),
    "shape_weight": number_in(0.0),
    "n_damage_elements": integer_at_least(2),  # the outer nodes are held: two elements leave one free
    "crack_centre": number_in(0.0, sum(z24.SPANS)),
    "crack_half_width": number_in(0.0, lower_open=True),
    "bending_loss": number_in(0.0, 1.0, upper_open=True),
    "torsion_loss": number_in(0.0, 1.0, upper_open=True),
    "true_K_vp": number_in(0.0, lower_open=True),
    "true_K_ha": number_in(0.0, lower_open=True),
    "lower": number_in(upper=1.0, upper_open=True),
    "upper": number_in(upper=1.0, upper_open=True),
    "soil_bounds": increasing_pair(0.0),
    "max_iter": integer_at_least(1),
    "paper_tikhonov": number_in(0.0),
}
_Z24_RELATIONS = (SettingRelation(("lower", "upper"), "lower < upper", lambda s: s.lower < s.upper),)


@dataclass(frozen=True)
class Z24StudySettings:
    """Settings of the bridge study (SI; losses and noise as fractions).

    Attributes
    ----------
    seed
        Seed of the simulated noise (stage 1 uses it, stage 2 ``seed + 1``).
    freq_noise, shape_noise
        Relative frequency noise and shape noise (of the largest component), standard deviations.
    shape_weight
        ``w_s`` of eq 21 (frequencies have 1).
    n_damage_elements
        Damage elements over the girder; the outer nodes are held at zero.
    crack_centre, crack_half_width, bending_loss, torsion_loss
        The simulated crack zone: centre and taper half-width (m), peak losses.
    true_K_vp, true_K_ha
        Soil values of the as-built truth, N/m³.
    lower, upper
        Bounds on the damage-function multipliers (correction factors ``a``).
    soil_bounds
        Bounds on the soil factors ``K/K_start`` (the stage's starting values).
    max_iter
        Trust-region iteration limit per stage.
    paper_tikhonov
        Weight of the zero prior on all unknowns (multipliers and soil-factor changes) of both
        paper-data stages.

    Raises
    ------
    ModelError
        At construction (also by :meth:`with_values` and ``dataclasses.replace``), for a value
        out of its range: the message names the setting, the value and the range.
    """

    seed: int = 1
    freq_noise: float = 0.007
    shape_noise: float = 0.02
    shape_weight: float = 0.1
    n_damage_elements: int = 8
    crack_centre: float = 44.0
    crack_half_width: float = 6.0
    bending_loss: float = 0.35
    torsion_loss: float = 0.24
    true_K_vp: float = 157e6
    true_K_ha: float = 145e6
    lower: float = -0.5
    upper: float = 0.9
    soil_bounds: tuple[float, float] = (0.2, 5.0)
    max_iter: int = 60
    paper_tikhonov: float = 0.03

    def __post_init__(self) -> None:
        check_settings(self, "", _Z24_CHECKS, _Z24_RELATIONS)

    def with_values(self, **values) -> "Z24StudySettings":
        """A copy with some settings replaced."""
        unknown = set(values) - set(asdict(self))
        if unknown:
            raise ModelError(f"unknown bridge-study setting(s) {sorted(unknown)}; known: {sorted(asdict(self))}")
        return replace(self, **values)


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


def simulated_modes(system: System, C, count_or_index, *, freq_noise: float, shape_noise: float,
                    rng: np.random.Generator) -> list[MeasuredMode]:
    """Noisy "measured" modes of ``system`` on the grid ``C``: modes by index (or the first n)."""
    index = list(range(int(count_or_index))) if np.ndim(count_or_index) == 0 else [int(k) for k in count_or_index]
    true = compute_modes(system, n=max(index) + 1)
    measured = []
    for k in index:
        shape = np.asarray(C @ true.shapes[:, k]).ravel()
        noisy = shape + shape_noise * np.abs(shape).max() * rng.standard_normal(shape.size)
        measured.append(MeasuredMode(float(true.freqs[k] * (1.0 + freq_noise * rng.standard_normal())), noisy,
                                     label=f"mode {k + 1}"))
    return measured


@dataclass(frozen=True, eq=False)
class StageResult:
    """One updating stage: the solver's result, the updated state and the modal comparison.

    ``comparison`` rows: ``mode, measured_hz, before_hz, after_hz, before_error, after_error,
    mac_before, mac_after``.  ``cost_function`` evaluates the stage's ``½‖r‖²`` (prior included)
    at any parameter vector.
    """

    name: str
    result: TrustRegionResult
    names: list[str]
    state: BridgeState
    comparison: list[dict]
    functions: DamageFunctions
    cost_function: Callable[[np.ndarray], float] | None = None


def run_stage(bridge: BridgeSetup, start: BridgeState, measured: Sequence[MeasuredMode], *, update_soil: bool,
              settings: Z24StudySettings, name: str, shapes: bool = True, tikhonov: float = 0.0,
              functions: DamageFunctions | None = None,
              progress: Callable[[str], None] | None = None) -> StageResult:
    """Update the girder (and optionally the soil) from ``start`` to the measured modes.

    The reference values of the stage are ``start``'s: the identified multipliers ``p`` give
    ``X = X_start (1 − N p)``.  With ``tikhonov > 0`` the residual gains ``√w · p`` (a zero
    prior on the multipliers and on the soil factors' changes ``K/K_start − 1``).
    """
    functions = functions or bridge.functions(settings.n_damage_elements)
    parts = {prop: [ElementMatrices(em.dofs, (1.0 - a) * em.K, em.M) for em, a in zip(bridge.parts[prop], alpha)]
             for prop, alpha in (("E", start.a_E), ("G", start.a_G))}
    extra = {key: bridge.soil[key] * (start.soil[key] / getattr(bridge.params, key)) for key in bridge.soil} \
        if update_soil else {}
    linear, names = correction_model(start.system, parts, {"E": functions, "G": functions}, extra)
    problem = ModalFitProblem(linear, names, bridge.C, measured, shapes=shapes, shape_weight=settings.shape_weight)
    n_damage = 2 * functions.n_functions
    lower = np.r_[np.full(n_damage, settings.lower), np.full(len(extra), settings.soil_bounds[0] - 1.0)]
    upper = np.r_[np.full(n_damage, settings.upper), np.full(len(extra), settings.soil_bounds[1] - 1.0)]
    weight = np.full(len(names), np.sqrt(tikhonov))
    pairs_at: dict[bytes, list[dict]] = {}  # the pairing of every evaluated point, for the comparison

    def fun(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, J = problem(p)
        pairs_at[np.asarray(p, dtype=float).tobytes()] = problem.last["pairs"]
        if tikhonov > 0.0:
            return np.r_[r, weight * p], np.vstack([J, np.diag(weight)])
        return r, J

    p0 = np.zeros(len(names))
    result = trust_region_gauss_newton(fun, p0, lower=lower, upper=upper, radius=0.2, max_iter=settings.max_iter,
                                       ftol=1e-10,
                                       progress=(lambda line: progress(f"  {name}: {line}")) if progress else None)
    before, after = pairs_at[p0.tobytes()], pairs_at[result.p.tobytes()]
    n_f = functions.n_functions
    d_E = functions.corrections(result.p[:n_f])
    d_G = functions.corrections(result.p[n_f:n_damage])
    a_E = 1.0 - (1.0 - start.a_E) * (1.0 - d_E)
    a_G = 1.0 - (1.0 - start.a_G) * (1.0 - d_G)
    soil = dict(start.soil)
    for k, key in enumerate(extra):
        soil[key] = start.soil[key] * (1.0 + result.p[n_damage + k])
    state = bridge.state(a_E, a_G, soil, name=name)
    comparison = []
    for m, b, a in zip(measured, before, after):
        comparison.append({"mode": m.label, "measured_hz": m.freq, "before_hz": b["model_hz"], "after_hz": a["model_hz"],
                           "before_error": b["model_hz"] / m.freq - 1.0, "after_error": a["model_hz"] / m.freq - 1.0,
                           "mac_before": b["mac"], "mac_after": a["mac"]})

    def cost_function(p: np.ndarray) -> float:
        r, _ = fun(np.asarray(p, dtype=float))
        return 0.5 * float(r @ r)

    return StageResult(name, result, names, state, comparison, functions, cost_function)


def _damage_peak(functions, p: np.ndarray, grid: np.ndarray) -> dict:
    n = functions.n_functions
    bending, torsion = functions.field(p[:n], grid), functions.field(p[n:2 * n], grid)
    return {"bending_peak_x": float(grid[np.argmax(bending)]), "bending_peak": float(bending.max()),
            "torsion_peak_x": float(grid[np.argmax(torsion)]), "torsion_peak": float(torsion.max())}


@dataclass(frozen=True, eq=False)
class SimulatedStudy:
    """The simulated two-stage study: truths, measured data, both stages and the damage peaks."""

    reference_truth: BridgeState
    damaged_truth: BridgeState
    stage1: StageResult
    stage2: StageResult
    peaks: dict
    true_peaks: dict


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
    measured_reference = simulated_modes(reference.system, bridge.C, 5, rng=np.random.default_rng(s.seed), **noise)
    measured_damaged = simulated_modes(damaged.system, bridge.C, VERTICAL_MODES, rng=np.random.default_rng(s.seed + 1),
                                       **noise)
    if progress:
        progress("bridge, simulated stage 1: 5 modes, 16 unknowns (7 E + 7 G functions, K_vp, K_ha)")
    stage1 = run_stage(bridge, initial, measured_reference, update_soil=True, settings=s, name="stage 1",
                       progress=progress)
    if progress:
        progress("bridge, simulated stage 2: 4 vertical modes, 14 unknowns")
    stage2 = run_stage(bridge, stage1.state, measured_damaged, update_soil=False, settings=s, name="stage 2",
                       progress=progress)
    true_peaks = {"bending_peak_x": s.crack_centre, "bending_peak": s.bending_loss,
                  "torsion_peak_x": s.crack_centre, "torsion_peak": s.torsion_loss}
    return SimulatedStudy(reference, damaged, stage1, stage2, _damage_peak(stage2.functions, stage2.result.p, FIELD_GRID),
                          true_peaks)


def _paired_shapes(system: System, C, tracked: Sequence[np.ndarray], freqs: Sequence[float],
                   labels: Sequence[str]) -> list[MeasuredMode]:
    """Measured frequencies carrying ``system``'s shapes (on the grid) of the modes that best match
    (MAC) the ``tracked`` shapes: for pairing only, as no shapes were measured."""
    model_modes = compute_modes(system, n=len(tracked) + 6)
    observed = C @ model_modes.shapes
    macs = mac(np.column_stack(tracked), observed)
    partner = dict(best_assignment(macs))
    return [MeasuredMode(float(f), np.asarray(observed[:, partner[k]]).ravel(), label=label)
            for k, (f, label) in enumerate(zip(freqs, labels))]


@dataclass(frozen=True, eq=False)
class PaperUpdate:
    """The frequency-only update on the paper's Table 2.

    Attributes
    ----------
    reference
        Stage P1: uniform E and G factors and the two soil values from the five undamaged
        frequencies (4 unknowns).
    damaged
        Stage P2: 7 + 7 damage functions from the four damaged bending frequencies, with a
        zero prior of weight ``paper_tikhonov`` (14 unknowns, 4 data).
    mirror
        One bending and one torsion hat at the mesh node over each pier: node → stage result.
        On a bridge symmetric under a half-turn about the vertical axis through mid-span the
        two fit the frequencies equally well: frequencies cannot tell which pier settled.
    mirrored_cost
        P2's cost at its solution mirrored about mid-span (the E and G multipliers reversed):
        equal to P2's own cost, so P2's minimum has a mirror image and the pier it lands on is
        decided by round-off.
    """

    reference: StageResult
    damaged: StageResult
    mirror: dict
    mirrored_cost: float = float("nan")


def run_paper_update(settings: Z24StudySettings | None = None, *, bridge: BridgeSetup | None = None,
                     progress: Callable[[str], None] | None = None) -> PaperUpdate:
    """Frequency-only, regularised update on the paper's Table 2 frequencies (no shapes were published).

    The measured modes are paired with the model's by tracking the initial model's shapes
    (MAC), since the measured shapes are not available.  ``bridge`` defaults to the default
    bridge model.
    """
    s = settings or Z24StudySettings()
    bridge = bridge or BridgeSetup()
    n = bridge.centres.size
    initial = bridge.initial_state()
    initial_modes = compute_modes(initial.system, n=5)
    initial_shapes = [np.asarray(bridge.C @ initial_modes.shapes[:, k]).ravel() for k in range(5)]
    labels = [f"mode {k + 1}" for k in range(5)]
    undamaged = [MeasuredMode(float(f), shape, label=label)
                 for f, shape, label in zip(z24.PAPER_MEASURED_HZ["undamaged"], initial_shapes, labels)]
    if progress:
        progress("bridge, paper data P1: 5 frequencies, 4 unknowns (uniform E, uniform G, K_vp, K_ha), "
                 f"zero prior of weight {s.paper_tikhonov}")
    reference = run_stage(bridge, initial, undamaged, update_soil=True, settings=s, name="paper P1", shapes=False,
                          tikhonov=s.paper_tikhonov, functions=UniformFunction(n), progress=progress)
    damaged_modes = _paired_shapes(reference.state.system, bridge.C, [initial_shapes[k] for k in VERTICAL_MODES],
                                   [z24.PAPER_MEASURED_HZ["damaged"][k] for k in VERTICAL_MODES],
                                   [labels[k] for k in VERTICAL_MODES])
    if progress:
        progress(f"bridge, paper data P2: 4 frequencies, 14 unknowns, zero prior of weight {s.paper_tikhonov}")
    damaged = run_stage(bridge, reference.state, damaged_modes, update_soil=False, settings=s, name="paper P2",
                        shapes=False, tikhonov=s.paper_tikhonov, progress=progress)
    mirror = {}
    mesh = bridge.functions(s.n_damage_elements).nodes
    for pier in z24.PIER_X:
        index = int(np.argmin(np.abs(mesh - pier)))
        node = float(mesh[index])
        hat = DamageFunctions(bridge.centres, mesh, held_zero=[j for j in range(mesh.size) if j != index])
        mirror[node] = run_stage(bridge, reference.state, damaged_modes, update_soil=False, settings=s,
                                 name=f"paper P2, hat at {node:g} m", shapes=False, functions=hat)
    n_f = damaged.functions.n_functions
    mirrored = np.r_[damaged.result.p[:n_f][::-1], damaged.result.p[n_f:2 * n_f][::-1]]
    return PaperUpdate(reference, damaged, mirror, damaged.cost_function(mirrored))


def run_z24_study(output_dir: str | Path, settings: Z24StudySettings | None = None, *,
                  progress: Callable[[str], None] | None = None) -> dict:
    """``frfdd study z24``: the initial-model check, the simulated two-stage study and the
    frequency-only update on the paper's data; writes tables (Markdown, CSV), plots and
    ``z24_report.md`` into ``output_dir``; returns a summary dict.
    """
    from frfdd.studies import z24_report as report

    s = settings or Z24StudySettings()
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda message: None)
    started = time.perf_counter()
    bridge = BridgeSetup()
    initial_modes = compute_modes(bridge.system, n=8)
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
                      "K_ha": float(simulated.stage1.state.soil["K_ha"])},
        "paper": {"P1_max_frequency_error": max(abs(r["after_error"]) for r in paper.reference.comparison),
                  "P2_max_frequency_error": max(abs(r["after_error"]) for r in paper.damaged.comparison),
                  "mirror_costs": mirror_costs,
                  "P2_cost": paper.damaged.result.cost, "P2_mirrored_cost": paper.mirrored_cost,
                  "P1_converged": paper.reference.result.converged, "P2_converged": paper.damaged.result.converged,
                  "mirror_relative_difference": abs(mirror_costs[0] - mirror_costs[-1]) / max(mirror_costs)},
        "settings": asdict(s),
        "wall_time_s": time.perf_counter() - started,
    }
    report.write_report(out, summary, check, modal_rows, peaks, paper_rows, paper_params)
    (out / "z24_summary.json").write_text(json.dumps(summary, indent=2, default=float))
    say(f"bridge study done in {summary['wall_time_s']:.1f} s; report in {out / 'z24_report.md'}")
    return summary
