"""Exact FRFs of damaged variants: a Woodbury update of the baseline, and a full re-solve.

With a damping matrix ``C`` that stays fixed under damage, the dynamic stiffness of a
variant is ``Z_d(ω) = Z(ω) + P D(ω) Pᵀ`` with ``D = ΔK − ω² ΔM`` on the few DOFs the
damage touches (rank ≤ 12 per beam).  So the receptance follows exactly from the
baseline's, ``H = Z⁻¹``, at the outputs, the inputs and those DOFs:

    H_d[O, I] = H[O, I] − H[O, U] D (I + H[U, U] D)⁻¹ H[U, I].

No inverse of ``D`` is needed, so removals (singular ``ΔK``) are fine.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.catalogue.scenarios import Case, CaseDelta
from frfdd.dofs import parse_dofs
from frfdd.dynamics import ModalDamping, ViscousDamping, direct_frf, modal_damping_matrix, modes
from frfdd.dynamics.response import check_frequencies, quantity_factor
from frfdd.system import System

__all__ = ["Baseline", "CaseResult", "MECHANISM_RTOL"]

TWO_PI = 2.0 * np.pi
#: The sensors' columns of every row are synthesised in one product when they take at most this.
SENSOR_CACHE_BYTES = 64 * 2**20
#: A variant is a mechanism when the static map I + F_UU ΔK loses rank to this relative level.
MECHANISM_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class CaseResult:
    """FRFs of one case, or why there are none."""

    label: str
    data: np.ndarray | None
    failure: str = ""


class Baseline:
    """The undamaged system prepared for fast exact variants.

    Parameters
    ----------
    system
        Undamaged system (all modes are computed, dense).
    freqs_hz
        Spectral lines, Hz (above 0).
    inputs, outputs
        DOF labels.
    damping
        Modal ratios of the *baseline*; they become the fixed matrix
        ``C = M Φ diag(2ζω) Φᵀ M`` that every variant keeps.
    quantity
        ``receptance``, ``mobility`` or ``accelerance``.
    dofs
        System rows any case may change (default: all).
    store
        ``"modal"`` (default): the modes are kept and each case's few rows are synthesised when
        needed (memory ``n_rows × n_modes``); ``"full"``: the receptance among all the rows at
        every line is computed once and kept (memory ``16 · n_lines · n_rows²`` bytes: 236 MB
        for the truss).  Both give the same numbers; on the truss the modal store prepares in
        0.03 s instead of 1 s and is as fast per case.
    """

    def __init__(self, system: System, freqs_hz, inputs, outputs, damping: ModalDamping, *,
                 quantity: str = "accelerance", dofs: Sequence[int] | None = None, store: str = "modal"):
        self.system = system
        self.freqs = check_frequencies(freqs_hz)
        if np.any(self.freqs <= 0):
            raise ValueError("catalogue lines must lie above 0 Hz")
        self.inputs, self.outputs = parse_dofs(inputs), parse_dofs(outputs)
        self.quantity = quantity
        self.factor = quantity_factor(self.freqs, "receptance", quantity)
        self.modes = modes(system, method="dense")
        self.damping = damping
        self.C = modal_damping_matrix(system, damping, self.modes).C
        out_idx, in_idx = system.indices(self.outputs), system.indices(self.inputs)
        changeable = np.arange(system.n_dof) if dofs is None else np.asarray(dofs, dtype=int)
        self.rows = np.unique(np.concatenate([out_idx, in_idx, changeable]))
        where = {r: i for i, r in enumerate(self.rows)}
        self._out = np.array([where[r] for r in out_idx])
        self._in = np.array([where[r] for r in in_idx])
        self._where = where
        omega = TWO_PI * self.freqs
        zeta = damping.per_mode(self.modes)
        denom = self.modes.omega2[None, :] - omega[:, None] ** 2 + 2j * zeta * self.modes.omega * omega[:, None]
        self._phi = self.modes.shapes[self.rows]
        self._inverse = 1.0 / denom
        self._inverse_parts = np.concatenate([self._inverse.real, self._inverse.imag])  # (2 n_freq, n_modes)
        if store not in ("full", "modal"):
            raise ValueError(f"store must be 'modal' or 'full', got {store!r}")
        self.store = store
        # Receptance among all rows that matter: (n_freq, n_rows, n_rows), when it fits.
        self.H = self._synthesise(np.arange(self.rows.size), np.arange(self.rows.size)) if store == "full" else None
        self._flex = None
        self._at_sensors: dict[int, np.ndarray] = {}  # local row → H[O ∪ I, row] (n_freq, n_out + n_in)
        self.n_rigid = self.modes.n_rigid

    def _synthesise(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``Σ_m φ_am φ_bm / d_m(ω)``, ``(n_freq, len(a), len(b))``: the real products ``φ_am φ_bm``
        against the real and imaginary parts of ``1/d`` in one real matrix product."""
        pairs = (self._phi[a][:, None, :] * self._phi[b][None, :, :]).reshape(-1, self._phi.shape[1])
        both = self._inverse_parts @ pairs.T
        return (both[:self.freqs.size] + 1j * both[self.freqs.size:]).reshape(self.freqs.size, a.size, b.size)

    def _synthesise_symmetric(self, a: np.ndarray) -> np.ndarray:
        """``_synthesise(a, a)`` from its upper triangle (the receptance is symmetric)."""
        i, j = np.triu_indices(a.size)
        pairs = self._phi[a[i]] * self._phi[a[j]]
        # one real product for the real and imaginary parts (a complex one would cost twice)
        both = self._inverse_parts @ pairs.T
        upper = both[:self.freqs.size] + 1j * both[self.freqs.size:]
        out = np.empty((self.freqs.size, a.size, a.size), dtype=upper.dtype)
        out[:, i, j] = upper
        out[:, j, i] = upper
        return out

    def _sensor_columns(self, u: np.ndarray) -> np.ndarray:
        """``H[O ∪ I, u]`` ``(n_freq, n_out + n_in, len(u))``; each row's column is synthesised once.

        Cases share their rows (the ends of neighbouring members), so a row's column against the
        sensors is kept after its first case: the per-case synthesis is ``H[U, U]`` alone.
        """
        missing = [r for r in dict.fromkeys(u.tolist()) if r not in self._at_sensors]
        n_sensors = self._out.size + self._in.size
        if missing and 16 * self.freqs.size * n_sensors * self.rows.size <= SENSOR_CACHE_BYTES:
            missing = [r for r in range(self.rows.size) if r not in self._at_sensors]  # all at once: one product
        if missing:
            sensors = np.concatenate([self._out, self._in])
            columns = np.array(missing)
            block = self.H[:, sensors][:, :, columns] if self.H is not None else self._synthesise(sensors, columns)
            for k, r in enumerate(missing):
                self._at_sensors[r] = block[:, :, k]
        return np.stack([self._at_sensors[r] for r in u.tolist()], axis=-1)

    @property
    def nbytes(self) -> int:
        return int(self.H.nbytes) if self.H is not None else int(self._phi.nbytes + self._inverse.nbytes)

    def baseline_frf(self) -> np.ndarray:
        """Baseline FRFs ``(n_freq, n_out, n_in)`` in the catalogue's quantity."""
        return self._sensor_columns(self._in)[:, :self._out.size] * self.factor[:, None, None]

    def _local(self, dofs: np.ndarray) -> np.ndarray:
        try:
            return np.array([self._where[d] for d in dofs], dtype=int)
        except KeyError as missing:
            raise ValueError(f"case changes system row {missing} outside the baseline's changeable DOFs") from None

    def mechanism(self, delta: CaseDelta) -> str:
        """Why the variant is a mechanism (singular K), or ``""``."""
        if delta.dofs.size == 0 or self.n_rigid:
            return ""
        u = self._local(delta.dofs)
        if self._flex is None:
            import scipy.sparse.linalg as spla

            self._flex = spla.splu(self.system.K.tocsc())  # static flexibility, solved per case's rows
        rhs = np.zeros((self.system.n_dof, u.size))
        rhs[self.rows[u], np.arange(u.size)] = 1.0
        flexibility = self._flex.solve(rhs)[self.rows[u]]
        static = np.eye(u.size) + flexibility @ delta.dK
        sv = np.linalg.svd(static, compute_uv=False)
        if sv[-1] <= MECHANISM_RTOL * max(sv[0], 1.0):
            return f"mechanism: the stiffness matrix becomes singular (static rank loss, σ_min/σ_max = {sv[-1] / sv[0]:.1e})"
        return ""

    def woodbury(self, delta: CaseDelta) -> np.ndarray:
        """FRFs of a variant, ``(n_freq, n_out, n_in)``, by the Woodbury identity."""
        # the sensors' columns are kept per row; only H[U, U] is the case's own synthesis
        no = self._out.size
        base = self._sensor_columns(self._in)[:, :no]
        if delta.dofs.size == 0:
            return base * self.factor[:, None, None]
        u = self._local(delta.dofs)
        omega2 = (TWO_PI * self.freqs) ** 2
        sensors = self._sensor_columns(u)
        h_ou = sensors[:, :no]
        h_ui = sensors[:, no:].transpose(0, 2, 1)  # H[U, I] = H[I, U]ᵀ (symmetric receptance)
        h_uu = self.H[:, u][:, :, u] if self.H is not None else self._synthesise_symmetric(u)
        # D(ω) = ΔK − ω² ΔM: products with D as two products with the fixed real ΔK and ΔM, each one
        # matrix product over all lines (rows stacked), not a batch of small ones
        nu, n_freq = u.size, self.freqs.size
        stacked = h_uu.reshape(-1, nu)
        capacitance = (np.eye(nu)[None] + (stacked @ delta.dK).reshape(n_freq, nu, nu)
                       - omega2[:, None, None] * (stacked @ delta.dM).reshape(n_freq, nu, nu))
        x = np.linalg.solve(capacitance, h_ui)
        xt = x.transpose(0, 2, 1).reshape(-1, nu)  # D x = (xᵀ Dᵀ)ᵀ
        dx = ((xt @ delta.dK.T).reshape(n_freq, -1, nu)
              - omega2[:, None, None] * (xt @ delta.dM.T).reshape(n_freq, -1, nu)).transpose(0, 2, 1)
        correction = h_ou @ dx
        return (base - correction) * self.factor[:, None, None]

    def resolve(self, system: System) -> np.ndarray:
        """FRFs of a variant by a direct solve with the same fixed damping (the reference path)."""
        H = direct_frf(system, self.freqs, self.inputs, self.outputs, damping=ViscousDamping(self.C))
        return H.data * self.factor[:, None, None]

    def run(self, model, case: Case, method: str = "woodbury") -> CaseResult:
        """One case through ``model`` (a catalogue model), failures recorded rather than raised."""
        try:
            delta = model.delta(case)
            why = self.mechanism(delta)
            if why:
                return CaseResult(case.label, None, why)
            if method == "woodbury":
                data = self.woodbury(delta)
            elif method == "resolve":
                data = self.resolve(model.case_system(case))
            else:
                raise ValueError(f"method must be 'woodbury' or 'resolve', got {method!r}")
        except (ValueError, np.linalg.LinAlgError) as error:
            return CaseResult(case.label, None, f"{type(error).__name__}: {error}")
        if not np.all(np.isfinite(data)):
            return CaseResult(case.label, None, "non-finite FRF values")
        return CaseResult(case.label, data)
