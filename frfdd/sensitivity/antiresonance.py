"""Antiresonance sensitivities (eq 7 of the truss paper)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.sparse import csr_matrix

from frfdd.dynamics.antiresonance import AntiresonanceModes
from frfdd.sensitivity.eigen import MatrixDerivative
from frfdd.system import System

__all__ = ["antiresonance_sensitivities"]


def antiresonance_sensitivities(system: System, zeros: AntiresonanceModes,
                                derivatives: Sequence[MatrixDerivative]) -> np.ndarray:
    """``∂λᵃ/∂θ_j = yᵀ (∂K_pq/∂θ_j − λᵃ ∂M_pq/∂θ_j) x / (yᵀ M_pq x)`` for every kept zero.

    ``K_pq``, ``M_pq`` and their derivatives are the full matrices with row p and column q
    removed; ``x`` and ``y`` are the right and left eigenvectors of the reduced pencil
    (equal for a driving point).

    Parameters
    ----------
    system
        The system the zeros belong to.
    zeros
        From :func:`frfdd.dynamics.antiresonance_modes`.
    derivatives
        One :class:`MatrixDerivative` per parameter.

    Returns
    -------
    numpy.ndarray
        ``(n_zeros, n_params)``, rad²/s² per unit of each parameter.
    """
    rows, cols = zeros.rows, zeros.cols
    x, y, lam = zeros.right, zeros.left, zeros.omega2
    m_pq = csr_matrix(system.M)[rows][:, cols]
    norm = np.einsum("ir,ir->r", y, m_pq @ x)
    out = np.empty((lam.size, len(derivatives)))
    for j, d in enumerate(derivatives):
        dk = d.dK[rows][:, cols]
        dm = d.dM[rows][:, cols]
        out[:, j] = (np.einsum("ir,ir->r", y, dk @ x) - lam * np.einsum("ir,ir->r", y, dm @ x)) / norm
    return out
