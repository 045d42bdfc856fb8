"""Physics-based variants of an analyst's model, measured like the test: the variant engine.

A catalogue holds one FRF set per damage case of the analyst's model; a real test differs from
it by what the model does not pin down.  :class:`VariantEngine` draws, for any case, variants of
the model with a stated :class:`~frfdd.variants.Variability` (per element group, the boundary,
a common modulus, the damping ratios) and measures each like the test (multi-input H1 with
sensor noise, :func:`frfdd.measure.h1_from_draws`).  It works for any model with element
contributions: a :class:`frfdd.fe.Model`, a :class:`frfdd.io.MatrixModel`, or a structure's own
catalogue model (anything with ``model`` and ``case_elements(case)``, as
:class:`~frfdd.catalogue.TaggedModelCatalogue`).

*Engine.*  Each case gets one reduced basis (:mod:`frfdd.variants.basis`); every variant is then
the small eigenproblem of its projected stiffness, solved in blocks of 16 variants.  Modes up to
``mode_cutoff`` × the top line are summed with their (scattered) damping; the basis's higher
modes enter by the first terms of their series in ``ω²`` per variant, the modes outside the basis
by the case's exact complement.  Its accuracy against the direct solve is tested on the truss
(``tests/test_training.py``) and on two frames (``tests/test_variants.py``); the figures are in
the documentation's benchmarks page.

*Seeds.*  Case ``label`` draws from ``SeedSequence([seed, crc32(label)], spawn_key=(7,))``: its
variants do not depend on the other cases, the order, the workers or the blocks.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator, Sequence

import numpy as np
import scipy.linalg
from scipy.special import ndtr

from frfdd.catalogue.scenarios import Case, TaggedModelCatalogue
from frfdd.dofs import format_dof
from frfdd.dynamics import ModalDamping, modal_inverse
from frfdd.dynamics.response import QUANTITIES
from frfdd.errors import OptionError
from frfdd.measure.estimation import H1Draws, h1_from_draws, noise_levels
from frfdd.measure.features import log_magnitude_features
from frfdd.parallel import single_blas_thread
from frfdd.variants.basis import CaseBasis, case_basis, stiffest_deformations
from frfdd.variants.parts import model_parts
from frfdd.variants.variability import Variability

__all__ = ["VariantEngine", "VariantDraws", "UNDAMAGED_CASE", "case_stream"]

_STREAM = 7  # spawn key of the variants' streams
_BLOCK = 16  # variants per block: every temporary stays within the cache
_CASES_KEPT = 8  # case bases kept (the most recent)

#: The undamaged case (no change).
UNDAMAGED_CASE = Case("undamaged", "undamaged")


def _blocks(n: int, size: int = _BLOCK) -> list[slice]:
    """Consecutive row blocks of ``size`` covering ``range(n)``."""
    return [slice(start, min(n, start + size)) for start in range(0, n, size)]


def case_stream(seed: int, label: str, stream: int = _STREAM) -> np.random.Generator:
    """The random stream of case ``label`` under ``seed`` (independent of every other case)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(label.encode())], spawn_key=(stream,)))


class VariantDraws(dict):
    """The nuisances of ``n`` variants: ``factors`` ``(n, n_factors)``, ``modulus`` ``(n,)``,
    ``boundary`` ``(n,)`` (factors on the model's values) and ``damping`` ``(n, n_damping)``
    (factors on the modal damping ratios)."""

    @property
    def n(self) -> int:
        return int(self["modulus"].size)


class VariantEngine:
    """Variants of an analyst's model for any damage case, measured like the test.

    Parameters
    ----------
    model
        The analyst's model with element contributions (boundary springs included, at their
        nominal values): a :class:`frfdd.fe.Model`, a :class:`frfdd.io.MatrixModel`, or a
        catalogue model with ``model`` and ``case_elements(case)``.
    variability
        The stated uncertainty (:class:`~frfdd.variants.Variability`).
    damping
        The modal damping ratios of the model (e.g. identified).
    freqs
        Spectral lines, Hz.
    outputs, inputs
        Sensor DOF labels.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``.
    n_basis
        The undamaged model's lowest modes in each case's basis; ``None``: every mode below
        ``1.25 × mode_cutoff`` times the top line (at least 12), so that the modes summed with damping
        and the first ones expanded are all in the basis.
    mode_cutoff
        Modes below ``mode_cutoff`` × the top line (in some variant of a block) are summed with
        damping; the rest enter by the first ``expansion`` terms of their series in ``ω²/ω_m²``
        (the first neglected term of a mode at ``c`` times the top line is ``c^(−2·expansion)`` of
        its share).
    expansion
        Terms of the higher modes' series: 2 (static and first dynamic) or 3.
    input_shapes
        Add the static shapes of unit forces at the inputs to each basis, so that every variant's
        own flexibility at the inputs is in the basis (the higher modes' share of the response,
        which governs the antiresonances).

    Examples
    --------
    A chain of three springs and masses, each spring ± 5 %:

    >>> from frfdd.fe import Model
    >>> from frfdd.variants import Scatter, Variability
    >>> chain = Model()
    >>> for i in range(4):
    ...     _ = chain.add_node(i, (float(i), 0.0, 0.0))
    ...     chain.fix(i, "all" if i == 0 else "uy uz rx ry rz")
    >>> for i in range(1, 4):
    ...     _ = chain.add_spring(i - 1, {"ux": 1e4}, i, name=f"k{i}", tags=("spring",))
    ...     _ = chain.add_mass(i, 1.0)
    >>> engine = VariantEngine(chain, Variability((Scatter("spring", 0.05, per_element=True),)),
    ...                        ModalDamping(0.02), np.linspace(1.0, 40.0, 50), ["3:ux"], ["3:ux"])
    >>> engine.parts.factor_names
    ('k1', 'k2', 'k3')
    >>> engine.variants(UNDAMAGED_CASE, 3, seed=1).shape
    (3, 50, 1, 1)
    """

    def __init__(self, model, variability: Variability, damping: ModalDamping, freqs, outputs: Sequence[str],
                 inputs: Sequence[str], *, quantity: str = "accelerance", n_basis: int | None = None,
                 mode_cutoff: float = 2.0, expansion: int = 3, input_shapes: bool = True):
        if not isinstance(variability, Variability):
            raise OptionError(f"variability: give a frfdd.variants.Variability, got {type(variability).__name__}")
        if quantity not in QUANTITIES:
            raise OptionError(f"quantity = {quantity!r}: valid values are {list(QUANTITIES)}")
        if n_basis is not None and (isinstance(n_basis, bool) or not isinstance(n_basis, (int, np.integer))
                                    or n_basis < 1):
            raise OptionError(f"n_basis = {n_basis!r}: must be an integer >= 1, or None (chosen from the lines)")
        if not (isinstance(mode_cutoff, (int, float)) and 1.0 <= mode_cutoff < np.inf):
            raise OptionError(f"mode_cutoff = {mode_cutoff!r}: must be a number >= 1")
        self.cases_model = model if hasattr(model, "case_elements") else TaggedModelCatalogue(model, ())
        self.model = self.cases_model.model
        self.variability = variability
        self.damping = damping
        self.freqs = np.asarray(freqs, dtype=float)
        if self.freqs.ndim != 1 or self.freqs.size < 1 or not np.all(np.isfinite(self.freqs)) or self.freqs[0] <= 0 \
                or np.any(np.diff(self.freqs) <= 0):
            raise OptionError("freqs: give increasing finite lines above 0 Hz")
        self.outputs, self.inputs = [format_dof(d) for d in outputs], [format_dof(d) for d in inputs]
        if variability.n_avg < len(self.inputs):
            raise OptionError(f"variability n_avg = {variability.n_avg}: an H1 estimate of {len(self.inputs)} inputs "
                              f"needs at least {len(self.inputs)} averages")
        self.quantity = quantity
        self.mode_cutoff = float(mode_cutoff)
        self._n_basis = None if n_basis is None else int(n_basis)
        self.input_shapes = bool(input_shapes)
        if expansion not in (2, 3):
            raise OptionError(f"expansion = {expansion!r}: 2 or 3 terms")
        self.expansion = int(expansion)
        self.parts = model_parts(self.model, variability)
        self._basis: dict[str, CaseBasis] = {}
        self._model_parts: dict | None = None
        self.noise_std = noise_levels(self.nominal(UNDAMAGED_CASE), variability.noise)

    # --- the model and its cases ---------------------------------------------------------------------------------
    @single_blas_thread  # cached for every later call: the same bits whatever the caller's threads
    def _setup(self) -> dict:
        """The undamaged model's dense matrices, lowest modes and fixed loads (formed once)."""
        if self._model_parts is None:
            system = self.model.assemble()
            K, M = system.K.toarray(), system.M.toarray()
            n = K.shape[0]
            if self._n_basis is None:
                top = (1.25 * self.mode_cutoff * 2.0 * np.pi * self.freqs[-1]) ** 2
                below = scipy.linalg.eigh(K, M, eigvals_only=True, driver="gvx", check_finite=False,
                                          subset_by_value=[-np.inf, top])
                self._n_basis = max(12, int(below.size))
            modes = scipy.linalg.eigh(K, M, driver="gvx", check_finite=False,
                                      subset_by_index=[0, min(self._n_basis, n) - 1])[1]
            em = {}
            for eid in {*self.parts.boundary_elements, *self.parts.rest_elements,
                        *(e for ids in self.parts.factor_elements for e in ids)}:
                em[eid] = self.model.element_matrices(eid)
            if self.parts.boundary_elements:
                dofs = np.unique(np.concatenate([np.asarray(em[e].dofs) for e in self.parts.boundary_elements]))
            else:
                dofs = np.zeros(0, dtype=int)
            try:
                out_idx, in_idx = system.dofs.indices(self.outputs), system.dofs.indices(self.inputs)
            except Exception as error:  # an unknown DOF label: name it
                raise OptionError(f"outputs/inputs: {error}") from None
            if self.input_shapes:
                dofs = np.r_[dofs, np.asarray(in_idx)]
            loads = np.zeros((n, dofs.size))
            loads[dofs, np.arange(dofs.size)] = 1.0
            self._model_parts = {"K": K, "M": M, "modes": modes, "boundary_loads": loads, "elements": em,
                                 "out": out_idx, "in": in_idx, "shapes": {}}
        return self._model_parts

    @property
    def n_basis(self) -> int:
        """The undamaged model's modes in each case's basis."""
        self._setup()
        return int(self._n_basis)

    @property
    def n_damping(self) -> int:
        """Damping factors drawn per variant (the size of the undamaged case's basis)."""
        setup = self._setup()
        return (min(self.n_basis, setup["K"].shape[0]) + setup["boundary_loads"].shape[1]
                + sum(k for _, k in self.parts.shape_elements))

    def _deformations(self, part, count: int | None, eid: int | None = None) -> np.ndarray:
        """The stiffest deformations of an element part (cached by element id for intact parts)."""
        if eid is None:
            return stiffest_deformations(part.K, count)
        cache = self._setup()["shapes"]
        if (eid, count) not in cache:
            cache[(eid, count)] = stiffest_deformations(part.K, count)
        return cache[(eid, count)]

    @single_blas_thread
    def _case(self, case: Case) -> CaseBasis:
        """The case's reduced basis (:func:`~frfdd.variants.basis.case_basis`; the last few kept)."""
        if case.label in self._basis:
            return self._basis[case.label]
        setup = self._setup()
        K, M, intact = setup["K"].copy(), setup["M"].copy(), setup["elements"]
        current = dict(intact)
        changed = self.cases_model.case_elements(case)
        stiff_changed = []
        for eid, new in changed.items():
            old = intact.get(eid) or self.model.element_matrices(eid)
            ix = np.ix_(old.dofs, old.dofs)
            if new is None:
                K[ix] -= old.K
                M[ix] -= old.M
            else:
                K[ix] += new.K - old.K
                M[ix] += new.M - old.M
            if eid in current:
                current[eid] = new if new is not None and np.any(new.K != 0.0) else None
            if np.any(old.K != 0.0):
                stiff_changed.append((eid, old))
        K, M, n = 0.5 * (K + K.T), 0.5 * (M + M.T), K.shape[0]
        # static shapes: each varying element's stiffest deformations (as it is in this case), then every
        # deformation of the changed elements (as they were)
        deforming = [(current[eid], self._deformations(current[eid], count, eid if current[eid] is intact[eid] else None))
                     for eid, count in self.parts.shape_elements if current[eid] is not None]
        deforming += [(old, self._deformations(old, None, eid)) for eid, old in stiff_changed]
        loads = [setup["boundary_loads"]]
        for part, deformations in deforming:
            loads.append(np.zeros((n, deformations.shape[1])))
            loads[-1][np.asarray(part.dofs)] = deformations
        def live(ids):
            return [current[e] for e in ids if current[e] is not None]

        basis = case_basis(K, M, setup["modes"], np.hstack(loads), [live(ids) for ids in self.parts.factor_elements],
                           live(self.parts.rest_elements), live(self.parts.boundary_elements), setup["out"], setup["in"],
                           self.expansion)
        while len(self._basis) >= _CASES_KEPT:
            self._basis.pop(next(iter(self._basis)))
        self._basis[case.label] = basis
        return basis

    def basis(self, case: Case) -> CaseBasis:
        """The case's reduced basis (:class:`~frfdd.variants.basis.CaseBasis`): its modes' ``omega2`` and terms."""
        return self._case(case)

    # --- draws ---------------------------------------------------------------------------------------------------
    def draw(self, n: int, rng: np.random.Generator) -> VariantDraws:
        """``n`` nuisance draws (:class:`VariantDraws`), in a fixed order of the stream."""
        v, parts = self.variability, self.parts
        z = rng.standard_normal((n, parts.n_factors))
        scatter = [v.groups[g] for g in parts.factor_groups]
        std = np.array([s.std if s.distribution == "normal" else 0.0 for s in scatter])
        factors = np.maximum(1.0 + std * z, 0.05)
        uniform = [k for k, s in enumerate(scatter) if s.distribution == "log-uniform"]
        for k in uniform:  # the same normal draw, through its CDF
            low, high = np.log(scatter[k].low), np.log(scatter[k].high)
            factors[:, k] = np.exp(low + (high - low) * ndtr(z[:, k]))
        modulus = 1.0 + v.modulus_std * rng.standard_normal(n)
        low, high = np.log(v.boundary_range)
        boundary = np.exp(low + (high - low) * rng.random(n))
        damping = np.maximum(1.0 + v.damping_std * rng.standard_normal((n, self.n_damping)), 0.05)
        return VariantDraws(factors=factors, modulus=modulus, boundary=boundary, damping=damping)

    def nominal_draws(self, n: int = 1) -> VariantDraws:
        """Draws at the model's values (every factor 1)."""
        return VariantDraws(factors=np.ones((n, self.parts.n_factors)), modulus=np.ones(n), boundary=np.ones(n),
                            damping=np.ones((n, self.n_damping)))

    # --- responses -----------------------------------------------------------------------------------------------
    def _modes(self, case: Case, draws: VariantDraws, keep: int | None = None
               ) -> tuple[CaseBasis, np.ndarray, np.ndarray, np.ndarray, int]:
        """``(basis, ω² (n, nb), φ_out (n, n_out, nb), φ_in (n, n_in, nb), keep)``: one batched eigenproblem per
        block of variants; ``keep`` modes (default: below ``mode_cutoff`` × the top line in some variant of
        ``draws``) are damped."""
        c, n = self._case(case), draws.n
        nb = c.omega2.size
        columns = [draws["modulus"][:, None] * draws["factors"]]  # each term's factor: t f_g, then t and s
        if c.has_rest:
            columns.append(draws["modulus"][:, None])
        if c.has_boundary:
            columns.append(draws["boundary"][:, None])
        stiffness = c.stiffness.batch(np.concatenate(columns, axis=1))  # one product: its bits do not depend on blocks
        omega2, phi_out, phi_in = np.empty((n, nb)), np.empty((n, c.phi_out.shape[0], nb)), np.empty((n, c.phi_in.shape[0], nb))
        for rows in _blocks(n):
            values, rotation = np.linalg.eigh(stiffness[rows])  # batched, ascending
            np.maximum(values, 1e-300, out=omega2[rows])
            np.matmul(c.phi_out[None], rotation, out=phi_out[rows])
            np.matmul(c.phi_in[None], rotation, out=phi_in[rows])
        if keep is None:
            keep = int(np.searchsorted(omega2.min(axis=0), (self.mode_cutoff * 2.0 * np.pi * self.freqs[-1]) ** 2)) if n else 0
        return c, omega2, phi_out, phi_in, max(1, min(int(keep), nb))

    def _response(self, modes: tuple, rows: slice, draws: VariantDraws, out: np.ndarray) -> None:
        """FRFs of the variants ``rows`` of ``_modes`` into ``out`` ``(b, n_freq, n_out, n_in)``."""
        c, omega2, phi_out, phi_in, keep = modes[0], modes[1][rows], modes[2][rows], modes[3][rows], modes[4]
        omega, b, (n_out, n_in) = 2.0 * np.pi * self.freqs, omega2.shape[0], c.residual.shape
        if self.damping.ratios(keep).size < keep or draws["damping"].shape[1] < keep:
            raise OptionError(f"damping: {keep} modes are kept, {draws['damping'].shape[1]} damping factors drawn")
        zeta, w = self.damping.ratios(keep)[None, :] * draws["damping"][rows, :keep], omega2[:, :keep]
        # the one modal denominator, inverted in single precision (~1e-7 in log|H|, far below the scatter)
        denom = modal_inverse(omega, w, 2.0 * zeta * np.sqrt(w), dtype=np.complex64)
        pairs = (phi_out.transpose(0, 2, 1)[:, :keep, :, None]
                 * phi_in.transpose(0, 2, 1)[:, :keep, None, :]).reshape(b, keep, n_out * n_in)
        out[...] = np.matmul(denom, pairs.astype(np.float32)).reshape(b, omega.size, n_out, n_in)  # Σ φ_o φ_i / d_m
        high_out, high_in = phi_out[:, :, keep:], phi_in[:, :, keep:].transpose(0, 2, 1)
        m = draws["modulus"][rows, None, None]
        static = np.matmul(high_out / omega2[:, None, keep:], high_in)
        dynamic = np.matmul(high_out / omega2[:, None, keep:] ** 2, high_in)
        static, dynamic = static + c.residual[None] / m, dynamic + c.residual2[None] / m**2
        out += static[:, None] + (omega**2)[None, :, None, None] * dynamic[:, None]
        if c.residual3 is not None:
            second = np.matmul(high_out / omega2[:, None, keep:] ** 3, high_in) + c.residual3[None] / m**3
            out += (omega**4)[None, :, None, None] * second[:, None]
        if self.quantity == "accelerance":
            out *= -(omega**2)[None, :, None, None]
        elif self.quantity == "mobility":
            out *= (1j * omega)[None, :, None, None]

    def kept_modes(self, case: Case) -> int:
        """The modes of ``case``'s nominal basis below ``mode_cutoff`` × the top line: a count of damped
        modes that does not depend on the draws (:meth:`noise_free` ``keep``)."""
        top = (self.mode_cutoff * 2.0 * np.pi * self.freqs[-1]) ** 2
        return max(1, int(np.searchsorted(self.basis(case).omega2, top)))

    def noise_free(self, case: Case, draws: VariantDraws, keep: int | None = None) -> np.ndarray:
        """Noise-free FRFs ``(n, n_freq, n_out, n_in)`` of ``draws`` of ``case`` by the reduced basis.

        ``keep``: how many modes are summed with their damping (the rest by the series).  By
        default those below ``mode_cutoff`` × the top line in some variant of ``draws``, so that a
        variant's FRFs may depend on the others drawn with it near the cut-off; a fixed count
        (e.g. :meth:`kept_modes`) makes every variant's FRFs its own, as a fit needs.
        """
        modes = self._modes(case, draws, keep)
        out = np.empty((draws.n, self.freqs.size, *modes[0].residual.shape), dtype=complex)
        for rows in _blocks(draws.n):
            self._response(modes, rows, draws, out[rows])
        return out

    def nominal(self, case: Case) -> np.ndarray:
        """Noise-free FRFs ``(n_freq, n_out, n_in)`` of ``case`` at the model's values."""
        return self.noise_free(case, self.nominal_draws())[0]

    # --- the test ------------------------------------------------------------------------------------------------
    def _forces(self, rng: np.random.Generator, n: int, n_freq: int, n_in: int) -> np.ndarray:
        """The Bartlett factors ``L`` ``(n, n_freq, n_in, n_in)`` of ``S_FF = L Lᴴ`` (complex Wishart)."""
        L = np.zeros((n, n_freq, n_in, n_in), dtype=complex)
        for j in range(n_in):
            L[..., j, j] = np.sqrt(rng.gamma(self.variability.n_avg - j, 1.0, (n, n_freq)))
            for k in range(j):
                L[..., j, k] = (rng.standard_normal((n, n_freq)) + 1j * rng.standard_normal((n, n_freq))) / np.sqrt(2)
        return L

    def _h1(self, H: np.ndarray, L: np.ndarray, real: np.ndarray, imag: np.ndarray) -> np.ndarray:
        """The H1 estimates of one block (:func:`~frfdd.measure.h1_from_draws`, no coherence)."""
        A = (real + 1j * imag) * (1.0 / np.sqrt(2.0))
        return h1_from_draws(H, H1Draws(L, A, None), self.noise_std)[0]

    def measure(self, H: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The H1 estimates of noise-free FRFs ``H`` ``(n, n_freq, n_out, n_in)``, as the test draws them.

        ``S_FF = L Lᴴ`` complex Wishart (Bartlett) and the noise in the span of the forces
        ``A ~ CN(0, σ_c²)``: ``H1 = H + σ A L⁻¹`` (:func:`~frfdd.measure.h1_estimate_sampled`); drawn as
        ``L``, the real parts of ``A``, then its imaginary parts block by block.
        """
        L, real, out = self._forces(rng, *H.shape[:2], H.shape[-1]), rng.standard_normal(H.shape), np.empty(H.shape, complex)
        for rows in _blocks(H.shape[0]):
            out[rows] = self._h1(H[rows], L[rows], real[rows], rng.standard_normal(H[rows].shape))
        return out

    def _measured(self, case: Case, n: int, seed: int) -> Iterator[tuple[slice, np.ndarray]]:
        """``(rows, H1)`` block by block: ``measure(noise_free(case, draw(n)))`` without the whole arrays."""
        rng = case_stream(seed, case.label)
        draws = self.draw(n, rng)
        modes = self._modes(case, draws)
        shape = (n, self.freqs.size, *modes[0].residual.shape)
        L, real = self._forces(rng, n, self.freqs.size, shape[-1]), rng.standard_normal(shape)
        block = np.empty((min(_BLOCK, n), *shape[1:]), dtype=complex)
        for rows in _blocks(n):
            self._response(modes, rows, draws, H := block[:rows.stop - rows.start])
            yield rows, self._h1(H, L[rows], real[rows], rng.standard_normal(H.shape))

    def variants(self, case: Case, n: int, seed: int) -> np.ndarray:
        """``n`` measured variants ``(n, n_freq, n_out, n_in)`` of ``case`` (seeded by its label)."""
        out = np.empty((int(n), self.freqs.size, len(self.outputs), len(self.inputs)), dtype=complex)
        for rows, measured in self._measured(case, int(n), seed):
            out[rows] = measured
        return out

    def variant_features(self, case: Case, n: int, seed: int, pairs: list[list[tuple[int, int]]],
                         out: list[np.ndarray]) -> None:
        """``log_magnitude_features(variants(case, n, seed), pairs[k])`` written into ``out[k]``, block by block."""
        for rows, measured in self._measured(case, int(n), seed):
            for p, target in zip(pairs, out):
                target[rows] = log_magnitude_features(measured, p, dtype=target.dtype)
