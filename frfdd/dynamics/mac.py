"""Modal assurance criterion and mode pairing."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frfdd.errors import PairingError
from frfdd.ties import best_assignment

__all__ = ["mac", "pair_modes", "ModePairing"]


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the columns of ``a`` and of ``b``.

    ``MAC_ij = |a_iᴴ b_j|² / ((a_iᴴ a_i)(b_jᴴ b_j))``, in [0, 1]; real or complex shapes.

    Parameters
    ----------
    a, b
        Shapes as columns, ``(n_dof, n_a)`` and ``(n_dof, n_b)`` (1-D arrays count as one column).

    Returns
    -------
    numpy.ndarray
        ``(n_a, n_b)``.

    >>> import numpy as np
    >>> a = np.array([[1.0, 0.0], [0.0, 1.0]])
    >>> mac(a, np.array([[2.0], [2.0]])).ravel().tolist()
    [0.5, 0.5]
    """
    a = np.asarray(a)
    b = np.asarray(b)
    a = a[:, None] if a.ndim == 1 else a
    b = b[:, None] if b.ndim == 1 else b
    if a.shape[0] != b.shape[0]:
        raise PairingError(f"mac: shapes have {a.shape[0]} and {b.shape[0]} rows; they must share DOFs")
    cross = np.abs(a.conj().T @ b) ** 2
    norms = np.outer(np.einsum("ij,ij->j", a.conj(), a).real, np.einsum("ij,ij->j", b.conj(), b).real)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(norms > 0, cross / norms, 0.0)
    return np.clip(out, 0.0, 1.0)


@dataclass(frozen=True)
class ModePairing:
    """Pairs of modes of set A and set B.

    Attributes
    ----------
    pairs
        ``(i, j)`` index pairs (A, B), in the order of A.
    mac
        MAC of each pair.
    threshold
        Minimum MAC a pair needed.
    unpaired_a, unpaired_b
        Indices left without a partner.
    mac_matrix
        The full MAC matrix (n_a, n_b).
    """

    pairs: list[tuple[int, int]]
    mac: np.ndarray
    threshold: float
    unpaired_a: list[int]
    unpaired_b: list[int]
    mac_matrix: np.ndarray

    def table(self) -> list[dict]:
        """One row per pair: ``a``, ``b``, ``mac``."""
        return [{"a": i, "b": j, "mac": float(v)} for (i, j), v in zip(self.pairs, self.mac)]


def pair_modes(a: np.ndarray, b: np.ndarray, threshold: float = 0.8) -> ModePairing:
    """Pair the columns of ``a`` with those of ``b`` one-to-one, maximising the total MAC.

    Only pairs with MAC ≥ ``threshold`` take part: the most such pairs, then the largest total
    MAC (optimal, not greedy); MACs equal to within round-off are decided by the tie rule of
    :func:`~frfdd.ties.best_assignment` (the pairing closest to the order of
    the columns).

    >>> import numpy as np
    >>> a = np.eye(3)
    >>> p = pair_modes(a, a[:, [2, 0]], threshold=0.5)
    >>> p.pairs, p.unpaired_a
    ([(0, 1), (2, 0)], [1])
    """
    matrix = mac(a, b)
    pairs = best_assignment(matrix, matrix >= threshold)
    values = np.array([matrix[i, j] for i, j in pairs])
    paired_a = {i for i, _ in pairs}
    paired_b = {j for _, j in pairs}
    return ModePairing(
        pairs=pairs,
        mac=values,
        threshold=threshold,
        unpaired_a=[i for i in range(matrix.shape[0]) if i not in paired_a],
        unpaired_b=[j for j in range(matrix.shape[1]) if j not in paired_b],
        mac_matrix=matrix,
    )
