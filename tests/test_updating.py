"""The penalty-method updater: exact recovery, noisy coverage, pairing, bounds, warnings, errors."""

from __future__ import annotations

import numpy as np
import pytest

import frfdd as fd
from frfdd.fe import Material, Model, Section
from frfdd.system import System
from frfdd.updating import (
    AntiresonanceTarget,
    CloseEigenvalueWarning,
    FrequencyTarget,
    LinearMatrixModel,
    Parameter,
    UpdateError,
    antiresonance_targets,
    frequency_targets,
    penalty_update,
)

CHAIN_DOFS = [f"{i}:ux" for i in range(1, 6)]


def chain_model() -> LinearMatrixModel:
    """Five masses in a grounded chain; springs k1 (ground–1), k2 (1–2), k3 (2–3) are parameters."""
    n = 5
    masses = np.array([1.0, 1.5, 0.8, 1.2, 1.0])
    fixed_springs = {3: 900.0, 4: 700.0}  # spring j joins mass j−1 and j (0-based), j ≥ 1

    def spring(j: int) -> np.ndarray:
        k = np.zeros((n, n))
        if j == 0:
            k[0, 0] = 1.0
        else:
            k[np.ix_([j - 1, j], [j - 1, j])] = [[1.0, -1.0], [-1.0, 1.0]]
        return k

    base_k = sum(value * spring(j) for j, value in fixed_springs.items())
    base = System(M=np.diag(masses), K=base_k, dofs=CHAIN_DOFS, name="chain")
    return LinearMatrixModel(base, {"k1": spring(0), "k2": spring(1), "k3": spring(2)})


CHAIN_TRUTH = {"k1": 1000.0, "k2": 800.0, "k3": 1200.0}


def chain_targets(system: System, freq_std: float = 0.005, zero_std: float = 0.01):
    freqs = fd.modes(system).freqs
    zeros = []
    for output, input in (("1:ux", "1:ux"), ("3:ux", "3:ux"), ("2:ux", "1:ux")):
        zeros += antiresonance_targets(fd.antiresonances(system, output, input).freqs, output, input, zero_std)
    return frequency_targets(freqs, freq_std), zeros


def beam_model(values) -> System:
    """Cantilever, 8 elements, with Young's modulus E, a root arm d and a tip mass m as parameters."""
    model = Model()
    steel = Material(E=values["E"], rho=7850.0, nu=0.3)
    section = Section.rectangle(0.02, 0.01)
    for i in range(9):
        model.add_node(i, (0.125 * i, 0.0, 0.0))
    for i in range(8):
        model.add_beam(i, i + 1, steel, section, arms=(values["d"], 0.0) if i == 0 else (0.0, 0.0))
    model.add_mass(8, values["m"])
    model.fix(0)
    return model.assemble()


BEAM_TRUTH = {"E": 200e9, "d": 0.03, "m": 0.4}


def test_chain_exact_data_recovered_from_30_percent_off():
    model = chain_model()
    nat, zeros = chain_targets(model(CHAIN_TRUTH))
    params = [Parameter(name, 1.3 * value, std=0.3, lower=1.0, unit="N/m") for name, value in CHAIN_TRUTH.items()]
    result = penalty_update(model, params, nat, zeros, parameter_weight_scale=1e-12, tol=1e-10, max_step=0.3)
    assert result.converged, result.summary()
    for name, value in CHAIN_TRUTH.items():
        assert result.values[name] == pytest.approx(value, rel=1e-6)
    assert not result.unpaired
    assert len(result.pairs) == len(nat) + len(zeros)
    assert result.history[-1]["cost"] < 1e-12 * result.history[0]["cost"]


def test_beam_exact_frequencies_and_antiresonances_recovered_from_30_percent_off():
    system = beam_model(BEAM_TRUTH)
    nat = frequency_targets(fd.modes(system).freqs[:4])
    zeros = antiresonance_targets(fd.antiresonances(system, "8:uy", "8:uy", fmax=300.0).freqs, "8:uy", "8:uy")
    zeros += antiresonance_targets(fd.antiresonances(system, "8:uz", "8:uz", fmax=300.0).freqs, "8:uz", "8:uz")
    assert len(zeros) >= 4
    start = {"E": 0.7 * BEAM_TRUTH["E"], "d": 1.3 * BEAM_TRUTH["d"], "m": 0.7 * BEAM_TRUTH["m"]}
    params = [Parameter("E", start["E"], 0.1, lower=1e9, unit="Pa"), Parameter("d", start["d"], 0.5, lower=1e-3, unit="m"),
              Parameter("m", start["m"], 0.3, lower=0.0, unit="kg")]
    result = penalty_update(beam_model, params, nat, zeros, parameter_weight_scale=1e-12, tol=1e-6, max_step=0.3,
                            rel_step=1e-6)
    assert result.converged, result.summary()
    for name, value in BEAM_TRUTH.items():
        assert result.values[name] == pytest.approx(value, rel=1e-6), name


def test_noisy_data_fall_within_posterior_std_in_most_of_a_seeded_batch():
    """Coverage of the posterior (Sᵀ W S + W_θθ)⁻¹ over 40 seeded noisy data sets × 3 parameters:
    85/120 (71 %) within 1σ and 117/120 (97.5 %) within 2σ when this test was written
    (Gaussian expectation 68 % and 95 %)."""
    model = chain_model()
    clean_nat, clean_zeros = chain_targets(model(CHAIN_TRUTH))
    rng = np.random.default_rng(20261214)
    within_1, within_2, n = 0, 0, 40
    for _ in range(n):
        nat = [FrequencyTarget(t.freq * (1 + t.std * rng.standard_normal()), t.std) for t in clean_nat]
        zeros = [AntiresonanceTarget(t.freq * (1 + t.std * rng.standard_normal()), t.output, t.input, t.std)
                 for t in clean_zeros]
        params = [Parameter(name, 1.3 * value, std=0.5, lower=1.0) for name, value in CHAIN_TRUTH.items()]
        result = penalty_update(model, params, nat, zeros, tol=1e-8, max_step=0.3)
        assert result.converged
        z = np.array([(result.values[k] - v) / result.std[k] for k, v in CHAIN_TRUTH.items()])
        within_1 += int(np.count_nonzero(np.abs(z) <= 1.0))
        within_2 += int(np.count_nonzero(np.abs(z) <= 2.0))
    print(f"within 1σ: {within_1}/{3 * n}, within 2σ: {within_2}/{3 * n}")
    assert within_1 / (3 * n) >= 0.55
    assert within_2 / (3 * n) >= 0.85


def test_unpairable_targets_are_listed_not_dropped():
    model = chain_model()
    nat, zeros = chain_targets(model(CHAIN_TRUTH))
    nat = nat + [FrequencyTarget(500.0)]  # no mode near 500 Hz
    zeros = zeros + [AntiresonanceTarget(400.0, "1:ux", "1:ux")]
    params = [Parameter(name, value, std=0.3) for name, value in CHAIN_TRUTH.items()]
    result = penalty_update(model, params, nat, zeros, tol=1e-8)
    assert any("500.0000 Hz" in u for u in result.unpaired)
    assert any("400.0000 Hz of H(1:ux, 1:ux)" in u for u in result.unpaired)
    table = result.pair_table()
    assert len(table) == len(nat) + len(zeros) - 2
    assert {"kind", "frf", "target_hz", "model_hz", "error_pct", "rule"} <= set(table[0])


def test_bounds_are_respected():
    model = chain_model()
    nat, zeros = chain_targets(model(CHAIN_TRUTH))
    params = [Parameter("k1", 700.0, std=0.3, upper=900.0), Parameter("k2", 800.0, 0.3), Parameter("k3", 1200.0, 0.3)]
    result = penalty_update(model, params, nat, zeros, parameter_weight_scale=1e-6, tol=1e-8, max_step=0.3)
    assert all(h["values"]["k1"] <= 900.0 for h in result.history)
    assert result.values["k1"] == pytest.approx(900.0)
    # the result says so: a value set by the bound, not by the data
    assert result.at_bounds() == {"k1": "upper"}
    assert "k1 = 900" in result.bound_note() and "upper" in result.bound_note()
    assert [row["at_bound"] for row in result.parameter_table()] == ["upper", "", ""]
    assert "at a bound: k1" in result.summary()
    free = penalty_update(model, [Parameter("k1", 700.0, std=0.3), *params[1:]], nat, zeros,
                          parameter_weight_scale=1e-6, tol=1e-8, max_step=0.3)
    assert free.at_bounds() == {} and free.bound_note() == "no parameter ends at a bound"


def test_result_records_history_covariance_and_tables():
    model = chain_model()
    nat, zeros = chain_targets(model(CHAIN_TRUTH))
    params = [Parameter(name, 1.2 * value, std=0.3) for name, value in CHAIN_TRUTH.items()]
    result = penalty_update(model, params, nat, zeros, tol=1e-8, max_step=0.3)
    assert len(result.history) == result.iterations + 1
    assert result.history[-1]["cost"] < result.history[0]["cost"]
    assert result.wall_time > 0
    cov = result.covariance
    np.testing.assert_allclose(cov, cov.T, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    rows = result.parameter_table()
    assert [r["parameter"] for r in rows] == ["k1", "k2", "k3"]
    assert "converged" in result.summary()


def test_close_eigenvalues_are_warned_about():
    """A square-section cantilever has pairs of repeated bending frequencies."""
    def square(values):
        model = Model()
        steel = Material(E=values["E"], rho=7850.0)
        for i in range(6):
            model.add_node(i, (0.2 * i, 0.0, 0.0))
        for i in range(5):
            model.add_beam(i, i + 1, steel, Section.rectangle(0.01, 0.01))
        model.fix(0)
        return model.assemble()

    freqs = fd.modes(square({"E": 210e9})).freqs[:2]
    with pytest.warns(CloseEigenvalueWarning, match="close eigenvalues"):
        result = penalty_update(square, [Parameter("E", 200e9, 0.1)], frequency_targets(freqs), tol=1e-6)
    assert result.warnings


def test_bad_input_is_refused_with_named_errors():
    model = chain_model()
    nat, _ = chain_targets(model(CHAIN_TRUTH))
    with pytest.raises(UpdateError, match="at least one parameter"):
        penalty_update(model, [], nat)
    with pytest.raises(UpdateError, match="targets"):
        penalty_update(model, [Parameter("k1", 1.0)])
    with pytest.raises(UpdateError, match="'k1'.*non-zero"):
        Parameter("k1", 0.0)
    with pytest.raises(UpdateError, match="'k2'.*outside"):
        Parameter("k2", 5.0, lower=6.0)
    with pytest.raises(UpdateError, match="positive"):
        FrequencyTarget(-1.0)
    with pytest.raises(UpdateError, match="not a frfdd.System"):
        penalty_update(lambda values: None, [Parameter("k1", 1.0)], nat)
    with pytest.raises(UpdateError, match="no target could be paired"):
        penalty_update(model, [Parameter(k, v) for k, v in CHAIN_TRUTH.items()], [FrequencyTarget(1e4)])


def test_group_scaling_model_matches_assembly_with_factors():
    """Analytic group parameters: K(θ) equals the assembly with the same element factors, exactly."""
    from frfdd.structures import fte
    from frfdd.updating import matrix_derivatives

    truss = fte.build()
    model = LinearMatrixModel.from_groups(truss, {"diagonals": "diagonal", "battens": "batten"})
    values = {"diagonals": 0.8, "battens": 1.1}
    factors = {eid: 0.8 for eid in truss.group("diagonal")} | {eid: 1.1 for eid in truss.group("batten")}
    reference = truss.assemble(stiffness_factors=factors)
    got = model(values)
    assert abs(got.K - reference.K).max() <= 1e-9 * abs(reference.K).max()
    assert abs(got.M - reference.M).max() == 0.0
    exact = matrix_derivatives(model, values)
    numeric = matrix_derivatives(lambda v: model(v), values, scheme="central")
    for a, b in zip(exact, numeric):
        assert abs(a.dK - b.dK).max() <= 1e-6 * abs(a.dK).max()


def test_targets_with_shapes_are_paired_by_mac_whatever_their_order():
    """Measured shapes at three of five DOFs pair by MAC even when listed out of frequency order."""
    from frfdd.updating import pair_frequency_targets

    system = chain_model()(CHAIN_TRUTH)
    modes = fd.modes(system)
    measured_dofs = ["1:ux", "3:ux", "5:ux"]
    order = [3, 0, 4, 1]
    targets = [FrequencyTarget(modes.freqs[m] * 1.02, shape=modes.at(measured_dofs)[:, m], dofs=measured_dofs)
               for m in order]
    pairs, unpaired = pair_frequency_targets(targets, modes, mac_threshold=0.99)
    assert unpaired == []
    assert [(p.target, p.model, p.rule) for p in pairs] == [(t, m, "mac") for t, m in enumerate(order)]
    assert all(p.mac == pytest.approx(1.0, abs=1e-12) for p in pairs)


def test_track_pairs_follows_vectors_not_frequency_order():
    """Two modes that swap order between iterations stay with their targets."""
    from frfdd.updating import track_pairs

    old = {0: np.array([1.0, 0.1, 0.0]), 1: np.array([0.0, 1.0, 0.2])}
    # in the new model the second shape has become the lower frequency
    new_vectors = np.column_stack([[0.05, 1.0, 0.25], [1.0, 0.12, 0.0], [0.0, 0.0, 1.0]])
    new_freqs = np.array([10.1, 10.3, 30.0])
    tracked = track_pairs(old, new_vectors, new_freqs, {0: 10.0, 1: 10.4})
    assert {t: m for t, (m, _) in tracked.items()} == {0: 1, 1: 0}
    # a partner that drifted out of the frequency tolerance is not followed
    assert track_pairs(old, new_vectors, np.array([10.1, 20.0, 30.0]), {0: 10.0, 1: 10.4}, rel_tol=0.1) == {1: (0, pytest.approx(tracked[1][1]))}
