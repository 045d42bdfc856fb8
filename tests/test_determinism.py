"""Same answer on every machine: discrete decisions with tie rules, results independent of BLAS threads.

The key paths run twice in one process, under ``threadpool_limits(1)`` and ``threadpool_limits(2)``
(CI also runs this file with ``OPENBLAS_NUM_THREADS=1`` and ``=2``), and must take the same discrete
decisions (pairings, iteration counts, accepted steps) and reach the same values.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
from threadpoolctl import threadpool_limits

import frfdd as fd
from frfdd.dynamics import pair_modes
from frfdd.dynamics.modes import degenerate_groups
from frfdd.ties import best_assignment, first_minimum, order_preserving_pairs, peak_index
from frfdd.updating import AntiresonanceTarget, pair_antiresonance_targets

THREADS = (1, 2)


# ------------------------------------------------------------------ the tie in the pairing cost
def test_the_log_ratio_cost_ties_exactly_and_order_preservation_decides():
    """Two measured zeros below two model zeros (H(42:uy, 81:ux) of the truss at its initial model):
    ``Σ|log f_m/f_t|`` is the same for the crossed and the order-preserving assignment, so a general
    assignment solver returns either one, as ulp-sized changes of the inputs decide."""
    measured = np.array([8.155391233398456, 23.847495853957994])
    zeros = np.array([25.333638996748352, 26.108])
    cost = np.abs(np.log(zeros[None, :] / measured[:, None]))
    straight, crossed = cost[0, 0] + cost[1, 1], cost[0, 1] + cost[1, 0]
    assert abs(straight - crossed) <= 4 * np.finfo(float).eps * straight  # an exact tie, up to round-off
    solver_choices, frfdd_choices = set(), set()
    for k in range(-20, 21):  # perturbations of a few ulps, as another BLAS thread count makes
        z = zeros * (1 + k * 2e-16)
        m = measured * np.array([1 - k * 1e-16, 1.0])
        _, cols = linear_sum_assignment(np.abs(np.log(z[None, :] / m[:, None])))
        solver_choices.add(tuple(cols.tolist()))
        frfdd_choices.add(tuple(order_preserving_pairs(m, z)))
    assert solver_choices == {(0, 1), (1, 0)}  # round-off picks the winner
    assert frfdd_choices == {((0, 0), (1, 1))}  # the tie rule does

    targets = [AntiresonanceTarget(f, "42:uy", "81:ux", 0.01) for f in measured]
    pairs, unpaired = pair_antiresonance_targets(targets, {("42:uy", "81:ux"): zeros}, rel_tol=5.0)
    assert [(p.target, p.model) for p in pairs] == [(0, 0), (1, 1)] and unpaired == []


def test_targets_out_of_reach_do_not_take_a_zero_from_one_in_reach():
    """The truss's H(42:uy, 81:ux) at the initial model: four measured minima below 7 Hz have no
    zero within 15 %; they must not displace the three that do (8.2, 23.8 and 48.5 Hz)."""
    targets = [AntiresonanceTarget(f, "42:uy", "81:ux", 0.01) for f in (3.251, 3.211, 4.23, 6.39, 8.155, 23.847, 48.515)]
    zeros = np.array([7.39, 8.635, 25.334, 26.108, 34.192, 46.639, 48.737, 69.53, 92.067])
    pairs, unpaired = pair_antiresonance_targets(targets, {("42:uy", "81:ux"): zeros}, rel_tol=0.15)
    assert [(p.target, p.model) for p in pairs] == [(4, 1), (5, 2), (6, 6)]
    assert unpaired == [0, 1, 2, 3]


def test_order_preserving_pairs_is_optimal_among_all_assignments():
    """Against brute force on random sets: the most pairs within tolerance, then the least total."""
    from itertools import permutations

    rng = np.random.default_rng(11)
    for _ in range(200):
        a = np.sort(rng.uniform(1, 10, rng.integers(1, 5)))
        b = np.sort(rng.uniform(1, 10, rng.integers(1, 5)))
        within = np.abs(b[None, :] / a[:, None] - 1) <= 0.3
        d = np.abs(np.log(b[None, :] / a[:, None]))
        best = (0, 0.0)
        if a.size <= b.size:
            assignments = [zip(range(a.size), perm) for perm in permutations(range(b.size), a.size)]
        else:
            assignments = [zip(perm, range(b.size)) for perm in permutations(range(a.size), b.size)]
        for assignment in assignments:
            chosen = [(i, j) for i, j in assignment if within[i, j]]
            score = (len(chosen), -sum(d[i, j] for i, j in chosen))
            best = max(best, score)
        got = order_preserving_pairs(a, b, within)
        assert len(got) == best[0]
        assert sum(d[i, j] for i, j in got) == pytest.approx(-best[1], abs=1e-12)
        assert all(i1 < i2 and j1 < j2 for (i1, j1), (i2, j2) in zip(got, got[1:]))


def test_exact_ties_go_to_the_lower_frequency():
    assert order_preserving_pairs([10.0], [9.0, 100.0 / 9.0]) == [(0, 0)]  # geometric mean of the two
    assert order_preserving_pairs([9.0, 100.0 / 9.0], [10.0]) == [(0, 0)]


def test_best_assignment_rounds_scores_and_prefers_the_diagonal():
    mac = np.array([[0.7, 0.7 + 3e-13], [0.7 + 1e-13, 0.7]])  # a tie up to round-off
    assert best_assignment(mac) == [(0, 0), (1, 1)]
    assert best_assignment(mac.T) == [(0, 0), (1, 1)]
    # one more admissible pair beats a higher total score
    assert best_assignment(np.array([[0.99, 0.85], [0.9, 0.0]]), np.array([[True, True], [True, False]])) \
        == [(0, 1), (1, 0)]
    p = pair_modes(np.eye(3), np.eye(3)[:, [0, 0, 1]], threshold=0.5)
    assert p.pairs == [(0, 0), (1, 2)]  # the duplicate column 1 loses to the first by the diagonal rule


def test_peak_index_takes_the_first_of_mirror_points():
    assert peak_index(np.array([0.1, -2.0, 0.5, 2.0 * (1 + 1e-12)])) == 1
    assert peak_index(np.array([[1.0, 0.0], [-1.0, 3.0]]), axis=0).tolist() == [0, 1]


# ------------------------------------------------------------------ modes
def symmetric_chain(n: int = 9) -> fd.System:
    """A chain of equal masses and springs, fixed at both ends: its shapes are (anti)symmetric,
    so mirror points tie for the largest amplitude."""
    K = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    return fd.System(M=np.eye(n), K=1e4 * K, dofs=[f"{i + 1}:ux" for i in range(n)])


def test_mode_signs_do_not_depend_on_round_off():
    system = symmetric_chain()
    by_threads = {}
    for threads in THREADS:
        with threadpool_limits(threads):
            by_threads[threads] = fd.modes(system)
    for m in by_threads.values():
        peaks = peak_index(m.shapes, axis=0)
        assert np.all(m.shapes[peaks, np.arange(m.n_modes)] > 0)
    np.testing.assert_allclose(by_threads[1].shapes, by_threads[2].shapes, atol=1e-12)
    # the same shapes whatever the solver's sign: flip every column and normalise again
    from frfdd.dynamics.modes import _normalise

    flipped = _normalise(by_threads[1].omega2.copy(), -by_threads[1].shapes, system, "dense")
    np.testing.assert_array_equal(np.sign(flipped.shapes), np.sign(by_threads[1].shapes))


def test_a_repeated_eigenvalue_gets_a_basis_that_depends_on_the_eigenspace_only():
    """Two identical uncoupled chains: every eigenvalue is double.  Whatever rotation of each
    eigenspace the solver returns, the canonical basis is the same: one chain at a time."""
    chain = symmetric_chain(4)
    K = np.kron(np.eye(2), chain.K.toarray())
    system = fd.System(M=np.eye(8), K=K, dofs=[f"{i + 1}:ux" for i in range(8)])
    m = fd.modes(system)
    assert degenerate_groups(m.omega2) == [[0, 1], [2, 3], [4, 5], [6, 7]]
    for j in range(8):  # each shape lives on one chain
        on_first = np.linalg.norm(m.shapes[:4, j])
        on_second = np.linalg.norm(m.shapes[4:, j])
        assert min(on_first, on_second) < 1e-12
    from frfdd.dynamics.modes import _normalise

    rng = np.random.default_rng(5)
    rotated = m.shapes.copy()
    for g in degenerate_groups(m.omega2):
        q, _ = np.linalg.qr(rng.standard_normal((2, 2)))
        rotated[:, g] = rotated[:, g] @ q
    again = _normalise(m.omega2.copy(), rotated, system, "dense")
    np.testing.assert_allclose(again.shapes, m.shapes, atol=1e-12)
    np.testing.assert_allclose(again.shapes.T @ again.shapes, np.eye(8), atol=1e-12)


def test_a_subset_of_modes_is_the_same_on_one_and_two_threads():
    """The refined subset: the bridge's first eight modes (close ones at 13.5 Hz) agree to 1e-9
    between thread counts (the unrefined LAPACK subset differed by 1e-7 there)."""
    from frfdd.studies.z24 import BridgeSetup

    system = BridgeSetup().initial_state().system
    by_threads = {}
    for threads in THREADS:
        with threadpool_limits(threads):
            by_threads[threads] = fd.modes(system, n=8)
    a, b = by_threads[1], by_threads[2]
    np.testing.assert_allclose(a.omega2, b.omega2, rtol=1e-10)
    assert np.abs(a.shapes - b.shapes).max() <= 1e-9 * np.abs(a.shapes).max()
    full = fd.modes(system, method="dense")
    np.testing.assert_allclose(a.omega2, full.omega2[:8], rtol=1e-9)


# ------------------------------------------------------------------ the truss update
@pytest.fixture(scope="module")
def truss_updates():
    from frfdd.structures import fte
    from frfdd.structures.fte_parametric import FteParametricModel
    from frfdd.structures.fte_rig import VirtualRig
    from frfdd.studies.fte_update import PARAMETER_UNITS, UpdateStudySettings, identified_targets
    from frfdd.updating import Parameter, penalty_update

    settings = UpdateStudySettings()
    parameters = [Parameter(name, getattr(fte.INITIAL, name), fte.PARAMETER_STD[name],
                            lower=0.05 * getattr(fte.INITIAL, name), upper=3.0 * getattr(fte.INITIAL, name),
                            unit=PARAMETER_UNITS[name]) for name in fte.UPDATE_PARAMETERS]
    results = {}
    for threads in THREADS:
        with threadpool_limits(threads):
            measured = VirtualRig(settings.rig).measure(fte.UNDAMAGED, 1, seed=settings.seed)[0]
            _, naturals, zeros, _ = identified_targets(measured, natural_std=settings.natural_std,
                                                       antiresonance_std=settings.antiresonance_std,
                                                       fmin=settings.rig.fmin, fmax=settings.rig.fmax)
            results[threads] = penalty_update(FteParametricModel(), parameters, naturals,
                                              zeros, tol=settings.tol, max_iter=settings.max_iter)
    return results


def test_truss_antiresonant_update_is_the_same_on_one_and_two_threads(truss_updates):
    """Identical pairings, iteration counts and active sets; values to 1e-9 (measured 1e-11).

    With central differences of the whole model for the matrix derivatives (step 1e-4 θ) the
    two thread counts differed by 4e-7: their round-off changed the sensitivities by ~3e-8 when
    θ moved by 1e-11, and the normal matrix (condition 5.7e3) carried that into the steps.  The
    exact derivatives of :class:`~frfdd.structures.fte_parametric.FteParametricModel` carry no
    such noise.
    """
    a, b = truss_updates[1], truss_updates[2]
    assert a.converged and b.converged
    assert a.iterations == b.iterations
    assert [h["n_paired"] for h in a.history] == [h["n_paired"] for h in b.history]
    assert [h["at_bound"] for h in a.history] == [h["at_bound"] for h in b.history]
    key = lambda p: (p.kind, p.target, p.model, p.rule, p.frf)  # noqa: E731
    assert [key(p) for p in a.pairs] == [key(p) for p in b.pairs]
    for name in a.values:
        assert a.values[name] == pytest.approx(b.values[name], rel=1e-9)
    assert a.cost == pytest.approx(b.cost, rel=1e-9)


# ------------------------------------------------------------------ the bridge
def test_bridge_crack_zone_stages_are_the_same_on_one_and_two_threads():
    """The simulated two-stage bridge update (default: noise weights, whitened shapes, joint
    refinement): the same trust-region decisions of both stages and of the joint refinement, and
    values to 2e-8 (measured before the joint refinement: 4.6e-9 absolute in the multipliers,
    1e-9 relative in the damage peaks).  The floor
    is the eigenvectors' round-off after refinement (~1e-10 for the modes at 13.5 Hz), which the
    Gauss–Newton steps carry into the multipliers."""
    from frfdd.studies.z24 import BridgeSetup, run_simulated_study

    bridge = BridgeSetup()
    studies = {}
    for threads in THREADS:
        with threadpool_limits(threads):
            studies[threads] = run_simulated_study(bridge=bridge)
    a, b = studies[1], studies[2]
    pairs = [(getattr(a, stage), getattr(b, stage)) for stage in ("stage1", "stage2")]
    pairs += list(zip(a.sequential, b.sequential))  # the stages apart, before the joint refinement
    for sa, sb in pairs:
        ra, rb = sa.result, sb.result
        assert ra.iterations == rb.iterations and ra.message == rb.message
        assert [h["accepted"] for h in ra.history] == [h["accepted"] for h in rb.history]
        assert [h["held"] for h in ra.history] == [h["held"] for h in rb.history]
        np.testing.assert_allclose(ra.p, rb.p, rtol=0, atol=2e-8)  # measured 4.6e-9
        pa, pb = sa.comparison, sb.comparison
        assert [round(r["after_hz"], 6) for r in pa] == [round(r["after_hz"], 6) for r in pb]
    for key, value in a.peaks.items():
        assert value == pytest.approx(b.peaks[key], rel=2e-8)


# ------------------------------------------------------------------ argmin choices
def test_identical_catalogue_cases_go_to_the_one_listed_first():
    """Two cases with the same features (mirror members of a symmetric structure): their costs
    differ by round-off only, and the first one listed wins on any thread count."""
    from frfdd.detect import CurveFitMatcher

    rng = np.random.default_rng(3)
    features = rng.normal(size=(6, 800))
    features[4] = features[1]
    labels = [f"case {k}" for k in range(6)]
    tests = features[1] + 1e-3 * rng.normal(size=(40, 800))
    matcher = CurveFitMatcher(features, labels)
    for threads in THREADS:
        with threadpool_limits(threads):
            assert set(matcher.predict(tests).tolist()) == {"case 1"}
            assert all(match.labels[:2] == ["case 1", "case 4"] for match in matcher.rank(tests, top=2))
    assert first_minimum(np.array([[2.0, 1.0, 1.0 + 1e-13], [0.5, 0.5, 3.0]]), axis=1).tolist() == [1, 0]


# ------------------------------------------------------------------ catalogues
def test_catalogue_content_does_not_depend_on_batch_size_or_threads(tmp_path):
    """Batches of 3 under two BLAS threads and of 7 under one: the same file, bit for bit (workers
    and the in-process path pin their BLAS to one thread; n_jobs 1 vs 2 is in test_catalogue)."""
    from test_catalogue import same_content, small_fte_spec

    from frfdd.catalogue import build_catalogue

    with threadpool_limits(2):
        build_catalogue(small_fte_spec(10, 40), tmp_path / "three.h5", batch_size=3, progress=None)
    with threadpool_limits(1):
        build_catalogue(small_fte_spec(10, 40), tmp_path / "seven.h5", batch_size=7, progress=None)
    same_content(tmp_path / "three.h5", tmp_path / "seven.h5")


# ------------------------------------------------------------------ the detection study
def test_detection_study_is_the_same_on_one_and_two_workers(tmp_path):
    """Table 3 of a small detection study (2 sets per configuration) with the test sets in-process
    and on two loky workers with another chunking: every detector's predictions agree."""
    from dataclasses import replace

    from frfdd.structures import fte
    from frfdd.structures.fte_rig import RigSettings, VirtualRig
    from frfdd.studies.fte_detect import DetectionSettings
    from frfdd.studies.fte_detect_report import run_detection_study

    rig_settings = RigSettings()
    baseline_set = VirtualRig(rig_settings).measure(fte.UNDAMAGED, 1, seed=1)[0]
    settings = DetectionSettings(sets_per_configuration=2, training_per_case=4, n_jobs=1, realisations=2)
    one = run_detection_study(tmp_path / "one", rig_settings, fte.INITIAL, fd.ModalDamping(0.01), baseline_set,
                              settings)
    two = run_detection_study(tmp_path / "two", rig_settings, fte.INITIAL, fd.ModalDamping(0.01), baseline_set,
                              replace(settings, n_jobs=2, configurations_per_task=5))
    assert one["accuracy"] == two["accuracy"]
    assert one["configurations_correct"] == two["configurations_correct"]
    assert (tmp_path / "one" / "confusions.csv").read_text() == (tmp_path / "two" / "confusions.csv").read_text()


def test_rig_and_identification_do_not_depend_on_the_callers_threads():
    """A rig built and measured under 2 BLAS threads gives the sets and identified modes of 1 thread."""
    from frfdd.measure import identify_modes
    from frfdd.structures import fte
    from frfdd.structures.fte_rig import RigSettings, VirtualRig

    out = {}
    for threads in (1, 2):
        with threadpool_limits(threads):
            measured = VirtualRig(RigSettings()).measure(fte.UNDAMAGED, 1, seed=3)[0]
            modes_found = identify_modes(measured.frf, fmin=2.0, fmax=56.0)
            out[threads] = (measured.frf.data, np.array([[m.freq, m.zeta] for m in modes_found]))
    assert np.array_equal(out[1][0], out[2][0])
    assert np.array_equal(out[1][1], out[2][1])
