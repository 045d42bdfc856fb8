"""Antiresonances (zeros) of undamped FRFs from reduced eigenproblems.

For a driving point ``H_pp`` the zeros are the eigenvalues of ``(K, M)`` with row
and column ``p`` removed (the structure grounded at ``p``); for a transfer FRF
``H_pq`` they are the eigenvalues of the non-symmetric pencil with row ``p`` and
column ``q`` removed, of which only the real positive ones are frequencies.
Zeros that coincide with a pole (a mode with ``φ_p = 0`` or ``φ_q = 0``) cancel
in the FRF and are reported apart, as are zero-frequency (rigid-body) zeros.

A fast path, :func:`modal_antiresonance_modes`, takes the zeros of the modal sum
``H_pq(λ) = Σ_r φ_pr φ_qr / (λ_r − λ)`` of all modes of a dense solve instead: starting values
from a small standard eigenproblem (the modes below a multiple of the band, the others as one
static-plus-linear pseudo-mode), each zero near the band polished by Newton on the exact sum, and
the pencil's null vectors in closed form, ``x = (K − λM)⁻¹ e_p`` from the same sum.  It falls back
to the full modal problem, and then to the pencil, when a check fails.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from frfdd.dofs import DofLike, format_dof, parse_dof
from frfdd.dynamics.modes import Modes, normal_modes
from frfdd.dynamics.response import TWO_PI
from frfdd.errors import FrequencyGridError, MatrixError
from frfdd.system import System

__all__ = ["Antiresonances", "AntiresonanceModes", "antiresonances", "antiresonance_modes",
           "modal_antiresonance_modes", "coupling_labels", "COINCIDENCE_RTOL", "REAL_RTOL"]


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
    labels = coupling_labels(system)
    return np.flatnonzero(labels == labels[row])


def coupling_labels(system: System) -> np.ndarray:
    """Sub-system label of every DOF (DOFs coupled through K or M share one), ``(n_dof,)`` int."""
    pattern = abs(system.K) / max(abs(system.K).max(), 1e-300) + abs(system.M) / max(abs(system.M).max(), 1e-300)
    pattern = sp.coo_matrix(pattern)
    diag = np.maximum(pattern.diagonal(), 1e-300)
    strong = pattern.data > COUPLING_RTOL * np.sqrt(diag[pattern.row] * diag[pattern.col])
    graph = sp.csr_matrix((np.ones(np.count_nonzero(strong)), (pattern.row[strong], pattern.col[strong])),
                          shape=pattern.shape)
    _, labels = connected_components(graph, directed=False)
    return labels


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
    n_unresolved
        Zeros of the fast modal path far above the band that it does not compute (counted so that
        the fields still add up to ``n_reduced``; always 0 on the pencil path).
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
    n_unresolved: int = 0

    @property
    def omega2(self) -> np.ndarray:
        """The antiresonances as ω², rad²/s²."""
        return (TWO_PI * self.freqs) ** 2

    def summary(self) -> str:
        """One line: the antiresonances in the band (the first eight listed) and how many zeros of each other kind."""
        if self.identically_zero:
            return f"H({self.output}, {self.input}): identically zero (output decoupled from input), no antiresonances"
        listed = f" ({', '.join(f'{f:.4g}' for f in self.freqs[:8])}{', …' if self.freqs.size > 8 else ''} Hz)"
        parts = [f"{self.freqs.size} antiresonances in {self.band[0]:g}–{self.band[1]:g} Hz{listed * bool(self.freqs.size)}"]
        for count, what in ((self.n_rigid, "at 0 Hz (rigid-body)"), (self.cancelled.size, "cancelled by poles"),
                            (self.n_complex, "complex"), (self.n_negative, "negative"),
                            (self.n_infinite, "infinite"), (self.n_outside, "real beyond the band"),
                            (self.n_unresolved, "far above the band (not resolved)")):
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
        Band, Hz: numbers with 0 ≤ fmin < fmax (fmax may be ``inf``); anything else is a
        :class:`~frfdd.errors.FrequencyGridError` naming the argument.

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
    right, left = np.empty((n, lam.size)), np.empty((n, lam.size))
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


def _classify(lam: np.ndarray, poles: np.ndarray, zero_tol: float, fmin: float, fmax: float, p, q, kind: str,
              **counts: int) -> tuple[Antiresonances, np.ndarray]:
    """The summary of real zeros ``lam`` (rad²/s², ascending) and the mask of the kept ones.

    Rules (both paths): ``|λ| ≤ zero_tol`` is a rigid zero, ``λ < −zero_tol`` a negative one; a
    positive zero within :data:`COINCIDENCE_RTOL` of a pole is cancelled; the rest in
    ``[fmin, fmax]`` are kept, the others are outside.
    """
    rigid, negative = np.abs(lam) <= zero_tol, lam < -zero_tol
    positive = ~rigid & ~negative
    near = np.zeros(lam.size, dtype=bool)
    if poles.size:
        # distance to the nearest pole by bisection in the sorted poles (the same minimum as a full scan)
        order = np.sort(poles)
        at = np.searchsorted(order, lam[positive])
        dist = np.min(np.abs(order[np.clip(np.stack([at - 1, at]), 0, order.size - 1)] - lam[positive]), axis=0)
        near[positive] = dist <= COINCIDENCE_RTOL * lam[positive]
    zeros_hz = np.sqrt(np.where(positive, lam, 0.0)) / TWO_PI
    kept = positive & ~near & (zeros_hz >= fmin) & (zeros_hz <= fmax)
    summary = Antiresonances(freqs=zeros_hz[kept], output=format_dof(p), input=format_dof(q), kind=kind,
                             band=(float(fmin), float(fmax)), n_rigid=int(np.count_nonzero(rigid)),
                             n_negative=int(np.count_nonzero(negative)), cancelled=zeros_hz[positive & near],
                             n_outside=int(np.count_nonzero(positive & ~near & ~kept)), **counts)
    return summary, kept


def _band(fmin, fmax) -> tuple[float, float]:
    """``(fmin, fmax)`` as floats, Hz: numbers (not text or booleans) with 0 ≤ fmin < fmax (fmax may be inf)."""
    for name, f in (("fmin", fmin), ("fmax", fmax)):
        if isinstance(f, (bool, np.bool_)) or not isinstance(f, (int, float, np.integer, np.floating)):
            raise FrequencyGridError(f"antiresonances: {name} must be a number of Hz (0 ≤ fmin < fmax, fmax may "
                                     f"be inf), got {f!r} ({type(f).__name__})")
    if not (fmin >= 0 and fmax > fmin):
        raise FrequencyGridError(f"antiresonances: the band must satisfy 0 ≤ fmin < fmax (Hz), got ({fmin!r}, {fmax!r})")
    return float(fmin), float(fmax)


def _solve(system: System, output: DofLike, input: DofLike, fmin: float, fmax: float,
           vectors: bool, poles: np.ndarray | None = None) -> AntiresonanceModes:
    p, q = parse_dof(output), parse_dof(input)
    ip, iq = system.index(p), system.index(q)
    fmin, fmax = _band(fmin, fmax)
    system.check_mass()
    part, kind = coupled_dofs(system, ip), "driving point" if ip == iq else "transfer"
    if iq not in part:
        empty = np.zeros((system.n_dof - 1, 0))
        summary = Antiresonances(freqs=np.zeros(0), output=format_dof(p), input=format_dof(q), kind=kind,
                                 band=(fmin, fmax), identically_zero=True)
        return AntiresonanceModes(zeros=summary, omega2=np.zeros(0), right=empty, left=empty,
                                  rows=np.delete(np.arange(system.n_dof), ip), cols=np.delete(np.arange(system.n_dof), iq))
    K, M = system.K[part][:, part].toarray(), system.M[part][:, part].toarray()
    n = part.size
    local_p, local_q = int(np.searchsorted(part, ip)), int(np.searchsorted(part, iq))
    local_rows, local_cols = np.delete(np.arange(n), local_p), np.delete(np.arange(n), local_q)
    rows, cols = part[local_rows], part[local_cols]
    kr, mr = K[np.ix_(local_rows, local_cols)], M[np.ix_(local_rows, local_cols)]
    scale = np.abs(np.diag(K)).max() / np.abs(np.diag(M)).max()
    zero_tol = ZERO_RTOL * scale
    n_complex = n_infinite = 0
    if ip == iq:
        lam = scipy.linalg.eigh(kr, mr, eigvals_only=True, driver="gvd", check_finite=False)
    else:
        alpha, beta = scipy.linalg.eig(kr, mr, right=False, homogeneous_eigvals=True, check_finite=False)
        finite = np.abs(beta) > 1e-12 * np.abs(alpha).max(initial=1.0) / scale
        n_infinite = int(np.count_nonzero(~finite))
        lam_c = np.where(finite, alpha / np.where(finite, beta, 1.0), np.inf)
        real = finite & (np.abs(lam_c.imag) <= REAL_RTOL * np.maximum(np.abs(lam_c), zero_tol))
        n_complex = int(np.count_nonzero(finite & ~real))
        lam = np.sort(lam_c[real].real, kind="stable")
    if poles is None or part.size != system.n_dof:
        poles = normal_modes(System(M=M, K=K, dofs=[system.dofs[i] for i in part]), method="dense").omega2
    elif np.size(poles) != system.n_dof:
        raise MatrixError(f"antiresonances: poles must hold all {system.n_dof} eigenvalues ω² of the system "
                          f"(rad²/s², e.g. modes(system).omega2), got {np.size(poles)}")
    summary, kept = _classify(lam, np.asarray(poles, float), zero_tol, fmin, fmax, p, q, kind,
                              n_complex=n_complex, n_infinite=n_infinite, n_reduced=n - 1)
    if vectors:
        right, left = _null_vectors(kr, mr, lam[kept], symmetric=ip == iq)
        if ip == iq:  # mass-normalised, xᵀ M_pp x = 1
            right = right / np.sqrt(np.einsum("ik,ik->k", right, mr @ right))
            left = right
    else:
        right = left = np.zeros((n - 1, int(np.count_nonzero(kept))))
    return AntiresonanceModes(zeros=summary, omega2=lam[kept], right=right, left=left, rows=rows, cols=cols)


# ------------------------------------------------------------------ the fast modal path

#: The modal path's reduced problem keeps the modes with λ_r ≤ REDUCTION_FACTOR · λ_top (λ = ω², rad²/s²).
REDUCTION_FACTOR = 10.0
#: Zeros with ``|λ| ≤ POLISH_FACTOR · λ_top`` are polished by Newton on the exact modal sum.
POLISH_FACTOR = 2.0
#: Complex zeros within this ``|Im λ|/|λ|`` of the real axis are polished too (they may be real).
NEAR_REAL_RTOL = 1e-3
#: A polished zero moving farther than this (relative) from its start fails the modal path.
POLISH_MOVE_RTOL = 1e-3
#: Newton stops when every step is below this fraction of ``|λ|`` (at most NEWTON_MAX_ITERATIONS steps).
NEWTON_RTOL, NEWTON_MAX_ITERATIONS = 1e-13, 30
#: Two real zeros closer than this (relative) are one zero found twice: the modal path fails.
DISTINCT_RTOL = 1e-9


class _ModalPathFailed(Exception):
    """Internal: a check of the modal path failed; the caller falls back (never raised to users)."""


def _rank_one_zeros(d: np.ndarray, w: np.ndarray) -> np.ndarray:
    """All ``d.size − 1`` zeros of ``Σ_r w_r / (d_r − λ)`` (complex array, rad²/s²).

    With ``b = √|w|``, ``c = sign(w) b`` and ``s = cᵀb = Σ w``, a zero λ has ``x = (D − λ)⁻¹ b`` with
    ``cᵀx = 0`` and ``P D x = λ x``, ``P = I − b cᵀ/s``.  As ``cᵀ P D = 0``, a Householder reflector
    ``Q`` taking ``c`` to a multiple of ``e₁`` zeroes the first row of ``Q P D Q``: the zeros are the
    eigenvalues of its trailing block, a standard eigenvalues-only problem (no QZ).
    """
    b = np.sqrt(np.abs(w))
    c = np.where(w < 0, -b, b)
    total = float(w.sum())
    if not abs(total) > 1e-12 * float(np.abs(w).sum()):
        raise _ModalPathFailed("Σ w ≈ 0: zeros at infinity")
    a = np.diag(d) - np.outer(b / total, c * d)
    v = c.copy()
    v[0] += np.copysign(np.linalg.norm(c), c[0])
    v /= np.linalg.norm(v)
    qa = a - 2.0 * np.outer(v, v @ a)
    qaq = qa - 2.0 * np.outer(qa @ v, v)
    return np.linalg.eigvals(qaq[1:, 1:])


def _newton(z: np.ndarray, lam: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Newton on ``f(λ) = Σ_r w_r / (λ_r − λ)`` from each start (real starts stay real); sums by
    ``einsum`` (no BLAS), so the result does not depend on the thread count.
    """
    z = z.copy()
    for _ in range(NEWTON_MAX_ITERATIONS):
        inv = 1.0 / (lam[None, :] - z[:, None])
        step = np.einsum("zr,r->z", inv, w) / np.einsum("zr,zr,r->z", inv, inv, w)
        z -= step
        if np.all(np.abs(step) <= NEWTON_RTOL * np.abs(z)):
            return z
    raise _ModalPathFailed("Newton did not converge")


def _modal_zeros(lam: np.ndarray, w: np.ndarray, top: float, reduce: bool) -> tuple[np.ndarray, dict[str, int]]:
    """Real zeros near the band (polished, ascending) and the counts of the others.

    ``reduce``: modes above ``REDUCTION_FACTOR · top`` become one pseudo-mode ``w_μ/(λ_μ − λ)`` with
    the same static and linear terms (``Σ w_r/λ_r``, ``Σ w_r/λ_r²``; the static term alone when that
    pseudo-mode would fall near the band); the Newton steps on the full sum remove its error, and the
    checks (convergence, a move below :data:`POLISH_MOVE_RTOL`, the same pole interval, distinct
    zeros) fail the attempt when the reduction was not close enough.
    """
    cut = REDUCTION_FACTOR * top
    high = lam > cut
    if reduce:
        if not np.isfinite(top) or not high.any():
            raise _ModalPathFailed("nothing to reduce")
        r0, r1 = float(np.sum(w[high] / lam[high])), float(np.sum(w[high] / lam[high] ** 2))
        # λ_μ = r0/r1 matches both terms; if that falls near the band, the static term alone (λ_μ ≫ all λ_r)
        mu = r0 / r1 if r1 != 0.0 and abs(r0) > cut * abs(r1) else 10.0 * float(lam.max())
        d, ww = np.append(lam[~high], mu), np.append(w[~high], r0 * mu)
    else:
        d, ww = lam, w
    start = _rank_one_zeros(d, ww)
    counts = {"n_unresolved": lam.size - d.size, "n_complex": 0}
    inside = np.abs(start) <= POLISH_FACTOR * top
    far = start[~inside]
    far_real = far.imag == 0.0
    counts["n_complex"] += int(np.count_nonzero(~far_real))
    z = start[inside]
    real = z.imag == 0.0  # LAPACK returns real eigenvalues (1 × 1 blocks) with an exact zero imaginary part
    near_axis = ~real & (np.abs(z.imag) <= NEAR_REAL_RTOL * np.abs(z))
    counts["n_complex"] += int(np.count_nonzero(~real & ~near_axis))
    z_real = z.real[real]
    poles = np.sort(lam)
    at = np.searchsorted(poles, z_real)
    nearest = np.min(np.abs(poles[np.clip(np.stack([at - 1, at]), 0, poles.size - 1)] - z_real), axis=0)
    on_pole = nearest <= COINCIDENCE_RTOL * np.abs(z_real)  # cancelled: f has no zero there to polish
    polished = _newton(z_real[~on_pole], lam, w) if np.any(~on_pole) else np.zeros(0)
    # (negative zeros, never antiresonances, need only stay below the first pole)
    moved = (z_real[~on_pole] > 0) & (np.abs(polished - z_real[~on_pole]) > POLISH_MOVE_RTOL * z_real[~on_pole])
    if moved.any() or np.any(np.searchsorted(poles, polished) != at[~on_pole]):
        raise _ModalPathFailed("a zero left its start's pole interval")
    complex_polished = _newton(z[near_axis], lam, w) if near_axis.any() else np.zeros(0, complex)
    if np.any(np.abs(complex_polished - z[near_axis]) > POLISH_MOVE_RTOL * np.abs(z[near_axis])):
        raise _ModalPathFailed("a complex zero moved too far")
    now_real = np.abs(complex_polished.imag) <= REAL_RTOL * np.abs(complex_polished)
    counts["n_complex"] += int(np.count_nonzero(~now_real))
    values = np.sort(np.concatenate([polished, z_real[on_pole], complex_polished.real[now_real]]), kind="stable")
    if np.any(np.diff(values) <= DISTINCT_RTOL * np.abs(values[1:])):
        raise _ModalPathFailed("two starts found one zero")
    return np.sort(np.concatenate([values, far.real[far_real]]), kind="stable"), counts


def modal_antiresonance_modes(system: System, modes: Modes, output: DofLike, input: DofLike, fmin: float = 0.0,
                              fmax: float = np.inf, *, labels: np.ndarray | None = None) -> AntiresonanceModes:
    """:func:`antiresonance_modes` from all modes of a dense solve (the fast path of the updater).

    The zeros are those of ``H_pq(λ) = Σ_r φ_pr φ_qr / (λ_r − λ)`` over all ``n_dof`` modes: starting
    values from a reduced eigenvalues-only problem (modes up to :data:`REDUCTION_FACTOR` times the
    band's top ω², the rest as one pseudo-mode), every zero within :data:`POLISH_FACTOR` of it polished
    by Newton on the full sum; if a check fails, the full modal problem (all modes, no reduction), and
    then the pencil (:func:`antiresonance_modes`).  The vectors are those of the pencil in closed form:
    ``x = G(λ) e_p`` and ``y = G(λ) e_q`` with ``G(λ) = Φ (Λ − λ)⁻¹ Φᵀ = (K − λM)⁻¹``, whose entries
    ``x_q = y_p = H_pq(λ)`` vanish — so ``(K_pq − λ M_pq) x = 0`` and ``yᵀ (K_pq − λ M_pq) = 0``.
    Zeros far above the band are counted in ``n_unresolved``; every other field is as on the pencil path.

    Parameters
    ----------
    system
        The system.
    modes
        All ``n_dof`` mass-normalised modes of ``system`` (``modes(system, method="dense")``); with
        fewer, or when the FRF's DOFs couple to only part of the system, the pencil is used.
    output, input
        Response and excitation DOFs.
    fmin, fmax
        Band, Hz.
    labels
        :func:`coupling_labels` of ``system``, if known (several FRFs of one system share them).

    Returns
    -------
    AntiresonanceModes
        Right vectors unit-norm (mass-normalised for a driving point, as on the pencil path).
    """
    p, q = parse_dof(output), parse_dof(input)
    ip, iq = system.index(p), system.index(q)
    fmin, fmax = _band(fmin, fmax)
    labels = coupling_labels(system) if labels is None else labels
    complete = modes.n_modes == system.n_dof
    if not complete or np.count_nonzero(labels == labels[ip]) != system.n_dof:
        return _solve(system, output, input, fmin, fmax, vectors=True, poles=modes.omega2 if complete else None)
    lam, phi = modes.omega2, modes.shapes
    w = phi[ip] * phi[iq]
    top = (TWO_PI * fmax) ** 2
    for reduce in (True, False):
        try:
            values, counts = _modal_zeros(lam, w, top, reduce)
            break
        except _ModalPathFailed:
            continue
    else:
        return _solve(system, output, input, fmin, fmax, vectors=True, poles=lam)
    n = system.n_dof
    zero_tol = ZERO_RTOL * np.abs(system.K.diagonal()).max() / np.abs(system.M.diagonal()).max()
    kind = "driving point" if ip == iq else "transfer"
    summary, kept = _classify(values, lam, zero_tol, fmin, fmax, p, q, kind, n_reduced=n - 1, **counts)
    z = values[kept]
    inv = 1.0 / (lam[:, None] - z[None, :])
    x = phi @ (phi[ip][:, None] * inv)
    y = x if ip == iq else phi @ (phi[iq][:, None] * inv)
    rows, cols = np.delete(np.arange(n), ip), np.delete(np.arange(n), iq)
    x[iq] = 0.0
    if ip == iq:  # mass-normalised, xᵀ M_pp x = 1
        x /= np.sqrt(np.einsum("ik,ik->k", x, system.M @ x))
        right = left = x[cols]
    else:
        y[ip] = 0.0
        right, left = x[cols], y[rows]
        right, left = right / np.linalg.norm(right, axis=0), left / np.linalg.norm(left, axis=0)
    return AntiresonanceModes(zeros=summary, omega2=z, right=right, left=left, rows=rows, cols=cols)
