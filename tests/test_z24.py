"""The Z24-type bridge model and study (spec z24-bridge.md; bridge paper, eqs 2–3, 6–8, 14–21)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import frfdd as fd
from frfdd.cli import main
from frfdd.structures import z24
from frfdd.studies import z24 as study
from frfdd.updating import MeasuredMode, ModalFitProblem, correction_model

import z24_runs  # the bridge runs shared with test_z24_seeds (once per session)

ELEMENT = 58.0 / 8  # one damage element, m
LOCATED_8, COMPLETE_8 = 8, 6  # the slow test's floors (see its docstring)


@pytest.fixture(scope="module")
def bridge():
    return z24_runs.bridge()


def test_initial_model_meets_the_spec_check(bridge):
    modes = fd.modes(bridge.system, n=6)
    rows = z24.initial_check(bridge.system, modes)
    assert [r["type"] for r in rows] == list(z24.EXPECTED_TYPES)
    assert all(abs(r["deviation"]) <= 0.10 for r in rows), rows
    assert modes.freqs[5] > modes.freqs[4]  # a sixth mode above the fifth, not a near-repeated pair
    assert len(z24.girder_elements(bridge.model)) == 82
    np.testing.assert_allclose(z24.girder_x()[[0, 20, 62, 82]], [0.0, 14.0, 44.0, 58.0])


def test_unknown_bridge_parameter_is_named():
    with pytest.raises(fd.errors.ModelError, match="I_vertcal"):
        z24.BridgeParameters().with_values(I_vertcal=1.0)


def test_girder_parts_split_the_element_stiffness_into_bending_and_torsion(bridge):
    for k, eid in enumerate(z24.girder_elements(bridge.model)[::9]):
        element = bridge.model.element_matrices(eid)
        e_part, g_part = bridge.parts["E"][9 * k], bridge.parts["G"][9 * k]
        np.testing.assert_allclose(e_part.K + g_part.K, element.K, atol=1e-6 * np.abs(element.K).max())
        twist = [i for i, dof in enumerate(element.dofs) if bridge.system.dofs[dof][1] == "rx"]
        others = np.setdiff1d(np.arange(len(element.dofs)), twist)
        assert np.abs(g_part.K[np.ix_(others, others)]).max() <= 1e-9 * np.abs(g_part.K).max()


def test_soil_groups_and_corrections_equal_rebuilding_the_model(bridge):
    x = bridge.centres
    a_E, a_G = study.reference_pattern(x)
    state = bridge.state(np.zeros_like(x), np.zeros_like(x), {"K_vp": 157e6, "K_ha": 145e6})
    rebuilt = z24.build(z24.BridgeParameters(K_vp=157e6, K_ha=145e6)).assemble()
    assert abs(state.system.K - rebuilt.K).max() <= 1e-10 * abs(rebuilt.K).max()
    # uniform factors on E and G equal a model built with scaled moduli
    uniform = bridge.state(np.full_like(x, 0.1), np.full_like(x, -0.2), {"K_vp": 180e6, "K_ha": 200e6})
    scaled = z24.build(z24.BridgeParameters(E=0.9 * 37.5e9, G=1.2 * 16e9)).assemble()
    girder = [i for i, (node, _) in enumerate(scaled.dofs) if node < 1000]
    difference = (uniform.system.K - scaled.K)[np.ix_(girder, girder)]
    assert abs(difference).max() <= 1e-9 * abs(scaled.K).max()
    assert a_E.min() == pytest.approx(-0.17, abs=0.01) and np.all(a_G == 0.08)


def test_measurement_grid_has_148_quantities_with_sidelines_on_rigid_arms(bridge):
    C, labels = bridge.observation, bridge.labels
    assert C.shape == (148, bridge.system.n_dof) and len(labels) == 148
    assert sum(label.startswith("centre uz") for label in labels) == 39
    assert sum(label.startswith("centre uy") for label in labels) == 31
    node = int(np.argmin(np.abs(z24.girder_x() - 29.0)))
    for line, sign in (("side+", 1.0), ("side-", -1.0), ("centre", 0.0)):
        row = labels.index(f"{line} uz @ 29.00 m")
        assert C[row, bridge.system.index((node, "uz"))] == 1.0
        assert C[row, bridge.system.index((node, "rx"))] == pytest.approx(sign * z24.SIDELINE)
        assert C[row].nnz == (1 if sign == 0.0 else 2)


def test_full_residual_jacobian_matches_finite_differences(bridge):
    """Stage 1's 16 unknowns (7 + 7 damage functions, two soil groups) on all 148 grid quantities."""
    functions = bridge.functions(8)
    linear, names = correction_model(bridge.system, bridge.parts, {"E": functions, "G": functions}, bridge.soil)
    assert len(names) == 16
    truth = linear({name: 0.08 for name in names})
    true_modes = fd.modes(truth, n=5)
    measured = [MeasuredMode(true_modes.freqs[k], bridge.observation @ true_modes.shapes[:, k]) for k in range(5)]
    problem = ModalFitProblem(linear, names, bridge.observation, measured)
    p = np.random.default_rng(11).uniform(0.0, 0.1, len(names))
    r, J = problem(p)
    assert r.shape == (5 * 148,) and J.shape == (5 * 148, 16)
    # h = 1e-3: the sparse eigensolver's noise (~1e-9) over h stays below the O(h²) truncation;
    # measured: 1.0e-5 relative at h = 1e-3, growing as 1/h below it (1.4e-4 at 1e-4)
    h = 1e-3
    fd_jac = np.column_stack([(problem(p + h * e)[0] - problem(p - h * e)[0]) / (2 * h) for e in np.eye(len(p))])
    scale = np.abs(fd_jac).max()
    assert np.abs(J - fd_jac).max() < 3e-5 * scale
    rows = np.abs(fd_jac).max(axis=1) > 1e-2 * scale
    assert np.max(np.abs(J[rows] - fd_jac[rows]) / np.abs(fd_jac[rows]).max(axis=1, keepdims=True)) < 1e-3


@pytest.fixture(scope="module")
def simulated():
    return z24_runs.simulated(1)


def test_simulated_crack_zone_is_identified(simulated):
    """Done-when of the bridge issue, on seed 1 (0.7 % frequency, 2 % shape noise), default
    (maximum-likelihood weights, whitened shape ratios, coarse-to-fine damage functions, joint
    refinement; the shape weight from the misfit's variance components, 0.715): bending 38.4 %,
    torsion 25.7 %, both at 43.5 m (coarse mesh only: 38.4 % and 18.0 %; with w_s = 0.1 fixed, no
    whitening and the coarse mesh: 37.9 % and 23.0 %)."""
    peaks = simulated.peaks
    assert abs(peaks["bending_peak_x"] - 44.0) <= ELEMENT
    assert peaks["bending_peak"] == pytest.approx(0.35, abs=0.10)
    assert abs(peaks["torsion_peak_x"] - 44.0) <= ELEMENT
    assert peaks["torsion_peak"] == pytest.approx(0.24, abs=0.10)
    for stage in (simulated.stage1, simulated.stage2):
        assert stage.result.converged, stage.result.message
        # within about 2σ_f: with the data's own weights the shapes pull as hard as the frequencies
        assert all(abs(row["after_error"]) < 0.015 for row in stage.comparison), stage.comparison
        assert min(row["mac_after"] for row in stage.comparison) >= 0.95
    # the identified fields follow the true ones, not only their peaks (seed 1: correlation 0.96
    # and 0.87; mean loss 0.17 and 0.12 within 44 m ± 6 m, 0.00 elsewhere; coarse mesh only:
    # 0.94 and 0.91; with w_s = 0.1, no whitening and the coarse mesh 0.84 and 0.59)
    grid = np.linspace(0.0, 58.0, 581)
    stage = simulated.stage2
    zone = np.abs(grid - 44.0) <= 6.0
    for identified, true, least in ((stage.field("E", grid), study.crack_pattern(grid)[0], 0.9),
                                    (stage.field("G", grid), study.crack_pattern(grid)[1], 0.75)):
        assert np.corrcoef(identified, true)[0, 1] > least
        assert identified[zone].mean() > 0.08 and abs(identified[~zone].mean()) < 0.03


def test_noise_weighted_misfit_meets_the_discrepancy_level(simulated):
    """With the data's own weights every residual has noise 2σ_f, so the final cost should be
    ½ m (2σ_f)² within its chance spread √(2/m) (seed 1: ratios 0.96 and 0.98); the shape
    weight starts at 2σ_f/σ_s = 0.7 and the variance components of the misfit (weight_rule
    "discrepancy") move it to 0.715 (seed 1, refined mesh; the misfit's own accuracies
    0.72 % and 1.99 %)."""
    s = study.Z24StudySettings()
    assert s.shape_weight == "noise" and s.shape_weight_value == pytest.approx(0.7)
    for stage in (simulated.stage1, simulated.stage2):
        m = stage.result.residual.size
        ratio = stage.result.cost / (0.5 * m * (2 * s.data_freq_std) ** 2)
        assert abs(ratio - 1.0) < 3 * np.sqrt(2.0 / m), (stage.name, ratio)
        assert stage.problem.w_s == stage.weights.shape_weight == pytest.approx(0.715, abs=0.01)
    assert simulated.sequential[0].weights.rounds[0] == pytest.approx(0.7)  # the estimate's start


def test_shape_weight_setting_takes_noise_or_a_number():
    s = study.Z24StudySettings()
    assert s.with_values(shape_weight="0.2").shape_weight == 0.2  # the CLI passes text
    assert s.with_values(shape_weight=0.1).shape_weight_value == 0.1
    assert s.with_values(data_freq_std=0.01).shape_weight_value == pytest.approx(1.0)
    for bad in ("nosie", -0.1, float("nan"), True):
        with pytest.raises(fd.errors.OptionError, match="shape_weight"):
            s.with_values(shape_weight=bad)


def test_trust_region_history_on_the_bridge(simulated):
    assert simulated.sequential is not None
    coarse = simulated.refinement.coarse[0]
    for stage in (*simulated.sequential, coarse):
        result = stage.result
        # the two torsion hats over the side spans are held as not determined (see test_z24_seeds);
        # stage 2 on the refined mesh: 7 + 4 bending and 7 + 1 torsion functions (a refined
        # torsion function taken out again), the same two held
        n_soil = 2 if stage is simulated.sequential[0] else 0
        n_functions = sum(stage.fields[prop].nodes.size - 2 for prop in ("E", "G"))
        held = [row for row in stage.dropped if row["held"] == "zero"]
        assert len(stage.names) == n_functions + n_soil - len(held)
        assert sorted(row["parameter"] for row in held) == ["G at 50.75 m", "G at 7.25 m"]
        costs = [h["cost"] for h in result.history]
        assert all(b <= a for a, b in zip(costs, costs[1:]))  # never increases
        if stage is simulated.sequential[1]:  # the refined fit starts at the coarse one's field
            assert costs[-1] <= coarse.result.cost
        else:  # the last refit of the weight estimate starts at the previous fit: compare with the start model
            assert max(abs(row["after_error"]) for row in stage.comparison) < \
                0.5 * max(abs(row["before_error"]) for row in stage.comparison)
        n_damage = len(stage.columns("E")) + len(stage.columns("G"))
        assert np.all(result.p[:n_damage] >= -0.5) and np.all(result.p[:n_damage] <= 0.9)
        assert all({"radius", "rho", "accepted"} <= set(h) for h in result.history)
    # the joint refinement starts at the sequential result and lowers the sum of both costs
    joint = [h["cost"] for h in simulated.stage2.result.history]
    assert all(b <= a for a, b in zip(joint, joint[1:]))
    sequential = sum(stage.result.cost for stage in simulated.sequential)
    assert simulated.stage1.result.cost + simulated.stage2.result.cost <= sequential + 1e-12
    soil = simulated.stage1.state.soil
    assert 0.2 * 180e6 <= soil["K_vp"] <= 5 * 180e6 and 0.2 * 200e6 <= soil["K_ha"] <= 5 * 200e6


def test_product_corrections_compose_and_have_exact_derivatives(bridge):
    """One group is the linear correction model around its start; with two, the stiffness is
    that of the start × (1 − N₁p₁) × (1 − N₂p₂) and ∂K/∂p is exact (central differences are
    exact for a quadratic up to round-off)."""
    from frfdd.fe.model import ElementMatrices
    from frfdd.updating.modal_fit import ProductCorrectionModel

    functions = bridge.functions(8)
    fields = {"E": functions, "G": functions}
    x = bridge.centres
    a0 = {"E": 0.1 * np.sin(x / 9.0), "G": np.full(x.size, 0.05)}
    start = bridge.state(a0["E"], a0["G"], bridge.initial_soil)
    base = bridge.initial_state().system
    single = ProductCorrectionModel(base, bridge.parts, {p: 1.0 - a0[p] for p in a0}, [("", fields)])
    linear, names = correction_model(start.system, {p: [ElementMatrices(em.dofs, (1 - a) * em.K, em.M)
                                                         for em, a in zip(bridge.parts[p], a0[p])] for p in a0},
                                     fields)
    values = dict(zip(names, np.linspace(-0.1, 0.2, len(names))))
    scale = abs(start.system.K).max()
    assert abs(single(values).K - linear(values).K).max() <= 1e-10 * scale
    two = ProductCorrectionModel(base, bridge.parts, {p: 1.0 - a0[p] for p in a0}, [("", fields), ("d", fields)],
                                 {"K_vp": bridge.soil["K_vp"]})
    values = {**values, **{f"d{n}": 0.05 * k for k, n in enumerate(names)}, "K_vp": 0.3}
    d_E = 1 - (1 - functions.corrections([values[f"E{j + 1}"] for j in range(7)])) * \
        (1 - functions.corrections([values[f"dE{j + 1}"] for j in range(7)]))
    d_G = 1 - (1 - functions.corrections([values[f"G{j + 1}"] for j in range(7)])) * \
        (1 - functions.corrections([values[f"dG{j + 1}"] for j in range(7)]))
    expected = bridge.state(1 - (1 - a0["E"]) * (1 - d_E), 1 - (1 - a0["G"]) * (1 - d_G),
                            {**bridge.initial_soil, "K_vp": 1.3 * bridge.initial_soil["K_vp"]}).system
    assert abs(two(values).K - expected.K).max() <= 1e-10 * scale
    h = 1e-4
    for name in ("E3", "dE3", "G6", "dG2", "K_vp"):
        numeric = (two({**values, name: values[name] + h}).K - two({**values, name: values[name] - h}).K) / (2 * h)
        exact = two.derivatives(values, [name])[0].dK
        assert abs(exact - numeric).max() <= 1e-6 * abs(exact).max(), name
    with pytest.raises(fd.errors.UpdateError, match="unknown"):
        two.derivatives(values, ["E9"])


@pytest.fixture(scope="module")
def cli_output(tmp_path_factory):
    out = tmp_path_factory.mktemp("z24")
    assert main(["study", "z24", "--output", str(out), "--seeds", "2"]) == 0
    return out


def test_study_command_writes_tables_plots_and_the_paper_data_result(cli_output):
    for name in ("z24_report.md", "z24_stiffness.png", "z24_simulated_modal.png", "z24_paper_damage.png",
                 "z24_paper_modal.png", "z24_initial_check.csv", "z24_simulated_modes.md", "z24_paper_parameters.csv",
                 "z24_simulated_uncertainty.csv", "z24_seeds.csv", "z24_seeds_peaks.md", "z24_seeds_bands.png"):
        assert (cli_output / name).stat().st_size > 0, name
    summary = json.loads((cli_output / "z24_summary.json").read_text())
    assert summary["initial_check_ok"]
    assert summary["seeds"]["runs"] == 2  # --seeds 2: seeds 1 and 3
    report = (cli_output / "z24_report.md").read_text()
    assert "not determined by the data" in report and "## Noise seeds (2 realisations" in report
    # the data's own weights let frequencies miss by their noise (0.7 %): seed 1 1.05 % (w_s = 0.1: < 1 %)
    assert summary["simulated"]["max_frequency_error_after"] < 0.015
    paper = summary["paper"]
    # frequencies alone cannot tell a crack over the pier at 14.5 m from one at 43.5 m
    assert paper["mirror_relative_difference"] < 1e-6
    assert paper["P2_max_frequency_error"] < 0.02


def test_paper_damage_fit_has_a_mirror_image_minimum(cli_output):
    """From frequencies alone the damaged fit has two mirror-image minima about mid-span."""
    paper = json.loads((cli_output / "z24_summary.json").read_text())["paper"]
    assert paper["P1_converged"] and paper["P2_converged"]
    assert abs(paper["P2_mirrored_cost"] - paper["P2_cost"]) < 1e-6 * paper["P2_cost"]


def test_paper_reference_fit_keeps_the_mode_identities(cli_output):
    """The prior keeps stage P1 away from the soil values where the 5th mode veers (MAC ≥ 0.99)."""
    import csv

    with (cli_output / "z24_paper_modes.csv").open() as handle:
        rows = [row for row in csv.DictReader(handle) if row["stage"] == "paper P1"]
    assert len(rows) == 5 and min(float(row["mac_after"]) for row in rows) >= 0.99
    # a uniform E cannot give the bridge's V3/V1 ratio (3.26 measured, 3.46 in the model)
    assert max(abs(float(row["after_error"])) for row in rows) < 0.04


def test_study_override_errors_name_the_setting(tmp_path):
    with pytest.raises(SystemExit, match="shape_wieght"):
        main(["study", "z24", "--output", str(tmp_path), "--set", "shape_wieght=0.2"])
    with pytest.raises(fd.errors.OptionError, match="shape_wieght"):
        study.Z24StudySettings().with_values(shape_wieght=0.2)


def test_bad_bridge_states_are_named(bridge):
    n = bridge.centres.size
    soil = {"K_vp": 180e6, "K_ha": 200e6}
    with pytest.raises(fd.errors.ModelError, match="a_E needs one correction factor per girder element"):
        bridge.state(np.zeros(n - 1), np.zeros(n), soil)
    with pytest.raises(fd.errors.ModelError, match="below 1"):
        bridge.state(np.zeros(n), np.full(n, 1.0), soil)
    with pytest.raises(fd.errors.ModelError, match="K_ha"):
        bridge.state(np.zeros(n), np.zeros(n), {"K_vp": 180e6})


@pytest.mark.slow
def test_simulated_study_over_eight_seeds():
    """The noise-level spread (about 50 s) with the default pipeline (coarse-to-fine damage
    functions, shape weight from the data), seeds 1–8: bending peak at 43.5 m with 29.0–38.9 % in
    8 of 8, torsion at 43.5 m with 15.4–23.6 % in 8 of 8 (the coarse fit stands in all 8; before
    the weight rule and the model-shape whitening: bending 27.5–38.3 %, torsion 15.9–27.6 %;
    w_s = 0.1, stages apart: 6 and 3 of 8).  Frequencies after updating miss by up to ~2.5 σ_f
    (seed 7: 1.76 %), so 7 of 8 are complete under the 1.5 % criterion (measured)."""
    located = complete = 0
    for seed in range(1, 9):
        result = study.run_simulated_study(study.Z24StudySettings(seed=seed))
        peaks = result.peaks
        bending = abs(peaks["bending_peak_x"] - 44.0) <= ELEMENT and abs(peaks["bending_peak"] - 0.35) <= 0.10
        torsion = abs(peaks["torsion_peak_x"] - 44.0) <= ELEMENT and abs(peaks["torsion_peak"] - 0.24) <= 0.10
        rows = result.stage1.comparison + result.stage2.comparison
        modal = max(abs(r["after_error"]) for r in rows) < 0.015 and min(r["mac_after"] for r in rows) >= 0.95
        located += bending
        complete += bending and torsion and modal
    assert located >= LOCATED_8 and complete >= COMPLETE_8


def test_calibration_script_shows_which_value_places_which_mode(tmp_path, monkeypatch):
    import csv
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "scripts" / "z24_calibration.py"
    spec = importlib.util.spec_from_file_location("z24_calibration", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    monkeypatch.setattr(sys, "argv", ["z24_calibration.py", "--out", str(tmp_path)])
    script.main()
    with (tmp_path / "z24_calibration.csv").open() as handle:
        rows = {row["value"]: row for row in csv.DictReader(handle)}
    assert set(rows) == set(script.CALIBRATED)

    def s(name, mode):
        return float(next(v for k, v in rows[name].items() if k.startswith(f"mode {mode} ")))

    assert max(script.CALIBRATED, key=lambda name: abs(s(name, 1))) == "I_vertical"
    assert max(script.CALIBRATED, key=lambda name: abs(s(name, 2))) == "I_lateral"
    # mode 4 is torsion-dominated: stiffness GJ and inertia ρI_p enter as GJ/(ρI_p)
    assert s("J", 4) == pytest.approx(-s("I_polar", 4), abs=0.03)
    # every stiffness scaled by c scales f by √c: no single value exceeds 1/2
    assert all(abs(s(name, k)) <= 0.5 + 1e-3 for name in script.CALIBRATED for k in range(1, 6)
               if name not in ("I_polar", "skew_deg"))
