"""Self-checks of the independent braced-frame simulator :mod:`frame_truth` (no frfdd inside)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

import frame_truth as ft

P = ft.FrameParams()
G = P.E / (2 * (1 + P.nu))
SECTION = dict(A=1.06e-2, Iy=3.923e-5, Iz=1.126e-4, J=1.027e-6, Ip=1.52e-4)


@pytest.fixture(scope="module")
def nominal() -> ft.Model:
    return ft.build()


@pytest.fixture(scope="module")
def nominal_modes(nominal):
    return ft.modes(nominal.K, nominal.M)


def rigid_body(points: list[np.ndarray]) -> np.ndarray:
    """(6 n, 6) rigid-body motions (3 translations, 3 small rotations about the origin)."""
    out = []
    for p in points:
        block = np.zeros((6, 6))
        block[:3, :3] = np.eye(3)
        block[3:, 3:] = np.eye(3)
        block[:3, 3:] = -np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])  # u = theta x p
        out.append(block)
    return np.vstack(out)


def test_rod_is_ea_over_l_along_its_axis_and_free_across():
    x1, x2 = np.array([0.3, -1.0, 2.0]), np.array([4.1, 2.5, 6.0])
    E, A, rho = 210e9, 3e-3, 7850.0
    k, m = ft.rod_element(x1, x2, E=E, rho=rho, A=A)
    L = np.linalg.norm(x2 - x1)
    n = (x2 - x1) / L
    t = np.cross(n, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(k @ np.r_[np.zeros(3), n], E * A / L * np.r_[-n, n], rtol=1e-12)
    np.testing.assert_allclose(k @ np.r_[np.zeros(3), t], 0.0, atol=1e-12 * E * A / L)
    ones = np.r_[np.ones(3), np.ones(3)] / np.sqrt(3)
    assert np.isclose(ones @ m @ ones, rho * A * L, rtol=1e-12)  # rigid translation: the rod's mass
    assert np.allclose(k, k.T) and np.allclose(m, m.T)


@pytest.mark.parametrize("x2", [(0.0, 0.0, 3.5), (6.0, 0.0, 0.0), (2.0, -3.0, 1.5)])
def test_beam_has_six_rigid_body_modes_and_its_mass(x2):
    x1, x2 = np.array([0.5, 0.2, -0.1]), np.asarray(x2, float) + 0.0
    k, m = ft.beam_element(x1, x2, E=P.E, G=G, rho=P.rho, **SECTION)
    R = rigid_body([x1, x2])
    assert np.abs(k @ R).max() < 1e-7 * np.abs(k).max()
    assert np.all(scipy.linalg.eigvalsh(k)[6:] > 1e-8 * np.abs(k).max())
    L = np.linalg.norm(x2 - x1)
    for comp in range(3):  # a rigid translation carries the whole mass
        assert np.isclose(R[:, comp] @ m @ R[:, comp], P.rho * SECTION["A"] * L, rtol=1e-12)
    assert np.all(scipy.linalg.eigvalsh(m) > 0)


def test_beam_along_x_textbook_entries():
    L = 6.0
    k, m = ft.beam_element([0, 0, 0], [L, 0, 0], E=P.E, G=G, rho=P.rho, **SECTION)
    E, s = P.E, SECTION
    # local e2 = global z (Iz, vertical bending), e3 = -global y (Iy)
    assert np.isclose(k[6, 6], E * s["A"] / L) and np.isclose(k[0, 6], -E * s["A"] / L)
    assert np.isclose(k[8, 8], 12 * E * s["Iz"] / L**3) and np.isclose(k[7, 7], 12 * E * s["Iy"] / L**3)
    assert np.isclose(k[9, 9], G * s["J"] / L) and np.isclose(k[4, 4], 4 * E * s["Iz"] / L)
    assert np.isclose(k[2, 4], -6 * E * s["Iz"] / L**2) and np.isclose(k[1, 5], 6 * E * s["Iy"] / L**2)
    mass = P.rho * s["A"] * L
    assert np.isclose(m[0, 0], mass / 3) and np.isclose(m[0, 6], mass / 6)
    assert np.isclose(m[2, 2], 156 * mass / 420) and np.isclose(m[2, 8], 54 * mass / 420)
    assert np.isclose(m[3, 3], P.rho * s["Ip"] * L / 3)


@pytest.mark.parametrize("I_key, comp", [("Iz", "ux"), ("Iy", "uy")])
def test_cantilever_column_first_bending_frequency(I_key, comp):
    n, L = 20, 3.5
    z = np.linspace(0.0, L, n + 1)
    K, M = np.zeros((6 * n + 6, 6 * n + 6)), np.zeros((6 * n + 6, 6 * n + 6))
    for e in range(n):
        k, m = ft.beam_element([0, 0, z[e]], [0, 0, z[e + 1]], E=P.E, G=G, rho=P.rho, **SECTION)
        K[6 * e:6 * e + 12, 6 * e:6 * e + 12] += k
        M[6 * e:6 * e + 12, 6 * e:6 * e + 12] += m
    lam, phi = scipy.linalg.eigh(K[6:, 6:], M[6:, 6:])  # clamped at z = 0
    c = ft.COMPONENTS.index(comp)
    first = next(j for j in range(lam.size) if np.abs(phi[c::6, j]).max() > 10 * np.abs(phi[1 - c::6, j]).max())
    exact = 1.875104**2 * np.sqrt(P.E * SECTION[I_key] / (P.rho * SECTION["A"] * L**4)) / (2 * np.pi)
    assert np.sqrt(lam[first]) / (2 * np.pi) == pytest.approx(exact, rel=1e-5)


def test_element_contributions_add_up_to_k_and_m(nominal):
    damaged = ft.build(brace_factors={"S2F1B0b": 0.0}, brace_mass_factors={"S2F1B0b": 0.0},
                       column_factors={"S1C11": 0.4, "L3X01": 0.8})
    for model in (nominal, damaged):
        index = {d: i for i, d in enumerate(model.dofs)}
        K, M = np.zeros_like(model.K), np.zeros_like(model.M)
        for e in model.elements:
            ix = np.ix_([index[d] for d in e.dofs], [index[d] for d in e.dofs])
            K[ix] += e.K
            M[ix] += e.M
        assert np.abs(K - model.K).max() <= 1e-12 * np.abs(model.K).max()
        assert np.abs(M - model.M).max() <= 1e-12 * np.abs(model.M).max()
    removed = next(e for e in nominal.elements if e.name == "S2F1B0b")
    ix = [nominal.dofs.index(d) for d in removed.dofs]
    np.testing.assert_allclose(nominal.K[np.ix_(ix, ix)] - removed.K, damaged.K[np.ix_(ix, ix)], atol=1e-3)


def test_k_and_m_symmetric_positive_definite_and_rigid_without_base(nominal):
    K, M = nominal.K, nominal.M
    assert np.array_equal(K, K.T) and np.array_equal(M, M.T)
    np.linalg.cholesky(K)
    np.linalg.cholesky(M)
    assert scipy.linalg.eigvalsh(K, M)[0] > (2 * np.pi * 1.0) ** 2
    xyz = ft.coordinates()
    R = rigid_body([xyz[int(d.split(":")[0])] for d in nominal.dofs[::6]])
    assert np.abs((K - nominal.K_base) @ R).max() < 1e-6 * np.abs(K).max()  # the frame floats freely
    assert np.abs(nominal.K_base @ R[:, :3]).max() == pytest.approx(P.k_t)


def test_total_mass_and_member_counts(nominal):
    kinds = {}
    for e in nominal.elements:
        kinds.setdefault(e.tags[0], []).append(e.name)
    assert {k: len(v) for k, v in kinds.items()} == {"columns": 36, "beams": 48, "braces": 64, "base": 9,
                                                     "masses": 36}
    assert len({e.name for e in nominal.elements}) == len(nominal.elements) and len(nominal.dofs) == 270
    slabs = 4 * (4 * P.mass_corner + 4 * P.mass_edge + P.mass_centre)
    steel = P.rho * (36 * 3.5 * P.column_A + 48 * 6.0 * P.beam_A + 64 * np.hypot(6.0, 3.5) * P.brace_A)
    x = np.array([d.endswith(":ux") for d in nominal.dofs], dtype=float)
    assert x @ nominal.M @ x == pytest.approx(slabs + steel, rel=1e-12)
    assert 60e3 < slabs / 4 + steel / 4 < 100e3


def test_brace_names_geometry_and_tags(nominal):
    names = ft.brace_names()
    assert len(names) == len(set(names)) == 64 and names[:3] == ["S1F0B0a", "S1F0B0b", "S1F0B1a"]
    assert sorted(b for pair in ft.panels().values() for b in pair) == sorted(names) and len(ft.panels()) == 32
    xyz = ft.coordinates()
    by_name = {e.name: e for e in nominal.elements}
    for name in names:
        e = by_name[name]
        a, b = (int(e.dofs[0].split(":")[0]), int(e.dofs[3].split(":")[0]))
        s, f = int(name[1]), int(name[3])
        assert (a // 100, b // 100) == (s - 1, s) and set(e.tags) == {"braces", f"storey{s}", name[:6]}
        d = xyz[b] - xyz[a]
        assert np.isclose(np.linalg.norm(d), np.hypot(6.0, 3.5))
        assert d[1 if f in (0, 2) else 0] == 0.0  # the rod lies in its face
        if name[-1] == "a":
            assert d[0 if f in (0, 2) else 1] > 0  # "a" rises towards larger coordinates
    for pattern in ft.outside_patterns().values():
        ft.build(column_factors={n: v[0] for n, v in pattern.items()})  # every name exists


def test_lines_and_sensors_bracket_sixteen_modes(nominal, nominal_modes):
    f = nominal_modes[0]
    freqs = ft.lines()
    assert freqs.size == 400 and np.allclose(np.diff(freqs), np.diff(freqs)[0])
    assert freqs[0] == pytest.approx(0.5 * f[0], rel=0.05) and f[15] < freqs[-1] < f[16]
    assert all(label in nominal.dofs for label in ft.OUTPUTS + ft.INPUTS) and len(ft.OUTPUTS) == 16


def test_single_braces_shift_a_low_frequency(nominal, nominal_modes):
    f0 = nominal_modes[0][:12]
    index = {d: i for i, d in enumerate(nominal.dofs)}
    by_name = {e.name: e for e in nominal.elements}
    for name in ft.brace_names()[::3]:  # every third brace keeps the test quick
        e = by_name[name]
        ix = np.ix_([index[d] for d in e.dofs], [index[d] for d in e.dofs])
        for factor, need in ((0.0, 0.005), (0.5, 0.002)):
            K, M = nominal.K.copy(), nominal.M.copy()
            K[ix] -= (1 - factor) * e.K
            if factor == 0.0:
                M[ix] -= e.M
            f = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True, subset_by_index=[0, 11])) / (2 * np.pi)
            assert np.max(np.abs(f / f0 - 1)) >= need, (name, factor)


def test_modal_superposition_equals_direct_solve(nominal, nominal_modes):
    f, phi = nominal_modes
    zeta = np.linspace(0.01, 0.02, f.size)
    w_k = 2 * np.pi * f
    C = nominal.M @ phi @ np.diag(2 * zeta * w_k) @ phi.T @ nominal.M
    rows = np.array([nominal.dofs.index(o) for o in ft.OUTPUTS])
    cols = np.array([nominal.dofs.index(i) for i in ft.INPUTS])
    freqs = np.array([2.5, f[0], 11.0, f[10], 26.0])
    H = ft.accelerance(f, phi, zeta, freqs, rows, cols)
    for j, fr in enumerate(freqs):
        w = 2 * np.pi * fr
        B = np.zeros((len(nominal.dofs), cols.size))
        B[cols, np.arange(cols.size)] = 1.0
        X = np.linalg.solve(nominal.K + 1j * w * C - w**2 * nominal.M, B)
        np.testing.assert_allclose(H[j], -w**2 * X[rows], rtol=1e-7, atol=1e-9 * np.abs(H[j]).max())


def test_as_built_draws():
    a, b = ft.as_built(3), ft.as_built(3)
    assert a.stiffness == b.stiffness and a.k_t == b.k_t and np.array_equal(a.zeta, b.zeta)
    braces = np.array([a.stiffness[n] for n in ft.brace_names()])
    assert 0.03 < braces.std() < 0.11 and np.abs(braces.mean() - 1) < 0.05
    k_ts = [ft.as_built(r).k_t for r in range(6)]
    assert all(2e8 <= k <= 5e9 for k in k_ts) and len(set(k_ts)) == 6
    assert a.zeta.size == 270 and a.zeta.min() >= 0.01 and a.zeta.max() <= 0.02


def test_measure_noise_free_is_exact_and_deterministic():
    ab = ft.as_built(1)
    freqs, outputs, inputs, H = ft.measure(ab, None, 2, 5, noise=0.0, temperature_std=0.0, damping_std=0.0)
    model = ab.model()
    f, phi = ft.modes(model.K, model.M)
    rows = np.array([model.dofs.index(o) for o in outputs])
    cols = np.array([model.dofs.index(i) for i in inputs])
    exact = ft.accelerance(f, phi, ab.zeta, freqs, rows, cols)
    assert H.shape == (2, 400, 16, 2)
    assert np.abs(H - exact).max() < 1e-8 * np.abs(exact).max()
    again = ft.measure(ab, None, 1, 5, noise=0.0, temperature_std=0.0, damping_std=0.0)[3]
    assert np.array_equal(again[0], H[0])


def test_h1_unbiased_with_the_stated_noise_level():
    ab, noise, n_avg, n_sets = ft.as_built(2), 0.05, 10, 12
    freqs, outputs, inputs, H = ft.measure(ab, {"S3F2B1a": (0.5, 1.0)}, n_sets, 9, noise=noise, n_avg=n_avg,
                                           temperature_std=0.0, damping_std=0.0)
    truth = ft.measure(ab, {"S3F2B1a": (0.5, 1.0)}, 1, 9, noise=0.0, temperature_std=0.0, damping_std=0.0)[3][0]
    model = ab.model()
    f, phi = ft.modes(model.K, model.M)
    H0 = ft.accelerance(f, phi, ab.zeta, freqs, [model.dofs.index(o) for o in outputs],
                        [model.dofs.index(i) for i in inputs])
    sigma = noise * np.sqrt(np.mean(np.sum(np.abs(H0) ** 2, axis=2), axis=0))  # per output channel
    err = (H - truth) / sigma[None, None, :, None]
    # complex Wishart: E[(S_FF^-1)_ii] = 1 / (n_avg - n_in), so E|err|^2 = 1 / (n_avg - 2)
    assert np.mean(np.abs(err) ** 2) * (n_avg - 2) == pytest.approx(1.0, rel=0.05)
    z = err.mean(axis=0) / np.sqrt(np.mean(np.abs(err) ** 2) / n_sets)
    assert abs(z.real.mean()) < 0.05 and abs(z.imag.mean()) < 0.05
    assert np.mean(np.abs(z) > 4) < 1e-3


def test_set_uff_round_trip(tmp_path):
    pyuff = pytest.importorskip("pyuff")
    rng = np.random.default_rng(4)
    freqs = ft.lines()
    H = rng.standard_normal((400, 16, 2)) + 1j * rng.standard_normal((400, 16, 2))
    path = ft.write_set_uff(tmp_path, freqs, list(ft.OUTPUTS), list(ft.INPUTS), H)
    records = pyuff.UFF(str(path)).read_sets()
    assert len(records) == 32
    r = records[3]  # output 101:uy, input 423:uy
    assert (r["rsp_node"], r["rsp_dir"], r["ref_node"], r["ref_dir"]) == (101, 2, 423, 2)
    assert (r["func_type"], r["ordinate_spec_data_type"], r["orddenom_spec_data_type"]) == (4, 12, 13)
    assert np.array_equal(r["x"], freqs) and np.array_equal(r["data"], H[:, 1, 1])


def test_npz_layout(tmp_path, nominal):
    freqs, outputs, inputs = ft.write_frfdd_matrices(tmp_path / "frame.npz")
    with np.load(tmp_path / "frame.npz", allow_pickle=False) as data:
        assert np.array_equal(data["K"], nominal.K) and list(data["dofs"]) == nominal.dofs
        names, tags = list(data["element_names"]), list(data["element_tags"])
        assert len(names) == 193 and tags[names.index("S1F0B0a")] == "braces;storey1;S1F0B0"
        index = {d: i for i, d in enumerate(nominal.dofs)}
        K, M = np.zeros_like(nominal.K), np.zeros_like(nominal.M)
        for k in range(len(names)):
            ix = [index[d] for d in data[f"element_dofs_{k}"]]
            K[np.ix_(ix, ix)] += data[f"element_K_{k}"]
            M[np.ix_(ix, ix)] += data[f"element_M_{k}"]
        assert np.abs(K - data["K"]).max() <= 1e-12 * np.abs(K).max()
        assert np.abs(M - data["M"]).max() <= 1e-12 * np.abs(M).max()
    assert freqs.size == 400 and outputs == list(ft.OUTPUTS) and inputs == ["401:ux", "423:uy"]


def test_one_element_per_member_is_accurate_in_the_band(nominal_modes):
    # with two elements per member the beams need their slab-restrained torsion (else local
    # St-Venant torsion modes of the open sections appear near 14 Hz)
    fine = ft.build(dataclasses.replace(P, column_elements=2, beam_elements=2, beam_J=1e-4))
    f = np.sqrt(scipy.linalg.eigh(fine.K, fine.M, eigvals_only=True, subset_by_index=[0, 15])) / (2 * np.pi)
    np.testing.assert_allclose(nominal_modes[0][:16], f, rtol=3e-3)
