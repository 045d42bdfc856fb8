"""The updater's fast path against its reference path.

* Zeros from the modal sum (:func:`frfdd.dynamics.antiresonance.modal_antiresonance_modes`) against
  the reduced pencils (:func:`frfdd.dynamics.antiresonance_modes`): the same zeros in the band to
  1e-9 (measured 2e-11, the pencil's own accuracy), the same vectors, and sensitivities to 1e-6.
* The truss antiresonant update with ``antiresonance_method="modal"`` (default) and ``"pencil"``:
  the same iterations, pairs and active sets, values to 1e-8 (measured 5e-11).
* The grouped model's scatter of element entries onto a fixed pattern against ``Model.assemble_parts``
  (with a rigid link and supports, so the constraint map is not a selection).
"""

from __future__ import annotations

import numpy as np
import pytest

import frfdd as fd
from frfdd.dynamics import antiresonance as ar
from frfdd.dynamics.mac import mac
from frfdd.sensitivity import antiresonance_sensitivities
from frfdd.structures import fte
from frfdd.structures.fte_parametric import FteParametricModel, _entry_map, _Pattern

FRFS = [("41:ux", "81:ux"), ("42:uy", "81:ux"), ("81:ux", "81:ux"), ("84:uy", "81:ux")]
BAND_HZ = 97.0


@pytest.fixture(scope="module")
def truss_systems():
    rng = np.random.default_rng(7)
    out = []
    for trial in range(3):
        values = {n: getattr(fte.INITIAL, n) * (1.0 + (0.3 * rng.uniform(-1, 1) if trial else 0.0))
                  for n in fte.UPDATE_PARAMETERS}
        model = FteParametricModel()
        system = model(values)
        out.append((system, fd.modes(system, method="dense"), model.derivatives(values, list(fte.UPDATE_PARAMETERS))))
    return out


def test_modal_zeros_vectors_and_sensitivities_equal_the_pencil_s(truss_systems):
    for system, modes, derivatives in truss_systems:
        labels = ar.coupling_labels(system)
        for output, input in FRFS:
            ref = ar.antiresonance_modes(system, output, input, 0.0, BAND_HZ, poles=modes.omega2)
            new = ar.modal_antiresonance_modes(system, modes, output, input, 0.0, BAND_HZ, labels=labels)
            assert new.zeros.freqs.size == ref.zeros.freqs.size > 0
            np.testing.assert_allclose(new.omega2, ref.omega2, rtol=1e-9)
            np.testing.assert_array_equal(new.rows, ref.rows)
            np.testing.assert_array_equal(new.cols, ref.cols)
            for a, b in ((new.right, ref.right), (new.left, ref.left)):
                assert np.all(mac(a, b).diagonal() >= 1.0 - 1e-9)
            s_new = antiresonance_sensitivities(system, new, derivatives)
            s_ref = antiresonance_sensitivities(system, ref, derivatives)
            # the pencil's vectors, by inverse iteration shifted 1e-10 λ off the zero, carry an error of
            # ~1e-10 λ/gap (measured up to 1.8e-7 of a column's largest sensitivity; at the initial
            # model both paths agree with central differences of the zeros to 3e-9)
            scale = np.abs(s_ref).max(axis=0)
            assert np.all(np.abs(s_new - s_ref).max(axis=0) / scale <= 1e-6)
            in_band = ref.zeros.cancelled[ref.zeros.cancelled <= BAND_HZ]
            np.testing.assert_allclose(new.zeros.cancelled[new.zeros.cancelled <= BAND_HZ], in_band, rtol=1e-6)
            z = new.zeros
            assert (z.freqs.size + z.n_rigid + z.cancelled.size + z.n_complex + z.n_negative + z.n_infinite
                    + z.n_outside + z.n_unresolved) == z.n_reduced == system.n_dof - 1


def test_the_full_modal_problem_and_the_reduced_one_agree(truss_systems):
    system, modes, _ = truss_systems[0]
    output, input = FRFS[0]
    lam, phi = modes.omega2, modes.shapes
    w = phi[system.index(output)] * phi[system.index(input)]
    top = (2 * np.pi * BAND_HZ) ** 2
    reduced, counts = ar._modal_zeros(lam, w, top, reduce=True)
    full, full_counts = ar._modal_zeros(lam, w, top, reduce=False)
    assert counts["n_unresolved"] > 0 and full_counts["n_unresolved"] == 0
    np.testing.assert_allclose(reduced[np.abs(reduced) <= top], full[np.abs(full) <= top], rtol=1e-12)


def test_systems_the_modal_path_cannot_take_go_to_the_pencil():
    """Decoupled sub-systems (a straight beam's planes) and an incomplete set of modes."""
    model = fd.fe.Model()
    material = fd.fe.Material(E=210e9, rho=7850.0)
    section = fd.fe.Section(A=2e-4, Iy=1.7e-9, Iz=6.7e-9, J=5e-9)
    for i in range(7):
        model.add_node(i + 1, (i / 6.0, 0.0, 0.0))
    for i in range(6):
        model.add_beam(i + 1, i + 2, material, section)
    model.fix(1)
    system = model.assemble()
    modes = fd.modes(system, method="dense")
    for output, input in (("7:uy", "7:uy"), ("4:uy", "7:uy"), ("4:uz", "7:uy")):
        ref = ar.antiresonance_modes(system, output, input, 0.0, 2000.0)
        new = ar.modal_antiresonance_modes(system, modes, output, input, 0.0, 2000.0)
        np.testing.assert_allclose(new.omega2, ref.omega2, rtol=1e-12)
        assert new.zeros.identically_zero == ref.zeros.identically_zero
    few = fd.modes(system, n=5)
    new = ar.modal_antiresonance_modes(system, few, "7:uy", "7:uy", 0.0, 2000.0)
    np.testing.assert_allclose(new.omega2, ar.antiresonance_modes(system, "7:uy", "7:uy", 0.0, 2000.0).omega2,
                               rtol=1e-12)


def test_two_masses_closed_form():
    s = fd.System(M=np.diag([1.0, 0.5]), K=[[300.0, -100.0], [-100.0, 100.0]], dofs=["1:ux", "2:ux"])
    z = ar.modal_antiresonance_modes(s, fd.modes(s, method="dense"), "1:ux", "1:ux")
    np.testing.assert_allclose(z.omega2, [200.0], rtol=1e-13)
    np.testing.assert_allclose(z.right.T @ np.array([[0.5]]) @ z.right, [[1.0]], rtol=1e-13)


def test_pattern_scatter_equals_assemble_parts_through_links_and_supports():
    rng = np.random.default_rng(5)
    model = fd.fe.Model()
    material = fd.fe.Material(E=210e9, rho=7850.0)
    section = fd.fe.Section(A=2e-4, Iy=1.7e-9, Iz=6.7e-9, J=5e-9)
    for i, xyz in enumerate([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0.5), (1.2, 0.1, 0.3)]):
        model.add_node(i + 1, xyz)
    for a, b in ((1, 2), (2, 3), (3, 4), (4, 1), (2, 5)):
        model.add_beam(a, b, material, section)
    model.add_mass(5, 2.0, offset=(0.1, 0.0, 0.0))
    model.add_rigid_link(3, 5)
    model.fix(1)
    model.fix(4, "ux uz")
    t_map, dofs, node_row = model.constraint_map()
    elements = model.elements
    rows = [np.concatenate([np.arange(node_row[n], node_row[n] + 6) for n in elements[e].nodes]) for e in elements]
    parts = []
    for eid, idx in zip(elements, rows):
        a, b = rng.standard_normal((2, idx.size, idx.size))
        parts.append((eid, a + a.T, b @ b.T))
    entry_map = _entry_map(t_map.tocsr(), rows)
    pattern = _Pattern(len(dofs), [entry_map[0]])
    scatter = pattern.scatter(*entry_map)
    K = pattern.matrix(scatter @ np.concatenate([k.ravel() for _, k, _ in parts]))
    M = pattern.matrix(scatter @ np.concatenate([m.ravel() for _, _, m in parts]))
    K_ref, M_ref = model.assemble_parts(parts)
    assert abs(K - K_ref).max() <= 1e-14 * abs(K_ref).max()
    assert abs(M - M_ref).max() <= 1e-14 * abs(M_ref).max()
    assert abs(K - K.T).max() == 0.0 and abs(M - M.T).max() == 0.0


def test_fast_truss_update_takes_the_pencil_path_s_decisions_and_values(truss_targets):
    from frfdd.updating import penalty_update

    parameters, naturals, zeros, tol = truss_targets
    fast = penalty_update(FteParametricModel(), parameters, naturals, zeros, tol=tol)
    reference = penalty_update(FteParametricModel(), parameters, naturals, zeros, tol=tol,
                               antiresonance_method="pencil")
    assert fast.converged and reference.converged
    assert fast.iterations == reference.iterations
    key = lambda p: (p.kind, p.target, p.model, p.rule, p.frf)  # noqa: E731
    assert [key(p) for p in fast.pairs] == [key(p) for p in reference.pairs]
    assert [h["n_paired"] for h in fast.history] == [h["n_paired"] for h in reference.history]
    assert [h["at_bound"] for h in fast.history] == [h["at_bound"] for h in reference.history]
    for name in fast.values:
        assert fast.values[name] == pytest.approx(reference.values[name], rel=1e-8)
    with pytest.raises(fd.errors.FrfddError, match="antiresonance_method"):
        penalty_update(FteParametricModel(), parameters, naturals, zeros, antiresonance_method="qz")
