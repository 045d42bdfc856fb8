"""H1 from raw time histories: a 3-DOF mass–spring–damper chain simulated in the time domain.

The chain is driven at DOFs 1 and 3 by two independent random forces; the accelerations are
simulated by the exact first-order-hold discretisation of its state-space model
(:func:`scipy.signal.cont2discrete`), run mode by mode with :func:`scipy.signal.lfilter`.  The
estimate is compared with the exact accelerance ``−ω² (K − ω²M + iωC)⁻¹``.

Error bounds.  With ``n`` averages and multiple coherence γ², the relative random error of a
single-input ``|H1|`` is ``ε = sqrt((1 − γ²) / (2 n γ²))``.  For ``n_in`` inputs the error of an
output's row ``ΔH_c`` is measured in the force-weighted norm: ``E[ΔH_c G_ff ΔH_cᴴ] = n_in G_nn / n``
with ``G_nn = (1 − γ²) G_yy`` and ``H_c G_ff H_cᴴ = γ² G_yy``, so the relative error
``sqrt(ΔH_c G_ff ΔH_cᴴ / H_c G_ff H_cᴴ)`` has the RMS ``sqrt(2 n_in) ε``.  The sampled system is
not exactly the continuous one (the hold); that deterministic difference ``δ`` is computed from the
discrete model and added to the bound.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from frfdd.errors import FrequencyGridError, FrfddError
from frfdd.measure import (
    ExcitationError,
    MeasuredFRF,
    TimeDataError,
    h1_from_time,
    random_error,
)

FS = 1024.0  # Hz, about 50 times the highest mode (19.4 Hz)
NPERSEG = 32768  # resolution 1/32 Hz: 15 lines in the half-power band of the first mode
N_AVG = 40
INPUTS = ["1:ux", "3:ux"]
OUTPUTS = ["1:ux", "2:ux", "3:ux"]
FORCE_STD = np.array([10.0, 6.0])  # N
BAND = (2.0, 28.0)  # Hz, lines checked: away from 0 Hz and from the filtered top of the band
NOISE = 0.1  # output noise std / response std


def chain() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M, K, C (Rayleigh, about 5 % of critical) of a grounded 3-mass chain, and the force locations."""
    M = np.diag([1.0, 1.5, 0.8])
    k = np.array([4e3, 6e3, 5e3])
    K = np.array([[k[0] + k[1], -k[1], 0.0], [-k[1], k[1] + k[2], -k[2]], [0.0, -k[2], k[2]]])
    C = 2.35 * M + 6.6e-4 * K
    B = np.zeros((3, 2))
    B[0, 0] = B[2, 1] = 1.0
    return M, K, C, B


def state_space(fs: float):
    """Continuous and first-order-hold discrete models, outputs the three accelerations."""
    M, K, C, B = chain()
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    Bs = np.vstack([np.zeros_like(B), Minv @ B])
    Cs = np.hstack([-Minv @ K, -Minv @ C])
    Ds = Minv @ B
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, Bs, Cs, Ds), 1.0 / fs, method="foh")
    return Ad, Bd, Cd, Dd


def exact_accelerance(freqs: np.ndarray) -> np.ndarray:
    M, K, C, B = chain()
    return np.stack([-w**2 * np.linalg.solve(K - w**2 * M + 1j * w * C, B) for w in 2 * np.pi * freqs])


def sampled_accelerance(freqs: np.ndarray) -> np.ndarray:
    """FRF of the discrete model (what H1 of the sampled signals converges to)."""
    Ad, Bd, Cd, Dd = state_space(FS)
    z = np.exp(2j * np.pi * freqs / FS)
    return np.stack([Cd @ np.linalg.solve(zk * np.eye(Ad.shape[0]) - Ad, Bd) + Dd for zk in z])


def simulate(u: np.ndarray) -> np.ndarray:
    """Accelerations (m/s²) for forces ``u`` (N) sampled at FS: exact for linearly interpolated forces."""
    Ad, Bd, Cd, Dd = state_space(FS)
    mu, P = np.linalg.eig(Ad)  # three complex-conjugate pairs of modes: run one of each, take 2 Re
    upper = np.flatnonzero(mu.imag > 0)
    assert upper.size == 3
    drive = u @ np.linalg.solve(P, Bd)[upper].T
    modal = np.column_stack([scipy.signal.lfilter([0.0, 1.0], [1.0, -mu[j]], drive[:, k])
                             for k, j in enumerate(upper)])
    return 2.0 * (modal @ (Cd @ P)[:, upper].T).real + u @ Dd.T


@pytest.fixture(scope="module")
def run():
    """Forces, the response to each force alone, and independent unit noise (fixed seed)."""
    rng = np.random.default_rng(20240607)
    n = NPERSEG * (N_AVG + 1) // 2
    u = rng.standard_normal((n, 2)) * FORCE_STD
    parts = [simulate(np.column_stack([u[:, 0], np.zeros(n)])), simulate(np.column_stack([np.zeros(n), u[:, 1]]))]
    return u, parts, rng.standard_normal((n, 3))


def estimate(forces, responses, inputs=INPUTS) -> MeasuredFRF:
    return h1_from_time(forces, responses, FS, inputs=inputs, outputs=OUTPUTS, nperseg=NPERSEG, band=BAND)


def row_error(H1: np.ndarray, H: np.ndarray, g_ff: np.ndarray) -> np.ndarray:
    """Relative force-weighted error of each output's row, ``(n_freq, n_out)``."""
    d = H1 - H
    num = np.einsum("foi,ij,foj->fo", d, g_ff, d.conj()).real
    den = np.einsum("foi,ij,foj->fo", H, g_ff, H.conj()).real
    return np.sqrt(num / den)


def test_two_inputs_h1_matches_the_exact_frf_within_the_random_error(run):
    u, parts, noise = run
    y = parts[0] + parts[1]
    y = y + NOISE * y.std(axis=0) * noise
    est = estimate(u, y)
    assert est.n_avg == N_AVG and est.frf.quantity == "accelerance"
    assert est.frf.outputs.labels == OUTPUTS and est.frf.inputs.labels == INPUTS
    assert est.freqs[0] >= BAND[0] and est.freqs[-1] <= BAND[1]
    np.testing.assert_allclose(np.diff(est.freqs), FS / NPERSEG)
    H = exact_accelerance(est.freqs)
    g_ff = np.diag(FORCE_STD**2)
    rel = row_error(est.frf.data, H, g_ff)
    hold = row_error(sampled_accelerance(est.freqs), H, g_ff)  # deterministic: the sampled system
    assert hold.max() < 3e-3
    expected = np.sqrt(2 * len(INPUTS)) * random_error(est.coherence, est.n_avg)  # RMS of rel
    assert np.all(rel <= 5.0 * expected + 2.0 * hold), float(np.max(rel / (expected + hold)))  # 2.8 measured
    ratio = np.median(rel / expected)  # the bound is not loose: the theory predicts the error's size
    assert 0.6 < ratio < 1.6, ratio
    assert 0.005 < np.median(rel) < 0.05  # about 1.4 % at these 832 lines and 10 % noise


def test_single_input_magnitude_error_is_the_textbook_random_error(run):
    u, parts, noise = run
    y = parts[0] + NOISE * parts[0].std(axis=0) * noise
    est = estimate(u[:, :1], y, inputs=INPUTS[:1])
    H = exact_accelerance(est.freqs)[:, :, :1]
    hold = np.abs(sampled_accelerance(est.freqs)[:, :, :1] / H - 1.0)[:, :, 0]
    eps = random_error(est.coherence, est.n_avg)
    mag = np.abs(np.abs(est.frf.data[:, :, 0]) / np.abs(H[:, :, 0]) - 1.0)
    assert np.all(mag <= 5.0 * eps + 2.0 * hold), float(np.max(mag / (eps + hold)))  # 4.1 measured
    # |ΔH|/|H| is half-normal with standard deviation ε: median 0.674 ε
    assert 0.45 < np.median(mag / eps) < 0.95, np.median(mag / eps)


def test_coherence_is_close_to_one_without_noise(run):
    u, parts, _ = run
    est = estimate(u, parts[0] + parts[1])
    assert est.coherence.min() > 0.99  # leakage at the first resonance only
    assert np.median(est.coherence) > 0.9999
    H = exact_accelerance(est.freqs)
    rel = row_error(est.frf.data, H, np.diag(FORCE_STD**2))
    assert rel.max() < 0.03 and np.median(rel) < 3e-3


def test_lines_are_selected_or_interpolated(run):
    u, parts, _noise = run
    y = parts[0] + parts[1]
    n = 8 * 4096
    u, y = u[:n], y[:n]
    kwargs = {"inputs": INPUTS, "outputs": OUTPUTS, "nperseg": 4096}
    full = h1_from_time(u, y, FS, **kwargs)
    assert full.freqs[0] == FS / 4096 and full.freqs[-1] == FS / 2  # every line but 0 Hz
    picked = h1_from_time(u, y, FS, freqs=full.freqs[20:40], **kwargs)
    np.testing.assert_allclose(picked.frf.data, full.frf.data[20:40], rtol=1e-12)
    np.testing.assert_allclose(picked.coherence, full.coherence[20:40], rtol=1e-12)
    assert picked.meta["interpolated_lines"] == 0
    between = h1_from_time(u, y, FS, freqs=[25.1, 25.2, 25.3], **kwargs)
    assert between.meta["interpolated_lines"] == 3
    assert np.all((between.coherence >= 0) & (between.coherence <= 1))
    H = exact_accelerance(between.freqs)
    assert row_error(between.frf.data, H, np.diag(FORCE_STD**2)).max() < 0.03
    with pytest.raises(FrequencyGridError, match="Nyquist fs / 2 = 512 Hz"):
        h1_from_time(u, y, FS, freqs=[100.0, 600.0], **kwargs)
    with pytest.raises(TimeDataError, match="not both"):
        h1_from_time(u, y, FS, freqs=[100.0], band=(1.0, 2.0), **kwargs)
    with pytest.raises(FrequencyGridError, match="holds no Welch line"):
        h1_from_time(u, y, FS, band=(100.1, 100.2), **kwargs)


@pytest.fixture
def small():
    rng = np.random.default_rng(3)
    f = rng.standard_normal((4096, 2))
    y = f @ np.array([[1.0, 0.5, 0.2], [0.3, 1.0, 0.7]]) + 0.01 * rng.standard_normal((4096, 3))
    return f, y, {"inputs": INPUTS, "outputs": OUTPUTS, "nperseg": 256}


@pytest.mark.parametrize("change, match", [
    ({"forces": np.zeros((4, 4, 4))}, "forces must be a 2-D array"),
    ({"responses": np.ones((4000, 3))}, "forces have 4096 samples but responses 4000"),
    ({"fs": 0.0}, "fs .sampling rate. must be a finite number of Hz > 0, got 0.0"),
    ({"fs": float("nan")}, "fs .sampling rate."),
    ({"nperseg": 5000}, r"nperseg must be an integer in \[2, n_samples = 4096\], got 5000"),
    ({"nperseg": 1}, r"nperseg must be an integer in \[2"),
    ({"overlap": 1.0}, r"overlap must be a fraction in \[0, 1\)"),
    ({"quantity": "inertance"}, "quantity must be one of"),
    ({"window": "nosuchwindow"}, "window 'nosuchwindow' is not a scipy.signal.get_window name"),
    ({"window": np.ones(10)}, "a window array must hold nperseg = 256"),
    ({"detrend": "quadratic"}, "detrend must be one of"),
    ({"inputs": ["1:ux"]}, "inputs has 1 DOF labels but forces has 2 channels"),
    ({"outputs": ["1:ux", "2:ux"]}, "outputs has 2 DOF labels but responses has 3 channels"),
])
def test_bad_arguments_are_refused_naming_them(small, change, match):
    f, y, kwargs = small
    args = dict(forces=f, responses=y, fs=FS, **kwargs)
    args.update(change)
    with pytest.raises(TimeDataError, match=match) as info:
        h1_from_time(**args)
    assert isinstance(info.value, FrfddError) and isinstance(info.value, ValueError)


def test_transposed_arrays_get_a_hint(small):
    f, y, kwargs = small
    with pytest.raises(TimeDataError, match=r"pass forces\.T"):
        h1_from_time(f.T, y, FS, **kwargs)


def test_non_finite_or_constant_channels_are_refused(small):
    f, y, kwargs = small
    y = y.copy()
    y[100, 2] = np.nan
    with pytest.raises(TimeDataError, match="responses holds 1 NaN or infinite samples .first at sample 100, channel 2"):
        h1_from_time(f, y, FS, **kwargs)
    y[:, 2] = 1.0
    with pytest.raises(TimeDataError, match=r"responses channel 2 \(3:ux\) is constant"):
        h1_from_time(f, y, FS, **kwargs)


def test_too_few_averages_for_the_inputs(small):
    f, y, kwargs = small
    kwargs.update(nperseg=4096, overlap=0.0)
    with pytest.raises(TimeDataError, match="1 segments .* cannot resolve 2 inputs: need n_avg ≥ n_in = 2"):
        h1_from_time(f, y, FS, **kwargs)
    kwargs.update(nperseg=2048)  # exactly two segments: accepted, but two independent random inputs
    with pytest.raises(ExcitationError, match="correlated"):  # look correlated at some of the 129 lines
        h1_from_time(f, y, FS, **kwargs)
    assert h1_from_time(f, y, FS, max_condition=np.inf, **kwargs).n_avg == 2


def test_correlated_inputs_are_reported_at_their_lines(small):
    """The second force copies the first below about 100 Hz and is independent above."""
    f, y, kwargs = small
    rng = np.random.default_rng(5)
    high = scipy.signal.sosfilt(scipy.signal.butter(10, 150.0, "highpass", fs=FS, output="sos"),
                                rng.standard_normal(f.shape[0]))
    forces = np.column_stack([f[:, 0], 0.5 * f[:, 0] + high])
    with pytest.raises(ExcitationError, match=r"forces \['1:ux', '3:ux'\] are correlated") as info:
        h1_from_time(forces, y, FS, **kwargs)
    first = float(str(info.value).split("line(s): ")[1].split(" Hz")[0])
    assert first == FS / 256  # the first line listed is the lowest one
    assert "Hz (" in str(info.value)  # each with its condition number
    ok = h1_from_time(forces, y, FS, band=(250.0, 500.0), **kwargs)
    assert ok.freqs[0] >= 250.0
    with pytest.raises(ExcitationError, match="correlated"):
        h1_from_time(np.column_stack([f[:, 0], 2.0 * f[:, 0]]), y, FS, **kwargs)


def test_lines_without_force_are_reported():
    """A sine on a Welch line excites three lines of the Hann window and nothing else."""
    n, nperseg = 4096, 256
    t = np.arange(n) / FS
    line = 40 * FS / nperseg
    f = np.sin(2 * np.pi * line * t)[:, None]
    y = 0.5 * f
    with pytest.raises(ExcitationError, match="force 1:ux has no power .below 1e-12 of its peak. at"):
        h1_from_time(f, y, FS, inputs=["1:ux"], outputs=["1:ux"], nperseg=nperseg)
    est = h1_from_time(f, y, FS, inputs=["1:ux"], outputs=["1:ux"], nperseg=nperseg, freqs=[line])
    np.testing.assert_allclose(est.frf.data[:, 0, 0], 0.5, rtol=1e-10)
    np.testing.assert_allclose(est.coherence, 1.0, atol=1e-10)


def test_one_dimensional_arrays_are_one_channel_and_meta_is_recorded():
    rng = np.random.default_rng(11)
    f = rng.standard_normal(2048)
    y = 2.0 * f + 0.1 * rng.standard_normal(2048)
    est = h1_from_time(f, y, 500.0, inputs=["7:uz"], outputs=["8:uz"], nperseg=128, overlap=0.75,
                       window=("tukey", 0.25), quantity="mobility", detrend="linear")
    assert est.frf.shape == (64, 1, 1) and est.frf.quantity == "mobility"
    assert est.n_avg == 1 + (2048 - 128) // 32
    assert est.meta == {"source": "time histories", "fs": 500.0, "nperseg": 128, "noverlap": 96,
                        "window": "('tukey', 0.25)", "detrend": "linear", "resolution_hz": 500.0 / 128,
                        "n_samples": 2048, "interpolated_lines": 0}
    np.testing.assert_allclose(est.frf.data[:, 0, 0], 2.0, rtol=0.05)
