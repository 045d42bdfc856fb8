"""Update parameters and parametric models (θ → System)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp

from frfdd.errors import UpdateError
from frfdd.fe.grouped import GroupScaling
from frfdd.sensitivity import MatrixDerivative
from frfdd.system import System

__all__ = ["Parameter", "ParametricModel", "LinearMatrixModel", "matrix_derivatives", "UpdateError"]


@dataclass(frozen=True)
class Parameter:
    """One update parameter.

    Attributes
    ----------
    name
        Key passed to the parametric model.
    initial
        Starting (and prior) value θ₀ in ``unit``; must be non-zero (steps are relative to it).
    std
        Prior standard deviation relative to ``|initial|`` (0.10 = 10 %), for ``W_θθ``.
    lower, upper
        Bounds in ``unit`` (defaults: unbounded).
    unit
        Free text, e.g. ``"Pa"`` or ``"m"``.
    """

    name: str
    initial: float
    std: float = 0.1
    lower: float = -math.inf
    upper: float = math.inf
    unit: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.initial) and self.initial != 0.0):
            raise UpdateError(f"parameter {self.name!r}: initial value must be finite and non-zero, got {self.initial!r}")
        if not (math.isfinite(self.std) and self.std > 0):
            raise UpdateError(f"parameter {self.name!r}: relative std must be positive, got {self.std!r}")
        if not self.lower < self.upper:
            raise UpdateError(f"parameter {self.name!r}: lower bound {self.lower!r} is not below upper {self.upper!r}")
        if not self.lower <= self.initial <= self.upper:
            raise UpdateError(f"parameter {self.name!r}: initial {self.initial!r} lies outside [{self.lower}, {self.upper}]")


@runtime_checkable
class ParametricModel(Protocol):
    """Anything called with ``{name: value}`` that returns a :class:`~frfdd.System`.

    A model may also offer ``derivatives(values, names) -> list[MatrixDerivative]`` with
    exact derivatives; otherwise finite differences of the assembled matrices are used.
    """

    def __call__(self, values: Mapping[str, float]) -> System: ...


class LinearMatrixModel:
    """``K(θ) = K₀ + Σ θ_j K_j`` and ``M(θ) = M₀ + Σ θ_j M_j``: group scaling with exact derivatives.

    Both matrices are :class:`~frfdd.fe.grouped.GroupScaling` at θ = 0 (sparse, summed in the
    order the parts are given); a parameter left out of a call is 0.

    Parameters
    ----------
    base
        The system at θ = 0 contributions (``K₀``, ``M₀`` and DOFs); may hold only the parts not
        scaled by any parameter.
    stiffness_parts, mass_parts
        Parameter name → the matrix it multiplies (missing: zero).

    Examples
    --------
    Two springs as parameters of a two-mass chain:

    >>> import numpy as np
    >>> from frfdd.system import System
    >>> base = System(M=np.eye(2), K=np.zeros((2, 2)), dofs=["1:ux", "2:ux"])
    >>> model = LinearMatrixModel(base, {"k1": [[1.0, 0.0], [0.0, 0.0]], "k2": [[1.0, -1.0], [-1.0, 1.0]]})
    >>> model({"k1": 200.0, "k2": 100.0}).K.toarray().tolist()
    [[300.0, -100.0], [-100.0, 100.0]]
    """

    def __init__(self, base: System, stiffness_parts: Mapping[str, object] | None = None,
                 mass_parts: Mapping[str, object] | None = None):
        self.base = base
        self.stiffness_parts = {k: sp.csr_matrix(np.asarray(v) if not sp.issparse(v) else v, dtype=float)
                                for k, v in (stiffness_parts or {}).items()}
        self.mass_parts = {k: sp.csr_matrix(np.asarray(v) if not sp.issparse(v) else v, dtype=float)
                           for k, v in (mass_parts or {}).items()}
        for name, part in {**self.stiffness_parts, **self.mass_parts}.items():
            if part.shape != base.M.shape:
                raise UpdateError(f"LinearMatrixModel: part {name!r} has shape {part.shape}, system is {base.M.shape}")
        # K(θ) and M(θ): each a GroupScaling at θ = 0 over the parameters that scale it
        self._scalings = tuple(GroupScaling(matrix, list(parts.values()), names=list(parts))
                               for matrix, parts in ((base.K, self.stiffness_parts), (base.M, self.mass_parts)))

    @classmethod
    def from_groups(cls, model, stiffness_groups: Mapping[str, str]) -> "LinearMatrixModel":
        """Stiffness factors on tagged element groups of an :class:`frfdd.fe.Model`.

        Parameter ``name`` multiplies the stiffness of the elements tagged ``stiffness_groups[name]``
        (a factor, 1 = as modelled); masses stay as modelled.  Groups must not overlap.

        Parameters
        ----------
        model
            The finite-element model (anything with ``assemble(removed=...)`` and ``group(tag)``).
        stiffness_groups
            Parameter name → element tag.
        """
        full = model.assemble()
        parts = {}
        seen: set[int] = set()
        for name, tag in stiffness_groups.items():
            ids = model.group(tag)
            if seen & set(ids):
                raise UpdateError(f"LinearMatrixModel.from_groups: group {tag!r} of {name!r} overlaps another group")
            seen.update(ids)
            without = model.assemble(stiffness_factors={eid: 0.0 for eid in ids})
            parts[name] = (full.K - without.K).tocsr()
        rest = full.K - sum(parts.values())
        return cls(System(M=full.M, K=rest, dofs=full.dofs, name=full.name), parts)

    @property
    def names(self) -> list[str]:
        return sorted(set(self.stiffness_parts) | set(self.mass_parts))

    def __call__(self, values: Mapping[str, float]) -> System:
        unknown = set(values) - set(self.names)
        if unknown:
            raise UpdateError(f"LinearMatrixModel: unknown parameter(s) {sorted(unknown)}")
        K, M = (scaling([float(values.get(name, 0.0)) for name in scaling.names]) for scaling in self._scalings)
        return System(M=M, K=K, dofs=self.base.dofs, name=self.base.name)

    def derivatives(self, values: Mapping[str, float], names: Sequence[str]) -> list[MatrixDerivative]:
        """Exact ``∂K/∂θ`` and ``∂M/∂θ``: the parts the parameters multiply."""
        zero = sp.csr_matrix(self.base.M.shape)
        return [MatrixDerivative(self.stiffness_parts.get(n, zero), self.mass_parts.get(n, zero), n) for n in names]


def _evaluate(model: Callable[[Mapping[str, float]], System], values: Mapping[str, float]) -> System:
    system = model(dict(values))
    if not isinstance(system, System):
        raise UpdateError(f"the parametric model returned {type(system).__name__}, not a frfdd.System")
    return system


def matrix_derivatives(model: Callable[[Mapping[str, float]], System], values: Mapping[str, float],
                       names: Sequence[str] | None = None, *, scheme: str = "central",
                       rel_step: float = 1e-4) -> list[MatrixDerivative]:
    """``∂K/∂θ`` and ``∂M/∂θ`` at ``values``: analytic if the model offers them, else finite differences.

    Parameters
    ----------
    model
        A parametric model.
    values
        All parameter values (name → value) at which to differentiate.
    names
        The parameters to differentiate for (default: all of ``values``).
    scheme
        ``"central"`` (error O(h²), two assemblies per parameter) or ``"forward"`` (one, as in
        the paper's eqs 5–6).
    rel_step
        Step ``h = rel_step · |θ|`` (``rel_step`` itself when θ = 0).
    """
    names = list(values) if names is None else list(names)
    derivatives = getattr(model, "derivatives", None)
    if callable(derivatives):
        return list(derivatives(values, names))
    if scheme not in ("central", "forward"):
        raise UpdateError(f"scheme must be 'central' or 'forward', got {scheme!r}")
    base = dict(values)
    centre = _evaluate(model, base) if scheme == "forward" else None
    out = []
    for name in names:
        if name not in base:
            raise UpdateError(f"cannot differentiate for {name!r}: not among the parameter values {sorted(base)}")
        h = rel_step * abs(base[name]) if base[name] != 0 else rel_step
        plus = _evaluate(model, {**base, name: base[name] + h})
        if scheme == "central":
            minus = _evaluate(model, {**base, name: base[name] - h})
            out.append(MatrixDerivative((plus.K - minus.K) / (2 * h), (plus.M - minus.M) / (2 * h), name))
        else:
            out.append(MatrixDerivative((plus.K - centre.K) / h, (plus.M - centre.M) / h, name))
    return out
