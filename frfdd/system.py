"""The structural system: mass and stiffness matrices with their DOF labels.

:class:`System` is the seam between the model builders (``frfdd.fe``, matrix
files of other FE codes) and everything that computes with matrices (modes,
FRFs, antiresonances, sensitivities, catalogues).  It knows nothing of
elements.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from frfdd.dofs import DofIndex, DofLike
from frfdd.errors import MatrixError

__all__ = ["System", "as_sparse_matrix"]

#: Relative tolerance on ``|A - Aᵀ|`` (against ``max|A|``) for a matrix to count as symmetric.
SYMMETRY_RTOL = 1e-10

#: Systems up to this many DOFs are checked for positive definiteness with a dense Cholesky factor.
DENSE_CHECK_LIMIT = 4000


def as_sparse_matrix(matrix, name: str) -> sp.csr_matrix:
    """Return ``matrix`` as a real CSR matrix of floats, refusing NaN, Inf and non-square input."""
    if sp.issparse(matrix):
        out = sp.csr_matrix(matrix, dtype=float)
    else:
        arr = np.asarray(matrix)
        if np.iscomplexobj(arr):
            raise MatrixError(f"{name} is complex; frfdd takes real M, K and C (use a damping model for loss)")
        if arr.ndim != 2:
            raise MatrixError(f"{name} must be a 2-D matrix, got an array of shape {arr.shape}")
        out = sp.csr_matrix(arr.astype(float))
    if out.shape[0] != out.shape[1]:
        raise MatrixError(f"{name} is not square: shape {out.shape}")
    if not np.all(np.isfinite(out.data)):
        bad = np.count_nonzero(~np.isfinite(out.data))
        raise MatrixError(f"{name} holds {bad} NaN or infinite entries")
    out.sum_duplicates()
    out.eliminate_zeros()
    return out


def _check_symmetric(matrix: sp.csr_matrix, name: str) -> None:
    scale = abs(matrix).max() if matrix.nnz else 0.0
    if scale == 0.0:
        return
    diff = matrix - matrix.T
    worst = abs(diff).max() if diff.nnz else 0.0
    if worst > SYMMETRY_RTOL * scale:
        i, j = _argmax_sparse(abs(diff))
        raise MatrixError(
            f"{name} is not symmetric: |{name}[{i},{j}] - {name}[{j},{i}]| = {worst:.3e} "
            f"(max |{name}| = {scale:.3e}, tolerance {SYMMETRY_RTOL:g} relative)"
        )


def _argmax_sparse(matrix: sp.csr_matrix) -> tuple[int, int]:
    coo = matrix.tocoo()
    k = int(np.argmax(coo.data))
    return int(coo.row[k]), int(coo.col[k])


@dataclass(frozen=True, eq=False)
class System:
    """Mass, stiffness and optional viscous damping matrices over labelled DOFs.

    Parameters
    ----------
    M
        Mass matrix, kg (translations) and kg·m² (rotations); symmetric positive definite.
    K
        Stiffness matrix, N/m, N/rad, N·m/m, N·m/rad; symmetric positive semi-definite.
    dofs
        One label per row, ``"node:comp"`` or ``(node, comp)``.
    C
        Optional viscous damping matrix, N·s/m (symmetric).  Damping models passed to the
        FRF functions take precedence over it.
    name
        Free text carried into results and files.

    Notes
    -----
    Dense or sparse matrices are accepted; they are stored as ``scipy.sparse`` CSR.
    Construction checks shapes, finiteness and symmetry; positive definiteness of ``M``
    is checked by :meth:`check_mass` (called by the solvers).

    Examples
    --------
    A two-DOF chain (k₁ to ground, k₂ between the masses):

    >>> import numpy as np
    >>> s = System(M=np.diag([2.0, 1.0]), K=[[300.0, -100.0], [-100.0, 100.0]], dofs=["1:ux", "2:ux"])
    >>> s.n_dof, s.index("2:ux")
    (2, 1)
    """

    M: sp.csr_matrix
    K: sp.csr_matrix
    dofs: DofIndex
    C: sp.csr_matrix | None = None
    name: str = ""
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        M = as_sparse_matrix(self.M, "M")
        K = as_sparse_matrix(self.K, "K")
        dofs = self.dofs if isinstance(self.dofs, DofIndex) else DofIndex(self.dofs)
        if M.shape != K.shape:
            raise MatrixError(f"M has shape {M.shape} but K has shape {K.shape}")
        if len(dofs) != M.shape[0]:
            raise MatrixError(f"{len(dofs)} DOF labels given for matrices of size {M.shape[0]}")
        _check_symmetric(M, "M")
        _check_symmetric(K, "K")
        C = None
        if self.C is not None:
            C = as_sparse_matrix(self.C, "C")
            if C.shape != M.shape:
                raise MatrixError(f"C has shape {C.shape} but M has shape {M.shape}")
            _check_symmetric(C, "C")
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "dofs", dofs)

    @property
    def n_dof(self) -> int:
        """Number of DOFs (rows of M and K)."""
        return self.M.shape[0]

    @property
    def labels(self) -> list[str]:
        """DOF labels ``"node:comp"`` in row order."""
        return self.dofs.labels

    def index(self, dof: DofLike) -> int:
        """Row of one DOF (:class:`~frfdd.errors.UnknownDofError` if absent)."""
        return self.dofs.index(dof)

    def indices(self, dofs: DofLike | Iterable[DofLike]) -> np.ndarray:
        """Rows of several DOFs."""
        return self.dofs.indices(dofs)  # type: ignore[arg-type]

    def check_mass(self) -> None:
        """Raise :class:`~frfdd.errors.MatrixError` unless M is positive definite.

        Massless DOFs (zero diagonal) are named.  Up to ``DENSE_CHECK_LIMIT`` DOFs a dense
        Cholesky factorisation decides; above it, a positive diagonal and a sparse LU with
        positive pivots of the symmetric matrix are required.
        """
        if self._cache.get("mass_ok"):
            return
        diag = self.M.diagonal()
        bad = np.flatnonzero(diag <= 0.0)
        if bad.size:
            names = ", ".join(repr(self.dofs.labels[i]) for i in bad[:6])
            more = f" and {bad.size - 6} more" if bad.size > 6 else ""
            raise MatrixError(
                f"M is not positive definite: massless or negative-mass DOFs {names}{more} "
                "(add mass or condense these DOFs statically before solving)"
            )
        if self.n_dof <= DENSE_CHECK_LIMIT:
            try:
                scipy.linalg.cholesky(self.M.toarray(), lower=True, check_finite=False)
            except np.linalg.LinAlgError:
                raise MatrixError("M is not positive definite (its Cholesky factorisation fails)") from None
        else:
            import scipy.sparse.linalg as spla

            lu = spla.splu(self.M.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                           options={"SymmetricMode": True})
            if np.any(lu.U.diagonal() <= 0.0):
                raise MatrixError("M is not positive definite (a non-positive pivot in its factorisation)")
        self._cache["mass_ok"] = True

    def with_matrices(self, M=None, K=None, C=None, name: str | None = None) -> "System":
        """A copy with some matrices replaced (same DOFs)."""
        return System(
            M=self.M if M is None else M,
            K=self.K if K is None else K,
            dofs=self.dofs,
            C=self.C if C is None else C,
            name=self.name if name is None else name,
        )

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<System{label}: {self.n_dof} DOFs, nnz(K)={self.K.nnz}, nnz(M)={self.M.nnz}>"
