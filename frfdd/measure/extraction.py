"""Modal and antiresonance extraction from measured FRFs.

Natural frequencies and damping come from a local multi-FRF fit: candidate peaks of
the singular values of the FRF matrix (CMIF) are grouped into windows, and in each
window all FRFs are fitted at once with common poles,

    H_j(ω)/(−ω²) ≈ Σ_r R_jr / (ω_r² − ω² + 2iζ_r ω_r ω) + C_j + D_j/ω²     (receptance form),

the residues and residual terms solved linearly for given poles (variable projection) and
the poles by nonlinear least squares.  This places frequencies far inside the line
spacing and separates close modes that different inputs excite.  Antiresonances are the
minima of ``|H|``, refined by a local quadratic fit of ``|H|²``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.signal

from frfdd.dynamics.response import FRF, TWO_PI, modal_inverse
from frfdd.parallel import single_blas_thread
from frfdd.errors import FrequencyGridError

__all__ = ["IdentifiedMode", "IdentifiedAntiresonance", "identify_modes", "identify_antiresonances",
           "cmif_peaks"]



@dataclass(frozen=True)
class IdentifiedMode:
    """A mode identified from measured FRFs.

    Attributes
    ----------
    freq, zeta
        Natural frequency (Hz) and viscous damping ratio.
    freq_std, zeta_std
        Standard deviations from the fit's covariance (Hz, ratio).
    residues
        Complex receptance residues ``(n_out, n_in)``, m/N·rad²/s² (mode shape × participation).
    fit_error
        Relative RMS misfit of the window fit.
    quality
        ``"good"`` or ``"poor"`` (misfit above 20 %, a pole at the window edge, or damping at a
        bound of the fit, 1e-4 or 0.2).
    """

    freq: float
    zeta: float
    freq_std: float
    zeta_std: float
    residues: np.ndarray
    fit_error: float
    quality: str

    def shape(self, input_index: int | None = None) -> np.ndarray:
        """Real mode shape at the outputs from the residues of one input column (default: the
        column with the largest residues), scaled to unit largest entry."""
        column = int(np.argmax(np.abs(self.residues).sum(axis=0))) if input_index is None else input_index
        r = self.residues[:, column]
        phase = np.exp(-1j * np.angle(r[np.argmax(np.abs(r))]))
        real = (r * phase).real
        return real / np.abs(real).max()


@dataclass(frozen=True)
class IdentifiedAntiresonance:
    """An antiresonance identified as a minimum of ``|H|``.

    Attributes
    ----------
    freq, freq_std
        Hz.
    output, input
        The FRF.
    depth
        ``log10`` of the median ``|H|`` of the surrounding lines over the minimum (decades).
    coherence
        Multiple coherence of the output at the minimum (1 when not known).
    quality
        ``"good"``, or ``"poor"`` for a shallow dip, a failed refinement or low coherence.
    """

    freq: float
    freq_std: float
    output: str
    input: str
    depth: float
    coherence: float
    quality: str


def cmif_peaks(frf: FRF, min_prominence: float = 0.15, second_ratio: float = 0.1, near_lines: int = 3) -> np.ndarray:
    """Candidate natural frequencies (Hz): peaks of the singular values of ``H`` at each line.

    Peaks of the first singular value are taken with a prominence of at least
    ``min_prominence`` decades; peaks of the second where it also reaches ``second_ratio`` of
    the first and lie within ``near_lines`` of a peak of the first (a second mode that another
    input excites near the same frequency).  Returns
    line indices, ascending; a line appears twice when both singular values peak there.
    """
    sv = np.linalg.svd(frf.data, compute_uv=False)  # (n_freq, min(n_out, n_in))
    log_sv = np.log10(np.maximum(sv, 1e-300))
    found: list[int] = []
    first: np.ndarray = np.zeros(0, dtype=int)
    for k in range(sv.shape[1]):
        peaks, _ = scipy.signal.find_peaks(log_sv[:, k], prominence=min_prominence)
        if k == 0:
            first = peaks
        else:
            # a lower singular value also peaks where the first one dips between two modes:
            # only its peaks next to a peak of the first one reveal a second, close mode
            near = np.array([first.size > 0 and np.min(np.abs(first - p)) <= near_lines for p in peaks], dtype=bool)
            peaks = peaks[near] if peaks.size else peaks
            peaks = peaks[sv[peaks, k] >= second_ratio * sv[peaks, 0]]
        found.extend(peaks.tolist())
    # A line may appear twice: two modes closer than the line spacing, one per singular value.
    return np.array(sorted(found), dtype=int)


def _basis(omega: np.ndarray, wr: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    modes = modal_inverse(omega, wr**2, 2.0 * zeta * wr)
    return np.column_stack([modes, np.ones_like(omega), 1.0 / omega**2])


def _window_fit(omega: np.ndarray, data: np.ndarray, f0: np.ndarray, zeta0: float):
    """Fit poles in one window.  data: (n_lines, n_frf) receptance, scaled per FRF."""
    n = f0.size
    lo, hi = omega[0] / TWO_PI, omega[-1] / TWO_PI

    def residual(x):
        wr, zeta = TWO_PI * x[:n], np.exp(x[n:])
        B = _basis(omega, wr, zeta)
        coef, *_ = np.linalg.lstsq(B, data, rcond=None)
        r = (B @ coef - data).ravel()
        return np.concatenate([r.real, r.imag])

    x0 = np.concatenate([f0, np.full(n, np.log(zeta0))])
    lower = np.concatenate([np.full(n, lo), np.full(n, np.log(1e-4))])
    upper = np.concatenate([np.full(n, hi), np.full(n, np.log(0.2))])
    sol = scipy.optimize.least_squares(residual, np.clip(x0, lower + 1e-12, upper - 1e-12), bounds=(lower, upper),
                                       x_scale=np.concatenate([np.full(n, (hi - lo) / 10), np.ones(n)]))
    freqs, zeta = sol.x[:n], np.exp(sol.x[n:])
    B = _basis(omega, TWO_PI * freqs, zeta)
    coef, *_ = np.linalg.lstsq(B, data, rcond=None)
    dof = max(sol.fun.size - sol.x.size - 2 * coef.size, 1)
    s2 = float(sol.fun @ sol.fun) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
    except np.linalg.LinAlgError:
        cov = np.full((2 * n, 2 * n), np.inf)
    freq_std = np.sqrt(np.abs(np.diag(cov)[:n]))
    zeta_std = zeta * np.sqrt(np.abs(np.diag(cov)[n:]))
    misfit = float(np.linalg.norm(B @ coef - data) / np.linalg.norm(data))
    return freqs, zeta, freq_std, zeta_std, coef[:n], misfit


@single_blas_thread  # the identified values feed discrete decisions: the same for any thread count
def identify_modes(frf: FRF, *, fmin: float | None = None, fmax: float | None = None, min_prominence: float = 0.15,
                   second_ratio: float = 0.1, cluster_lines: int = 6, margin_lines: int = 6,
                   zeta0: float = 0.01) -> list[IdentifiedMode]:
    """Natural frequencies, damping ratios and residues from measured FRFs (any quantity).

    Parameters
    ----------
    frf
        Measured FRFs, ``(n_freq, n_out, n_in)``; all of them enter every fit.
    fmin, fmax
        Band to search, Hz (default: the grid).
    min_prominence, second_ratio
        Peak picking on the CMIF (see :func:`cmif_peaks`).
    cluster_lines
        Candidates closer than this many lines are fitted together.
    margin_lines
        Lines added on each side of a cluster for its window.
    zeta0
        Starting damping ratio.

    Returns
    -------
    list of IdentifiedMode
        Ascending in frequency.  Candidates that converge onto one pole are merged.
    """
    receptance = frf.to("receptance")
    freqs = receptance.freqs
    if freqs[0] <= 0:
        raise FrequencyGridError("identify_modes needs frequencies above 0 Hz")
    n_out, n_in = len(frf.outputs), len(frf.inputs)
    peaks = cmif_peaks(frf, min_prominence, second_ratio)
    band = np.ones(freqs.size, dtype=bool)
    if fmin is not None:
        band &= freqs >= fmin
    if fmax is not None:
        band &= freqs <= fmax
    peaks = peaks[band[peaks]]
    clusters: list[list[int]] = []
    for p in peaks:
        if clusters and p - clusters[-1][-1] <= cluster_lines:
            clusters[-1].append(int(p))
        else:
            clusters.append([int(p)])
    data_all = receptance.data.reshape(freqs.size, n_out * n_in)
    found: list[IdentifiedMode] = []
    spacing = freqs[1] - freqs[0] if freqs.size > 1 else 1.0
    for cluster in clusters:
        a = max(cluster[0] - margin_lines, 0)
        b = min(cluster[-1] + margin_lines, freqs.size - 1)
        omega = TWO_PI * freqs[a:b + 1]
        data = data_all[a:b + 1]
        scale = np.sqrt(np.mean(np.abs(data) ** 2, axis=0))
        scale[scale == 0] = 1.0
        f0 = freqs[cluster].astype(float)
        if f0.size > 1:  # peaks on one line from two singular values: spread the starts
            for k in range(1, f0.size):
                if f0[k] <= f0[k - 1]:
                    f0[k] = f0[k - 1] + 0.3 * spacing
        fit = _window_fit(omega, data / scale, f0, zeta0)
        fr, zeta, fstd, zstd, coef, misfit = fit
        order = np.argsort(fr)
        kept: list[int] = []
        for k in order:
            if kept and abs(fr[k] - fr[kept[-1]]) < 0.05 * spacing:
                continue  # two starts converged onto one pole
            kept.append(int(k))
        if len(kept) < fr.size:
            fit = _window_fit(omega, data / scale, fr[kept], zeta0)
            fr, zeta, fstd, zstd, coef, misfit = fit
            kept = list(np.argsort(fr))
        edge = 0.5 * spacing
        for k in kept:
            residues = (coef[k] * scale).reshape(n_out, n_in)
            at_edge = fr[k] < freqs[a] + edge or fr[k] > freqs[b] - edge
            at_bound = not (1.01e-4 < zeta[k] < 0.199)
            quality = "good" if misfit <= 0.2 and not at_edge and not at_bound else "poor"
            found.append(IdentifiedMode(float(fr[k]), float(zeta[k]), float(fstd[k]), float(zstd[k]), residues,
                                        misfit, quality))
    return sorted(found, key=lambda m: m.freq)


@single_blas_thread
def identify_antiresonances(frf: FRF, output, input, *, coherence: np.ndarray | None = None,
                            fmin: float | None = None, fmax: float | None = None, min_depth: float = 0.3,
                            neighbourhood: int = 10, min_coherence: float = 0.5) -> list[IdentifiedAntiresonance]:
    """Antiresonances of one measured FRF: refined minima of ``|H|`` with a quality flag.

    Each local minimum is refined by a least-squares quadratic in frequency through ``|H|²``
    on the five lines around it (the shape of ``|H|²`` near a lightly damped zero); its
    standard deviation follows from that fit.  A minimum is ``"good"`` when it lies at least
    ``min_depth`` decades below the median of the ``neighbourhood`` lines on each side, the
    refinement is a true minimum inside its lines, and the coherence there is at least
    ``min_coherence``.

    Parameters
    ----------
    frf
        Measured FRFs (any quantity).
    output, input
        The FRF to search.
    coherence
        Multiple coherence of ``output`` over the lines (optional).
    fmin, fmax
        Band, Hz.

    Returns
    -------
    list of IdentifiedAntiresonance
        All minima, good and poor, ascending.
    """
    h = frf.get(output, input)
    freqs = frf.freqs
    out_label, in_label = frf.outputs[frf.outputs.index(output)], frf.inputs[frf.inputs.index(input)]
    out_text, in_text = f"{out_label[0]}:{out_label[1]}", f"{in_label[0]}:{in_label[1]}"
    log_mag = np.log10(np.maximum(np.abs(h), 1e-300))
    minima, _ = scipy.signal.find_peaks(-log_mag, prominence=0.5 * min_depth)
    found = []
    for k in minima:
        if k < 2 or k > freqs.size - 3:
            continue
        f = freqs[k]
        if (fmin is not None and f < fmin) or (fmax is not None and f > fmax):
            continue
        window = slice(k - 2, k + 3)
        x = freqs[window] - f
        y = np.abs(h[window]) ** 2
        A = np.column_stack([np.ones_like(x), x, x**2])
        coef, res, *_ = np.linalg.lstsq(A, y, rcond=None)
        refined_ok = coef[2] > 0
        if refined_ok:
            shift = -coef[1] / (2 * coef[2])
            refined_ok = abs(shift) <= 2.0 * (freqs[1] - freqs[0])
        if refined_ok:
            dof = max(x.size - 3, 1)
            resid = y - A @ coef
            cov = np.linalg.pinv(A.T @ A) * float(resid @ resid) / dof
            g = np.array([0.0, -1 / (2 * coef[2]), coef[1] / (2 * coef[2] ** 2)])
            std = float(np.sqrt(max(g @ cov @ g, 0.0)))
            freq = f + shift
        else:
            freq, std = f, (freqs[1] - freqs[0]) / np.sqrt(12)
        std = max(std, 1e-3 * (freqs[1] - freqs[0]))
        lo, hi = max(k - neighbourhood, 0), min(k + neighbourhood + 1, freqs.size)
        depth = float(np.median(log_mag[lo:hi]) - log_mag[k])
        coh = 1.0 if coherence is None else float(coherence[k])
        good = refined_ok and depth >= min_depth and coh >= min_coherence
        found.append(IdentifiedAntiresonance(float(freq), std, out_text, in_text, depth, coh,
                                             "good" if good else "poor"))
    return found
