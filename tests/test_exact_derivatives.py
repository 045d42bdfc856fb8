"""Exact matrix derivatives: beam arms, the truss's parametric model, and the update that uses them."""

from __future__ import annotations

import numpy as np
import pytest

from frfdd.fe import Material, Section
from frfdd.fe.elements import Beam, beam_local_mass, beam_local_stiffness, local_length_derivatives
from frfdd.structures import fte
from frfdd.structures.fte_parametric import FteParametricModel
from frfdd.updating import UpdateError
from frfdd.updating.parameters import matrix_derivatives

COORDS = {1: np.array([0.1, 0.2, 0.0]), 2: np.array([0.6, -0.1, 0.75])}
STEEL = Material(E=210e9, rho=7850.0, nu=0.3)
SECTION = Section(A=1e-4, Iy=2e-9, Iz=3e-9, J=1e-9)


def test_length_derivatives_of_the_local_matrices_match_central_differences():
    L, h = 0.83, 1e-6
    k, m = beam_local_stiffness(210e9, 80e9, 1e-4, 2e-9, 3e-9, 1e-9, L), beam_local_mass(7850.0, 1e-4, 5e-9, L)
    dk, dm = local_length_derivatives(k, m, L)
    fk = (beam_local_stiffness(210e9, 80e9, 1e-4, 2e-9, 3e-9, 1e-9, L + h)
          - beam_local_stiffness(210e9, 80e9, 1e-4, 2e-9, 3e-9, 1e-9, L - h)) / (2 * h)
    fm = (beam_local_mass(7850.0, 1e-4, 5e-9, L + h) - beam_local_mass(7850.0, 1e-4, 5e-9, L - h)) / (2 * h)
    assert np.abs(dk - fk).max() <= 1e-8 * np.abs(fk).max()
    assert np.abs(dm - fm).max() <= 1e-8 * np.abs(fm).max()


@pytest.mark.parametrize("lumped", [False, True])
def test_arm_derivatives_of_a_skew_beam_match_central_differences(lumped):
    beam = Beam(1, 2, STEEL, SECTION, arms=(0.03, 0.05), lumped=lumped)
    h = 1e-6  # truncation O(h²) ~ 1e-12 relative, round-off ~ 1e-16 / 1e-6
    for end, (dk, dm) in enumerate(beam.arm_derivatives(COORDS)):
        plus, minus = list(beam.arms), list(beam.arms)
        plus[end] += h
        minus[end] -= h
        kp, mp = Beam(1, 2, STEEL, SECTION, arms=tuple(plus), lumped=lumped).matrices(COORDS)
        km, mm = Beam(1, 2, STEEL, SECTION, arms=tuple(minus), lumped=lumped).matrices(COORDS)
        assert np.abs(dk - (kp - km) / (2 * h)).max() <= 1e-8 * np.abs(dk).max()
        assert np.abs(dm - (mp - mm) / (2 * h)).max() <= 1e-8 * np.abs(dm).max()


def test_truss_derivatives_match_central_differences_of_the_whole_model():
    """Every parameter, at a point off the initial values; differences of the assembled model with
    a relative step of 1e-5 (truncation ~1e-10, round-off ~1e-11 of the largest entry)."""
    model = FteParametricModel()
    values = {name: getattr(fte.INITIAL, name) * 1.07 for name in fte.UPDATE_PARAMETERS}
    names = [*fte.UPDATE_PARAMETERS, "d_L", "d_M"]
    exact = model.derivatives(values, names)
    reference = matrix_derivatives(lambda v: model(v), {**values, "d_L": 0.013, "d_M": 0.025}, names, rel_step=1e-5)
    for a, b in zip(exact, reference):
        assert a.name == b.name
        assert abs(a.dK - b.dK).max() <= 1e-7 * abs(b.dK).max(), a.name
        scale = max(abs(b.dM).max(), 1e-30)
        assert abs(a.dM - b.dM).max() <= 1e-7 * scale, a.name
    # E_L enters K linearly and M not at all
    e_l = exact[0]
    assert abs(e_l.dM).max() == 0.0
    K_half, K = model({**values, "E_L": 0.5 * values["E_L"]}).K, model(values).K
    assert abs(K - K_half - 0.5 * values["E_L"] * e_l.dK).max() <= 1e-12 * abs(K).max()
    with pytest.raises(UpdateError, match="not truss parameters"):
        model.derivatives(values, ["E_batten"])


def test_the_update_with_exact_derivatives_takes_the_finite_difference_path_s_decisions():
    """The truss AR update with exact derivatives and with central differences of the whole model:
    the same iterations and pairs; values within 1e-6 (measured 3.0e-7: the differences' noise)."""
    from frfdd.structures.fte_rig import VirtualRig
    from frfdd.studies.fte_update import PARAMETER_UNITS, UpdateStudySettings, identified_targets
    from frfdd.updating import Parameter, penalty_update

    settings = UpdateStudySettings()
    measured = VirtualRig(settings.rig).measure(fte.UNDAMAGED, 1, seed=settings.seed)[0]
    _, naturals, zeros, _ = identified_targets(measured, natural_std=settings.natural_std,
                                               antiresonance_std=settings.antiresonance_std,
                                               fmin=settings.rig.fmin, fmax=settings.rig.fmax)
    parameters = [Parameter(name, getattr(fte.INITIAL, name), fte.PARAMETER_STD[name],
                            lower=0.05 * getattr(fte.INITIAL, name), upper=3.0 * getattr(fte.INITIAL, name),
                            unit=PARAMETER_UNITS[name]) for name in fte.UPDATE_PARAMETERS]
    exact = penalty_update(FteParametricModel(), parameters, naturals, zeros, tol=settings.tol)
    differences = penalty_update(lambda v: fte.build(v).assemble(), parameters, naturals, zeros, tol=settings.tol)
    assert exact.iterations == differences.iterations
    assert [(p.kind, p.target, p.model) for p in exact.pairs] == [(p.kind, p.target, p.model) for p in differences.pairs]
    for name in exact.values:
        assert exact.values[name] == pytest.approx(differences.values[name], rel=1e-6)
