"""One log-magnitude misfit (truss paper eqs 10 and 11): the matcher's expanded form against the direct sum."""

from __future__ import annotations

import numpy as np

from frfdd.detect.curve_fit import CurveFitMatcher, log_magnitude_misfit


def test_matcher_costs_equal_the_direct_misfit_for_every_pair():
    rng = np.random.default_rng(11)
    catalogue = rng.normal(-3.0, 1.0, (7, 240))
    tests = catalogue[[2, 5]] + 0.01 * rng.standard_normal((2, 240))
    costs = CurveFitMatcher(catalogue, [f"c{k}" for k in range(7)]).costs(tests)
    direct = np.array([[log_magnitude_misfit(t, c) for c in catalogue] for t in tests])
    scale = np.max(np.sum(catalogue**2, axis=1))
    assert np.abs(costs - direct).max() <= 1e-12 * scale
    assert costs[0].argmin() == 2 and costs[1].argmin() == 5


def test_frf_cost_of_the_update_study_is_the_same_misfit():
    import frfdd as fd
    from frfdd.structures import beams
    from frfdd.studies.fte_update import frf_cost

    system = beams.cantilever(n_elements=6).assemble()
    lines = np.linspace(5.0, 200.0, 30)
    a = fd.frf(system, lines, "6:uy", ["3:uy", "6:uy"], damping=fd.ModalDamping(0.01))
    b = fd.frf(system, lines, "6:uy", ["3:uy", "6:uy"], damping=fd.ModalDamping(0.02))
    assert frf_cost(a, b) == log_magnitude_misfit(a.log_magnitude(), b.log_magnitude()) > 0
