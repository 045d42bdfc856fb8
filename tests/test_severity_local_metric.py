"""The severity reading in a member's own metric (``SeverityInterpolator(scatter=…, local_weight=…)``, ``ladder_scatter``)."""

import numpy as np
import pytest

from frfdd.detect.classifier import NearestRegionClassifier
from frfdd.detect.severity import SeverityInterpolator, ladder_scatter
from frfdd.errors import FrfddError, OptionError
from frfdd.studies.fte_robustness import RobustnessSettings

CENTRES = {"ok": [0.0, 0.0], "A-50": [2.0, 0.0], "A": [4.0, 0.0], "B-50": [0.0, 2.0], "B": [0.0, 4.0]}
LADDERS = {"A": [(0.0, "ok"), (0.5, "A-50"), (1.0, "A")], "B": [(0.0, "ok"), (0.5, "B-50"), (1.0, "B")]}


@pytest.fixture(scope="module")
def fitted():
    rng = np.random.default_rng(5)
    X = np.vstack([rng.normal(c, 0.2, (40, 2)) for c in CENTRES.values()])
    y = np.repeat(list(CENTRES), 40)
    return NearestRegionClassifier(n_components=2, shrinkage=1.0).fit(X, y), X, y


def _features(clf, z):
    """Feature rows of projected points (the two components span the plane: exact)."""
    return np.atleast_2d(z) @ clf.components_ + clf.mean_


def test_reading_is_the_projection_in_the_mixed_metric(fitted):
    """A straight ladder: the reading is ``s_0 + (s_1 − s_0) (z − c_0)ᵀQd / dᵀQd`` with ``Q = ((1 − w)Σ + wS)⁻¹``."""
    clf, X, y = fitted
    c = dict(zip(clf.classes_, clf.centroids_))
    S = np.array([[0.05, 0.03], [0.03, 0.04]])  # correlated: the reading moves off the pooled projection
    z = c["A-50"] + 0.4 * (c["A"] - c["A-50"]) + 0.3 * np.array([-(c["A"] - c["A-50"])[1], (c["A"] - c["A-50"])[0]])
    plain = SeverityInterpolator(clf, LADDERS).fit(X, y).estimate(_features(clf, z))
    for w in (0.25, 0.75, 1.0):
        local = SeverityInterpolator(clf, LADDERS, scatter={"A": S}, local_weight=w).fit(X, y)
        e = local.estimate(_features(clf, z))
        Q = np.linalg.inv((1 - w) * np.linalg.inv(clf.precision_) + w * S)
        d = c["A"] - c["A-50"]
        t = float((z - c["A-50"]) @ Q @ d / (d @ Q @ d))
        assert 0 < t < 1
        assert e.member == plain.member == ["A"]  # the member's choice keeps the pooled metric
        assert abs(e.severity[0] - (0.5 + 0.5 * t)) < 1e-9
    isotropic = float((z - c["A-50"]) @ clf.precision_ @ d / (d @ clf.precision_ @ d))
    assert abs(plain.severity[0] - (0.5 + 0.5 * isotropic)) < 1e-9 and abs(t - isotropic) > 0.01


def test_zero_weight_or_no_scatter_is_the_pooled_reading(fitted):
    clf, X, y = fitted
    rng = np.random.default_rng(6)
    rows = rng.normal(1.5, 1.0, (25, 2))
    plain = SeverityInterpolator(clf, LADDERS).fit(X, y).estimate(rows)
    zero = SeverityInterpolator(clf, LADDERS, scatter={"A": np.eye(2), "B": np.eye(2)}, local_weight=0).fit(X, y)
    e = zero.estimate(rows)
    assert e.member == plain.member and np.array_equal(e.severity, plain.severity)
    only_b = SeverityInterpolator(clf, LADDERS, scatter={"B": np.diag([0.01, 1.0])}).fit(X, y).estimate(rows)
    on_a = np.array([m == "A" for m in plain.member])
    assert only_b.member == plain.member and np.array_equal(only_b.severity[on_a], plain.severity[on_a])


def test_ladder_scatter_is_the_pooled_within_group_covariance(fitted):
    clf, _, _ = fitted
    rng = np.random.default_rng(7)
    groups = [rng.normal(0.0, 1.0, (6, 2)), rng.normal(3.0, 2.0, (4, 2)), rng.normal(1.0, 1.0, (1, 2))]
    Z = [(g - clf.mean_) @ clf.components_.T for g in groups]
    expected = sum((z - z.mean(0)).T @ (z - z.mean(0)) for z in Z) / (5 + 3 + 0)
    assert np.allclose(ladder_scatter(clf, groups), expected, rtol=1e-12, atol=1e-14)
    with pytest.raises(OptionError, match="groups"):
        ladder_scatter(clf, [np.zeros((1, 2)), np.zeros((1, 2))])  # no degree of freedom
    with pytest.raises(OptionError, match="groups\\[0\\]"):
        ladder_scatter(clf, [np.zeros((3, 5))])
    with pytest.raises(OptionError, match="fitted"):
        ladder_scatter(NearestRegionClassifier(), groups)


@pytest.mark.parametrize("kwargs, match", [
    ({"local_weight": 1.5}, "local_weight"), ({"local_weight": -0.1}, "local_weight"),
    ({"local_weight": True}, "local_weight"), ({"local_weight": "0.5"}, "local_weight"),
    ({"scatter": {"C": np.eye(2)}}, "no ladder"), ({"scatter": {"A": np.eye(3)}}, "shape"),
    ({"scatter": {"A": np.array([[1.0, 0.5], [0.0, 1.0]])}}, "symmetric"),
    ({"scatter": {"A": np.full((2, 2), np.nan)}}, "finite"),
    ({"scatter": {"A": np.zeros((2, 2))}, "local_weight": 1.0}, "positive definite"),
])
def test_bad_scatter_settings_are_refused(fitted, kwargs, match):
    clf, _, _ = fitted
    with pytest.raises(OptionError, match=match):
        SeverityInterpolator(clf, LADDERS, **kwargs)


def test_robustness_settings_check_the_local_weight():
    assert RobustnessSettings().severity_local_weight == 0.75 and RobustnessSettings().ladder_variants == 100
    assert RobustnessSettings(severity_local_weight=0).severity_local_weight == 0.0
    for bad in (1.2, -0.5, "a", None):
        with pytest.raises(FrfddError, match="robustness"):
            RobustnessSettings(severity_local_weight=bad)
