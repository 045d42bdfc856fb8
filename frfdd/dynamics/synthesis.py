"""FRF synthesis: modal superposition (with residual compensation) and the direct solve."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from frfdd.dofs import DofLike, parse_dofs
from frfdd.dynamics.damping import Damping, ViscousDamping
from frfdd.dynamics.modes import DENSE_LIMIT, Modes, normal_modes
from frfdd.dynamics.response import FRF, QUANTITIES, TWO_PI, check_frequencies, modal_inverse, quantity_factor
from frfdd.errors import DampingError, OptionError, RigidBodyError, UnknownDofError
from frfdd.system import System

__all__ = ["frf", "modal_frf", "direct_frf", "residual_flexibility"]

def _resolve_damping(system: System, damping: Damping | None) -> Damping | None:
    if damping is None and system.C is not None:
        return ViscousDamping(system.C)
    return damping


def _refuse_zero_hz(system: System, freqs: np.ndarray, modes: Modes | None) -> None:
    if not np.any(freqs == 0.0):
        return
    lowest = modes if modes is not None else normal_modes(system, n=min(system.n_dof, 12))
    if lowest.n_rigid:
        count = f"at least {lowest.n_rigid}" if lowest.n_rigid == lowest.n_modes < system.n_dof else lowest.n_rigid
        raise RigidBodyError(
            f"an FRF at 0 Hz is undefined: the system has {count} rigid-body mode(s) "
            "(start the grid above 0 Hz or add supports)"
        )


def residual_flexibility(system: System, modes: Modes, inputs: Sequence[DofLike]) -> np.ndarray:
    """Static flexibility of the modes *not* in ``modes``, columns at the inputs, m/N.

    ``R = Σ_truncated φ_r φ_rᵀ / ω_r²``, computed without the truncated modes as
    ``(I − Φ Φᵀ M) K_σ⁻¹ (I − M Φ Φᵀ) f``: the kept modes (rigid-body ones included)
    are projected out of the load before a static solve with ``K_σ = K + |σ| M``.
    ``σ = 0`` when K is non-singular; otherwise ``|σ| = 1e-8 · ω²_max kept`` (relative error
    of that order on the truncated modes' terms).

    Returns
    -------
    numpy.ndarray
        ``(n_dof, n_in)``.
    """
    cols = system.indices(inputs)
    n = system.n_dof
    load = np.zeros((n, cols.size))
    load[cols, np.arange(cols.size)] = 1.0
    phi = modes.shapes
    load -= system.M @ (phi @ (phi.T @ load))
    shift = 0.0 if modes.n_rigid == 0 else 1e-8 * max(modes.omega2.max(), 1.0)
    k_shift = (system.K + shift * system.M).tocsc()
    if n <= DENSE_LIMIT:
        # LU without a condition warning: K_σ is near-singular when rigid-body modes are shifted
        # only slightly, but the load has no component along them.
        x = scipy.linalg.lu_solve(scipy.linalg.lu_factor(k_shift.toarray(), check_finite=False), load)
    else:
        x = spla.splu(k_shift).solve(load)
    x -= phi @ (phi.T @ (system.M @ x))
    return x


def modal_frf(system: System, freqs_hz, inputs, outputs, damping: Damping | None = None,
              modes: Modes | None = None, residual: bool = True) -> FRF:
    """Receptance by modal superposition (see :func:`frf`)."""
    freqs = check_frequencies(freqs_hz)
    in_dofs, out_dofs = parse_dofs(inputs), parse_dofs(outputs)
    in_idx, out_idx = system.indices(in_dofs), system.indices(out_dofs)
    if modes is None:
        modes = normal_modes(system)
    _refuse_zero_hz(system, freqs, modes)
    damping = _resolve_damping(system, damping)
    eta, c_modal = (0.0, np.zeros(modes.n_modes)) if damping is None else damping.modal(modes, system)
    omega = TWO_PI * freqs
    phi_out, phi_in = modes.shapes[out_idx], modes.shapes[in_idx]
    stiffness = modes.omega2 * (1.0 + 1j * eta)
    if c_modal.ndim == 1:
        data = np.einsum("om,fm,im->foi", phi_out, modal_inverse(omega, stiffness, c_modal), phi_in, optimize=True)
    else:
        data = np.empty((freqs.size, out_idx.size, in_idx.size), dtype=complex)
        for k, w in enumerate(omega):
            dyn = np.diag(stiffness - w**2) + 1j * w * c_modal
            data[k] = phi_out @ np.linalg.solve(dyn, phi_in.T)
    if residual and modes.n_modes < system.n_dof:
        flex = residual_flexibility(system, modes, in_dofs)[out_idx]
        data += flex[None, :, :] / (1.0 + 1j * eta)
    return FRF(freqs, data, out_dofs, in_dofs, "receptance")


def direct_frf(system: System, freqs_hz, inputs, outputs, damping: Damping | None = None) -> FRF:
    """Receptance by solving ``(K (1 + iη) + iω C − ω² M) x = f`` at every line (see :func:`frf`)."""
    freqs = check_frequencies(freqs_hz)
    in_dofs, out_dofs = parse_dofs(inputs), parse_dofs(outputs)
    in_idx, out_idx = system.indices(in_dofs), system.indices(out_dofs)
    system.check_mass()
    _refuse_zero_hz(system, freqs, None)
    damping = _resolve_damping(system, damping)
    eta, C = (0.0, None) if damping is None else damping.physical(system)
    n = system.n_dof
    load = np.zeros((n, in_idx.size), dtype=complex)
    load[in_idx, np.arange(in_idx.size)] = 1.0
    data = np.empty((freqs.size, out_idx.size, in_idx.size), dtype=complex)
    dense = n <= DENSE_LIMIT
    K = system.K.toarray() if dense else system.K.tocsc()
    M = system.M.toarray() if dense else system.M.tocsc()
    Cm = None if C is None else (C.toarray() if dense else sp.csc_matrix(C))
    for k, f in enumerate(freqs):
        w = TWO_PI * f
        dyn = K * (1.0 + 1j * eta) - w**2 * M
        if Cm is not None:
            dyn = dyn + 1j * w * Cm
        if dense:
            x = scipy.linalg.solve(dyn, load, check_finite=False)
        else:
            x = spla.splu(sp.csc_matrix(dyn)).solve(load)
        data[k] = x[out_idx]
    return FRF(freqs, data, out_dofs, in_dofs, "receptance")


def frf(system: System, freqs_hz, inputs: DofLike | Sequence[DofLike], outputs: DofLike | Sequence[DofLike], *,
        damping: Damping | None = None, quantity: str = "receptance", method: str = "modal",
        modes: Modes | None = None, n_modes: int | None = None, fmax_modes: float | None = None,
        residual: bool = True) -> FRF:
    """Frequency response functions of a system.

    Parameters
    ----------
    system
        The system.
    freqs_hz
        Spectral lines, Hz (strictly increasing; 0 Hz is refused when rigid-body modes exist).
    inputs, outputs
        Excitation and response DOFs (labels or tuples; one label is accepted).
    damping
        A damping model (:class:`ModalDamping`, :class:`RayleighDamping`,
        :class:`HystereticDamping`, :class:`ViscousDamping`); default ``system.C`` if set,
        else undamped.
    quantity
        ``"receptance"`` (m/N), ``"mobility"`` (m/(N·s)) or ``"accelerance"`` (m/(N·s²)).
    method
        ``"modal"``: superposition of real modes vectorised over frequency, with the static
        residual of the truncated modes when ``residual``; ``"direct"``: a solve of the
        dynamic stiffness at every line (the reference path).
    modes
        Precomputed modes for the modal path.  Otherwise all modes are used, or the lowest
        ``n_modes``, or those up to ``fmax_modes`` Hz.
    residual
        Add the residual (static) flexibility of the truncated modes.

    Returns
    -------
    FRF
        ``data`` of shape ``(n_freq, n_out, n_in)``.

    Examples
    --------
    One mass on one spring: ``H(ω) = 1 / (k − ω² m)``.

    >>> import numpy as np
    >>> s = System(M=[[2.0]], K=[[800.0]], dofs=["1:ux"])
    >>> H = frf(s, [1.0], "1:ux", "1:ux")
    >>> bool(np.isclose(H.data[0, 0, 0].real, 1 / (800.0 - (2 * np.pi) ** 2 * 2.0)))
    True
    """
    if method not in ("modal", "direct"):
        raise OptionError(f"method must be 'modal' or 'direct', got {method!r}")
    if quantity not in QUANTITIES:
        raise OptionError(f"quantity must be one of {sorted(QUANTITIES)}, got {quantity!r}")
    if damping is not None and not callable(getattr(damping, "modal", None)):
        raise DampingError(f"damping must be a damping model (ModalDamping(ζ), RayleighDamping, HystereticDamping, "
                           f"ViscousDamping) or None, got {damping!r}; for one ratio use ModalDamping({damping!r})")
    for name, dofs in (("inputs", inputs), ("outputs", outputs)):
        if not isinstance(dofs, str) and not isinstance(dofs, tuple) and len(list(dofs)) == 0:
            raise UnknownDofError(f"{name} is empty: give at least one DOF label such as '4:uy'")
    if method == "modal":
        if modes is None:
            if n_modes is None and fmax_modes is None:
                modes = normal_modes(system)
            else:
                modes = normal_modes(system, n=n_modes, fmax=fmax_modes)
        result = modal_frf(system, freqs_hz, inputs, outputs, damping, modes, residual)
    elif method == "direct":
        result = direct_frf(system, freqs_hz, inputs, outputs, damping)
    if quantity != "receptance":
        factor = quantity_factor(result.freqs, "receptance", quantity)
        result = FRF(result.freqs, result.data * factor[:, None, None], result.outputs, result.inputs, quantity)
    return result
