"""Matrices linear in group factors: ``A(f) = A(f₀) + Σ_g (f_g − f₀_g) A_g``.

An element's stiffness is linear in its modulus (and a beam's in its section constants), its mass
in its density, so a system matrix whose element groups are scaled by factors ``f_g`` is linear
in them: ``K(f) = K_rest + Σ_g f_g K_g``.  Updating parameters, member scatter, the truss's
parametric model and the variant engine's reduced stiffness are all this form;
:class:`GroupScaling` is its one implementation.  It holds the matrix at reference factors ``f₀``
(``0``: the part no factor scales; ``1``: the nominal matrix) and each group's part, stored in
the way its users evaluate it:

* a dense stack ``(n_groups, *shape)``: small matrices evaluated for many factor rows at once
  (a reduced basis's ``Ψᵀ K_g Ψ``; :meth:`GroupScaling.batch` is one ``tensordot`` over groups);
* a flat sparse stack, ``scipy.sparse`` ``(n_groups, prod(shape))``: element blocks of a dense
  system matrix (one sparse product over every group);
* a sequence of ``n_groups`` arrays or sparse matrices of the result's shape, summed one by one
  in group order (sparse system matrices, or the data of a fixed sparsity pattern).

:meth:`GroupScaling.from_elements` forms the parts from element contributions
(:class:`~frfdd.fe.ElementMatrices`), either in system coordinates or projected on a basis.

Examples
--------
A chain of two springs, ``k₁`` to the ground and ``k₂`` between the masses, has
``K = [[k₁ + k₂, −k₂], [−k₂, k₂]]``:

>>> import numpy as np
>>> k1, k2 = np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[1.0, -1.0], [-1.0, 1.0]])
>>> chain = GroupScaling(np.zeros((2, 2)), np.stack([k1, k2]), names=("k1", "k2"))
>>> chain([200.0, 100.0]).tolist()
[[300.0, -100.0], [-100.0, 100.0]]
>>> chain.batch([[200.0, 100.0], [1.0, 2.0]])[1].tolist()
[[3.0, -2.0], [-2.0, 2.0]]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from frfdd.errors import MatrixError

__all__ = ["GroupScaling"]


def _dense(matrix) -> np.ndarray:
    return matrix.toarray() if sp.issparse(matrix) else np.asarray(matrix, dtype=float)


class GroupScaling:
    """A matrix linear in group factors, ``A(f) = A(f₀) + Σ_g (f_g − f₀_g) A_g``.

    Parameters
    ----------
    reference
        ``A(f₀)``, shape ``S``: a dense array, or a ``scipy.sparse`` matrix (then ``parts`` must be
        sparse too, a flat stack or a sequence, and every value is sparse).  Units of the matrix
        (N/m, kg, …).
    parts
        ``A_g = ∂A/∂f_g``, in the matrix's units per unit factor: a dense array ``(n_groups, *S)``,
        a ``scipy.sparse`` matrix ``(n_groups, prod(S))`` (row ``g`` the row-major entries of
        ``A_g``), or a sequence of ``n_groups`` arrays or sparse matrices of shape ``S``.
    at
        The reference factors ``f₀``: one for every group, or ``(n_groups,)`` (dimensionless).
        ``0`` makes ``reference`` the unscaled rest; ``1`` the matrix as modelled.
    names
        Optional group names (``n_groups``).

    Attributes
    ----------
    reference, parts, at, names
        As given (``reference`` as a float array or CSR matrix, ``parts`` as stored).

    Raises
    ------
    MatrixError
        Parts whose shapes do not match the reference, or names or reference factors of the
        wrong length.

    Notes
    -----
    The sum is formed in a fixed order, so equal inputs give equal bits: a stack by one
    ``tensordot`` over the groups, a flat stack by one sparse product (each entry summed in group
    order), a sequence term by term in group order, starting from ``reference``.  A diagonal
    reference (a reduced basis's ``Λ``) is added to the diagonal alone.
    """

    def __init__(self, reference, parts, *, at: float | Sequence[float] = 0.0,
                 names: Sequence[str] | None = None):
        self.reference = reference.tocsr() if sp.issparse(reference) else np.asarray(reference, dtype=float)
        shape = self.reference.shape
        if sp.issparse(parts):
            self._kind, self.parts = "flat", parts.tocsr()
            if self.parts.ndim != 2 or self.parts.shape[1] != int(np.prod(shape)):
                raise MatrixError(f"GroupScaling: a flat stack of parts must be (n_groups, {int(np.prod(shape))}), "
                                  f"got {self.parts.shape}")
        elif isinstance(parts, np.ndarray):
            self._kind, self.parts = "stack", np.asarray(parts, dtype=float)
            if self.parts.shape[1:] != shape:
                raise MatrixError(f"GroupScaling: a stack of parts must be (n_groups, {', '.join(map(str, shape))}), "
                                  f"got {self.parts.shape}")
        else:
            convert = (lambda p: sp.csr_matrix(p, dtype=float)) if sp.issparse(self.reference) else _dense
            self._kind, self.parts = "sequence", tuple(convert(p) for p in parts)
            bad = [g for g, p in enumerate(self.parts) if p.shape != shape]
            if bad:
                raise MatrixError(f"GroupScaling: part {bad[0]} has shape {self.parts[bad[0]].shape}, "
                                  f"the reference {shape}")
        if sp.issparse(self.reference) and self._kind == "stack":
            raise MatrixError("GroupScaling: a sparse reference needs sparse parts (a flat stack or a sequence)")
        n = self.n_groups
        self.at = np.broadcast_to(np.asarray(at, dtype=float), (n,)) if np.ndim(at) == 0 else np.asarray(at, float)
        if self.at.shape != (n,):
            raise MatrixError(f"GroupScaling: {self.at.size} reference factors for {n} groups")
        self.names = None if names is None else tuple(names)
        square = not sp.issparse(self.reference) and self.reference.ndim == 2 and shape[0] == shape[1]
        diagonal = np.diagonal(self.reference) if square else None
        self._diagonal = diagonal.copy() if square and np.array_equal(self.reference, np.diag(diagonal)) else None
        if self.names is not None and len(self.names) != n:
            raise MatrixError(f"GroupScaling: {len(self.names)} names for {n} groups")

    @property
    def n_groups(self) -> int:
        """The number of groups (factors)."""
        return len(self.parts) if self._kind == "sequence" else int(self.parts.shape[0])

    @property
    def shape(self) -> tuple[int, ...]:
        """The matrix's shape ``S``."""
        return tuple(self.reference.shape)

    def _delta(self, factors, ndim: int) -> np.ndarray:
        factors = np.asarray(factors, dtype=float)
        if factors.ndim != ndim or factors.shape[-1] != self.n_groups:
            want = f"({self.n_groups},)" if ndim == 1 else f"(n, {self.n_groups})"
            raise MatrixError(f"GroupScaling: factors must be {want}, got shape {factors.shape}")
        return factors - self.at

    def __call__(self, factors: Sequence[float]) -> np.ndarray | sp.csr_matrix:
        """``A(f)`` for one factor per group, ``(n_groups,)``: dense, or sparse when the reference is.

        In a sequence of parts, the groups at their reference factor are skipped.
        """
        delta = self._delta(factors, 1)
        if self._kind == "flat" and sp.issparse(self.reference):  # sparse: Σ_g δ_g A_g as one sparse row
            row = (sp.csr_matrix(delta[None]) @ self.parts).tocoo()
            rows, cols = np.divmod(row.col, self.shape[1])
            return (self.reference + sp.csr_matrix((row.data, (rows, cols)), shape=self.shape)).tocsr()
        if self._kind != "sequence":
            return self.batch(np.asarray(factors, dtype=float)[None])[0]
        out = self.reference.copy()
        for d, part in zip(delta, self.parts):
            if d == 0.0:
                continue
            if sp.issparse(out):
                out = out + d * part
            else:
                out += d * part
        return out

    def batch(self, factors) -> np.ndarray:
        """``A(f)`` for each row of ``factors`` ``(n, n_groups)``: a dense ``(n, *S)`` array."""
        delta = self._delta(factors, 2)
        if sp.issparse(self.reference):
            raise MatrixError("GroupScaling.batch: sparse matrices are evaluated one factor row at a time")
        if self._kind == "stack":
            out = np.tensordot(delta, self.parts, axes=(1, 0))
        elif self._kind == "flat":
            out = np.asarray(self.parts.T @ delta.T).T.reshape(delta.shape[0], *self.shape)
        else:
            out = np.zeros((delta.shape[0], *self.shape))
            for g, part in enumerate(self.parts):
                out += delta[:, g].reshape(-1, *(1,) * part.ndim) * part
        if self._diagonal is not None:  # a diagonal reference (a reduced basis's Λ): its diagonal alone
            i = np.arange(self.shape[0])
            out[:, i, i] += self._diagonal
        else:
            out += self.reference
        return out

    def derivative(self, group: int | str) -> np.ndarray | sp.csr_matrix:
        """``∂A/∂f_g = A_g`` of group ``group`` (an index, or a name): dense, or sparse as stored."""
        g = self.names.index(group) if isinstance(group, str) and self.names is not None else int(group)
        if self._kind == "flat":
            return self.parts[g].toarray().reshape(self.shape)
        return self.parts[g]

    def project(self, basis: np.ndarray) -> GroupScaling:
        """The same form in the coordinates of ``basis`` ``Ψ`` ``(n, m)``: ``Ψᵀ A(f) Ψ`` for every ``f``.

        The reference and each part are projected (``Ψᵀ A_g Ψ``, symmetrised exactly) and stacked.
        """
        psi = np.asarray(basis, dtype=float)
        if len(self.shape) != 2 or self.shape[0] != psi.shape[0]:
            raise MatrixError(f"GroupScaling.project: a basis of {psi.shape[0]} rows for a {self.shape} matrix")
        n = self.shape[1]
        terms = np.zeros((self.n_groups, psi.shape[1], psi.shape[1]))
        for g in range(self.n_groups):
            part = self.parts[g]
            if self._kind == "flat":
                rows, cols = np.divmod(part.indices, n)
                used = np.unique(np.r_[rows, cols])
                block = np.zeros((used.size, used.size))
                np.add.at(block, (np.searchsorted(used, rows), np.searchsorted(used, cols)), part.data)
                p = psi[used]
                terms[g] = p.T @ block @ p
            else:
                terms[g] = psi.T @ (part @ psi)
        _symmetrise(terms)
        reference = psi.T @ (self.reference @ psi)
        return GroupScaling(0.5 * (reference + reference.T), terms, at=self.at, names=self.names)

    @classmethod
    def from_elements(cls, groups: Sequence[Sequence], reference, *, at: float | Sequence[float] = 1.0,
                      basis: np.ndarray | None = None, matrix: str = "K",
                      names: Sequence[str] | None = None) -> GroupScaling:
        """Parts from element contributions: ``A_g = Σ_{e ∈ g} A_e`` (``matrix`` ``"K"`` or ``"M"``).

        Parameters
        ----------
        groups
            Per group, its elements' contributions (:class:`~frfdd.fe.ElementMatrices`: ``dofs``
            and dense ``K``, ``M`` blocks on them).
        reference
            The matrix at ``at``, in system coordinates, or in the basis's (``(m, m)``) when
            ``basis`` is given.
        at, names
            As :class:`GroupScaling`.
        basis
            ``Ψ`` ``(n_dof, m)``: the parts are projected, ``Σ_e Ψ_eᵀ A_e Ψ_e`` on each element's
            rows (symmetrised exactly), as a dense stack; ``None``: a flat sparse stack in
            system coordinates.
        """
        if matrix not in ("K", "M"):
            raise MatrixError(f"GroupScaling.from_elements: matrix must be 'K' or 'M', got {matrix!r}")
        if basis is not None:
            psi = np.asarray(basis, dtype=float)
            terms = np.zeros((len(groups), psi.shape[1], psi.shape[1]))
            for g, parts in enumerate(groups):
                for part in parts:
                    p = psi[np.asarray(part.dofs)]
                    terms[g] += p.T @ getattr(part, matrix) @ p
            _symmetrise(terms)
            return cls(reference, terms, at=at, names=names)
        n = np.shape(reference)[0]
        rows, positions, values = [], [], []
        for g, parts in enumerate(groups):
            for part in parts:
                dofs = np.asarray(part.dofs, dtype=np.int64)
                positions.append((dofs[:, None] * n + dofs[None, :]).ravel())
                values.append(np.asarray(getattr(part, matrix), dtype=float).ravel())
                rows.append(np.full(dofs.size**2, g))
        cat = (lambda x, dtype: np.concatenate(x) if x else np.zeros(0, dtype))
        flat = sp.csr_matrix((cat(values, float), (cat(rows, np.int64), cat(positions, np.int64))),
                             shape=(len(groups), n * n))
        return cls(reference, flat, at=at, names=names)


def _symmetrise(terms: np.ndarray) -> None:
    """``T ← (T + Tᵀ)/2`` for each matrix of a stack, in place (no whole-stack temporaries)."""
    for term in terms:
        np.multiply(np.add(term, term.T, out=term), 0.5, out=term)
