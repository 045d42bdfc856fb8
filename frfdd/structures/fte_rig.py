"""The virtual FTE test rig: the as-built truss with model-form error, variability and noise.

Implements ``shared/specs/fte-study.md`` §1.  The as-built structure is the truss of
:mod:`frfdd.structures.fte` with the truth parameters, plus what the analyst's model
cannot represent: a flexible base with base plates, a fixed scatter of the diagonals'
Young's moduli, and a re-assembly scatter drawn once per damage configuration.  Each
measured set adds temperature variability of all moduli and damping variability, and is
estimated by multi-input H1 from random excitation with sensor noise (drawn from the
spectral matrices' exact distribution, :func:`~frfdd.measure.estimation.h1_estimate_sampled`;
the sets of a configuration share one batched eigenproblem and real-arithmetic modal sums).
Every draw comes from a recorded seed.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache

import numpy as np
import scipy.linalg
from scipy import sparse

from frfdd.dofs import DofIndex
from frfdd.dynamics import FRF, ModalDamping, frf, modes
from frfdd.dynamics.response import TWO_PI, modal_inverse_parts
from frfdd.errors import OptionError
from frfdd.measure import MeasuredFRF, noise_levels
from frfdd.measure.estimation import h1_draws, h1_from_draws
from frfdd.parallel import single_blas_thread
from frfdd.settings_checks import (
    SettingCheck,
    SettingRelation,
    check_settings,
    instance_of,
    integer_at_least,
    is_sequence,
    number_in,
    ratios,
)
from frfdd.structures import fte
from frfdd.structures.fte_rig_matrices import _Template, _template
from frfdd.system import System

__all__ = ["RigSettings", "VirtualRig", "AS_BUILT_DAMPING", "member_scatter", "damage_labels"]

#: Modal damping of the as-built structure by mode order (ratios); 1 % beyond.
AS_BUILT_DAMPING = (0.012, 0.010, 0.008, 0.009, 0.011, 0.007, 0.010, 0.008, 0.012, 0.009, 0.010)


def member_scatter(seed: int = 2002, std: float = 0.03) -> dict[str, float]:
    """Diagonal name → Young's modulus factor ``1 + std·z``, z drawn in the order D1F0 … D8F3."""
    z = np.random.default_rng(seed).standard_normal(32)
    return {name: 1.0 + std * zi for name, zi in zip(fte.diagonal_names(), z)}


# --- validation of settings dataclasses -------------------------------------------------------
# Shared by every study's settings (RigSettings here, UpdateStudySettings, DetectionSettings,
# FteStudySettings, Z24StudySettings): each class holds one table ``field -> SettingCheck`` and
# calls :func:`check_settings` from ``__post_init__``, so a bad value is refused at construction
# (including ``dataclasses.replace`` and ``with_values``), before any work.


@lru_cache(maxsize=1)
def _damage_labels() -> frozenset[str]:
    return frozenset(state.label for state in fte.damage_states())


_LABELS_IN_WORDS = "configuration labels of frfdd.structures.fte.damage_states() (e.g. 'D2F1', 'D5F3-50', 'D7F0+D7F2')"


def damage_labels(*, single: bool = False) -> SettingCheck:
    """Labels of the truss's 113 configurations: a sequence of them (a tuple), or one if ``single``."""
    if single:
        return SettingCheck(_LABELS_IN_WORDS.replace("configuration labels", "a configuration label", 1),
                            lambda v: isinstance(v, str) and v in _damage_labels())
    return SettingCheck(_LABELS_IN_WORDS,
                        lambda v: is_sequence(v) and all(isinstance(x, str) and x in _damage_labels() for x in v),
                        tuple)


#: The rules of :class:`RigSettings` (one per field).
_RIG_CHECKS: dict[str, SettingCheck] = {
    "as_built": instance_of(fte.Parameters),
    "base": instance_of(fte.FlexibleBase, none_ok=True),
    "scatter_seed": integer_at_least(0),
    "scatter_std": number_in(0.0),
    "reassembly_seed": integer_at_least(0),
    "reassembly_std": number_in(0.0),
    "damping": ratios(0.0, 1.0),
    "damping_beyond": number_in(0.0, 1.0, upper_open=True),
    "temperature_std": number_in(0.0),
    "damping_std": number_in(0.0),
    "noise": number_in(0.0),
    "n_avg": integer_at_least(len(fte.INPUTS)),  # multi-input H1 needs a block per input at least
    "n_lines": integer_at_least(2),
    "fmin": number_in(0.0, lower_open=True),
    "fmax": number_in(0.0, lower_open=True),
}
_RIG_RELATIONS = (SettingRelation(("fmin", "fmax"), "fmin < fmax", lambda s: s.fmin < s.fmax),)


@dataclass(frozen=True)
class RigSettings:
    """Settings of the virtual test (defaults from the spec; SI units, ratios as fractions).

    Attributes
    ----------
    as_built
        Truth parameters.
    base
        Flexible base (``None``: clamped, no base model-form error).
    scatter_seed, scatter_std
        Fixed per-diagonal modulus scatter ``1 + std·z``.
    reassembly_seed, reassembly_std
        Per-configuration re-assembly scatter of each diagonal's modulus.
    damping, damping_beyond
        Modal damping ratios by mode order, and beyond the list.
    temperature_std
        Per-set std of the common modulus factor δ (all moduli × (1 + δ)).
    damping_std
        Per-set relative std of each damping ratio.
    noise
        Sensor noise ratio ε (noise std = ε · RMS over lines of the undamaged response).
    n_avg
        Blocks per H1 estimate.
    n_lines, fmin, fmax
        Spectral lines, Hz.

    Raises
    ------
    ModelError
        At construction (also by :meth:`with_values` and ``dataclasses.replace``), for a value
        out of its range: the message names it as ``rig.<name>``, with the value and the range.
    """

    as_built: fte.Parameters = fte.AS_BUILT
    base: fte.FlexibleBase | None = field(default_factory=fte.FlexibleBase)
    scatter_seed: int = 2002
    scatter_std: float = 0.03
    reassembly_seed: int = 2003
    reassembly_std: float = 0.10
    damping: tuple[float, ...] = AS_BUILT_DAMPING
    damping_beyond: float = 0.01
    temperature_std: float = 0.002
    damping_std: float = 0.10
    noise: float = 0.01
    n_avg: int = 20
    n_lines: int = 400
    fmin: float = 2.0
    fmax: float = 56.0

    def __post_init__(self) -> None:
        check_settings(self, "rig", _RIG_CHECKS, _RIG_RELATIONS)

    def with_values(self, **values) -> "RigSettings":
        """A copy with some settings replaced (validated like a new instance)."""
        return replace(self, **values)

    def as_dict(self) -> dict:
        out = asdict(self)
        out["as_built"] = self.as_built.as_dict()
        return out


@dataclass(frozen=True, eq=False)
class _Configuration:
    """A configuration of one draw: dense elastic stiffness (N/m) with its diagonals' factors, and the template."""

    label: str
    elastic: np.ndarray
    template: "_Template"
    reassembly: dict[str, float]


@lru_cache(maxsize=1)
def _sensor_labels() -> tuple[DofIndex, DofIndex]:
    """The truss's output and input DOF labels, parsed once."""
    return DofIndex(fte.OUTPUTS), DofIndex(fte.INPUTS)


#: Modes up to this one (by order) enter each line exactly; higher ones by their static and first
#: dynamic terms (the truss's 61st mode is at 2.8 × the top line: their next term is < 1.5 % of theirs).
_EXACT_MODES = 60

#: Damping factors each set draws, of its lowest modes (its stream: the same draws whatever ``n_basis``
#: up to this; factors beyond ``n_basis`` are drawn and not used, as higher modes keep their nominal
#: damping, whose scatter moves the band's FRFs by less than 1e-6).
_DAMPING_DRAWS = 60


def _check_count(n_sets, damage: fte.Damage) -> int:
    if isinstance(n_sets, bool) or not isinstance(n_sets, (int, np.integer)) or n_sets < 1:
        raise OptionError(f"n_sets = {n_sets!r}: must be an integer >= 1 (measured sets of {damage.label})")
    return int(n_sets)


def _label_key(label: str) -> int:
    return zlib.crc32(label.encode())


class VirtualRig:
    """The as-built truss on the test rig.

    Parameters
    ----------
    settings
        :class:`RigSettings`.
    n_basis
        The configuration's lowest modes in each set's own eigenproblem (temperature moves and
        mixes them, each with its drawn damping); every higher mode enters by a per-line sum
        with its nominal damping and its first-order temperature shift; see ``_reduced``.

    Examples
    --------
    >>> rig = VirtualRig(RigSettings(n_lines=50))
    >>> sets = rig.measure(fte.UNDAMAGED, n_sets=1, seed=7)
    >>> sets[0].frf.shape
    (50, 8, 2)
    """

    @single_blas_thread  # the rig's draws must not depend on the caller's thread count
    def __init__(self, settings: RigSettings | None = None, n_basis: int = 24):
        if isinstance(n_basis, bool) or not isinstance(n_basis, (int, np.integer)) or n_basis < 1:
            raise OptionError(f"n_basis = {n_basis!r}: must be an integer >= 1 (modes in each set's eigenproblem; "
                              "more than the structure has means all of them)")
        self.settings = settings or RigSettings()
        self.n_basis = int(n_basis)
        self.lines = fte.frequency_lines(self.settings.n_lines, self.settings.fmin, self.settings.fmax)
        self.scatter = member_scatter(self.settings.scatter_seed, self.settings.scatter_std)
        self._configurations: dict[str, _Configuration] = {}
        nominal = self.true_system(fte.UNDAMAGED, reassembly=False)
        reference = self._frf(nominal, modes(nominal), self.damping_model())
        self.noise_std = noise_levels(reference.data, self.settings.noise)

    def damping_model(self, factors: np.ndarray | None = None) -> ModalDamping:
        """Modal damping of the as-built structure, optionally with per-mode factors."""
        zeta = np.array(self.settings.damping, dtype=float)
        beyond = self.settings.damping_beyond
        if factors is None:
            return ModalDamping(zeta, default=beyond)
        n = factors.size
        full = np.concatenate([zeta, np.full(max(n - zeta.size, 0), beyond)])[:n]
        return ModalDamping(full * factors, default=beyond)

    def reassembly_factors(self, damage: fte.Damage) -> dict[str, float]:
        """Diagonal → re-assembly modulus factor of a configuration (seeded by its label)."""
        rng = np.random.default_rng([self.settings.reassembly_seed, _label_key(damage.label)])
        z = rng.standard_normal(32)
        return {name: 1.0 + self.settings.reassembly_std * zi for name, zi in zip(fte.diagonal_names(), z)}

    def _configuration(self, damage: fte.Damage, reassembly: bool = True) -> _Configuration:
        key = f"{damage.label}|{reassembly}"
        if key not in self._configurations:
            extra = self.reassembly_factors(damage) if reassembly else {n: 1.0 for n in self.scatter}
            template = _template(self.settings.as_built, self.settings.base, damage)
            elastic = template.stiffness({name: self.scatter[name] * extra[name] for name in self.scatter})
            self._configurations[key] = _Configuration(damage.label, elastic, template, extra)
        return self._configurations[key]

    def forget(self, damage: fte.Damage) -> None:
        """Drop the cached matrices and modes of a configuration (a study visits each once per rig)."""
        for key in (f"{damage.label}|True", f"{damage.label}|False", f"reduced|{damage.label}"):
            self._configurations.pop(key, None)

    def true_system(self, damage: fte.Damage, modulus_factor: float = 1.0, reassembly: bool = True) -> System:
        """The as-built system of a configuration with all moduli × ``modulus_factor``."""
        c = self._configuration(damage, reassembly)
        stiffness = sparse.csr_matrix(modulus_factor * c.elastic + c.template.springs)
        return System(M=sparse.csr_matrix(c.template.mass), K=stiffness, dofs=c.template.dofs,
                      name=f"as-built truss ({damage.label})")

    def _frf(self, system: System, system_modes, damping: ModalDamping) -> FRF:
        return frf(system, self.lines, fte.INPUTS, fte.OUTPUTS, damping=damping, quantity="accelerance",
                   modes=system_modes)

    def _reduced(self, damage: fte.Damage) -> dict:
        """Per-configuration data for fast sets: the lowest modes and what temperature does to them.

        With ``K(δ) = (1 + δ) K_E + K_s`` (elastic members scale, base springs do not), the
        stiffness in the basis of the configuration's lowest ``n_basis`` modes is
        ``(1 + δ) Λ − δ Φᵀ K_s Φ`` (mass stays the identity): a small dense eigenproblem per set.
        Every higher mode ``t`` up to the 60th enters by its exact per-line term
        ``φ_o φ_i / (λ_t − ω² + iω c_t)`` (nominal damping) with its first-order shift
        ``∂λ_t/∂δ = φ_tᵀ K_E φ_t = λ_t − φ_tᵀ K_s φ_t``, the modes beyond by the static and first
        dynamic terms ``1/λ_t + ω²/λ_t²`` of the same: ``R(δ) = R₀ − δ R₁``, both
        ``(n_freq, n_out·n_in)`` and formed once here.  Neglected: the coupling the temperature
        makes between the groups and O(δ²).  Measured against the exact solve: FRFs within 2.0e-5 to
        4.2e-5 of the largest (``tests/test_measure.py``; every mode exact per line: 1.0e-5 to
        2.8e-5, at 1.3× the set-up); a 60-mode eigenproblem per set with a two-term residual was
        within 2.1e-5 to 3.5e-5, at 1.5× the cost per set.
        """
        key = f"reduced|{damage.label}"
        if key not in self._configurations:
            c = self._configuration(damage)
            # all modes of the (small, dense) configuration: M-orthonormal shapes, ω² ascending; a
            # basis of a repeated eigenvalue may be any, as the FRFs below sum over it
            t = c.template
            omega2, shapes = scipy.linalg.eigh(c.elastic + t.springs, t.mass, driver="gvd", check_finite=False)
            n_basis = min(self.n_basis, omega2.size)
            phi = shapes[:, :n_basis]
            base = np.flatnonzero(t.springs.any(axis=1))  # the springs act at the base DOFs only
            k_s = t.springs[np.ix_(base, base)]
            springs = phi[base].T @ (k_s @ phi[base])
            out_idx, in_idx = t.dofs.indices(list(fte.OUTPUTS)), t.dofs.indices(list(fte.INPUTS))
            rest, high = shapes[:, n_basis:], omega2[n_basis:]
            shift = high - np.einsum("ij,ij->j", rest[base], k_s @ rest[base])  # ∂λ_t/∂δ
            pairs = (rest[out_idx][:, None, :] * rest[in_idx][None, :, :]).reshape(len(out_idx) * len(in_idx), -1).T
            omega, n_freq = TWO_PI * self.lines, self.lines.size
            near = slice(0, max(_EXACT_MODES - n_basis, 0))  # per line, exactly
            viscous = 2.0 * self.damping_model().ratios(omega2.size)[n_basis:][near] * np.sqrt(np.maximum(high[near], 0.0))
            x, y = modal_inverse_parts(omega, high[near], viscous)  # 1/(λ_t − ω² + iω c_t) = x + iy, (n_freq, n_near)
            # R₀ = Σ φφ (x + iy), R₁ = Σ φφ ∂λ_t/∂δ (x + iy)²: one real product
            shift_near = shift[near]
            sums = np.concatenate([x, y, (x * x - y * y) * shift_near, 2.0 * x * y * shift_near]) @ pairs[near]
            # the far modes: 1/(λ − ω²) ≈ 1/λ + ω²/λ², and ∂/∂λ of it, undamped
            far, w2 = slice(near.stop, None), (omega**2)[:, None]
            lam, shift_far = high[far], shift[far]
            static = np.stack([1.0 / lam, 1.0 / lam**2, shift_far / lam**2, 2.0 * shift_far / lam**3]) @ pairs[far]
            self._configurations[key] = {"omega2": omega2[:n_basis], "springs": springs,
                                         "phi_out": phi[out_idx], "phi_in": phi[in_idx],
                                         "higher": (sums[:n_freq] + static[0] + w2 * static[1])
                                         + 1j * sums[n_freq:2 * n_freq],
                                         "higher_shift": (sums[2 * n_freq:3 * n_freq] + static[2] + w2 * static[3])
                                         + 1j * sums[3 * n_freq:]}
        return self._configurations[key]

    @single_blas_thread  # its eigenproblems and products are the same for any thread count
    def measure(self, damage: fte.Damage, n_sets: int = 1, seed: int = 0, *,
                return_truth: bool = False) -> list[MeasuredFRF]:
        """Measured sets of one configuration.

        Parameters
        ----------
        damage
            The configuration.
        n_sets
            How many independent sets.
        seed
            Base seed; set ``s`` draws from ``default_rng([seed, crc32(label), s])`` (recorded).
        return_truth
            Also keep each set's exact true system, modes, damping and noise-free FRFs in ``meta``
            (for tests; the exact path is slower).

        Returns
        -------
        list of MeasuredFRF
            Accelerances ``(n_lines, 8, 2)`` with coherence; ``meta`` records seeds and draws.
        """
        n_sets, s = _check_count(n_sets, damage), self.settings
        labels = _sensor_labels()
        out = []
        for index, set_seed, delta, factors, accelerance, H1, coherence in self._sets(damage, n_sets, seed, True):
            meta = {"configuration": damage.label, "category": damage.category, "seed": set_seed,
                    "temperature_delta": float(delta), "noise": s.noise, "n_avg": s.n_avg,
                    "reassembly_seed": s.reassembly_seed, "scatter_seed": s.scatter_seed}
            if return_truth:
                system = self.true_system(damage, 1.0 + delta)
                set_modes = modes(system)
                damping = self.damping_model(factors)
                meta.update(system=system, modes=set_modes, damping=damping,
                            truth=self._frf(system, set_modes, damping), fast_truth=accelerance)
            out.append(MeasuredFRF(FRF(self.lines, H1, *labels, "accelerance"), coherence,
                                   s.n_avg, meta))
        return out

    @single_blas_thread
    def measure_data(self, damage: fte.Damage, n_sets: int = 1, seed: int = 0) -> np.ndarray:
        """The H1 estimates alone, ``(n_sets, n_lines, 8, 2)``: the FRFs of :meth:`measure` bit for bit.

        For bulk test sets (a study's features need nothing else): no coherence, so its noise
        powers are not drawn (they are each set's last draws: the others stay as they are), and
        no objects.  About 30 % faster per set than :meth:`measure`.
        """
        n_sets = _check_count(n_sets, damage)
        out = np.empty((n_sets, self.lines.size, len(fte.OUTPUTS), len(fte.INPUTS)), dtype=complex)
        for index, _, _, _, _, H1, _ in self._sets(damage, n_sets, seed, False):
            out[index] = H1
        return out

    def _sets(self, damage: fte.Damage, n_sets: int, seed: int, coherence: bool):
        """Each set's ``(index, seed, δ, damping factors, noise-free accelerance, H1, coherence or None)``."""
        s = self.settings
        reduced = self._reduced(damage)
        omega = TWO_PI * self.lines
        n_freq, n_out, n_in = omega.size, len(fte.OUTPUTS), len(fte.INPUTS)
        n_basis = reduced["omega2"].size
        n_factors = max(n_basis, _DAMPING_DRAWS)
        # every set's draws from its own stream, in the order a set alone takes them
        seeds, deltas, damping_factors, draws = [], np.empty(n_sets), np.empty((n_sets, n_factors)), []
        for index in range(n_sets):
            seeds.append([int(seed), _label_key(damage.label), index])
            rng = np.random.default_rng(seeds[-1])
            deltas[index] = s.temperature_std * rng.standard_normal()
            damping_factors[index] = 1.0 + s.damping_std * rng.standard_normal(n_factors)
            draws.append(h1_draws(rng, n_freq, n_out, n_in, s.n_avg, coherence=coherence))
        # temperature: (1 + δ) Λ − δ ΦᵀK_sΦ in the basis; one batched eigh (each matrix solved alone)
        stiffness = ((1.0 + deltas)[:, None, None] * np.diag(reduced["omega2"])[None]
                     - deltas[:, None, None] * reduced["springs"][None])
        omega2, rotation = np.linalg.eigh(0.5 * (stiffness + stiffness.transpose(0, 2, 1)))
        full = self.damping_model(np.ones(n_basis)).ratios(n_basis)
        zeta = full[None, :] * damping_factors[:, :n_basis]
        wr = np.sqrt(np.maximum(omega2, 0.0))
        viscous = 2.0 * zeta * wr  # c_r = 2 ζ_r ω_r per set and mode
        for index in range(n_sets):
            delta = deltas[index]
            phi_out, phi_in = reduced["phi_out"] @ rotation[index], reduced["phi_in"] @ rotation[index]
            pairs = (phi_out[:, None, :] * phi_in[None, :, :]).reshape(-1, n_basis)  # φ_o φ_i per mode
            # one set at a time: its (2, n_freq, n_basis) parts stay in the cache (elementwise: the same bits)
            parts = modal_inverse_parts(omega, omega2[index], viscous[index]).reshape(2 * n_freq, n_basis) @ pairs.T
            receptance = parts[:n_freq] + 1j * parts[n_freq:]
            receptance += reduced["higher"] - delta * reduced["higher_shift"]  # the higher modes, R₀ − δ R₁
            accelerance = -(omega**2)[:, None, None] * receptance.reshape(n_freq, n_out, n_in)
            H1, set_coherence = h1_from_draws(accelerance, draws[index], self.noise_std)
            yield index, seeds[index], delta, damping_factors[index], accelerance, H1, set_coherence
