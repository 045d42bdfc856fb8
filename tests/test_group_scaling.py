"""The one group-scaling implementation (frfdd.fe.grouped) and its four users, against direct assembly.

The truth is always the model assembled element by element with the factors applied per element
(``Model.assemble(stiffness_factors=...)``, ``fte.build``), never a sum of parts.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from frfdd.errors import FrfddError, MatrixError
from frfdd.fe import Material, Model, Section
from frfdd.fe.grouped import GroupScaling

STEEL = Material(E=210e9, rho=7850.0, nu=0.3)
COLUMN = Section(A=4e-3, Iy=2e-5, Iz=3e-5, J=1e-6)


def portal() -> Model:
    """A two-storey 3-D portal: beam columns and girders, X-braced rods, floor masses, base springs."""
    model = Model(name="portal")
    for level in range(3):
        for c, (x, y) in enumerate([(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)]):
            model.add_node(10 * level + c, (x, y, 3.0 * level))
    for level in (1, 2):
        for c in range(4):
            model.add_beam(10 * (level - 1) + c, 10 * level + c, STEEL, COLUMN, reference=(1.0, 0.0, 0.0),
                           name=f"C{level}{c}", tags=("column",))
            model.add_beam(10 * level + c, 10 * level + (c + 1) % 4, STEEL, COLUMN, reference=(0.0, 0.0, 1.0),
                           name=f"G{level}{c}", tags=("girder",))
            model.add_mass(10 * level + c, 300.0)
        model.add_rod(10 * (level - 1), 10 * level + 1, STEEL, 3e-4, name=f"X{level}a", tags=("brace",))
        model.add_rod(10 * (level - 1) + 1, 10 * level, STEEL, 3e-4, name=f"X{level}b", tags=("brace",))
    for c in range(4):
        model.add_spring(c, [5e8] * 3 + [5e7] * 3, name=f"base{c}", tags=("base",))
    return model


GROUPS = ("column", "girder", "brace", "base")


@pytest.fixture(scope="module")
def setup():
    model = portal()
    ids = {tag: [e for e in model.group(tag)] for tag in GROUPS}
    parts = {tag: [model.element_matrices(e) for e in ids[tag]] for tag in GROUPS}
    return model, ids, parts


def direct(model: Model, ids, factors) -> np.ndarray:
    """K assembled element by element, each group's elements × its factor."""
    scale = {e: f for tag, f in zip(GROUPS, factors) for e in ids[tag]}
    return model.assemble(stiffness_factors=scale).K.toarray()


FACTORS = np.array([[1.0, 1.0, 1.0, 1.0], [0.9, 1.2, 0.5, 3.0], [1.1, 0.7, 0.0, 0.2]])


def test_closed_form_of_a_two_spring_chain():
    k1, k2 = np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[1.0, -1.0], [-1.0, 1.0]])
    for parts in (np.stack([k1, k2]), [k1, k2], [sp.csr_matrix(k1), sp.csr_matrix(k2)],
                  sp.csr_matrix(np.stack([k1, k2]).reshape(2, 4))):
        chain = GroupScaling(np.zeros((2, 2)), parts)
        for a, b in [(200.0, 100.0), (3.0, 0.0), (0.0, 7.0)]:
            np.testing.assert_allclose(chain([a, b]), [[a + b, -b], [-b, b]], rtol=0, atol=0)
    # the same matrix about factors 1: K(1) + Σ (f − 1) K_g
    nominal = GroupScaling(k1 + k2, np.stack([k1, k2]), at=1.0)
    np.testing.assert_allclose(nominal([200.0, 100.0]), [[300.0, -100.0], [-100.0, 100.0]], rtol=1e-15)


@pytest.mark.parametrize("layout", ["flat", "flat-sparse", "projected", "sequence-sparse", "sequence-dense", "stack"])
def test_every_storage_equals_the_direct_assembly(setup, layout):
    model, ids, parts = setup
    nominal = direct(model, ids, np.ones(4))
    groups = [parts[tag] for tag in GROUPS]
    n = nominal.shape[0]
    full = [sum((sp.csr_matrix((p.K.ravel(), (np.repeat(p.dofs, len(p.dofs)), np.tile(p.dofs, len(p.dofs)))),
                               shape=(n, n)) for p in g), sp.csr_matrix((n, n))) for g in groups]
    rest = sp.csr_matrix(nominal) - sum(full)
    if layout == "flat":
        scaling = GroupScaling.from_elements(groups, nominal, at=1.0, names=GROUPS)
    elif layout == "flat-sparse":
        scaling = GroupScaling.from_elements(groups, sp.csr_matrix(nominal), at=1.0)
    elif layout == "sequence-sparse":
        scaling = GroupScaling(rest, full)
    elif layout == "sequence-dense":
        scaling = GroupScaling(rest.toarray(), [f.toarray() for f in full])
    elif layout == "stack":
        scaling = GroupScaling(nominal, np.stack([f.toarray() for f in full]), at=[1.0] * 4)
    else:
        psi = np.linalg.qr(np.random.default_rng(1).standard_normal((n, 9)))[0]
        scaling = GroupScaling.from_elements(groups, psi.T @ nominal @ psi, at=1.0, basis=psi)
    scale = np.abs(nominal).max()
    for f in FACTORS:
        want = direct(model, ids, f)
        if layout == "projected":
            want = psi.T @ want @ psi
        got = scaling(f)
        got = got.toarray() if sp.issparse(got) else got
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale)
    if not sp.issparse(scaling.reference):  # a batch is the rows one at a time
        batch = scaling.batch(FACTORS)
        for row, f in zip(batch, FACTORS):
            np.testing.assert_allclose(row, scaling(f), rtol=0, atol=1e-13 * scale)


def test_projection_and_derivatives(setup):
    model, ids, parts = setup
    nominal = direct(model, ids, np.ones(4))
    groups = [parts[tag] for tag in GROUPS]
    psi = np.linalg.qr(np.random.default_rng(2).standard_normal((nominal.shape[0], 7)))[0]
    flat = GroupScaling.from_elements(groups, nominal, at=1.0, names=GROUPS)
    by_elements = GroupScaling.from_elements(groups, psi.T @ nominal @ psi, at=1.0, basis=psi)
    projected = flat.project(psi)
    scale = np.abs(nominal).max()
    for f in FACTORS:
        np.testing.assert_allclose(projected(f), by_elements(f), rtol=0, atol=1e-12 * scale)
    # ∂K/∂f_brace: the braces alone, as assembled
    braces = direct(model, ids, [1.0, 1.0, 2.0, 1.0]) - nominal
    np.testing.assert_allclose(flat.derivative("brace"), braces, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(flat.derivative(2), braces, rtol=0, atol=1e-12 * scale)


def test_element_weighted_sum_is_stiffness_sum(setup):
    """One group per element, about 0: the weighted element sum of ``frfdd.fe.stiffness_sum``."""
    from frfdd.fe import stiffness_sum

    model, _, parts = setup
    elements = [p for tag in GROUPS for p in parts[tag]]
    n = model.assemble().n_dof
    weights = np.random.default_rng(3).uniform(-1.0, 2.0, len(elements))
    scaling = GroupScaling.from_elements([[e] for e in elements], sp.csr_matrix((n, n)), at=0.0)
    want = stiffness_sum(elements, weights, n).toarray()
    np.testing.assert_allclose(scaling(weights).toarray(), want, rtol=0, atol=1e-13 * np.abs(want).max())


def test_shapes_are_checked():
    with pytest.raises(MatrixError, match="part 1 has shape"):
        GroupScaling(np.zeros((2, 2)), [np.zeros((2, 2)), np.zeros((3, 3))])
    with pytest.raises(MatrixError, match="factors must be"):
        GroupScaling(np.zeros((2, 2)), np.zeros((2, 2, 2)))([1.0])
    with pytest.raises(MatrixError, match="3 names for 2 groups"):
        GroupScaling(np.zeros((2, 2)), np.zeros((2, 2, 2)), names=("a", "b", "c"))
    with pytest.raises(MatrixError, match="sparse reference"):
        GroupScaling(sp.csr_matrix((2, 2)), np.zeros((1, 2, 2)))
    with pytest.raises(MatrixError, match="one factor row at a time"):
        GroupScaling(sp.csr_matrix((2, 2)), [sp.csr_matrix((2, 2))]).batch([[1.0]])
    assert issubclass(MatrixError, FrfddError)


def test_linear_matrix_model_is_the_direct_assembly(setup):
    from frfdd.updating import LinearMatrixModel

    model, ids, _ = setup
    linear = LinearMatrixModel.from_groups(model, {tag: tag for tag in GROUPS})
    for f in FACTORS:
        got = linear(dict(zip(GROUPS, f))).K.toarray()
        np.testing.assert_allclose(got, direct(model, ids, f), rtol=0, atol=1e-12 * np.abs(got).max())


def test_truss_parametric_model_is_the_direct_build():
    from frfdd.structures import fte
    from frfdd.structures.fte_parametric import FteParametricModel

    parametric = FteParametricModel()
    for values in ({}, {"E_L": 63e9, "I_batt": 1.3 * fte.INITIAL.I_batt}):
        got, want = parametric(values), fte.build(fte.INITIAL.with_values(**values)).assemble()
        for a, b in ((got.K, want.K), (got.M, want.M)):
            np.testing.assert_allclose(a.toarray(), b.toarray(), rtol=0, atol=1e-12 * abs(b).max())


def test_rig_template_is_the_direct_build_with_diagonal_moduli():
    from frfdd.fe.elements import Spring
    from frfdd.structures import fte
    from frfdd.structures.fte_rig_matrices import _template

    damage = fte.damage_states()[5]
    template = _template(fte.INITIAL, None, damage)
    rng = np.random.default_rng(4)
    factors = {name: 1.0 + 0.1 * rng.standard_normal() for name in template.names}
    model = fte.build(fte.INITIAL, damage)
    scale = {eid: factors[el.name] for eid, el in model.elements.items() if getattr(el, "name", None) in factors}
    scale.update({eid: 0.0 for eid, el in model.elements.items() if isinstance(el, Spring)})
    want = model.assemble(stiffness_factors=scale).K.toarray()
    np.testing.assert_allclose(template.stiffness(factors), want, rtol=0, atol=1e-11 * np.abs(want).max())


def test_engine_case_basis_stiffness_is_the_projection_of_the_assembled_variant(setup):
    """The variant engine's reduced stiffness at any factors has the Rayleigh–Ritz eigenvalues, on the same
    subspace, of the variant assembled directly (invariant to the basis's signs and rotation)."""
    import scipy.linalg

    from frfdd.variants.basis import case_basis

    model, ids, parts = setup
    system = model.assemble()
    K, M = system.K.toarray(), system.M.toarray()
    modes = scipy.linalg.eigh(K, M, subset_by_index=[0, 9])[1]
    base_dofs = np.unique(np.concatenate([p.dofs for p in parts["base"]]))
    loads = np.zeros((K.shape[0], base_dofs.size))
    loads[base_dofs, np.arange(base_dofs.size)] = 1.0
    basis = case_basis(K, M, modes, loads, [parts["column"], parts["girder"], parts["brace"]], [], parts["base"],
                       [0], [0])
    assert basis.has_boundary and not basis.has_rest and basis.terms is basis.stiffness.parts
    span = np.linalg.qr(np.hstack([modes, scipy.linalg.solve(K, loads)]))[0]
    for f in FACTORS:
        k_direct = direct(model, ids, f)
        want = scipy.linalg.eigh(span.T @ k_direct @ span, span.T @ M @ span, eigvals_only=True)
        got = np.linalg.eigvalsh(basis.stiffness(f))
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * want.max())
