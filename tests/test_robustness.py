"""The robustness study's pieces: nuisance levels, settings checks, and the severity ladder on a closed form."""

import numpy as np
import pytest

from frfdd.detect.classifier import NearestRegionClassifier
from frfdd.detect.severity import SeverityInterpolator
from frfdd.errors import FrfddError
from frfdd.structures.fte_rig import RigSettings
from frfdd.studies.fte_robustness import RobustnessSettings, nuisance_levels


def test_nuisance_levels_change_one_setting_each_with_their_own_seeds():
    rig = RigSettings()
    levels = nuisance_levels(rig, RobustnessSettings())
    assert len(levels) == 4 + 4 + 4 + 3
    seeds = {(x.draw.rig.reassembly_seed, x.draw.test_seed, x.draw.baseline_seed) for x in levels}
    assert len(seeds) == len(levels)  # no two levels share a structure or a test draw
    for x in levels:
        changed = {k for k, v in x.draw.rig.as_dict().items() if v != rig.as_dict()[k]} - {"reassembly_seed"}
        expected = {"noise": {"noise"}, "re-assembly scatter": {"reassembly_std"}, "base stiffness": {"base"},
                    "temperature": {"temperature_std"}}[x.nuisance]
        assert changed <= expected
    clamped = [x for x in levels if x.value == "clamped"]
    assert len(clamped) == 1 and clamped[0].draw.rig.base is None
    assert nuisance_levels(rig, RobustnessSettings()) == levels  # seeded, repeatable


@pytest.mark.parametrize("values", [{"severities": (0.0, 0.5)}, {"severities": (1.0,)}, {"noise": ()},
                                    {"base_translational": (-1.0,)}, {"sets_per_configuration": 0},
                                    {"temperature_std": ("a",)}])
def test_robustness_settings_refuse_bad_values(values):
    with pytest.raises(FrfddError, match="robustness"):
        RobustnessSettings(**values)


def test_severity_ladder_reads_positions_between_classes_exactly():
    """On a straight ladder with identity whitening the severity is the projection's position."""
    rng = np.random.default_rng(3)
    centres = {"ok": [0.0, 0.0, 0.0], "A-50": [2.0, 0.0, 0.0], "A": [4.0, 0.0, 0.0], "B-50": [0.0, 0.0, 2.0],
               "B": [0.0, 0.0, 4.0]}
    X = np.vstack([rng.normal(c, 0.2, (40, 3)) for c in centres.values()])
    y = np.repeat(list(centres), 40)
    clf = NearestRegionClassifier(n_components=3, shrinkage=1.0).fit(X, y)  # isotropic metric
    ladders = {"A": [(0.0, "ok"), (0.5, "A-50"), (1.0, "A")], "B": [(0.0, "ok"), (0.5, "B-50"), (1.0, "B")]}
    est = SeverityInterpolator(clf, ladders).fit(X, y)
    c = dict(zip(clf.classes_, clf.centroids_ @ clf.components_ + clf.mean_))
    for t in (0.2, 0.7):  # points on the polyline between the fitted centroids
        point = c["A-50"] + t * (c["A"] - c["A-50"])
        e = est.estimate(point[None])
        assert e.member == ["A"] and abs(e.severity[0] - (0.5 + 0.5 * t)) < 1e-9
        assert e.low[0] < e.severity[0] < e.high[0]
    assert est.estimate(c["ok"][None]).member == [None]
    # a feature vector as a ladder step: the midpoint between the healthy and half classes
    mid = 0.5 * (c["ok"] + c["B-50"])
    with_step = SeverityInterpolator(clf, {"B": [(0.0, "ok"), (0.2, mid), (0.5, "B-50"), (1.0, "B")]}).fit(X, y)
    point = c["ok"] + 0.75 * (mid - c["ok"])
    assert abs(with_step._along(with_step._project(point[None])[0], "B") - 0.15) < 1e-9
    with pytest.raises(FrfddError, match="ascending"):
        SeverityInterpolator(clf, {"A": [(0.0, "ok"), (0.0, "A")]})
    with pytest.raises(FrfddError, match="not a class"):
        SeverityInterpolator(clf, {"A": [(0.0, "ok"), (0.5, "C")]})


def test_known_factor_bound_matches_closed_forms_and_refuses_bad_input():
    """One member and one factor: located always, and P(|(1 − s) σ z| ≤ tol) = 2Φ(tol / ((1 − s) σ)) − 1."""
    from scipy.stats import norm

    from frfdd.detect.severity import known_factor_bound
    from frfdd.errors import OptionError

    one = known_factor_bound(0.4, (0.1,), 1, n_draws=200_000, seed=1)
    expected = 2 * norm.cdf(0.1 / (0.6 * 0.1)) - 1
    assert one.located == 1.0 and abs(one.within - expected) < 3 * np.sqrt(expected * (1 - expected) / 200_000)
    exact = known_factor_bound(0.25, (0.0,), 32, n_draws=1000)  # no scatter: the damaged member is the softest
    assert exact.located == 1.0 and exact.within == 1.0
    mild, strong = (known_factor_bound(s, (0.03, 0.10), 32, n_draws=20_000) for s in (0.25, 0.65))
    assert mild.located < 0.75 < 0.99 < strong.located  # a 25 % loss hides in the re-assembly scatter
    for bad in [dict(loss=1.0), dict(loss=0.3, factor_stds=()), dict(loss=0.3, factor_stds=(-0.1,)),
                dict(loss=0.3, n_members=0)]:
        with pytest.raises(OptionError):
            known_factor_bound(**{"factor_stds": (0.1,), "n_members": 4, **bad})
