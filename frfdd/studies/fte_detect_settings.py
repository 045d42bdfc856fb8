"""Settings and fixed tables of the truss detection study (``shared/specs/fte-study.md`` §3).

:class:`DetectionSettings` (every value checked at construction), the categories of Table 3,
the paper's Table 3 and the two sensor sets the detectors use.  Imported by
:mod:`frfdd.studies.fte_detectors` (the detectors' training and test sets),
:mod:`frfdd.studies.fte_detect` (the study) and :mod:`frfdd.studies.fte_detect_report`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from frfdd.settings_checks import (
    SettingCheck,
    check_settings,
    increasing_pair,
    integer_at_least,
    number_in,
)
from frfdd.structures import fte
from frfdd.structures.fte_rig import damage_labels

__all__ = ["CATEGORIES", "DetectionSettings", "PAPER_TABLE3", "SENSOR_SETS", "DETECTORS_PER_SENSOR_SET",
           "labels_bytes"]

#: The categories of Table 3, in table order.
CATEGORIES = ["undamaged", "50%", "100%", "double"]
#: The paper's Table 3 (configurations correct) and its overall % of tests.
PAPER_TABLE3 = {
    "curve-fit, 2 driving points": {"undamaged": "1/1", "50%": "16/32", "100%": "32/32", "double": "48/48",
                                    "overall_tests_pct": 92.6},
    "classifier, 2 driving points": {"undamaged": "1/1", "50%": "2/32", "100%": "31/32", "double": "45/48",
                                     "overall_tests_pct": 76.1},
}
#: The detectors' sensor sets: name → the (output, input) DOF pairs used (``None``: all 16 FRFs).
SENSOR_SETS = {"2 driving points": list(fte.DRIVING_POINTS), "16 FRFs": None}


#: The rules of :class:`DetectionSettings` (one per field).
_DETECTION_CHECKS: dict[str, SettingCheck] = {
    "sets_per_configuration": integer_at_least(1),
    "realisations": integer_at_least(1),
    "test_seed": integer_at_least(0),
    "training_seed": integer_at_least(0),
    "training_per_case": integer_at_least(2),  # the classifier's within-case scatter needs two samples
    "n_components": integer_at_least(1),
    "training_modulus_std": number_in(0.0),
    "training": SettingCheck("'physics' (variants of the updated model) or 'frf' (catalogue FRFs stretched, with noise)",
                             lambda v: v in ("physics", "frf")),
    "training_healthy": integer_at_least(2),
    "training_diagonal_std": number_in(0.0, 1.0, upper_open=True),
    "training_joint_std": number_in(0.0, 1.0, upper_open=True),
    "training_base_stiffness": increasing_pair(0.0),
    "training_damping_std": number_in(0.0, 1.0, upper_open=True),
    "false_alarm": number_in(0.0, 1.0, lower_open=True, upper_open=True),
    "baseline_pairs": integer_at_least(20),
    "n_jobs": integer_at_least(1),
    "configurations_per_task": integer_at_least(1),
    "shown_configuration": damage_labels(single=True),
}


#: Detectors of each sensor set that label every test set (curve fit, shift, three classifiers;
#: :func:`frfdd.studies.fte_detectors.train_detectors`).
DETECTORS_PER_SENSOR_SET = 5


def labels_bytes(settings: "DetectionSettings") -> float:
    """A lower bound of the memory the study's test sets hold, bytes: every detector's label of every
    set of every configuration on every draw (one reference, 8 B, each) and their true labels."""
    n_configurations = len(fte.damage_states())
    draws = settings.realisations + 1  # the default draw and the realisations
    detectors = DETECTORS_PER_SENSOR_SET * len(SENSOR_SETS)
    return 8.0 * n_configurations * settings.sets_per_configuration * (detectors * draws + 1)


def _check_test_set_memory(settings: "DetectionSettings") -> None:
    from frfdd.errors import ModelError
    from frfdd.resources import format_count, require_memory

    n_sets, k = settings.sets_per_configuration, settings.realisations
    require_memory(labels_bytes(settings),
                   f"{format_count(n_sets)} sets × {len(fte.damage_states())} configurations × {format_count(k + 1)} "
                   f"draws (the default one and {format_count(k)} realisations) × "
                   f"{DETECTORS_PER_SENSOR_SET * len(SENSOR_SETS)} detectors",
                   "use fewer sets (--sets, detection.sets_per_configuration) or realisations (--realisations)",
                   subject=f"detection.sets_per_configuration = {n_sets} with detection.realisations = {k}: keeping "
                           f"the test sets' labels", error=ModelError)


@dataclass(frozen=True)
class DetectionSettings:
    """Settings of the detection study.

    Attributes
    ----------
    sets_per_configuration
        Test sets per configuration in each draw of the as-built structure (the paper: 100 on its
        one structure, 11,300 in all).  The default, 20, spreads the paper's 100 over the five
        realisations to keep the study's time; ``sets_per_configuration=100, realisations=5`` is
        the full protocol of ``shared/specs/fte-study.md`` §3.
    realisations
        K, the independent realisations of the as-built structure (scatter and re-assembly
        seeds derived from the rig's, ``frfdd.studies.fte_realisations.realisation_draws``)
        over which every figure of Table 3 is reported as mean, min and a 95 % interval.  The
        rig's own draw (the *default draw*) is tested too, with as many sets, and reported as a
        detail outside the statistics.
    test_seed, training_seed
        Seeds of the test sets (of the default draw; each realisation derives its own) and of
        the classifier's training variability (independent).
    training
        ``"physics"``: the classifiers learn from variants of the updated model
        (:mod:`frfdd.structures.fte_variants`: member, joint, base, modulus, damping and noise
        variability, ranges below); ``"frf"``: from the catalogue's FRFs stretched for
        temperature and given noise (:func:`frfdd.detect.augment_log_magnitudes`).
    training_per_case
        Training samples per damaged configuration.
    training_healthy
        Training samples of the undamaged configuration (the healthy test's threshold is a
        quantile of theirs: at least ``1/false_alarm − 1``).
    n_components
        Dimensions of the classifier's feature space (the paper: 40).
    training_modulus_std
        Relative std of the common modulus factor (temperature and the update's accuracy).
    training_diagonal_std, training_joint_std
        Relative std of each diagonal's stiffness, and of each bay's longerons and level's battens.
    training_base_stiffness
        ``(low, high)`` of the log-uniform base-spring stiffness, N/m (rotational × 1e-3 m²/rad).
    training_damping_std
        Relative std of each modal damping ratio.
    false_alarm
        α of the healthy test of the healthy-first classifiers (healthy training variants called damaged)
        and of the baseline change test of the baseline-checked classifiers.
    baseline_pairs
        Healthy model variants measured twice that calibrate the baseline change test (half set
        each feature's scale, half the threshold).
    n_jobs
        Worker processes for the test sets.
    configurations_per_task
        Configurations per parallel task.
    shown_configuration
        Configuration whose first test set is drawn on the 3-D truss.

    Raises
    ------
    ModelError
        At construction (also by :meth:`with_values` and ``dataclasses.replace``), for a value
        out of its range: the message names it as ``detection.<name>``, with the value and the range;
        or when the test sets and realisations multiply out beyond the memory
        (``labels_bytes``, ``frfdd.resources``).
    """

    sets_per_configuration: int = 20
    realisations: int = 5
    test_seed: int = 1000
    training_seed: int = 2000
    training_per_case: int = 30
    n_components: int = 120
    training_modulus_std: float = 0.005
    training: str = "physics"
    training_healthy: int = 400
    training_diagonal_std: float = 0.12
    training_joint_std: float = 0.03
    training_base_stiffness: tuple[float, float] = (2e7, 1e9)
    training_damping_std: float = 0.15
    false_alarm: float = 0.01
    baseline_pairs: int = 600
    n_jobs: int = 2
    configurations_per_task: int = 8
    shown_configuration: str = "D3F1-50"

    def __post_init__(self) -> None:
        check_settings(self, "detection", _DETECTION_CHECKS)
        _check_test_set_memory(self)

    def with_values(self, **values) -> "DetectionSettings":
        """A copy with some settings replaced (validated like a new instance)."""
        return replace(self, **values)
