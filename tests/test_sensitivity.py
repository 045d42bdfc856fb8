"""Eigenvalue, mode-shape and antiresonance sensitivities against finite differences.

"Analytic" sensitivities come from :mod:`frfdd.sensitivity` fed with matrix derivatives
from :func:`frfdd.updating.matrix_derivatives` (central differences of the assembled
matrices, ``rel_step = 1e-5``: truncation ~h² ~ 1e-10 relative per entry; round-off ~eps/h
~ 1e-11 of max|K| per entry, which the low eigenvalues see amplified by λ_max/λ (≲ 1e-7 here);
both far below the 1e-5 target).  The independent reference differentiates the *eigen
solutions themselves*: the models are rebuilt at ``θ ± h`` and the eigenvalues (modes,
driving-point and transfer zeros) recomputed and differenced.

Step choice for that outer difference: a Richardson-extrapolated central difference,
``D = (4 D(h/2) − D(h)) / 3`` with ``h = 1e-3 |θ|``.  Its truncation error is O(h⁴) ~ 1e-12;
the round-off of the eigen-solvers (measured ~1e-11 to 1e-10 relative on ω² for these models)
divided by the step gives ≲ 1e-7.  A plain central difference at 1e-4 also works (≲ 4e-7
measured) but Richardson at a larger step has the better margin for mode shapes.

Errors are measured on normalised sensitivities ``θ_j ∂λ/∂θ_j`` (parameters have units from
Pa to m), relative to the largest entry of the row (one eigenvalue, all parameters).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import pytest
import scipy.sparse as sp

from frfdd.dynamics import antiresonance_modes, modes
from frfdd.fe import Material, Model, Section
from frfdd.sensitivity import (
    MatrixDerivative,
    antiresonance_sensitivities,
    close_eigenvalue_groups,
    eigenvalue_sensitivities,
    mode_shape_sensitivity,
)
from frfdd.structures import beams
from frfdd.system import System
from frfdd.updating import LinearMatrixModel, matrix_derivatives

RTOL = 1e-5
#: Relative step of the central matrix derivatives used by the analytic formulas.
MATRIX_STEP = 1e-5
#: Relative step h of the Richardson-extrapolated outer finite difference (uses h and h/2).
OUTER_STEP = 1e-3

ParametricFn = Callable[[Mapping[str, float]], System]


# --------------------------------------------------------------------------- models
def cantilever_model(values: Mapping[str, float]) -> System:
    """1 m steel cantilever along X, 10 elements, clamped at node 0.

    ``E`` (Pa), ``h`` (section height along local z, m; changes A, Iy, Iz, J), ``d`` (rigid
    arm at the root of the first element, m) and ``m`` (tip point mass at node 10, kg).
    """
    model = Model(name="parametric cantilever")
    material = Material(E=values["E"], rho=7850.0, nu=0.3)
    section = Section.rectangle(0.02, values["h"])
    for i in range(11):
        model.add_node(i, (0.1 * i, 0.0, 0.0))
    for i in range(10):
        model.add_beam(i, i + 1, material, section, arms=(values["d"], 0.0) if i == 0 else (0.0, 0.0))
    model.add_mass(10, values["m"])
    model.fix(0)
    return model.assemble()


BEAM_VALUES = {"E": 210e9, "h": 0.01, "d": 0.02, "m": 0.3}


def frame_model(values: Mapping[str, float]) -> System:
    """Two-storey, one-bay portal frame in the X–Z plane with a diagonal brace, clamped at the base.

    Nodes: base 0, 1; storey 1: 2, 6 (mid-girder), 3; storey 2: 4, 7 (mid-girder, 20 kg), 5.
    ``Eb`` brace modulus (Pa), ``I`` column second moment (Iy = I, Iz = 1.7 I, J = 1.2 I, m⁴),
    ``a`` rigid joint arm of the first-storey girder at the column node 2 (m).
    """
    model = Model(name="parametric frame")
    steel = Material(E=210e9, rho=7850.0, nu=0.3)
    brace_material = Material(E=values["Eb"], rho=7850.0, nu=0.3)
    inertia = values["I"]
    column = Section(A=2e-3, Iy=inertia, Iz=1.7 * inertia, J=1.2 * inertia)
    girder = Section(A=1.5e-3, Iy=1.5e-6, Iz=0.8e-6, J=1.0e-6)
    brace = Section.round_tube(0.04, 0.03)
    points = {0: (0, 0, 0), 1: (2, 0, 0), 2: (0, 0, 1.5), 3: (2, 0, 1.5), 4: (0, 0, 3), 5: (2, 0, 3),
              6: (1, 0, 1.5), 7: (1, 0, 3)}
    for node, xyz in points.items():
        model.add_node(node, xyz)
    for n1, n2 in [(0, 2), (2, 4), (1, 3), (3, 5)]:
        model.add_beam(n1, n2, steel, column)
    model.add_beam(2, 6, steel, girder, arms=(values["a"], 0.0))
    model.add_beam(6, 3, steel, girder)
    model.add_beam(4, 7, steel, girder)
    model.add_beam(7, 5, steel, girder)
    model.add_beam(0, 3, brace_material, brace)
    model.add_mass(7, 20.0)
    model.fix(0)
    model.fix(1)
    return model.assemble()


FRAME_VALUES = {"Eb": 200e9, "I": 2e-6, "a": 0.1}

CASES = {
    "beam": (cantilever_model, BEAM_VALUES),
    "frame": (frame_model, FRAME_VALUES),
}

#: FRFs (output, input, fmax Hz) per case: a driving point and a transfer pair with real zeros.
FRF_CASES = {
    ("beam", "driving"): ("10:uy", "10:uy", 300.0),
    ("beam", "transfer"): ("10:uy", "7:uy", 600.0),
    ("frame", "driving"): ("6:uz", "6:uz", 300.0),
    ("frame", "transfer"): ("7:uz", "6:uz", 300.0),
}

#: Number of lowest modes checked.
N_MODES = 10


# --------------------------------------------------------------------------- helpers
def richardson(f: Callable[[float], np.ndarray], x: float, rel: float = OUTER_STEP) -> np.ndarray:
    """Richardson-extrapolated central difference of ``f`` at ``x`` (step ``rel·|x|`` and half of it)."""
    h = rel * abs(x)
    d_h = (f(x + h) - f(x - h)) / (2.0 * h)
    d_h2 = (f(x + h / 2) - f(x - h / 2)) / h
    return (4.0 * d_h2 - d_h) / 3.0


def row_errors(analytic: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per row: max |analytic − reference| over max |analytic| (normalised sensitivities)."""
    scale = np.abs(analytic).max(axis=1)
    assert np.all(scale > 0)
    return np.abs(analytic - reference).max(axis=1) / scale


def well_separated(omega2: np.ndarray, rtol: float = 1e-3) -> np.ndarray:
    """Indices of eigenvalues whose neighbours are at least ``rtol`` away (relative)."""
    grouped = {i for group in close_eigenvalue_groups(omega2, rtol=rtol) for i in group}
    return np.array([i for i in range(len(omega2)) if i not in grouped])


def nearest(values: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """For every target, the nearest entry of ``values`` (which must be unambiguous)."""
    out = np.empty(targets.size)
    for k, t in enumerate(targets):
        dist = np.abs(values - t)
        order = np.argsort(dist)
        assert dist[order[0]] < 1e-2 * t, "a zero moved too far under the perturbation"
        if values.size > 1:
            assert dist[order[1]] > 10 * dist[order[0]], "ambiguous zero matching"
        out[k] = values[order[0]]
    return out


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    """(name, model, values, system, modes, analytic matrix derivatives)."""
    name = request.param
    model, values = CASES[name]
    system = model(values)
    derivs = matrix_derivatives(model, values, scheme="central", rel_step=MATRIX_STEP)
    return name, model, values, system, modes(system), derivs


# --------------------------------------------------------------------------- eigenvalues
def test_eigenvalue_sensitivities_match_finite_differences(case):
    name, model, values, system, base_modes, derivs = case
    names = list(values)
    theta = np.array([values[n] for n in names])
    lowest = base_modes.select(np.arange(N_MODES))
    keep = well_separated(lowest.omega2)
    assert keep.size >= 8, f"{name}: too few well-separated modes"
    analytic = eigenvalue_sensitivities(lowest, derivs)[keep] * theta
    reference = np.column_stack([
        richardson(lambda x, n=n: modes(model({**values, n: x})).omega2[:N_MODES][keep], values[n]) * values[n]
        for n in names
    ])
    err = row_errors(analytic, reference)
    assert err.max() < RTOL, f"{name}: worst relative difference {err.max():.2e}"
    # Entry by entry where an entry is not tiny.
    big = np.abs(analytic) > 1e-3 * np.abs(analytic).max(axis=1, keepdims=True)
    assert np.all(np.abs(analytic - reference)[big] < RTOL * np.abs(analytic)[big])


def test_eigenvalue_sensitivity_signs_are_physical():
    """Stiffer → higher, heavier tip → lower, longer root arm (shorter flexible beam) → higher."""
    system = cantilever_model(BEAM_VALUES)
    s = eigenvalue_sensitivities(modes(system, n=6), matrix_derivatives(cantilever_model, BEAM_VALUES,
                                                                        rel_step=MATRIX_STEP))
    e, h, d, m = s.T
    assert np.all(e > 0) and np.all(d > 0) and np.all(m <= 0)
    # λ ∝ E for a single material with no mass change: θ ∂λ/∂θ = λ (up to the matrix-FD round-off).
    np.testing.assert_allclose(e * BEAM_VALUES["E"], modes(system, n=6).omega2, rtol=1e-6)


# --------------------------------------------------------------------------- mode shapes
def test_mode_shape_sensitivity_matches_finite_differences(case):
    name, model, values, system, base_modes, derivs = case
    names = list(values)
    worst = 0.0
    checked = 0
    lowest = base_modes.select(np.arange(N_MODES))
    keep = well_separated(lowest.omega2)[:6]

    def shapes_at(n, x):
        perturbed = modes(model({**values, n: x})).shapes[:, keep]
        signs = np.sign(np.einsum("ir,ir->r", perturbed, system.M @ base_modes.shapes[:, keep]))
        return perturbed * signs

    reference = {n: richardson(lambda x, n=n: shapes_at(n, x), values[n]) * values[n] for n in names}
    for col, r in enumerate(keep):
        analytic = np.column_stack([mode_shape_sensitivity(system, base_modes, int(r), d) * values[n]
                                    for n, d in zip(names, derivs)])
        ref = np.column_stack([reference[n][:, col] for n in names])
        # Scale: the largest normalised shape derivative of this mode over all parameters.
        scale = np.abs(analytic).max()
        err = np.abs(analytic - ref).max() / scale
        worst = max(worst, err)
        checked += 1
    assert checked >= 6
    assert worst < RTOL, f"{name}: worst relative difference {worst:.2e}"


def test_mode_shape_sensitivity_keeps_mass_normalisation(case):
    """d(φᵀMφ)/dθ = 2 φᵀ M ∂φ + φᵀ ∂M φ = 0 for every parameter."""
    name, model, values, system, base_modes, derivs = case
    for r in range(4):
        phi = base_modes.shapes[:, r]
        for d in derivs:
            dphi = mode_shape_sensitivity(system, base_modes, r, d)
            change = 2.0 * phi @ (system.M @ dphi) + phi @ (d.dM @ phi)
            scale = np.abs(phi @ (d.dM @ phi)) + np.abs(system.M @ dphi).max() * np.abs(phi).sum() + 1e-300
            assert abs(change) < 1e-9 * scale


def test_beam_mode_shapes_do_not_depend_on_E():
    """One material, no mass change: the shapes are independent of E, so ∂φ/∂E ≈ 0."""
    system = cantilever_model(BEAM_VALUES)
    m = modes(system, n=4)
    (d_e,) = matrix_derivatives(cantilever_model, BEAM_VALUES, ["E"], rel_step=MATRIX_STEP)
    for r in range(4):
        dphi = mode_shape_sensitivity(system, m, r, d_e) * BEAM_VALUES["E"]
        assert np.abs(dphi).max() < 1e-7 * np.abs(m.shapes[:, r]).max()


# --------------------------------------------------------------------------- antiresonances
@pytest.mark.parametrize("kind", ["driving", "transfer"])
def test_antiresonance_sensitivities_match_finite_differences(case, kind):
    name, model, values, system, base_modes, derivs = case
    output, input_, fmax = FRF_CASES[(name, kind)]
    zeros = antiresonance_modes(system, output, input_, fmax=fmax)
    assert zeros.zeros.kind == ("driving point" if kind == "driving" else "transfer")
    assert zeros.omega2.size >= 2, f"{name} {kind}: need at least 2 real positive zeros in the band"
    assert np.all(zeros.omega2 > 0)
    # Zeros are distinct and not near a pole (so nearest-matching under perturbation is safe).
    assert not close_eigenvalue_groups(zeros.omega2, rtol=1e-3)
    gaps = np.array([np.min(np.abs(base_modes.omega2 - z)) / z for z in zeros.omega2])
    assert gaps.min() > 1e-4
    if kind == "driving":
        np.testing.assert_array_equal(zeros.left, zeros.right)

    names = list(values)
    analytic = antiresonance_sensitivities(system, zeros, derivs) * np.array([values[n] for n in names])

    def zeros_at(n, x):
        perturbed = antiresonance_modes(model({**values, n: x}), output, input_, fmax=1.5 * fmax).omega2
        return nearest(perturbed, zeros.omega2)

    reference = np.column_stack([richardson(lambda x, n=n: zeros_at(n, x), values[n]) * values[n] for n in names])
    err = row_errors(analytic, reference)
    assert err.max() < RTOL, f"{name} {kind} {output}/{input_}: worst relative difference {err.max():.2e}"


def test_driving_point_zero_sensitivity_equals_grounded_eigenvalue_sensitivity():
    """A driving-point zero is an eigenvalue of the structure grounded at p: same derivative."""
    model, values = CASES["beam"]
    system = model(values)
    derivs = matrix_derivatives(model, values, rel_step=MATRIX_STEP)
    zeros = antiresonance_modes(system, "10:uy", "10:uy", fmax=300.0)
    keep = zeros.rows
    grounded = System(M=system.M[keep][:, keep], K=system.K[keep][:, keep], dofs=[system.labels[i] for i in keep])
    g_modes = modes(grounded)
    idx = [int(np.argmin(np.abs(g_modes.omega2 - z))) for z in zeros.omega2]
    reduced = [MatrixDerivative(d.dK[keep][:, keep], d.dM[keep][:, keep]) for d in derivs]
    expected = eigenvalue_sensitivities(g_modes.select(idx), reduced)
    got = antiresonance_sensitivities(system, zeros, derivs)
    np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-12 * np.abs(expected).max())


# --------------------------------------------------------------------------- LinearMatrixModel
def _linear_beam_model() -> tuple[LinearMatrixModel, dict[str, float]]:
    """The cantilever with its stiffness split into two element groups and its mass as a third part."""
    tip = beams.cantilever(n_elements=6)
    ids = sorted(tip.elements)
    root = tip.assemble(removed=ids[3:])
    rest = tip.assemble(removed=ids[:3])
    full = tip.assemble()
    base = full.with_matrices(M=0.2 * full.M, K=sp.csr_matrix(full.K.shape))
    parts_k = {"k_root": root.K, "k_rest": rest.K}
    parts_m = {"m_all": 0.8 * full.M}
    return LinearMatrixModel(base, parts_k, parts_m), {"k_root": 1.1, "k_rest": 0.9, "m_all": 1.05}


def test_linear_matrix_model_exact_derivatives_match_matrix_fd():
    model, values = _linear_beam_model()
    exact = matrix_derivatives(model, values, scheme="central", rel_step=1e-4)
    # A plain callable (no .derivatives) forces finite differences of the assembled matrices.
    fd = matrix_derivatives(lambda v: model(v), values, scheme="central", rel_step=1e-4)
    for e, f, name in zip(exact, fd, values):
        assert e.name == f.name == name
        for a, b in ((e.dK, f.dK), (e.dM, f.dM)):
            # A part a parameter does not touch is zero both ways (the FD is then exactly 0).
            scale = abs(a).max()
            diff = abs(a - b).max() if (a - b).nnz else 0.0
            assert diff <= 1e-9 * scale, f"{name}: {diff:.2e} against {scale:.2e}"
    # The exact path ignores scheme and step.
    again = matrix_derivatives(model, values, scheme="forward", rel_step=0.3)
    for e, g in zip(exact, again):
        assert abs(e.dK - g.dK).max() == 0.0 and abs(e.dM - g.dM).max() == 0.0


def test_linear_matrix_model_eigenvalue_sensitivities_match_fd():
    model, values = _linear_beam_model()
    names = list(values)
    m = modes(model(values), n=N_MODES)
    keep = well_separated(m.omega2)
    analytic = eigenvalue_sensitivities(m, matrix_derivatives(model, values, names))[keep] * np.array(
        [values[n] for n in names])
    reference = np.column_stack([
        richardson(lambda x, n=n: modes(model({**values, n: x}), n=N_MODES).omega2[keep], values[n]) * values[n]
        for n in names
    ])
    assert row_errors(analytic, reference).max() < RTOL
    # Homogeneity: λ(cK, M) = cλ and λ(K, cM) = λ/c give Σ_k θ ∂λ/∂θ = λ and the mass term −λ.
    np.testing.assert_allclose(analytic[:, 0] + analytic[:, 1], m.omega2[keep], rtol=1e-10)


def test_one_dof_closed_form():
    """λ = k/m: ∂λ/∂k = 1/m, ∂λ/∂m = −k/m²."""
    base = System(M=[[0.0]], K=[[0.0]], dofs=["1:ux"])
    model = LinearMatrixModel(base, {"k": [[1.0]]}, {"m": [[1.0]]})
    k, m = 50.0, 2.0
    values = {"k": k, "m": m}
    s = eigenvalue_sensitivities(modes(model(values)), matrix_derivatives(model, values, ["k", "m"]))
    np.testing.assert_allclose(s, [[1.0 / m, -k / m**2]], rtol=1e-14)


def test_two_dof_closed_form():
    """Chain k1 (ground–1), k2 (1–2), masses m1, m2: implicit derivative of the characteristic polynomial.

    P(λ) = m1 m2 λ² − (m1 k2 + m2 (k1 + k2)) λ + k1 k2, so ∂λ/∂θ = −(∂P/∂θ)/(∂P/∂λ).
    """
    base = System(M=np.zeros((2, 2)), K=np.zeros((2, 2)), dofs=["1:ux", "2:ux"])
    model = LinearMatrixModel(
        base,
        {"k1": [[1.0, 0.0], [0.0, 0.0]], "k2": [[1.0, -1.0], [-1.0, 1.0]]},
        {"m1": [[1.0, 0.0], [0.0, 0.0]], "m2": [[0.0, 0.0], [0.0, 1.0]]},
    )
    k1, k2, m1, m2 = 300.0, 100.0, 2.0, 0.5
    values = {"k1": k1, "k2": k2, "m1": m1, "m2": m2}
    a, b, c = m1 * m2, m1 * k2 + m2 * (k1 + k2), k1 * k2
    lam = np.array([(b - np.sqrt(b * b - 4 * a * c)) / (2 * a), (b + np.sqrt(b * b - 4 * a * c)) / (2 * a)])
    dp_dlam = 2 * a * lam - b
    # ∂P/∂θ for θ = k1, k2, m1, m2.
    dp = np.column_stack([
        -m2 * lam + k2,
        -(m1 + m2) * lam + k1,
        m2 * lam**2 - k2 * lam,
        m1 * lam**2 - (k1 + k2) * lam,
    ])
    expected = -dp / dp_dlam[:, None]
    m = modes(model(values))
    np.testing.assert_allclose(m.omega2, lam, rtol=1e-12)
    got = eigenvalue_sensitivities(m, matrix_derivatives(model, values, ["k1", "k2", "m1", "m2"]))
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())
    # Mode shapes by Nelson against the closed-form mass-normalised shape φ ∝ (k2, k1 + k2 − λ m1).
    for r in range(2):
        for j, name in enumerate(["k1", "k2", "m1", "m2"]):
            def shape(x, name=name):
                v = {**values, name: x}
                lam_x = np.sort(np.linalg.eigvals(np.linalg.solve(np.diag([v["m1"], v["m2"]]),
                                                                  [[v["k1"] + v["k2"], -v["k2"]],
                                                                   [-v["k2"], v["k2"]]])).real)[r]
                phi = np.array([v["k2"], v["k1"] + v["k2"] - lam_x * v["m1"]])
                phi /= np.sqrt(v["m1"] * phi[0] ** 2 + v["m2"] * phi[1] ** 2)
                return phi * np.sign(phi[np.argmax(np.abs(phi))])
            (deriv,) = matrix_derivatives(model, values, [name])
            got_shape = mode_shape_sensitivity(model(values), m, r, deriv)
            np.testing.assert_allclose(got_shape, richardson(shape, values[name]), rtol=1e-7,
                                       atol=1e-8 * np.abs(m.shapes[:, r]).max() / values[name])


# --------------------------------------------------------------------------- close eigenvalues
def test_close_eigenvalue_groups_square_versus_rectangular_cantilever():
    square = modes(beams.cantilever(n_elements=10, section=Section.rectangle(0.01, 0.01)).assemble())
    groups = close_eigenvalue_groups(square.omega2)
    assert groups[0] == [0, 1]  # the first bending pair (Iy = Iz)
    assert all(len(g) == 2 for g in groups)
    # The first five bending frequencies all come in pairs.
    assert groups[:5] == [[0, 1], [2, 3], [4, 5], [6, 7], [8, 9]]
    # The pair really is a uy / uz pair: their shapes are orthogonal bending in the two planes.
    uy, uz = square.dofs.indices([f"{n}:uy" for n in range(1, 11)]), square.dofs.indices(
        [f"{n}:uz" for n in range(1, 11)])
    pair = square.shapes[:, [0, 1]]
    energy_y = (pair[uy] ** 2).sum(axis=0)
    energy_z = (pair[uz] ** 2).sum(axis=0)
    np.testing.assert_allclose(energy_y.sum(), energy_z.sum(), rtol=1e-6)
    rectangular = modes(beams.cantilever(n_elements=10).assemble())
    assert close_eigenvalue_groups(rectangular.omega2) == []


# --------------------------------------------------------------------------- forward vs central
def test_forward_differences_are_less_accurate_than_central():
    """For the root-arm length d (K depends on 1/(L − d)³), forward O(h) loses to central O(h²)."""
    model, values = CASES["beam"]
    # Reference: Richardson-extrapolated central differences of the matrices at small steps.
    fine = matrix_derivatives(model, values, ["d"], scheme="central", rel_step=1e-5)[0]
    coarse = matrix_derivatives(model, values, ["d"], scheme="central", rel_step=2e-5)[0]
    ref_k = (4 * fine.dK - coarse.dK) / 3
    ref_m = (4 * fine.dM - coarse.dM) / 3
    scale_k, scale_m = abs(ref_k).max(), abs(ref_m).max()
    assert scale_k > 0 and scale_m > 0
    errors = {}
    for scheme in ("forward", "central"):
        (d,) = matrix_derivatives(model, values, ["d"], scheme=scheme, rel_step=1e-3)
        errors[scheme] = max(abs(d.dK - ref_k).max() / scale_k, abs(d.dM - ref_m).max() / scale_m)
    assert errors["forward"] > 10 * errors["central"], errors
    # The forward error is O(h): halving the step halves it.
    (half,) = matrix_derivatives(model, values, ["d"], scheme="forward", rel_step=5e-4)
    half_err = max(abs(half.dK - ref_k).max() / scale_k, abs(half.dM - ref_m).max() / scale_m)
    assert 1.8 < errors["forward"] / half_err < 2.2

    # The same shows in eigenvalue sensitivities.
    system = model(values)
    m = modes(system, n=6)
    ref_s = eigenvalue_sensitivities(m, [MatrixDerivative(ref_k, ref_m)])[:, 0]
    s_err = {}
    for scheme in ("forward", "central"):
        d = matrix_derivatives(model, values, ["d"], scheme=scheme, rel_step=1e-3)
        s_err[scheme] = np.abs(eigenvalue_sensitivities(m, d)[:, 0] - ref_s).max() / np.abs(ref_s).max()
    assert s_err["forward"] > 10 * s_err["central"], s_err


def test_matrix_derivative_scheme_is_checked():
    from frfdd.updating import UpdateError

    with pytest.raises(UpdateError):
        matrix_derivatives(cantilever_model, BEAM_VALUES, ["d"], scheme="backward")
    with pytest.raises(UpdateError):
        matrix_derivatives(cantilever_model, BEAM_VALUES, ["nope"])
