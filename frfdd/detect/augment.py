"""Training data for the pattern classifier: catalogue FRFs with applied variability.

Two effects of a real test are applied to each catalogue case, with their own seeds:

* *temperature*: all moduli × (1 + δ), δ ~ N(0, ``modulus_std``²).  With mass unchanged the
  accelerance of a stiffness-scaled structure is the same curve on a stretched axis,
  ``A(f; (1+δ)K) = A(f/√(1+δ); K)``, applied by interpolating ``log10|A|``;
* *sensor noise*: ``log10|A|`` perturbed per line by the relative error of an H1 estimate,
  ``σ_rel = noise · RMS_c / (√n_avg · |A_c(f)|)`` (largest at antiresonances), where
  ``RMS_c`` is the RMS over lines of output ``c``'s response to unit inputs in the undamaged
  case.  (The spec's measurement noise model.)

Member-by-member scatter (re-assembly), joint and base variability are not applied: they need the
model, not the FRFs.  The truss study's default training data are variants of the updated model
(:mod:`frfdd.variants`); this augmentation stays as its ``training = "frf"`` option.
"""

from __future__ import annotations

import numpy as np

__all__ = ["augment_log_magnitudes"]


def augment_log_magnitudes(data: np.ndarray, freqs: np.ndarray, n_per_case: int, rng: np.random.Generator, *,
                           modulus_std: float = 0.002, noise: float = 0.01, n_avg: int = 20,
                           undamaged_index: int = 0) -> np.ndarray:
    """``n_per_case`` variants of every case's ``log10|H|``.

    Parameters
    ----------
    data
        Catalogue FRFs ``(n_case, n_freq, n_out, n_in)`` (accelerances).
    freqs
        Their lines, Hz.
    n_per_case
        Variants per case.
    rng
        Random generator (a seed independent of the test sets').
    modulus_std, noise, n_avg
        Variability, as above.
    undamaged_index
        Case whose response sets the noise scale.

    Returns
    -------
    numpy.ndarray
        ``(n_case, n_per_case, n_freq, n_out, n_in)`` log-magnitudes.
    """
    n_case, n_freq, n_out, n_in = data.shape
    magnitude = np.abs(data)
    logs = np.log10(magnitude)
    rms = np.sqrt(np.mean(np.sum(magnitude[undamaged_index] ** 2, axis=2), axis=0))  # (n_out,)
    out = np.empty((n_case, n_per_case, n_freq, n_out, n_in))
    flat = logs.reshape(n_case, n_freq, -1)
    cases = np.arange(n_case)[:, None]
    line_index = np.arange(n_freq, dtype=float)
    for k in range(n_per_case):
        delta = modulus_std * rng.standard_normal(n_case)
        # one stretch per case for all its FRFs: linear interpolation weights shared by the columns
        position = np.interp(freqs[None, :] / np.sqrt(1.0 + delta[:, None]), freqs, line_index)
        left = np.minimum(position.astype(int), n_freq - 2)
        weight = (position - left)[:, :, None]
        stretched = (1.0 - weight) * flat[cases, left] + weight * flat[cases, left + 1]
        out[:, k] = stretched.reshape(n_case, n_freq, n_out, n_in)
        sigma = noise * rms[None, None, :, None] / (np.sqrt(n_avg) * 10.0 ** out[:, k])
        out[:, k] += np.log10(np.abs(1.0 + sigma * (rng.standard_normal(sigma.shape)
                                                     + 1j * rng.standard_normal(sigma.shape)) / np.sqrt(2.0)))
    return out
