"""The truss as an adapter of the variant engine (frfdd.structures.fte_variants), and the healthy-first classifier."""

from __future__ import annotations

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
)
from frfdd.dynamics import ModalDamping
from frfdd.errors import OptionError
from frfdd.fe.elements import Spring
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import case_of
from frfdd.structures.fte_variants import truss_engine, truss_variability
from frfdd.variants import VariantDraws, variant_features


@pytest.fixture(scope="module")
def engine():
    return truss_engine(fte.INITIAL, ModalDamping(0.01), fte.frequency_lines(200))


def _draws(factors, modulus, base_factor, n_damping) -> VariantDraws:
    return VariantDraws(factors=np.asarray(factors)[None], modulus=np.array([modulus]),
                        boundary=np.array([base_factor]), damping=np.ones((1, n_damping)))


def _exact(engine, damage, factors, modulus, base_factor, zeta=0.01):
    """Accelerances of a variant from the truss built directly (``fte.build`` with its base, group factors by
    element name) and all its modes."""
    nominal = engine.cases_model.base
    base = fte.FlexibleBase(nominal.translational * base_factor, nominal.rotational * base_factor,
                            nominal.plate_mass, nominal.plate_inertia)
    model = fte.build(fte.INITIAL, damage, base=base)
    groups = dict(zip(engine.parts.factor_names, factors))
    stiffness = {}
    for eid, element in model.elements.items():
        if isinstance(element, Spring) or not hasattr(element, "n2"):
            continue
        key = element.name if element.name[0] == "D" else element.name[:element.name.index("C")]  # D3F1, L4, B4
        stiffness[eid] = modulus * groups[key]
    system = model.assemble(stiffness_factors=stiffness)
    w2, phi = scipy.linalg.eigh(system.K.toarray(), system.M.toarray())
    omega = 2 * np.pi * engine.freqs
    o, i = system.dofs.indices(list(fte.OUTPUTS)), system.dofs.indices(list(fte.INPUTS))
    denom = w2[None] - omega[:, None] ** 2 + 2j * zeta * np.sqrt(w2) * omega[:, None]
    return -(omega**2)[:, None, None] * np.einsum("om,im,fm->foi", phi[o], phi[i], 1 / denom)


def test_the_truss_factors_are_its_diagonals_longeron_bays_and_batten_levels(engine):
    assert engine.parts.factor_names == (*fte.diagonal_names(), *(f"L{b}" for b in range(1, 9)),
                                         *(f"B{b}" for b in range(1, 9)))
    assert engine.parts.rest_elements == () and len(engine.parts.boundary_elements) == 4
    assert engine.n_damping == 24 + 24 + 32  # modes, the base DOFs' and one shape per diagonal


@pytest.mark.parametrize("label", ["undamaged", "D2F0-50", "D6F2+D6F3"])
def test_reduced_variants_match_the_directly_built_model(engine, label):
    """Every nuisance at once (12 % diagonals, 3 % joints, soft base, modulus): log|H| within noise level."""
    damage = next(s for s in fte.damage_states() if s.label == label)
    rng = np.random.default_rng(3)
    factors = np.r_[1 + 0.12 * rng.standard_normal(32), 1 + 0.03 * rng.standard_normal(16)]
    base_factor = 3e7 / engine.cases_model.base.translational
    with threadpool_limits(1):
        fast = engine.noise_free(case_of(damage), _draws(factors, 1.004, base_factor, engine.n_damping))[0]
        exact = _exact(engine, damage, factors, 1.004, base_factor)
    error = np.abs(np.log10(np.abs(fast)) - np.log10(np.abs(exact)))
    assert np.median(error) < 2e-3 and np.percentile(error, 95) < 2e-2


def test_area_loss_variants_match_the_built_model_and_a_half_loss_is_the_half_area_case(engine):
    """Severities between the catalogue's: the thinner tube in the Ritz basis against the direct build; a loss of
    0.5 under the half-area label gives the half-area configuration's variants bit for bit."""
    rng = np.random.default_rng(5)
    factors = np.r_[1 + 0.12 * rng.standard_normal(32), 1 + 0.03 * rng.standard_normal(16)]
    base_factor = 2e8 / engine.cases_model.base.translational
    damage = fte.Damage(area_loss=(("D4F1", 0.3),), label="D4F1-30")
    with threadpool_limits(1):
        fast = engine.noise_free(case_of(damage), _draws(factors, 0.997, base_factor, engine.n_damping))[0]
        exact = _exact(engine, damage, factors, 0.997, base_factor)
        intact = _exact(engine, fte.UNDAMAGED, factors, 0.997, base_factor)
        half = engine.variants(case_of(fte.Damage(half_area=("D4F1",), label="D4F1-50")), 3, seed=9)
        loss = engine.variants(engine.cases_model.case_at("D4F1", 0.5), 3, seed=9)
    error = np.abs(np.log10(np.abs(fast)) - np.log10(np.abs(exact)))
    change = np.abs(np.log10(np.abs(exact)) - np.log10(np.abs(intact)))
    assert np.median(error) < 2e-3 and np.percentile(error, 95) < 2e-2
    assert np.median(change) > 5 * np.median(error)  # the loss is seen, far above the basis's error
    assert np.array_equal(half, loss)


def test_nominal_variant_is_the_exact_model_and_the_base_range_matters(engine):
    nominal = engine.nominal(case_of(fte.UNDAMAGED))
    exact = _exact(engine, fte.UNDAMAGED, np.ones(48), 1.0, 1.0)
    error = np.abs(np.log10(np.abs(nominal)) - np.log10(np.abs(exact)))  # the higher modes' two-term residual
    assert np.median(error) < 1e-4 and error.max() < 6e-3
    soft = engine.noise_free(case_of(fte.UNDAMAGED), _draws(np.ones(48), 1.0, 2e7 / engine.cases_model.base.translational,
                                                           engine.n_damping))[0]
    assert np.max(np.abs(np.log10(np.abs(soft)) - np.log10(np.abs(nominal)))) > 0.1


def test_truss_variants_do_not_depend_on_workers_and_bad_counts_are_refused(engine):
    states = [case_of(s) for s in fte.damage_states()[:5]]
    pairs = {"dp": [(4, 0), (5, 1)]}
    one = variant_features(engine, states, [3, 2, 2, 2, 2], 9, pairs, n_jobs=1)
    two = variant_features(engine, states, [3, 2, 2, 2, 2], 9, pairs, n_jobs=2, cases_per_task=2)
    np.testing.assert_array_equal(one["dp"], two["dp"])
    with pytest.raises(OptionError, match="n_per_case"):
        variant_features(engine, states, [1, 2], 9, pairs)


def test_variability_ranges_are_refused_out_of_range():
    with pytest.raises(OptionError, match="std = -0.1"):
        truss_variability(diagonal_std=-0.1)
    with pytest.raises(OptionError, match="boundary_range"):
        truss_variability(base_stiffness=(1e9, 1e7))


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

    with pytest.raises(OptionError, match=message.replace("(", r"\(").replace(")", r"\)")):
        DetectionSettings(**values)


def test_training_features_and_the_fit_do_not_depend_on_blas_threads(engine):
    """The study pins its training and fits to one thread: the same rows and predictions under 1 and 2."""
    states = [case_of(s) for s in fte.damage_states()[:6]]
    pairs = {"dp": [(4, 0), (5, 1)]}
    results = []
    for threads in (1, 2):
        with threadpool_limits(threads):
            X = variant_features(engine, states, [12, 4, 4, 4, 4, 4], 3, pairs)["dp"]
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
