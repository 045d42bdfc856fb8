"""Raw time data in: H1 FRFs and multiple coherence from force and response time histories.

Welch averaging (:func:`scipy.signal.csd`, :func:`scipy.signal.welch`) gives, per spectral line,
the one-sided cross- and auto-spectral matrices

* ``G_ff = E[f fᴴ]`` of the forces (``n_in × n_in``, N²/Hz),
* ``G_yf = E[y fᴴ]`` between responses and forces (``n_out × n_in``),
* ``G_yy,cc = E|y_c|²`` of each response,

and the H1 estimate ``H1 = G_yf G_ff⁻¹`` (a linear solve per line, never an inverse).  The
multiple coherence of output ``c`` with all inputs is ``γ²_c = (H1 G_ff H1ᴴ)_cc / G_yy,cc``:
the fraction of the response's power explained linearly by the forces.

With ``n_avg`` averages the standard random error of ``|H1|`` is about
``ε = sqrt((1 − γ²) / (2 n_avg γ²))`` (relative, single input; Bendat & Piersol).

Knows nothing of updating or catalogues; the result is a :class:`~frfdd.measure.MeasuredFRF`
that frfdd's detection takes like a measured set read from UFF files.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.signal

from frfdd.dofs import DofIndex, DofLike, format_dof
from frfdd.dynamics.response import FRF, QUANTITIES, check_frequencies
from frfdd.errors import ExcitationError, FrequencyGridError, TimeDataError
from frfdd.measure.data import MeasuredFRF

__all__ = ["DETRENDS", "MIN_FORCE_POWER", "ExcitationError", "TimeDataError", "h1_from_time", "random_error"]

#: Detrending of each segment before its FFT (as in :func:`scipy.signal.csd`).
DETRENDS: tuple = ("constant", "linear", False)

#: A force's power at a line below this fraction of its peak (over all lines) counts as no excitation.
MIN_FORCE_POWER: float = 1e-12

#: Requested lines closer than this fraction of the resolution to a Welch line are taken as that line.
_SNAP = 1e-6


def _channels(values, name: str, unit: str) -> np.ndarray:
    """``values`` as a real float array ``(n_samples, n_channels)`` (a 1-D array is one channel)."""
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError) as error:
        raise TimeDataError(f"{name} is not an array of numbers ({error})") from None
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise TimeDataError(f"{name} must be a 2-D array (n_samples, n_channels) in {unit}; got shape {arr.shape}")
    if np.iscomplexobj(arr):
        raise TimeDataError(f"{name} must be real-valued time histories in {unit}; got complex values")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise TimeDataError(f"{name} must hold real numbers in {unit}; got dtype {arr.dtype}")
    arr = arr.astype(float, copy=False)
    bad = ~np.isfinite(arr)
    if bad.any():
        rows, cols = np.nonzero(bad)
        raise TimeDataError(f"{name} holds {int(bad.sum())} NaN or infinite samples (first at sample {rows[0]}, "
                            f"channel {cols[0]}); every sample must be finite")
    return arr


def _labels(dofs: Sequence[DofLike], n: int, name: str, array_name: str, shape: tuple[int, int]) -> DofIndex:
    index = dofs if isinstance(dofs, DofIndex) else DofIndex([dofs] if isinstance(dofs, str) else dofs)
    if len(index) != n:
        hint = ""
        if shape[0] == len(index) and shape[1] != len(index):
            hint = f"; it looks like (n_channels, n_samples): pass {array_name}.T"
        raise TimeDataError(f"{name} has {len(index)} DOF labels but {array_name} has {n} channels (columns) "
                            f"in shape {shape}; give one label per column{hint}")
    return index


def random_error(coherence: np.ndarray, n_avg: int) -> np.ndarray:
    """Standard random error of ``|H1|``, relative: ``sqrt((1 − γ²) / (2 n_avg γ²))``.

    Parameters
    ----------
    coherence
        Multiple (or ordinary) coherence γ², any shape, in [0, 1].
    n_avg
        Number of averages.

    Returns
    -------
    numpy.ndarray
        Same shape as ``coherence``, dimensionless (``inf`` where γ² = 0).

    Examples
    --------
    >>> float(random_error(0.99, 100).round(5))
    0.00711
    """
    g = np.clip(np.asarray(coherence, dtype=float), 0.0, 1.0)
    with np.errstate(divide="ignore"):
        return np.sqrt((1.0 - g) / (2.0 * int(n_avg) * g))


def _line_list(lines_hz: np.ndarray, extra: np.ndarray | None = None, fmt: str = "{:.4g}") -> str:
    shown = [f"{f:.6g} Hz" if extra is None else f"{f:.6g} Hz ({fmt.format(extra[k])})"
             for k, f in enumerate(lines_hz[:8])]
    more = f" and {lines_hz.size - 8} more" if lines_hz.size > 8 else ""
    return ", ".join(shown) + more


def h1_from_time(forces, responses, fs: float, *, inputs: Sequence[DofLike], outputs: Sequence[DofLike],
                 nperseg: int, window="hann", overlap: float = 0.5, quantity: str = "accelerance",
                 freqs=None, band: tuple[float, float] | None = None, detrend="constant",
                 max_condition: float = 1e3) -> MeasuredFRF:
    """H1 FRFs and multiple coherence from force and response time histories (Welch averaging).

    Parameters
    ----------
    forces
        Force time histories, N, ``(n_samples, n_in)`` (a 1-D array is one input).
    responses
        Response time histories ``(n_samples, n_out)``, sampled with the forces: displacements in
        m, velocities in m/s or accelerations in m/s² according to ``quantity``.
    fs
        Sampling rate, Hz.
    inputs, outputs
        DOF labels (``"81:ux"`` or ``(81, "ux")``) of the force and response columns, in order.
    nperseg
        Samples per segment (the FFT length): the resolution is ``fs / nperseg`` Hz.
    window
        Window of each segment: a name or tuple for :func:`scipy.signal.get_window`, or an array of
        ``nperseg`` values.
    overlap
        Fraction of a segment shared with the next one, in [0, 1) (``floor(overlap · nperseg)``
        samples).
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``: what the responses measure.
    freqs
        Lines (Hz) to return instead of the Welch lines.  A line within a millionth of the
        resolution of a Welch line is that line; others are interpolated linearly in the spectral
        matrices (which keeps ``0 ≤ γ² ≤ 1``).  Lines above the highest Welch line (the Nyquist
        frequency ``fs / 2`` for an even ``nperseg``) are refused.
    band
        ``(fmin, fmax)``, Hz: keep the Welch lines in this band (instead of ``freqs``).  With
        neither, every Welch line except 0 Hz (removed by detrending) is returned.
    detrend
        ``"constant"``, ``"linear"`` or ``False``, applied to each segment.
    max_condition
        Largest condition number accepted for the forces' correlation matrix
        ``D^(-1/2) G_ff D^(-1/2)`` (``D`` its diagonal) at a line; for two inputs it is
        ``(1 + |γ|) / (1 − |γ|)`` with γ² their ordinary coherence, so 10³ refuses γ² > 0.996.

    Returns
    -------
    MeasuredFRF
        ``frf`` the H1 estimate (``n_freq, n_out, n_in``) in the SI unit of ``quantity``,
        ``coherence`` the multiple coherence ``(n_freq, n_out)``, ``n_avg`` the number of
        segments averaged, ``meta`` the settings (``fs``, ``nperseg``, ``noverlap``, ``window``,
        ``detrend``, ``resolution_hz``, ``n_samples``, ``interpolated_lines``).  With
        ``n_avg = n_in`` the coherence is 1 by construction; it means something for ``n_avg ≫ n_in``.

    Raises
    ------
    TimeDataError
        Arrays that are not 2-D real and finite, different numbers of samples, labels that do not
        match the columns, a channel without signal, ``fs ≤ 0``, ``nperseg`` outside
        ``[2, n_samples]``, ``overlap`` outside [0, 1), an unknown window, detrend or quantity, or
        fewer averages than inputs.
    ExcitationError
        Lines where a force has no power or the forces are correlated (ill-conditioned ``G_ff``);
        the message names the lines.
    FrequencyGridError
        ``freqs`` not increasing, negative, or above the highest Welch line; an empty ``band``.

    Examples
    --------
    A mass of 2 kg on a soft spring, well above its resonance, is a mass line: accelerance 1/m.

    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> f = rng.standard_normal((8192, 1))
    >>> a = f / 2.0 + 1e-3 * rng.standard_normal((8192, 1))
    >>> est = h1_from_time(f, a, 1000.0, inputs=["1:ux"], outputs=["1:ux"], nperseg=512)
    >>> est.n_avg, est.frf.quantity
    (31, 'accelerance')
    >>> bool(np.allclose(est.frf.data[:, 0, 0], 0.5, rtol=1e-2)), bool(est.coherence.min() > 0.999)
    (True, True)
    """
    if not isinstance(quantity, str) or quantity not in QUANTITIES:
        raise TimeDataError(f"quantity must be one of {sorted(QUANTITIES)}, got {quantity!r}")
    f = _channels(forces, "forces", "N")
    y = _channels(responses, "responses", {"receptance": "m", "mobility": "m/s"}.get(quantity, "m/s²"))
    n_samples, n_in = f.shape
    n_out = y.shape[1]
    in_index = _labels(inputs, n_in, "inputs", "forces", f.shape)
    out_index = _labels(outputs, n_out, "outputs", "responses", y.shape)
    if y.shape[0] != n_samples:
        raise TimeDataError(f"forces have {n_samples} samples but responses {y.shape[0]}; both must be sampled "
                            f"together, (n_samples, n_channels) with the same n_samples")
    if isinstance(fs, (bool, np.bool_)) or not isinstance(fs, (int, float, np.integer, np.floating)) \
            or not math.isfinite(fs) or fs <= 0:
        raise TimeDataError(f"fs (sampling rate) must be a finite number of Hz > 0, got {fs!r}")
    fs = float(fs)
    if isinstance(nperseg, (bool, np.bool_)) or not isinstance(nperseg, (int, np.integer)) \
            or not 2 <= nperseg <= n_samples:
        raise TimeDataError(f"nperseg must be an integer in [2, n_samples = {n_samples}], got {nperseg!r}")
    nperseg = int(nperseg)
    if isinstance(overlap, (bool, np.bool_)) or not isinstance(overlap, (int, float, np.integer, np.floating)) \
            or not 0.0 <= overlap < 1.0:
        raise TimeDataError(f"overlap must be a fraction in [0, 1), got {overlap!r}")
    if not (detrend is False or (isinstance(detrend, str) and detrend in DETRENDS)):
        raise TimeDataError(f"detrend must be one of {DETRENDS}, got {detrend!r}")
    if not (isinstance(max_condition, (int, float, np.integer, np.floating)) and max_condition >= 1):
        raise TimeDataError(f"max_condition must be a number ≥ 1, got {max_condition!r}")
    if freqs is not None and band is not None:
        raise TimeDataError("give either freqs (lines to interpolate onto) or band (Welch lines to keep), not both")
    win = _window(window, nperseg)
    noverlap = min(math.floor(overlap * nperseg), nperseg - 1)
    step = nperseg - noverlap
    n_avg = 1 + (n_samples - nperseg) // step
    if n_avg < n_in:
        raise TimeDataError(
            f"{n_avg} segments of nperseg = {nperseg} with overlap {overlap:g} in {n_samples} samples cannot "
            f"resolve {n_in} inputs: need n_avg ≥ n_in = {n_in} (shorter nperseg, more overlap or longer records)")
    for arr, index, name in ((f, in_index, "forces"), (y, out_index, "responses")):
        flat = np.ptp(arr, axis=0) == 0
        if flat.any():
            c = int(np.flatnonzero(flat)[0])
            raise TimeDataError(f"{name} channel {c} ({format_dof(index[c])}) is constant: it has no signal")

    grid = np.fft.rfftfreq(nperseg, d=1.0 / fs)
    settings = {"fs": fs, "window": win, "nperseg": nperseg, "noverlap": noverlap, "detrend": detrend,
                "return_onesided": True, "scaling": "density", "average": "mean"}
    g_ff = np.empty((grid.size, n_in, n_in), dtype=complex)
    g_yf = np.empty((grid.size, n_out, n_in), dtype=complex)
    g_yy = np.empty((grid.size, n_out))
    for i in range(n_in):
        g_ff[:, i, i] = scipy.signal.welch(f[:, i], **settings)[1]
        for j in range(i + 1, n_in):
            g_ff[:, i, j] = scipy.signal.csd(f[:, j], f[:, i], **settings)[1]  # E[f_i f_j*]
            g_ff[:, j, i] = g_ff[:, i, j].conj()
        for c in range(n_out):
            g_yf[:, c, i] = scipy.signal.csd(f[:, i], y[:, c], **settings)[1]  # E[y_c f_i*]
    for c in range(n_out):
        g_yy[:, c] = scipy.signal.welch(y[:, c], **settings)[1]
    peak_force = np.einsum("fii->fi", g_ff).real.max(axis=0)

    lines, g_ff, g_yf, g_yy, n_interp = _select(grid, fs, nperseg, freqs, band, g_ff, g_yf, g_yy)

    power = np.einsum("fii->fi", g_ff).real
    dead = power <= MIN_FORCE_POWER * peak_force[None, :]
    if dead.any():
        i = int(np.flatnonzero(dead.any(axis=0))[0])
        where = lines[dead[:, i]]
        raise ExcitationError(
            f"force {format_dof(in_index[i])} has no power (below {MIN_FORCE_POWER:g} of its peak) at {where.size} "
            f"line(s): {_line_list(where)}; choose freqs or band within the excited band")
    scale = 1.0 / np.sqrt(power)
    correlation = g_ff * scale[:, :, None] * scale[:, None, :]
    eig = np.linalg.eigvalsh(correlation)
    with np.errstate(divide="ignore"):
        condition = np.where(eig[:, 0] > 0, eig[:, -1] / np.where(eig[:, 0] > 0, eig[:, 0], 1.0), np.inf)
    bad = condition > max_condition
    if bad.any():
        raise ExcitationError(
            f"the forces {in_index.labels} are correlated (condition number of their correlation matrix above "
            f"max_condition = {max_condition:g}) at {int(bad.sum())} line(s): "
            f"{_line_list(lines[bad], condition[bad], '{:.3g}')}; H1 needs independent inputs there")

    # H1 = G_yf G_ff⁻¹ per line: solve G_ffᵀ H1ᵀ = G_yfᵀ
    h1 = np.linalg.solve(g_ff.transpose(0, 2, 1), g_yf.transpose(0, 2, 1)).transpose(0, 2, 1)
    explained = np.einsum("foi,fij,foj->fo", h1, g_ff, h1.conj()).real
    coherence = np.where(g_yy > 0, explained / np.where(g_yy > 0, g_yy, 1.0), 0.0)
    meta = {"source": "time histories", "fs": fs, "nperseg": nperseg, "noverlap": noverlap,
            "window": window if isinstance(window, str) else repr(window) if isinstance(window, tuple) else "array",
            "detrend": detrend, "resolution_hz": fs / nperseg, "n_samples": n_samples,
            "interpolated_lines": n_interp}
    return MeasuredFRF(FRF(lines, h1, out_index, in_index, quantity), coherence, n_avg=n_avg, meta=meta)


def _window(window, nperseg: int) -> np.ndarray:
    if isinstance(window, (str, tuple)):
        try:
            return scipy.signal.get_window(window, nperseg)
        except (ValueError, TypeError) as error:
            raise TimeDataError(f"window {window!r} is not a scipy.signal.get_window name or tuple, e.g. 'hann', "
                                f"'hamming', ('tukey', 0.25) ({error})") from None
    try:
        win = np.asarray(window, dtype=float)
    except (TypeError, ValueError):
        raise TimeDataError(f"window must be a name, a tuple or an array of nperseg = {nperseg} numbers, "
                            f"got {window!r}") from None
    if win.shape != (nperseg,) or not np.all(np.isfinite(win)) or not np.any(win):
        raise TimeDataError(f"a window array must hold nperseg = {nperseg} finite values, not all zero; "
                            f"got shape {win.shape}")
    return win


def _select(grid: np.ndarray, fs: float, nperseg: int, freqs, band, g_ff, g_yf, g_yy):
    """The lines asked for and the spectral matrices on them (linear interpolation between Welch lines)."""
    if band is not None:
        try:
            fmin, fmax = (float(b) for b in band)
        except (TypeError, ValueError):
            raise FrequencyGridError(f"band must be (fmin, fmax) in Hz, got {band!r}") from None
        keep = (grid >= fmin) & (grid <= fmax)
        if not keep.any():
            raise FrequencyGridError(f"band {fmin:g}–{fmax:g} Hz holds no Welch line (resolution {fs / nperseg:g} Hz, "
                                     f"lines 0–{grid[-1]:g} Hz)")
        return grid[keep], g_ff[keep], g_yf[keep], g_yy[keep], 0
    if freqs is None:
        return grid[1:], g_ff[1:], g_yf[1:], g_yy[1:], 0
    lines = check_frequencies(freqs)
    top = grid[-1]
    above = lines > top * (1 + 1e-12)
    if above.any():
        raise FrequencyGridError(
            f"freqs holds {int(above.sum())} line(s) above the highest Welch line {top:g} Hz (Nyquist fs / 2 = "
            f"{fs / 2:g} Hz), e.g. {lines[above][0]:g} Hz; valid lines are 0–{top:g} Hz")
    position = np.clip(lines * nperseg / fs, 0.0, grid.size - 1.0)
    nearest = np.rint(position)
    snap = np.abs(position - nearest) <= _SNAP
    position = np.where(snap, nearest, position)
    lo = np.minimum(np.floor(position).astype(int), grid.size - 2) if grid.size > 1 else np.zeros(lines.size, int)
    w = position - lo
    hi = np.minimum(lo + 1, grid.size - 1)

    def at(g: np.ndarray) -> np.ndarray:
        shape = (-1,) + (1,) * (g.ndim - 1)
        return g[lo] * (1.0 - w).reshape(shape) + g[hi] * w.reshape(shape)

    return lines, at(g_ff), at(g_yf), at(g_yy), int(np.count_nonzero(~snap))
