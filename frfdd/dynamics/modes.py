"""Real normal modes of ``(K, M)``: mass-normalised, sorted, rigid-body modes flagged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse.linalg as spla

from frfdd.dofs import DofIndex, DofLike
from frfdd.errors import MatrixError
from frfdd.system import System

__all__ = ["Modes", "modes", "DENSE_LIMIT", "RIGID_BODY_RTOL"]

#: Systems up to this many DOFs use the dense solver when ``method="auto"``.
DENSE_LIMIT = 1500

#: A mode is rigid-body when ω² ≤ RIGID_BODY_RTOL · max(diag K)/max(diag M) (rad²/s²), ω² being
#: the Rayleigh quotient of the computed shape (round-off leaves rigid modes near 1e-16 of that scale).
RIGID_BODY_RTOL = 1e-14

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class Modes:
    """Real modes of a system.

    Attributes
    ----------
    omega2
        Eigenvalues ω², rad²/s², ascending (rigid-body ones set to exactly 0).
    shapes
        Mass-normalised shapes, ``(n_dof, n_modes)``: ``shapesᵀ M shapes = I``.  Each shape's
        largest-magnitude entry is positive (a reproducible sign).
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


def _normalise(omega2: np.ndarray, shapes: np.ndarray, system: System, method: str) -> Modes:
    order = np.argsort(omega2, kind="stable")
    omega2, shapes = omega2[order], shapes[:, order]
    generalized = np.einsum("ij,ij->j", shapes, system.M @ shapes)
    shapes = shapes / np.sqrt(generalized)
    # The Rayleigh quotient of each computed shape is accurate mode by mode (the solver's
    # eigenvalues carry an error of order eps·λ_max, large for the low modes of fine meshes).
    omega2 = np.einsum("ij,ij->j", shapes, system.K @ shapes)
    peak = np.argmax(np.abs(shapes), axis=0)
    signs = np.sign(shapes[peak, np.arange(shapes.shape[1])])
    shapes = shapes * np.where(signs == 0, 1.0, signs)
    threshold = _rigid_threshold(system)
    if omega2.size and omega2.min() < -threshold:
        raise MatrixError(
            f"K is not positive semi-definite: eigenvalue ω² = {omega2.min():.4e} rad²/s² "
            "(check supports, spring values and element properties)"
        )
    rigid = omega2 <= threshold
    omega2 = np.where(rigid, 0.0, omega2)
    return Modes(omega2=omega2, shapes=shapes, dofs=system.dofs, rigid=rigid, method=method)


def _dense(system: System, n: int | None, fmax: float | None) -> Modes:
    K, M = system.K.toarray(), system.M.toarray()
    size = system.n_dof
    if n is None and fmax is None:
        omega2, shapes = scipy.linalg.eigh(K, M, driver="gvd", check_finite=False)
    elif fmax is not None and n is None:
        upper = (TWO_PI * fmax) ** 2
        omega2, shapes = scipy.linalg.eigh(K, M, subset_by_value=(-np.inf, upper), driver="gvx", check_finite=False)
    else:
        count = min(int(n), size)
        omega2, shapes = scipy.linalg.eigh(K, M, subset_by_index=(0, count - 1), driver="gvx", check_finite=False)
        if fmax is not None:
            keep = omega2 <= (TWO_PI * fmax) ** 2
            omega2, shapes = omega2[keep], shapes[:, keep]
    return _normalise(omega2, shapes, system, "dense")


def _sparse(system: System, n: int | None, fmax: float | None, sigma: float | None) -> Modes:
    size = system.n_dof
    if sigma is None:
        # A shift just below zero keeps K − σM factorisable with rigid-body modes present.
        scale = np.abs(system.K.diagonal()).max() / np.abs(system.M.diagonal()).max()
        sigma = -1e-6 * scale
    K, M = system.K.tocsc(), system.M.tocsc()
    count = min(int(n) if n is not None else 20, size - 1)
    while True:
        omega2, shapes = spla.eigsh(K, k=count, M=M, sigma=sigma, which="LM", tol=0.0)
        if fmax is None or n is not None or omega2.max() > (TWO_PI * fmax) ** 2 or count >= size - 1:
            break
        count = min(2 * count, size - 1)
    result = _normalise(omega2, shapes, system, "sparse")
    if fmax is not None:
        result = result.select(result.omega2 <= (TWO_PI * fmax) ** 2)
    return result


def modes(system: System, n: int | None = None, fmax: float | None = None, *, method: str = "auto",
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
    >>> m = modes(s)
    >>> np.round(m.omega2, 4).tolist()
    [38.1966, 261.8034]
    >>> np.allclose(m.shapes.T @ s.M @ m.shapes, np.eye(2))
    True
    """
    if method not in ("auto", "dense", "sparse"):
        raise ValueError(f"method must be 'auto', 'dense' or 'sparse', got {method!r}")
    if n is not None and (int(n) != n or n < 1):
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if fmax is not None and not (np.isfinite(fmax) and fmax > 0):
        raise ValueError(f"fmax must be a positive frequency in Hz, got {fmax!r}")
    system.check_mass()
    if method == "auto":
        few = n is not None and n < system.n_dof / 3
        method = "sparse" if system.n_dof > DENSE_LIMIT and (few or fmax is not None) else "dense"
    if method == "sparse" and (system.n_dof < 3 or (n is not None and n >= system.n_dof - 1)):
        method = "dense"  # ARPACK finds at most n_dof − 1 eigenpairs
    return _dense(system, n, fmax) if method == "dense" else _sparse(system, n, fmax, sigma)
