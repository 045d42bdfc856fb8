"""The baseline change test and the baseline-checked classifier."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binom

from frfdd.detect.baseline import BaselineChangeTest, BaselineCheckedClassifier
from frfdd.detect.classifier import NearestRegionClassifier
from frfdd.measure.features import pair_indices
from frfdd.dynamics import ModalDamping
from frfdd.errors import FrfddError
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import case_of
from frfdd.structures.fte_variants import truss_engine
from frfdd.variants import remeasured_differences


def test_change_threshold_holds_its_false_alarm_rate_on_held_out_pairs():
    """α = 5 %, correlated non-Gaussian differences: the held-out rate is within the binomial 99.9 % range."""
    rng = np.random.default_rng(2)
    mix = rng.normal(size=(12, 12))

    def pairs(n, r):
        return (r.standard_t(5, size=(n, 12)) * np.linspace(0.5, 3.0, 12)) @ mix

    test = BaselineChangeTest(false_alarm=0.05).fit(pairs(1999, rng))
    held_out = pairs(8000, np.random.default_rng(3))
    rate = np.mean(test.predict(held_out))
    low, high = binom.ppf([0.0005, 0.9995], 8000, 0.05) / 8000
    assert low - 0.02 <= rate <= high, rate
    assert test.n_held_out_ == 999  # round(0.5 · 1999) rows set the scale
    assert np.all(test.statistic(held_out[:3]) >= 0)


def test_change_test_on_the_truss_model_holds_its_rate_and_sees_a_half_area_diagonal():
    """Physics pairs (the same variant measured twice): held-out rate within range; a 50 % diagonal is a change."""
    lines = fte.frequency_lines(100)
    gen = truss_engine(fte.INITIAL, ModalDamping(0.01), lines)
    p = {"16": pair_indices(fte.OUTPUTS, fte.INPUTS, None)}
    test = BaselineChangeTest(false_alarm=0.05).fit(remeasured_differences(gen, 400, seed=1, pairs=p)["16"])
    held_out = remeasured_differences(gen, 400, seed=2, pairs=p)["16"]
    rate = np.mean(test.predict(held_out))
    low, high = binom.ppf([0.0005, 0.9995], 400, 0.05) / 400
    assert low - 0.02 <= rate <= high, rate
    # a half-area diagonal against the intact structure's nominal FRFs: changed, far beyond the threshold
    from frfdd.measure.features import log_magnitude_features

    intact = log_magnitude_features(gen.nominal(case_of(fte.UNDAMAGED))[None], p["16"])
    half = log_magnitude_features(gen.nominal(case_of(fte.Damage(half_area=("D4F2",), label="D4F2-50")))[None], p["16"])
    assert test.statistic(half - intact)[0] > 3 * test.threshold_
    # pair k does not depend on how many pairs are drawn
    fewer = remeasured_differences(gen, 250, seed=1, pairs=p, n_jobs=2)["16"]
    np.testing.assert_array_equal(fewer, remeasured_differences(gen, 400, seed=1, pairs=p)["16"][:250])


def test_baseline_checked_classifier_names_healthy_only_while_unchanged():
    rng = np.random.default_rng(0)
    centres = {"ok": 0.0, "A": 2.0, "B": -2.0}
    X = np.vstack([rng.normal(c, 0.5, (60, 3)) for c in centres.values()])
    y = np.repeat(list(centres), 60)
    clf = NearestRegionClassifier(n_components=3).fit(X, y)
    test = BaselineChangeTest(false_alarm=0.01).fit(rng.normal(0, 0.02, (400, 3)))
    model = BaselineCheckedClassifier(test, clf, "ok")
    baseline = np.full(3, 0.6)  # this structure's own healthy state, off the class centre
    sets = np.vstack([baseline + 0.01, baseline + [0.0, 0.0, 0.4], baseline - 3.0])
    assert model.predict(sets, baseline).tolist() == ["ok", "A", "B"]  # changed towards A / B
    assert model.changed(sets, baseline).tolist() == [False, True, True]
    with pytest.raises(FrfddError, match="healthy_class"):
        BaselineCheckedClassifier(test, clf, "healthy")
    with pytest.raises(FrfddError, match="false_alarm"):
        BaselineChangeTest(false_alarm=1.0).fit(np.zeros((5, 3)))
