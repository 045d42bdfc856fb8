"""Eigenvalue (eq 4 of the truss paper) and mode-shape (Nelson) sensitivities."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from frfdd.dynamics.modes import DEGENERATE_RTOL, Modes, degenerate_groups
from frfdd.system import System

__all__ = ["MatrixDerivative", "eigenvalue_sensitivities", "mode_shape_sensitivity", "mode_shape_sensitivities",
           "close_eigenvalue_groups"]


@dataclass(frozen=True, eq=False)
class MatrixDerivative:
    """``∂K/∂θ`` and ``∂M/∂θ`` of one parameter (units of K and M per unit of θ)."""

    dK: sp.csr_matrix
    dM: sp.csr_matrix
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "dK", sp.csr_matrix(self.dK))
        object.__setattr__(self, "dM", sp.csr_matrix(self.dM))


def eigenvalue_sensitivities(modes: Modes, derivatives: Sequence[MatrixDerivative]) -> np.ndarray:
    """``∂λ_r/∂θ_j = φ_rᵀ (∂K/∂θ_j − λ_r ∂M/∂θ_j) φ_r`` for mass-normalised φ_r.

    Parameters
    ----------
    modes
        Mass-normalised modes (``λ = ω²`` in rad²/s²).
    derivatives
        One :class:`MatrixDerivative` per parameter.

    Returns
    -------
    numpy.ndarray
        ``(n_modes, n_params)``, rad²/s² per unit of each parameter.  Undefined for repeated
        eigenvalues (see :func:`close_eigenvalue_groups`).

    Examples
    --------
    One spring–mass: λ = k/m, so ∂λ/∂k = 1/m.

    >>> import numpy as np
    >>> from frfdd.dynamics import modes
    >>> s = System(M=[[2.0]], K=[[50.0]], dofs=["1:ux"])
    >>> eigenvalue_sensitivities(modes(s), [MatrixDerivative(dK=[[1.0]], dM=[[0.0]])]).tolist()
    [[0.5]]
    """
    phi = modes.shapes
    out = np.empty((modes.n_modes, len(derivatives)))
    for j, d in enumerate(derivatives):
        out[:, j] = np.einsum("ir,ir->r", phi, d.dK @ phi) - modes.omega2 * np.einsum("ir,ir->r", phi, d.dM @ phi)
    return out


def mode_shape_sensitivity(system: System, modes: Modes, mode: int, derivative: MatrixDerivative) -> np.ndarray:
    """Derivative of one mass-normalised mode shape (exact, all DOFs); see :func:`mode_shape_sensitivities`.

    Returns
    -------
    numpy.ndarray
        ``(n_dof,)``, per unit of the parameter.
    """
    return mode_shape_sensitivities(system, modes, mode, [derivative])[:, 0]


def close_eigenvalue_groups(omega2: np.ndarray, rtol: float = 1e-3) -> list[list[int]]:
    """Groups of indices (ascending ``omega2``) whose neighbours differ by less than ``rtol`` relative.

    Their individual derivatives are not defined; callers warn about them.

    >>> close_eigenvalue_groups([1.0, 1.00001, 2.0, 3.0, 3.0])
    [[0, 1], [3, 4]]
    """
    values = np.asarray(omega2, dtype=float)
    groups: list[list[int]] = []
    current = [0] if values.size else []
    for i in range(1, values.size):
        if abs(values[i] - values[i - 1]) <= rtol * max(abs(values[i]), abs(values[i - 1])):
            current.append(i)
        else:
            if len(current) > 1:
                groups.append(current)
            current = [i]
    if len(current) > 1:
        groups.append(current)
    return groups


def mode_shape_sensitivities(system: System, modes: Modes, mode: int,
                             derivatives: Sequence[MatrixDerivative]) -> np.ndarray:
    """Derivative of one mass-normalised mode shape for several parameters, with one factorisation.

    ``∂φ = v − ½ (φᵀ ∂M φ) φ`` with ``v`` M-orthogonal to ``φ``, solving
    ``(K − λM) v = −(∂K − λ∂M) φ + ∂λ M φ`` — Nelson's equation, solved here through the
    deflated matrix ``K − λM + α (Mφ)(Mφ)ᵀ``, which is regular when λ is distinct and gives the
    same ``∂φ`` as Nelson's method with a DOF held at zero.

    For a repeated eigenvalue (the modes of ``modes`` that equal ``λ`` within
    :data:`~frfdd.dynamics.modes.DEGENERATE_RTOL`, which :func:`~frfdd.dynamics.modes` gives a
    canonical basis) all of them are deflated and the right-hand side is projected off their
    span: ``v`` then holds no component along the partners, which first-order theory leaves
    undetermined (they would need the second derivatives).  Nelson's singular solve would
    instead return round-off divided by a zero gap.

    Returns
    -------
    numpy.ndarray
        ``(n_dof, n_params)``, per unit of each parameter.
    """
    phi = modes.shapes[:, mode]
    lam = modes.omega2[mode]
    group = [mode]
    for g in degenerate_groups(modes.omega2, rtol=DEGENERATE_RTOL):
        if mode in g:
            group = g
    m_cluster = np.asarray(system.M @ modes.shapes[:, group])
    alpha = max(abs(lam), float(np.abs(modes.omega2).max(initial=0.0)) * 1e-6, 1.0)
    a = (system.K - lam * system.M).toarray() + alpha * (m_cluster @ m_cluster.T)
    lu = scipy.linalg.lu_factor(a, check_finite=False)
    cluster = modes.shapes[:, group]
    out = np.empty((system.n_dof, len(derivatives)))
    for j, d in enumerate(derivatives):
        dk_phi, dm_phi = d.dK @ phi, d.dM @ phi
        dlam = phi @ dk_phi - lam * (phi @ dm_phi)
        rhs = -(dk_phi - lam * dm_phi) + dlam * m_cluster[:, group.index(mode)]
        rhs -= m_cluster @ (cluster.T @ rhs)  # no-op for a distinct λ (φᵀ rhs = 0)
        v = scipy.linalg.lu_solve(lu, rhs, check_finite=False)
        out[:, j] = v - 0.5 * (phi @ dm_phi) * phi
    return out
