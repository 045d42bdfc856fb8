"""Damping models.

Each model gives two views of itself:

* ``modal(modes, system)`` → ``(eta, c_modal)``: the structural loss factor and the
  modal viscous matrix ``Φᵀ C Φ`` (a vector when it is diagonal), used by modal
  superposition with the denominator ``ω_r² (1 + iη) − ω² + iω c_r``;
* ``physical(system)`` → ``(eta, C)``: loss factor and viscous matrix for the direct
  dynamic stiffness ``K (1 + iη) + iω C − ω² M``.

Units: ζ and η dimensionless, α in 1/s, β in s, C in N·s/m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from frfdd.dynamics.modes import Modes, normal_modes
from frfdd.errors import DampingError
from frfdd.system import System, as_sparse_matrix

__all__ = ["ModalDamping", "RayleighDamping", "HystereticDamping", "ViscousDamping", "modal_damping_matrix",
           "Damping"]


@dataclass(frozen=True)
class ModalDamping:
    """Viscous modal damping ratios, one per elastic mode in frequency order.

    Parameters
    ----------
    zeta
        A single ratio for every mode, or ratios of the 1st, 2nd, … elastic mode (e.g. 0.012 = 1.2 %).
    default
        Ratio of the modes beyond the list (default: the last listed value).

    Rigid-body modes get no damping.  The direct path realises modal damping as the matrix
    ``C = M Φ diag(2 ζ_r ω_r) Φᵀ M`` over all modes, which reproduces the same FRFs exactly.

    >>> ModalDamping([0.012, 0.01], default=0.005).ratios(4).tolist()
    [0.012, 0.01, 0.005, 0.005]
    """

    zeta: float | Sequence[float]
    default: float | None = None

    def __post_init__(self) -> None:
        try:
            values = np.atleast_1d(np.asarray(self.zeta, dtype=float))
        except (TypeError, ValueError):
            raise DampingError(f"ModalDamping: zeta must be non-negative finite ratios (numbers), got {self.zeta!r}") \
                from None
        if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)) or np.any(values < 0):
            raise DampingError(f"ModalDamping: zeta must be non-negative finite ratios, got {self.zeta!r}")
        if self.default is not None and not (np.isfinite(self.default) and self.default >= 0):
            raise DampingError(f"ModalDamping: default must be a non-negative ratio, got {self.default!r}")
        object.__setattr__(self, "zeta", tuple(values.tolist()) if values.size > 1 else float(values[0]))

    def ratios(self, n_elastic: int) -> np.ndarray:
        """Ratios of the first ``n_elastic`` elastic modes."""
        values = np.atleast_1d(np.asarray(self.zeta, dtype=float))
        fill = values[-1] if self.default is None else self.default
        out = np.full(n_elastic, fill)
        out[: min(values.size, n_elastic)] = values[:n_elastic]
        return out

    def per_mode(self, modes: Modes) -> np.ndarray:
        """Ratio of every mode of ``modes`` (0 for rigid-body modes)."""
        zeta = np.zeros(modes.n_modes)
        zeta[~modes.rigid] = self.ratios(int(np.count_nonzero(~modes.rigid)))
        return zeta

    def modal(self, modes: Modes, system: System) -> tuple[float, np.ndarray]:
        """Loss factor 0 and the modal viscous terms ``2 ζ_r ω_r`` (1/s) of ``modes``."""
        return 0.0, 2.0 * self.per_mode(modes) * modes.omega

    def physical(self, system: System) -> tuple[float, sp.csr_matrix]:
        """Loss factor 0 and the matrix ``C = M Φ diag(2ζω) Φᵀ M`` over all modes (N·s/m)."""
        return 0.0, modal_damping_matrix(system, self).C


@dataclass(frozen=True)
class RayleighDamping:
    """Proportional damping ``C = α M + β K``; ``ζ_r = α/(2ω_r) + β ω_r/2``.

    Parameters
    ----------
    alpha
        Mass coefficient, 1/s.
    beta
        Stiffness coefficient, s.
    """

    alpha: float = 0.0
    beta: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.alpha) and np.isfinite(self.beta)) or self.alpha < 0 or self.beta < 0:
            raise DampingError(f"RayleighDamping: alpha and beta must be non-negative, got {self.alpha!r}, {self.beta!r}")

    @classmethod
    def from_ratios(cls, f1: float, zeta1: float, f2: float, zeta2: float) -> "RayleighDamping":
        """Coefficients that give ``zeta1`` at ``f1`` Hz and ``zeta2`` at ``f2`` Hz."""
        w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
        a = np.array([[1 / (2 * w1), w1 / 2], [1 / (2 * w2), w2 / 2]])
        alpha, beta = np.linalg.solve(a, [zeta1, zeta2])
        return cls(float(alpha), float(beta))

    def ratio(self, omega: np.ndarray) -> np.ndarray:
        """ζ at circular frequencies ω (rad/s)."""
        omega = np.asarray(omega, dtype=float)
        with np.errstate(divide="ignore"):
            return np.where(omega > 0, self.alpha / (2 * omega) + self.beta * omega / 2, np.inf)

    def modal(self, modes: Modes, system: System) -> tuple[float, np.ndarray]:
        """Loss factor 0 and the modal terms ``α + β ω_r²`` (1/s)."""
        return 0.0, self.alpha + self.beta * modes.omega2

    def physical(self, system: System) -> tuple[float, sp.csr_matrix]:
        """Loss factor 0 and ``C = α M + β K`` (N·s/m)."""
        return 0.0, (self.alpha * system.M + self.beta * system.K).tocsr()


@dataclass(frozen=True)
class HystereticDamping:
    """Structural (hysteretic) damping: complex stiffness ``K (1 + iη)``; η ≈ 2ζ at resonance.

    Parameters
    ----------
    eta
        Loss factor.
    """

    eta: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.eta) and self.eta >= 0):
            raise DampingError(f"HystereticDamping: eta must be a non-negative loss factor, got {self.eta!r}")

    def modal(self, modes: Modes, system: System) -> tuple[float, np.ndarray]:
        """Loss factor η and no viscous terms."""
        return float(self.eta), np.zeros(modes.n_modes)

    def physical(self, system: System) -> tuple[float, None]:
        """Loss factor η and no viscous matrix."""
        return float(self.eta), None


@dataclass(frozen=True, eq=False)
class ViscousDamping:
    """A viscous damping matrix ``C`` (N·s/m) over the system's DOFs.

    It stays what it is when the system changes, which is what a damage catalogue needs
    (see :func:`modal_damping_matrix`).  Non-proportional ``C`` is exact on the direct path;
    the modal path then solves the coupled modal equations (exact with all modes).
    """

    C: sp.csr_matrix

    def __post_init__(self) -> None:
        object.__setattr__(self, "C", as_sparse_matrix(self.C, "C"))

    def _check(self, system: System) -> None:
        if self.C.shape != system.M.shape:
            raise DampingError(f"ViscousDamping: C has shape {self.C.shape}, the system has {system.n_dof} DOFs")

    def modal(self, modes: Modes, system: System) -> tuple[float, np.ndarray]:
        """Loss factor 0 and ``Φᵀ C Φ`` (a vector when diagonal to 1e-10), 1/s."""
        self._check(system)
        c_modal = modes.shapes.T @ (self.C @ modes.shapes)
        off = c_modal - np.diag(np.diag(c_modal))
        scale = np.abs(np.diag(c_modal)).max(initial=0.0)
        if scale == 0.0 or np.abs(off).max(initial=0.0) <= 1e-10 * scale:
            return 0.0, np.diag(c_modal).copy()
        return 0.0, c_modal

    def physical(self, system: System) -> tuple[float, sp.csr_matrix]:
        """Loss factor 0 and the matrix C itself (N·s/m)."""
        self._check(system)
        return 0.0, self.C


Damping = ModalDamping | RayleighDamping | HystereticDamping | ViscousDamping


def modal_damping_matrix(system: System, damping: ModalDamping | float | Sequence[float],
                         modes: Modes | None = None) -> ViscousDamping:
    """The viscous matrix ``C = M Φ diag(2 ζ_r ω_r) Φᵀ M`` of modal ratios on a reference model.

    With all modes of ``system`` the result reproduces the modal damping of that system
    exactly; kept fixed, it damps a modified (damaged) system without re-deriving ratios
    from its changed mode order.

    Parameters
    ----------
    system
        The reference system.
    damping
        A :class:`ModalDamping` or ratios for one.
    modes
        Modes to use (default: all modes of ``system``, dense).

    >>> import numpy as np
    >>> s = System(M=np.eye(2), K=[[2.0, -1.0], [-1.0, 2.0]], dofs=["1:ux", "2:ux"])
    >>> C = modal_damping_matrix(s, 0.1).C.toarray()
    >>> m = normal_modes(s)
    >>> np.allclose(np.diag(m.shapes.T @ C @ m.shapes), 2 * 0.1 * m.omega)
    True
    """
    if not isinstance(damping, ModalDamping):
        damping = ModalDamping(damping)
    if modes is None:
        modes = normal_modes(system, method="dense")
    zeta = damping.per_mode(modes)
    mphi = system.M @ modes.shapes
    C = (mphi * (2.0 * zeta * modes.omega)) @ mphi.T
    C = 0.5 * (C + C.T)
    return ViscousDamping(C)
