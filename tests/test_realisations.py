"""Table 3 over realisations of the as-built truss: intervals, seeds, the rig's shared build.

Unit checks only (no study is run here; the quick study's outputs are checked in
tests/test_cli_study.py).
"""

import math

import numpy as np
import pytest

from frfdd.detect import evaluate
from frfdd.detect.intervals import spread_over_realisations, t_interval, wilson_interval
from frfdd.fe.elements import Spring
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from frfdd.studies.fte_realisations import (
    default_draw,
    pooled_confusions,
    realisation_draws,
    realisation_table,
    summarise,
)

Z95 = 1.959963984540054        # normal quantile 0.975
T95_DF4 = 2.7764451051977987   # Student t quantile 0.975, 4 degrees of freedom
T95_DF2 = 4.302652729911275    # Student t quantile 0.975, 2 degrees of freedom


# ------------------------------------------------------------------ intervals
def test_t_interval_is_the_student_interval_of_the_mean():
    values = [0.90, 0.92, 0.94, 0.96, 0.98]
    s = math.sqrt(sum((v - 0.94) ** 2 for v in values) / 4)  # 0.0316...
    low, high = t_interval(values)
    assert low == pytest.approx(0.94 - T95_DF4 * s / math.sqrt(5), rel=1e-12)
    assert high == pytest.approx(0.94 + T95_DF4 * s / math.sqrt(5), rel=1e-12)
    assert (round(low, 6), round(high, 6)) == (0.900735, 0.979265)
    assert all(math.isnan(v) for v in t_interval([0.5]))


def test_wilson_interval_against_its_closed_form():
    # 5 of 10: the textbook value (0.2366, 0.7634)
    low, high = wilson_interval(5, 10)
    assert (round(low, 4), round(high, 4)) == (0.2366, 0.7634)
    # none of n: [0, z²/(n + z²)]
    for n in (5, 20, 11300):
        low, high = wilson_interval(0, n)
        assert low == 0.0 and high == pytest.approx(Z95**2 / (n + Z95**2), rel=1e-12)
    # all of n mirrors none of n; and k of n mirrors n-k of n
    assert wilson_interval(20, 20) == pytest.approx(tuple(1 - v for v in reversed(wilson_interval(0, 20))))
    assert wilson_interval(7, 23) == pytest.approx(tuple(1 - v for v in reversed(wilson_interval(16, 23))))
    # the general formula at one point
    k, n = 81, 263
    p = k / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 / (1 + Z95**2 / n) * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n))
    assert wilson_interval(k, n) == pytest.approx((centre - half, centre + half), rel=1e-12)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError, match="successes = 11"):
        wilson_interval(11, 10)


def test_spread_takes_the_t_interval_over_realisations_floored_by_the_pooled_wilson_one():
    # realisations that differ: the t-interval over the five rates (the Wilson interval of the
    # 11,300 pooled sets would be a fraction of a point wide)
    k = [2100, 2150, 2080, 2200, 2000]
    n = [2260] * 5
    s = spread_over_realisations(k, n)
    rates = [a / b for a, b in zip(k, n)]
    assert s.mean == pytest.approx(np.mean(rates)) and s.min == min(rates) and s.max == max(rates)
    assert (s.low, s.high) == pytest.approx(t_interval(rates))
    w_low, w_high = wilson_interval(sum(k), sum(n))
    assert s.low < w_low and s.high > w_high and (s.successes, s.trials) == (sum(k), sum(n))
    # realisations that agree exactly: the t-interval is a point, the Wilson interval of the pooled sets remains
    s = spread_over_realisations([20] * 5, [20] * 5)
    assert s.mean == s.min == s.max == 1.0
    assert (s.low, s.high) == pytest.approx(wilson_interval(100, 100)) and s.low < 0.97
    # a rate that is all or nothing per realisation: clipped to [0, 1]
    s = spread_over_realisations([20, 0, 0, 0, 20], [20] * 5)
    assert s.mean == pytest.approx(0.4) and s.low == 0.0 and s.high == 1.0
    # three realisations: the t quantile with two degrees of freedom
    s = spread_over_realisations([18, 20, 19], [20] * 3)
    assert s.low == pytest.approx(0.95 - T95_DF2 * 0.05 / math.sqrt(3)) and s.high == 1.0
    # one realisation: no spread to estimate
    s = spread_over_realisations([19], [20])
    assert s.mean == 0.95 and math.isnan(s.low) and math.isnan(s.high)
    with pytest.raises(ValueError, match="2 success counts but 1"):
        spread_over_realisations([1, 2], [3])


def test_evaluation_counts_back_every_figure():
    category_of = {"u": "undamaged", "a": "50%", "c": "100%"}
    true = ["u"] * 4 + ["a"] * 4 + ["c"] * 2
    predicted = ["u", "a", "u", "u"] + ["a", "u", "a", "c"] + ["c", "c"]
    e = evaluate(true, predicted, category_of, ["undamaged", "50%", "100%"])
    counts = e.counts()
    assert counts["overall"] == (7, 10) and counts["undamaged"] == (3, 4) and counts["50%"] == (2, 4)
    assert counts["configs 50%"] == (0, 1) and counts["configs 100%"] == (1, 1)
    assert counts["false alarm"] == (1, 4) and counts["missed damage"] == (1, 6)
    assert counts["false alarm"][0] / counts["false alarm"][1] == e.false_alarm_rate


def test_summary_and_tables_over_two_hand_made_realisations():
    category_of = {"u": "undamaged", "a": "50%"}
    true = ["u", "u", "a", "a"]
    one = {"m": evaluate(true, ["u", "u", "a", "a"], category_of)}
    two = {"m": evaluate(true, ["a", "a", "a", "u"], category_of)}
    summary = summarise([one, two])["m"]
    assert summary["overall"].values == (1.0, 0.25) and summary["false alarm"].values == (0.0, 1.0)
    assert summary["configs undamaged"].values == (1.0, 0.0)
    row = realisation_table({"m": summary}, ["undamaged", "50%"], {})[0]
    assert row["overall tests %"].startswith("62.5 [") and row["overall tests %"].endswith("min 25.0")
    assert row["false alarm %"].endswith("max 100.0") and row["configs correct, min"] == "0 0"
    confusions = pooled_confusions([one, two])
    assert confusions[0] == {"detector": "m", "true": "u", "identified": "a", "count": 2, "realisations": 1,
                             "per realisation": "0 2"}


# ------------------------------------------------------------------ realisations of the structure
def test_realisations_are_reproducible_and_their_seeds_independent():
    rig = RigSettings()
    draws = realisation_draws(rig, 1000, 5)
    assert draws == realisation_draws(rig, 1000, 5)                 # same seeds: the same realisations
    assert realisation_draws(rig, 1000, 2) == draws[:2]             # a realisation does not depend on K
    structure = {(d.rig.scatter_seed, d.rig.reassembly_seed) for d in draws}
    sets = {d.test_seed for d in draws} | {d.baseline_seed for d in draws}
    assert len(structure) == 5 and len(sets) == 10                 # all different
    assert (rig.scatter_seed, rig.reassembly_seed) not in structure and 1000 not in sets  # not the default draw
    for d in draws:  # only the structure seeds change
        assert d.rig.with_values(scatter_seed=2002, reassembly_seed=2003) == rig
    other = realisation_draws(rig.with_values(reassembly_seed=7), 1000, 5)
    assert not {(d.rig.scatter_seed, d.rig.reassembly_seed) for d in other} & structure
    assert [d.test_seed for d in realisation_draws(rig, 1001, 5)] != [d.test_seed for d in draws]
    assert default_draw(rig, 1000).seeds() == {"scatter_seed": 2002, "reassembly_seed": 2003, "test_seed": 1000,
                                               "baseline_seed": None}
    with pytest.raises(ValueError, match="k = 0"):
        realisation_draws(rig, 1000, 0)


def test_realisations_are_different_as_built_structures_and_each_is_reproducible():
    settings = RigSettings(n_lines=60)
    first, second = (VirtualRig(d.rig) for d in realisation_draws(settings, 1000, 2))
    damage = next(s for s in fte.damage_states() if s.label == "D3F1-50")
    a, b = first.true_system(damage), second.true_system(damage)
    assert abs(a.K - b.K).max() > 1e-3 * abs(a.K).max()             # other scatter and re-assembly
    assert abs(a.M - b.M).max() == 0.0                               # the same masses
    assert first.scatter != second.scatter and first.reassembly_factors(damage) != second.reassembly_factors(damage)
    f_a, f_b = (np.array(sorted(np.linalg.eigvals(np.linalg.solve(s.M.toarray(), s.K.toarray())).real))[:3]
                for s in (a, b))
    assert np.all(np.abs(f_a / f_b - 1) > 1e-6)
    again = VirtualRig(realisation_draws(settings, 1000, 1)[0].rig)  # same seeds: the identical structure
    assert abs(again.true_system(damage).K - a.K).max() == 0.0
    sets, repeat = first.measure(damage, 2, seed=5), again.measure(damage, 2, seed=5)
    np.testing.assert_array_equal(sets[1].frf.data, repeat[1].frf.data)
    assert sets[0].meta["reassembly_seed"] == first.settings.reassembly_seed


@pytest.mark.parametrize("base", [fte.FlexibleBase(), None], ids=["flexible base", "clamped"])
def test_the_rigs_shared_build_equals_the_direct_build(base):
    """One intact build serves every configuration and draw: the damaged diagonals' element changes on the intact
    matrices, and K_E(1) + Σ (f_d − 1) K_d, against ``fte.build`` of the configuration with f_d."""
    rig = VirtualRig(RigSettings(base=base, n_lines=50, reassembly_seed=11))
    chosen = ("undamaged", "D2F3-50", "D4F1", "D1F0", "D6F2+D6F3", "D8F2+D8F3", "D1F0+D1F1")
    for damage in [s for s in fte.damage_states() if s.label in chosen] + [
            fte.Damage(area_loss=(("D5F2", 0.3),), label="D5F2-30", category="unseen")]:
        system = rig.true_system(damage, modulus_factor=1.003)
        factors = {n: rig.scatter[n] * rig.reassembly_factors(damage)[n] for n in rig.scatter}
        model = fte.build(rig.settings.as_built, damage, base=base, diagonal_modulus_factors=factors)
        springs = [eid for eid, el in model.elements.items() if isinstance(el, Spring)]
        full = model.assemble()
        elastic = model.assemble(stiffness_factors={eid: 0.0 for eid in springs})
        expected = 1.003 * elastic.K + (full.K - elastic.K)
        assert system.dofs == full.dofs
        assert abs(system.K - expected).max() <= 1e-13 * abs(expected).max(), damage.label
        assert abs(system.M - full.M).max() <= 1e-15 * abs(full.M).max()


def test_accuracy_plot_draws_intervals_and_realisations_and_skips_undefined_ones(tmp_path):
    from frfdd.plot import plot_accuracy_by_category

    accuracy = {"a": {"50%": 80.0, "overall": 90.0}, "b": {"50%": 60.0, "overall": 85.0}}
    intervals = {"a": {"50%": (70.0, 90.0), "overall": (88.0, 92.0)},
                 "b": {"50%": (float("nan"), float("nan")), "overall": (float("nan"), float("nan"))}}  # K = 1
    points = {"a": {"50%": [75.0, 85.0], "overall": [89.0, 91.0]}, "b": {"50%": [60.0], "overall": [85.0]}}
    path = plot_accuracy_by_category(accuracy, tmp_path / "acc.png", {"a": {"overall": 92.6}}, intervals=intervals,
                                     points=points, title="over realisations")
    assert path.is_file() and path.stat().st_size > 1000
