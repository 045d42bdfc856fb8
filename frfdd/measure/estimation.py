"""Simulated measurement: random multi-input excitation, sensor noise, H1 estimation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frfdd.errors import OptionError
__all__ = ["h1_estimate", "h1_estimate_sampled", "h1_draws", "h1_from_draws", "H1Draws", "noise_levels",
           "complex_normal"]


def complex_normal(rng: np.random.Generator, shape, std=1.0) -> np.ndarray:
    """Circular complex Gaussian samples with ``E|z|² = std²`` (std broadcast over the last axes)."""
    scale = np.asarray(std, dtype=float) / np.sqrt(2.0)
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) * scale


def noise_levels(H: np.ndarray, ratio: float) -> np.ndarray:
    """Noise std per output channel: ``ratio · RMS over lines of |H_c F|`` for unit-variance inputs.

    With independent unit-variance force spectra, ``E|H_c F|² = Σ_i |H_ci|²``, so the level is
    ``ratio · sqrt(mean_lines Σ_i |H_ci|²)``.

    Parameters
    ----------
    H
        Reference FRFs ``(n_freq, n_out, n_in)`` (the undamaged structure).
    ratio
        Noise-to-signal ratio ε.

    Returns
    -------
    numpy.ndarray
        ``(n_out,)``, in the unit of the response.
    """
    return ratio * np.sqrt(np.mean(np.sum(np.abs(H) ** 2, axis=2), axis=0))


def h1_estimate(H: np.ndarray, n_avg: int, noise_std: np.ndarray, rng: np.random.Generator
                ) -> tuple[np.ndarray, np.ndarray]:
    """The multi-input H1 estimate ``S_YF S_FF⁻¹`` from ``n_avg`` blocks of random excitation.

    Per block and line the inputs are independent unit-variance complex Gaussians ``F`` and the
    responses ``Y = H F + N`` with complex Gaussian noise of ``noise_std`` per output.

    Parameters
    ----------
    H
        True FRFs ``(n_freq, n_out, n_in)``.
    n_avg
        Blocks averaged (must be at least ``n_in``).
    noise_std
        ``(n_out,)`` noise std per output channel.
    rng
        The random generator (its seed is the caller's record).

    Returns
    -------
    H1, coherence
        Estimate ``(n_freq, n_out, n_in)`` and multiple coherence ``(n_freq, n_out)``.
    """
    n_freq, n_out, n_in = H.shape
    if n_avg < n_in:
        raise OptionError(f"n_avg = {n_avg} blocks cannot resolve {n_in} inputs (need at least {n_in})")
    F = complex_normal(rng, (n_freq, n_avg, n_in))
    N = complex_normal(rng, (n_freq, n_avg, n_out), noise_std)
    Y = np.einsum("foi,fbi->fbo", H, F) + N
    s_ff = np.einsum("fbi,fbj->fij", F, F.conj())  # Σ f fᴴ
    s_yf = np.einsum("fbo,fbj->foj", Y, F.conj())  # Σ y fᴴ
    s_yy = np.sum(np.abs(Y) ** 2, axis=1)
    H1 = np.linalg.solve(s_ff.transpose(0, 2, 1), s_yf.transpose(0, 2, 1)).transpose(0, 2, 1)  # S_yf S_ff⁻¹
    explained = np.einsum("foi,fij,foj->fo", H1, s_ff, H1.conj()).real
    coherence = np.where(s_yy > 0, explained / s_yy, 0.0)
    return H1, coherence


@dataclass(frozen=True)
class H1Draws:
    """The random parts of sampled H1 estimates (see :func:`h1_estimate_sampled`), unit noise.

    Attributes
    ----------
    L
        ``(..., n_freq, n_in, n_in)`` lower-triangular Bartlett factor of ``S_FF = L Lᴴ``.
    A
        ``(..., n_freq, n_out, n_in)`` the noise's component in the span of the forces, ``CN(0, 1)``.
    rest
        ``(..., n_freq, n_out)`` the rest of each output's noise power, ``Gamma(n_avg − n_in)``
        (``None``: not drawn, no coherence).
    """

    L: np.ndarray
    A: np.ndarray
    rest: np.ndarray | None

    @classmethod
    def stack(cls, draws: "list[H1Draws]") -> "H1Draws":
        """One batch of several sets' draws (a leading axis)."""
        rest = None if any(d.rest is None for d in draws) else np.stack([d.rest for d in draws])
        return cls(np.stack([d.L for d in draws]), np.stack([d.A for d in draws]), rest)


def h1_draws(rng: np.random.Generator, n_freq: int, n_out: int, n_in: int, n_avg: int, *,
             coherence: bool = True) -> H1Draws:
    """Draw one set's :class:`H1Draws` from ``rng`` (the order every sampled estimate of frfdd uses).

    ``coherence=False``: the noise powers that only the coherence needs (``rest``, the last
    draws) are not drawn; ``L`` and ``A``, and so the H1 estimate, are the same.

    Raises
    ------
    OptionError
        If ``n_avg < n_in`` (multi-input H1 needs a block per input at least).
    """
    if n_avg < n_in:
        raise OptionError(f"n_avg = {n_avg} blocks cannot resolve {n_in} inputs (need at least {n_in})")
    L = np.zeros((n_freq, n_in, n_in), dtype=complex)
    for j in range(n_in):
        L[:, j, j] = np.sqrt(rng.gamma(n_avg - j, 1.0, n_freq))
        for k in range(j):
            L[:, j, k] = complex_normal(rng, n_freq)
    A = complex_normal(rng, (n_freq, n_out, n_in))
    rest = rng.gamma(n_avg - n_in, 1.0, (n_freq, n_out)) if coherence else None
    return H1Draws(L, A, rest)


def h1_from_draws(H: np.ndarray, draws: H1Draws, noise_std: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H1 estimates and multiple coherences of true FRFs ``H`` ``(..., n_freq, n_out, n_in)`` from ``draws``.

    ``H1 = H + X`` with ``X L = σ A`` (the noise in the span of the forces, back-substituted over
    the inputs; ``L`` lower triangular with a real diagonal); with ``B = H L + σ A`` the output's
    spectrum is ``S_yy = ‖B‖² + σ² rest`` and the coherence ``‖B‖² / S_yy``.  Everything is
    elementwise over the (few) inputs, so a batch of sets gives each set exactly what it gives
    alone.  Coherence ``None`` for draws without ``rest`` (``h1_draws(..., coherence=False)``).
    The one H1 sampler of frfdd: the virtual rig's sets and the variants' are drawn through it.
    """
    sigma = np.asarray(noise_std, dtype=float)
    L, n_in = draws.L, H.shape[-1]
    X = np.empty(np.broadcast_shapes(H.shape, draws.A.shape), dtype=complex)
    for j in range(n_in - 1, -1, -1):  # back substitution X L = σ A over the inputs
        column = draws.A[..., j] * sigma
        for k in range(j + 1, n_in):
            column -= X[..., k] * L[..., None, k, j]
        column *= 1.0 / L[..., None, j, j].real
        X[..., j] = column
    coherence = None
    if draws.rest is not None:
        B = np.empty_like(X)
        for j in range(n_in):  # B = H L + σ A, L lower triangular: B_j = Σ_{k ≥ j} H_k L_kj
            column = draws.A[..., j] * sigma
            for k in range(n_in - 1, j - 1, -1):
                column = column + H[..., k] * L[..., None, k, j]
            B[..., j] = column
        explained = np.sum(B.real**2 + B.imag**2, axis=-1)
        s_yy = explained + sigma**2 * draws.rest
        coherence = np.where(s_yy > 0, explained / np.where(s_yy > 0, s_yy, 1.0), 0.0)
    X += H
    return X, coherence


def h1_estimate_sampled(H: np.ndarray, n_avg: int, noise_std: np.ndarray, rng: np.random.Generator
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Same distribution as :func:`h1_estimate`, drawn from the spectral matrices directly.

    The block simulation needs only three sums per line.  With ``F`` the ``n_avg × n_in`` forces
    and ``n_c`` the noise of output ``c``:

    * ``S_FF = Σ f fᴴ`` is complex Wishart (``n_avg`` degrees, identity): drawn by the Bartlett
      decomposition ``S_FF = L Lᴴ``, ``L`` lower triangular with ``|L_jj|² ~ Gamma(n_avg − j)``
      and off-diagonal ``CN(0, 1)``;
    * the noise's component in the span of the forces, ``a_c ~ CN(0, σ_c² I)``, gives
      ``S_nF = A Lᴴ``; the rest of ``|n_c|²`` is ``σ_c² Gamma(n_avg − n_in)``.

    Then ``H1 = H + S_nF S_FF⁻¹ = H + A L⁻¹``, and with ``B = H L + A`` the output's spectrum is
    ``S_yy = ‖B‖² + σ_c² Gamma(n_avg − n_in)`` and the explained part ``H1 S_FF H1ᴴ = ‖B‖²``, so
    the coherence is ``‖B‖² / S_yy`` — no solve and no product of spectral matrices.  About ten
    times fewer random draws than simulating the blocks.  The draws are :func:`h1_draws`, the
    arithmetic :func:`h1_from_draws` (which a batch of sets can share).
    """
    n_freq, n_out, n_in = H.shape
    return h1_from_draws(H, h1_draws(rng, n_freq, n_out, n_in, n_avg), noise_std)
