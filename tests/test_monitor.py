"""The monitoring locator on a structure that is not the truss, against an independent direct solve.

A clamped chain of six springs and masses (each spring ± 5 %, per element): its "as-built"
truth is the chain with drawn spring factors, its FRFs by :func:`frfdd.frf` (the direct modal
solve, not the variant engine), measured with seeded complex noise.  The locator fits the
baseline, builds the change table and must find the damaged spring and its loss.
"""

from __future__ import annotations

import numpy as np
import pytest

from frfdd import ModalDamping, frf
from frfdd.errors import OptionError
from frfdd.fe import Model
from frfdd.measure.features import log_magnitude_features
from frfdd.monitor import ChangeLocator, NuisanceFit, feature_noise, fit_baseline, member_changes, monitor_baseline
from frfdd.variants import UNDAMAGED_CASE, Scatter, Variability, VariantEngine

N = 6
FREQS = np.linspace(2.0, 60.0, 160)
OUTPUTS, INPUTS = [f"{i}:ux" for i in range(2, N + 1, 2)], [f"{N}:ux"]
PAIRS = [(o, 0) for o in range(len(OUTPUTS))]
DAMPING = ModalDamping(0.02)


def chain(factors=None, damaged=None, loss=0.0) -> Model:
    model = Model()
    for i in range(N + 1):
        model.add_node(i, (float(i), 0.0, 0.0))
        model.fix(i, "all" if i == 0 else "uy uz rx ry rz")
    for i in range(1, N + 1):
        k = 2e4 * (1.0 if factors is None else factors[i - 1]) * (1.0 - (loss if damaged == f"k{i}" else 0.0))
        model.add_spring(i - 1, {"ux": k}, i, name=f"k{i}", tags=("spring",))
        model.add_mass(i, 1.0 + 0.1 * i)
    return model


def measured(factors, damaged=None, loss=0.0, *, seed: int, level: float = 2e-4) -> np.ndarray:
    """One seeded measurement of the truth: the direct solve plus complex noise of ``level`` × RMS per output."""
    H = frf(chain(factors, damaged, loss).assemble(), FREQS, INPUTS, OUTPUTS, damping=DAMPING,
            quantity="accelerance").data
    rng = np.random.default_rng(seed)
    scale = level * np.sqrt(np.mean(np.abs(H) ** 2, axis=0))
    return H + scale * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2)


@pytest.fixture(scope="module")
def located():
    variability = Variability((Scatter("spring", 0.05, per_element=True),), modulus_std=0.002, damping_std=0.05,
                              noise=2e-4)
    engine = VariantEngine(chain(), variability, DAMPING, FREQS, OUTPUTS, INPUTS)
    truth = 1.0 + 0.05 * np.random.default_rng(3).standard_normal(N)
    noise = feature_noise(engine, PAIRS, n_pairs=40)
    baseline = measured(truth, seed=1)[None]
    fit = fit_baseline(engine, baseline, PAIRS, noise)
    changes = member_changes(engine, fit, [f"k{i}" for i in range(1, N + 1)], PAIRS,
                             losses=(0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8))
    nuisances = NuisanceFit(engine, fit, PAIRS, 0.1)
    std = np.r_[np.full(4, np.inf), np.full(changes.nuisance.shape[1] - 4, 0.1)]
    locator = ChangeLocator(changes, noise, std, nuisances=nuisances)
    return engine, truth, fit, locator, log_magnitude_features(baseline, PAIRS)


def test_the_baseline_fit_finds_the_assemblys_spring_factors(located):
    engine, truth, fit, _, _ = located
    assert fit.converged
    np.testing.assert_allclose(np.exp(fit.values[:N]), truth, rtol=0.01)


@pytest.mark.parametrize("member, loss", [("k2", 0.3), ("k5", 0.12), ("k6", 0.6)])
def test_a_damaged_spring_is_located_and_sized(located, member, loss):
    *_, locator, baseline = located
    test = log_magnitude_features(measured(located[1], member, loss, seed=11)[None], PAIRS)
    found = locator.locate(baseline, test)
    assert found.state == "damaged" and found.member == member
    assert found.severity == pytest.approx(loss, abs=0.02)
    assert found.interval[0] <= loss <= found.interval[1]


def test_a_healthy_retest_is_no_change(located):
    *_, locator, baseline = located
    test = log_magnitude_features(measured(located[1], seed=12)[None], PAIRS)
    assert locator.locate(baseline, test).state == "no change"


def test_a_fixed_count_of_damped_modes_makes_each_variants_frfs_its_own(located):
    engine = located[0]
    draws = engine.nominal_draws(3)
    draws["modulus"][:] = [1.0, 0.9, 1.1]
    keep = engine.kept_modes(UNDAMAGED_CASE)
    alone = engine.noise_free(UNDAMAGED_CASE, engine.nominal_draws(), keep)[0]
    np.testing.assert_array_equal(engine.noise_free(UNDAMAGED_CASE, draws, keep)[0], alone)


def test_bad_inputs_are_named(located):
    engine, _, fit, locator, baseline = located
    with pytest.raises(OptionError, match="losses"):
        member_changes(engine, fit, ["k1"], PAIRS, losses=(0.1, 0.2, 0.3, 0.4))
    with pytest.raises(OptionError, match="baseline, test"):
        locator.locate(baseline, baseline[:, :10])


def test_the_recipe_gives_the_same_verdicts_in_one_call(located):
    engine, truth = located[:2]
    monitor = monitor_baseline(engine, measured(truth, seed=1), [f"k{i}" for i in range(1, N + 1)],
                               period=np.stack([measured(truth, seed=s) for s in (21, 22, 23)]), retests=20,
                               losses=(0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8))
    found = monitor.locate(measured(truth, "k3", 0.4, seed=31))
    assert (found.state, found.member) == ("damaged", "k3") and found.severity == pytest.approx(0.4, abs=0.02)
    assert monitor.locate(measured(truth, seed=32)).state == "no change"


def test_a_reassembled_structure_fitted_on_its_own_names_its_softest_member(located):
    """Every spring drawn again (± 5 %, seed 5: all within 1.4σ) and k4 at 40 % loss: −10σ below its prior."""
    from frfdd.monitor.reassembled import identify_softest

    engine, _, fit = located[:3]
    noise = feature_noise(engine, PAIRS, n_pairs=40)
    springs = [f"k{i}" for i in range(1, N + 1)]
    reassembled = 1.0 + 0.05 * np.random.default_rng(5).standard_normal(N)
    found = identify_softest(engine, measured(reassembled, "k4", 0.4, seed=51), springs, PAIRS, noise, start=fit)
    assert (found.state, found.member) == ("damaged", "k4")
    # the loss is read against the prior's mean: off by the member's own draw (k4 +2 %), within its std
    assert abs(found.severity - (1.0 - 0.6 * reassembled[3])) < 0.01 and found.severity_std == pytest.approx(0.03, abs=0.005)
    healthy = identify_softest(engine, measured(reassembled, seed=52), springs, PAIRS, noise, start=fit)
    assert healthy.state == "no change" and healthy.z.min() > healthy.threshold
    with pytest.raises(OptionError, match="members"):
        identify_softest(engine, measured(reassembled, seed=52), ["spring"], PAIRS, noise)
