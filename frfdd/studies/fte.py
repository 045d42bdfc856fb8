"""The truss study, ``frfdd study fte``: sections 1–3 of ``shared/specs/fte-study.md``.

Stages: the analyst's (initial) model against the spec check, the
as-built structure with its model-form error (flexible base, diagonal scatter), their
modes paired by MAC, accelerances and antiresonances of the input-1 column, and then
the updating study (:mod:`frfdd.studies.fte_update`: virtual test, identification,
antiresonant and frequency-only updates, Tables 1–2), and the detection study
(:mod:`frfdd.studies.fte_detect`: catalogue of the updated model, test sets, detectors,
Table 3).

The study is a compute step and a report: :func:`compute_fte` returns an
:class:`FteStudyResult` (holding the update's and the detection's results) and writes
nothing; :func:`~frfdd.studies.fte_report.write_fte_report` writes every table, plot, catalogue
and summary of the three stages; :func:`~frfdd.studies.fte_report.run_fte_study` does both.
This module never imports its report.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from frfdd.moved import moved_names
from frfdd.dynamics import FRF, Antiresonances, ModalDamping, ModePairing, Modes, antiresonances, frf, modes, pair_modes
from frfdd.studies.fte_detect import (
    DetectionSettings,
    DetectionStudyResult,
    compute_detection,
    fit_longeron_modulus,
    study_draws,
)
from frfdd.studies.fte_test_sets import BackgroundSets
from frfdd.studies.fte_update import UpdateStudyResult, UpdateStudySettings, compute_update, frf_cost
from frfdd.studies.study_report import StudyReport
from frfdd.structures import fte
from frfdd.settings_checks import (
    SettingCheck,
    check_settings,
    instance_of,
)
from frfdd.structures.fte_rig import AS_BUILT_DAMPING, RigSettings, member_scatter

__all__ = ["FteStudySettings", "FteStudyResult", "compute_fte", "StudyReport"]

#: The rules of :class:`FteStudySettings`: its sections validate their own values.
_FTE_CHECKS: dict[str, SettingCheck] = {
    "update": instance_of(UpdateStudySettings),
    "detection": instance_of(DetectionSettings),
}


@dataclass(frozen=True)
class FteStudySettings:
    """Settings of the truss study (defaults from ``shared/specs/fte-study.md``).

    Attributes
    ----------
    update
        The updating study, which holds the virtual rig's settings.
    detection
        The detection study (catalogue of the AR-updated model, test sets, detectors).

    Raises
    ------
    OptionError
        At construction, if a section is not of its settings class (each section refuses its
        own bad values when it is built).
    """

    update: UpdateStudySettings = field(default_factory=UpdateStudySettings)
    detection: DetectionSettings = field(default_factory=DetectionSettings)

    def __post_init__(self) -> None:
        check_settings(self, "", _FTE_CHECKS)

    @classmethod
    def quick(cls) -> "FteStudySettings":
        """A reduced run for CI: 2 realisations, 3 test sets per configuration in each draw, 8 training
        samples per damaged configuration and 100 of the undamaged one."""
        return cls(detection=DetectionSettings(sets_per_configuration=3, realisations=2, training_per_case=8,
                                               training_healthy=100))

    @property
    def rig(self) -> RigSettings:
        return self.update.rig

    def with_values(self, **values) -> "FteStudySettings":
        """A copy with some sections replaced (validated like a new instance)."""
        return replace(self, **values)



@dataclass(frozen=True, eq=False)
class FteStudyResult:
    """Everything the truss study computed, and all its report needs.

    Attributes
    ----------
    settings
        The :class:`FteStudySettings` of the run.
    initial_modes
        Modes of the analyst's (initial, clamped) model.
    band_initial, band_as_built
        The modes of the initial model and of the noise-free as-built structure in the rig's band.
    pairing
        Their MAC pairing (threshold 0.7) on the DOFs the two models share.
    zeros
        Output label → ``(initial, as-built)`` antiresonances of ``H(output, input 1)`` in the band.
    H_initial, H_as_built
        Accelerances of the two on the rig's lines, with the as-built damping.
    cost_input1, cost_input2
        Eq 10 of the initial model against the noise-free as-built structure, per input column.
    update
        The updating study (:func:`~frfdd.studies.fte_update.compute_update`).
    calibration
        The calibration model (clamped, ``E_L`` fitted to the first identified frequency).
    detection
        The detection study (:func:`~frfdd.studies.fte_detect.compute_detection`) on the AR model.
    elapsed_s
        Wall time of the computation, s.
    """

    settings: FteStudySettings
    initial_modes: Modes
    band_initial: Modes
    band_as_built: Modes
    pairing: ModePairing
    zeros: dict[str, tuple[Antiresonances, Antiresonances]]
    H_initial: FRF
    H_as_built: FRF
    cost_input1: float
    cost_input2: float
    update: UpdateStudyResult
    calibration: fte.Parameters
    detection: DetectionStudyResult
    elapsed_s: float


def compute_fte(settings: FteStudySettings | None = None, progress: Callable[[str], None] | None = None, *,
                catalogue_dir: str | Path | None = None) -> FteStudyResult:
    """The truss study's numbers: spec check, as-built modes and antiresonances, update, detection.

    Nothing is written (unless ``catalogue_dir`` is given) and nothing is plotted; the numbers
    are those of :func:`~frfdd.studies.fte_report.run_fte_study`.

    Parameters
    ----------
    settings
        :class:`FteStudySettings` (defaults from the spec).
    progress
        Called with a short message at each stage (the stages of the update and of the detection indented).
    catalogue_dir
        Folder to build the detection's catalogues in as HDF5 files
        (:func:`~frfdd.studies.fte_detect.train_detectors`); ``None``: in memory.

    Returns
    -------
    FteStudyResult
    """
    settings = settings or FteStudySettings()
    say = progress or (lambda message: None)
    started = time.perf_counter()
    rig = settings.rig
    # the test sets do not depend on the model: one worker measures them while the model is updated and trained
    parallel = settings.detection.n_jobs > 1
    with BackgroundSets(study_draws(rig, settings.detection), settings.detection.sets_per_configuration,
                        enabled=parallel) as background:
        lines = fte.frequency_lines(rig.n_lines, rig.fmin, rig.fmax)

        say("[1/6] analyst's model: spec check")
        initial = fte.build(fte.INITIAL).assemble()
        initial_modes = modes(initial)

        say("[2/6] as-built structure (flexible base, diagonal scatter): modes paired by MAC")
        scatter = member_scatter(rig.scatter_seed, rig.scatter_std)
        as_built = fte.build(rig.as_built, base=rig.base, diagonal_modulus_factors=scatter).assemble()
        built_modes = modes(as_built)
        common = [d for d in initial.dofs if d in as_built.dofs]
        a, b = (m.select((m.freqs >= rig.fmin) & (m.freqs <= rig.fmax)) for m in (initial_modes, built_modes))
        pairing = pair_modes(a.at(common), b.at(common), threshold=0.7)

        say("[3/6] accelerances on the test lines and antiresonances of the input-1 column")
        damping_initial = ModalDamping(AS_BUILT_DAMPING, default=rig.damping_beyond)
        H_initial = frf(initial, lines, fte.INPUTS, fte.OUTPUTS, damping=damping_initial, quantity="accelerance",
                        modes=initial_modes)
        H_built = frf(as_built, lines, fte.INPUTS, fte.OUTPUTS, damping=damping_initial, quantity="accelerance",
                      modes=built_modes)
        zeros = {output: (antiresonances(initial, output, fte.INPUTS[0], rig.fmin, rig.fmax),
                          antiresonances(as_built, output, fte.INPUTS[0], rig.fmin, rig.fmax))
                 for output in fte.OUTPUTS}

        say("[4/6] FRF cost (eq 10) and plots")
        column1, column2 = [fte.INPUTS[0]], [fte.INPUTS[1]]
        cost_input1 = frf_cost(H_built.select(inputs=column1), H_initial.select(inputs=column1))
        cost_input2 = frf_cost(H_built.select(inputs=column2), H_initial.select(inputs=column2))

        say("[5/6] virtual test, identification, antiresonant and frequency-only updates")
        update = compute_update(settings.update, progress=lambda message: say("  " + message))
        say("[6/6] damage detection: catalogue of the AR model, test sets, detectors, Table 3")
        calibration = fit_longeron_modulus(update.first_identified_hz)
        detection = compute_detection(rig, update.ar_params, update.ar_damping, update.measured, settings.detection,
                                      progress=lambda message: say("  " + message), calibration_params=calibration,
                                      catalogue_dir=catalogue_dir, background=background)
    return FteStudyResult(settings, initial_modes, a, b, pairing, zeros, H_initial, H_built, cost_input1, cost_input2,
                          update, calibration, detection, time.perf_counter() - started)


#: Deprecated aliases of names the report module defines.
__getattr__ = moved_names(__name__, ("run_fte_study", "write_fte_report", "fte_summary", "SPEC_FREQUENCIES_HZ"),
                          "frfdd.studies.fte_report")
