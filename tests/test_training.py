"""Physics-based training data (frfdd.structures.fte_training) and the healthy-first classifier."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
import scipy.linalg
from scipy.stats import binom
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.estimator_checks import parametrize_with_checks
from threadpoolctl import threadpool_limits

from frfdd.detect import (
    HealthyFirstClassifier,
    NearestOnly,
    NearestRegionClassifier,
    log_magnitude_features,
)
from frfdd.dynamics import ModalDamping
from frfdd.errors import ModelError
from frfdd.measure.estimation import h1_estimate_sampled
from frfdd.structures import fte
from frfdd.structures.fte_training import (
    PhysicsVariability,
    TrainingGenerator,
    training_features,
)


@pytest.fixture(scope="module")
def generator():
    return TrainingGenerator(fte.INITIAL, ModalDamping(0.01), fte.frequency_lines(200))


def _exact(gen: TrainingGenerator, damage, factors, modulus, base, zeta=0.01):
    """Accelerances of a variant from the directly built model and all its modes."""
    K, M, dofs = gen.system_matrices(damage, dict(zip(gen.group_names(), factors)), modulus, base)
    w2, phi = scipy.linalg.eigh(K, M)
    omega = 2 * np.pi * gen.lines
    o, i = dofs.indices(list(fte.OUTPUTS)), dofs.indices(list(fte.INPUTS))
    denom = w2[None] - omega[:, None] ** 2 + 2j * zeta * np.sqrt(w2) * omega[:, None]
    return -(omega**2)[:, None, None] * np.einsum("om,im,fm->foi", phi[o], phi[i], 1 / denom)


@pytest.mark.parametrize("label", ["undamaged", "D2F0-50", "D6F2+D6F3"])
def test_reduced_variants_match_the_directly_built_model(generator, label):
    """Every nuisance at once (12 % diagonals, 3 % joints, soft base, modulus): log|H| within noise level."""
    damage = next(s for s in fte.damage_states() if s.label == label)
    rng = np.random.default_rng(3)
    factors = np.r_[1 + 0.12 * rng.standard_normal(32), 1 + 0.03 * rng.standard_normal(16)]
    draws = {"factors": factors[None], "modulus": np.array([1.004]), "base": np.array([3e7]),
             "damping": np.ones((1, 200))}
    with threadpool_limits(1):
        fast = generator.exact_frf(damage, draws)[0]
        exact = _exact(generator, damage, factors, 1.004, 3e7)
    error = np.abs(np.log10(np.abs(fast)) - np.log10(np.abs(exact)))
    assert np.median(error) < 2e-3 and np.percentile(error, 95) < 2e-2


def test_area_loss_variants_match_the_built_model_and_a_half_loss_is_the_half_area_case(generator):
    """Severities between the catalogue's: the thinner tube in the Ritz basis against the direct build; a loss of
    0.5 under the half-area label gives the half-area configuration's variants bit for bit."""
    rng = np.random.default_rng(5)
    factors = np.r_[1 + 0.12 * rng.standard_normal(32), 1 + 0.03 * rng.standard_normal(16)]
    draws = {"factors": factors[None], "modulus": np.array([0.997]), "base": np.array([2e8]),
             "damping": np.ones((1, 200))}
    damage = fte.Damage(area_loss=(("D4F1", 0.3),), label="D4F1-30")
    with threadpool_limits(1):
        fast = generator.exact_frf(damage, draws)[0]
        exact = _exact(generator, damage, factors, 0.997, 2e8)
        intact = _exact(generator, fte.UNDAMAGED, factors, 0.997, 2e8)
        half = generator.variants(fte.Damage(half_area=("D4F1",), label="D4F1-50"), 3, seed=9)
        loss = generator.variants(fte.Damage(area_loss=(("D4F1", 0.5),), label="D4F1-50"), 3, seed=9)
    error = np.abs(np.log10(np.abs(fast)) - np.log10(np.abs(exact)))
    change = np.abs(np.log10(np.abs(exact)) - np.log10(np.abs(intact)))
    assert np.median(error) < 2e-3 and np.percentile(error, 95) < 2e-2
    assert np.median(change) > 5 * np.median(error)  # the loss is seen, far above the basis's error
    assert np.array_equal(half, loss)


def test_nominal_variant_is_the_exact_model_and_the_base_range_matters(generator):
    nominal = generator.nominal_frf(fte.UNDAMAGED)
    exact = _exact(generator, fte.UNDAMAGED, np.ones(48), 1.0, generator.base_nominal)
    error = np.abs(np.log10(np.abs(nominal)) - np.log10(np.abs(exact)))  # the higher modes' two-term residual
    assert np.median(error) < 1e-4 and error.max() < 6e-3
    soft = generator.exact_frf(fte.UNDAMAGED, {"factors": np.ones((1, 48)), "modulus": np.ones(1),
                                               "base": np.array([2e7]), "damping": np.ones((1, 200))})[0]
    assert np.max(np.abs(np.log10(np.abs(soft)) - np.log10(np.abs(nominal)))) > 0.1


def test_h1_of_the_generator_has_the_virtual_tests_distribution(generator):
    H = generator.nominal_frf(fte.UNDAMAGED)
    ours = np.stack([generator.measure(H[None], np.random.default_rng(s))[0] for s in range(200)])
    rig = np.stack([h1_estimate_sampled(H, 20, generator.noise_std, np.random.default_rng(s))[0] for s in range(200)])
    ratio = np.std(np.abs(ours - H), axis=0) / np.std(np.abs(rig - H), axis=0)
    assert 0.9 < np.median(ratio) < 1.1


def test_variants_are_seeded_by_label_and_independent_of_chunking_and_workers(generator):
    states = fte.damage_states()[:5]
    pairs = {"dp": [(4, 0), (5, 1)]}
    one = training_features(generator, states, [3, 2, 2, 2, 2], 9, pairs, n_jobs=1, configurations_per_task=5)
    two = training_features(generator, states, [3, 2, 2, 2, 2], 9, pairs, n_jobs=2, configurations_per_task=2)
    np.testing.assert_array_equal(one["dp"], two["dp"])
    assert one["dp"].shape == (11, 400) and one["dp"].dtype == np.float32
    again = log_magnitude_features(generator.variants(states[1], 2, 9), pairs["dp"], dtype=np.float32)
    np.testing.assert_array_equal(again, one["dp"][3:5])
    assert not np.array_equal(generator.variants(states[1], 2, 10), generator.variants(states[1], 2, 9))
    with pytest.raises(ModelError, match="n_per_case"):
        training_features(generator, states, [1, 2], 9, pairs)


def test_variability_ranges_are_refused_out_of_range():
    with pytest.raises(ModelError, match="diagonal_std"):
        PhysicsVariability(diagonal_std=-0.1)
    with pytest.raises(ModelError, match="base_stiffness"):
        PhysicsVariability(base_stiffness=(1e9, 1e7))


# ------------------------------------------------------------------ the healthy-first classifier
@parametrize_with_checks([HealthyFirstClassifier(n_components=3),
                          HealthyFirstClassifier(n_components=3, healthy_class=0, false_alarm=0.2)])
def test_healthy_first_passes_scikit_learn_estimator_checks(estimator, check):
    check(estimator)


def _gaussian_classes(rng, n_healthy, n_other=200, shift=3.0, dim=6):
    X = [rng.normal(0, 1, (n_healthy, dim))]
    y = ["healthy"] * n_healthy
    for k in range(3):
        centre = np.zeros(dim)
        centre[k] = shift
        X.append(rng.normal(centre, 1, (n_other, dim)))
        y += [f"damaged{k}"] * n_other
    return np.vstack(X), np.array(y)


def test_healthy_threshold_holds_its_false_alarm_rate_on_held_out_healthy_samples():
    """α = 5 %: the held-out rate lies within the binomial 99.9 % range of its conformal bound."""
    rng = np.random.default_rng(4)
    X, y = _gaussian_classes(rng, 999)
    model = HealthyFirstClassifier(n_components=6, shrinkage=0.0, healthy_class="healthy", false_alarm=0.05).fit(X, y)
    held_out = _gaussian_classes(np.random.default_rng(5), 4000)[0][:4000]
    rate = np.mean(model.predict(held_out) != "healthy")
    low, high = binom.ppf([0.0005, 0.9995], 4000, 0.05) / 4000
    assert low - 0.02 <= rate <= high, rate
    plain = NearestOnly(model).predict(held_out)
    assert np.mean(plain != "healthy") > rate  # the plain rule calls more healthy samples damaged here
    proba = model.predict_proba(held_out[:50])
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert list(model.classes_[np.argmax(proba, axis=1)]) == list(model.predict(held_out[:50]))
    assert np.all((model.healthy_distance(held_out[:5]) >= 0))


def test_healthy_first_without_a_healthy_class_is_the_nearest_region_rule_and_works_in_a_pipeline():
    rng = np.random.default_rng(6)
    X, y = _gaussian_classes(rng, 100)
    plain = NearestRegionClassifier(n_components=4).fit(X, y)
    first = HealthyFirstClassifier(n_components=4).fit(X, y)
    assert first.healthy_index_ is None
    np.testing.assert_array_equal(first.predict(X), plain.predict(X))
    X, y = _gaussian_classes(rng, 300, shift=6.0)
    pipeline = make_pipeline(StandardScaler(), HealthyFirstClassifier(n_components=4, healthy_class="healthy"))
    assert np.mean(pipeline.fit(X, y).predict(X) == y) > 0.9
    with pytest.raises(ValueError, match="false_alarm"):
        HealthyFirstClassifier(false_alarm=0.0).fit(X, y)


@pytest.mark.parametrize("values, message", [
    ({"training": "catalogue"}, "detection.training = 'catalogue': must be 'physics'"),
    ({"false_alarm": 0.0}, "detection.false_alarm = 0.0"),
    ({"training_base_stiffness": (1e9, 1e7)}, "detection.training_base_stiffness"),
    ({"training_diagonal_std": 1.5}, "detection.training_diagonal_std = 1.5"),
    ({"training_healthy": 1}, "detection.training_healthy = 1: must be an integer >= 2"),
])
def test_detection_settings_refuse_bad_training_values(values, message):
    from frfdd.studies.fte_detect import DetectionSettings

    with pytest.raises(ModelError, match=message.replace("(", r"\(").replace(")", r"\)")):
        DetectionSettings(**values)


def test_training_features_and_the_fit_do_not_depend_on_blas_threads(generator):
    """The study pins its training and fits to one thread: the same rows and predictions under 1 and 2."""
    states = fte.damage_states()[:6]
    pairs = {"dp": [(4, 0), (5, 1)]}
    results = []
    for threads in (1, 2):
        with threadpool_limits(threads):
            X = training_features(generator, states, [12, 4, 4, 4, 4, 4], 3, pairs)["dp"]
            y = np.repeat([s.label for s in states], [12, 4, 4, 4, 4, 4])
            with threadpool_limits(1):
                model = HealthyFirstClassifier(n_components=8, healthy_class="undamaged", false_alarm=0.1).fit(X, y)
            results.append((X, model.predict(X), model.threshold_))
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_array_equal(results[0][1], results[1][1])
    assert results[0][2] == results[1][2]


def test_a_saved_detector_gives_the_same_predictions(tmp_path):
    """A fitted healthy-first classifier written to a file (pickle, as joblib.dump does) and read back
    gives the same predictions, probabilities and decision values."""
    import pickle

    from frfdd.detect import HealthyFirstClassifier

    rng = np.random.default_rng(3)
    X = np.vstack([rng.normal(0, 1, (150, 6)), rng.normal(3, 1, (150, 6)), rng.normal(-3, 1, (150, 6))])
    y = np.array(["undamaged"] * 150 + ["a"] * 150 + ["b"] * 150)
    fitted = HealthyFirstClassifier(n_components=4, healthy_class="undamaged", false_alarm=0.02).fit(X, y)
    path = tmp_path / "detector.pkl"
    path.write_bytes(pickle.dumps(fitted))
    loaded = pickle.loads(path.read_bytes())
    tests = rng.normal(0, 2, (40, 6))
    assert loaded.predict(tests).tolist() == fitted.predict(tests).tolist()
    np.testing.assert_array_equal(loaded.predict_proba(tests), fitted.predict_proba(tests))
    np.testing.assert_array_equal(loaded.decision_function(tests), fitted.decision_function(tests))
    assert loaded.threshold_ == fitted.threshold_


def _whole_array_h1(gen: TrainingGenerator, H: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The reference H1 draw: the Bartlett factor, the noise and the back substitution over whole arrays."""
    n, n_freq, _, n_in = H.shape
    L = np.zeros((n, n_freq, n_in, n_in), dtype=complex)
    for j in range(n_in):
        L[..., j, j] = np.sqrt(rng.gamma(gen.variability.n_avg - j, 1.0, (n, n_freq)))
        for k in range(j):
            L[..., j, k] = (rng.standard_normal((n, n_freq)) + 1j * rng.standard_normal((n, n_freq))) / np.sqrt(2)
    A = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2) * gen.noise_std[None, None, :, None]
    X = np.empty_like(A)
    for j in range(n_in - 1, -1, -1):
        rest = A[..., j].copy()
        for k in range(j + 1, n_in):
            rest -= X[..., k] * L[:, :, None, k, j]
        X[..., j] = rest / L[:, :, None, j, j]
    return H + X


def test_blocked_variants_are_the_whole_array_computation_bit_for_bit(generator):
    """Blocks of variants (a count that is not a multiple of the block), the H1 of two inputs in closed
    form, features written block by block: the numbers of the whole-array evaluation, bit for bit."""
    state = next(s for s in fte.damage_states() if s.label == "D6F2+D6F3")
    n = 37
    H = generator.exact_frf(state, generator.draw(n, np.random.default_rng(2)))
    np.testing.assert_array_equal(generator.measure(H, np.random.default_rng(4)),
                                  _whole_array_h1(generator, H, np.random.default_rng(4)))
    rng = np.random.default_rng(np.random.SeedSequence([5, zlib.crc32(state.label.encode())], spawn_key=(7,)))
    composed = generator.measure(generator.exact_frf(state, generator.draw(n, rng)), rng)
    np.testing.assert_array_equal(generator.variants(state, n, 5), composed)
    pairs = [[(4, 0), (5, 1)], [(o, i) for o in range(8) for i in range(2)]]
    out = [np.empty((n, len(p) * generator.lines.size), dtype=np.float32) for p in pairs]
    generator.variant_features(state, n, 5, pairs, out)
    for p, o in zip(pairs, out):
        np.testing.assert_array_equal(o, log_magnitude_features(composed, p, dtype=np.float32))
    with pytest.raises(ModelError, match="two inputs"):
        generator.measure(H[..., :1], np.random.default_rng(4))
