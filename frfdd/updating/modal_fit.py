"""Frequency and mode-shape residuals for stiffness updating (bridge paper, eqs 1–3, 14–21).

Residuals of measured modes paired with model modes by MAC (re-paired at every evaluation):

* frequency, eq 2: ``r_f = (λ − λ̃) / λ̃``, ``λ = (2πf)²``;
* mode shape, eq 3: ``r_s = φ_l/φ_r − φ̃_l/φ̃_r`` at the measured points ``l`` other than the
  mode's reference point ``r`` (unscaled measured shapes need no scaling), with the model's
  shape seen through an observation matrix ``C`` (measured quantity ``= C u``: a sideline
  point on a rigid arm is a combination of DOFs);

weighted per eq 21 (``w_f``, ``w_s``), with an exact Jacobian from eigenvalue and Nelson
mode-shape derivatives (eqs 14–17).  For stiffness corrections approximated by damage
functions the parameters are the multipliers ``p`` and the model's parts are
``−Σ_e N_ej K_e``, which is ``J_p = J_a N`` (eq 19).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from frfdd.dynamics.mac import mac
from frfdd.dynamics.modes import normal_modes
from frfdd.dynamics.response import TWO_PI
from frfdd.fe.model import stiffness_sum
from frfdd.sensitivity import (
    MatrixDerivative,
    eigenvalue_sensitivities,
    mode_shape_sensitivities,
)
from frfdd.system import System
from frfdd.ties import best_assignment
from frfdd.updating.damage_functions import DamageFunctions
from frfdd.updating.parameters import LinearMatrixModel, UpdateError

__all__ = ["MeasuredMode", "ModalFitProblem", "ProductCorrectionModel", "correction_model"]


@dataclass(frozen=True)
class MeasuredMode:
    """One identified mode: frequency (Hz) and unscaled shape at the measured points."""

    freq: float
    shape: np.ndarray
    label: str = ""


def correction_model(base: System, element_parts: Mapping[str, Sequence], functions: Mapping[str, DamageFunctions],
                     extra_parts: Mapping[str, object] | None = None) -> tuple[LinearMatrixModel, list[str]]:
    """A linear stiffness model ``K(p) = K₀ − Σ_X Σ_j p_Xj Σ_e N_X[e, j] K_e^X + Σ_k q_k K_k``.

    Parameters
    ----------
    base
        The reference system (``p = 0``, ``q = 0``).
    element_parts
        Property name (e.g. ``"E"``, ``"G"``) → per element, ``(dofs, K_e^X)``: the part of the
        element's stiffness proportional to that property (an
        :class:`~frfdd.fe.ElementMatrices`-like object with ``dofs`` and ``K``).
    functions
        Property name → :class:`DamageFunctions` over the same elements.
    extra_parts
        Further parameter name → stiffness matrix it scales (e.g. a soil-spring group);
        parameter value ``q`` adds ``q K_k`` (so ``q = s − 1`` for a factor ``s``).

    Returns
    -------
    model, names
        The :class:`LinearMatrixModel` (exact derivatives) and its parameter names in order:
        ``X1 … Xn`` per property, then the extra ones.
    """
    n = base.n_dof
    parts: dict[str, sp.csr_matrix] = {}
    names: list[str] = []
    for prop, elements in element_parts.items():
        N = functions[prop].matrix
        if N.shape[0] != len(elements):
            raise UpdateError(f"property {prop!r}: {len(elements)} elements but damage functions for {N.shape[0]}")
        for j in range(N.shape[1]):
            name = f"{prop}{j + 1}"
            parts[name] = stiffness_sum(elements, -N[:, j], n)
            names.append(name)
    for name, matrix in (extra_parts or {}).items():
        parts[name] = sp.csr_matrix(matrix)
        names.append(name)
    return LinearMatrixModel(base, parts), names


class ProductCorrectionModel:
    """Corrections that compose: ``a_e = 1 − c_e Π_g (1 − (N_g p_g)_e)`` per property, exact derivatives.

    ``K(p, q) = K₀ − Σ_X Σ_e a_e^X K_e^X + Σ_k q_k K_k``: group ``g`` (e.g. the reference
    state's functions, then the damage's) multiplies the property by ``1 − N_g p_g``; ``c_e``
    is the factor the groups act on (``1 − a_start``).  With one group it is
    :func:`correction_model` around the start; with two it is the damaged state of a
    two-stage update as a function of both stages' multipliers.

    Parameters
    ----------
    base
        The system whose element parts are ``K_e^X`` (all ``a = 0``).
    element_parts
        Property → per element, an object with ``dofs`` and ``K`` (the property's part).
    start
        Property → ``c_e`` per element (dimensionless).
    groups
        ``(prefix, {property: DamageFunctions})`` per group; names ``f"{prefix}{property}{j+1}"``.
    extra_parts
        Further parameter name → stiffness matrix its value ``q`` adds ``q K_k`` of (N/m).
    """

    def __init__(self, base: System, element_parts: Mapping[str, Sequence], start: Mapping[str, Sequence[float]],
                 groups: Sequence[tuple[str, Mapping[str, DamageFunctions]]],
                 extra_parts: Mapping[str, object] | None = None):
        self.base = base
        self.parts = {prop: list(elements) for prop, elements in element_parts.items()}
        self.start = {prop: np.asarray(start[prop], dtype=float) for prop in self.parts}
        self.groups = [(prefix, {prop: functions[prop] for prop in self.parts}) for prefix, functions in groups]
        self.extra = {name: sp.csr_matrix(matrix) for name, matrix in (extra_parts or {}).items()}
        self.names: list[str] = []
        for prefix, functions in self.groups:
            for prop in self.parts:
                N = functions[prop].matrix
                if N.shape[0] != len(self.parts[prop]) or self.start[prop].shape != (N.shape[0],):
                    raise UpdateError(f"property {prop!r}: {len(self.parts[prop])} elements, "
                                      f"{self.start[prop].size} start factors, damage functions for {N.shape[0]}")
                self.names += [f"{prefix}{prop}{j + 1}" for j in range(N.shape[1])]
        self.names += list(self.extra)
        if len(set(self.names)) != len(self.names):
            raise UpdateError(f"ProductCorrectionModel: repeated parameter names in {self.names}")

    def _factors(self, values: Mapping[str, float]) -> dict[str, list[np.ndarray]]:
        """Property → per group, ``1 − N_g p_g`` per element."""
        unknown = set(values) - set(self.names)
        if unknown:
            raise UpdateError(f"ProductCorrectionModel: unknown parameter(s) {sorted(unknown)}")
        out: dict[str, list[np.ndarray]] = {}
        for prop in self.parts:
            rows = []
            for prefix, functions in self.groups:
                N = functions[prop].matrix
                p = np.array([values.get(f"{prefix}{prop}{j + 1}", 0.0) for j in range(N.shape[1])])
                rows.append(1.0 - N @ p)
            out[prop] = rows
        return out

    def __call__(self, values: Mapping[str, float]) -> System:
        factors = self._factors(values)
        n = self.base.n_dof
        K = self.base.K.copy()
        for prop, elements in self.parts.items():
            a = 1.0 - self.start[prop] * np.prod(factors[prop], axis=0)
            K = K - stiffness_sum(elements, a, n)
        for name, matrix in self.extra.items():
            K = K + values.get(name, 0.0) * matrix
        return System(M=self.base.M, K=K, dofs=self.base.dofs, name=self.base.name)

    def derivatives(self, values: Mapping[str, float], names: Sequence[str]) -> list[MatrixDerivative]:
        """``∂K/∂p_gj = −Σ_e N_g[e, j] c_e Π_{h≠g} (1 − N_h p_h)_e K_e``; ``∂K/∂q_k = K_k``."""
        factors = self._factors(values)
        n = self.base.n_dof
        zero = sp.csr_matrix((n, n))
        columns: dict[str, tuple[str, int, np.ndarray]] = {}
        for g, (prefix, functions) in enumerate(self.groups):
            for prop in self.parts:
                others = np.prod([f for h, f in enumerate(factors[prop]) if h != g], axis=0) \
                    if len(self.groups) > 1 else np.ones(len(self.parts[prop]))
                N = functions[prop].matrix
                for j in range(N.shape[1]):
                    columns[f"{prefix}{prop}{j + 1}"] = (prop, j, self.start[prop] * others * N[:, j])
        out = []
        for name in names:
            if name in self.extra:
                out.append(MatrixDerivative(self.extra[name], zero, name))
            elif name in columns:
                prop, _, weights = columns[name]
                out.append(MatrixDerivative(stiffness_sum(self.parts[prop], -weights, n), zero, name))
            else:
                raise UpdateError(f"ProductCorrectionModel: cannot differentiate for unknown {name!r}")
        return out


class ModalFitProblem:
    """Residuals and Jacobian of measured modes against a parametric model, for least squares.

    Parameters
    ----------
    model
        A model with exact ``derivatives`` (e.g. from :func:`correction_model`).
    names
        Parameter names, in the order of the vector ``p``.
    observation
        ``C`` (n_measured × n_dof): measured quantities ``= C u``.
    measured
        The measured modes.
    shapes
        Use mode-shape residuals (False: frequencies only).
    freq_weight, shape_weight
        ``w_f`` and ``w_s`` (the paper: 1 and 1/10).
    references
        Per measured mode, the index of its reference point (default: its largest component).
    fixed
        Further model inputs held constant.
    n_model_modes
        Model modes searched for partners (default: measured + 6).
    shape_transforms
        Per measured mode, a matrix ``T`` ((n_measured − 1) square) applied to its shape-ratio
        residuals (and their Jacobian rows) before ``w_s``: ``r_s = w_s T (φ_l/φ_r − φ̃_l/φ̃_r)``.
        With ``T`` from :func:`frfdd.updating.uncertainty.shape_whitening` the ratios' noise,
        correlated through the common reference component, becomes independent and of equal
        variance (the maximum-likelihood weighting).  Default: none (eq 21 as in the paper).

    Attributes
    ----------
    noise_shapes
        Per measured mode, the shape at which the noise covariance of its ratios is evaluated
        (:func:`frfdd.updating.uncertainty.residual_noise_covariance`); None: the measured shapes.
        Set it with the ``shape_transforms`` when these come from other shapes (e.g. the
        model's, :meth:`model_shapes`).
    """

    def __init__(self, model: LinearMatrixModel, names: Sequence[str], observation, measured: Sequence[MeasuredMode], *,
                 shapes: bool = True, freq_weight: float = 1.0, shape_weight: float = 0.1,
                 references: Sequence[int] | None = None, fixed: Mapping[str, float] | None = None,
                 n_model_modes: int | None = None, shape_transforms: Sequence[np.ndarray] | None = None):
        self.model = model
        self.names = list(names)
        self.observation = sp.csr_matrix(observation)
        self.measured = list(measured)
        for m in self.measured:
            if np.asarray(m.shape).shape != (self.observation.shape[0],):
                raise UpdateError(f"measured mode {m.label or m.freq}: shape has {np.size(m.shape)} values, "
                                  f"the observation matrix {self.observation.shape[0]} rows")
        self.shapes = shapes
        self.w_f, self.w_s = freq_weight, shape_weight
        self.references = [int(np.argmax(np.abs(m.shape))) for m in self.measured] if references is None \
            else list(references)
        self.fixed = dict(fixed or {})
        self.n_model_modes = n_model_modes or len(self.measured) + 6
        self.shape_transforms = None if shape_transforms is None else [np.asarray(T, dtype=float)
                                                                        for T in shape_transforms]
        if self.shape_transforms is not None:
            size = self.observation.shape[0] - 1
            if len(self.shape_transforms) != len(self.measured) or \
                    any(T.shape != (size, size) for T in self.shape_transforms):
                raise UpdateError(f"shape_transforms: need one ({size}, {size}) matrix per measured mode "
                                  f"({len(self.measured)}), got shapes {[T.shape for T in self.shape_transforms]}")
        self.noise_shapes: list[np.ndarray] | None = None
        self.last: dict = {}

    def model_shapes(self, p: Sequence[float]) -> list[np.ndarray]:
        """Per measured mode, its MAC partner's shape in the model at ``p``, seen at the measured
        points (``C φ``, mass-normalised scale): a noise-free stand-in for the measured shape,
        e.g. to evaluate the shape-ratio noise covariance at (set ``noise_shapes`` and the
        ``shape_transforms`` from it)."""
        system = self.model(self.values(p))
        modes = normal_modes(system, n=min(self.n_model_modes, system.n_dof))
        observed = self.observation @ modes.shapes
        partner = dict(best_assignment(mac(np.column_stack([m.shape for m in self.measured]), observed)))
        return [np.asarray(observed[:, partner[k]]).ravel() for k in range(len(self.measured))]

    @property
    def n_residuals(self) -> int:
        """Rows of the residual vector: per measured mode one frequency and, with shapes, one
        per measured point but the reference."""
        return len(self.measured) * (1 + (self.observation.shape[0] - 1 if self.shapes else 0))

    def residual_groups(self, offset: int = 0) -> dict[str, tuple[np.ndarray, float]]:
        """The residual rows by kind: ``{"frequencies": (rows, w_f), "shapes": (rows, w_s)}``
        (row indices, shifted by ``offset`` for a problem stacked below others), as
        :func:`frfdd.updating.uncertainty.variance_components` takes them."""
        per = self.n_residuals // max(len(self.measured), 1)
        rows = offset + np.arange(self.n_residuals)
        is_freq = (rows - offset) % per == 0
        return {"frequencies": (rows[is_freq], self.w_f), "shapes": (rows[~is_freq], self.w_s)}

    def values(self, p: Sequence[float]) -> dict[str, float]:
        """The model's input mapping for the parameter vector ``p`` (fixed inputs included)."""
        return {**self.fixed, **dict(zip(self.names, np.asarray(p, dtype=float).tolist()))}

    def __call__(self, p: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """``(r, J)`` at ``p``; details of the pairing are kept in :attr:`last`."""
        values = self.values(p)
        system = self.model(values)
        modes = normal_modes(system, n=min(self.n_model_modes, system.n_dof))
        observed = self.observation @ modes.shapes
        macs = mac(np.column_stack([m.shape for m in self.measured]), observed)
        partner = dict(best_assignment(macs))
        derivatives = self.model.derivatives(values, self.names)
        residuals, jacobian = [], []
        paired = []
        for k, measured in enumerate(self.measured):
            j = partner[k]
            lam_e = (TWO_PI * measured.freq) ** 2
            selected = modes.select([j])
            dlam = eigenvalue_sensitivities(selected, derivatives)[0]
            residuals.append(self.w_f * (modes.omega2[j] - lam_e) / lam_e)
            jacobian.append(self.w_f * dlam / lam_e)
            paired.append({"measured": k, "model": j, "measured_hz": measured.freq, "model_hz": float(modes.freqs[j]),
                           "mac": float(macs[k, j])})
            if self.shapes:
                ref = self.references[k]
                phi = observed[:, j]
                dphi = self.observation @ mode_shape_sensitivities(system, modes, j, derivatives)
                target = np.asarray(measured.shape, dtype=float)
                others = np.delete(np.arange(phi.size), ref)
                r_s = phi[others] / phi[ref] - target[others] / target[ref]
                J_s = dphi[others] / phi[ref] - np.outer(phi[others], dphi[ref]) / phi[ref] ** 2
                if self.shape_transforms is not None:
                    r_s, J_s = self.shape_transforms[k] @ r_s, self.shape_transforms[k] @ J_s
                residuals.extend(self.w_s * r_s)
                jacobian.extend(self.w_s * J_s)
        self.last = {"system": system, "modes": modes, "pairs": paired}
        return np.asarray(residuals, dtype=float), np.vstack([np.atleast_2d(row) for row in jacobian])
