"""Real normal modes (dense and sparse), MAC and mode pairing.

Every number compared here comes from an independent reference: Euler–Bernoulli closed
forms, rigid-body kinematics written out by hand, the other eigen-solver path, or a
hand-written MAC / brute-force assignment.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

import frfdd as fd
from frfdd.fe import Model, Section
from frfdd.structures import beams

# --------------------------------------------------------------------------- references
E, RHO = 210e9, 7850.0
WIDTH, HEIGHT = 0.02, 0.01  # the default bar: width along local y (= global Z), height along local z
AREA = WIDTH * HEIGHT
I_Y = WIDTH * HEIGHT**3 / 12.0  # governs global-uy bending of a beam along X
I_Z = HEIGHT * WIDTH**3 / 12.0  # governs global-uz bending
LENGTH = 1.0

#: βL of a clamped–free beam (roots of cos βL cosh βL = −1).
BETA_L_CANTILEVER = np.array([1.87510406871196, 4.69409113297418, 7.85475743823761, 10.9955407348755])
#: βL of a free–free beam (roots of cos βL cosh βL = 1).
BETA_L_FREE = np.array([4.73004074486270, 7.85320462409584, 10.9956078380017])


def bending_hz(beta_l, inertia, length=LENGTH):
    """Euler–Bernoulli natural frequency f = (βL)²/(2πL²)·sqrt(EI/ρA), Hz."""
    return np.asarray(beta_l) ** 2 / (2.0 * np.pi * length**2) * np.sqrt(E * inertia / (RHO * AREA))


def rigid_body_vectors(system):
    """The six rigid-body motions of nodes on the x axis, written from u = t + θ × r (r = (x, 0, 0))."""
    R = np.zeros((system.n_dof, 6))
    for row, (node, comp) in enumerate(system.dofs):
        x = node * LENGTH / 20.0  # uniform_beam default: 20 elements, nodes 0..20 along x
        if comp == "ux":
            R[row, 0] = 1.0
        elif comp == "uy":
            R[row, 1] = 1.0
            R[row, 5] = x  # θz × r
        elif comp == "uz":
            R[row, 2] = 1.0
            R[row, 4] = -x  # θy × r
        else:
            R[row, {"rx": 3, "ry": 4, "rz": 5}[comp]] = 1.0
    return R


def mac_by_hand(a, b):
    """MAC of two vectors, straight from the definition."""
    a = np.asarray(a)
    b = np.asarray(b)
    return abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real)


def spaced_frame(fixed=True, nx=6, ny=5, nz=12, dx=0.5, dy=0.4, dz=0.3):
    """A 3-D steel frame of nx·ny columns of nz nodes, unequal bays (no repeated frequencies).

    1980 DOFs clamped at the base (2160 free).  Members are 0.3–0.5 m long, which keeps
    λ_max/λ_1 near 1e7 so that a dense solver can resolve the low modes to ~1e-11.
    """
    model = Model("spaced frame")
    col = Section.rectangle(0.04, 0.03)
    tube = Section.round_tube(0.03, 0.024)

    def nid(i, j, k):
        return (k * ny + j) * nx + i

    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                model.add_node(nid(i, j, k), (i * dx, j * dy, k * dz))
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                if i + 1 < nx and k > 0:
                    model.add_beam(nid(i, j, k), nid(i + 1, j, k), beams.STEEL, tube)
                if j + 1 < ny and k > 0:
                    model.add_beam(nid(i, j, k), nid(i, j + 1, k), beams.STEEL, tube)
                if k + 1 < nz:
                    model.add_beam(nid(i, j, k), nid(i, j, k + 1), beams.STEEL, col)
    if fixed:
        for j in range(ny):
            for i in range(nx):
                model.fix(nid(i, j, 0))
    return model.assemble()


@pytest.fixture(scope="module")
def big_frame():
    system = spaced_frame()
    assert 1500 < system.n_dof <= 2100
    return system


@pytest.fixture(scope="module")
def big_frame_dense(big_frame):
    """The 20 lowest modes of the big frame by the dense solver (computed once: a few seconds)."""
    return fd.modes(big_frame, n=20, method="dense")


# --------------------------------------------------------------------------- dense modes
class TestDenseModes:
    def test_mass_and_stiffness_orthonormality(self, cantilever):
        m = fd.modes(cantilever, method="dense")
        assert m.method == "dense"
        assert m.shapes.shape == (cantilever.n_dof, cantilever.n_dof)
        M, K = cantilever.M.toarray(), cantilever.K.toarray()
        gen_mass = m.shapes.T @ M @ m.shapes
        gen_stiff = m.shapes.T @ K @ m.shapes
        np.testing.assert_allclose(gen_mass, np.eye(m.n_modes), rtol=0, atol=1e-10)
        # ΦᵀKΦ = diag ω² to 1e-10 of the largest ω² (the scale a dense solver's error is bounded by) …
        np.testing.assert_allclose(gen_stiff, np.diag(m.omega2), rtol=0, atol=1e-10 * m.omega2.max())
        # … and, tighter, each entry against sqrt(ω_i² ω_j²): measured 8e-10 (mode 1, λ_max/λ_1 ≈ 2e8)
        w = np.sqrt(m.omega2)
        assert np.abs((gen_stiff - np.diag(m.omega2)) / np.outer(w, w)).max() < 1e-8

    def test_eigenvalues_equal_rayleigh_quotients(self, cantilever):
        m = fd.modes(cantilever, n=4, method="dense")
        K = cantilever.K.toarray().astype(np.longdouble)
        M = cantilever.M.toarray().astype(np.longdouble)
        phi = m.shapes[:, :4].astype(np.longdouble)
        rayleigh = np.einsum("ij,ij->j", phi, K @ phi) / np.einsum("ij,ij->j", phi, M @ phi)
        np.testing.assert_allclose(m.omega2[:4], rayleigh.astype(float), rtol=1e-10)

    def test_sorted_positive_and_no_rigid_body_modes_when_clamped(self, cantilever):
        m = fd.modes(cantilever)
        assert np.all(np.diff(m.omega2) >= 0)
        assert m.n_rigid == 0 and not m.rigid.any()
        assert m.omega2[0] > 0
        np.testing.assert_allclose(m.freqs, np.sqrt(m.omega2) / (2 * np.pi), rtol=1e-14)

    def test_cantilever_bending_frequencies_match_euler_bernoulli(self, cantilever):
        m = fd.modes(cantilever, n=7)
        reference = np.sort(np.r_[bending_hz(BETA_L_CANTILEVER, I_Y), bending_hz(BETA_L_CANTILEVER[:3], I_Z)])
        # 20 cubic elements: discretisation error ≪ 1e-4 on the first seven bending modes
        np.testing.assert_allclose(m.freqs, reference, rtol=1e-4)
        # the first mode is global-uy bending (I_y): no uz motion at all
        uz_rows = [i for i, (_, c) in enumerate(cantilever.dofs) if c == "uz"]
        uy_rows = [i for i, (_, c) in enumerate(cantilever.dofs) if c == "uy"]
        assert np.abs(m.shapes[uz_rows, 0]).max() < 1e-10 * np.abs(m.shapes[uy_rows, 0]).max()

    def test_sign_convention_largest_entry_positive(self, cantilever):
        m = fd.modes(cantilever, n=10)
        peak = np.argmax(np.abs(m.shapes), axis=0)
        assert np.all(m.shapes[peak, np.arange(m.n_modes)] > 0)

    def test_free_free_has_exactly_six_rigid_body_modes(self, free_free):
        m = fd.modes(free_free, method="dense")
        assert m.n_rigid == 6
        assert m.rigid[:6].all() and not m.rigid[6:].any()
        assert np.all(m.omega2[:6] == 0.0) and np.all(m.freqs[:6] == 0.0)
        # the first elastic mode: free–free uy bending, βL = 4.7300
        np.testing.assert_allclose(m.freqs[6], bending_hz(BETA_L_FREE[0], I_Y), rtol=1e-4)
        # rigid shapes are mass-normalised and span exactly the six rigid-body motions
        M = free_free.M.toarray()
        phi_r = m.shapes[:, :6]
        np.testing.assert_allclose(phi_r.T @ M @ phi_r, np.eye(6), atol=1e-10)
        R = rigid_body_vectors(free_free)
        assert np.abs(free_free.K @ R).max() < 1e-6 * np.abs(free_free.K).max()  # sanity of R
        residue = R - phi_r @ (phi_r.T @ M @ R)
        assert np.linalg.norm(residue) < 1e-8 * np.linalg.norm(R)

    def test_fmax_selects_modes_up_to_the_frequency(self, cantilever):
        full = fd.modes(cantilever)
        fmax = 0.5 * (full.freqs[5] + full.freqs[6])  # between the 6th and 7th modes
        sel = fd.modes(cantilever, fmax=fmax)
        assert sel.n_modes == 6
        assert np.all(sel.freqs <= fmax)
        # subset (LAPACK gvx) against full (gvd) solve: the dense eigenvalues of this pencil
        # (λ_max/λ_1 ≈ 2e8) carry an error ~eps·λ_max; measured 5e-9 (fmax) and 1.0e-8 (n=4)
        # on mode 1, see test_eigenvalues_equal_rayleigh_quotients.
        np.testing.assert_allclose(sel.freqs, full.freqs[:6], rtol=1e-7)
        # with n as well: at most n of them
        both = fd.modes(cantilever, n=4, fmax=fmax)
        np.testing.assert_allclose(both.freqs, full.freqs[:4], rtol=1e-7)
        both = fd.modes(cantilever, n=10, fmax=fmax)
        assert both.n_modes == 6
        # a band below the first mode holds nothing
        assert fd.modes(cantilever, fmax=0.5 * full.freqs[0]).n_modes == 0

    def test_fmax_keeps_rigid_body_modes(self, free_free):
        sel = fd.modes(free_free, fmax=100.0)
        reference = bending_hz(BETA_L_FREE[0], np.array([I_Y, I_Z]))  # 53.2 and 106.3 Hz
        assert sel.n_rigid == 6
        assert sel.n_modes == 7  # six rigid + first uy bending (the uz one is at 106 Hz)
        np.testing.assert_allclose(sel.freqs[6], reference[0], rtol=1e-4)

    def test_n_larger_than_n_dof_returns_all_modes(self):
        system = fd.System(M=np.diag([1.0, 2.0, 3.0]),
                           K=[[300.0, -100.0, 0.0], [-100.0, 300.0, -200.0], [0.0, -200.0, 200.0]],
                           dofs=["1:ux", "2:ux", "3:ux"])
        m = fd.modes(system, n=10)
        assert m.n_modes == 3 and m.shapes.shape == (3, 3)
        reference = scipy.linalg.eigvalsh(system.K.toarray(), system.M.toarray())
        np.testing.assert_allclose(m.omega2, reference, rtol=1e-12)

    def test_n_larger_than_n_dof_sparse_returns_all_modes(self):
        system = fd.System(M=np.diag([1.0, 2.0, 3.0, 1.0]),
                           K=[[300.0, -100.0, 0.0, 0.0], [-100.0, 300.0, -200.0, 0.0],
                              [0.0, -200.0, 400.0, -200.0], [0.0, 0.0, -200.0, 200.0]],
                           dofs=["1:ux", "2:ux", "3:ux", "4:ux"])
        assert fd.modes(system, n=10).n_modes == 4  # auto → dense: all four
        assert fd.modes(system, n=10, method="sparse").n_modes == 4

    def test_two_dof_closed_form(self):
        # unit masses, 100 N/m to ground and between: ω² = 150 ∓ 50√5
        system = fd.System(M=np.eye(2), K=[[200.0, -100.0], [-100.0, 100.0]], dofs=["1:ux", "2:ux"])
        m = fd.modes(system)
        np.testing.assert_allclose(m.omega2, [150 - 50 * np.sqrt(5), 150 + 50 * np.sqrt(5)], rtol=1e-13)
        # φ ∝ (1, (200 − ω²)/100), mass-normalised
        for r in range(2):
            v = np.array([1.0, (200.0 - m.omega2[r]) / 100.0])
            v /= np.linalg.norm(v)
            assert abs(abs(v @ m.shapes[:, r]) - 1.0) < 1e-12

    def test_bad_arguments(self, cantilever):
        with pytest.raises(ValueError, match="method"):
            fd.modes(cantilever, method="lanczos")
        with pytest.raises(ValueError, match="n must be a positive integer"):
            fd.modes(cantilever, n=0)
        with pytest.raises(ValueError, match="fmax"):
            fd.modes(cantilever, fmax=-1.0)


# --------------------------------------------------------------------------- sparse modes
class TestSparseModes:
    def test_auto_chooses_sparse_and_agrees_with_dense(self, big_frame, big_frame_dense):
        sparse = fd.modes(big_frame, n=20)
        assert sparse.method == "sparse"
        assert big_frame_dense.method == "dense"
        assert sparse.n_modes == 20 and sparse.shapes.shape == (big_frame.n_dof, 20)
        assert sparse.n_rigid == 0 and big_frame_dense.n_rigid == 0
        np.testing.assert_allclose(sparse.freqs, big_frame_dense.freqs, rtol=1e-8)
        # mass-normalised too
        gen = sparse.shapes.T @ (big_frame.M @ sparse.shapes)
        np.testing.assert_allclose(gen, np.eye(20), atol=1e-9)
        pairing = fd.pair_modes(sparse.shapes, big_frame_dense.shapes, threshold=0.9)
        assert pairing.pairs == [(i, i) for i in range(20)]
        assert pairing.mac.min() > 0.999999

    def test_sparse_fmax_on_large_model(self, big_frame, big_frame_dense):
        f = big_frame_dense.freqs
        fmax = 0.5 * (f[9] + f[10])
        sel = fd.modes(big_frame, fmax=fmax)
        assert sel.method == "sparse"
        np.testing.assert_allclose(sel.freqs, f[:10], rtol=1e-8)

    def test_sparse_on_free_free_finds_rigid_body_modes(self):
        system = beams.free_free(n_elements=40).assemble()
        sparse = fd.modes(system, n=20, method="sparse")
        dense = fd.modes(system, method="dense")
        assert sparse.method == "sparse"
        assert sparse.n_rigid == 6 and np.all(sparse.freqs[:6] == 0.0)
        np.testing.assert_allclose(sparse.freqs[6:], dense.freqs[6:20], rtol=1e-8)
        # elastic shapes: MAC of paired shapes
        for r in range(6, 20):
            assert mac_by_hand(sparse.shapes[:, r], dense.shapes[:, r]) > 0.999999
        # rigid shapes: span the same 6-dimensional subspace (they are defined up to a rotation)
        M = system.M.toarray()
        a, b = sparse.shapes[:, :6], dense.shapes[:, :6]
        np.testing.assert_allclose(np.linalg.svd(a.T @ M @ b, compute_uv=False), np.ones(6), atol=1e-8)

    def test_refined_cantilever_has_no_rigid_body_modes(self):
        system = beams.cantilever(n_elements=334).assemble()
        m = fd.modes(system, n=4, method="sparse")
        assert m.n_rigid == 0
        np.testing.assert_allclose(m.freqs[:2], [bending_hz(BETA_L_CANTILEVER[0], I_Y),
                                                 bending_hz(BETA_L_CANTILEVER[0], I_Z)], rtol=1e-5)


# --------------------------------------------------------------------------- MAC
class TestMac:
    def test_identity_on_orthonormal_sets(self):
        rng = np.random.default_rng(11)
        q, _ = np.linalg.qr(rng.standard_normal((12, 7)))
        np.testing.assert_allclose(fd.mac(q, q), np.eye(7), atol=1e-12)
        # an orthonormal complex set (unitary columns)
        u, _ = np.linalg.qr(rng.standard_normal((9, 5)) + 1j * rng.standard_normal((9, 5)))
        np.testing.assert_allclose(fd.mac(u, u), np.eye(5), atol=1e-12)

    def test_matches_definition_and_shape(self):
        rng = np.random.default_rng(12)
        a = rng.standard_normal((8, 3))
        b = rng.standard_normal((8, 4))
        out = fd.mac(a, b)
        assert out.shape == (3, 4)
        ref = np.array([[mac_by_hand(a[:, i], b[:, j]) for j in range(4)] for i in range(3)])
        np.testing.assert_allclose(out, ref, rtol=1e-12)
        assert np.all((out >= 0) & (out <= 1))
        # 1-D arrays count as one column
        assert fd.mac(a[:, 0], b[:, 1]).shape == (1, 1)
        np.testing.assert_allclose(fd.mac(a[:, 0], b[:, 1])[0, 0], ref[0, 1], rtol=1e-12)

    @settings(max_examples=40, deadline=None, derandomize=True)
    @given(scale_a=st.floats(1e-6, 1e6), scale_b=st.floats(-1e6, -1e-6), phase=st.floats(0.0, 2 * np.pi))
    def test_scale_invariance(self, scale_a, scale_b, phase):
        rng = np.random.default_rng(13)
        a = rng.standard_normal((6, 3))
        b = rng.standard_normal((6, 2))
        ref = fd.mac(a, b)
        np.testing.assert_allclose(fd.mac(scale_a * a, scale_b * b), ref, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(fd.mac(np.exp(1j * phase) * a, b), ref, rtol=1e-10, atol=1e-14)

    def test_complex_shapes(self):
        a = np.array([1.0, 1j])
        b = np.array([1.0, 1.0])
        # aᴴb = 1 − i, |aᴴb|² = 2, norms 2·2 → 0.5 (a plain transpose would give |1 + i|²/4 = 0.5 too,
        # so also check a case where conjugation matters)
        np.testing.assert_allclose(fd.mac(a, b)[0, 0], 0.5, rtol=1e-14)
        c = np.array([1.0, 1j])
        np.testing.assert_allclose(fd.mac(a, c)[0, 0], 1.0, rtol=1e-14)  # aᵀc = 0 but aᴴc = 2
        rng = np.random.default_rng(14)
        z = rng.standard_normal((7, 3)) + 1j * rng.standard_normal((7, 3))
        w = rng.standard_normal((7, 2)) + 1j * rng.standard_normal((7, 2))
        ref = np.array([[mac_by_hand(z[:, i], w[:, j]) for j in range(2)] for i in range(3)])
        np.testing.assert_allclose(fd.mac(z, w), ref, rtol=1e-12)
        # a complex mode and its real part rotated by a phase
        np.testing.assert_allclose(fd.mac(z[:, 0] * np.exp(0.7j), z[:, 0])[0, 0], 1.0, rtol=1e-12)

    def test_zero_vector_gives_zero(self):
        out = fd.mac(np.zeros(4), np.ones(4))
        assert out[0, 0] == 0.0

    def test_row_mismatch_raises(self):
        with pytest.raises(ValueError, match="5 and 6 rows"):
            fd.mac(np.ones((5, 2)), np.ones((6, 2)))


# --------------------------------------------------------------------------- mode pairing
class TestPairModes:
    # A greedy trap: the largest MAC (a1, b2) = 0.895 is *not* in the optimal assignment.
    A = np.array([[0.0, 2.0, 1.0], [-1.0, 2.0, -3.0], [-3.0, 3.0, 2.0]])
    B = np.array([[-1.0, 3.0, 1.0], [-2.0, 3.0, 3.0], [2.0, 1.0, 3.0]])

    @staticmethod
    def brute_force(a, b):
        n_a, n_b = a.shape[1], b.shape[1]
        mac = np.array([[mac_by_hand(a[:, i], b[:, j]) for j in range(n_b)] for i in range(n_a)])
        best = max(itertools.permutations(range(n_b), n_a), key=lambda p: sum(mac[i, p[i]] for i in range(n_a)))
        return [(i, best[i]) for i in range(n_a)], mac

    def test_optimal_not_greedy(self):
        pairs, mac = self.brute_force(self.A, self.B)
        assert pairs == [(0, 2), (1, 1), (2, 0)]
        greedy_first = np.unravel_index(np.argmax(mac), mac.shape)
        assert tuple(int(v) for v in greedy_first) == (1, 2)  # greedy would take this pair first
        p = fd.pair_modes(self.A, self.B, threshold=0.5)
        assert p.pairs == pairs
        np.testing.assert_allclose(p.mac, [mac[i, j] for i, j in pairs], rtol=1e-12)
        assert p.unpaired_a == [] and p.unpaired_b == []
        np.testing.assert_allclose(p.mac_matrix, mac, rtol=1e-12)

    def test_permuted_perturbed_modes_are_recovered(self):
        rng = np.random.default_rng(21)
        system = beams.cantilever().assemble()
        m = fd.modes(system, n=10)
        perm = rng.permutation(10)
        perturbed = m.shapes[:, perm] * rng.uniform(0.5, 2.0, 10) * rng.choice([-1.0, 1.0], 10)
        perturbed = perturbed + 0.02 * rng.standard_normal(perturbed.shape) * np.abs(perturbed).max(axis=0)
        p = fd.pair_modes(m.shapes, perturbed, threshold=0.8)
        expected = sorted((int(perm[j]), j) for j in range(10))
        assert p.pairs == expected
        # brute force on a 6-mode subset confirms the assignment is the optimal one
        sub = [i for i, _ in expected[:6]]
        cols = [j for _, j in expected[:6]]
        ref_pairs, _ = self.brute_force(m.shapes[:, sub], perturbed[:, cols])
        assert ref_pairs == [(k, k) for k in range(6)]
        assert p.mac.min() > 0.8
        assert p.unpaired_a == [] and p.unpaired_b == []

    def test_threshold_drops_pairs_and_lists_unpaired(self):
        rng = np.random.default_rng(22)
        q, _ = np.linalg.qr(rng.standard_normal((10, 6)))
        a = q[:, :4]  # four "analytical" modes
        # b: modes 2, 0, 3 (slightly perturbed) and an unrelated vector orthogonal to all of a
        b = np.column_stack([q[:, 2], q[:, 0], q[:, 3], q[:, 5]]) + 0.01 * rng.standard_normal((10, 4))
        p = fd.pair_modes(a, b, threshold=0.9)
        assert p.pairs == [(0, 1), (2, 0), (3, 2)]
        assert p.unpaired_a == [1]
        assert p.unpaired_b == [3]
        assert p.threshold == 0.9
        assert len(p.mac) == 3 and np.all(p.mac >= 0.9)
        assert p.table() == [{"a": i, "b": j, "mac": float(v)} for (i, j), v in zip(p.pairs, p.mac)]
        # threshold 0: every mode of the smaller set is paired
        p0 = fd.pair_modes(a, b, threshold=0.0)
        assert len(p0.pairs) == 4 and p0.unpaired_a == [] and p0.unpaired_b == []
        # rectangular: four modes against two
        p2 = fd.pair_modes(a, b[:, [2, 0]], threshold=0.9)
        assert p2.pairs == [(2, 1), (3, 0)] and p2.unpaired_a == [0, 1] and p2.unpaired_b == []
        assert p2.mac_matrix.shape == (4, 2)
        # threshold above 1: nothing survives
        p1 = fd.pair_modes(a, b, threshold=1.01)
        assert p1.pairs == [] and p1.unpaired_a == [0, 1, 2, 3] and p1.unpaired_b == [0, 1, 2, 3]
