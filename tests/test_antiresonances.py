"""Antiresonances (FRF zeros) from the reduced eigenproblems.

References: Euler–Bernoulli closed forms (clamped–pinned and pinned–free beams), closed-form
spring–mass systems, sign changes of the undamped FRF from the direct solve refined by
``brentq``, minima of |H| with a tiny loss factor, and roots of the numerator polynomial
det(K_r − λ M_r) obtained by exact interpolation.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.linalg import LinAlgWarning
from scipy.optimize import brentq

import frfdd as fd
from frfdd.errors import UnknownDofError

TWO_PI = 2.0 * np.pi
E, RHO = 210e9, 7850.0
AREA = 0.02 * 0.01
I_Y = 0.02 * 0.01**3 / 12.0  # global-uy bending of the default bar along X
I_Z = 0.01 * 0.02**3 / 12.0  # global-uz bending
LENGTH = 1.0

#: βL of a clamped–pinned beam (tan βL = tanh βL); the same roots hold for pinned–free.
BETA_L_CLAMPED_PINNED = np.array([3.92660231204792, 7.06858274562873, 10.2101761241668, 13.3517687777541])


def bending_hz(beta_l, inertia):
    return np.asarray(beta_l) ** 2 / (TWO_PI * LENGTH**2) * np.sqrt(E * inertia / (RHO * AREA))


def total_count(z: fd.Antiresonances) -> int:
    return (z.freqs.size + z.n_rigid + z.cancelled.size + z.n_complex + z.n_negative + z.n_infinite
            + z.n_outside)


def spring_system(masses, springs, mass_matrix=None):
    """Lumped masses on ``ux``; ``springs`` = [(i, j | None, k)] (None: to ground)."""
    n = len(masses)
    K = np.zeros((n, n))
    for i, j, k in springs:
        K[i, i] += k
        if j is not None:
            K[j, j] += k
            K[i, j] -= k
            K[j, i] -= k
    M = np.diag(masses) if mass_matrix is None else np.asarray(mass_matrix, float)
    return fd.System(M=M, K=K, dofs=[f"{i + 1}:ux" for i in range(n)])


def undamped_zeros_by_sign_change(system, output, input, fmax, n_per_interval=60):
    """Zeros of the real, undamped direct-solve FRF in (0, fmax], Hz.

    The band is cut at every natural frequency (H is continuous between poles), each piece
    sampled, and every sign change refined with ``brentq`` on ``fd.frf(method="direct")``.
    """
    poles = fd.modes(system, method="dense").freqs
    cuts = np.r_[0.0, poles[(poles > 0) & (poles < fmax)], fmax]

    def h(f):
        return fd.frf(system, [f], input, output, method="direct").data[0, 0, 0].real

    found = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        lo = a + 1e-7 * (b - a) if a > 0 else 1e-3 * b
        hi = b - 1e-7 * (b - a)
        grid = np.linspace(lo, hi, n_per_interval)
        with warnings.catch_warnings():  # the end points sit a hair from a pole, by design
            warnings.simplefilter("ignore", LinAlgWarning)
            values = fd.frf(system, grid, input, output, method="direct").data[:, 0, 0]
        assert np.abs(values.imag).max() == 0.0
        values = values.real
        for k in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0):
            found.append(brentq(h, grid[k], grid[k + 1], xtol=1e-14, rtol=1e-15))
    return np.array(found)


def minimum_of_abs_h(system, output, input, f_zero, half_width=1e-4, n=401, eta=1e-6):
    """Frequency of the smallest |H| (tiny hysteretic damping) on a fine grid around ``f_zero``."""
    grid = f_zero * (1.0 + np.linspace(-half_width, half_width, n))
    h = fd.frf(system, grid, input, output, damping=fd.HystereticDamping(eta), method="direct")
    k = int(np.argmin(np.abs(h.data[:, 0, 0])))
    assert 0 < k < n - 1  # a true interior minimum
    return grid[k], grid[1] - grid[0]


# --------------------------------------------------------------------------- beams, closed form
class TestBeamClosedForms:
    @pytest.mark.parametrize("comp, inertia", [("uy", I_Y), ("uz", I_Z)])
    def test_cantilever_tip_is_clamped_pinned(self, cantilever, comp, inertia):
        reference = bending_hz(BETA_L_CLAMPED_PINNED, inertia)
        z = fd.antiresonances(cantilever, f"20:{comp}", f"20:{comp}", fmax=1.05 * reference[-1])
        assert z.kind == "driving point"
        assert (z.output, z.input) == (f"20:{comp}", f"20:{comp}")
        assert z.freqs.size == 4
        np.testing.assert_allclose(z.freqs, reference, rtol=1e-3)  # measured ≤ 1.4e-4
        assert z.n_rigid == 0 and z.n_complex == z.n_negative == z.n_infinite == 0
        # the other DOF families (other-plane bending, axial, torsion) are decoupled from the
        # driving point: they are left out of the reduced problem (40 of the 120 DOFs remain)
        assert z.cancelled.size == 0
        assert z.n_reduced == 39
        assert total_count(z) == z.n_reduced
        np.testing.assert_allclose(z.omega2, (TWO_PI * z.freqs) ** 2, rtol=1e-14)

    @pytest.mark.parametrize("node", [0, 20])
    @pytest.mark.parametrize("comp, inertia", [("uy", I_Y), ("uz", I_Z)])
    def test_free_free_end_is_pinned_free(self, free_free, node, comp, inertia):
        reference = bending_hz(BETA_L_CLAMPED_PINNED, inertia)
        z = fd.antiresonances(free_free, f"{node}:{comp}", f"{node}:{comp}", fmax=1.05 * reference[-1])
        np.testing.assert_allclose(z.freqs, reference, rtol=1e-3)
        assert np.all(z.freqs > 0)
        # grounding one end translation of the bending family leaves one rigid-body motion in
        # it (the rotation about the pin): a zero at 0 Hz, counted apart; the other families
        # are decoupled from the driving point and left out
        assert z.n_rigid == 1
        assert total_count(z) == z.n_reduced
        assert "1 at 0 Hz (rigid-body)" in z.summary()

    def test_band_selection(self, cantilever):
        reference = bending_hz(BETA_L_CLAMPED_PINNED, I_Y)
        everything = fd.antiresonances(cantilever, "20:uy", "20:uy")
        z = fd.antiresonances(cantilever, "20:uy", "20:uy", fmin=0.5 * (reference[0] + reference[1]),
                              fmax=0.5 * (reference[2] + reference[3]))
        np.testing.assert_allclose(z.freqs, reference[1:3], rtol=1e-3)
        assert z.band == (0.5 * (reference[0] + reference[1]), 0.5 * (reference[2] + reference[3]))
        assert z.n_outside == everything.freqs.size - 2
        assert total_count(z) == total_count(everything) == z.n_reduced
        assert np.isinf(everything.band[1]) and everything.n_outside == 0


# --------------------------------------------------------------------------- eigen route vs FRF
class TestAgainstDirectFrf:
    def test_cantilever_driving_point(self, cantilever):
        z = fd.antiresonances(cantilever, "20:uy", "20:uy", fmax=700.0)
        by_sign = undamped_zeros_by_sign_change(cantilever, "20:uy", "20:uy", 700.0)
        assert z.freqs.size == by_sign.size == 5
        np.testing.assert_allclose(z.freqs, by_sign, rtol=1e-9)  # measured ≤ 4e-11
        for f0 in z.freqs:
            f_min, step = minimum_of_abs_h(cantilever, "20:uy", "20:uy", f0)
            assert abs(f_min - f0) <= step

    def test_cantilever_transfer(self, cantilever):
        z = fd.antiresonances(cantilever, "10:uy", "20:uy", fmax=1000.0)
        assert z.kind == "transfer"
        by_sign = undamped_zeros_by_sign_change(cantilever, "10:uy", "20:uy", 1000.0)
        assert z.freqs.size == by_sign.size == 3
        np.testing.assert_allclose(z.freqs, by_sign, rtol=1e-9)  # measured ≤ 2e-13
        for f0 in z.freqs:
            f_min, step = minimum_of_abs_h(cantilever, "10:uy", "20:uy", f0)
            assert abs(f_min - f0) <= step
        # reciprocity: H_pq = H_qp has the same zeros
        swapped = fd.antiresonances(cantilever, "20:uy", "10:uy", fmax=1000.0)
        np.testing.assert_allclose(swapped.freqs, z.freqs, rtol=1e-9)
        assert total_count(z) == z.n_reduced

    def test_cantilever_rotation_translation_transfer(self, cantilever):
        z = fd.antiresonances(cantilever, "20:rz", "20:uy", fmax=400.0)
        by_sign = undamped_zeros_by_sign_change(cantilever, "20:rz", "20:uy", 400.0)
        assert z.freqs.size == by_sign.size == 4
        np.testing.assert_allclose(z.freqs, by_sign, rtol=1e-9)

    def test_side_branch_chain_transfer_zero(self):
        # 1 – 2 – 3 in line (k1 to ground at 1), mass 4 hanging off mass 2 by k4.
        # H_31 = k2 k3 (k4 − ω² m4)/det: one real transfer zero at sqrt(k4/m4), two infinite.
        m4, k4 = 0.6, 900.0
        system = spring_system([1.0, 2.0, 1.5, m4], [(0, None, 1e3), (0, 1, 2e3), (1, 2, 1.5e3), (1, 3, k4)])
        z = fd.antiresonances(system, "3:ux", "1:ux")
        f_closed = np.sqrt(k4 / m4) / TWO_PI
        np.testing.assert_allclose(z.freqs, [f_closed], rtol=1e-12)
        assert z.n_infinite == 2 and total_count(z) == 3
        by_sign = undamped_zeros_by_sign_change(system, "3:ux", "1:ux", 3.0 * f_closed, n_per_interval=200)
        np.testing.assert_allclose(by_sign, [f_closed], rtol=1e-10)
        f_min, step = minimum_of_abs_h(system, "3:ux", "1:ux", f_closed)
        assert abs(f_min - f_closed) <= step


# --------------------------------------------------------------------------- lumped closed forms
class TestLumpedClosedForms:
    def test_two_dof_driving_point(self):
        m1, m2, k1, k2 = 2.0, 0.5, 3000.0, 1200.0
        system = spring_system([m1, m2], [(0, None, k1), (0, 1, k2)])
        z = fd.antiresonances(system, "1:ux", "1:ux")
        np.testing.assert_allclose(z.freqs, [np.sqrt(k2 / m2) / TWO_PI], rtol=1e-13)
        assert total_count(z) == 1
        # the receptance itself: H11 = (k2 − ω² m2) / det
        freqs = np.linspace(0.0, 15.0, 301)
        w2 = (TWO_PI * freqs) ** 2
        det = (k1 + k2 - w2 * m1) * (k2 - w2 * m2) - k2**2
        reference = (k2 - w2 * m2) / det
        lines = np.abs(det) > 1e-3 * np.abs(det).max()  # skip lines within a hair of a pole
        for method in ("modal", "direct"):
            h = fd.frf(system, freqs, "1:ux", "1:ux", method=method).get("1:ux", "1:ux")
            np.testing.assert_allclose(h.real[lines], reference[lines], rtol=1e-10,
                                       atol=1e-10 * np.abs(reference[lines]).max())
            np.testing.assert_allclose(h.real, reference, rtol=1e-8)
            assert np.all(h.imag == 0.0)
        # H22 = (k1 + k2 − ω² m1)/det: antiresonance sqrt((k1 + k2)/m1)
        z22 = fd.antiresonances(system, "2:ux", "2:ux")
        np.testing.assert_allclose(z22.freqs, [np.sqrt((k1 + k2) / m1) / TWO_PI], rtol=1e-13)
        # H12 = k2/det: no zero at all (the pencil's only eigenvalue is infinite)
        z12 = fd.antiresonances(system, "1:ux", "2:ux")
        assert z12.freqs.size == 0 and z12.n_infinite == 1 and total_count(z12) == 1

    def test_chain_transfer_zeros(self):
        ms = [1.0, 2.0, 1.5, 0.7, 1.2]
        ks = [1e3, 2e3, 1.5e3, 800.0, 1.1e3]
        system = spring_system(ms, [(0, None, ks[0])] + [(j - 1, j, ks[j]) for j in range(1, 5)])
        # H_15 of a grounded chain is k2 k3 k4 k5/det: no finite zero, four infinite
        z15 = fd.antiresonances(system, "1:ux", "5:ux")
        assert z15.freqs.size == 0 and z15.n_infinite == 4 and total_count(z15) == 4
        # H_24: the path 2-3-4 leaves mass 1 (k1 + k2) and mass 5 (k5) hanging: two zeros
        z24 = fd.antiresonances(system, "2:ux", "4:ux")
        reference = np.sort([np.sqrt((ks[0] + ks[1]) / ms[0]), np.sqrt(ks[4] / ms[4])]) / TWO_PI
        np.testing.assert_allclose(z24.freqs, reference, rtol=1e-12)
        assert z24.n_infinite == 2 and total_count(z24) == 4
        # H_13: masses 4-5 hanging off 3 (k4 to 3 removed, k5 between): zeros of a 2-DOF sub-chain
        k4, k5, m4, m5 = ks[3], ks[4], ms[3], ms[4]
        sub = np.linalg.eigvals(np.linalg.solve(np.diag([m4, m5]), [[k4 + k5, -k5], [-k5, k5]]))
        z13 = fd.antiresonances(system, "1:ux", "3:ux")
        np.testing.assert_allclose(z13.freqs, np.sort(np.sqrt(sub)) / TWO_PI, rtol=1e-12)


# --------------------------------------------------------------------------- counting
class TestCounts:
    def test_negative_transfer_zero_of_consistent_mass(self):
        # a consistent-mass rod element on a ground spring: H_21 ∝ −(K_12 − λ M_12) = 0 at
        # λ = K_12/M_12 = −(EA/L)/(ρAL/6) < 0: a real negative zero, no antiresonance
        ea_l, mass = 1e3, 6.0
        M = mass / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
        K = ea_l * np.array([[1.0, -1.0], [-1.0, 1.0]]) + np.diag([500.0, 0.0])
        system = fd.System(M=M, K=K, dofs=["1:ux", "2:ux"])
        z = fd.antiresonances(system, "2:ux", "1:ux")
        assert z.freqs.size == 0 and z.n_negative == 1 and total_count(z) == 1
        assert "1 negative" in z.summary()
        # the undamped FRF indeed never changes sign between the poles
        assert undamped_zeros_by_sign_change(system, "2:ux", "1:ux", 50.0, n_per_interval=400).size == 0

    def test_complex_and_negative_transfer_zeros(self):
        # 4 DOFs, integer K and M: the numerator det(K_r − λ M_r) of H_14 (row 1, column 4
        # removed) is the integer cubic 20λ³ − 106λ² + 1073λ + 120, with roots 2.705 ± 6.851i
        # and −0.1106.  Its coefficients are found here by exact interpolation at λ = 0..3.
        K = np.array([[24.0, 23.0, -18.0, 2.0], [23.0, 27.0, -18.0, -3.0],
                      [-18.0, -18.0, 20.0, -10.0], [2.0, -3.0, -10.0, 24.0]])
        M = np.array([[5.0, 0.0, -3.0, -2.0], [0.0, 5.0, 0.0, -2.0],
                      [-3.0, 0.0, 5.0, 2.0], [-2.0, -2.0, 2.0, 5.0]])
        system = fd.System(M=M, K=K, dofs=["1:ux", "2:ux", "3:ux", "4:ux"])
        kr, mr = K[1:, :3], M[1:, :3]
        samples = [round(np.linalg.det(kr - lam * mr)) for lam in range(4)]
        coeffs = np.rint(np.polyfit(np.arange(4.0), samples, 3))
        np.testing.assert_array_equal(coeffs, [20.0, -106.0, 1073.0, 120.0])
        roots = np.roots(coeffs)
        n_complex_ref = int(np.count_nonzero(np.abs(roots.imag) > 1e-9))
        n_negative_ref = int(np.count_nonzero((np.abs(roots.imag) <= 1e-9) & (roots.real < 0)))
        assert (n_complex_ref, n_negative_ref) == (2, 1)
        z = fd.antiresonances(system, "1:ux", "4:ux")
        assert z.kind == "transfer"
        assert z.freqs.size == 0
        assert z.n_complex == n_complex_ref and z.n_negative == n_negative_ref
        assert z.n_infinite == 0 and z.n_rigid == 0 and z.cancelled.size == 0
        assert total_count(z) == system.n_dof - 1
        assert "2 complex" in z.summary() and "1 negative" in z.summary()
        # no dip in the FRF: the undamped H_14 keeps its sign between poles
        assert undamped_zeros_by_sign_change(system, "1:ux", "4:ux", 5.0, n_per_interval=400).size == 0

    @pytest.mark.parametrize("output, input", [
        ("20:uy", "20:uy"), ("10:uy", "20:uy"), ("15:uy", "20:uy"), ("10:uz", "20:uz"),
        ("20:rz", "20:uy"), ("5:rx", "20:rx"), ("20:ux", "3:ux"),
    ])
    def test_counts_add_up_on_the_cantilever(self, cantilever, output, input):
        z = fd.antiresonances(cantilever, output, input, fmin=10.0, fmax=500.0)
        assert total_count(z) == z.n_reduced
        assert np.all((z.freqs >= 10.0) & (z.freqs <= 500.0))
        assert np.all(np.diff(z.freqs) > 0)
        if output == input:
            assert z.kind == "driving point" and z.n_complex == z.n_negative == z.n_infinite == 0

    @pytest.mark.parametrize("input", ["10:uz", "20:ux"])
    def test_identically_zero_transfer_has_no_antiresonances(self, cantilever, input):
        grid = np.linspace(1.0, 500.0, 200)
        h = fd.frf(cantilever, grid, input, "20:uy", method="direct")
        assert np.all(h.data == 0.0)  # the planes are uncoupled: H ≡ 0
        z = fd.antiresonances(cantilever, "20:uy", input, fmin=10.0, fmax=500.0)
        assert z.freqs.size == 0 and z.identically_zero
        assert "identically zero" in z.summary()

    def test_negative_zeros_of_a_beam_transfer_are_counted(self, cantilever):
        # the mid-span / tip transfer has real negative zeros besides its 3 antiresonances
        z = fd.antiresonances(cantilever, "10:uy", "20:uy", fmax=1000.0)
        assert z.n_negative > 0
        assert f"{z.n_negative} negative" in z.summary()

    def test_summary_text(self, cantilever):
        z = fd.antiresonances(cantilever, "20:uy", "20:uy", fmax=500.0)
        text = z.summary()
        assert text.startswith("H(20:uy, 20:uy): 4 antiresonances in 0–500 Hz")
        assert "cancelled" not in text  # decoupled families are left out, not cancelled
        assert f"{z.n_outside} real beyond the band" in text


# --------------------------------------------------------------------------- errors
class TestErrors:
    def test_unknown_dof(self, cantilever):
        with pytest.raises(UnknownDofError, match=r"'42:uy' is not in the system"):
            fd.antiresonances(cantilever, "42:uy", "20:uy")
        with pytest.raises(UnknownDofError, match=r"'0:uz' is not in the system"):  # clamped
            fd.antiresonances(cantilever, "20:uz", "0:uz")
        with pytest.raises(UnknownDofError, match=r"'20-uy' is not of the form"):
            fd.antiresonances(cantilever, "20-uy", "20:uy")

    @pytest.mark.parametrize("fmin, fmax", [(100.0, 100.0), (200.0, 100.0), (-1.0, 100.0), (0.0, 0.0)])
    def test_bad_band(self, cantilever, fmin, fmax):
        with pytest.raises(ValueError, match=r"band must satisfy 0 ≤ fmin < fmax"):
            fd.antiresonances(cantilever, "20:uy", "20:uy", fmin=fmin, fmax=fmax)

    def test_massless_dof(self):
        system = fd.System(M=np.diag([1.0, 0.0, 2.0]),
                           K=[[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]],
                           dofs=["1:ux", "2:ux", "3:ux"])
        with pytest.raises(fd.errors.MatrixError, match=r"'2:ux'"):
            fd.antiresonances(system, "1:ux", "1:ux")


def test_given_poles_give_the_same_zeros_and_vectors_and_a_wrong_count_is_named():
    """The update passes its own modes as poles: the same zeros and null vectors as computing them."""
    from frfdd.dynamics import antiresonance_modes
    from frfdd.errors import MatrixError
    from frfdd.structures import fte

    system = fte.build().assemble()
    own = antiresonance_modes(system, "41:ux", "81:ux", 0.0, 60.0)
    given = antiresonance_modes(system, "41:ux", "81:ux", 0.0, 60.0, poles=fd.modes(system).omega2)
    np.testing.assert_array_equal(own.zeros.freqs, given.zeros.freqs)
    np.testing.assert_allclose(np.abs(own.right), np.abs(given.right), atol=1e-12)
    # each right vector is a null vector of the reduced pencil
    K, M = system.K.toarray(), system.M.toarray()
    A = K[np.ix_(own.rows, own.cols)], M[np.ix_(own.rows, own.cols)]
    for k, lam in enumerate(own.omega2):
        residual = (A[0] - lam * A[1]) @ own.right[:, k]
        assert np.linalg.norm(residual) <= 1e-9 * np.linalg.norm(A[0], 2) * np.linalg.norm(own.right[:, k])
    with pytest.raises(MatrixError, match="poles must hold all 192"):
        antiresonance_modes(system, "41:ux", "81:ux", 0.0, 60.0, poles=np.ones(5))
