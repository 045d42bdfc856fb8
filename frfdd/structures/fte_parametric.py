"""The truss as a parametric model with exact matrix derivatives, for updating.

``FteParametricModel(values) → System`` is ``fte.build(values).assemble()``; its
:meth:`~FteParametricModel.derivatives` gives ``∂K/∂θ`` and ``∂M/∂θ`` without finite differences:

* ``E_L`` — the longerons' stiffness is proportional to their modulus (``G = E / 2(1 + ν)``):
  ``∂K/∂E_L = K_longerons / E_L``;
* ``I_batt`` — the battens' bending stiffness (``Iy = Iz = I``) and torsional mass
  (``Ip = Iy + Iz``) are linear in it;
* the arm lengths ``d_*`` — each member end whose arm a parameter sets contributes the exact
  arm derivative of its beam (:meth:`frfdd.fe.Beam.arm_derivatives`).

Only the members a parameter touches are formed again, and the derivatives carry no
finite-difference noise (a central difference of the whole model, step 1e-4 θ, changed the
sensitivities by ~3e-8 when θ moved by round-off).

K is linear in ``E_L``, so one derivative spans any change of it exactly:

>>> model = FteParametricModel()
>>> (d_E,) = model.derivatives({"E_L": 70e9}, ["E_L"])
>>> K_half, K = model({"E_L": 35e9}).K, model({"E_L": 70e9}).K
>>> bool(abs(K - K_half - 35e9 * d_E.dK).max() <= 1e-12 * abs(K).max())
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from frfdd.fe import Model
from frfdd.fe.elements import Beam, beam_local_mass, beam_local_stiffness
from frfdd.sensitivity import MatrixDerivative
from frfdd.structures import fte
from frfdd.system import System
from frfdd.updating.parameters import UpdateError, matrix_derivatives

__all__ = ["FteParametricModel", "ANALYTIC_PARAMETERS"]

#: Parameters with exact derivatives (the rest, ``d_M``, by central differences of the model).
ANALYTIC_PARAMETERS: tuple[str, ...] = ("E_L", "I_batt", "d_K", "d_B", "d_RB", "d_TP", "d_MP", "d_L")


class FteParametricModel:
    """``{name: value} → System`` of the analyst's truss, with exact ``derivatives``.

    Parameters
    ----------
    fixed
        Values of the parameters not given in a call (default the initial model).
    damage, base
        As :func:`frfdd.structures.fte.build` (default: undamaged, clamped).
    """

    def __init__(self, fixed: fte.Parameters = fte.INITIAL, damage: fte.Damage | None = None,
                 base: fte.FlexibleBase | None = None):
        self.fixed = fixed
        self.damage = damage
        self.base = base
        self._last: tuple[fte.Parameters, Model] | None = None  # an update asks for K, M and ∂ at one point

    def parameters(self, values: Mapping[str, float]) -> fte.Parameters:
        """The full :class:`~frfdd.structures.fte.Parameters` for ``values``."""
        return self.fixed.with_values(**dict(values))

    def model(self, values: Mapping[str, float]) -> Model:
        """The finite-element model at ``values`` (the last one is kept: the system and its derivatives
        at the same point share one build)."""
        params = self.parameters(values)
        if self._last is None or self._last[0] != params:
            self._last = (params, fte.build(params, self.damage, base=self.base))
        return self._last[1]

    def __call__(self, values: Mapping[str, float]) -> System:
        return self.model(values).assemble()

    def derivatives(self, values: Mapping[str, float], names: Sequence[str]) -> list[MatrixDerivative]:
        """``∂K/∂θ``, ``∂M/∂θ`` at ``values`` for each name (exact for :data:`ANALYTIC_PARAMETERS`)."""
        unknown = [n for n in names if n not in fte.Parameters.__dataclass_fields__]
        if unknown:
            raise UpdateError(f"FteParametricModel: {unknown} are not truss parameters "
                              f"({', '.join(fte.Parameters.__dataclass_fields__)})")
        params = self.parameters(values)
        model = self.model(values)
        coords = model.coordinates
        parts: dict[str, list[tuple[int, np.ndarray, np.ndarray]]] = {n: [] for n in names}
        for eid, element in model.elements.items():
            if not isinstance(element, Beam):
                continue
            member = element.name
            if "longeron" in element.tags and "E_L" in parts:
                k, _ = element.matrices(coords)
                parts["E_L"].append((eid, k / params.E_L, np.zeros_like(k)))
            if "batten" in element.tags and "I_batt" in parts:
                parts["I_batt"].append((eid, *self._batten_inertia_part(element, coords)))
            arm_names = fte.arm_parameters(member)
            if any(a in parts for a in arm_names):
                by_end = element.arm_derivatives(coords)
                for arm, (dk, dm) in zip(arm_names, by_end):
                    if arm in parts:
                        parts[arm].append((eid, dk, dm))
        out = []
        numeric = [n for n in names if n not in ANALYTIC_PARAMETERS]
        numeric_parts = {}
        if numeric:  # central differences of the whole model (a plain callable: no recursion)
            at = {**dict(values), **{n: getattr(params, n) for n in numeric}}
            numeric_parts = dict(zip(numeric, matrix_derivatives(self.__call__, at, numeric)))
        analytic = [n for n in names if n not in numeric_parts]
        assembled = dict(zip(analytic, _assemble_many(model, [parts[n] for n in analytic])))
        for name in names:
            if name in numeric_parts:
                out.append(numeric_parts[name])
                continue
            dK, dM = assembled[name]
            out.append(MatrixDerivative(dK, dM, name))
        return out

    @staticmethod
    def _batten_inertia_part(element: Beam, coords) -> tuple[np.ndarray, np.ndarray]:
        """``∂(k, m)/∂I`` of a batten with ``Iy = Iz = I`` and ``Ip = Iy + Iz``."""
        _, _, flexible = element.geometry(coords)
        mat = element.material
        dk = beam_local_stiffness(mat.E, mat.G, 0.0, 1.0, 1.0, 0.0, flexible)
        dm = beam_local_mass(mat.rho, 0.0, 2.0, flexible, element.lumped)
        t = element.transformation(coords)
        return t.T @ dk @ t, t.T @ dm @ t


def _assemble_many(model: Model, groups: Sequence[list[tuple[int, np.ndarray, np.ndarray]]]
                   ) -> list[tuple[sp.csr_matrix, sp.csr_matrix]]:
    """:meth:`frfdd.fe.Model.assemble_parts` of several groups of element parts in one sparse product.

    The groups are stacked as blocks of rows, ``[k₁; k₂; …] T`` and ``diag(Tᵀ, Tᵀ, …)`` applied once,
    so the per-call overhead is paid once; each block is ``Σ Tᵀ k_e T`` of its group (symmetrised),
    the same sums as ``assemble_parts`` (in another order: round-off only).
    """
    t_map, dofs, node_row = model.constraint_map()
    n_all, n = t_map.shape
    elements = model.elements
    rows, cols, k_vals, m_vals = [], [], [], []
    for g, group in enumerate(groups):
        for eid, k, m in group:
            idx = np.concatenate([np.arange(node_row[node], node_row[node] + 6) for node in elements[eid].nodes])
            rows.append(np.repeat(idx + g * n_all, idx.size))
            cols.append(np.tile(idx, idx.size))
            k_vals.append(np.asarray(k).ravel())
            m_vals.append(np.asarray(m).ravel())
    if not groups:
        return []
    shape = (len(groups) * n_all, n_all)
    if rows:
        r, c = np.concatenate(rows), np.concatenate(cols)
        k_all = sp.csr_matrix((np.concatenate(k_vals), (r, c)), shape=shape)
        m_all = sp.csr_matrix((np.concatenate(m_vals), (r, c)), shape=shape)
    else:
        k_all = m_all = sp.csr_matrix(shape)
    t_t = sp.kron(sp.identity(len(groups), format="csr"), t_map.T.tocsr(), format="csr")
    K, M = (t_t @ (k_all @ t_map)).tocsr(), (t_t @ (m_all @ t_map)).tocsr()
    out = []
    for g in range(len(groups)):
        dk, dm = K[g * n:(g + 1) * n], M[g * n:(g + 1) * n]
        out.append((((dk + dk.T) * 0.5).tocsr(), ((dm + dm.T) * 0.5).tocsr()))
    return out
