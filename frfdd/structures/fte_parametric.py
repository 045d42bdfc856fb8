"""The truss as a parametric model with exact matrix derivatives, for updating.

``FteParametricModel(values) → System`` equals ``fte.build(values).assemble()`` (to round-off);
its :meth:`~FteParametricModel.derivatives` gives ``∂K/∂θ`` and ``∂M/∂θ`` without finite
differences.  The system at a point is not rebuilt: it is

``K(θ) = K_fixed + Σ_groups Σ_terms f_t(θ) K_t(arms)``  (and the same for ``M``;
:class:`~frfdd.fe.grouped.GroupScaling` over the pattern's data),

with the masses and base springs as the fixed part (formed again only when ``d_M`` moves), and
the members in three groups (longerons, battens, diagonals), each formed in one vectorised pass
(``frfdd.fe.elements.BeamSet``) whenever its arm lengths change and scattered into the system's
sparsity pattern by one precomputed sparse map.  Parameters that enter linearly are terms:

* ``E_L`` — the longerons' stiffness is proportional to their modulus (``G = E / 2(1 + ν)``):
  ``K = E_L K_unit`` and ``∂K/∂E_L = K_unit``;
* ``I_batt`` — the battens' bending stiffness (``Iy = Iz = I``) and torsional mass
  (``Ip = Iy + Iz``) are linear in it: ``K = K₀ + I K_I``;
* the arm lengths ``d_*`` — each member end whose arm a parameter sets contributes the exact
  arm derivative of its beam (``BeamSet.arm_derivatives``, as :meth:`frfdd.fe.Beam.arm_derivatives`);
  only the members a parameter touches enter its derivative.

``d_M`` (the end masses' offsets) is differentiated by central differences of the model.  The
derivatives carry no finite-difference noise (a central difference of the whole model, step 1e-4 θ,
changed the sensitivities by ~3e-8 when θ moved by round-off).

K is linear in ``E_L``, so one derivative spans any change of it exactly:

>>> model = FteParametricModel()
>>> (d_E,) = model.derivatives({"E_L": 70e9}, ["E_L"])
>>> K_half, K = model({"E_L": 35e9}).K, model({"E_L": 70e9}).K
>>> bool(abs(K - K_half - 35e9 * d_E.dK).max() <= 1e-12 * abs(K).max())
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from frfdd.errors import PropertyError
from frfdd.fe import Model
from frfdd.fe.elements import Beam, BeamSet, beam_local_batch, local_length_derivatives
from frfdd.fe.grouped import GroupScaling
from frfdd.sensitivity import MatrixDerivative
from frfdd.structures import fte
from frfdd.system import System
from frfdd.updating.parameters import UpdateError, matrix_derivatives

__all__ = ["FteParametricModel", "ANALYTIC_PARAMETERS"]

#: Parameters with exact derivatives (the rest, ``d_M``, by central differences of the model).
ANALYTIC_PARAMETERS: tuple[str, ...] = ("E_L", "I_batt", "d_K", "d_B", "d_RB", "d_TP", "d_MP", "d_L")


def member_terms(member: fte.Member) -> dict[str | None, np.ndarray]:
    """A member's section coefficients as ``c₀ + Σ θ c_θ`` over the parameters that enter linearly.

    Returns ``{None: c₀, θ: c_θ}``, each ``(6,)``: ``EA, GJ, EIy, EIz`` (N, N·m²), ``ρA`` (kg/m),
    ``ρ Ip`` (kg·m) per unit of θ (``frfdd.fe.elements.beam_local_batch``).
    """
    mat, sec = member.material, member.section
    if member.kind == "longeron":  # E = E_L and G = E_L / 2(1 + ν): the stiffness is E_L times a unit part
        shear = 1.0 / (2.0 * (1.0 + mat.nu))
        return {None: np.array([0.0, 0.0, 0.0, 0.0, mat.rho * sec.A, mat.rho * sec.Ip]),
                "E_L": np.array([sec.A, shear * sec.J, sec.Iy, sec.Iz, 0.0, 0.0])}
    if member.kind == "batten":  # Iy = Iz = I_batt and Ip = Iy + Iz
        return {None: np.array([mat.E * sec.A, mat.G * sec.J, 0.0, 0.0, mat.rho * sec.A, 0.0]),
                "I_batt": np.array([0.0, 0.0, mat.E, mat.E, 0.0, 2.0 * mat.rho])}
    return {None: np.array([mat.E * sec.A, mat.G * sec.J, mat.E * sec.Iy, mat.E * sec.Iz, mat.rho * sec.A,
                            mat.rho * sec.Ip])}


def _entry_map(t_map: sp.csr_matrix, rows: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Where each entry of stacked element matrices lands in the system matrix, and with what weight.

    Entry ``q`` (element-major, row-major within an element) on node DOFs ``(a, b)`` adds
    ``T[a, i] T[b, j] / 2`` to ``(i, j)`` and as much to ``(j, i)`` (``Tᵀ k T``, symmetrised).
    Returns flat positions ``i n + j``, entry indices, weights, and the number of entries.
    """
    n = t_map.shape[1]
    r = np.concatenate([np.repeat(idx, idx.size) for idx in rows])
    c = np.concatenate([np.tile(idx, idx.size) for idx in rows])
    per_row = np.diff(t_map.indptr)
    if per_row.max(initial=0) <= 1:  # a selection (no rigid links): each node DOF is one system DOF or none
        column = np.full(t_map.shape[0], -1, np.int64)
        weight = np.zeros(t_map.shape[0])
        column[per_row == 1], weight[per_row == 1] = t_map.indices, t_map.data
        keep = np.flatnonzero((column[r] >= 0) & (column[c] >= 0))
        i, j = column[r[keep]], column[c[keep]]
        w = 0.5 * weight[r[keep]] * weight[c[keep]]
        return np.concatenate([i * n + j, j * n + i]), np.concatenate([keep, keep]), np.concatenate([w, w]), r.size
    a, b = t_map[r], t_map[c]
    qa = np.repeat(np.arange(r.size), np.diff(a.indptr))  # the entry of each non-zero of a
    reps = np.diff(b.indptr)[qa]
    a_nz = np.repeat(np.arange(a.nnz), reps)
    b_nz = np.repeat(b.indptr[qa], reps) + np.arange(reps.sum()) - np.repeat(np.cumsum(reps) - reps, reps)
    i, j, q = a.indices[a_nz].astype(np.int64), b.indices[b_nz].astype(np.int64), qa[a_nz]
    w = 0.5 * a.data[a_nz] * b.data[b_nz]
    return np.concatenate([i * n + j, j * n + i]), np.concatenate([q, q]), np.concatenate([w, w]), r.size


class _Pattern:
    """A fixed sparsity pattern of the ``n × n`` system matrices and the maps of element entries onto it."""

    def __init__(self, n: int, positions: Sequence[np.ndarray]):
        self.n = n
        mask = np.zeros(n * n, bool)
        for p in positions:
            mask[p] = True
        self.flat = np.flatnonzero(mask)  # row-major: the order of a CSR matrix's entries
        self._where = np.empty(n * n, np.int64)  # flat position → index in the pattern (where it holds one)
        self._where[self.flat] = np.arange(self.flat.size)
        self.indices = (self.flat % n).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(self.flat // n, minlength=n))]).astype(np.int32)

    def locate(self, positions: np.ndarray) -> np.ndarray:
        """Indices in the pattern of flat positions ``i n + j`` that it holds."""
        return self._where[positions]

    def scatter(self, positions: np.ndarray, entries: np.ndarray, weights: np.ndarray, n_entries: int
                ) -> sp.csr_matrix:
        """``P`` with ``data = P @ entries.ravel()`` (rows sorted: the sums at (i, j) and (j, i) agree exactly)."""
        p = sp.coo_matrix((weights, (self.locate(positions), entries)), shape=(self.flat.size, n_entries)).tocsr()
        p.sum_duplicates()
        p.sort_indices()
        return p

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The system matrix with values ``data`` on this pattern (exact zeros dropped)."""
        out = sp.csr_matrix((data, self.indices.copy(), self.indptr.copy()), shape=(self.n, self.n))
        if not np.all(data):
            out.eliminate_zeros()
        return out


class _Group:
    """The members of one kind: geometry, linear terms, arm parameters and scatter maps."""

    def __init__(self, members: Sequence[fte.Member], coords, node_row: Mapping[int, int]):
        self.members = list(members)
        self.beams = BeamSet([Beam(m.n1, m.n2, m.material, m.section, name=m.name) for m in members], coords)
        terms = [member_terms(m) for m in members]
        self.terms = {name: np.array([t.get(name, np.zeros(6)) for t in terms]) for name in terms[0]}
        self.arm_names = sorted({a for m in members for a in m.arm_names})
        self.arm_index = np.array([[self.arm_names.index(a) for a in m.arm_names] for m in members])
        self.rows = [np.concatenate([np.arange(node_row[m.n1], node_row[m.n1] + 6),
                                     np.arange(node_row[m.n2], node_row[m.n2] + 6)]) for m in members]
        self._formed: tuple[tuple[float, ...], dict] | None = None

    def arm_entry_maps(self, entry_map) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per arm parameter: :func:`_entry_map` of the end derivatives ``(n, 2, 12, 12)`` it sets."""
        positions, entries, weights, _ = entry_map
        element, j = entries // 144, entries % 144
        out = {}
        for k, name in enumerate(self.arm_names):
            parts = [(positions[sel], (2 * element[sel] + end) * 144 + j[sel], weights[sel])
                     for end in (0, 1) for sel in [self.arm_index[element, end] == k]]
            out[name] = tuple(np.concatenate(x) for x in zip(*parts))
        return out

    def link(self, pattern: _Pattern, entry_map, d_patterns: Mapping[str, _Pattern], arm_maps) -> None:
        """Scatter maps: all members onto the system pattern, and the arm derivatives of the members each
        arm parameter sets onto that parameter's pattern (stacked: one product for all of them)."""
        self.scatter = pattern.scatter(*entry_map)
        blocks, self.arm_rows, start = [], {}, 0
        for name in self.arm_names:
            blocks.append(d_patterns[name].scatter(*arm_maps[name], 2 * len(self.members) * 144))
            self.arm_rows[name] = slice(start, start + blocks[-1].shape[0])
            start += blocks[-1].shape[0]
        self.arm_scatter = sp.vstack(blocks, format="csr")
        self.term_rows = {name: pattern.locate(d_patterns[name].flat)
                          for name in self.terms if name is not None}

    def formed(self, params: fte.Parameters) -> dict:
        """Per term: local ``k``, ``m`` ``(n, 12, 12)`` and the pattern data of ``K``, ``M``, at the point's
        arms (the last arms are kept: the longerons' do not move in an update)."""
        key = tuple(getattr(params, a) for a in self.arm_names)
        if self._formed is not None and self._formed[0] == key:
            return self._formed[1]
        arms = np.asarray(key, float)[self.arm_index]
        flexible = self.beams.flexible(arms)
        t = self.beams.transformation(arms)
        out: dict = {"t": t, "flexible": flexible, "terms": {}}
        tt = np.swapaxes(t, 1, 2)
        for name, coefficients in self.terms.items():
            local = beam_local_batch(flexible, coefficients, self.beams.lumped)
            parts = {}
            for key_local, key_data, nonzero in (("k", "K", coefficients[:, :4].any()),
                                                 ("m", "M", coefficients[:, 4:].any())):
                parts[key_local] = local[key_local == "m"] if nonzero else None  # None: a zero part
                parts[key_local + "t"] = parts[key_local] @ t if nonzero else None  # a T, kept for ∂/∂d
                parts[key_data] = (self.scatter @ (tt @ parts[key_local + "t"]).ravel() if nonzero
                                   else np.zeros(self.scatter.shape[0]))
            out["terms"][name] = parts
        self._formed = (key, out)
        return out

    def arm_data(self, params: fte.Parameters) -> tuple[np.ndarray, np.ndarray]:
        """Stacked pattern data of ``∂K/∂θ`` and ``∂M/∂θ`` for every arm parameter (rows :attr:`arm_rows`)."""
        formed = self.formed(params)
        if "arm" not in formed:  # ∂/∂d_end of every term, scattered once per set of arms
            formed["arm"] = {}
            length = formed["flexible"][:, None, None]
            for term, parts in formed["terms"].items():
                zero = np.zeros((12, 12))
                dk, dm = local_length_derivatives(zero if parts["k"] is None else parts["k"],
                                                  zero if parts["m"] is None else parts["m"], length)
                formed["arm"][term] = tuple(
                    np.zeros(self.arm_scatter.shape[0]) if a is None
                    else self.arm_scatter @ self.beams.arm_derivatives(formed["t"], a, da, at).ravel()
                    for a, da, at in ((parts["k"], dk, parts["kt"]), (parts["m"], dm, parts["mt"])))
        factors = [_factor(params, term) for term in formed["arm"]]
        size = self.arm_scatter.shape[0]
        return tuple(GroupScaling(np.zeros(size), [d[which] for d in formed["arm"].values()])(factors)
                     for which in (0, 1))


def _factor(params: fte.Parameters, term: str | None) -> float:
    return 1.0 if term is None else float(getattr(params, term))


class FteParametricModel:
    """``{name: value} → System`` of the analyst's truss, with exact ``derivatives``.

    Parameters
    ----------
    fixed
        Values of the parameters not given in a call (default the initial model).
    damage, base
        As :func:`frfdd.structures.fte.build` (default: undamaged, clamped).

    Notes
    -----
    The first call makes the layout (system DOFs, sparsity patterns, the members' frames and the
    sparse maps of their entries); each group keeps its matrices at its last arm lengths, so at a
    new point only the groups whose arms moved are formed again, and the system and its
    derivatives at one point share one forming.
    """

    def __init__(self, fixed: fte.Parameters = fte.INITIAL, damage: fte.Damage | None = None,
                 base: fte.FlexibleBase | None = None):
        self.fixed = fixed
        self.damage = damage
        self.base = base
        self._layout: dict | None = None  # topology, groups and scatter maps: made on first use
        self._fixed_part: tuple[float, tuple[np.ndarray, np.ndarray]] | None = None  # by d_M
        self._last: tuple[fte.Parameters, Model] | None = None

    def parameters(self, values: Mapping[str, float]) -> fte.Parameters:
        """The full :class:`~frfdd.structures.fte.Parameters` for ``values`` (the linear ones must be positive,
        as :func:`~frfdd.structures.fte.build`'s materials and sections require)."""
        params = self.fixed.with_values(**dict(values))
        for name in ("E_L", "I_batt"):
            value = getattr(params, name)
            if not (isinstance(value, (int, float, np.number)) and math.isfinite(value) and value > 0.0):
                raise PropertyError(f"FteParametricModel: {name} must be a positive number, got {value!r}")
        return params

    def model(self, values: Mapping[str, float]) -> Model:
        """The finite-element model at ``values`` (:func:`frfdd.structures.fte.build`; the last one is kept)."""
        params = self.parameters(values)
        if self._last is None or self._last[0] != params:
            self._last = (params, fte.build(params, self.damage, base=self.base))
        return self._last[1]

    def _skeleton(self, params: fte.Parameters) -> Model:
        return fte.build(params, self.damage, base=self.base, beams=False)

    def layout(self) -> dict:
        """The model's fixed structure: system DOFs, the pattern, the member groups and the fixed part's map."""
        if self._layout is None:
            skeleton = self._skeleton(self.fixed)
            t_map, dofs, node_row = skeleton.constraint_map()
            t_map = t_map.tocsr()
            members = fte.members(self.fixed, self.damage)
            groups = {kind: _Group([m for m in members if m.kind == kind], skeleton.coordinates, node_row)
                      for kind in ("longeron", "batten", "diagonal") if any(m.kind == kind for m in members)}
            fixed_rows = [np.concatenate([np.arange(node_row[n], node_row[n] + 6) for n in el.nodes])
                          for el in skeleton.elements.values()]
            maps = {kind: _entry_map(t_map, g.rows) for kind, g in groups.items()}
            fixed_map = _entry_map(t_map, fixed_rows)
            n = t_map.shape[1]
            pattern = _Pattern(n, [fixed_map[0], *(m[0] for m in maps.values())])
            arm_maps = {kind: g.arm_entry_maps(maps[kind]) for kind, g in groups.items()}
            positions: dict[str, list[np.ndarray]] = {}  # of each parameter's derivative, over the groups
            for kind, group in groups.items():
                for name in group.arm_names:
                    positions.setdefault(name, []).append(arm_maps[kind][name][0])
                for name in group.terms:
                    if name is not None:
                        positions.setdefault(name, []).append(maps[kind][0])
            d_patterns = {name: _Pattern(n, p) for name, p in positions.items()}
            for kind, group in groups.items():
                group.link(pattern, maps[kind], d_patterns, arm_maps[kind])
            self._layout = {"dofs": dofs, "pattern": pattern, "groups": groups, "name": skeleton.name,
                            "fixed_scatter": pattern.scatter(*fixed_map), "d_patterns": d_patterns}
            self._fixed_data(self.fixed, skeleton)
        return self._layout

    def _fixed_data(self, params: fte.Parameters, skeleton: Model | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pattern data of the masses and base springs (they move with ``d_M`` only)."""
        if self._fixed_part is None or self._fixed_part[0] != params.d_M:
            skeleton = self._skeleton(params) if skeleton is None else skeleton
            scatter = self.layout()["fixed_scatter"]
            coords = skeleton.coordinates
            parts = [el.matrices(coords) for el in skeleton.elements.values()]
            k = np.concatenate([np.ravel(p[0]) for p in parts])
            m = np.concatenate([np.ravel(p[1]) for p in parts])
            self._fixed_part = (params.d_M, (scatter @ k, scatter @ m))
        return self._fixed_part[1]

    def __call__(self, values: Mapping[str, float]) -> System:
        params = self.parameters(values)
        layout = self.layout()
        terms = [(term, parts) for group in layout["groups"].values()
                 for term, parts in group.formed(params)["terms"].items()]
        factors = [_factor(params, term) for term, _ in terms]
        k_data, m_data = (GroupScaling(fixed, [parts[key] for _, parts in terms])(factors)
                          for fixed, key in zip(self._fixed_data(params), ("K", "M")))
        pattern = layout["pattern"]
        return System(M=pattern.matrix(m_data), K=pattern.matrix(k_data), dofs=layout["dofs"], name=layout["name"])

    def derivatives(self, values: Mapping[str, float], names: Sequence[str]) -> list[MatrixDerivative]:
        """``∂K/∂θ``, ``∂M/∂θ`` at ``values`` for each name (exact for :data:`ANALYTIC_PARAMETERS`)."""
        unknown = [n for n in names if n not in fte.Parameters.__dataclass_fields__]
        if unknown:
            raise UpdateError(f"FteParametricModel: {unknown} are not truss parameters "
                              f"({', '.join(fte.Parameters.__dataclass_fields__)})")
        params = self.parameters(values)
        layout = self.layout()
        groups, d_patterns = layout["groups"].values(), layout["d_patterns"]
        arm_data = {}  # per group, computed once for all its arm parameters
        analytic = {}
        for name in names:
            if name not in ANALYTIC_PARAMETERS or name in analytic:
                continue
            pattern = d_patterns.get(name) or _Pattern(layout["pattern"].n, [np.zeros(0, np.int64)])  # none: zero
            k_data, m_data = np.zeros(pattern.flat.size), np.zeros(pattern.flat.size)
            for group in groups:
                if name in group.terms:  # a linear term: its own blocks
                    parts, rows = group.formed(params)["terms"][name], group.term_rows[name]
                    k_data += parts["K"][rows]
                    m_data += parts["M"][rows]
                if name in group.arm_rows:
                    if id(group) not in arm_data:
                        arm_data[id(group)] = group.arm_data(params)
                    dk, dm = arm_data[id(group)]
                    k_data += dk[group.arm_rows[name]]
                    m_data += dm[group.arm_rows[name]]
            analytic[name] = MatrixDerivative(pattern.matrix(k_data), pattern.matrix(m_data), name)
        numeric = [n for n in dict.fromkeys(names) if n not in ANALYTIC_PARAMETERS]
        if numeric:  # central differences of the whole model (a plain callable: no recursion)
            at = {**dict(values), **{n: getattr(params, n) for n in numeric}}
            analytic.update(zip(numeric, matrix_derivatives(self.__call__, at, numeric)))
        return [analytic[name] for name in names]
