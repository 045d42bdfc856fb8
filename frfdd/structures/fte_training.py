"""Physics-based training data for truss detectors: variants of the *analyst's* model.

The catalogue holds one FRF set per damage configuration of the updated model; a real test
differs from it by what the model does not pin down.  This module draws, for every
configuration, variants of the **updated model** (never the rig's as-built truth) with the
uncertainty an engineer would assume for a bolted, re-assembled truss on a not-quite-rigid
base, and measures each like the test does (multi-input H1 with sensor noise)::

    =====================  ===============================================  ==========================
    nuisance               model                                            default range (why)
    =====================  ===============================================  ==========================
    diagonal stiffness     each diagonal's stiffness × (1 + σ_d z)           σ_d = 12 % (bolt-in members
                           (32 independent factors)                         re-seated between tests:
                                                                            ~10 % is the usual figure for
                                                                            bolted joints; widened)
    joints / arms          longerons of each bay and battens of each level  σ_j = 3 % (welded frame:
                           × (1 + σ_j z) (16 factors: the effective          arm lengths known to a few
                           flexibility of the joints they frame into)        mm of 13–90 mm)
    base                   the clamp replaced by springs at the four        translational log-uniform
                           corners with 0.5 kg plates; rotational =          in [2e7, 1e9] N/m (the
                           translational × 1e-3 m²/rad                      update cannot tell; from
                                                                            soft to nearly clamped)
    temperature / modulus  all members × (1 + σ_t z), base springs not      σ_t = 0.5 % (temperature
                                                                            and the update's E_L accuracy)
    damping                each identified ζ × (1 + σ_ζ z)                  σ_ζ = 15 % (identification
                                                                            scatter of ζ)
    sensor noise           the H1 estimate of the test (``n_avg`` blocks,    the measured noise ratio
                           noise ε · RMS of the undamaged response)          (known from coherence)
    =====================  ===============================================  ==========================

*Engine.*  Stiffness is linear in every factor: ``K = (1 + t) Σ_g f_g K_g + s K_s`` (groups
``g``: 32 diagonals, 8 longeron bays, 8 batten levels; ``K_s`` the base springs), mass fixed.
Each configuration is the undamaged model with its low-rank change (as the catalogue's
Woodbury update) and gets one Ritz basis: the undamaged truss's ``n_basis`` lowest modes plus
static shapes (base-DOF loads, each diagonal's axial deformation, the damaged members'
deformations), from one Cholesky factor and one small eigenproblem.  Every variant is then
the small eigenproblem ``Ψᵀ K Ψ = Λ + Σ_g ((1 + t) f_g − 1) Ψᵀ K_g Ψ + (s − s₀) Ψᵀ K_s Ψ``;
modes up to twice the top line are summed with damping, the rest enter by static and first
dynamic residual terms (as ``VirtualRig._reduced``): median log10|H| error 4e-4 against the
directly built model (``tests/test_training.py``).  Variants run in blocks of 16 (temporaries
within the cache): ≈ 1 ms each on one core, 40 % of it eigenproblems (``scripts/bench_detect.py``).

Seeds: configuration ``label`` draws from ``SeedSequence([seed, crc32(label)], spawn_key=(7,))``
(test sets draw from ``default_rng([seed, crc32(label), set])``).
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from frfdd.detect.features import log_magnitude_features, scratch_array
from frfdd.dynamics import ModalDamping, modal_inverse
from frfdd.errors import ModelError
from frfdd.fe.elements import Spring
from frfdd.measure.estimation import noise_levels
from frfdd.parallel import map_tasks, single_blas_thread
from frfdd.structures import fte

__all__ = ["PhysicsVariability", "TrainingGenerator"]

_STREAM = 7  # spawn key of the training streams (test sets use none)
_BASE_DOFS = 24  # 4 corners × 6: the static shapes added to each Ritz basis
_BLOCK = 16  # variants per block: every temporary stays within the cache (fresh memory is slow to fault in)


def _blocks(n: int, size: int = _BLOCK) -> list[slice]:
    """Consecutive row blocks of ``size`` covering ``range(n)``."""
    return [slice(start, min(n, start + size)) for start in range(0, n, size)]


@dataclass(frozen=True)
class PhysicsVariability:
    """The nuisance ranges of the training variants (see the module's table; ratios as fractions).

    Attributes
    ----------
    diagonal_std, joint_std
        Relative std of each diagonal's stiffness, and of each bay's longerons' and each level's battens'.
    base_stiffness, base_rotational_ratio
        ``(low, high)`` translational base-spring stiffness, N/m, drawn log-uniformly; rotational /
        translational base stiffness, m²/rad.
    base_plate_mass, base_plate_inertia
        Base plate at each corner, kg and kg·m².
    modulus_std, damping_std
        Relative std of the common modulus factor of all members, and of each modal damping ratio.
    noise, n_avg
        Sensor noise ratio ε, and blocks per H1 estimate.
    """

    diagonal_std: float = 0.12
    joint_std: float = 0.03
    base_stiffness: tuple[float, float] = (2e7, 1e9)
    base_rotational_ratio: float = 1e-3
    base_plate_mass: float = 0.5
    base_plate_inertia: float = 1e-4
    modulus_std: float = 0.005
    damping_std: float = 0.15
    noise: float = 0.01
    n_avg: int = 20

    def __post_init__(self) -> None:
        for name in ("diagonal_std", "joint_std", "modulus_std", "damping_std", "noise"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value < 1.0):
                raise ModelError(f"PhysicsVariability.{name} = {value!r}: must be a finite number in [0, 1)")
        if not (0.0 < self.base_stiffness[0] <= self.base_stiffness[1] < np.inf):
            raise ModelError(f"PhysicsVariability.base_stiffness = {self.base_stiffness!r}: "
                             "must be (low, high) N/m with 0 < low <= high")
        if not self.n_avg >= len(fte.INPUTS):
            raise ModelError(f"PhysicsVariability.n_avg = {self.n_avg!r}: must be an integer >= {len(fte.INPUTS)}")


@dataclass(frozen=True, eq=False)
class _CaseBasis:
    """One configuration's Ritz basis and its projected stiffness terms."""

    omega2: np.ndarray      # (n_basis,) nominal eigenvalues, (rad/s)²
    terms: np.ndarray       # (n_groups + 1, n_basis, n_basis): Φᵀ K_g Φ, last Φᵀ K_s Φ
    phi_out: np.ndarray     # (n_out, n_basis)
    phi_in: np.ndarray      # (n_in, n_basis)
    residual: np.ndarray    # (n_out, n_in) Σ_high φφᵀ/ω², m/N
    residual2: np.ndarray   # (n_out, n_in) Σ_high φφᵀ/ω⁴


def _groups(model) -> tuple[list[str], dict[str, list[int]], list[int]]:
    """Group name → element ids (diagonals one each, longerons by bay, battens by level), and spring ids."""
    names, members, springs = [], {}, []
    for eid, element in model.elements.items():
        if isinstance(element, Spring):
            springs.append(eid)
            continue
        name = getattr(element, "name", "") or ""
        if not hasattr(element, "n2") or name[:1] not in "LBD" or ":" in name:
            continue
        key = name if name[0] == "D" else name[:name.index("C")]  # D3F1, or L4 / B4
        if key not in members:
            names.append(key)
            members[key] = []
        members[key].append(eid)
    return names, members, springs


class TrainingGenerator:
    """Variants of the updated truss for every damage configuration, measured like the test.

    Parameters
    ----------
    params
        The analyst's (updated) parameters.
    damping
        The identified modal damping.
    lines
        Spectral lines, Hz.
    variability
        :class:`PhysicsVariability`.
    n_basis
        Modes kept in each configuration's Ritz basis (the rest as a residual).

    Examples
    --------
    >>> gen = TrainingGenerator(fte.INITIAL, ModalDamping(0.01), fte.frequency_lines(40))
    >>> gen.variants(fte.UNDAMAGED, 3, seed=1).shape
    (3, 40, 8, 2)
    """

    def __init__(self, params: fte.Parameters, damping: ModalDamping, lines: np.ndarray,
                 variability: PhysicsVariability | None = None, n_basis: int = 24, n_member_shapes: int = 1,
                 mode_cutoff: float = 2.0):
        self.params = params
        self.damping = damping
        self.lines = np.asarray(lines, dtype=float)
        self.variability = variability or PhysicsVariability()
        self.n_basis = int(n_basis)
        self.n_member_shapes = int(n_member_shapes)
        self.mode_cutoff = float(mode_cutoff)
        v = self.variability
        self.base_nominal = float(np.sqrt(v.base_stiffness[0] * v.base_stiffness[1]))  # geometric middle, N/m
        self._basis: dict[str, _CaseBasis] = {}
        self._model_parts: dict | None = None
        self.noise_std = noise_levels(self.nominal_frf(fte.UNDAMAGED), v.noise)

    def _base(self, translational: float) -> fte.FlexibleBase:
        v = self.variability
        return fte.FlexibleBase(translational, translational * v.base_rotational_ratio, v.base_plate_mass,
                                v.base_plate_inertia)

    def system_matrices(self, damage: fte.Damage, factors: dict[str, float] | None = None, modulus: float = 1.0,
                        base: float | None = None) -> tuple[np.ndarray, np.ndarray, object]:
        """Dense ``K`` (N/m), ``M`` (kg) and DOFs of one variant, built and assembled directly (the reference path).

        ``factors``: group name (``D3F1``, ``L4``, ``B4``) → stiffness factor (default 1);
        ``modulus``: common factor of all members; ``base``: translational base stiffness, N/m.
        """
        model = fte.build(self.params, damage, base=self._base(self.base_nominal if base is None else base))
        names, members, springs = _groups(model)
        factors = factors or {}
        stiffness = {eid: modulus * factors.get(name, 1.0) for name in names for eid in members[name]}
        system = model.assemble(stiffness_factors=stiffness)
        return system.K.toarray(), system.M.toarray(), system.dofs

    @single_blas_thread  # cached for every later call: the same bits whatever the caller's threads
    def _parts(self) -> dict:
        """The undamaged model's matrices and the element parts every configuration is made of (built once)."""
        if getattr(self, "_model_parts", None) is None:
            model = fte.build(self.params, base=self._base(self.base_nominal))
            names, members, springs = _groups(model)
            system = model.assemble()
            groups = {name: [model.element_matrices(eid) for eid in members[name]] for name in names}
            masses = {name: [model.element_matrices(eid) for eid in model.group(name) if eid != members[name][0]]
                      for name in fte.diagonal_names()}
            base_dofs = np.unique(np.concatenate([np.asarray(model.element_matrices(e).dofs) for e in springs]))
            K, M = system.K.toarray(), system.M.toarray()
            shapes = scipy.linalg.eigh(K, M, driver="gvx", check_finite=False,
                                       subset_by_index=[0, min(self.n_basis, K.shape[0]) - 1])[1]
            base_loads = np.zeros((K.shape[0], base_dofs.size))
            base_loads[base_dofs, np.arange(base_dofs.size)] = 1.0
            self._model_parts = {"K": K, "M": M, "dofs": system.dofs, "shapes": shapes, "base_loads": base_loads,
                                 "groups": groups, "springs": [model.element_matrices(e) for e in springs],
                                 "masses": masses, "model": model, "tube": {d: members[d][0] for d in masses},
                                 "thinned": {}}
        return self._model_parts

    def _tube(self, name: str, keep: float):
        """Diagonal ``name``'s tube keeping the area fraction ``keep`` and its six stiffest deformations (formed once)."""
        parts = self._parts()
        if (name, keep) not in parts["thinned"]:
            part = parts["groups"][name][0] if keep == 1.0 else fte.thinner_tube_part(parts["model"], parts["tube"][name],
                                                                                      keep)
            parts["thinned"][(name, keep)] = (part, np.linalg.eigh(part.K)[1][:, ::-1][:, :6])
        return parts["thinned"][(name, keep)]

    @single_blas_thread
    def _case(self, damage: fte.Damage) -> _CaseBasis:
        """The configuration's Ritz basis: the undamaged model's lowest modes and static shapes.

        The damaged matrices are the undamaged ones with the configuration's low-rank change
        (a diagonal and its end masses out, or a thinner tube in).  Ritz vectors: the
        undamaged truss's ``n_basis`` lowest modes, the configuration's static shapes
        ``K⁻¹ e_j`` of unit loads at the 24 base DOFs (the base stiffness varies over a decade and
        more, which fixed-base modes cannot follow: measured, 5 % frequency error at the soft end
        without them), and ``K⁻¹ b_d`` of each present diagonal's axial deformation ``b_d`` (local
        member changes: without them, with 40 modes, a median log10|H| error of 5e-3 at 12 %
        scatter; with them 4e-4).  One Cholesky factor and one small eigenproblem per configuration.
        """
        if damage.label in self._basis:
            return self._basis[damage.label]
        parts = self._parts()
        K, M, groups = parts["K"].copy(), parts["M"].copy(), dict(parts["groups"])
        for name in damage.removed:
            for part in [*groups[name], *parts["masses"][name]]:
                K[np.ix_(part.dofs, part.dofs)] -= part.K
                M[np.ix_(part.dofs, part.dofs)] -= part.M
            groups[name] = []
        for name in damage.members:
            if name not in damage.removed:  # a thinner tube (half area or any area loss)
                old, new = groups[name][0], self._tube(name, damage.area_fraction(name))[0]
                K[np.ix_(old.dofs, old.dofs)] += new.K - old.K
                M[np.ix_(old.dofs, old.dofs)] += new.M - old.M
                groups[name] = [new]
        K, M, n = 0.5 * (K + K.T), 0.5 * (M + M.T), K.shape[0]
        factor = scipy.linalg.cho_factor(K, check_finite=False)
        # loads: unit loads at the base DOFs, each present diagonal's stiffest (axial) deformation, and the
        # damaged members' every deformation (rank 6 of 12), each at its member's DOFs
        deforming = [(p, self._tube(d, damage.area_fraction(d))[1][:, :self.n_member_shapes])
                     for d in fte.diagonal_names() for p in groups[d]]
        deforming += [(parts["groups"][d][0], self._tube(d, 1.0)[1]) for d in damage.members]
        loads = [parts["base_loads"]]
        for part, deformations in deforming:
            loads.append(np.zeros((n, deformations.shape[1])))
            loads[-1][np.asarray(part.dofs)] = deformations
        static = scipy.linalg.cho_solve(factor, np.hstack(loads), check_finite=False)
        trial = np.linalg.qr(np.hstack([parts["shapes"], static]))[0]
        small_k, small_m = trial.T @ K @ trial, trial.T @ M @ trial
        lam, rot = scipy.linalg.eigh(0.5 * (small_k + small_k.T), 0.5 * (small_m + small_m.T), driver="gvd",
                                     check_finite=False)
        psi = trial @ rot  # M-orthonormal Ritz vectors, ψᵀ K ψ = diag(λ)
        names = self.group_names()
        terms = np.zeros((len(names) + 1, psi.shape[1], psi.shape[1]))
        for g, name in enumerate(names):
            for part in groups[name]:
                p = psi[np.asarray(part.dofs)]
                terms[g] += p.T @ part.K @ p
        for part in parts["springs"]:
            p = psi[np.asarray(part.dofs)]
            terms[-1] += p.T @ part.K @ p / self.base_nominal
        for term in terms:  # symmetric parts, in place (no whole-array temporaries)
            np.multiply(np.add(term, term.T, out=term), 0.5, out=term)
        dofs = parts["dofs"]
        out_idx, in_idx = dofs.indices(list(fte.OUTPUTS)), dofs.indices(list(fte.INPUTS))
        # the complement of the basis: K⁻¹ = Σ φφᵀ/ω², K⁻¹ M K⁻¹ = Σ φφᵀ/ω⁴ over all modes, minus the basis's part
        flex = scipy.linalg.cho_solve(factor, np.eye(n)[:, in_idx], check_finite=False)  # (n, n_in)
        flex2 = scipy.linalg.cho_solve(factor, M @ flex, check_finite=False)
        po, pi = psi[out_idx], psi[in_idx]
        residual = flex[out_idx] - (po / lam) @ pi.T
        residual2 = flex2[out_idx] - (po / lam**2) @ pi.T
        basis = _CaseBasis(lam, terms, po, pi, residual, residual2)
        if len(self._basis) >= 8:
            self._basis.pop(next(iter(self._basis)))
        self._basis[damage.label] = basis
        return basis

    @staticmethod
    def group_names() -> list[str]:
        """The stiffness groups in factor order: the 32 diagonals, longerons ``L1..L8``, battens ``B1..B8``."""
        return [*fte.diagonal_names(), *(f"L{b}" for b in range(1, fte.N_BAYS + 1)),
                *(f"B{b}" for b in range(1, fte.N_BAYS + 1))]

    def draw(self, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``n`` nuisance draws: ``factors`` (n, n_groups), ``modulus`` (n,), ``base`` (n,) N/m, ``damping`` (n, n_basis)."""
        v = self.variability
        n_diag = len(fte.diagonal_names())
        n_groups = len(self.group_names())
        z = rng.standard_normal((n, n_groups))
        std = np.r_[np.full(n_diag, v.diagonal_std), np.full(n_groups - n_diag, v.joint_std)]
        factors = np.maximum(1.0 + std * z, 0.05)
        modulus = 1.0 + v.modulus_std * rng.standard_normal(n)
        low, high = np.log(v.base_stiffness)
        base = np.exp(low + (high - low) * rng.random(n))
        damping = np.maximum(1.0 + v.damping_std * rng.standard_normal((n, self.n_basis + _BASE_DOFS + 32 * self.n_member_shapes)), 0.05)
        return {"factors": factors, "modulus": modulus, "base": base, "damping": damping}

    def _modes(self, damage: fte.Damage, draws: dict[str, np.ndarray]
               ) -> tuple[_CaseBasis, np.ndarray, np.ndarray, np.ndarray, int]:
        """``(basis, ω² (n, nb), φ_out (n, n_out, nb), φ_in (n, n_in, nb), keep)``: one batched eigenproblem per
        block of variants, the sensor rows of the vectors kept; ``keep`` modes (below ``mode_cutoff`` × the top line
        in some variant) are summed with damping."""
        c, n = self._case(damage), draws["modulus"].size
        nb = c.omega2.size
        scale = draws["modulus"][:, None] * draws["factors"] - 1.0
        coefficients = np.concatenate([scale, (draws["base"] - self.base_nominal)[:, None]], axis=1)
        stiffness = np.tensordot(coefficients, c.terms, axes=(1, 0))  # one product: its bits do not depend on blocks
        stiffness[:, np.arange(nb), np.arange(nb)] += c.omega2
        omega2, phi_out, phi_in = np.empty((n, nb)), np.empty((n, c.phi_out.shape[0], nb)), np.empty((n, c.phi_in.shape[0], nb))
        for rows in _blocks(n):
            values, rotation = np.linalg.eigh(stiffness[rows])  # batched, ascending
            np.maximum(values, 1e-300, out=omega2[rows])
            np.matmul(c.phi_out[None], rotation, out=phi_out[rows])
            np.matmul(c.phi_in[None], rotation, out=phi_in[rows])
        keep = int(np.searchsorted(omega2.min(axis=0), (self.mode_cutoff * 2.0 * np.pi * self.lines[-1]) ** 2)) if n else 0
        return c, omega2, phi_out, phi_in, max(1, min(keep, nb))

    def _accelerance(self, modes: tuple, rows: slice, draws: dict[str, np.ndarray], out: np.ndarray) -> None:
        """Accelerances of the variants ``rows`` of ``_modes`` into ``out`` ``(b, n_freq, n_out, n_in)``."""
        c, omega2, phi_out, phi_in, keep = modes[0], modes[1][rows], modes[2][rows], modes[3][rows], modes[4]
        omega, b, (n_out, n_in) = 2.0 * np.pi * self.lines, omega2.shape[0], c.residual.shape
        zeta, w = self.damping.ratios(keep)[None, :] * draws["damping"][rows, :keep], omega2[:, :keep]
        # the one modal denominator, inverted in single precision (~1e-7 in log|H|, far below the scatter)
        denom = modal_inverse(omega, w, 2.0 * zeta * np.sqrt(w), dtype=np.complex64)
        pairs = (phi_out.transpose(0, 2, 1)[:, :keep, :, None]
                 * phi_in.transpose(0, 2, 1)[:, :keep, None, :]).reshape(b, keep, n_out * n_in)
        out[...] = np.matmul(denom, pairs.astype(np.float32)).reshape(b, omega.size, n_out, n_in)  # Σ φ_o φ_i / d_m
        high_out, high_in, m = phi_out[:, :, keep:], phi_in[:, :, keep:].transpose(0, 2, 1), draws["modulus"][rows, None, None]
        static = np.matmul(high_out / omega2[:, None, keep:], high_in)
        dynamic = np.matmul(high_out / omega2[:, None, keep:] ** 2, high_in)
        static, dynamic = static + c.residual[None] / m, dynamic + c.residual2[None] / m**2
        out += static[:, None] + (omega**2)[None, :, None, None] * dynamic[:, None]
        out *= -(omega**2)[None, :, None, None]

    def exact_frf(self, damage: fte.Damage, draws: dict[str, np.ndarray]) -> np.ndarray:
        """Noise-free accelerances ``(n, n_freq, n_out, n_in)`` of ``draws`` by the reduced basis (m/(N s²)).

        Modes of the reduced model up to ``mode_cutoff`` × the top line are summed with their
        damping; the reduced model's higher modes enter by their static and first dynamic terms
        (per variant), the modes outside the basis by the configuration's (nominal) ones.
        """
        modes = self._modes(damage, draws)
        out = np.empty((modes[1].shape[0], self.lines.size, *modes[0].residual.shape), dtype=complex)
        for rows in _blocks(out.shape[0]):
            self._accelerance(modes, rows, draws, out[rows])
        return out

    def nominal_frf(self, damage: fte.Damage) -> np.ndarray:
        """Noise-free accelerances ``(n_freq, n_out, n_in)`` at the nominal factors (base at its middle)."""
        return self.exact_frf(damage, {"factors": np.ones((1, len(self.group_names()))), "modulus": np.ones(1),
                                       "base": np.array([self.base_nominal]),
                                       "damping": np.ones((1, self.n_basis + _BASE_DOFS + 32 * self.n_member_shapes))})[0]

    def _forces(self, rng: np.random.Generator, n: int, n_freq: int, n_in: int) -> np.ndarray:
        """The Bartlett factors ``L`` ``(n, n_freq, n_in, n_in)`` of ``S_FF = L Lᴴ`` (complex Wishart)."""
        L = np.zeros((n, n_freq, n_in, n_in), dtype=complex)
        for j in range(n_in):
            L[..., j, j] = np.sqrt(rng.gamma(self.variability.n_avg - j, 1.0, (n, n_freq)))
            for k in range(j):
                L[..., j, k] = (rng.standard_normal((n, n_freq)) + 1j * rng.standard_normal((n, n_freq))) / np.sqrt(2)
        return L

    def _noisy(self, H: np.ndarray, L: np.ndarray, real: np.ndarray, imag: np.ndarray) -> np.ndarray:
        """``H + X`` of one block, ``X L = A = (real + i imag)/√2 · σ``: for the two inputs ``X₁ = A₁/L₁₁``,
        ``X₀ = (A₀ − X₁ L₁₀)/L₀₀``, in real arithmetic with the roundings of the complex expression (a division
        by the real ``L_jj`` is a product with its reciprocal; ``X₁ L₁₀`` numpy's complex product)."""
        if H.shape[-1] != 2:
            raise ModelError(f"H1 of the truss's two inputs: got FRFs of {H.shape[-1]} inputs")
        out = np.empty(H.shape, dtype=complex)
        v = out.view(np.float64).reshape(*H.shape, 2)
        for j in (1, 0):  # X₁ = (z₁ · 1/√2 · σ) · 1/L₁₁, then X₀ = (z₀ · 1/√2 · σ − X₁ L₁₀) · 1/L₀₀
            product = None if j else (out[..., 1] * L[:, :, None, 1, 0]).view(np.float64).reshape(*H.shape[:-1], 2)
            for part, z in ((0, real), (1, imag)):
                x = np.multiply(z[..., j], 1.0 / np.sqrt(2), out=v[..., j, part])
                x *= self.noise_std[None, None, :]
                if product is not None:
                    x -= product[..., part]
                x *= 1.0 / L[:, :, None, j, j].real
        out += H
        return out

    def measure(self, H: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The H1 estimates of noise-free FRFs ``H`` ``(n, n_freq, n_out, n_in)``, as the virtual test draws them.

        ``H1 = H + A L⁻¹``: ``S_FF = L Lᴴ`` complex Wishart (Bartlett), ``A`` the noise in the
        span of the forces, ``CN(0, σ_c²)`` (:func:`~frfdd.measure.estimation.h1_estimate_sampled`);
        drawn as one array (``L``, the real parts of ``A``, its imaginary parts), computed by blocks.
        """
        L, real, out = self._forces(rng, *H.shape[:2], H.shape[-1]), rng.standard_normal(H.shape), np.empty(H.shape, complex)
        for rows in _blocks(H.shape[0]):  # the imaginary parts block by block: the same stream as one draw
            out[rows] = self._noisy(H[rows], L[rows], real[rows], rng.standard_normal(H[rows].shape))
        return out

    def _measured(self, damage: fte.Damage, n: int, seed: int) -> Iterator[tuple[slice, np.ndarray]]:
        """``(rows, H1)`` block by block: ``measure(exact_frf(damage, draw(n)))`` without the whole arrays."""
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(damage.label.encode())],
                                                           spawn_key=(_STREAM,)))
        draws = self.draw(n, rng)
        modes = self._modes(damage, draws)
        shape = (n, self.lines.size, *modes[0].residual.shape)
        L, real = self._forces(rng, n, self.lines.size, shape[-1]), rng.standard_normal(shape)
        block = np.empty((min(_BLOCK, n), *shape[1:]), dtype=complex)
        for rows in _blocks(n):
            self._accelerance(modes, rows, draws, H := block[:rows.stop - rows.start])
            yield rows, self._noisy(H, L[rows], real[rows], rng.standard_normal(H.shape))

    def variants(self, damage: fte.Damage, n: int, seed: int) -> np.ndarray:
        """``n`` measured variants ``(n, n_freq, n_out, n_in)`` of one configuration (seeded by its label)."""
        out = np.empty((int(n), self.lines.size, len(fte.OUTPUTS), len(fte.INPUTS)), dtype=complex)
        for rows, measured in self._measured(damage, int(n), seed):
            out[rows] = measured
        return out

    def variant_features(self, damage: fte.Damage, n: int, seed: int, pairs: list[list[tuple[int, int]]],
                         out: list[np.ndarray]) -> None:
        """``log_magnitude_features(variants(damage, n, seed), pairs[k])`` written into ``out[k]``, block by block."""
        for rows, measured in self._measured(damage, int(n), seed):
            for p, target in zip(pairs, out):
                target[rows] = log_magnitude_features(measured, p, dtype=target.dtype)


def _features_task(generator: TrainingGenerator, states: list[fte.Damage], counts: list[int], seed: int,
                   pairs: dict[str, list[tuple[int, int]]]) -> dict[str, np.ndarray]:
    """Log-magnitude features (float32) of ``counts[k]`` variants of each configuration ``states[k]``."""
    out = {k: scratch_array((sum(counts), len(p) * generator.lines.size), np.float32) for k, p in pairs.items()}
    for state, count, row in zip(states, counts, np.cumsum([0, *counts])):  # BLAS pinned to one thread by map_tasks
        generator.variant_features(state, count, seed, list(pairs.values()), [o[row:row + count] for o in out.values()])
    return out


def training_features(generator: TrainingGenerator, states: list[fte.Damage], n_per_case, seed: int,
                      pairs: dict[str, list[tuple[int, int]]], n_jobs: int = 1,
                      configurations_per_task: int = 8) -> dict[str, np.ndarray]:
    """Features of ``n_per_case`` physics variants of every configuration, case-major.

    Parameters
    ----------
    generator
        The :class:`TrainingGenerator` of the analyst's model.
    states
        The configurations (rows come in this order, ``n_per_case`` each).
    n_per_case
        Variants per configuration: one count for all, or one per configuration.
    seed
        Base seed (each configuration's stream depends on it and its label only).
    pairs
        Sensor-set name → ``(output index, input index)`` of its FRFs.
    n_jobs, configurations_per_task
        Worker processes (joblib, loky) and configurations per task; the result does not
        depend on either.

    Returns
    -------
    dict
        Sensor-set name → ``(Σ n_per_case, len(pairs) · n_freq)`` float32 ``log10|H|`` (in small pages:
        ``frfdd.detect.features.scratch_array``).
    """
    counts = [int(n_per_case)] * len(states) if np.ndim(n_per_case) == 0 else [int(n) for n in n_per_case]
    if len(counts) != len(states) or min(counts) < 1:
        raise ModelError(f"n_per_case: {n_per_case!r} must be a count >= 1 or one per configuration ({len(states)})")
    step = len(states) if n_jobs == 1 else int(configurations_per_task)  # one task here: the same rows
    tasks = [(generator, states[k:k + step], counts[k:k + step], seed, pairs) for k in range(0, len(states), step)]
    if len(tasks) == 1:
        return next(iter(map_tasks(_features_task, tasks, 1)))
    out, row = {k: scratch_array((sum(counts), len(p) * generator.lines.size), np.float32) for k, p in pairs.items()}, 0
    for part in map_tasks(_features_task, tasks, n_jobs):  # each part copied as it arrives (its memory reused)
        for name in pairs:
            out[name][row:row + part[name].shape[0]] = part[name]
        row += part[name].shape[0]
    return out
