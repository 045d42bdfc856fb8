"""FRF synthesis: modal superposition against the direct solve, closed forms, residuals, errors.

References are closed forms (single- and two-DOF systems, static cantilever compliance) or
the other numerical path (``method="direct"`` against ``method="modal"``).
"""

from __future__ import annotations

import numpy as np
import pytest

import frfdd as fd
from frfdd.errors import (
    DampingError,
    FrequencyGridError,
    MatrixError,
    RigidBodyError,
    UnknownDofError,
)

TWO_PI = 2.0 * np.pi
E, RHO = 210e9, 7850.0
I_Y = 0.02 * 0.01**3 / 12.0  # global-uy bending of the default bar along X
I_Z = 0.01 * 0.02**3 / 12.0  # global-uz bending

#: Square DOF set on the cantilever: bending both ways, a rotation, axial, torsion.
DOF_SET = ["20:uy", "20:uz", "10:uy", "15:rz", "20:ux", "20:rx", "7:uz"]


@pytest.fixture(scope="module")
def cantilever_modes(cantilever):
    return fd.modes(cantilever)


@pytest.fixture(scope="module")
def grid(cantilever_modes):
    """2–1000 Hz, lines closer than 2 % to a natural frequency removed (326 lines)."""
    f = np.linspace(2.0, 1000.0, 400)
    keep = np.min(np.abs(f[:, None] / cantilever_modes.freqs[None, :] - 1.0), axis=1) > 0.02
    return f[keep]


def square_error(h_test: fd.FRF, h_ref: fd.FRF) -> float:
    """max over pairs and lines of |ΔH_pq| / sqrt(max|H_pp| · max|H_qq|) (outputs = inputs).

    For a driving point this is max|ΔH| / max|H_ref|; a transfer FRF is measured against the
    geometric mean of its two driving points, its natural scale (an axial–bending cross term
    is seven orders below either and is only resolved relative to them).
    """
    assert h_test.outputs == h_test.inputs == h_ref.outputs == h_ref.inputs
    delta = np.abs(h_test.data - h_ref.data).max(axis=0)
    driving = np.abs(np.einsum("fii->fi", h_ref.data)).max(axis=0)
    return float((delta / np.sqrt(np.outer(driving, driving))).max())


def chain2(m1=2.0, m2=0.5, k1=3000.0, k2=1200.0):
    M = np.diag([m1, m2])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    return fd.System(M=M, K=K, dofs=["1:ux", "2:ux"]), M, K


# --------------------------------------------------------------------------- modal = direct
class TestModalEqualsDirect:
    @pytest.mark.parametrize("damping", [
        fd.ModalDamping(0.02),
        fd.ModalDamping([0.01, 0.03, 0.015], default=0.005),
        fd.RayleighDamping.from_ratios(10.0, 0.01, 500.0, 0.02),
        fd.HystereticDamping(0.02),
    ], ids=["modal", "modal-list", "rayleigh", "hysteretic"])
    def test_proportional_damping(self, cantilever, grid, damping):
        h_modal = fd.frf(cantilever, grid, DOF_SET, DOF_SET, damping=damping)
        h_direct = fd.frf(cantilever, grid, DOF_SET, DOF_SET, damping=damping, method="direct")
        assert h_modal.shape == h_direct.shape == (grid.size, 7, 7)
        # measured 2.8e-9 (worst line 2 % from the first resonance)
        assert square_error(h_modal, h_direct) < 1e-8

    def test_non_proportional_viscous(self, cantilever, cantilever_modes, grid):
        rng = np.random.default_rng(2024)
        b = rng.standard_normal((cantilever.n_dof, cantilever.n_dof))
        C = 0.2 * b @ b.T / cantilever.n_dof  # symmetric PSD, ζ of 6–15 % on the first modes
        c_modal = cantilever_modes.shapes.T @ C @ cantilever_modes.shapes
        off = c_modal - np.diag(np.diag(c_modal))
        assert np.abs(off).max() > 0.1 * np.abs(np.diag(c_modal)).max()  # really non-proportional
        damping = fd.ViscousDamping(C)
        h_modal = fd.frf(cantilever, grid, DOF_SET, DOF_SET, damping=damping)
        h_direct = fd.frf(cantilever, grid, DOF_SET, DOF_SET, damping=damping, method="direct")
        # measured 2.0e-9
        assert square_error(h_modal, h_direct) < 1e-8
        # a system carrying that C is damped by it by default
        carrying = cantilever.with_matrices(C=C)
        h_default = fd.frf(carrying, grid, DOF_SET, DOF_SET)
        assert square_error(h_default, h_direct) < 1e-8

    def test_undamped_away_from_resonance(self, cantilever, grid):
        h_modal = fd.frf(cantilever, grid, DOF_SET, DOF_SET)
        h_direct = fd.frf(cantilever, grid, DOF_SET, DOF_SET, method="direct")
        assert square_error(h_modal, h_direct) < 1e-8
        assert np.abs(h_direct.data.imag).max() == 0.0  # undamped receptance is real

    def test_precomputed_modes_are_used(self, cantilever, cantilever_modes, grid):
        a = fd.frf(cantilever, grid, ["20:uy"], ["20:uy"], damping=fd.ModalDamping(0.01),
                   modes=cantilever_modes)
        b = fd.frf(cantilever, grid, "20:uy", "20:uy", damping=fd.ModalDamping(0.01), method="direct")
        assert square_error(a, b) < 1e-8


# --------------------------------------------------------------------------- residuals
class TestResidualCompensation:
    OUTPUTS = ["20:uy", "20:uz", "10:uy", "5:uy"]
    INPUTS = ["20:uy", "20:uz"]

    @staticmethod
    def errors(h, h_ref):
        """Per-FRF max|ΔH| / max|H_ref| for the FRFs that are not identically zero."""
        delta = np.abs(h.data - h_ref.data).max(axis=0)
        scale = np.abs(h_ref.data).max(axis=0)
        live = scale > 1e-8 * scale.max()
        return delta[live] / scale[live]

    def test_cantilever_six_modes(self, cantilever, cantilever_modes):
        f3 = cantilever_modes.freqs[2]  # 52.4 Hz
        freqs = np.linspace(0.5, 0.9 * f3, 300)
        damping = fd.ModalDamping(0.01)
        h_ref = fd.frf(cantilever, freqs, self.INPUTS, self.OUTPUTS, damping=damping, method="direct")
        with_res = fd.frf(cantilever, freqs, self.INPUTS, self.OUTPUTS, damping=damping, n_modes=6)
        without = fd.frf(cantilever, freqs, self.INPUTS, self.OUTPUTS, damping=damping, n_modes=6,
                         residual=False)
        e_with, e_without = self.errors(with_res, h_ref), self.errors(without, h_ref)
        assert e_with.size == 4  # tip uy & uz driving points, 10:uy and 5:uy transfers
        # measured ratios 111 (20:uy), 52 (20:uz), 38 (10:uy/20:uy), 100 (5:uy/20:uy);
        # errors 1.4e-7 … 1.9e-6 with the residual against 5.5e-6 … 9.7e-5 without
        assert np.all(e_without / e_with > 10.0)
        assert e_without.min() > 1e-6  # truncation is visible without the residual …
        assert e_with.max() < 1e-5  # … and nearly gone with it

    def test_free_free_rigid_modes_kept(self, free_free):
        m = fd.modes(free_free, n=12)  # 6 rigid + 6 elastic
        assert m.n_rigid == 6
        f3 = m.freqs[~m.rigid][2]  # 146.6 Hz
        freqs = np.linspace(1.0, 0.9 * f3, 300)
        damping = fd.ModalDamping(0.01)
        h_ref = fd.frf(free_free, freqs, self.INPUTS, self.OUTPUTS, damping=damping, method="direct")
        with_res = fd.frf(free_free, freqs, self.INPUTS, self.OUTPUTS, damping=damping, n_modes=12)
        without = fd.frf(free_free, freqs, self.INPUTS, self.OUTPUTS, damping=damping, n_modes=12,
                         residual=False)
        e_with, e_without = self.errors(with_res, h_ref), self.errors(without, h_ref)
        assert e_with.size == 4
        # measured ratios 48 (20:uy), 28 (20:uz), 25 (10:uy/20:uy), 15 (5:uy/20:uy);
        # errors 0.9e-7 … 2.0e-7 with the residual against 1.3e-6 … 5.5e-6 without
        assert np.all(e_without / e_with > 10.0)
        assert e_with.max() < 1e-6

    def test_residual_with_all_modes_is_a_no_op(self, cantilever, cantilever_modes):
        freqs = np.array([3.0, 30.0, 300.0])
        a = fd.frf(cantilever, freqs, "20:uy", "20:uy", residual=True)
        b = fd.frf(cantilever, freqs, "20:uy", "20:uy", residual=False)
        np.testing.assert_array_equal(a.data, b.data)


# --------------------------------------------------------------------------- quantities
class TestQuantities:
    def test_powers_of_i_omega(self, cantilever, grid):
        damping = fd.ModalDamping(0.02)
        rec = fd.frf(cantilever, grid, ["20:uy", "10:uz"], ["20:uy", "7:uz"], damping=damping)
        iw = 1j * TWO_PI * grid
        for quantity, power in (("mobility", 1), ("accelerance", 2)):
            direct = fd.frf(cantilever, grid, ["20:uy", "10:uz"], ["20:uy", "7:uz"], damping=damping,
                            quantity=quantity)
            assert direct.quantity == quantity
            np.testing.assert_allclose(direct.data, rec.data * (iw**power)[:, None, None], rtol=1e-13, atol=0)
            converted = rec.to(quantity)
            assert converted.quantity == quantity
            np.testing.assert_allclose(converted.data, direct.data, rtol=1e-13, atol=0)
            back = direct.to("receptance")
            np.testing.assert_allclose(back.data, rec.data, rtol=1e-13, atol=0)
        acc = rec.to("accelerance")
        np.testing.assert_allclose(acc.data, -((TWO_PI * grid) ** 2)[:, None, None] * rec.data, rtol=1e-13)
        np.testing.assert_allclose(rec.to("mobility").to("accelerance").data, acc.data, rtol=1e-13)
        assert (rec.unit, acc.unit) == ("m/N", "m/(N·s²)")

    def test_conversion_at_zero_hz(self, cantilever):
        rec = fd.frf(cantilever, [0.0, 5.0], "20:uy", "20:uy")
        mob = rec.to("mobility")
        assert mob.data[0, 0, 0] == 0.0
        with pytest.raises(FrequencyGridError, match="0 Hz"):
            mob.to("receptance")

    def test_get_and_select(self, cantilever, grid):
        h = fd.frf(cantilever, grid, ["20:uy", "20:uz"], ["10:uy", "20:uy", "15:rz"])
        np.testing.assert_array_equal(h.get("20:uy", "20:uz"), h.data[:, 1, 1])
        np.testing.assert_array_equal(h.get((15, "rz"), "20:uy"), h.data[:, 2, 0])
        sub = h.select(outputs=["15:rz"], inputs=["20:uz"])
        assert sub.shape == (grid.size, 1, 1)
        np.testing.assert_array_equal(sub.data[:, 0, 0], h.data[:, 2, 1])


# --------------------------------------------------------------------------- closed forms
class TestClosedForms:
    def test_single_dof_modal_damping(self):
        m, k, c = 2.0, 800.0, 3.0
        zeta = c / (2.0 * np.sqrt(k * m))
        system = fd.System(M=[[m]], K=[[k]], dofs=["1:ux"])
        f_n = np.sqrt(k / m) / TWO_PI
        freqs = np.r_[0.0, np.linspace(0.1, 3.0 * f_n, 301), f_n]
        freqs = np.unique(freqs)
        w = TWO_PI * freqs
        reference = 1.0 / (k - w**2 * m + 1j * w * c)
        for method in ("modal", "direct"):
            h = fd.frf(system, freqs, "1:ux", "1:ux", damping=fd.ModalDamping(zeta), method=method)
            np.testing.assert_allclose(h.data[:, 0, 0], reference, rtol=1e-12, atol=0)
        # the same with a viscous C = [[c]] and with Rayleigh α = c/m
        for damping in (fd.ViscousDamping([[c]]), fd.RayleighDamping(alpha=c / m)):
            h = fd.frf(system, freqs, "1:ux", "1:ux", damping=damping)
            np.testing.assert_allclose(h.data[:, 0, 0], reference, rtol=1e-12, atol=0)
        # hysteretic: 1/(k(1 + iη) − ω²m)
        h = fd.frf(system, freqs, "1:ux", "1:ux", damping=fd.HystereticDamping(0.05))
        np.testing.assert_allclose(h.data[:, 0, 0], 1.0 / (k * (1 + 0.05j) - w**2 * m), rtol=1e-12)

    def test_two_dof_rayleigh_matrix_inverse(self):
        system, M, K = chain2()
        alpha, beta = 0.8, 2e-4
        freqs = np.linspace(0.0, 12.0, 241)
        w = TWO_PI * freqs
        # D = K − ω²M + iω(αM + βK); H = adj(D)/det(D) written out for 2×2
        d = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * (alpha * M + beta * K)[None]
        det = d[:, 0, 0] * d[:, 1, 1] - d[:, 0, 1] * d[:, 1, 0]
        reference = np.empty_like(d)
        reference[:, 0, 0] = d[:, 1, 1] / det
        reference[:, 1, 1] = d[:, 0, 0] / det
        reference[:, 0, 1] = -d[:, 0, 1] / det
        reference[:, 1, 0] = -d[:, 1, 0] / det
        for method in ("modal", "direct"):
            h = fd.frf(system, freqs, ["1:ux", "2:ux"], ["1:ux", "2:ux"],
                       damping=fd.RayleighDamping(alpha, beta), method=method)
            np.testing.assert_allclose(h.data, reference, rtol=1e-10, atol=0)

    def test_rayleigh_from_ratios(self):
        r = fd.RayleighDamping.from_ratios(10.0, 0.01, 200.0, 0.03)
        w1, w2 = TWO_PI * 10.0, TWO_PI * 200.0
        np.testing.assert_allclose(r.alpha / (2 * w1) + r.beta * w1 / 2, 0.01, rtol=1e-12)
        np.testing.assert_allclose(r.alpha / (2 * w2) + r.beta * w2 / 2, 0.03, rtol=1e-12)
        np.testing.assert_allclose(r.ratio(np.array([w1, w2])), [0.01, 0.03], rtol=1e-12)

    def test_cantilever_static_compliance(self, cantilever):
        # Euler–Bernoulli tip flexibility (exact for cubic beam elements): L³/(3EI), L²/(2EI)
        outs = ["20:uy", "20:rz", "20:uz", "20:ux"]
        for method in ("modal", "direct"):
            h = fd.frf(cantilever, [0.0], ["20:uy", "20:uz", "20:ux"], outs, method=method)
            np.testing.assert_allclose(h.get("20:uy", "20:uy")[0].real, 1.0 / (3 * E * I_Y), rtol=1e-8)
            np.testing.assert_allclose(h.get("20:rz", "20:uy")[0].real, 1.0 / (2 * E * I_Y), rtol=1e-8)
            np.testing.assert_allclose(h.get("20:uz", "20:uz")[0].real, 1.0 / (3 * E * I_Z), rtol=1e-8)
            np.testing.assert_allclose(h.get("20:ux", "20:ux")[0].real, 1.0 / (E * 2e-4), rtol=1e-8)


# --------------------------------------------------------------------------- modal damping matrix
class TestModalDampingMatrix:
    def test_direct_with_fixed_c_reproduces_modal_damping(self, cantilever, cantilever_modes, grid):
        damping = fd.ModalDamping([0.012, 0.01, 0.02, 0.008], default=0.005)
        viscous = fd.modal_damping_matrix(cantilever, damping)
        assert isinstance(viscous, fd.ViscousDamping)
        C = viscous.C.toarray()
        np.testing.assert_allclose(C, C.T, rtol=0, atol=1e-14 * np.abs(C).max())
        # ΦᵀCΦ = diag(2 ζ_r ω_r) with the ratios listed, then the default
        zeta = np.r_[0.012, 0.01, 0.02, 0.008, np.full(cantilever.n_dof - 4, 0.005)]
        c_modal = cantilever_modes.shapes.T @ C @ cantilever_modes.shapes
        target = 2 * zeta * cantilever_modes.omega
        np.testing.assert_allclose(np.diag(c_modal), target, rtol=1e-6)
        np.testing.assert_allclose(np.diag(c_modal)[:10], target[:10], rtol=1e-9)
        h_modal = fd.frf(cantilever, grid, DOF_SET, DOF_SET, damping=damping)
        h_direct = fd.frf(cantilever, grid, DOF_SET, DOF_SET, damping=viscous, method="direct")
        assert square_error(h_direct, h_modal) < 1e-8

    def test_accepts_plain_ratios_and_ignores_rigid_modes(self, free_free):
        viscous = fd.modal_damping_matrix(free_free, 0.02)
        m = fd.modes(free_free)
        c_modal = m.shapes.T @ viscous.C.toarray() @ m.shapes
        scale = np.abs(c_modal).max()
        assert np.abs(c_modal[:6, :]).max() < 1e-10 * scale  # rigid-body modes undamped
        np.testing.assert_allclose(np.diag(c_modal)[6:16], 2 * 0.02 * m.omega[6:16], rtol=1e-9)

    def test_modal_damping_ratios(self):
        d = fd.ModalDamping([0.012, 0.01], default=0.005)
        np.testing.assert_array_equal(d.ratios(4), [0.012, 0.01, 0.005, 0.005])
        np.testing.assert_array_equal(fd.ModalDamping([0.03, 0.02]).ratios(3), [0.03, 0.02, 0.02])
        np.testing.assert_array_equal(fd.ModalDamping(0.01).ratios(2), [0.01, 0.01])


# --------------------------------------------------------------------------- errors
class TestErrors:
    @pytest.mark.parametrize("method", ["modal", "direct"])
    def test_zero_hz_on_free_free_is_refused(self, free_free, method):
        with pytest.raises(RigidBodyError, match=r"FRF at 0 Hz is undefined.*rigid-body mode"):
            fd.frf(free_free, [0.0, 10.0], "20:uy", "20:uy", method=method)
        # a grid starting above 0 Hz works
        fd.frf(free_free, [0.5, 10.0], "20:uy", "20:uy", method=method)

    def test_zero_hz_message_counts_all_rigid_body_modes_direct(self, free_free):
        with pytest.raises(RigidBodyError, match=r"has 6 rigid-body mode"):
            fd.frf(free_free, [0.0, 10.0], "20:uy", "20:uy", method="direct")

    def test_zero_hz_message_counts_all_rigid_body_modes_modal(self, free_free):
        with pytest.raises(RigidBodyError, match=r"has 6 rigid-body mode"):
            fd.frf(free_free, [0.0, 10.0], "20:uy", "20:uy", method="modal")

    @pytest.mark.parametrize("which", ["M", "K"])
    def test_nan_in_matrices(self, which):
        good = {"M": np.eye(2), "K": np.array([[2.0, -1.0], [-1.0, 1.0]])}
        good[which] = good[which].copy()
        good[which][1, 0] = np.nan
        with pytest.raises(MatrixError, match=rf"^{which} holds 1 NaN"):
            fd.System(M=good["M"], K=good["K"], dofs=["1:ux", "2:ux"])

    def test_infinite_entry(self):
        with pytest.raises(MatrixError, match=r"^K holds 1 NaN or infinite"):
            fd.System(M=np.eye(2), K=[[np.inf, 0.0], [0.0, 1.0]], dofs=["1:ux", "2:ux"])

    def test_asymmetric_stiffness(self):
        K = np.array([[2.0, -1.0], [-1.001, 1.0]])
        with pytest.raises(MatrixError, match=r"^K is not symmetric: \|K\[\d,\d\] - K\[\d,\d\]\|"):
            fd.System(M=np.eye(2), K=K, dofs=["1:ux", "2:ux"])
        with pytest.raises(MatrixError, match=r"^M is not symmetric"):
            fd.System(M=[[1.0, 0.1], [0.0, 1.0]], K=np.eye(2), dofs=["1:ux", "2:ux"])

    def test_shape_mismatches_at_construction(self):
        with pytest.raises(MatrixError, match=r"M has shape \(2, 2\) but K has shape \(3, 3\)"):
            fd.System(M=np.eye(2), K=np.eye(3), dofs=["1:ux", "2:ux"])
        with pytest.raises(MatrixError, match=r"3 DOF labels"):
            fd.System(M=np.eye(2), K=np.eye(2), dofs=["1:ux", "2:ux", "3:ux"])
        with pytest.raises(MatrixError, match=r"^K is not square"):
            fd.System(M=np.eye(2), K=np.ones((2, 3)), dofs=["1:ux", "2:ux"])

    def test_massless_dof_is_named(self):
        system = fd.System(M=np.diag([1.0, 0.0, 2.0]),
                           K=[[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]],
                           dofs=["1:ux", "2:ux", "3:ux"])
        with pytest.raises(MatrixError, match=r"massless.*'2:ux'"):
            fd.modes(system)
        for method in ("modal", "direct"):
            with pytest.raises(MatrixError, match=r"massless.*'2:ux'"):
                fd.frf(system, [1.0], "1:ux", "1:ux", method=method)

    def test_unknown_dofs(self, cantilever):
        with pytest.raises(UnknownDofError, match=r"'99:uy' is not in the system"):
            fd.frf(cantilever, [10.0], "20:uy", "99:uy")
        with pytest.raises(UnknownDofError, match=r"'0:uy' is not in the system"):  # clamped node
            fd.frf(cantilever, [10.0], "0:uy", "20:uy", method="direct")
        with pytest.raises(UnknownDofError, match=r"'20:uw'.*component"):
            fd.frf(cantilever, [10.0], "20:uy", "20:uw")

    @pytest.mark.parametrize("freqs, match", [
        ([10.0, 5.0, 20.0], r"not strictly increasing: 10 Hz then 5 Hz at index 0"),
        ([10.0, 10.0], r"not strictly increasing"),
        ([-1.0, 5.0], r"negative"),
        ([1.0, np.nan], r"NaN"),
        ([], r"non-empty"),
    ])
    def test_bad_frequency_grids(self, cantilever, freqs, match):
        for method in ("modal", "direct"):
            with pytest.raises(FrequencyGridError, match=match):
                fd.frf(cantilever, freqs, "20:uy", "20:uy", method=method)

    def test_frf_container_shape_mismatch(self):
        with pytest.raises(FrequencyGridError, match=r"shape \(3, 1, 2\).*\(3, 2, 1\)"):
            fd.FRF(freqs=[1.0, 2.0, 3.0], data=np.ones((3, 1, 2)), outputs=["1:ux", "2:ux"], inputs=["1:ux"])
        with pytest.raises(FrequencyGridError, match=r"not strictly increasing"):
            fd.FRF(freqs=[2.0, 1.0], data=np.ones((2, 1, 1)), outputs=["1:ux"], inputs=["1:ux"])
        with pytest.raises(ValueError, match="quantity"):
            fd.FRF(freqs=[1.0], data=np.ones((1, 1, 1)), outputs=["1:ux"], inputs=["1:ux"], quantity="velocity")

    def test_other_argument_errors(self, cantilever):
        with pytest.raises(ValueError, match="quantity"):
            fd.frf(cantilever, [1.0], "20:uy", "20:uy", quantity="displacement")
        with pytest.raises(ValueError, match="method"):
            fd.frf(cantilever, [1.0], "20:uy", "20:uy", method="state-space")

    def test_damping_errors(self, cantilever):
        with pytest.raises(DampingError, match=r"ViscousDamping: C has shape \(3, 3\).*120 DOFs"):
            fd.frf(cantilever, [1.0], "20:uy", "20:uy", damping=fd.ViscousDamping(np.eye(3)))
        with pytest.raises(DampingError, match=r"ViscousDamping: C has shape \(3, 3\)"):
            fd.frf(cantilever, [1.0], "20:uy", "20:uy", damping=fd.ViscousDamping(np.eye(3)), method="direct")
        with pytest.raises(DampingError, match="ModalDamping: zeta"):
            fd.ModalDamping(-0.01)
        with pytest.raises(DampingError, match="ModalDamping: default"):
            fd.ModalDamping(0.01, default=np.nan)
        with pytest.raises(DampingError, match="RayleighDamping"):
            fd.RayleighDamping(alpha=-1.0)
        with pytest.raises(DampingError, match="HystereticDamping: eta"):
            fd.HystereticDamping(np.inf)


def test_modal_inverse_parts_agree_with_the_complex_kernel_and_batch_exactly():
    """The real-arithmetic modal receptance equals the complex one to round-off; batches change nothing."""
    from frfdd.dynamics.response import modal_inverse, modal_inverse_parts

    rng = np.random.default_rng(4)
    omega = np.linspace(0.0, 400.0, 97)
    stiffness = np.sort(rng.uniform(1e2, 2e5, (3, 11)), axis=1)
    damping = rng.uniform(0.01, 5.0, (3, 11))
    parts = modal_inverse_parts(omega, stiffness, damping)
    assert parts.shape == (3, 2, 97, 11)
    for k in range(3):
        reference = modal_inverse(omega, stiffness[k], damping[k])
        np.testing.assert_allclose(parts[k, 0] + 1j * parts[k, 1], reference, rtol=1e-14, atol=0)
        assert np.array_equal(modal_inverse(omega, stiffness, damping)[k], reference)
        assert np.array_equal(modal_inverse_parts(omega, stiffness[k], damping[k]), parts[k])
    single = modal_inverse(omega, stiffness[0], damping[0], dtype=np.complex64)
    assert single.dtype == np.complex64
    np.testing.assert_allclose(single, modal_inverse(omega, stiffness[0], damping[0]), rtol=1e-6)
