"""The truss updating study (``shared/specs/fte-study.md`` §2; the paper's Tables 1–2, Figs 3–5).

One measured undamaged set from the virtual rig → identified natural frequencies (with
shapes at the sensors), damping and antiresonances → the antiresonant update (naturals +
antiresonances) and the frequency-only update (naturals, ``W_θθ × 30``) of the analyst's
clamped model → the FRF log-magnitude cost (eq 10) on the data used and on held-out data
(the input-2 column and damaged configurations).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from frfdd.detect.curve_fit import log_magnitude_misfit
from frfdd.dynamics import FRF, ModalDamping, frf, modes
from frfdd.measure import identify_antiresonances, identify_modes
from frfdd.studies.tables import markdown_table, write_table
from frfdd.structures import fte
from frfdd.structures.fte_parametric import FteParametricModel
from frfdd.settings_checks import (
    SettingCheck,
    check_settings,
    instance_of,
    integer_at_least,
    number_in,
)
from frfdd.structures.fte_rig import RigSettings, VirtualRig, damage_labels
from frfdd.updating import (
    AntiresonanceTarget,
    FrequencyTarget,
    Parameter,
    UpdateResult,
    pair_frequency_targets,
    penalty_update,
)

__all__ = ["UpdateStudySettings", "UpdateOutcome", "run_update_study", "frf_cost", "identified_targets", "model_frf"]

PAPER_COSTS = {"initial": 76.17, "non-AR": 13.59, "AR": 7.03}
PARAMETER_UNITS = {"E_L": "Pa", "I_batt": "m^4", "d_K": "m", "d_B": "m", "d_RB": "m", "d_TP": "m", "d_MP": "m"}


#: The rules of :class:`UpdateStudySettings` (one per field).
_UPDATE_CHECKS: dict[str, SettingCheck] = {
    "rig": instance_of(RigSettings),
    "seed": integer_at_least(0),
    "natural_std": number_in(0.0, lower_open=True),  # W_εε = 1/std²
    "antiresonance_std": number_in(0.0, lower_open=True),
    "frequency_only_weight": number_in(0.0, lower_open=True),
    "held_out": damage_labels(),
    "tol": number_in(0.0, lower_open=True),
    "max_iter": integer_at_least(1),
}


@dataclass(frozen=True)
class UpdateStudySettings:
    """Settings of the updating study (defaults from the spec).

    Attributes
    ----------
    rig
        The virtual test (:class:`~frfdd.structures.fte_rig.RigSettings`).
    seed
        Seed of the measured set used for the update (held-out sets use ``seed + 1``).
    natural_std, antiresonance_std
        Relative standard deviations of the data for ``W_εε``.
    frequency_only_weight
        Factor on ``W_θθ`` for the frequency-only update (the paper needed 30).
    held_out
        Damaged configurations (labels of :func:`frfdd.structures.fte.damage_states`) for the
        physical-correctness check.
    tol, max_iter
        Convergence of the penalty method (normalised step norm).

    Raises
    ------
    ModelError
        At construction (also by :meth:`with_values` and ``dataclasses.replace``), for a value
        out of its range: the message names it as ``update.<name>``, with the value and the range.
    """

    rig: RigSettings = field(default_factory=RigSettings)
    seed: int = 1
    natural_std: float = 0.005
    antiresonance_std: float = 0.01
    frequency_only_weight: float = 30.0
    held_out: tuple[str, ...] = ("D2F1", "D5F3-50", "D7F0+D7F2")
    tol: float = 1e-3
    max_iter: int = 20

    def __post_init__(self) -> None:
        check_settings(self, "update", _UPDATE_CHECKS)

    def with_values(self, **values) -> "UpdateStudySettings":
        """A copy with some settings replaced (validated like a new instance)."""
        return replace(self, **values)


@dataclass(frozen=True, eq=False)
class UpdateOutcome:
    """What the updating study hands on: its summary, the measured set, the AR model and its damping."""

    summary: dict
    measured: object
    ar_params: fte.Parameters
    ar_damping: ModalDamping


def frf_cost(measured: FRF, model: FRF) -> float:
    """Eq 10: ``Σ_j Σ_i (log10|H_e| − log10|H_m|)²`` over all lines and FRFs of ``measured``
    (:func:`frfdd.detect.curve_fit.log_magnitude_misfit`, the misfit of eq 11 too)."""
    measured.check_same_grid(model)
    model = model.select(measured.outputs, measured.inputs)
    return log_magnitude_misfit(measured.log_magnitude(), model.log_magnitude())


def identified_targets(measured, *, natural_std: float, antiresonance_std: float, fmin: float, fmax: float
                       ) -> tuple[list, list[FrequencyTarget], list[AntiresonanceTarget], list]:
    """Identify modes and the input-1 column's antiresonances; good ones become targets."""
    identified = [m for m in identify_modes(measured.frf, fmin=fmin, fmax=fmax) if m.quality == "good"]
    naturals = [FrequencyTarget(m.freq, natural_std, shape=m.shape(), dofs=list(fte.OUTPUTS),
                                label=f"mode {i + 1}") for i, m in enumerate(identified)]
    zeros, all_zeros = [], []
    for c, output in enumerate(fte.OUTPUTS):
        found = identify_antiresonances(measured.frf, output, fte.INPUTS[0], coherence=measured.coherence[:, c],
                                        fmin=fmin, fmax=fmax)
        all_zeros += found
        zeros += [AntiresonanceTarget(z.freq, output, fte.INPUTS[0], antiresonance_std) for z in found
                  if z.quality == "good"]
    return identified, naturals, zeros, all_zeros


def model_frf(params: fte.Parameters, lines: np.ndarray, damping_by_mode: np.ndarray, default_zeta: float,
              damage: fte.Damage | None = None) -> FRF:
    """Accelerances of the analyst's (clamped) model with identified damping by mode order."""
    system = fte.build(params, damage).assemble()
    model_modes = modes(system)
    return frf(system, lines, fte.INPUTS, fte.OUTPUTS, damping=ModalDamping(damping_by_mode, default=default_zeta),
               quantity="accelerance", modes=model_modes)


def _damping_for(params: fte.Parameters, naturals: Sequence[FrequencyTarget], identified) -> tuple[np.ndarray, float]:
    """Identified ζ placed on the model's modes by MAC pairing; unpaired modes get the mean ζ."""
    system = fte.build(params).assemble()
    model_modes = modes(system)
    pairs, _ = pair_frequency_targets(naturals, model_modes)
    mean = float(np.mean([m.zeta for m in identified])) if identified else 0.01
    zeta = np.full(max((p.model for p in pairs), default=-1) + 1, mean)
    for p in pairs:
        zeta[p.model] = identified[p.target].zeta
    return (zeta if zeta.size else np.array([mean])), mean


def run_update_study(output_dir: str | Path, settings: UpdateStudySettings | None = None,
                     progress: Callable[[str], None] | None = None) -> UpdateOutcome:
    """Run the updating study and write Tables 1–2, pairing tables, plots and ``update_summary.json``.

    Returns
    -------
    UpdateOutcome
        The summary (parameters, costs, iterations, times, counts), the measured set, and the
        antiresonant-updated parameters with their identified damping.
    """
    settings = settings or UpdateStudySettings()
    say = progress or (lambda message: None)
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    rig_settings = settings.rig
    say("[update 1/5] virtual test: one undamaged set")
    rig = VirtualRig(rig_settings)
    measured = rig.measure(fte.UNDAMAGED, 1, seed=settings.seed)[0]

    say("[update 2/5] identification: natural frequencies, damping, antiresonances")
    identified, naturals, zeros, all_zeros = identified_targets(
        measured, natural_std=settings.natural_std, antiresonance_std=settings.antiresonance_std,
        fmin=rig_settings.fmin, fmax=rig_settings.fmax)
    write_table([{"mode": i + 1, "freq_hz": m.freq, "freq_std_hz": m.freq_std, "zeta_pct": 100 * m.zeta,
                  "zeta_std_pct": 100 * m.zeta_std, "fit_error": m.fit_error} for i, m in enumerate(identified)],
                out / "identified_modes", "Identified modes (undamaged set)")
    write_table([{"output": z.output, "input": z.input, "freq_hz": z.freq, "freq_std_hz": z.freq_std,
                  "depth_decades": z.depth, "coherence": z.coherence, "quality": z.quality} for z in all_zeros],
                out / "identified_antiresonances", "Minima of |H|, input 1 column (good ones are update targets)")

    parameters = [Parameter(name, getattr(fte.INITIAL, name), fte.PARAMETER_STD[name],
                            lower=0.05 * getattr(fte.INITIAL, name), upper=3.0 * getattr(fte.INITIAL, name),
                            unit=PARAMETER_UNITS[name])
                  for name in fte.UPDATE_PARAMETERS]
    analyst = FteParametricModel()  # the clamped analyst's model, with exact matrix derivatives
    say(f"[update 3/5] antiresonant update: {len(naturals)} naturals + {len(zeros)} antiresonances")
    ar = penalty_update(analyst, parameters, naturals, zeros, tol=settings.tol, max_iter=settings.max_iter,
                        progress=lambda m: say("  AR " + m))
    say(f"[update 4/5] frequency-only update: {len(naturals)} naturals, W_θθ × {settings.frequency_only_weight:g}")
    nar = penalty_update(analyst, parameters, naturals, (), parameter_weight_scale=settings.frequency_only_weight,
                         tol=settings.tol, max_iter=settings.max_iter, progress=lambda m: say("  non-AR " + m))

    say("[update 5/5] FRF correlation on used and held-out data")
    models = {"initial": fte.INITIAL, "non-AR": fte.INITIAL.with_values(**nar.values),
              "AR": fte.INITIAL.with_values(**ar.values)}
    lines = rig.lines
    damping = {name: _damping_for(p, naturals, identified) for name, p in models.items()}
    H_models = {name: model_frf(p, lines, *damping[name]) for name, p in models.items()}
    input1, input2 = [fte.INPUTS[0]], [fte.INPUTS[1]]
    cost_rows = []
    for name, H in H_models.items():
        row = {"model": name,
               "input1_used": frf_cost(measured.frf.select(inputs=input1), H.select(inputs=input1)),
               "input2_held_out": frf_cost(measured.frf.select(inputs=input2), H.select(inputs=input2))}
        cost_rows.append(row)
    states = {s.label: s for s in fte.damage_states()}
    for label in settings.held_out:
        damaged = rig.measure(states[label], 1, seed=settings.seed + 1)[0]
        for row, (name, p) in zip(cost_rows, models.items()):
            H = model_frf(p, lines, *damping[name], damage=states[label])
            row[f"{label}_held_out"] = frf_cost(damaged.frf, H)
    for row in cost_rows:
        row["paper_input1"] = PAPER_COSTS[row["model"]]
    write_table(cost_rows, out / "table2_frf_cost", "Table 2: FRF log-magnitude cost (eq 10); lower is better")

    table1 = []
    for name in fte.UPDATE_PARAMETERS:
        table1.append({"parameter": name, "unit": PARAMETER_UNITS[name], "initial": getattr(fte.INITIAL, name),
                       "non_AR": nar.values[name], "AR": ar.values[name], "AR_posterior_std": ar.std[name],
                       "as_built_nominal": getattr(rig_settings.as_built, name),
                       "at_bound": _bound_flags(name, ar, nar)})
    write_table(table1, out / "table1_parameters",
                "Table 1: update parameters (the as-built values are nominal: the rig adds model-form error)")
    write_table(ar.pair_table(), out / "pairs_ar", "Antiresonant update: paired targets at the final iterate")
    write_table(nar.pair_table(), out / "pairs_non_ar", "Frequency-only update: paired targets at the final iterate")

    from frfdd.plot import plot_frf_overlay

    curves = {"measured": measured.frf, **{f"{k} model": v for k, v in H_models.items()}}
    for output in ("41:ux", "81:ux"):
        plot_frf_overlay(curves, output, fte.INPUTS[0], out / f"update_frf_{output.replace(':', '')}.png",
                         title=f"Measured vs models, H({output}, {fte.INPUTS[0]})")

    elapsed = time.perf_counter() - started
    costs = {row["model"]: {k: v for k, v in row.items() if k != "model"} for row in cost_rows}
    summary = {
        "settings": {"rig": rig_settings.as_dict(), "seed": settings.seed, "natural_std": settings.natural_std,
                     "antiresonance_std": settings.antiresonance_std,
                     "frequency_only_weight": settings.frequency_only_weight, "held_out": list(settings.held_out)},
        "measured_seed": measured.meta["seed"],
        "n_identified_modes": len(identified), "n_antiresonance_targets": len(zeros),
        "first_identified_hz": identified[0].freq if identified else None,
        "n_minima_found": len(all_zeros),
        "ar": _result_summary(ar), "non_ar": _result_summary(nar),
        "costs": costs, "paper_costs": PAPER_COSTS, "elapsed_s": elapsed,
    }
    (out / "update_summary.json").write_text(json.dumps(summary, indent=2, default=float))
    report = [
        "# FTE truss: antiresonant vs frequency-only update",
        "",
        f"Measured set seed {measured.meta['seed']}, noise ε = {rig_settings.noise:g}; "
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
        markdown_table(cost_rows, digits=2),
        "The input-2 column and the damaged configurations were not used in either update.",
        "",
        "The paper's costs come from its measured FRFs (its noise floor, damping and lines), these from the "
        "virtual rig's, so only the ratios between the rows compare: initial/non-AR/AR = "
        + _ratios([row["input1_used"] for row in cost_rows]) + " here, "
        + _ratios([PAPER_COSTS[row["model"]] for row in cost_rows]) + " in the paper.",
        "",
        "Lowest cost per column: " + "; ".join(
            f"{column}: {min(cost_rows, key=lambda r: r[column])['model']}"
            for column in cost_rows[0] if column not in ("model", "paper_input1")) + ".",
        "",
        f"Unpaired at the AR update's end: {', '.join(ar.unpaired) if ar.unpaired else 'none'}.",
        "",
        f"Run time {elapsed:.1f} s.",
    ]
    (out / "update_report.md").write_text("\n".join(report) + "\n")
    zeta, mean = damping["AR"]
    return UpdateOutcome(summary, measured, models["AR"], ModalDamping(zeta, default=mean))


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
