"""Antiresonances (zeros) of undamped FRFs from reduced eigenproblems.

For a driving point ``H_pp`` the zeros are the eigenvalues of ``(K, M)`` with row
and column ``p`` removed (the structure grounded at ``p``); for a transfer FRF
``H_pq`` they are the eigenvalues of the non-symmetric pencil with row ``p`` and
column ``q`` removed, of which only the real positive ones are frequencies.
Zeros that coincide with a pole (a mode with ``φ_p = 0`` or ``φ_q = 0``) cancel
in the FRF and are reported apart, as are zero-frequency (rigid-body) zeros.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from frfdd.dofs import DofLike, format_dof, parse_dof
from frfdd.dynamics.modes import RIGID_BODY_RTOL, modes as compute_modes
from frfdd.system import System

__all__ = ["Antiresonances", "antiresonances", "COINCIDENCE_RTOL", "REAL_RTOL"]

TWO_PI = 2.0 * np.pi

#: A zero within this relative distance (in ω²) of a pole is a pole–zero cancellation.
COINCIDENCE_RTOL = 1e-7
#: A transfer zero counts as real when |Im λ| ≤ REAL_RTOL · |λ|.
REAL_RTOL = 1e-7


@dataclass(frozen=True)
class Antiresonances:
    """Antiresonant frequencies of one FRF.

    Attributes
    ----------
    freqs
        Antiresonances in the band, Hz, ascending.
    output, input
        The FRF, as ``"node:comp"`` labels.
    kind
        ``"driving point"`` or ``"transfer"``.
    band
        ``(fmin, fmax)``, Hz.
    n_rigid
        Zeros at 0 Hz (rigid-body motions of the reduced structure), reported as such.
    n_complex, n_negative, n_infinite
        Zeros of the transfer pencil that are complex, real negative, or infinite (none
        for a driving point): they are not antiresonances.
    cancelled
        Zeros that coincide with natural frequencies (pole–zero cancellations), Hz; the FRF
        shows neither a peak nor a dip there.
    n_outside
        Real positive zeros outside the band.
    """

    freqs: np.ndarray
    output: str
    input: str
    kind: str
    band: tuple[float, float]
    n_rigid: int = 0
    n_complex: int = 0
    n_negative: int = 0
    n_infinite: int = 0
    cancelled: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n_outside: int = 0

    @property
    def omega2(self) -> np.ndarray:
        """The antiresonances as ω², rad²/s²."""
        return (TWO_PI * self.freqs) ** 2

    def summary(self) -> str:
        """One line: how many zeros of each kind."""
        parts = [f"{self.freqs.size} antiresonances in {self.band[0]:g}–{self.band[1]:g} Hz"]
        for count, what in ((self.n_rigid, "at 0 Hz (rigid-body)"), (self.cancelled.size, "cancelled by poles"),
                            (self.n_complex, "complex"), (self.n_negative, "negative"),
                            (self.n_infinite, "infinite"), (self.n_outside, "real beyond the band")):
            if count:
                parts.append(f"{count} {what}")
        return f"H({self.output}, {self.input}): " + ", ".join(parts)


def antiresonances(system: System, output: DofLike, input: DofLike, fmin: float = 0.0,
                   fmax: float = np.inf) -> Antiresonances:
    """Antiresonant frequencies of the undamped FRF ``H(output, input)``.

    Parameters
    ----------
    system
        The system (dense eigenproblems of size ``n_dof − 1``).
    output, input
        Response and excitation DOFs; equal for a driving point.
    fmin, fmax
        Band, Hz.

    Returns
    -------
    Antiresonances

    Examples
    --------
    Two masses, spring k₁ to ground and k₂ between them: the driving-point FRF at mass 1
    vanishes at ω² = k₂/m₂.

    >>> import numpy as np
    >>> s = System(M=np.diag([1.0, 0.5]), K=[[300.0, -100.0], [-100.0, 100.0]], dofs=["1:ux", "2:ux"])
    >>> z = antiresonances(s, "1:ux", "1:ux")
    >>> bool(np.isclose(z.freqs[0], np.sqrt(100.0 / 0.5) / (2 * np.pi)))
    True
    """
    p, q = parse_dof(output), parse_dof(input)
    ip, iq = system.index(p), system.index(q)
    if not (fmin >= 0 and fmax > fmin):
        raise ValueError(f"antiresonances: band must satisfy 0 ≤ fmin < fmax, got ({fmin!r}, {fmax!r})")
    system.check_mass()
    K, M = system.K.toarray(), system.M.toarray()
    n = system.n_dof
    keep_rows = np.delete(np.arange(n), ip)
    keep_cols = np.delete(np.arange(n), iq)
    kr, mr = K[np.ix_(keep_rows, keep_cols)], M[np.ix_(keep_rows, keep_cols)]
    scale = np.abs(np.diag(K)).max() / np.abs(np.diag(M)).max()
    zero_tol = RIGID_BODY_RTOL * scale
    n_complex = n_negative = n_infinite = 0
    if ip == iq:
        kind = "driving point"
        lam = scipy.linalg.eigh(kr, mr, eigvals_only=True, driver="gvd", check_finite=False)
    else:
        kind = "transfer"
        alpha, beta = scipy.linalg.eig(kr, mr, right=False, homogeneous_eigvals=True, check_finite=False)
        finite = np.abs(beta) > 1e-12 * np.abs(alpha).max(initial=1.0) / scale
        n_infinite = int(np.count_nonzero(~finite))
        lam_c = alpha[finite] / beta[finite]
        real = np.abs(lam_c.imag) <= REAL_RTOL * np.maximum(np.abs(lam_c), zero_tol)
        n_complex = int(np.count_nonzero(~real))
        lam = np.sort(lam_c[real].real)
    rigid = np.abs(lam) <= zero_tol
    negative = lam < -zero_tol
    n_negative += int(np.count_nonzero(negative))
    positive = lam[~rigid & ~negative]
    poles = compute_modes(system, method="dense").omega2
    near = np.array([np.min(np.abs(poles - z)) <= COINCIDENCE_RTOL * z for z in positive], dtype=bool)
    zeros_hz = np.sqrt(positive[~near]) / TWO_PI
    in_band = (zeros_hz >= fmin) & (zeros_hz <= fmax)
    return Antiresonances(
        freqs=zeros_hz[in_band],
        output=format_dof(p),
        input=format_dof(q),
        kind=kind,
        band=(float(fmin), float(fmax)),
        n_rigid=int(np.count_nonzero(rigid)),
        n_complex=n_complex,
        n_negative=n_negative,
        n_infinite=n_infinite,
        cancelled=np.sqrt(positive[near]) / TWO_PI,
        n_outside=int(np.count_nonzero(~in_band)),
    )
