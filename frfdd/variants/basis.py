"""One case's reduced basis: Ritz vectors of the damaged model and its stiffness split by factor.

Each case is the undamaged model with its element changes (a removed element, a thinner
section, a factor on a group).  Its Ritz basis is the undamaged model's ``n_basis`` lowest modes
and static shapes ``K⁻¹ b``: unit loads at the boundary DOFs (the support varies over a decade and
more, which fixed-support modes cannot follow), the stiffest deformations of each element that
varies on its own, and every deformation of the changed elements.  One Cholesky factor and one
small eigenproblem per case give M-orthonormal vectors ``Ψ`` with ``ΨᵀKΨ = Λ``.

Stiffness is linear in every factor, so a variant's projected stiffness is

    ``ΨᵀK(f, t, s)Ψ = Λ + Σ_g (t f_g − 1) Ψᵀ K_g Ψ + (t − 1) Ψᵀ K_rest Ψ + (s − 1) Ψᵀ K_b Ψ``

(``f_g`` the factors, ``t`` the common modulus, ``s`` the boundary factor; mass fixed): the
:class:`CaseBasis` holds it as a :class:`~frfdd.fe.grouped.GroupScaling` at factors 1 whose
factors are ``(t f_g, t, s)``.  The modes outside the basis enter every variant through
the exact complement of the basis's flexibility at the sensors, ``K⁻¹ − Σ_basis ψψᵀ/λ`` and
``K⁻¹MK⁻¹ − Σ_basis ψψᵀ/λ²``, scaled by the modulus.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from frfdd.fe.grouped import GroupScaling

__all__ = ["CaseBasis", "case_basis", "stiffest_deformations"]


@dataclass(frozen=True, eq=False)
class CaseBasis:
    """One case's Ritz basis and its projected stiffness terms.

    Attributes
    ----------
    omega2
        ``(n_basis,)`` eigenvalues of the projected nominal case, (rad/s)².
    stiffness
        The projected stiffness ``ΨᵀKΨ`` as a :class:`~frfdd.fe.grouped.GroupScaling` at factors 1
        (reference ``diag(omega2)``): its parts ``Ψᵀ K_g Ψ`` per factor, then the rest's and the
        boundary's when the model has them (see ``has_rest``, ``has_boundary``), in N/m per
        unit factor (the basis is M-orthonormal).
    phi_out, phi_in
        ``(n_out, n_basis)``, ``(n_in, n_basis)`` the vectors at the sensors.
    residual, residual2, residual3
        ``(n_out, n_in)`` the complement's static (m/N), first and second dynamic (m/N·s², m/N·s⁴)
        terms (``residual3`` ``None`` for a two-term expansion).
    has_rest, has_boundary
        Whether ``terms`` ends with the rest's and the boundary's term.
    """

    omega2: np.ndarray
    stiffness: GroupScaling
    phi_out: np.ndarray
    phi_in: np.ndarray
    residual: np.ndarray
    residual2: np.ndarray
    has_rest: bool
    has_boundary: bool
    residual3: np.ndarray | None = None

    @property
    def terms(self) -> np.ndarray:
        """``(n_terms, n_basis, n_basis)`` the projected parts ``Ψᵀ K_g Ψ`` (``stiffness.parts``)."""
        return self.stiffness.parts


def stiffest_deformations(K_e: np.ndarray, count: int | None = None) -> np.ndarray:
    """The ``count`` stiffest deformations of an element (eigenvectors of ``K_e``, stiffest first).

    ``None``: all deformations that store energy (eigenvalues above 1e-9 of the largest: six for
    a 3-D beam, one for a rod).
    """
    values, vectors = np.linalg.eigh(K_e)
    vectors = vectors[:, ::-1]
    if count is None:
        count = int(np.count_nonzero(values > 1e-9 * max(float(values[-1]), 1e-300)))
    return vectors[:, :count]


def case_basis(K: np.ndarray, M: np.ndarray, modes: np.ndarray, loads: np.ndarray, factor_parts: list[list],
               rest_parts: list, boundary_parts: list, out_idx, in_idx, n_terms: int = 2) -> CaseBasis:
    """The :class:`CaseBasis` of a case's dense ``K``, ``M`` (see the module notes).

    Parameters
    ----------
    K, M
        The case's nominal stiffness and mass, dense and symmetric.
    modes
        ``(n_dof, n_basis)`` the undamaged model's lowest modes.
    loads
        ``(n_dof, n_loads)`` the static loads whose shapes join the basis.
    factor_parts, rest_parts, boundary_parts
        The case's element contributions (``ElementMatrices``) of each factor, of the rest and of
        the boundary (empty lists leave a term out).
    out_idx, in_idx
        Sensor rows.
    n_terms
        Terms of the complement's expansion in ``ω²``: 2 (static and first dynamic) or 3.
    """
    factor = scipy.linalg.cho_factor(K, check_finite=False)
    static = scipy.linalg.cho_solve(factor, loads, check_finite=False)
    trial = np.linalg.qr(np.hstack([modes, static]))[0]
    small_k, small_m = trial.T @ K @ trial, trial.T @ M @ trial
    lam, rot = scipy.linalg.eigh(0.5 * (small_k + small_k.T), 0.5 * (small_m + small_m.T), driver="gvd",
                                 check_finite=False)
    psi = trial @ rot  # M-orthonormal Ritz vectors, ψᵀ K ψ = diag(λ)
    groups = [*factor_parts, *([rest_parts] if rest_parts else []), *([boundary_parts] if boundary_parts else [])]
    stiffness = GroupScaling.from_elements(groups, np.diag(lam), at=1.0, basis=psi)
    n = K.shape[0]
    # the complement of the basis: K⁻¹ = Σ φφᵀ/ω², K⁻¹ M K⁻¹ = Σ φφᵀ/ω⁴ over all modes, minus the basis's part
    flex = scipy.linalg.cho_solve(factor, np.eye(n)[:, in_idx], check_finite=False)  # (n, n_in)
    flex2 = scipy.linalg.cho_solve(factor, M @ flex, check_finite=False)
    po, pi = psi[out_idx], psi[in_idx]
    residual = flex[out_idx] - (po / lam) @ pi.T
    residual2 = flex2[out_idx] - (po / lam**2) @ pi.T
    residual3 = None
    if n_terms == 3:
        flex3 = scipy.linalg.cho_solve(factor, M @ flex2, check_finite=False)
        residual3 = flex3[out_idx] - (po / lam**3) @ pi.T
    return CaseBasis(lam, stiffness, po, pi, residual, residual2, bool(rest_parts), bool(boundary_parts), residual3)
