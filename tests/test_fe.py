"""Tests of the finite-element core ``frfdd.fe`` against closed forms.

Every numerical check compares with an independent analytic result (Euler–Bernoulli
beam theory, bar theory, rigid-body kinematics, exact discrete dispersion relations)
with an explicit tolerance.  Eigenvalues are computed with ``scipy.linalg.eigh`` on
the dense matrices, independently of ``frfdd.dynamics``.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from frfdd.errors import (
    GeometryError,
    ModelError,
    PropertyError,
    RigidLinkError,
    UnconnectedNodeError,
    UnknownDofError,
    UnknownNodeError,
)
from frfdd.fe import Material, Model, Section
from frfdd.structures.beams import cantilever, free_free

# --------------------------------------------------------------------------- data
STEEL = Material(E=210e9, rho=7850.0, nu=0.3)
ALU = Material(E=70e9, rho=2700.0, nu=0.33)
#: Non-square section: Iy ≠ Iz, and J, Ip chosen independently of them.
SECTION = Section(A=2.0e-4, Iy=1.0e-9, Iz=4.0e-9, J=1.5e-9, Ip=5.0e-9)
BAR = Section.rectangle(0.02, 0.01)  # width 20 mm along local y, height 10 mm along local z
TUBE = Section.round_tube(0.03, 0.024)

BETA_L_CLAMPED_FREE = np.array([1.8751, 4.6941, 7.8548, 10.9955])
BETA_L_FREE_FREE = 4.7300


# ------------------------------------------------------------------------ helpers
def _dense(system):
    return system.K.toarray(), system.M.toarray()


def _eig(system, vectors=False):
    K, M = _dense(system)
    return scipy.linalg.eigh(K, M, eigvals_only=not vectors)


def _skew(r):
    """[r]× written out by hand (independent of frfdd.fe.geometry)."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _offset_map(r):
    """6×6 rigid map node → point at r: u_p = u + θ × r = u − [r]× θ, θ_p = θ."""
    t = np.eye(6)
    t[:3, 3:] = -_skew(np.asarray(r, float))
    return t


def _rel_close(a, b, rtol):
    """max|a − b| ≤ rtol · max|b| (matrices compared on their own scale)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = np.abs(b).max()
    assert scale > 0
    err = np.abs(a - b).max() / scale
    assert err <= rtol, f"relative difference {err:.3e} > {rtol:g}"


def _classify_modes(system, vectors, M):
    """Family of each mode of a straight beam along global X, by M-weighted energy share.

    For a beam along X with the default reference (global Z): local y = global Z, local
    z = −global Y, so the Iz plane (local x–y) is global uz/ry and the Iy plane (local
    x–z) is global uy/rz.
    """
    comps = np.array([c for _, c in system.dofs])
    groups = {"axial": ("ux",), "torsion": ("rx",), "bend_Iz": ("uz", "ry"), "bend_Iy": ("uy", "rz")}
    families = []
    for i in range(vectors.shape[1]):
        phi = vectors[:, i]
        energy = phi * (M @ phi)
        share = {g: energy[np.isin(comps, cs)].sum() / energy.sum() for g, cs in groups.items()}
        family = max(share, key=share.get)
        # a straight beam decouples the four families exactly
        assert share[family] > 1 - 1e-8, share
        families.append(family)
    return np.array(families)


def _family_frequencies(model):
    system = model.assemble()
    K, M = _dense(system)
    lam, vec = scipy.linalg.eigh(K, M)
    f = np.sqrt(lam) / (2 * np.pi)
    fam = _classify_modes(system, vec, M)
    return {g: np.sort(f[fam == g]) for g in ("axial", "torsion", "bend_Iz", "bend_Iy")}


# ================================================ 1. cantilever vs closed forms
@pytest.fixture(scope="module")
def cantilever20():
    return _family_frequencies(cantilever(length=1.0, n_elements=20, material=STEEL, section=BAR))


@pytest.mark.parametrize("family, inertia", [("bend_Iy", BAR.Iy), ("bend_Iz", BAR.Iz)])
def test_cantilever_bending_matches_euler_bernoulli_both_planes(cantilever20, family, inertia):
    """20-element cantilever: first four bending frequencies in each plane within 0.1 %."""
    L = 1.0
    exact = BETA_L_CLAMPED_FREE**2 / (2 * np.pi * L**2) * np.sqrt(STEEL.E * inertia / (STEEL.rho * BAR.A))
    np.testing.assert_allclose(cantilever20[family][:4], exact, rtol=1e-3)


def test_cantilever_bending_planes_follow_reference_convention(cantilever20):
    """Along X with default reference Z, uz/ry bending uses Iz (the stiffer one here) and uy/rz uses Iy."""
    assert BAR.Iz > 3 * BAR.Iy
    ratio = cantilever20["bend_Iz"][0] / cantilever20["bend_Iy"][0]
    assert ratio == pytest.approx(np.sqrt(BAR.Iz / BAR.Iy), rel=1e-6)


@pytest.mark.parametrize("section", [BAR, SECTION], ids=["rectangle", "custom"])
def test_cantilever_axial_and_torsion_match_bar_theory(section):
    """Axial (2k−1)/(4L)·√(E/ρ) and torsional (2k−1)/(4L)·√(GJ/(ρIp)), first two within 0.1 %.

    40 elements: linear bar elements carry an ω error ≈ (kh)²/24, i.e. 0.23 % on the
    second mode with 20 elements (see the exact discrete check below) but 0.06 % with 40.
    """
    L = 1.3
    freqs = _family_frequencies(cantilever(length=L, n_elements=40, material=ALU, section=section))
    k = np.array([1.0, 2.0])
    axial = (2 * k - 1) / (4 * L) * np.sqrt(ALU.E / ALU.rho)
    torsion = (2 * k - 1) / (4 * L) * np.sqrt(ALU.G * section.J / (ALU.rho * section.Ip))
    np.testing.assert_allclose(freqs["axial"][:2], axial, rtol=1e-3)
    np.testing.assert_allclose(freqs["torsion"][:2], torsion, rtol=1e-3)


def test_cantilever20_axial_and_torsion_match_exact_discrete_dispersion(cantilever20):
    """20 linear consistent-mass bar elements, fixed–free: ω² = 6c²/h²·(1−cos φ)/(2+cos φ), φ=(2k−1)π/(2N)."""
    n, h = 20, 1.0 / 20
    k = np.arange(1, n + 1)
    phi = (2 * k - 1) * np.pi / (2 * n)
    shape = 6.0 / h**2 * (1 - np.cos(phi)) / (2 + np.cos(phi))
    axial = np.sqrt(shape * STEEL.E / STEEL.rho) / (2 * np.pi)
    torsion = np.sqrt(shape * STEEL.G * BAR.J / (STEEL.rho * BAR.Ip)) / (2 * np.pi)
    np.testing.assert_allclose(cantilever20["axial"], axial, rtol=1e-9)
    np.testing.assert_allclose(cantilever20["torsion"], torsion, rtol=1e-9)
    assert len(cantilever20["bend_Iy"]) == len(cantilever20["bend_Iz"]) == 2 * n


def test_cantilever_in_general_orientation_with_tube():
    """A tube cantilever along an oblique axis gives the Euler–Bernoulli frequencies (double roots)."""
    L, n = 0.8, 20
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    model = Model()
    for i in range(n + 1):
        model.add_node(i, L * i / n * axis)
    for i in range(n):
        model.add_beam(i, i + 1, STEEL, TUBE)
    model.fix(0)
    f = np.sqrt(_eig(model.assemble())) / (2 * np.pi)
    exact = BETA_L_CLAMPED_FREE[:2] ** 2 / (2 * np.pi * L**2) * np.sqrt(STEEL.E * TUBE.Iy / (STEEL.rho * TUBE.A))
    np.testing.assert_allclose(f[:4], np.repeat(exact, 2), rtol=1e-3)


# ================================================= 2. free–free rigid-body modes
def test_free_free_beam_has_exactly_six_rigid_body_modes():
    """Unsupported beam: six eigenvalues below 1e-9·λmax, the seventh is the first elastic mode."""
    L = 1.0
    lam = _eig(free_free(length=L, n_elements=20, material=STEEL, section=BAR).assemble())
    lam_max = lam.max()
    assert np.all(np.abs(lam[:6]) < 1e-9 * lam_max)
    # far above the rigid-body level (λ7/λmax is small only because λmax is huge)
    assert lam[6] > 1e-8 * lam_max
    assert lam[6] > 1e6 * np.abs(lam[:6]).max()
    exact = BETA_L_FREE_FREE**2 / (2 * np.pi * L**2) * np.sqrt(STEEL.E * BAR.Iy / (STEEL.rho * BAR.A))
    assert np.sqrt(lam[6]) / (2 * np.pi) == pytest.approx(exact, rel=1e-3)


# ======================================================= a small 3-D test frame
def _frame(omit=(), k_scale=None, m_scale=None):
    """A 3-D frame with beams in several orientations, arms, an explicit reference, rods,
    ground and node–node springs, offset masses and a rigid link.

    ``omit`` leaves out named elements; ``k_scale`` / ``m_scale`` (name → factor) scale an
    element's stiffness / mass through its physical properties (E and G, rho, k, m and I).
    """
    k_scale, m_scale = dict(k_scale or {}), dict(m_scale or {})
    model = Model(name="frame")
    xyz = {
        0: (0.0, 0.0, 0.0),
        1: (0.0, 0.0, 1.0),
        2: (1.2, 0.0, 1.0),
        3: (1.2, 0.8, 1.0),
        4: (0.0, 0.8, 1.3),
        5: (1.2, 0.8, 0.0),
        6: (1.25, -0.1, 1.1),  # slave of 2
        7: (1.25, -0.6, 1.1),
    }
    for node, x in xyz.items():
        model.add_node(node, x)

    def mat(base, name):
        ks, ms = k_scale.get(name, 1.0), m_scale.get(name, 1.0)
        return Material(E=base.E * ks, rho=base.rho * ms, nu=base.nu, G=base.G * ks)

    def beam(name, n1, n2, section, tags, **kw):
        if name not in omit:
            model.add_beam(n1, n2, mat(STEEL, name), section, name=name, tags=tags, **kw)

    def rod(name, n1, n2, tags):
        if name not in omit:
            model.add_rod(n1, n2, mat(ALU, name), 1.0e-4, 2.0e-9, Ip=3.0e-9, name=name, tags=tags)

    def spring(name, node, values, node2=None, tags=("springs",)):
        if name not in omit:
            model.add_spring(node, np.asarray(values) * k_scale.get(name, 1.0), node2, name=name, tags=tags)

    def mass(name, node, m, inertia, offset):
        if name not in omit:
            f = m_scale.get(name, 1.0)
            model.add_mass(node, m * f, inertia=np.asarray(inertia) * f, offset=offset, name=name, tags=("masses",))

    beam("col_a", 0, 1, SECTION, ("columns",))                      # vertical: default reference X
    beam("col_b", 5, 3, BAR, ("columns",), lumped=False)
    beam("deck_x", 1, 2, BAR, ("deck",), arms=(0.05, 0.08))         # along X with arms
    beam("deck_y", 2, 3, SECTION, ("deck",), reference=(1.0, 0.0, 1.0))  # along Y, explicit reference
    beam("slope", 3, 4, TUBE, ("deck", "inclined"))                 # oblique
    beam("arm", 6, 7, TUBE, ("cantilever",))                        # hangs off the rigid link
    rod("brace_1", 1, 3, ("bracing",))
    rod("brace_2", 2, 5, ("bracing",))
    spring("ground_5", 5, [1e6, 2e6, 3e6, 1e3, 2e3, 3e3])
    full = np.diag([5e5, 4e5, 3e5, 50.0, 60.0, 70.0])
    full[0, 1] = full[1, 0] = 1e5
    full[3, 5] = full[5, 3] = 10.0
    spring("link_14", 1, full, node2=4)
    mass("m4", 4, 3.0, (0.01, 0.02, 0.03), (0.05, -0.02, 0.1))
    mass("m7", 7, 1.5, [[0.02, 0.001, 0.0], [0.001, 0.01, 0.0], [0.0, 0.0, 0.015]], (0.0, -0.05, 0.02))
    model.fix(0)
    model.fix(5, "ux uy")
    model.add_rigid_link(6, 2)
    return model


# ========================================================= 3. matrix properties
def test_frame_matrices_symmetric_M_positive_definite_K_semidefinite():
    """Frame: K, M symmetric; M has a Cholesky factor; K has no negative eigenvalue."""
    system = _frame().assemble()
    K, M = _dense(system)
    assert np.abs(K - K.T).max() <= 1e-12 * np.abs(K).max()
    assert np.abs(M - M.T).max() <= 1e-12 * np.abs(M).max()
    scipy.linalg.cholesky(M, lower=True)  # raises LinAlgError if not positive definite
    assert np.linalg.eigvalsh(M).min() > 0
    kappa = np.linalg.eigvalsh(K)
    assert kappa.min() >= -1e-10 * kappa.max()
    # rigid-link slave 6 is eliminated, node 0 fully fixed, node 5 has four free DOFs
    assert system.n_dof == 6 * 5 + 4
    system.check_mass()


def test_free_frame_keeps_six_rigid_body_modes():
    """Without supports and ground springs the frame (links, arms, offsets) has six rigid modes.

    The node–node spring joins coincident nodes: a spring in global axes between separated
    nodes resists rigid rotation (it carries no moment arm), so it would not be free.
    """
    model = Model()
    xyz = {0: (0, 0, 0), 1: (0, 0, 1), 2: (1, 0, 1), 3: (1, 0.5, 1), 4: (1.1, 0.6, 1.2), 5: (1, 0.5, 1)}
    for node, x in xyz.items():
        model.add_node(node, x)
    model.add_beam(0, 1, STEEL, SECTION)
    model.add_beam(1, 2, STEEL, BAR, arms=(0.1, 0.05))
    model.add_beam(2, 3, STEEL, TUBE, reference=(1, 1, 1))
    model.add_rod(0, 2, ALU, 1e-4, 1e-9)
    model.add_spring(5, [1e5] * 6, node2=3)
    model.add_mass(5, 0.5, inertia=(1e-3, 1e-3, 1e-3))
    model.add_mass(3, 2.0, inertia=(0.1, 0.2, 0.3), offset=(0.1, 0.2, -0.1))
    model.add_rigid_link(4, 3)
    model.add_mass(4, 1.0)
    lam = _eig(model.assemble())
    assert np.all(np.abs(lam[:6]) < 1e-9 * lam.max())
    assert lam[6] > 1e6 * np.abs(lam[:6]).max()


def _rigid_modes(points):
    """Columns: the six rigid-body motions (3 translations, 3 rotations about the origin) at the points."""
    rows = []
    for x in points:
        block = np.zeros((6, 6))
        block[:3, :3] = np.eye(3)
        block[:3, 3:] = -_skew(x)  # u = t + ω × x
        block[3:, 3:] = np.eye(3)
        rows.append(block)
    return np.vstack(rows)


@pytest.mark.parametrize("kind", ["beam", "rod"])
def test_element_rigid_body_mass_is_that_of_a_slender_bar(kind):
    """Rᵀ M R for one element equals the rigid-body inertia of a line mass (consistent mass is exact here).

    Mass ρAL at the midpoint c; about c: ρAL³/12 (I − e eᵀ) + ρ Ip L e eᵀ (no section rotary inertia in bending).
    """
    x1, x2 = np.array([0.3, -0.2, 0.1]), np.array([1.1, 0.4, 0.7])
    model = Model()
    model.add_node(0, x1)
    model.add_node(1, x2)
    rho, A, Ip = STEEL.rho, SECTION.A, SECTION.Ip
    if kind == "beam":
        model.add_beam(0, 1, STEEL, SECTION)
    else:
        model.add_rod(0, 1, STEEL, A, SECTION.J, Ip=Ip)
    block = model.element_matrices(0)
    R = _rigid_modes([x1, x2])
    L = np.linalg.norm(x2 - x1)
    e = (x2 - x1) / L
    m, c = rho * A * L, (x1 + x2) / 2
    j_c = rho * A * L**3 / 12 * (np.eye(3) - np.outer(e, e)) + rho * Ip * L * np.outer(e, e)
    exp = np.zeros((6, 6))
    exp[:3, :3] = m * np.eye(3)
    exp[:3, 3:] = -m * _skew(c)
    exp[3:, :3] = m * _skew(c)
    exp[3:, 3:] = j_c + m * (c @ c * np.eye(3) - np.outer(c, c))
    _rel_close(R.T @ block.M @ R, exp, 1e-12)
    assert np.abs(block.K @ R).max() <= 1e-10 * np.abs(block.K).max()


# =================================================== 4. rotation invariance
def _rotation_frame(R=np.eye(3), shift=np.zeros(3)):
    """Frame whose every direction-dependent input is rotated by R (and translated by shift)."""
    R = np.asarray(R, float)
    model = Model()
    pts = {0: (0, 0, 0), 1: (0, 0, 0.9), 2: (0.7, 0, 0.9), 3: (0.7, 0.5, 0.9), 4: (0.75, 0.55, 1.0), 5: (0.3, 0.5, 0.4)}
    for node, x in pts.items():
        model.add_node(node, R @ np.asarray(x, float) + shift)

    def beam(n1, n2, ref, section, **kw):
        model.add_beam(n1, n2, STEEL, section, reference=R @ np.asarray(ref, float), **kw)

    beam(0, 1, (1, 0, 0), SECTION)
    beam(1, 2, (0, 0, 1), BAR, arms=(0.05, 0.1))
    beam(2, 3, (1, 0, 1), SECTION, lumped=True)
    beam(3, 5, (0, 0, 1), TUBE)
    model.add_rod(0, 2, ALU, 1e-4, 1e-9)
    model.add_rod(1, 5, ALU, 2e-4)
    model.add_spring(5, [2e5, 2e5, 2e5, 300.0, 300.0, 300.0])
    model.add_spring(1, [1e5, 1e5, 1e5, 50.0, 50.0, 50.0], node2=3)
    model.add_mass(2, 2.0, inertia=(0.01, 0.01, 0.01), offset=R @ np.array([0.05, -0.1, 0.08]))
    model.add_mass(3, 1.0, inertia=(0.02, 0.02, 0.02))
    model.add_rigid_link(4, 3)
    model.add_mass(4, 0.5, inertia=(1e-3, 1e-3, 1e-3), offset=R @ np.array([0.0, 0.03, 0.0]))
    model.fix(0)
    return model


_BASE_EIGS = _eig(_rotation_frame().assemble())


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    q=st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 4),
    shift=st.tuples(*[st.floats(-5.0, 5.0, allow_nan=False)] * 3),
)
def test_frequencies_invariant_under_rigid_rotation(q, shift):
    """Rotating (and translating) the whole model leaves every eigenvalue unchanged (1e-8 relative)."""
    q = np.asarray(q)
    norm = np.linalg.norm(q)
    assume(norm > 0.1)
    w, x, y, z = q / norm
    R = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) > 0
    lam = _eig(_rotation_frame(R, np.asarray(shift)).assemble())
    np.testing.assert_allclose(lam, _BASE_EIGS, rtol=1e-8)


# ================================================================ 5. rigid arms
def _one_beam(x1, x2, arms=(0.0, 0.0), section=SECTION, reference=None):
    model = Model()
    model.add_node(0, x1)
    model.add_node(1, x2)
    model.add_beam(0, 1, STEEL, section, arms=arms, reference=reference)
    return model


@pytest.mark.parametrize("arms", [(0.1, 0.1), (0.1, 0.15), (0.0, 0.2), (0.25, 0.0)])
def test_beam_on_arms_static_compliance_matches_closed_form(arms):
    """Clamped at node 0, loaded at node 1: the full 6×6 tip compliance of a beam on arms.

    Flexible length Lf = L − d1 − d2, tip arm d2: δ/P = (Lf³/3 + d2 Lf² + d2² Lf)/EI,
    θ/M = Lf/EI, θ/P = (Lf²/2 + d2 Lf)/EI, u/N = Lf/EA, φ/T = Lf/GJ.
    """
    L = 1.0
    d1, d2 = arms
    Lf = L - d1 - d2
    model = _one_beam((0, 0, 0), (L, 0, 0), arms=arms)
    model.fix(0)
    C = np.linalg.inv(model.assemble().K.toarray())  # DOFs 1:ux … 1:rz
    E, G, s = STEEL.E, STEEL.G, SECTION
    exp = np.zeros((6, 6))
    exp[0, 0] = Lf / (E * s.A)
    exp[3, 3] = Lf / (G * s.J)
    # uy/rz: global Y is local −z → the x–z plane, Iy; uz/ry: global Z is local y → Iz.
    for (u, r, inertia, sign) in ((1, 5, s.Iy, +1.0), (2, 4, s.Iz, -1.0)):
        exp[u, u] = (Lf**3 / 3 + d2 * Lf**2 + d2**2 * Lf) / (E * inertia)
        exp[r, r] = Lf / (E * inertia)
        exp[u, r] = exp[r, u] = sign * (Lf**2 / 2 + d2 * Lf) / (E * inertia)
    _rel_close(C, exp, 1e-9)
    # the familiar special cases
    assert 1 / C[0, 0] == pytest.approx(E * s.A / Lf, rel=1e-10)
    if d2 == 0.0:
        assert 1 / C[1, 1] == pytest.approx(3 * E * s.Iy / Lf**3, rel=1e-10)


@pytest.mark.parametrize("arms", [(0.1, 0.1), (0.07, 0.19)])
def test_beam_on_arms_equals_short_beam_carried_by_rigid_offsets(arms):
    """K, M of a member on arms = Tᵀ (K, M)_short T, T the rigid offset maps to the arm ends."""
    x1, x2 = np.array([0.2, -0.1, 0.3]), np.array([1.0, 0.5, 0.9])
    e = (x2 - x1) / np.linalg.norm(x2 - x1)
    d1, d2 = arms
    ref = (0.0, 0.0, 1.0)
    long = _one_beam(x1, x2, arms=arms, reference=ref).element_matrices(0)
    short = _one_beam(x1 + d1 * e, x2 - d2 * e, reference=ref).element_matrices(0)
    T = np.zeros((12, 12))
    T[:6, :6] = _offset_map(d1 * e)
    T[6:, 6:] = _offset_map(-d2 * e)
    np.testing.assert_array_equal(long.dofs, np.arange(12))
    _rel_close(long.K, T.T @ short.K @ T, 1e-10)
    _rel_close(long.M, T.T @ short.M @ T, 1e-10)
    # arms are massless: a rigid translation carries ρ A (L − d1 − d2)
    Lf = np.linalg.norm(x2 - x1) - d1 - d2
    trans = np.tile([1.0, 0, 0, 0, 0, 0], 2)
    assert trans @ long.M @ trans == pytest.approx(STEEL.rho * SECTION.A * Lf, rel=1e-12)


# ============================================================ 6. point masses
def _single_mass(m, inertia=(0.0, 0.0, 0.0), offset=(0.0, 0.0, 0.0)):
    model = Model()
    model.add_node(3, (0.4, -0.2, 1.0))
    model.add_mass(3, m, inertia=inertia, offset=offset)
    system = model.assemble()
    assert system.labels == [f"3:{c}" for c in ("ux", "uy", "uz", "rx", "ry", "rz")]
    assert system.K.nnz == 0
    return system.M.toarray()


def test_point_mass_on_offset_adds_parallel_axis_inertia_and_coupling():
    """Mass m at r: [[m I, −m[r]×], [m[r]×, m(|r|²I − r rᵀ)]], written out component by component."""
    m, (rx, ry, rz) = 2.5, (0.3, -0.2, 0.5)
    M = _single_mass(m, offset=(rx, ry, rz))
    r2 = rx * rx + ry * ry + rz * rz
    expected = m * np.array([
        [1, 0, 0, 0, rz, -ry],
        [0, 1, 0, -rz, 0, rx],
        [0, 0, 1, ry, -rx, 0],
        [0, -rz, ry, r2 - rx * rx, -rx * ry, -rx * rz],
        [rz, 0, -rx, -ry * rx, r2 - ry * ry, -ry * rz],
        [-ry, rx, 0, -rz * rx, -rz * ry, r2 - rz * rz],
    ])
    _rel_close(M, expected, 1e-14)
    # kinetic energy of a unit spin about global z through the node: m (rx² + ry²)
    spin = np.array([0, 0, 0, 0, 0, 1.0])
    assert spin @ M @ spin == pytest.approx(m * (rx**2 + ry**2), rel=1e-14)


def test_point_mass_with_own_inertia():
    """Principal inertias land on the rotational diagonal; a tensor adds as given; offsets add m(|r|²I − rrᵀ)."""
    M = _single_mass(4.0, inertia=(0.1, 0.2, 0.3))
    _rel_close(M, np.diag([4.0, 4.0, 4.0, 0.1, 0.2, 0.3]), 1e-15)
    tensor = np.array([[0.1, 0.01, -0.02], [0.01, 0.2, 0.03], [-0.02, 0.03, 0.3]])
    r = np.array([0.0, 0.0, 0.2])
    M = _single_mass(4.0, inertia=tensor, offset=r)
    _rel_close(M[3:, 3:], tensor + 4.0 * np.diag([0.04, 0.04, 0.0]), 1e-14)
    _rel_close(M[:3, :3], 4.0 * np.eye(3), 1e-15)


# ============================================================== 7. rigid links
def _linked_cantilever(d):
    """Master 0 at x=0, beam 1–2 from x=d to L, 1 slaved to 0; clamped at the far node 2."""
    model = Model()
    model.add_node(0, (0.0, 0.0, 0.0))
    model.add_node(1, (d, 0.0, 0.0))
    model.add_node(2, (1.0, 0.0, 0.0))
    model.add_beam(1, 2, STEEL, SECTION)
    model.add_rigid_link(1, 0)
    model.add_mass(0, 0.3, inertia=(1e-4, 2e-4, 3e-4))
    model.fix(2)
    return model


def test_rigid_link_eliminates_slave_dofs():
    """The slave has no system DOF; asking for one is an UnknownDofError naming it."""
    system = _linked_cantilever(0.2).assemble()
    assert 1 not in set(system.dofs.nodes)
    assert system.labels == [f"0:{c}" for c in ("ux", "uy", "uz", "rx", "ry", "rz")]
    with pytest.raises(UnknownDofError, match="1:ux"):
        system.index("1:ux")


def test_beam_through_rigid_link_equals_beam_on_arm():
    """Beam reached through a rigid link ≡ same beam at the master with a rigid arm (matrices and frequencies)."""
    d = 0.2
    linked = _linked_cantilever(d).assemble()
    arm = Model()
    arm.add_node(0, (0.0, 0.0, 0.0))
    arm.add_node(2, (1.0, 0.0, 0.0))
    arm.add_beam(0, 2, STEEL, SECTION, arms=(d, 0.0))
    arm.add_mass(0, 0.3, inertia=(1e-4, 2e-4, 3e-4))
    arm.fix(2)
    armed = arm.assemble()
    assert linked.labels == armed.labels
    _rel_close(linked.K.toarray(), armed.K.toarray(), 1e-12)
    _rel_close(linked.M.toarray(), armed.M.toarray(), 1e-12)
    np.testing.assert_allclose(_eig(linked), _eig(armed), rtol=1e-10)


def test_mass_on_slave_equals_mass_on_master_with_offset():
    """A mass at a slave node acts at the master as a mass offset by the link vector."""
    def build(on_slave):
        model = Model()
        model.add_node(0, (0, 0, 0))
        model.add_node(1, (1, 0, 0))
        model.add_beam(0, 1, STEEL, BAR)
        model.fix(0)
        if on_slave:
            model.add_node(2, (1.1, 0.2, -0.3))
            model.add_rigid_link(2, 1)
            model.add_mass(2, 1.5, inertia=(0.01, 0.02, 0.03), offset=(0.0, 0.05, 0.0))
        else:
            model.add_mass(1, 1.5, inertia=(0.01, 0.02, 0.03), offset=(0.1, 0.25, -0.3))
        return model.assemble()

    with_link, reference = build(True), build(False)
    assert with_link.labels == reference.labels
    _rel_close(with_link.M.toarray(), reference.M.toarray(), 1e-13)
    _rel_close(with_link.K.toarray(), reference.K.toarray(), 1e-13)


def _three_nodes():
    model = Model()
    for i in range(4):
        model.add_node(i, (float(i), 0.0, 0.0))
    return model


def test_rigid_link_to_itself_is_refused():
    model = _three_nodes()
    with pytest.raises(RigidLinkError, match="node 2 to itself"):
        model.add_rigid_link(2, 2)


def test_rigid_link_slave_twice_is_refused():
    model = _three_nodes()
    model.add_rigid_link(1, 0)
    with pytest.raises(RigidLinkError, match="node 1 is already a slave of node 0"):
        model.add_rigid_link(1, 2)


def test_rigid_link_chain_is_refused():
    """Master that is a slave, and slave that is a master, are both refused."""
    model = _three_nodes()
    model.add_rigid_link(1, 0)
    with pytest.raises(RigidLinkError, match="master node 1 is itself a slave of node 0"):
        model.add_rigid_link(2, 1)
    with pytest.raises(RigidLinkError, match="node 0 is the master"):
        model.add_rigid_link(0, 3)


def test_rigid_link_onto_fixed_node_is_refused():
    """A fixed node cannot become a slave (its DOFs would be both fixed and eliminated)."""
    model = _three_nodes()
    model.fix(3, "ux rz")
    with pytest.raises(RigidLinkError, match=r"slave node 3 has fixed DOFs \['rz', 'ux'\]"):
        model.add_rigid_link(3, 2)


def test_supports_on_a_master_hold_its_slaves():
    """Fixing a master, before or after linking, constrains the slave through the link."""
    for fix_first in (True, False):
        model = _three_nodes()
        steel = Material(E=210e9, rho=7850.0)
        section = Section.rectangle(0.02, 0.01)
        model.add_beam(1, 2, steel, section)
        model.add_beam(2, 3, steel, section)
        if fix_first:
            model.fix(0, "ux")
        model.add_rigid_link(1, 0)
        if not fix_first:
            model.fix(0, "ux")
        system = model.assemble()
        assert (0, "ux") not in system.dofs and (1, "ux") not in system.dofs


def test_fixing_a_slave_is_refused():
    model = _three_nodes()
    model.add_rigid_link(1, 0)
    with pytest.raises(RigidLinkError, match="node 1 is a slave of node 0"):
        model.fix(1)


def test_rigid_link_unknown_nodes():
    model = _three_nodes()
    with pytest.raises(UnknownNodeError, match="node 17"):
        model.add_rigid_link(17, 0)
    with pytest.raises(UnknownNodeError, match="node 18"):
        model.add_rigid_link(0, 18)


# ========================================================= 8. validation errors
def _two_nodes(x2=(1.0, 0.0, 0.0)):
    model = Model()
    model.add_node(0, (0.0, 0.0, 0.0))
    model.add_node(1, x2)
    return model


def test_add_beam_unknown_node():
    model = _two_nodes()
    with pytest.raises(UnknownNodeError, match="node 99"):
        model.add_beam(0, 99, STEEL, BAR)
    with pytest.raises(UnknownNodeError, match="node 98"):
        model.add_spring(98, [1.0] * 6)
    with pytest.raises(UnknownNodeError, match="node 97"):
        model.add_mass(97, 1.0)
    with pytest.raises(UnknownNodeError, match="node 96"):
        model.fix(96)


def test_zero_length_elements():
    model = _two_nodes(x2=(0.0, 0.0, 0.0))
    with pytest.raises(GeometryError, match="nodes 0 and 1 has zero length"):
        model.add_beam(0, 1, STEEL, BAR)
    with pytest.raises(GeometryError, match="nodes 0 and 1 has zero length"):
        model.add_rod(0, 1, STEEL, 1e-4)
    with pytest.raises(GeometryError, match="node 0 to itself"):
        model.add_beam(0, 0, STEEL, BAR)
    assert model.elements == {}


def test_duplicate_node_id():
    model = _two_nodes()
    with pytest.raises(ModelError, match="node 1 already exists"):
        model.add_node(1, (5.0, 5.0, 5.0))
    np.testing.assert_array_equal(model.coords(1), [1.0, 0.0, 0.0])


@pytest.mark.parametrize("node", [-1, 1.5, "3", True])
def test_bad_node_ids(node):
    with pytest.raises(ModelError, match=re.escape(repr(node))):
        Model().add_node(node, (0, 0, 0))


@pytest.mark.parametrize(
    "make, key, value",
    [
        (lambda: Material(E=-1.0, rho=7850.0), "E", -1.0),
        (lambda: Material(E=0.0, rho=7850.0), "E", 0.0),
        (lambda: Material(E=210e9, rho=0.0), "rho", 0.0),
        (lambda: Material(E=210e9, rho=-5.0), "rho", -5.0),
        (lambda: Material(E=210e9, rho=7850.0, G=-3.0), "G", -3.0),
        (lambda: Section(A=0.0, Iy=1e-9, Iz=1e-9, J=1e-9), "A", 0.0),
        (lambda: Section(A=1e-4, Iy=-1e-9, Iz=1e-9, J=1e-9), "Iy", -1e-9),
        (lambda: Section(A=1e-4, Iy=1e-9, Iz=0.0, J=1e-9), "Iz", 0.0),
        (lambda: Section(A=1e-4, Iy=1e-9, Iz=1e-9, J=-2e-9), "J", -2e-9),
        (lambda: Section(A=1e-4, Iy=1e-9, Iz=1e-9, J=1e-9, Ip=0.0), "Ip", 0.0),
        (lambda: Material(E=float("nan"), rho=7850.0), "E", float("nan")),
    ],
)
def test_non_positive_properties(make, key, value):
    with pytest.raises(PropertyError, match=rf"\b{key} must be positive.*{re.escape(repr(value))}"):
        make()


def test_bad_rod_and_section_helpers():
    model = _two_nodes()
    with pytest.raises(PropertyError, match=r"area A must be positive, got -0\.001"):
        model.add_rod(0, 1, STEEL, -1e-3)
    with pytest.raises(PropertyError, match="inner diameter 0.05"):
        Section.round_tube(0.04, 0.05)
    with pytest.raises(PropertyError, match="width"):
        Section.rectangle(0.0, 0.01)
    with pytest.raises(PropertyError, match="node 1: mass must be positive, got -2.0"):
        model.add_mass(1, -2.0)
    with pytest.raises(PropertyError, match="stiffness must be positive semi-definite"):
        model.add_spring(1, [1.0, -1.0, 0, 0, 0, 0])
    with pytest.raises(PropertyError, match="'uw'"):
        model.add_spring(1, {"ux": 1.0, "uw": 2.0})


@pytest.mark.parametrize("arms", [(0.6, 0.6), (1.0, 0.0), (0.0, 1.5)])
def test_arms_longer_than_member(arms):
    model = _two_nodes()
    with pytest.raises(GeometryError, match=re.escape(f"arms {tuple(float(a) for a in arms)}")):
        model.add_beam(0, 1, STEEL, BAR, arms=arms)


def test_negative_arm_length():
    model = _two_nodes()
    with pytest.raises(PropertyError, match=re.escape("(-0.1, 0.0)")):
        model.add_beam(0, 1, STEEL, BAR, arms=(-0.1, 0.0))


@pytest.mark.parametrize(
    "x2, reference",
    [((1.0, 0.0, 0.0), (2.0, 0.0, 0.0)), ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)), ((0.0, 0.0, 2.0), (0.0, 0.0, 1.0)),
     ((1.0, 1.0, 1.0), (3.0, 3.0, 3.0))],
)
def test_reference_parallel_to_member(x2, reference):
    model = _two_nodes(x2)
    with pytest.raises(GeometryError, match=re.escape(str([float(v) for v in reference])) + ".*parallel"):
        model.add_beam(0, 1, STEEL, BAR, reference=reference)


def test_unconnected_node_at_assemble():
    model = _two_nodes()
    model.add_node(7, (3.0, 0.0, 0.0))
    model.add_beam(0, 1, STEEL, BAR)
    with pytest.raises(UnconnectedNodeError, match=r"\[7\]"):
        model.assemble()
    model.fix(7)  # a fully fixed node has no DOF and is harmless
    assert model.assemble().n_dof == 12


def test_partially_fixed_unconnected_node_is_refused():
    model = _two_nodes()
    model.add_node(7, (3.0, 0.0, 0.0))
    model.add_beam(0, 1, STEEL, BAR)
    model.fix(7, "ux")
    with pytest.raises(UnconnectedNodeError, match=r"\[7\]"):
        model.assemble()


def test_slave_touched_only_by_link_is_connected():
    model = _two_nodes()
    model.add_node(2, (1.0, 0.1, 0.0))
    model.add_beam(0, 1, STEEL, BAR)
    model.add_rigid_link(2, 1)
    assert model.assemble().n_dof == 12


def test_unknown_and_malformed_dof_labels():
    system = cantilever(n_elements=4).assemble()
    assert system.index("4:rz") == system.n_dof - 1
    assert system.index((1, "ux")) == 0
    with pytest.raises(UnknownDofError, match="'99:ux'.*node 99"):
        system.index("99:ux")
    with pytest.raises(UnknownDofError, match="'0:ux'"):
        system.index("0:ux")  # clamped node
    with pytest.raises(UnknownDofError, match="'81-ux'"):
        system.index("81-ux")
    with pytest.raises(UnknownDofError, match="'uw'"):
        system.index("81:uw")
    with pytest.raises(UnknownDofError, match="'x1'"):
        system.index("x1:ux")
    with pytest.raises(UnknownDofError, match="'99:uy'"):
        system.indices(["1:ux", "99:uy"])


def test_unknown_support_component_and_element_ids():
    model = cantilever(n_elements=3)
    with pytest.raises(ModelError, match="'uq'"):
        model.fix(3, "ux uq")
    with pytest.raises(ModelError, match="42"):
        model.assemble(removed=[42])
    with pytest.raises(ModelError, match="43"):
        model.assemble(stiffness_factors={43: 0.5})
    with pytest.raises(ModelError, match="44"):
        model.assemble(mass_factors={44: 0.5})
    with pytest.raises(ModelError, match="45"):
        model.element_matrices(45)
    with pytest.raises(ModelError, match="'nope'"):
        model.element_id("nope")


def test_duplicate_element_name():
    model = _two_nodes()
    model.add_beam(0, 1, STEEL, BAR, name="b")
    with pytest.raises(ModelError, match="'b'.*element 0"):
        model.add_rod(0, 1, STEEL, 1e-4, name="b")


# ============================================================ 9. tags and groups
def test_groups_return_tagged_element_ids():
    model = _frame()
    ids = {name: model.element_id(name) for name in
           ("col_a", "col_b", "deck_x", "deck_y", "slope", "arm", "brace_1", "brace_2", "ground_5", "link_14",
            "m4", "m7")}
    assert sorted(model.group("columns")) == sorted([ids["col_a"], ids["col_b"]])
    assert sorted(model.group("deck")) == sorted([ids["deck_x"], ids["deck_y"], ids["slope"]])
    assert model.group("inclined") == [ids["slope"]]
    assert sorted(model.group("bracing")) == sorted([ids["brace_1"], ids["brace_2"]])
    assert sorted(model.group("springs")) == sorted([ids["ground_5"], ids["link_14"]])
    assert sorted(model.group("masses")) == sorted([ids["m4"], ids["m7"]])
    with pytest.raises(ModelError, match="'roof'"):
        model.group("roof")


def test_assemble_removed_equals_model_built_without():
    """``removed=`` gives exactly the assembly of the model without those elements."""
    model = _frame()
    gone = ["brace_1", "link_14", "m4"]
    system = model.assemble(removed=[model.element_id(n) for n in gone])
    reference = _frame(omit=gone).assemble()
    assert system.labels == reference.labels
    _rel_close(system.K.toarray(), reference.K.toarray(), 1e-12)
    _rel_close(system.M.toarray(), reference.M.toarray(), 1e-12)


def test_assemble_factors_equal_scaled_properties():
    """``stiffness_factors`` / ``mass_factors`` equal scaling E,G / rho (or k, m) of those elements."""
    model = _frame()
    k_scale = {"deck_y": 0.6, "brace_2": 0.3, "ground_5": 2.0, "arm": 0.9}
    m_scale = {"slope": 1.7, "m7": 0.5, "deck_x": 1.2}
    system = model.assemble(
        stiffness_factors={model.element_id(n): f for n, f in k_scale.items()},
        mass_factors={model.element_id(n): f for n, f in m_scale.items()},
    )
    reference = _frame(k_scale=k_scale, m_scale=m_scale).assemble()
    _rel_close(system.K.toarray(), reference.K.toarray(), 1e-12)
    _rel_close(system.M.toarray(), reference.M.toarray(), 1e-12)
    # and they really change something
    assert np.abs(system.K.toarray() - model.assemble().K.toarray()).max() > 1e-3 * np.abs(system.K.toarray()).max()


def test_removing_a_group():
    """Removing every element of a group equals the model built without them; groups via cantilever tags."""
    model = _frame()
    system = model.assemble(removed=model.group("bracing"))
    reference = _frame(omit=["brace_1", "brace_2"]).assemble()
    _rel_close(system.K.toarray(), reference.K.toarray(), 1e-12)
    assert cantilever(n_elements=5).group("beam") == [0, 1, 2, 3, 4]


# ================================================ 10. element matrices sum to K, M
@pytest.mark.parametrize("build", [_frame, lambda: _linked_cantilever(0.15), lambda: cantilever(n_elements=6)],
                         ids=["frame", "linked", "cantilever"])
def test_element_matrices_scatter_to_assembled_matrices(build):
    """Σ_e scatter(element_matrices(e)) reproduces the assembled K and M (1e-10 relative)."""
    model = build()
    system = model.assemble()
    n = system.n_dof
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for eid in model.elements:
        block = model.element_matrices(eid)
        assert block.K.shape == block.M.shape == (len(block.dofs),) * 2
        np.testing.assert_allclose(block.K, block.K.T, atol=1e-9 * max(np.abs(block.K).max(), 1e-300))
        K[np.ix_(block.dofs, block.dofs)] += block.K
        M[np.ix_(block.dofs, block.dofs)] += block.M
    _rel_close(K, system.K.toarray(), 1e-10)
    _rel_close(M, system.M.toarray(), 1e-10)


def test_element_matrices_dofs_of_a_beam_element():
    """A cantilever's root element touches only the six free DOFs of node 1; a tip element twelve."""
    model = cantilever(n_elements=4)
    system = model.assemble()
    root = model.element_matrices(0)
    np.testing.assert_array_equal(root.dofs, system.indices([f"1:{c}" for c in ("ux", "uy", "uz", "rx", "ry", "rz")]))
    # root element alone: axial stiffness EA/h at node 1
    h = 0.25
    assert root.K[0, 0] == pytest.approx(STEEL.E * BAR.A / h, rel=1e-12)
    assert len(model.element_matrices(3).dofs) == 12
