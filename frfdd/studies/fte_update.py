"""The truss updating study (``shared/specs/fte-study.md`` §2; the paper's Tables 1–2, Figs 3–5).

One measured undamaged set from the virtual rig → identified natural frequencies (with
shapes at the sensors), damping and antiresonances → the antiresonant update (naturals +
antiresonances) and the frequency-only update (naturals, ``W_θθ × 30``) of the analyst's
clamped model → the FRF log-magnitude cost (eq 10) on the data used and on held-out data
(the input-2 column and damaged configurations).

The study is a compute step and a report: :func:`compute_update` returns an
:class:`UpdateStudyResult` and writes nothing;
:func:`~frfdd.studies.fte_update_report.write_update_report` writes its tables, plots and
``update_summary.json``; :func:`~frfdd.studies.fte_update_report.run_update_study` does both.
This module never imports its report.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from frfdd.moved import moved_names
from frfdd.detect.curve_fit import log_magnitude_misfit
from frfdd.dynamics import FRF, ModalDamping, frf, modes
from frfdd.measure import IdentifiedAntiresonance, IdentifiedMode, MeasuredFRF, identify_antiresonances, identify_modes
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
    paired_damping,
    penalty_update,
)

__all__ = ["UpdateStudySettings", "UpdateStudyResult", "compute_update", "UpdateOutcome", "frf_cost",
           "identified_targets", "model_frf", "PARAMETER_UNITS"]

#: Units of the update parameters.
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
    OptionError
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
    """Identified ζ placed on the model's modes (:func:`frfdd.updating.pairing.paired_damping`)."""
    return paired_damping(naturals, modes(fte.build(params).assemble()), [m.zeta for m in identified])


@dataclass(frozen=True, eq=False)
class UpdateStudyResult:
    """Everything the updating study computed, and all its report needs.

    Attributes
    ----------
    settings
        The :class:`UpdateStudySettings` of the run.
    measured
        The measured undamaged set used (:class:`~frfdd.measure.MeasuredFRF`).
    identified
        The identified modes of good quality (:class:`~frfdd.measure.IdentifiedMode`), in order.
    naturals, zeros
        The update targets: natural frequencies (with shapes) and antiresonances of the input-1 column.
    all_zeros
        Every minimum of ``|H|`` found in the input-1 column (the poor ones too).
    parameters
        The update parameters (initial values, std, bounds 0.05–3 × initial, units).
    ar, non_ar
        The antiresonant update and the frequency-only update (:class:`~frfdd.updating.UpdateResult`).
    models
        ``"initial"``, ``"non-AR"``, ``"AR"`` → the model's parameters.
    damping
        The same keys → ``(ζ by model mode, ζ of the other modes)``, identified ζ placed by MAC pairing.
    model_frfs
        The same keys → the model's accelerances on the rig's lines.
    costs
        The same keys → eq 10 on each column: ``input1_used``, ``input2_held_out`` and
        ``<label>_held_out`` for each held-out damaged configuration.
    elapsed_s
        Wall time of the computation, s.
    """

    settings: UpdateStudySettings
    measured: MeasuredFRF
    identified: list[IdentifiedMode]
    naturals: list[FrequencyTarget]
    zeros: list[AntiresonanceTarget]
    all_zeros: list[IdentifiedAntiresonance]
    parameters: list[Parameter]
    ar: UpdateResult
    non_ar: UpdateResult
    models: dict[str, fte.Parameters]
    damping: dict[str, tuple[np.ndarray, float]]
    model_frfs: dict[str, FRF]
    costs: dict[str, dict[str, float]]
    elapsed_s: float

    @property
    def ar_params(self) -> fte.Parameters:
        """The antiresonant-updated model."""
        return self.models["AR"]

    @property
    def ar_damping(self) -> ModalDamping:
        """Its identified damping (ζ by mode, the mean ζ beyond)."""
        zeta, mean = self.damping["AR"]
        return ModalDamping(zeta, default=mean)

    @property
    def first_identified_hz(self) -> float | None:
        """The first identified natural frequency, Hz (``None`` if no mode was identified)."""
        return self.identified[0].freq if self.identified else None

    def outcome(self, summary: dict) -> UpdateOutcome:
        """The :class:`UpdateOutcome` of this result with its ``summary``."""
        return UpdateOutcome(summary, self.measured, self.ar_params, self.ar_damping)


def compute_update(settings: UpdateStudySettings | None = None,
                   progress: Callable[[str], None] | None = None) -> UpdateStudyResult:
    """The updating study's numbers: one measured set, identification, both updates, eq 10 costs.

    Nothing is written and nothing is plotted; the numbers are those of
    :func:`~frfdd.studies.fte_update_report.run_update_study`.

    Parameters
    ----------
    settings
        :class:`UpdateStudySettings` (defaults from the spec).
    progress
        Called with the ``[update i/5]`` lines and the updates' iterations.

    Returns
    -------
    UpdateStudyResult
    """
    settings = settings or UpdateStudySettings()
    say = progress or (lambda message: None)
    started = time.perf_counter()
    rig_settings = settings.rig
    say("[update 1/5] virtual test: one undamaged set")
    rig = VirtualRig(rig_settings)
    measured = rig.measure(fte.UNDAMAGED, 1, seed=settings.seed)[0]

    say("[update 2/5] identification: natural frequencies, damping, antiresonances")
    identified, naturals, zeros, all_zeros = identified_targets(
        measured, natural_std=settings.natural_std, antiresonance_std=settings.antiresonance_std,
        fmin=rig_settings.fmin, fmax=rig_settings.fmax)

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
    costs: dict[str, dict[str, float]] = {}
    for name, H in H_models.items():
        costs[name] = {"input1_used": frf_cost(measured.frf.select(inputs=input1), H.select(inputs=input1)),
                       "input2_held_out": frf_cost(measured.frf.select(inputs=input2), H.select(inputs=input2))}
    states = {s.label: s for s in fte.damage_states()}
    for label in settings.held_out:
        damaged = rig.measure(states[label], 1, seed=settings.seed + 1)[0]
        for name, p in models.items():
            H = model_frf(p, lines, *damping[name], damage=states[label])
            costs[name][f"{label}_held_out"] = frf_cost(damaged.frf, H)
    return UpdateStudyResult(settings, measured, identified, naturals, zeros, all_zeros, parameters, ar, nar, models,
                             damping, H_models, costs, time.perf_counter() - started)


#: Deprecated aliases of names the report module defines.
__getattr__ = moved_names(__name__, ("run_update_study", "write_update_report", "update_summary", "PAPER_COSTS"),
                          "frfdd.studies.fte_update_report")
