"""Antiresonance sensitivities (eq 7 of the truss paper)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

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
    lam = zeros.omega2
    # The vectors on all DOFs, zero at the removed column q (x) and row p (y): then
    # yᵀ A_pq x = Yᵀ A X for any A, and the full sparse products need no sub-matrices.
    x = np.zeros((system.n_dof, lam.size))
    y = np.zeros((system.n_dof, lam.size))
    x[cols], y[rows] = zeros.right, zeros.left
    norm = np.einsum("ir,ir->r", y, system.M @ x)
    out = np.empty((lam.size, len(derivatives)))
    for j, d in enumerate(derivatives):
        out[:, j] = (np.einsum("ir,ir->r", y, d.dK @ x) - lam * np.einsum("ir,ir->r", y, d.dM @ x)) / norm
    return out
