"""Detection: curve-fit matcher, pattern classifier (scikit-learn checks), augmentation, evaluation."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.estimator_checks import parametrize_with_checks

from frfdd.catalogue import Baseline
from frfdd.structures.fte_catalogue import FteCatalogue
from frfdd.detect import (
    CurveFitMatcher,
    NearestRegionClassifier,
    augment_log_magnitudes,
    evaluate,
    log_magnitude_features,
    pair_indices,
)
from frfdd.dynamics import ModalDamping
from frfdd.structures import fte


@pytest.fixture(scope="module")
def truss_catalogue():
    model = FteCatalogue()
    lines = fte.frequency_lines(120)
    baseline = Baseline(model.baseline(), lines, fte.INPUTS, fte.OUTPUTS, ModalDamping(0.01))
    data = np.stack([baseline.run(model, case).data for case in model.cases])
    return data, [c.label for c in model.cases], lines


@parametrize_with_checks([NearestRegionClassifier(n_components=3)])
def test_classifier_passes_scikit_learn_estimator_checks(estimator, check):
    check(estimator)


def test_matcher_finds_the_exact_case_on_noise_free_catalogue_data(truss_catalogue):
    data, labels, _ = truss_catalogue
    for pairs in (list(fte.DRIVING_POINTS), None):
        feats = log_magnitude_features(data, pair_indices(fte.OUTPUTS, fte.INPUTS, pairs))
        matcher = CurveFitMatcher(feats, labels)
        assert list(matcher.predict(feats)) == labels
        costs = matcher.costs(feats)
        np.testing.assert_allclose(np.diag(costs), 0.0, atol=1e-8)
        # eq 11 by its definition, for one pair of cases
        direct = np.sum((feats[5] - feats[17]) ** 2)
        assert costs[5, 17] == pytest.approx(direct, rel=1e-10)
        ranked = matcher.rank(feats[[40]], top=3)[0]
        assert ranked.best == labels[40] and np.all(np.diff(ranked.costs) >= 0)


def test_shift_matcher_cancels_a_common_model_error(truss_catalogue):
    """A test = catalogue case × a fixed error curve: the plain matcher may fail, the shift matcher not."""
    data, labels, _ = truss_catalogue
    feats = log_magnitude_features(data, pair_indices(fte.OUTPUTS, fte.INPUTS, list(fte.DRIVING_POINTS)))
    error = 0.3 * np.sin(np.linspace(0, 40, feats.shape[1]))  # model error in log|H|, same in every state
    tests = feats + error
    measured_baseline = feats[0] + error
    shift = CurveFitMatcher(feats, labels, reference=feats[0])
    assert list(shift.predict(tests - measured_baseline)) == labels


def test_classifier_recovers_cases_from_augmented_data_and_works_in_a_pipeline(truss_catalogue):
    data, labels, lines = truss_catalogue
    idx = pair_indices(fte.OUTPUTS, fte.INPUTS, list(fte.DRIVING_POINTS))
    o, i = np.array([p[0] for p in idx]), np.array([p[1] for p in idx])
    train = augment_log_magnitudes(data, lines, 6, np.random.default_rng(1))[:, :, :, o, i]
    test = augment_log_magnitudes(data, lines, 2, np.random.default_rng(2))[:, :, :, o, i]
    flat = lambda a: a.transpose(0, 1, 3, 2).reshape(-1, a.shape[2] * a.shape[3])  # noqa: E731
    y_train, y_test = np.repeat(labels, 6), np.repeat(labels, 2)
    model = NearestRegionClassifier(n_components=40).fit(flat(train), y_train)
    assert model.components_.shape == (40, 240)
    assert np.mean(model.predict(flat(test)) == y_test) > 0.9
    proba = model.predict_proba(flat(test[:2]))
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    pipeline = make_pipeline(StandardScaler(), NearestRegionClassifier())
    search = GridSearchCV(pipeline, {"nearestregionclassifier__n_components": [5, 20]}, cv=2)
    search.fit(flat(train[:20]), y_train[:120])
    assert search.best_params_["nearestregionclassifier__n_components"] in (5, 20)


def test_augmentation_stretches_the_frequency_axis_like_a_stiffness_factor():
    """A(f; (1+δ)K) = A(f/√(1+δ); K): compared with the exact FRF of a stiffened model."""
    model = FteCatalogue()
    lines = fte.frequency_lines(200)
    system = model.baseline()
    base = Baseline(system, lines, fte.INPUTS, fte.OUTPUTS, ModalDamping(0.01)).baseline_frf()
    stiff = Baseline(system.with_matrices(K=1.004 * system.K), lines, fte.INPUTS, fte.OUTPUTS,
                     ModalDamping(0.01)).baseline_frf()

    class Fixed:  # a generator whose normal draws give δ = +0.004 and no noise
        def standard_normal(self, shape):
            return np.full(shape, 2.0)

    out = augment_log_magnitudes(base[None], lines, 1, Fixed(), modulus_std=0.002, noise=0.0)[0, 0]
    inner = slice(5, -5)
    error = np.abs(out[inner] - np.log10(np.abs(stiff[inner])))
    assert np.median(error) < 2e-3  # linear interpolation on 0.27-Hz lines


def test_evaluation_counts_on_a_hand_made_confusion_example():
    category_of = {"u": "undamaged", "a": "50%", "b": "50%", "c": "100%"}
    true = ["u"] * 4 + ["a"] * 4 + ["b"] * 4 + ["c"] * 4
    predicted = (["u", "u", "u", "a"]      # 3/4: majority correct
                 + ["a", "a", "b", "b"]    # 2/4: not a strict majority
                 + ["b", "b", "b", "u"]    # 3/4
                 + ["c", "c", "c", "c"])   # 4/4
    e = evaluate(true, predicted, category_of, ["undamaged", "50%", "100%"])
    assert e.tests_correct == {"undamaged": 3, "50%": 5, "100%": 4}
    assert e.tests_total == {"undamaged": 4, "50%": 8, "100%": 4}
    assert e.configs_correct == {"undamaged": 1, "50%": 1, "100%": 1}
    assert e.configs_total == {"undamaged": 1, "50%": 2, "100%": 1}
    assert e.accuracy == pytest.approx(12 / 16)
    assert e.confusions == [("a", "b", 2), ("b", "u", 1), ("u", "a", 1)]
    assert e.per_configuration == {"u": 0.75, "a": 0.5, "b": 0.75, "c": 1.0}
    rows = e.rows()
    assert rows[-1] == {"category": "overall", "tests_pct": 75.0, "configurations": "3/4"}
    with pytest.raises(ValueError, match="without a category"):
        evaluate(["z"], ["z"], category_of)
    with pytest.raises(ValueError, match="2 true labels but 1"):
        evaluate(["u", "u"], ["u"], category_of)


def test_features_refuse_zeros_and_mismatched_grids(truss_catalogue):
    data, labels, _ = truss_catalogue
    feats = log_magnitude_features(data, pair_indices(fte.OUTPUTS, fte.INPUTS, list(fte.DRIVING_POINTS)))
    with pytest.raises(ValueError, match="undefined"):
        log_magnitude_features(np.zeros((1, 4, 8, 2)), [(0, 0)])
    with pytest.raises(ValueError, match="different FRFs or frequency lines"):
        CurveFitMatcher(feats, labels).costs(feats[:, :100])
    with pytest.raises(ValueError, match="not all among"):
        pair_indices(fte.OUTPUTS, fte.INPUTS, [("99:ux", "81:ux")])


def _whole_array_logs(data, pairs, dtype=np.float64):
    """The reference form of the features: every chosen FRF gathered, then ``log10|H|``."""
    data = data[None] if data.ndim == 3 else data
    o, i = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    logs = np.log10(np.abs(data[:, :, o, i]))
    return np.ascontiguousarray(logs.transpose(0, 2, 1).reshape(data.shape[0], -1), dtype=dtype)


@pytest.mark.parametrize("block", [None, 150])
def test_blocked_features_are_the_whole_array_logs_bit_for_bit(block, monkeypatch):
    """Blocks of sets, FRFs read in place or gathered: the same numbers as one whole-array evaluation."""
    from frfdd.measure import features

    if block:
        monkeypatch.setattr(features, "BLOCK_VALUES", block)  # a few sets per block (and one set, over it)
    rng = np.random.default_rng(8)
    data = (rng.standard_normal((23, 50, 8, 2)) + 1j * rng.standard_normal((23, 50, 8, 2))) * 10.0 ** rng.uniform(-3, 2)
    every = pair_indices(fte.OUTPUTS, fte.INPUTS, None)
    for pairs in (every, pair_indices(fte.OUTPUTS, fte.INPUTS, list(fte.DRIVING_POINTS)), [(7, 1), (0, 0), (7, 1)]):
        for dtype in (np.float64, np.float32):
            np.testing.assert_array_equal(log_magnitude_features(data, pairs, dtype), _whole_array_logs(data, pairs, dtype))
    np.testing.assert_array_equal(log_magnitude_features(data[3], every), _whole_array_logs(data[3], every))
    np.testing.assert_array_equal(log_magnitude_features(data[:, ::3], every), _whole_array_logs(data[:, ::3], every))
    assert log_magnitude_features(data, every, np.float32).dtype == np.float32


def _fitted(dim=30, classes=6, per=40, seed=4, dtype=np.float64):
    rng = np.random.default_rng(seed)
    centres = rng.normal(0, 3, (classes, dim))
    X = np.vstack([c + rng.normal(0, 1, (per, dim)) for c in centres]).astype(dtype)
    y = np.repeat([f"c{k}" for k in range(classes)], per)
    return X, y, rng


def test_classifier_distances_are_the_three_term_form_and_shared_predictions_agree():
    """The whitened one-product distances match the reference form to round-off, predictions unchanged;
    the healthy-first and nearest rules from one evaluation are each rule's own predictions."""
    from frfdd.detect import HealthyFirstClassifier, NearestOnly

    X, y, rng = _fitted()
    for shrinkage in (0.1, 0.0):
        model = HealthyFirstClassifier(n_components=12, shrinkage=shrinkage, healthy_class="c0", false_alarm=0.05)
        model.fit(X.astype(np.float32), y)
        tests = X[::7] + rng.normal(0, 0.5, X[::7].shape)
        fast, reference = model.distances(tests), model._reference_distances(tests)
        np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-11 * reference.max())
        plain = NearestRegionClassifier.predict(model, tests)
        np.testing.assert_array_equal(plain, model.classes_[np.argmin(reference, axis=1)])
        both = model.predict_with_nearest(tests)
        np.testing.assert_array_equal(both[0], model.predict(tests))
        np.testing.assert_array_equal(both[1], NearestOnly(model).predict(tests))
        # float32 rows (the fit's healthy threshold) take the reference form, in their own precision
        np.testing.assert_array_equal(model.distances(tests.astype(np.float32)),
                                      model._reference_distances(tests.astype(np.float32)))
    legacy = NearestRegionClassifier(n_components=12).fit(X, y)  # fitted before the whitened form existed
    expected = legacy.predict(tests)
    for name in ("projection_", "offset_", "whitened_centroids_", "centroid_norms_"):
        delattr(legacy, name)
    np.testing.assert_array_equal(legacy.predict(tests), expected)


def test_matcher_costs_are_the_direct_misfits_and_ties_go_to_the_first_case():
    from frfdd.detect.curve_fit import log_magnitude_misfit

    X, _, rng = _fitted(dim=200, classes=9, per=1)
    catalogue = np.vstack([X, X[4]])  # case 9 is case 4 again: a tie to round-off
    labels = [f"case{k}" for k in range(catalogue.shape[0])]
    matcher = CurveFitMatcher(catalogue, labels)
    tests = catalogue[[4, 2, 7]] + rng.normal(0, 1e-3, (3, 200))
    costs = matcher.costs(tests)
    direct = np.array([[log_magnitude_misfit(t, f) for f in catalogue] for t in tests])
    np.testing.assert_allclose(costs, direct, rtol=1e-9, atol=1e-9 * direct.max())
    assert list(matcher.predict(tests)) == ["case4", "case2", "case7"]


def test_reused_distances_give_the_same_bits_once_per_array_and_only_inside_the_block():
    from frfdd.detect import HealthyFirstClassifier, NearestOnly

    rng = np.random.default_rng(4)
    X = np.vstack([rng.normal(0, 1, (40, 30)), rng.normal(0.8, 1, (40, 30)), rng.normal(-0.8, 1, (40, 30))])
    y = np.repeat(["ok", "a", "b"], 40)
    model = HealthyFirstClassifier(n_components=5, healthy_class="ok", false_alarm=0.05).fit(X, y)
    T = rng.normal(0.3, 1, (25, 30))
    plain = (model.distances(T), model.predict(T), NearestOnly(model).predict(T))
    calls = []
    computed = model._computed_distances
    model._computed_distances = lambda A: calls.append(1) or computed(A)
    with model.reused_distances():
        shared = (model.distances(T), model.predict(T), NearestOnly(model).predict(T))
        model.distances(T.copy())  # another array: computed again
    assert len(calls) == 2 and not hasattr(model, "_distance_memo")
    np.testing.assert_array_equal(plain[0], shared[0])
    assert plain[1].tolist() == shared[1].tolist() and plain[2].tolist() == shared[2].tolist()
