"""The study settings refuse bad values at construction, before any work, naming the setting.

Construction only: no study is run here.
"""

import sys
from dataclasses import fields, replace

import pytest

from frfdd.cli import main
from frfdd.errors import FrfddError, OptionError
from frfdd.structures import fte, fte_rig
from frfdd.structures.fte_rig import RigSettings
from frfdd.studies import fte as fte_study
from frfdd.studies import fte_detect, fte_update
from frfdd.studies.fte import FteStudySettings
from frfdd.studies.fte_detect import DetectionSettings
from frfdd.studies.fte_update import UpdateStudySettings
from frfdd.studies.z24 import Z24StudySettings

#: The bridge's rules, from the module that defines its settings class (wherever it lives).
_Z24_CHECKS = vars(sys.modules[Z24StudySettings.__module__])["_Z24_CHECKS"]

NAN = float("nan")
INF = float("inf")

#: (settings class, keyword arguments, fragment the message must hold)
MALFORMED = [
    # RigSettings: rig.<name>
    (RigSettings, {"noise": -0.01}, "rig.noise = -0.01: must be a finite number >= 0"),
    (RigSettings, {"noise": NAN}, "rig.noise = nan: must be a finite number >= 0"),
    (RigSettings, {"scatter_std": -0.03}, "rig.scatter_std = -0.03: must be a finite number >= 0"),
    (RigSettings, {"reassembly_std": -0.1}, "rig.reassembly_std = -0.1: must be a finite number >= 0"),
    (RigSettings, {"temperature_std": -0.002}, "rig.temperature_std = -0.002: must be a finite number >= 0"),
    (RigSettings, {"damping_std": INF}, "rig.damping_std = inf: must be a finite number >= 0"),
    (RigSettings, {"scatter_seed": -1}, "rig.scatter_seed = -1: must be an integer >= 0"),
    (RigSettings, {"reassembly_seed": 1.5}, "rig.reassembly_seed = 1.5: must be an integer >= 0"),
    (RigSettings, {"damping": (0.01, 1.0)}, "rig.damping = (0.01, 1.0): must be a sequence of ratios, each in [0, 1)"),
    (RigSettings, {"damping": (-0.01,)}, "rig.damping = (-0.01,): must be a sequence of ratios"),
    (RigSettings, {"damping": "0.01"}, "rig.damping = '0.01': must be a sequence of ratios"),
    (RigSettings, {"damping_beyond": 1.2}, "rig.damping_beyond = 1.2: must be a finite number in [0, 1)"),
    (RigSettings, {"n_avg": 1}, "rig.n_avg = 1: must be an integer >= 2"),
    (RigSettings, {"n_lines": 1}, "rig.n_lines = 1: must be an integer >= 2"),
    (RigSettings, {"n_lines": True}, "rig.n_lines = True: must be an integer >= 2"),
    (RigSettings, {"fmin": 0.0}, "rig.fmin = 0.0: must be a finite number > 0"),
    (RigSettings, {"fmin": 56.0, "fmax": 2.0}, "rig.fmin = 56.0, rig.fmax = 2.0: must satisfy fmin < fmax"),
    (RigSettings, {"fmin": 10.0, "fmax": 10.0}, "rig.fmin = 10.0, rig.fmax = 10.0: must satisfy fmin < fmax"),
    (RigSettings, {"base": "None"}, "rig.base = 'None': must be an instance of FlexibleBase or None"),
    (RigSettings, {"as_built": None}, "rig.as_built = None: must be an instance of Parameters"),
    # UpdateStudySettings: update.<name>
    (UpdateStudySettings, {"seed": -1}, "update.seed = -1: must be an integer >= 0"),
    (UpdateStudySettings, {"natural_std": 0.0}, "update.natural_std = 0.0: must be a finite number > 0"),
    (UpdateStudySettings, {"antiresonance_std": -0.01}, "update.antiresonance_std = -0.01: must be a finite number > 0"),
    (UpdateStudySettings, {"frequency_only_weight": 0}, "update.frequency_only_weight = 0: must be a finite number > 0"),
    (UpdateStudySettings, {"held_out": ("D2F1", "D9F9")}, "update.held_out = ('D2F1', 'D9F9'): must be configuration labels"),
    (UpdateStudySettings, {"held_out": "D2F1"}, "update.held_out = 'D2F1': must be configuration labels"),
    (UpdateStudySettings, {"tol": 0.0}, "update.tol = 0.0: must be a finite number > 0"),
    (UpdateStudySettings, {"max_iter": 0}, "update.max_iter = 0: must be an integer >= 1"),
    (UpdateStudySettings, {"rig": {"noise": 0.01}}, "update.rig = {'noise': 0.01}: must be an instance of RigSettings"),
    # DetectionSettings: detection.<name>
    (DetectionSettings, {"n_jobs": 0}, "detection.n_jobs = 0: must be an integer >= 1"),
    (DetectionSettings, {"n_jobs": -1}, "detection.n_jobs = -1: must be an integer >= 1"),
    (DetectionSettings, {"sets_per_configuration": 0}, "detection.sets_per_configuration = 0: must be an integer >= 1"),
    (DetectionSettings, {"realisations": 0}, "detection.realisations = 0: must be an integer >= 1"),
    (DetectionSettings, {"realisations": 2.5}, "detection.realisations = 2.5: must be an integer >= 1"),
    (DetectionSettings, {"realisations": True}, "detection.realisations = True: must be an integer >= 1"),
    (DetectionSettings, {"realisations": "5"}, "detection.realisations = '5': must be an integer >= 1"),
    (DetectionSettings, {"test_seed": -5}, "detection.test_seed = -5: must be an integer >= 0"),
    (DetectionSettings, {"training_seed": "1"}, "detection.training_seed = '1': must be an integer >= 0"),
    (DetectionSettings, {"training_per_case": 1}, "detection.training_per_case = 1: must be an integer >= 2"),
    (DetectionSettings, {"n_components": 0}, "detection.n_components = 0: must be an integer >= 1"),
    (DetectionSettings, {"training_modulus_std": -0.002},
     "detection.training_modulus_std = -0.002: must be a finite number >= 0"),
    (DetectionSettings, {"configurations_per_task": 0}, "detection.configurations_per_task = 0: must be an integer >= 1"),
    (DetectionSettings, {"shown_configuration": "D3F9-50"},
     "detection.shown_configuration = 'D3F9-50': must be a configuration label"),
    # FteStudySettings: its sections
    (FteStudySettings, {"update": RigSettings()}, "update = RigSettings("),
    (FteStudySettings, {"detection": None}, "detection = None: must be an instance of DetectionSettings"),
    # Z24StudySettings: the field name (``frfdd study z24 --set NAME=VALUE``)
    (Z24StudySettings, {"seed": -1}, "seed = -1: must be an integer >= 0"),
    (Z24StudySettings, {"freq_noise": -0.007}, "freq_noise = -0.007: must be a finite number >= 0"),
    (Z24StudySettings, {"shape_noise": NAN}, "shape_noise = nan: must be a finite number >= 0"),
    (Z24StudySettings, {"shape_weight": -0.1}, "shape_weight = -0.1: must be 'noise' or a finite number >= 0"),
    (Z24StudySettings, {"n_damage_elements": 1}, "n_damage_elements = 1: must be an integer >= 2"),
    (Z24StudySettings, {"crack_centre": 80.0}, "crack_centre = 80.0: must be a finite number in [0, 58]"),
    (Z24StudySettings, {"crack_half_width": 0.0}, "crack_half_width = 0.0: must be a finite number > 0"),
    (Z24StudySettings, {"bending_loss": 1.0}, "bending_loss = 1.0: must be a finite number in [0, 1)"),
    (Z24StudySettings, {"torsion_loss": -0.24}, "torsion_loss = -0.24: must be a finite number in [0, 1)"),
    (Z24StudySettings, {"true_K_vp": 0.0}, "true_K_vp = 0.0: must be a finite number > 0"),
    (Z24StudySettings, {"true_K_ha": -145e6}, "true_K_ha = -145000000.0: must be a finite number > 0"),
    (Z24StudySettings, {"upper": 1.0}, "upper = 1.0: must be a finite number < 1"),
    (Z24StudySettings, {"lower": 0.9}, "lower = 0.9, upper = 0.9: must satisfy lower < upper"),
    (Z24StudySettings, {"lower": 0.5, "upper": 0.2}, "lower = 0.5, upper = 0.2: must satisfy lower < upper"),
    (Z24StudySettings, {"soil_bounds": (5.0, 0.2)}, "soil_bounds = (5.0, 0.2): must be two finite numbers (low, high)"),
    (Z24StudySettings, {"soil_bounds": (0.0, 5.0)}, "with 0 < low < high"),
    (Z24StudySettings, {"soil_bounds": (0.2,)}, "soil_bounds = (0.2,): must be two finite numbers"),
    (Z24StudySettings, {"max_iter": 0}, "max_iter = 0: must be an integer >= 1"),
    (Z24StudySettings, {"paper_tikhonov": -0.03}, "paper_tikhonov = -0.03: must be a finite number >= 0"),
]


def _case_id(case) -> str:
    kind, values, _ = case
    return f"{kind.__name__}-" + "-".join(values)


@pytest.mark.parametrize("kind, values, fragment", MALFORMED, ids=[_case_id(c) for c in MALFORMED])
def test_a_malformed_setting_is_refused_at_construction(kind, values, fragment):
    with pytest.raises(OptionError) as refused:
        kind(**values)
    assert fragment in str(refused.value)
    assert isinstance(refused.value, FrfddError) and isinstance(refused.value, ValueError)


#: A few cases of each class, for the copy paths.
SOME = [case for kind in (RigSettings, UpdateStudySettings, DetectionSettings, Z24StudySettings)
        for case in [c for c in MALFORMED if c[0] is kind][:3]]


@pytest.mark.parametrize("kind, values, fragment", SOME, ids=[_case_id(c) for c in SOME])
def test_replace_and_with_values_are_checked_too(kind, values, fragment):
    valid = kind()
    with pytest.raises(OptionError, match="must"):
        replace(valid, **values)
    with pytest.raises(OptionError) as refused:
        valid.with_values(**values)
    assert fragment in str(refused.value)


def test_there_are_enough_cases_and_every_class_has_some():
    assert len(MALFORMED) >= 40
    assert {kind for kind, _, _ in MALFORMED} == {RigSettings, UpdateStudySettings, DetectionSettings,
                                                  FteStudySettings, Z24StudySettings}


@pytest.mark.parametrize("kind, table", [(RigSettings, fte_rig._RIG_CHECKS),
                                         (UpdateStudySettings, fte_update._UPDATE_CHECKS),
                                         (DetectionSettings, fte_detect._DETECTION_CHECKS),
                                         (FteStudySettings, fte_study._FTE_CHECKS),
                                         (Z24StudySettings, _Z24_CHECKS)])
def test_every_field_has_a_rule(kind, table):
    assert list(table) == [f.name for f in fields(kind)]


def test_defaults_and_quick_settings_are_valid():
    for settings in (RigSettings(), UpdateStudySettings(), DetectionSettings(), FteStudySettings(),
                     FteStudySettings.quick(), Z24StudySettings(), RigSettings(base=None, scatter_std=0.0)):
        assert replace(settings) == settings


def test_valid_values_are_normalised():
    rig = RigSettings(damping=[0.02, 0.03], n_lines=50, fmin=1)
    assert rig.damping == (0.02, 0.03) and rig.fmin == 1.0 and isinstance(rig.fmin, float)
    assert UpdateStudySettings(held_out=["D1F0"]).held_out == ("D1F0",)
    assert Z24StudySettings(soil_bounds=[0.5, 2]).soil_bounds == (0.5, 2.0)
    every = tuple(state.label for state in fte.damage_states())
    assert UpdateStudySettings(held_out=every).held_out == every


def _refused_by_the_command(argv, output, capsys):
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith("frfdd: ") and err.count("\n") == 1
    assert not output.exists()  # refused before any work: not even the output folder
    return err


@pytest.mark.parametrize("override, fragment", [
    ("detection.n_jobs=0", "detection.n_jobs = 0: must be an integer >= 1"),
    ("detection.sets_per_configuration=0", "detection.sets_per_configuration = 0: must be an integer >= 1"),
    ("detection.realisations=0", "detection.realisations = 0: must be an integer >= 1"),
    ("detection.training_per_case=1", "detection.training_per_case = 1: must be an integer >= 2"),
    ("rig.noise=-0.5", "rig.noise = -0.5: must be a finite number >= 0"),
    ("rig.fmin=60", "rig.fmin = 60.0, rig.fmax = 56.0: must satisfy fmin < fmax"),
    ("update.held_out=D2F1,D9F9", "update.held_out = ('D2F1', 'D9F9'): must be configuration labels"),
])
def test_the_truss_study_command_refuses_a_bad_setting_before_any_work(override, fragment, tmp_path, capsys):
    output = tmp_path / "out"
    err = _refused_by_the_command(["study", "fte", "--quick", "--set", override, "-o", str(output)], output, capsys)
    assert fragment in err


@pytest.mark.parametrize("value", ["0", "-2", "two", "1.5"])
def test_the_truss_study_command_refuses_a_bad_number_of_realisations(value, tmp_path, capsys):
    output = tmp_path / "out"
    with pytest.raises(SystemExit) as refused:
        main(["study", "fte", "--quick", "--realisations", value, "-o", str(output)])
    assert refused.value.code == 2
    err = capsys.readouterr().err
    assert "--realisations" in err and value in err
    assert not output.exists()


def test_the_realisations_option_and_setting_reach_the_detection_settings():
    from frfdd.cli import _apply_overrides

    assert DetectionSettings().realisations == 5 and DetectionSettings().sets_per_configuration == 20
    assert FteStudySettings.quick().detection.realisations == 2
    assert _apply_overrides(FteStudySettings(), ["detection.realisations=3"]).detection.realisations == 3


def test_the_update_study_command_refuses_a_bad_rig_setting(tmp_path, capsys):
    output = tmp_path / "out"
    err = _refused_by_the_command(["study", "fte-update", "--n-avg", "1", "-o", str(output)], output, capsys)
    assert "rig.n_avg = 1: must be an integer >= 2" in err


def test_the_bridge_study_command_refuses_a_bad_setting(tmp_path, capsys):
    output = tmp_path / "out"
    err = _refused_by_the_command(["study", "z24", "--set", "shape_weight=-1", "-o", str(output)], output, capsys)
    assert "shape_weight = -1.0: must be 'noise' or a finite number >= 0" in err
