"""Exact matrix derivatives: beam arms, the truss's parametric model, and the update that uses them."""

from __future__ import annotations

import numpy as np
import pytest

from frfdd.errors import FrfddError
from frfdd.fe import Material, Section
from frfdd.fe.elements import (Beam, BeamSet, beam_local_batch, beam_local_mass, beam_local_stiffness,
                               local_length_derivatives)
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


def test_the_update_with_exact_derivatives_takes_the_finite_difference_path_s_decisions(truss_targets):
    """The truss AR update with exact derivatives and with central differences of the whole model:
    the same iterations and pairs; values within 1e-6 (measured 3.0e-7: the differences' noise)."""
    from frfdd.updating import penalty_update

    parameters, naturals, zeros, tol = truss_targets
    exact = penalty_update(FteParametricModel(), parameters, naturals, zeros, tol=tol)
    differences = penalty_update(lambda v: fte.build(v).assemble(), parameters, naturals, zeros, tol=tol)
    assert exact.iterations == differences.iterations
    key = lambda p: (p.kind, p.target, p.model)  # noqa: E731
    assert [key(p) for p in exact.pairs] == [key(p) for p in differences.pairs]
    for name in exact.values:
        assert exact.values[name] == pytest.approx(differences.values[name], rel=1e-6)


def test_beam_set_forms_the_beams_matrices_and_refuses_bad_arms():
    """The vectorised beams against :meth:`Beam.matrices` one by one: skew, with a reference vector, lumped."""
    coords = {**COORDS, 3: np.array([-0.4, 0.3, 1.2])}
    beams = [Beam(1, 2, STEEL, SECTION, arms=(0.03, 0.05)), Beam(2, 3, STEEL, SECTION, arms=(0.0, 0.02), lumped=True),
             Beam(3, 1, STEEL, Section(A=2e-4, Iy=1e-9, Iz=4e-9, J=2e-9, Ip=6e-9), reference=(1.0, 1.0, 0.0),
                  arms=(0.01, 0.0))]
    group = BeamSet(beams, coords)
    arms = np.array([b.arms for b in beams])
    t = group.transformation(arms)
    k, m = (BeamSet.to_global(t, a)
            for a in beam_local_batch(group.flexible(arms), BeamSet.coefficients(beams), group.lumped))
    for b, beam in enumerate(beams):
        kb, mb = beam.matrices(coords)
        np.testing.assert_allclose(t[b], beam.transformation(coords), rtol=0, atol=1e-15)
        assert np.abs(k[b] - kb).max() <= 1e-13 * np.abs(kb).max()
        assert np.abs(m[b] - mb).max() <= 1e-13 * np.abs(mb).max()
    with pytest.raises(FrfddError, match="leave no flexible length"):
        group.flexible(np.array([[0.5, 0.5], [0.0, 0.0], [0.0, 0.0]]))


def test_local_matrices_of_one_beam_are_the_batch_s_to_the_last_bit():
    L = np.array([0.37, 1.9])
    c = np.array([[210e9 * 1e-4, 80e9 * 1e-9, 210e9 * 2e-9, 210e9 * 3e-9, 7850.0 * 1e-4, 7850.0 * 5e-9]] * 2)
    k, m = beam_local_batch(L, c, np.array([False, True]))
    np.testing.assert_array_equal(k[1], beam_local_stiffness(210e9, 80e9, 1e-4, 2e-9, 3e-9, 1e-9, 1.9))
    np.testing.assert_array_equal(m[0], beam_local_mass(7850.0, 1e-4, 5e-9, 0.37))
    np.testing.assert_array_equal(m[1], beam_local_mass(7850.0, 1e-4, 5e-9, 1.9, lumped=True))


class _ElementByElement:
    """The truss with exact derivatives formed element by element (``Beam.arm_derivatives``,
    ``Model.assemble_parts``, ``fte.build`` at every point): the reference for the grouped model."""

    def __call__(self, values):
        return fte.build(values).assemble()

    def derivatives(self, values, names):
        from frfdd.sensitivity import MatrixDerivative

        params = fte.INITIAL.with_values(**dict(values))
        model = fte.build(params)
        coords = model.coordinates
        parts = {n: [] for n in names}
        for eid, element in model.elements.items():
            if not isinstance(element, Beam):
                continue
            if "longeron" in element.tags and "E_L" in parts:
                k, _ = element.matrices(coords)
                parts["E_L"].append((eid, k / params.E_L, np.zeros_like(k)))
            if "batten" in element.tags and "I_batt" in parts:
                _, _, flexible = element.geometry(coords)
                t = element.transformation(coords)
                dk = beam_local_stiffness(element.material.E, element.material.G, 0.0, 1.0, 1.0, 0.0, flexible)
                dm = beam_local_mass(element.material.rho, 0.0, 2.0, flexible)
                parts["I_batt"].append((eid, t.T @ dk @ t, t.T @ dm @ t))
            for arm, (dk, dm) in zip(fte.arm_parameters(element.name), element.arm_derivatives(coords)):
                if arm in parts:
                    parts[arm].append((eid, dk, dm))
        return [MatrixDerivative(*model.assemble_parts(parts[n]), n) for n in names]


@pytest.mark.parametrize("damage, base", [(None, None), (None, fte.FlexibleBase()),
                                          (fte.Damage(removed=("D3F1", "D5F2"), half_area=("D1F0",)), None)])
def test_the_grouped_truss_is_fte_build_and_its_derivatives_the_element_by_element_ones(damage, base):
    """The system at a point (fixed part + Σ factor · group blocks) equals ``fte.build(values).assemble()``
    to round-off (measured 4e-16 of the largest entry), on the same DOFs; the derivatives equal the
    element-by-element exact ones (measured 2e-16) and central differences of the whole model (1e-7)."""
    rng = np.random.default_rng(11)
    model = FteParametricModel(damage=damage, base=base)
    names = [*fte.UPDATE_PARAMETERS, "d_L"]
    for _ in range(2):
        values = {n: getattr(fte.INITIAL, n) * rng.uniform(0.7, 1.3) for n in [*names, "d_M"]}
        system, reference = model(values), fte.build(values, damage, base=base).assemble()
        assert system.labels == reference.labels
        assert abs(system.K - reference.K).max() <= 1e-14 * abs(reference.K).max()
        assert abs(system.M - reference.M).max() <= 1e-14 * abs(reference.M).max()
        assert abs(system.K - system.K.T).max() == 0.0 and abs(system.M - system.M.T).max() == 0.0
        exact = model.derivatives(values, names)
        differences = matrix_derivatives(lambda v: fte.build(v, damage, base=base).assemble(), values, names,
                                         rel_step=1e-5)
        by_element = _ElementByElement().derivatives(values, names) if damage is None and base is None else differences
        tight = 1e-12 if damage is None and base is None else 1e-6
        for a, b, c in zip(exact, by_element, differences):
            for x, y, z in ((a.dK, b.dK, c.dK), (a.dM, b.dM, c.dM)):
                scale = max(abs(y).max(), 1e-30)
                assert abs(x - y).max() <= tight * scale, a.name
                assert abs(x - z).max() <= 1e-6 * max(abs(z).max(), 1e-30), a.name
    with pytest.raises(FrfddError, match="E_L must be a positive number"):
        model({"E_L": -1.0})
    with pytest.raises(FrfddError, match="leave no flexible length"):
        model({"d_K": 0.5})


def test_the_grouped_model_s_update_is_the_element_by_element_update(truss_targets):
    """The truss AR update with the grouped model and with the element-by-element reference: the
    same iterations, pairs and active sets, values to 1e-8 (measured 5e-12)."""
    from frfdd.updating import penalty_update

    parameters, naturals, zeros, tol = truss_targets
    grouped = penalty_update(FteParametricModel(), parameters, naturals, zeros, tol=tol)
    reference = penalty_update(_ElementByElement(), parameters, naturals, zeros, tol=tol)
    assert grouped.converged and grouped.iterations == reference.iterations
    key = lambda p: (p.kind, p.target, p.model, p.rule, p.frf)  # noqa: E731
    assert [key(p) for p in grouped.pairs] == [key(p) for p in reference.pairs]
    assert [h["at_bound"] for h in grouped.history] == [h["at_bound"] for h in reference.history]
    for name in grouped.values:
        assert grouped.values[name] == pytest.approx(reference.values[name], rel=1e-8)
