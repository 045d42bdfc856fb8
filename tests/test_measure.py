"""The virtual test (H1 with noise), and extraction of modes and antiresonances from measured FRFs."""

from __future__ import annotations

import numpy as np
import pytest

import frfdd as fd
from frfdd.measure import h1_estimate, identify_antiresonances, identify_modes, noise_levels
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings, VirtualRig, member_scatter
from frfdd.updating import antiresonance_targets, pair_antiresonance_targets


@pytest.fixture(scope="module")
def rig():
    return VirtualRig()


@pytest.fixture(scope="module")
def measured(rig):
    return rig.measure(fte.UNDAMAGED, 1, seed=11, return_truth=True)[0]


def two_dof(zeta=0.02):
    """m1 = 1, m2 = 0.5 kg; k1 = 300 (ground), k2 = 100 N/m: closed-form modes and zero."""
    system = fd.System(M=np.diag([1.0, 0.5]), K=[[400.0, -100.0], [-100.0, 100.0]], dofs=["1:ux", "2:ux"])
    return system, fd.ModalDamping(zeta)


def test_h1_is_exact_without_noise_and_unbiased_with_it():
    rng = np.random.default_rng(5)
    H = rng.standard_normal((40, 3, 2)) + 1j * rng.standard_normal((40, 3, 2))
    estimate, coherence = h1_estimate(H, 20, np.zeros(3), np.random.default_rng(1))
    np.testing.assert_allclose(estimate, H, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(coherence, 1.0, atol=1e-12)
    noisy, coherence = h1_estimate(H, 400, np.full(3, 0.3), np.random.default_rng(2))
    # error of H1 ≈ noise / sqrt(n_avg · input power): 0.3/√400 = 0.015 per entry
    assert np.sqrt(np.mean(np.abs(noisy - H) ** 2)) == pytest.approx(0.3 / np.sqrt(400) * np.sqrt(1.0), rel=0.15)
    assert np.all(coherence < 1.0) and coherence.mean() > 0.9
    with pytest.raises(ValueError, match="n_avg = 1"):
        h1_estimate(H, 1, np.zeros(3), rng)


def test_noise_levels_are_ratio_times_rms_response():
    H = np.ones((10, 2, 2)) * np.array([1.0, 3.0])[None, :, None]
    np.testing.assert_allclose(noise_levels(H, 0.01), 0.01 * np.sqrt([2.0, 18.0]))


def test_two_dof_modes_damping_and_zero_from_noise_free_frf():
    system, damping = two_dof(0.02)
    lines = np.linspace(0.5, 6.0, 300)
    H = fd.frf(system, lines, ["1:ux", "2:ux"], ["1:ux", "2:ux"], damping=damping, quantity="accelerance")
    found = identify_modes(H)
    exact = fd.modes(system).freqs
    assert len(found) == 2
    # the other mode enters a window only through its residual terms: ~1e-6 of bias
    np.testing.assert_allclose([m.freq for m in found], exact, rtol=1e-5)
    np.testing.assert_allclose([m.zeta for m in found], 0.02, rtol=1e-3)
    zeros = [z for z in identify_antiresonances(H, "1:ux", "1:ux") if z.quality == "good"]
    assert len(zeros) == 1
    # damped minimum of |H11| vs the undamped zero sqrt(k2/m2): within the 2 % damping shift
    assert zeros[0].freq == pytest.approx(np.sqrt(100.0 / 0.5) / (2 * np.pi), rel=2e-3)


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_truss_extraction_finds_the_eleven_modes_within_0p3_percent_and_damping_within_30_percent(rig, seed):
    measured = rig.measure(fte.UNDAMAGED, 1, seed=seed, return_truth=True)[0]
    truth = measured.meta["modes"]
    true_zeta = measured.meta["damping"].per_mode(truth)
    band = (truth.freqs >= 2.0) & (truth.freqs <= 56.0)
    assert np.count_nonzero(band) == 11
    found = identify_modes(measured.frf)
    assert len(found) == 11 and all(m.quality == "good" for m in found)
    np.testing.assert_allclose([m.freq for m in found], truth.freqs[band], rtol=3e-3)
    np.testing.assert_allclose([m.zeta for m in found], true_zeta[band], rtol=0.3)
    # the stated uncertainties are consistent with the errors (within 5 σ, or 1e-4 relative)
    for m, f in zip(found, truth.freqs[band]):
        assert abs(m.freq - f) <= max(5 * m.freq_std, 1e-4 * f)


def test_truss_antiresonances_at_least_15_good_and_paired(measured, rig):
    system = measured.meta["system"]
    good, within = 0, 0
    initial = fte.build().assemble()
    targets, model_zeros = [], {}
    for c, output in enumerate(fte.OUTPUTS):
        true_zeros = fd.antiresonances(system, output, fte.INPUTS[0], 2.0, 56.0).freqs
        found = [z for z in identify_antiresonances(measured.frf, output, fte.INPUTS[0],
                                                    coherence=measured.coherence[:, c]) if z.quality == "good"]
        good += len(found)
        within += sum(true_zeros.size > 0 and np.min(np.abs(true_zeros / z.freq - 1)) < 0.01 for z in found)
        targets += antiresonance_targets([z.freq for z in found], output, fte.INPUTS[0])
        model_zeros[(output, fte.INPUTS[0])] = fd.antiresonances(initial, output, fte.INPUTS[0], 0, 80).freqs
    assert within >= 15, (good, within)
    pairs, unpaired = pair_antiresonance_targets(targets, model_zeros, rel_tol=0.15)
    assert len(pairs) >= 15 and len(pairs) + len(unpaired) == len(targets)


def test_rig_carries_model_form_error_the_analyst_model_lacks(rig):
    truth = rig.true_system(fte.UNDAMAGED)
    analyst = fte.build(rig.settings.as_built).assemble()
    assert truth.n_dof == analyst.n_dof + 24  # the four base plates on springs
    assert {n for n, _ in truth.dofs} - {n for n, _ in analyst.dofs} == {1, 2, 3, 4}
    scatter = member_scatter(2002, 0.03)
    z = np.random.default_rng(2002).standard_normal(32)
    assert scatter["D3F2"] == pytest.approx(1 + 0.03 * z[fte.diagonal_names().index("D3F2")])
    # re-assembly scatter: one draw per configuration, shared by its sets, different between configurations
    a = rig.reassembly_factors(fte.UNDAMAGED)
    assert a == rig.reassembly_factors(fte.UNDAMAGED)
    b = rig.reassembly_factors(fte.damage_states()[5])
    assert a != b and np.std(list(a.values())) == pytest.approx(0.10, rel=0.35)
    # and the truth differs from the clamped, scatter-free model of the same parameters
    f_truth = fd.modes(truth, n=3).freqs
    f_analyst = fd.modes(analyst, n=3).freqs
    assert np.all(np.abs(f_truth / f_analyst - 1) > 1e-3)


def test_sets_are_seeded_and_recorded(rig):
    one = rig.measure(fte.UNDAMAGED, 2, seed=3)
    again = rig.measure(fte.UNDAMAGED, 2, seed=3)
    np.testing.assert_array_equal(one[0].frf.data, again[0].frf.data)
    assert not np.allclose(one[0].frf.data, one[1].frf.data)
    assert one[1].meta["seed"][0] == 3 and one[1].meta["seed"][2] == 1
    assert one[0].meta["noise"] == 0.01 and one[0].meta["configuration"] == "undamaged"


def test_noise_setting_changes_the_scatter_of_the_estimate():
    quiet = VirtualRig(RigSettings(noise=0.001, n_lines=100))
    loud = VirtualRig(RigSettings(noise=0.05, n_lines=100))
    def error(rig):
        m = rig.measure(fte.UNDAMAGED, 1, seed=4, return_truth=True)[0]
        return np.median(np.abs(m.frf.data / m.meta["truth"].data - 1))
    assert error(loud) > 10 * error(quiet)


def test_fast_per_set_model_matches_the_exact_solve(rig):
    """Sets use a 24-mode eigenproblem per temperature draw and per-line higher modes; noise-free FRFs match the exact solve."""
    for state in (fte.UNDAMAGED, fte.damage_states()[40]):
        for m in rig.measure(state, 2, seed=21, return_truth=True):
            fast, exact = m.meta["fast_truth"], m.meta["truth"].data
            assert np.abs(fast - exact).max() <= 1e-4 * np.abs(exact).max()  # measured 2.0e-5 to 4.2e-5


def test_sampled_h1_has_the_distribution_of_the_block_simulation():
    """The spectral-matrix draw and the block simulation agree in error variance, bias and coherence."""
    from frfdd.measure import h1_estimate_sampled

    rng = np.random.default_rng(9)
    H = np.repeat(rng.standard_normal((1, 3, 2)) + 1j * rng.standard_normal((1, 3, 2)), 20000, axis=0)
    sigma = np.array([0.3, 1.0, 0.05])
    blocks, coh_blocks = h1_estimate(H, 20, sigma, np.random.default_rng(1))
    sampled, coh_sampled = h1_estimate_sampled(H, 20, sigma, np.random.default_rng(2))
    var_blocks = np.mean(np.abs(blocks - H) ** 2, axis=0)
    var_sampled = np.mean(np.abs(sampled - H) ** 2, axis=0)
    # theory: E|ΔH|² = σ² E[(S_FF⁻¹)_jj] = σ² / (n_avg − n_in) for identity-covariance forces
    theory = np.broadcast_to((sigma**2 / 18)[:, None], var_blocks.shape)
    np.testing.assert_allclose(var_blocks, theory, rtol=0.05)
    np.testing.assert_allclose(var_sampled, theory, rtol=0.05)
    assert np.abs(np.mean(sampled - H, axis=0)).max() < 5 * np.sqrt(var_sampled.max() / 20000)
    np.testing.assert_allclose(np.percentile(coh_sampled, [5, 50, 95], axis=0),
                               np.percentile(coh_blocks, [5, 50, 95], axis=0), rtol=0.01)


def test_h1_from_draws_gives_each_set_of_a_batch_what_it_gives_alone():
    """Sampled H1 is draws (one stream per set) then arithmetic; a batch of sets shares the arithmetic."""
    from frfdd.measure.estimation import H1Draws, h1_draws, h1_estimate_sampled, h1_from_draws

    rng = np.random.default_rng(8)
    H = rng.standard_normal((3, 40, 5, 2)) + 1j * rng.standard_normal((3, 40, 5, 2))
    sigma = rng.uniform(0.05, 0.2, 5)
    draws = [h1_draws(np.random.default_rng([8, k]), 40, 5, 2, 20) for k in range(3)]
    H1, coherence = h1_from_draws(H, H1Draws.stack(draws), sigma)
    for k in range(3):
        alone = h1_estimate_sampled(H[k], 20, sigma, np.random.default_rng([8, k]))
        assert np.array_equal(H1[k], alone[0]) and np.array_equal(coherence[k], alone[1])
    # H1 = H + σ A L⁻¹: with L = I the estimate is H plus the scaled draw exactly
    unit = H1Draws(np.broadcast_to(np.eye(2), (40, 2, 2)).astype(complex), draws[0].A, draws[0].rest)
    np.testing.assert_allclose(h1_from_draws(H[0], unit, sigma)[0], H[0] + sigma[None, :, None] * draws[0].A,
                               rtol=1e-14)


def test_measure_data_is_the_measured_frfs_bit_for_bit(rig):
    """The bulk path skips coherence (its draws are each set's last) and objects, not a single bit of H1."""
    for state in (fte.UNDAMAGED, fte.damage_states()[70]):
        sets = rig.measure(state, 3, seed=11)
        data = rig.measure_data(state, 3, seed=11)
        assert data.shape == (3, rig.lines.size, 8, 2)
        np.testing.assert_array_equal(data, np.stack([m.frf.data for m in sets]))


def test_draws_without_coherence_keep_the_estimate():
    from frfdd.measure import h1_draws, h1_from_draws

    full = h1_draws(np.random.default_rng(4), 30, 3, 2, 20)
    lean = h1_draws(np.random.default_rng(4), 30, 3, 2, 20, coherence=False)
    assert lean.rest is None
    H = np.random.default_rng(5).standard_normal((30, 3, 2)) + 0j
    sigma = np.array([0.1, 0.2, 0.3])
    (h_full, c_full), (h_lean, c_lean) = h1_from_draws(H, full, sigma), h1_from_draws(H, lean, sigma)
    np.testing.assert_array_equal(h_full, h_lean)
    assert c_lean is None and c_full.shape == (30, 3)


@pytest.mark.parametrize("n_basis", [0, -1, 2.5, True, "24"])
def test_rig_refuses_a_bad_basis_size(n_basis):
    from frfdd.errors import OptionError

    with pytest.raises(OptionError, match="n_basis"):
        VirtualRig(RigSettings(n_lines=20), n_basis=n_basis)


def test_rig_with_every_mode_in_the_basis_matches_the_exact_solve():
    """n_basis beyond the mode count: every mode in each set's eigenproblem, no higher-mode terms."""
    rig = VirtualRig(RigSettings(n_lines=40), n_basis=10_000)
    m = rig.measure(fte.UNDAMAGED, 1, seed=2, return_truth=True)[0]
    exact = m.meta["truth"].data
    # every mode with its drawn damping, temperature solved in the full modal basis: round-off only (measured 1.3e-10)
    assert np.abs(m.meta["fast_truth"] - exact).max() <= 1e-8 * np.abs(exact).max()


@pytest.mark.parametrize("n_sets", [0, -2, 1.5, True])
def test_rig_refuses_a_bad_set_count_before_measuring(rig, n_sets):
    from frfdd.errors import OptionError

    for measure in (rig.measure, rig.measure_data):
        with pytest.raises(OptionError, match="n_sets"):
            measure(fte.UNDAMAGED, n_sets, seed=1)
