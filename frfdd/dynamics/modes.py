"""Real normal modes of ``(K, M)``: mass-normalised, sorted, rigid-body modes flagged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse.linalg as spla

from frfdd.dofs import DofIndex, DofLike
from frfdd.dynamics.response import TWO_PI
from frfdd.errors import FrequencyGridError, MatrixError, OptionError
from frfdd.system import System
from frfdd.ties import peak_index

__all__ = ["Modes", "normal_modes", "degenerate_groups", "DENSE_LIMIT", "RIGID_BODY_RTOL", "DEGENERATE_RTOL"]

#: Systems up to this many DOFs use the dense solver when ``method="auto"``.
DENSE_LIMIT = 1500

#: A mode is rigid-body when ω² ≤ RIGID_BODY_RTOL · max(diag K)/max(diag M) (rad²/s²), ω² being
#: the Rayleigh quotient of the computed shape (round-off leaves rigid modes near 1e-16 of that scale).
RIGID_BODY_RTOL = 1e-14

#: Eigenvalues closer than this (relative) are one repeated eigenvalue: their shapes get the
#: canonical basis of :func:`degenerate_groups` / ``_canonical_basis``.  Gaps above it are
#: resolved by the solver (a refined subset resolves gaps down to about 1e-12).
DEGENERATE_RTOL = 1e-9



@dataclass(frozen=True)
class Modes:
    """Real modes of a system.

    Attributes
    ----------
    omega2
        Eigenvalues ω², rad²/s², ascending (rigid-body ones set to exactly 0).
    shapes
        Mass-normalised shapes, ``(n_dof, n_modes)``: ``shapesᵀ M shapes = I``.  Each shape's
        largest-magnitude entry is positive — the first in DOF order among entries equal to
        within :data:`~frfdd.ties.PEAK_MARGIN` (mirror points of a symmetric shape), so the
        sign does not depend on round-off.  A repeated eigenvalue (equal within
        :data:`DEGENERATE_RTOL`, see :func:`degenerate_groups`; the rigid-body modes together)
        gets a basis of its eigenspace that depends on the eigenspace alone, not the solver's
        arbitrary one: pivot DOFs chosen greedily by amplitude, each vector 1 at its own pivot
        and 0 at the others, M-orthonormalised in pivot order.
    dofs
        Labels of the rows of ``shapes``.
    rigid
        Boolean mask, True for rigid-body modes.
    method
        ``"dense"`` or ``"sparse"``.
    """

    omega2: np.ndarray
    shapes: np.ndarray
    dofs: DofIndex
    rigid: np.ndarray
    method: str = "dense"

    @property
    def omega(self) -> np.ndarray:
        """Natural circular frequencies, rad/s."""
        return np.sqrt(np.maximum(self.omega2, 0.0))

    @property
    def freqs(self) -> np.ndarray:
        """Natural frequencies, Hz."""
        return self.omega / TWO_PI

    @property
    def n_modes(self) -> int:
        return self.omega2.size

    @property
    def n_rigid(self) -> int:
        """Number of rigid-body (zero-frequency) modes."""
        return int(np.count_nonzero(self.rigid))

    def shape(self, mode: int, dofs: DofLike | list[DofLike] | None = None) -> np.ndarray:
        """One mode's shape, at all DOFs or at the given ones."""
        column = self.shapes[:, mode]
        return column if dofs is None else column[self.dofs.indices(dofs)]

    def at(self, dofs: DofLike | list[DofLike]) -> np.ndarray:
        """Rows of the shape matrix at the given DOFs, ``(len(dofs), n_modes)``."""
        return self.shapes[self.dofs.indices(dofs), :]

    def elastic(self) -> "Modes":
        """The modes without the rigid-body ones."""
        keep = ~self.rigid
        return Modes(self.omega2[keep], self.shapes[:, keep], self.dofs, self.rigid[keep], self.method)

    def select(self, index) -> "Modes":
        """A subset of modes by index or mask."""
        return Modes(self.omega2[index], self.shapes[:, index], self.dofs, self.rigid[index], self.method)

    def table(self) -> list[dict]:
        """One row per mode: index, frequency (Hz), rigid flag."""
        return [{"mode": i + 1, "freq_hz": float(f), "rigid": bool(r)}
                for i, (f, r) in enumerate(zip(self.freqs, self.rigid))]


def _rigid_threshold(system: System) -> float:
    kd = np.abs(system.K.diagonal()).max(initial=0.0)
    md = np.abs(system.M.diagonal()).max(initial=0.0)
    return RIGID_BODY_RTOL * kd / md if md > 0 else 0.0


def degenerate_groups(omega2: np.ndarray, rigid_threshold: float = 0.0,
                      rtol: float | None = None) -> list[list[int]]:
    """Runs of ascending eigenvalues equal to within ``rtol`` (relative), or all rigid.

    Their eigenvectors are any basis of the common eigenspace; :func:`modes` gives each such
    group a canonical one (see :class:`Modes`).

    >>> degenerate_groups(np.array([0.0, 1e-20, 4.0, 4.0 * (1 + 1e-12), 9.0]), rigid_threshold=1e-12)
    [[0, 1], [2, 3]]
    """
    rtol = DEGENERATE_RTOL if rtol is None else rtol
    values = np.asarray(omega2, dtype=float)
    groups: list[list[int]] = []
    for i in range(1, values.size):
        a, b = values[i - 1], values[i]
        same = (a <= rigid_threshold and b <= rigid_threshold) or abs(b - a) <= rtol * max(abs(a), abs(b))
        if not same:
            continue
        if groups and groups[-1][-1] == i - 1:
            groups[-1].append(i)
        else:
            groups.append([i - 1, i])
    return groups


def _canonical_basis(shapes: np.ndarray, M) -> np.ndarray:
    """A basis of ``span(shapes)`` that depends on the subspace alone (not on the solver's pick).

    Pivot DOFs are chosen greedily — the DOF where the subspace has the largest amplitude (the
    first in DOF order on ties, :func:`~frfdd.ties.peak_index`), then the largest
    amplitude of what is left after projecting out the chosen rows, and so on; the basis is the
    one that is 1 at its own pivot and 0 at the others, then M-orthonormalised in pivot order.
    Decoupled families that share a frequency (a torsion and a bending mode of a symmetric
    girder, say) come out pure: each pivot lies in one family.
    """
    rows_left = np.array(shapes, dtype=float)
    pivots: list[int] = []
    for _ in range(shapes.shape[1]):
        norms = np.linalg.norm(rows_left, axis=1)
        k = peak_index(norms)
        pivots.append(k)
        q = rows_left[k] / norms[k]
        rows_left = rows_left - np.outer(rows_left @ q, q)
        rows_left[k] = 0.0
    basis = shapes @ np.linalg.inv(shapes[pivots, :])
    out = np.empty_like(basis)
    for j in range(basis.shape[1]):  # Gram–Schmidt in the M inner product, pivot order
        v = basis[:, j] - out[:, :j] @ (out[:, :j].T @ (M @ basis[:, j]))
        out[:, j] = v / np.sqrt(v @ (M @ v))
    return out


def _normalise(omega2: np.ndarray, shapes: np.ndarray, system: System, method: str) -> Modes:
    order = np.argsort(omega2, kind="stable")
    omega2, shapes = omega2[order], shapes[:, order]
    generalized = np.einsum("ij,ij->j", shapes, system.M @ shapes)
    shapes = shapes / np.sqrt(generalized)
    # The Rayleigh quotient of each computed shape is accurate mode by mode (the solver's
    # eigenvalues carry an error of order eps·λ_max, large for the low modes of fine meshes).
    omega2 = np.einsum("ij,ij->j", shapes, system.K @ shapes)
    threshold = _rigid_threshold(system)
    for group in degenerate_groups(omega2, threshold):
        shapes[:, group] = _canonical_basis(shapes[:, group], system.M)
        # one repeated value (the mean of the Rayleigh quotients), so the order stays the pivots'
        omega2[group] = np.einsum("ij,ij->j", shapes[:, group], system.K @ shapes[:, group]).mean()
    peak = peak_index(shapes, axis=0)  # the first of mirror points: sign independent of round-off
    signs = np.sign(shapes[peak, np.arange(shapes.shape[1])])
    shapes = shapes * np.where(signs == 0, 1.0, signs)
    if omega2.size and omega2.min() < -threshold:
        raise MatrixError(
            f"K is not positive semi-definite: eigenvalue ω² = {omega2.min():.4e} rad²/s² "
            "(check supports, spring values and element properties)"
        )
    rigid = omega2 <= threshold
    omega2 = np.where(rigid, 0.0, omega2)
    return Modes(omega2=omega2, shapes=shapes, dofs=system.dofs, rigid=rigid, method=method)


REFINE_BUFFER = 6
"""Extra modes computed beyond a requested subset and dropped after :func:`_refine`."""


def _shift(system: System) -> float:
    """A shift just below zero: ``K − σM`` is positive definite even with rigid-body modes."""
    scale = np.abs(system.K.diagonal()).max() / np.abs(system.M.diagonal()).max()
    return -1e-6 * scale


def _refine(system: System, shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One block inverse iteration ``X = (K − σM)⁻¹ M Φ`` and a Rayleigh–Ritz solve in ``span X``.

    A subset of modes from a solver carries errors of order ``ε λ_max / (λ_j − λ_i)`` along the
    neighbouring modes ``j``, and which combination depends on the LAPACK blocking (so on the
    BLAS thread count).  The Rayleigh–Ritz solve removes the components along the other modes
    of the block exactly, and the inverse iteration divides those along the modes beyond it by
    ``(λ_j − σ)/(λ_i − σ)``; the sparse LU is the same on any thread count.
    """
    sigma = _shift(system)
    lu = spla.splu((system.K - sigma * system.M).tocsc())
    m_phi = np.asarray(system.M @ shapes)
    X = lu.solve(m_phi)
    scale = 1.0 / np.linalg.norm(X, axis=0)
    # Xᵀ(K − σM)X = XᵀMΦ: no product with K, whose size (λ_max) would bring the error back
    a_r = (X.T @ m_phi) * np.outer(scale, scale)
    X = X * scale
    m_r = X.T @ np.asarray(system.M @ X)
    theta, vectors = scipy.linalg.eigh(0.5 * (a_r + a_r.T), 0.5 * (m_r + m_r.T))
    return theta + sigma, X @ vectors


def _dense(system: System, n: int | None, fmax: float | None) -> Modes:
    K, M = system.K.toarray(), system.M.toarray()
    size = system.n_dof
    if n is None and fmax is None:
        omega2, shapes = scipy.linalg.eigh(K, M, driver="gvd", check_finite=False)
        return _normalise(omega2, shapes, system, "dense")
    if fmax is not None and n is None:
        upper = (TWO_PI * fmax) ** 2  # how many modes lie below fmax (values only), then the subset by index
        count = scipy.linalg.eigh(K, M, subset_by_value=(-np.inf, upper), eigvals_only=True, driver="gvx",
                                  check_finite=False).size
    else:
        count = min(int(n), size)
    # a subset: computed with a buffer of further modes, refined, and cut back
    wanted = min(count + REFINE_BUFFER, size)
    if wanted > 0:
        omega2, shapes = scipy.linalg.eigh(K, M, subset_by_index=(0, wanted - 1), driver="gvx", check_finite=False)
    if wanted < size:
        omega2, shapes = _refine(system, shapes)
    omega2, shapes = omega2[:count], shapes[:, :count]
    if fmax is not None:
        keep = omega2 <= (TWO_PI * fmax) ** 2
        omega2, shapes = omega2[keep], shapes[:, keep]
    return _normalise(omega2, shapes, system, "dense")


def _sparse(system: System, n: int | None, fmax: float | None, sigma: float | None) -> Modes:
    size = system.n_dof
    if sigma is None:
        sigma = _shift(system)
    K, M = system.K.tocsc(), system.M.tocsc()
    count = min(int(n) if n is not None else 20, size - 1)
    # ARPACK's own start vector is random: a fixed one makes the result reproducible
    start = np.asarray(M @ np.cos(np.arange(size) * 0.7 + 0.3)).ravel()
    while True:
        wanted = min(count + REFINE_BUFFER, size - 1)
        omega2, shapes = spla.eigsh(K, k=wanted, M=M, sigma=sigma, which="LM", tol=0.0, v0=start)
        if fmax is None or n is not None or omega2.max() > (TWO_PI * fmax) ** 2 or count >= size - 1:
            break
        count = min(2 * count, size - 1)
    order = np.argsort(omega2, kind="stable")
    omega2, shapes = _refine(system, shapes[:, order])
    result = _normalise(omega2[:count], shapes[:, :count], system, "sparse")
    if fmax is not None:
        result = result.select(result.omega2 <= (TWO_PI * fmax) ** 2)
    return result


def normal_modes(system: System, n: int | None = None, fmax: float | None = None, *, method: str = "auto",
          sigma: float | None = None) -> Modes:
    """Real normal modes of ``K φ = ω² M φ``, mass-normalised and sorted by frequency.

    Parameters
    ----------
    system
        The system (M must be positive definite).
    n
        Number of lowest modes (default: all for the dense solver, 20 for the sparse one).
    fmax
        Keep modes up to this frequency, Hz (with ``n``: at most ``n`` of them).
    method
        ``"dense"`` (LAPACK ``eigh``), ``"sparse"`` (ARPACK shift-invert ``eigsh``) or ``"auto"``:
        dense up to ``DENSE_LIMIT`` DOFs, or when more than a third of all modes is asked for.
    sigma
        Shift for the sparse solver, rad²/s² (default just below zero).

    Returns
    -------
    Modes

    Examples
    --------
    Two unit masses, springs of 100 N/m to ground and between them (ω² = 150 ∓ 50√5):

    >>> import numpy as np
    >>> s = System(M=np.diag([1.0, 1.0]), K=[[200.0, -100.0], [-100.0, 100.0]], dofs=["1:ux", "2:ux"])
    >>> m = normal_modes(s)
    >>> np.round(m.omega2, 4).tolist()
    [38.1966, 261.8034]
    >>> np.allclose(m.shapes.T @ s.M @ m.shapes, np.eye(2))
    True
    """
    if method not in ("auto", "dense", "sparse"):
        raise OptionError(f"method must be 'auto', 'dense' or 'sparse', got {method!r}")
    if n is not None and (int(n) != n or n < 1):
        raise OptionError(f"n must be a positive integer (a number of modes), got {n!r}")
    if fmax is not None and not (np.isfinite(fmax) and fmax > 0):
        raise FrequencyGridError(f"fmax must be a positive frequency in Hz, got {fmax!r}")
    system.check_mass()
    if method == "auto":
        few = n is not None and n < system.n_dof / 3
        method = "sparse" if system.n_dof > DENSE_LIMIT and (few or fmax is not None) else "dense"
    if method == "sparse" and (system.n_dof < 3 or (n is not None and n >= system.n_dof - 1)):
        method = "dense"  # ARPACK finds at most n_dof − 1 eigenpairs
    return _dense(system, n, fmax) if method == "dense" else _sparse(system, n, fmax, sigma)
