"""Exact FRFs of damaged variants: a Woodbury update of the baseline, and a full re-solve.

With a damping matrix ``C`` that stays fixed under damage, the dynamic stiffness of a
variant is ``Z_d(ω) = Z(ω) + P D(ω) Pᵀ`` with ``D = ΔK − ω² ΔM`` on the few DOFs the
damage touches (rank ≤ 12 per beam).  So the receptance follows exactly from the
baseline's, ``H = Z⁻¹``, at the outputs, the inputs and those DOFs:

    H_d[O, I] = H[O, I] − H[O, U] D (I + H[U, U] D)⁻¹ H[U, I].

No inverse of ``D`` is needed, so removals (singular ``ΔK``) are fine.

Cases are computed in groups of equal size ``|U|``: the receptance entries they need come from one
:class:`~frfdd.catalogue.receptance.ReceptanceTable`; the products with ``ΔK`` and ``ΔM`` are one
real matrix product per case over all lines; the capacitance systems of the whole group are one
batched solve.  Each case's numbers depend on nothing but the case and the table's key set.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.catalogue.receptance import ReceptanceTable, pair_keys
from frfdd.catalogue.scenarios import Case, CaseDelta
from frfdd.dofs import parse_dofs
from frfdd.dynamics import (
    ModalDamping,
    ViscousDamping,
    direct_frf,
    modal_damping_matrix,
    modes,
)
from frfdd.dynamics.response import TWO_PI, check_frequencies, modal_inverse, quantity_factor
from frfdd.errors import CatalogueError, FrfddError
from frfdd.system import System

__all__ = ["Baseline", "CaseResult", "MECHANISM_RTOL"]

#: A group of cases of one size is computed in parts whose receptance blocks take at most this:
#: small enough to stay in cache and to reuse freed memory (fresh pages are costly to fault in).
GROUP_BYTES = 4 * 2**20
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

    Notes
    -----
    Memory: the modes at the rows (``8 n_rows n_modes`` bytes) and, per table of cases, ``16
    n_freq`` bytes per receptance entry the cases need (for the 113 truss cases at 400 lines,
    about 3,500 entries: 23 MB).
    """

    def __init__(self, system: System, freqs_hz, inputs, outputs, damping: ModalDamping, *,
                 quantity: str = "accelerance", dofs: Sequence[int] | None = None):
        self.system = system
        self.freqs = check_frequencies(freqs_hz)
        if np.any(self.freqs <= 0):
            raise CatalogueError("catalogue lines must lie above 0 Hz")
        self.inputs, self.outputs = parse_dofs(inputs), parse_dofs(outputs)
        self.quantity = quantity
        self.factor = quantity_factor(self.freqs, "receptance", quantity)
        self.modes = modes(system, method="dense")
        self.damping = damping
        self.C = modal_damping_matrix(system, damping, self.modes).C
        out_idx, in_idx = system.indices(self.outputs), system.indices(self.inputs)
        changeable = np.arange(system.n_dof) if dofs is None else np.asarray(dofs, dtype=int)
        self.rows = np.unique(np.concatenate([out_idx, in_idx, changeable]))
        self._where = np.full(system.n_dof, -1)
        self._where[self.rows] = np.arange(self.rows.size)
        self._out, self._in = self._where[out_idx], self._where[in_idx]
        self._sensors = np.concatenate([self._out, self._in])
        omega = TWO_PI * self.freqs
        self._omega2 = omega ** 2
        zeta = damping.per_mode(self.modes)
        self._phi = self.modes.shapes[self.rows]
        self._inverse = modal_inverse(omega, self.modes.omega2, 2.0 * zeta * self.modes.omega)
        self.n_rigid = self.modes.n_rigid
        self._static = None if self.n_rigid else 1.0 / self.modes.omega2
        # the sensors among themselves: the baseline FRFs, from a table of their own (always the same)
        base = self.table_for_rows([])
        self._base = base.complex_at_lines(self._out[:, None], self._in[None, :]).transpose(2, 0, 1)
        self._tables: dict[object, tuple[ReceptanceTable, dict[int, CaseDelta]]] = {}

    # ------------------------------------------------------------------ tables
    def table_for_rows(self, row_sets: Sequence[np.ndarray]) -> ReceptanceTable:
        """The table of every entry that cases changing these local row sets need: each set among
        itself and against the sensors, and the sensors among themselves."""
        s = self._sensors
        keys = [pair_keys(s[:, None], s[None, :], self.rows.size).ravel()]
        for u in row_sets:
            keys.append(pair_keys(u[:, None], u[None, :], self.rows.size).ravel())
            keys.append(pair_keys(s[:, None], u[None, :], self.rows.size).ravel())
        return ReceptanceTable(self._phi, self._inverse, self._static, np.concatenate(keys))

    def _local(self, dofs: np.ndarray) -> np.ndarray:
        dofs = np.asarray(dofs, dtype=int)
        outside = dofs[(dofs < 0) | (dofs >= self._where.size)]
        local = self._where[np.clip(dofs, 0, self._where.size - 1)]
        if outside.size or np.any(local < 0):
            bad = outside[0] if outside.size else dofs[np.flatnonzero(local < 0)[0]]
            raise CatalogueError(f"case changes system row {int(bad)} outside the baseline's changeable DOFs")
        return local

    @property
    def nbytes(self) -> int:
        """Bytes of the modal data and of the kept tables."""
        return int(self._phi.nbytes + self._inverse.nbytes + sum(t.nbytes for t, _ in self._tables.values()))

    def baseline_frf(self) -> np.ndarray:
        """Baseline FRFs ``(n_freq, n_out, n_in)`` in the catalogue's quantity."""
        return self._base * self.factor[:, None, None]

    # ------------------------------------------------------------------ cases
    def mechanism(self, delta: CaseDelta) -> str:
        """Why the variant is a mechanism (singular K), or ``""``."""
        if delta.dofs.size == 0 or self.n_rigid:
            return ""
        u = self._local(delta.dofs)
        table = self.table_for_rows([u])
        return self._mechanisms(table, u[None], delta.dK[None])[0]

    def _mechanisms(self, table: ReceptanceTable, u: np.ndarray, dK: np.ndarray) -> list[str]:
        """Static rank test ``I + F_UU ΔK`` of a group of cases (``u`` ``(B, nu)``), from the modal flexibility."""
        if self.n_rigid:
            return [""] * u.shape[0]
        flexibility = table.static(u[:, :, None], u[:, None, :])
        sv = np.linalg.svd(np.eye(u.shape[1]) + flexibility @ dK, compute_uv=False)
        ratio = sv[:, -1] / sv[:, 0]
        return [f"mechanism: the stiffness matrix becomes singular (static rank loss, σ_min/σ_max = {r:.1e})"
                if s_min <= MECHANISM_RTOL * max(s_max, 1.0) else ""
                for r, s_min, s_max in zip(ratio, sv[:, -1], sv[:, 0])]

    def woodbury(self, delta: CaseDelta) -> np.ndarray:
        """FRFs of a variant, ``(n_freq, n_out, n_in)``, by the Woodbury identity."""
        if delta.dofs.size == 0:
            return self.baseline_frf()
        u = self._local(delta.dofs)
        return self._woodbury_group(self.table_for_rows([u]), u[None], delta.dK[None], delta.dM[None])[0]

    def _woodbury_group(self, table: ReceptanceTable, u: np.ndarray, dK: np.ndarray, dM: np.ndarray) -> np.ndarray:
        """FRFs ``(B, n_freq, n_out, n_in)`` of ``B`` cases changing ``nu`` rows each (``u`` ``(B, nu)``)."""
        n_case, nu = u.shape
        n_freq = self.freqs.size
        # H[U, U] per case, rows k and columns (i, line part); by symmetry (H D)[i, j] = Σ_k D[k, j] H[k, i]:
        # one real product of [ΔK | ΔM]ᵀ with it per case, over every line
        h_uu = table.at_lines(u[:, :, None], u[:, None, :]).reshape(n_case, nu, -1)
        both = np.matmul(np.concatenate([dK, dM], axis=2).transpose(0, 2, 1), h_uu)
        both = both.reshape(n_case, 2, nu, nu, 2, n_freq)  # [b, K/M, j, i, re/im, f]
        a = both[:, 0] - self._omega2 * both[:, 1]  # (H D)[i, j] as [b, j, i, re/im, f], D = ΔK − ω² ΔM
        capacitance = np.empty((n_case, n_freq, nu, nu), dtype=complex)  # I + H_UU D as [b, f, i, j]
        capacitance.real = a[:, :, :, 0].transpose(0, 3, 2, 1)
        capacitance.imag = a[:, :, :, 1].transpose(0, 3, 2, 1)
        capacitance.real += np.eye(nu)
        h_ui = table.complex_at_lines(u[:, :, None], self._in[None, None, :])  # [b, i, q, f]
        x = np.linalg.solve(capacitance, np.ascontiguousarray(h_ui.transpose(0, 3, 1, 2)))  # [b, f, i, q]
        # D x = ΔK x − ω² ΔM x: one real product each over every line and input
        xt = np.ascontiguousarray(x.transpose(0, 2, 1, 3)).view(float).reshape(n_case, nu, -1)
        dx = ((dK @ xt).view(complex).reshape(n_case, nu, n_freq, -1)
              - self._omega2[:, None] * (dM @ xt).view(complex).reshape(n_case, nu, n_freq, -1))
        h_ou = table.complex_at_lines(self._out[None, :, None], u[:, None, :])  # [b, o, i, f]
        correction = np.matmul(h_ou.transpose(0, 3, 1, 2), dx.transpose(0, 2, 1, 3))  # [b, f, o, q]
        return (self._base - correction) * self.factor[:, None, None]

    def woodbury_many(self, deltas: Sequence[CaseDelta], table: ReceptanceTable | None = None) -> list[np.ndarray | str]:
        """FRFs of many variants, each ``(n_freq, n_out, n_in)``, or the reason it has none.

        Parameters
        ----------
        deltas
            The cases' changes.
        table
            Receptance entries to take (default: a table of these cases).  Give one table for
            every batch of a catalogue and the numbers do not depend on the batching.
        """
        locals_ = [self._local(d.dofs) for d in deltas]
        if table is None:
            table = self.table_for_rows([u for u in locals_ if u.size])
        results: list[np.ndarray | str] = [""] * len(deltas)
        by_size: dict[int, list[int]] = {}
        for k, u in enumerate(locals_):
            if u.size == 0:
                results[k] = self.baseline_frf()
            else:
                by_size.setdefault(u.size, []).append(k)
        for nu, members in sorted(by_size.items()):
            per_case = 8 * nu * nu * 2 * self.freqs.size  # the case's receptance block H[U, U]
            step = max(1, GROUP_BYTES // per_case)
            for start in range(0, len(members), step):
                part = members[start:start + step]
                u = np.stack([locals_[k] for k in part])
                dK = np.stack([deltas[k].dK for k in part])
                dM = np.stack([deltas[k].dM for k in part])
                why = self._mechanisms(table, u, dK)
                fine = [j for j, w in enumerate(why) if not w]
                for j, w in enumerate(why):
                    if w:
                        results[part[j]] = w
                if not fine:
                    continue
                try:
                    data = self._woodbury_group(table, u[fine], dK[fine], dM[fine])
                except np.linalg.LinAlgError:  # some capacitance is singular: find which, one by one
                    data = []
                    for j in fine:
                        try:
                            data.append(self._woodbury_group(table, u[j:j + 1], dK[j:j + 1], dM[j:j + 1])[0])
                        except np.linalg.LinAlgError as error:
                            data.append(f"LinAlgError: {error} (the variant's dynamic stiffness is singular)")
                for j, value in zip(fine, data):
                    results[part[j]] = value
        return results

    def resolve(self, system: System) -> np.ndarray:
        """FRFs of a variant by a direct solve with the same fixed damping (the reference path)."""
        H = direct_frf(system, self.freqs, self.inputs, self.outputs, damping=ViscousDamping(self.C))
        return H.data * self.factor[:, None, None]

    def run(self, model, case: Case, method: str = "woodbury") -> CaseResult:
        """One case through ``model`` (a catalogue model), failures recorded rather than raised."""
        return self.run_many(model, [case], method)[0]

    def table_for_cases(self, model, cases: Sequence[Case], key: object = None) -> tuple[ReceptanceTable, dict]:
        """The table for ``cases`` of ``model`` and their deltas by position (kept under ``key``:
        the last one only)."""
        if key is not None and key in self._tables:
            return self._tables[key]
        deltas, rows = {}, []
        for k, case in enumerate(cases):
            try:
                deltas[k] = model.delta(case)
                rows.append(self._local(deltas[k].dofs))
            except FrfddError:
                continue  # the case fails on its own when it is run
        entry = (self.table_for_rows([u for u in rows if u.size]), deltas)
        if key is not None:
            self._tables = {key: entry}
        return entry

    def run_many(self, model, cases: Sequence[Case], method: str = "woodbury", *,
                 table: ReceptanceTable | None = None, deltas: dict | None = None) -> list[CaseResult]:
        """Cases through ``model``, failures recorded rather than raised.

        Parameters
        ----------
        model
            A catalogue model (``delta(case)``, ``case_system(case)``).
        cases
            The cases.
        method
            ``"woodbury"`` or ``"resolve"``.
        table, deltas
            A receptance table that covers the cases and deltas already formed (by position in
            ``cases``), e.g. from :meth:`table_for_cases` of a larger set of cases.
        """
        if method not in ("woodbury", "resolve"):
            raise CatalogueError(f"method must be 'woodbury' or 'resolve', got {method!r}")
        results: list[CaseResult | None] = [None] * len(cases)
        formed: dict[int, CaseDelta] = {}
        for k, case in enumerate(cases):
            try:
                formed[k] = deltas[k] if deltas is not None and k in deltas else model.delta(case)
                self._local(formed[k].dofs)
            except FrfddError as error:
                results[k] = CaseResult(case.label, None, f"{type(error).__name__}: {error}")
                formed.pop(k, None)
        order = sorted(formed)
        if method == "woodbury":
            values = self.woodbury_many([formed[k] for k in order], table)
        else:
            values = []
            for k in order:
                why = self.mechanism(formed[k])
                if why:
                    values.append(why)
                    continue
                try:
                    values.append(self.resolve(model.case_system(cases[k])))
                except (FrfddError, np.linalg.LinAlgError) as error:
                    values.append(f"{type(error).__name__}: {error}")
        for k, value in zip(order, values):
            label = cases[k].label
            if isinstance(value, str):
                results[k] = CaseResult(label, None, value)
            elif not np.all(np.isfinite(value)):
                results[k] = CaseResult(label, None, "non-finite FRF values")
            else:
                results[k] = CaseResult(label, value)
        return results
