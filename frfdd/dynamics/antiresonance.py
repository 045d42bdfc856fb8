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
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from frfdd.dynamics.modes import modes as compute_modes
from frfdd.errors import FrequencyGridError, MatrixError
from frfdd.system import System

__all__ = ["Antiresonances", "AntiresonanceModes", "antiresonances", "antiresonance_modes", "COINCIDENCE_RTOL",
           "REAL_RTOL"]

TWO_PI = 2.0 * np.pi

#: A zero within this relative distance (in ω²) of a pole is a pole–zero cancellation.
COINCIDENCE_RTOL = 1e-7
#: A transfer zero counts as real when ``|Im λ| ≤ REAL_RTOL · |λ|``.
REAL_RTOL = 1e-7
#: A zero counts as 0 Hz when λ ≤ ZERO_RTOL · max(diag K)/max(diag M).
ZERO_RTOL = 1e-12
#: Couplings below this fraction of sqrt(|a_ii a_jj|) count as absent when finding decoupled sub-systems.
COUPLING_RTOL = 1e-13


def coupled_dofs(system: System, row: int) -> np.ndarray:
    """Rows of the sub-system that ``row`` belongs to: DOFs coupled to it through K or M (ascending).

    Structurally decoupled parts (the two bending planes of a straight beam, say) have exactly
    zero FRFs between them, and their modes cancel against their zeros in every FRF.
    """
    pattern = abs(system.K) / max(abs(system.K).max(), 1e-300) + abs(system.M) / max(abs(system.M).max(), 1e-300)
    pattern = sp.coo_matrix(pattern)
    diag = np.maximum(pattern.diagonal(), 1e-300)
    strong = pattern.data > COUPLING_RTOL * np.sqrt(diag[pattern.row] * diag[pattern.col])
    graph = sp.csr_matrix((np.ones(np.count_nonzero(strong)), (pattern.row[strong], pattern.col[strong])),
                          shape=pattern.shape)
    _, labels = connected_components(graph, directed=False)
    return np.flatnonzero(labels == labels[row])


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
        shows neither a peak nor a dip there.  Modes of sub-systems decoupled from the FRF's
        DOFs are left out of the problem altogether.
    n_reduced
        Size of the reduced pencil solved: the DOFs coupled to the FRF's, less one.  Every one of
        its eigenvalues is counted in exactly one of the fields above.
    identically_zero
        The output is decoupled from the input: the FRF is zero at every frequency and has
        no antiresonances.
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
    identically_zero: bool = False
    n_reduced: int = 0

    @property
    def omega2(self) -> np.ndarray:
        """The antiresonances as ω², rad²/s²."""
        return (TWO_PI * self.freqs) ** 2

    def summary(self) -> str:
        """One line: how many zeros of each kind."""
        if self.identically_zero:
            return f"H({self.output}, {self.input}): identically zero (output decoupled from input), no antiresonances"
        parts = [f"{self.freqs.size} antiresonances in {self.band[0]:g}–{self.band[1]:g} Hz"]
        for count, what in ((self.n_rigid, "at 0 Hz (rigid-body)"), (self.cancelled.size, "cancelled by poles"),
                            (self.n_complex, "complex"), (self.n_negative, "negative"),
                            (self.n_infinite, "infinite"), (self.n_outside, "real beyond the band")):
            if count:
                parts.append(f"{count} {what}")
        return f"H({self.output}, {self.input}): " + ", ".join(parts)


@dataclass(frozen=True)
class AntiresonanceModes:
    """Antiresonances with the eigenvectors of the reduced pencil (for sensitivities).

    Attributes
    ----------
    zeros
        The :class:`Antiresonances` summary.
    omega2
        Kept antiresonances as ω², rad²/s² (same order as ``zeros.freqs``).
    right, left
        Right and left eigenvectors, ``(len(rows), n_zeros)``: ``(K_pq − λ M_pq) x = 0``,
        ``yᵀ (K_pq − λ M_pq) = 0``; for a driving point ``left = right`` and ``xᵀ M_pp x = 1``.
    rows, cols
        System rows and columns kept in the reduced pencil (row p and column q removed).
    """

    zeros: Antiresonances
    omega2: np.ndarray
    right: np.ndarray
    left: np.ndarray
    rows: np.ndarray
    cols: np.ndarray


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
    return _solve(system, output, input, fmin, fmax, vectors=False).zeros


def antiresonance_modes(system: System, output: DofLike, input: DofLike, fmin: float = 0.0,
                        fmax: float = np.inf, *, poles: np.ndarray | None = None) -> AntiresonanceModes:
    """Like :func:`antiresonances`, with the reduced pencil's right and left eigenvectors.

    The eigenvalues come from the pencil alone (no QZ or LAPACK eigenvectors); the vectors of
    the kept zeros are its null vectors, found by two steps of inverse iteration on
    ``K_pq − λ M_pq`` (one LU each), so their cost grows with the zeros in the band only.

    Parameters
    ----------
    poles
        All eigenvalues ω² of ``system`` (rad²/s², e.g. ``modes(system).omega2`` from a dense
        solve), for the pole–zero check; computed here when not given or when the FRF's DOFs
        couple to only part of the system.
    """
    return _solve(system, output, input, fmin, fmax, vectors=True, poles=poles)


def _null_vectors(kr: np.ndarray, mr: np.ndarray, lam: np.ndarray, symmetric: bool) -> tuple[np.ndarray, np.ndarray]:
    """Right and left null vectors of ``kr − λ mr`` for each λ (inverse iteration, fixed start)."""
    n = kr.shape[0]
    start = np.cos(0.7 * np.arange(n) + 0.3)
    right = np.empty((n, lam.size))
    left = np.empty((n, lam.size))
    for k, value in enumerate(lam):
        # a shift of 1e-10 λ keeps the factor regular (an exact zero pivot would give inf) and
        # costs an error of ~1e-10 λ / gap in the vector
        a = kr - value * (1.0 + 1e-10) * mr
        lu = scipy.linalg.lu_factor(a, check_finite=False)
        for out, trans in ((right, 0), (left, 1)):
            if symmetric and trans:
                out[:, k] = right[:, k]
                continue
            v = start
            for _ in range(2):
                v = scipy.linalg.lu_solve(lu, v, trans=trans, check_finite=False)
                v = v / np.linalg.norm(v)
            if not np.all(np.isfinite(v)):  # singular to working precision: the SVD's null vector
                u, _, vt = np.linalg.svd(kr - value * mr)
                v = u[:, -1] if trans else vt[-1]
            out[:, k] = v
    return right, left


def _solve(system: System, output: DofLike, input: DofLike, fmin: float, fmax: float,
           vectors: bool, poles: np.ndarray | None = None) -> AntiresonanceModes:
    p, q = parse_dof(output), parse_dof(input)
    ip, iq = system.index(p), system.index(q)
    if not (fmin >= 0 and fmax > fmin):
        raise FrequencyGridError(f"antiresonances: the band must satisfy 0 ≤ fmin < fmax (Hz), got ({fmin!r}, {fmax!r})")
    system.check_mass()
    part = coupled_dofs(system, ip)
    if iq not in part:
        empty = np.zeros((system.n_dof - 1, 0))
        summary = Antiresonances(freqs=np.zeros(0), output=format_dof(p), input=format_dof(q),
                                 kind="driving point" if ip == iq else "transfer", band=(float(fmin), float(fmax)),
                                 identically_zero=True)
        return AntiresonanceModes(zeros=summary, omega2=np.zeros(0), right=empty, left=empty,
                                  rows=np.delete(np.arange(system.n_dof), ip), cols=np.delete(np.arange(system.n_dof), iq))
    K = system.K[part][:, part].toarray()
    M = system.M[part][:, part].toarray()
    n = part.size
    local_p, local_q = int(np.searchsorted(part, ip)), int(np.searchsorted(part, iq))
    local_rows = np.delete(np.arange(n), local_p)
    local_cols = np.delete(np.arange(n), local_q)
    rows, cols = part[local_rows], part[local_cols]
    kr, mr = K[np.ix_(local_rows, local_cols)], M[np.ix_(local_rows, local_cols)]
    scale = np.abs(np.diag(K)).max() / np.abs(np.diag(M)).max()
    zero_tol = ZERO_RTOL * scale
    n_complex = n_infinite = 0
    if ip == iq:
        kind = "driving point"
        lam = scipy.linalg.eigh(kr, mr, eigvals_only=True, driver="gvd", check_finite=False)
    else:
        kind = "transfer"
        alpha, beta = scipy.linalg.eig(kr, mr, right=False, homogeneous_eigvals=True, check_finite=False)
        finite = np.abs(beta) > 1e-12 * np.abs(alpha).max(initial=1.0) / scale
        n_infinite = int(np.count_nonzero(~finite))
        lam_c = np.where(finite, alpha / np.where(finite, beta, 1.0), np.inf)
        real = finite & (np.abs(lam_c.imag) <= REAL_RTOL * np.maximum(np.abs(lam_c), zero_tol))
        n_complex = int(np.count_nonzero(finite & ~real))
        lam = np.sort(lam_c[real].real, kind="stable")
    rigid = np.abs(lam) <= zero_tol
    negative = lam < -zero_tol
    positive = ~rigid & ~negative
    if poles is None or part.size != system.n_dof:
        poles = compute_modes(System(M=M, K=K, dofs=[system.dofs[i] for i in part]), method="dense").omega2
    elif np.size(poles) != system.n_dof:
        raise MatrixError(f"antiresonances: poles must hold all {system.n_dof} eigenvalues ω² of the system "
                          f"(rad²/s², e.g. modes(system).omega2), got {np.size(poles)}")
    near = np.zeros(lam.size, dtype=bool)
    near[positive] = [np.min(np.abs(poles - z)) <= COINCIDENCE_RTOL * z for z in lam[positive]]
    zeros_hz = np.sqrt(np.where(positive, lam, 0.0)) / TWO_PI
    kept = positive & ~near & (zeros_hz >= fmin) & (zeros_hz <= fmax)
    summary = Antiresonances(
        freqs=zeros_hz[kept],
        output=format_dof(p),
        input=format_dof(q),
        kind=kind,
        band=(float(fmin), float(fmax)),
        n_rigid=int(np.count_nonzero(rigid)),
        n_complex=n_complex,
        n_negative=int(np.count_nonzero(negative)),
        n_infinite=n_infinite,
        cancelled=zeros_hz[positive & near],
        n_outside=int(np.count_nonzero(positive & ~near & ~kept)),
        n_reduced=n - 1,
    )
    if vectors:
        right, left = _null_vectors(kr, mr, lam[kept], symmetric=ip == iq)
        if ip == iq:  # mass-normalised, xᵀ M_pp x = 1
            right = right / np.sqrt(np.einsum("ik,ik->k", right, mr @ right))
            left = right
    else:
        right = left = np.zeros((n - 1, int(np.count_nonzero(kept))))
    return AntiresonanceModes(zeros=summary, omega2=lam[kept], right=right, left=left, rows=rows, cols=cols)
