"""The penalty method with eigenvalue and antiresonance sensitivities (truss paper, eqs 1–9).

In normalised parameters ``x = θ/θ₀`` and relative residuals ``δz = (λ_e − λ_m)/λ_e`` (λ = ω²,
natural or antiresonant), each step is

    δx = (Sᵀ W_εε S + W_θθ)⁻¹ (Sᵀ W_εε δz − W_θθ (x − x₀))

(the paper's eq 3 with its ``W_θθ`` slip corrected, after Friswell & Mottershead), with
``W_εε = diag(1/σ_λ²)``, ``σ_λ = 2 σ_f`` relative, and ``W_θθ = s · diag(1/σ_θ²)`` from the
parameters' relative standard deviations and a scale factor ``s``.  It stops when
``‖δx‖`` falls below the tolerance.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from frfdd.dynamics.antiresonance import antiresonance_modes, coupling_labels, modal_antiresonance_modes
from frfdd.dynamics.modes import DENSE_LIMIT, normal_modes
from frfdd.dynamics.response import TWO_PI
from frfdd.sensitivity import antiresonance_sensitivities, close_eigenvalue_groups, eigenvalue_sensitivities
from frfdd.system import System
from frfdd.updating.pairing import Pair, pair_antiresonance_targets, pair_frequency_targets, track_pairs
from frfdd.updating.parameters import Parameter, UpdateError, matrix_derivatives
from frfdd.updating.targets import AntiresonanceTarget, FrequencyTarget

__all__ = ["penalty_update", "UpdateResult", "CloseEigenvalueWarning"]



class CloseEigenvalueWarning(UserWarning):
    """Paired model eigenvalues are repeated or close: their derivatives are not defined."""


@dataclass
class UpdateResult:
    """What an update did.

    Attributes
    ----------
    parameters
        The parameter definitions.
    values
        Final values, name → value (parameter units).
    history
        One dict per iteration: ``values``, ``cost``, ``residual_norm``, ``step_norm``, ``n_paired``.
    converged
        Whether the normalised step norm fell below the tolerance.
    iterations
        Iterations (model evaluations with a step computed).
    cost
        Final penalty ``δzᵀ W_εε δz + (x − x₀)ᵀ W_θθ (x − x₀)``.
    wall_time
        Seconds.
    covariance
        Posterior covariance ``(Sᵀ W_εε S + W_θθ)⁻¹`` in parameter units (n × n).
    pairs
        Final paired targets (:class:`~frfdd.updating.pairing.Pair`).
    unpaired
        Targets that found no model partner at the final iterate, as text.
    system
        The final model's system.
    """

    parameters: list[Parameter]
    values: dict[str, float]
    history: list[dict]
    converged: bool
    iterations: int
    cost: float
    wall_time: float
    covariance: np.ndarray
    pairs: list[Pair]
    unpaired: list[str]
    system: System
    warnings: list[str] = field(default_factory=list)

    @property
    def std(self) -> dict[str, float]:
        """Posterior standard deviations, parameter units."""
        return {p.name: float(np.sqrt(self.covariance[i, i])) for i, p in enumerate(self.parameters)}

    def at_bounds(self, rtol: float = 1e-9) -> dict[str, str]:
        """Parameters whose final value lies on a bound (within ``rtol``): name → ``"lower"``/``"upper"``.

        A value at a bound is set by the bound, not by the data: its posterior std means little.
        """
        out = {}
        for p in self.parameters:
            value = self.values[p.name]
            for side, bound in (("lower", p.lower), ("upper", p.upper)):
                if np.isfinite(bound) and abs(value - bound) <= rtol * max(abs(bound), abs(p.initial)):
                    out[p.name] = side
        return out

    def bound_note(self) -> str:
        """One sentence naming the parameters that end at a bound (or saying none does)."""
        ends = self.at_bounds()
        if not ends:
            return "no parameter ends at a bound"
        by_name = {p.name: p for p in self.parameters}
        return "at a bound (set by the bound, not by the data): " + ", ".join(
            f"{name} = {self.values[name]:.4g}{' ' + by_name[name].unit if by_name[name].unit else ''} ({side})"
            for name, side in ends.items())

    def parameter_table(self) -> list[dict]:
        """Name, unit, initial, final, change (%), posterior std, and the bound it ends at (if any)."""
        std = self.std
        ends = self.at_bounds()
        return [{"parameter": p.name, "unit": p.unit, "initial": p.initial, "final": self.values[p.name],
                 "change_pct": 100.0 * (self.values[p.name] / p.initial - 1.0), "posterior_std": std[p.name],
                 "at_bound": ends.get(p.name, "")}
                for p in self.parameters]

    def pair_table(self) -> list[dict]:
        """One row per paired target: kind, FRF, target and model Hz, error %, rule, MAC."""
        return [{"kind": p.kind, "frf": "" if p.frf is None else f"H({p.frf[0]}, {p.frf[1]})",
                 "target_hz": p.target_hz, "model_hz": p.model_hz, "error_pct": p.error_pct, "rule": p.rule,
                 "mac": "" if p.mac is None else p.mac} for p in self.pairs]

    def summary(self) -> str:
        """One line: converged or not, iterations, cost, pairs, time."""
        state = "converged" if self.converged else "NOT converged"
        ends = self.at_bounds()
        bound = f", at a bound: {', '.join(ends)}" if ends else ""
        return (f"{state} in {self.iterations} iterations, cost {self.cost:.4g}, {len(self.pairs)} targets paired, "
                f"{len(self.unpaired)} unpaired{bound}, {self.wall_time:.2f} s")


@dataclass
class _State:
    system: System
    pairs: list[Pair]
    unpaired: list[str]
    residual: np.ndarray
    sigma: np.ndarray
    S: np.ndarray
    notes: list[str]
    vectors: dict


def _merge(tracked: dict[int, tuple[int, float]], rule_pairs: list[Pair], kind: str, freqs: np.ndarray,
           target_freqs: dict[int, float], frf=None) -> tuple[list[Pair], set[int]]:
    """Tracked pairs first; rule pairs for the targets that could not be tracked, if their partner is free."""
    pairs = [Pair(kind, t, m, target_freqs[t], float(freqs[m]), "track", value, frf) for t, (m, value) in tracked.items()]
    taken = {m for m, _ in tracked.values()}
    for pair in rule_pairs:
        if pair.target not in tracked and pair.model not in taken:
            pairs.append(pair)
            taken.add(pair.model)
    paired = {p.target for p in pairs}
    return sorted(pairs, key=lambda p: p.target), paired


def _evaluate(model, values, parameters, freq_targets, zero_targets, options, previous) -> _State:
    system = model(dict(values))
    if not isinstance(system, System):
        raise UpdateError(f"the parametric model returned {type(system).__name__}, not a frfdd.System")
    top = max([t.freq for t in freq_targets] + [t.freq for t in zero_targets] + [1.0])
    if system.n_dof <= DENSE_LIMIT:
        modes = normal_modes(system, method="dense")
    else:
        modes = normal_modes(system, n=min(system.n_dof - 1, len(freq_targets) + 12))
    elastic = modes.elastic()
    tracking = previous is not None and options["track"]
    nat_pairs, _ = pair_frequency_targets(freq_targets, modes, rel_tol=options["pair_tol"],
                                          mac_threshold=options["mac_threshold"])
    if tracking:
        nat_freqs = {t: target.freq for t, target in enumerate(freq_targets)}
        tracked = track_pairs(previous["natural"], elastic.shapes, elastic.freqs, nat_freqs,
                              rel_tol=options["pair_tol"], threshold=options["track_threshold"])
        nat_pairs, _ = _merge(tracked, nat_pairs, "natural", elastic.freqs, nat_freqs)
    nat_unpaired = sorted(set(range(len(freq_targets))) - {p.target for p in nat_pairs})
    zero_modes = {}
    complete = modes.n_modes == system.n_dof
    keys = sorted({t.frf for t in zero_targets})
    labels = coupling_labels(system) if keys and complete and options["antiresonance_method"] == "modal" else None
    for key in keys:  # one set of modes (and of coupling labels) for all FRFs of the iteration
        fmax = top * (1.0 + options["pair_tol"]) * 1.5
        if labels is not None:
            zero_modes[key] = modal_antiresonance_modes(system, modes, key[0], key[1], 0.0, fmax, labels=labels)
        else:
            zero_modes[key] = antiresonance_modes(system, key[0], key[1], 0.0, fmax,
                                                  poles=modes.omega2 if complete else None)
    zero_pairs, _ = pair_antiresonance_targets(
        zero_targets, {k: v.zeros.freqs for k, v in zero_modes.items()}, rel_tol=options["pair_tol"],
        rule=options["antiresonance_pairing"])
    if tracking:
        merged = []
        zero_freqs = {t: target.freq for t, target in enumerate(zero_targets)}
        for key, zm in zero_modes.items():
            prev = {t: v for t, v in previous["zero"].items() if zero_targets[t].frf == key}
            tracked = track_pairs(prev, zm.right, zm.zeros.freqs, zero_freqs, rel_tol=options["pair_tol"],
                                  threshold=options["track_threshold"])
            rule = [p for p in zero_pairs if p.frf == key]
            merged += _merge(tracked, rule, "antiresonance", zm.zeros.freqs, zero_freqs, key)[0]
        zero_pairs = sorted(merged, key=lambda p: p.target)
    zero_unpaired = sorted(set(range(len(zero_targets))) - {p.target for p in zero_pairs})
    names = [p.name for p in parameters]
    derivatives = matrix_derivatives(model, values, names, scheme=options["scheme"], rel_step=options["rel_step"])
    theta0 = np.array([p.initial for p in parameters])
    rows, residual, sigma = [], [], []
    zero_pairs_ordered: list[Pair] = []
    notes: list[str] = []
    if nat_pairs:
        idx = [p.model for p in nat_pairs]
        selected = elastic.select(idx)
        sens = eigenvalue_sensitivities(selected, derivatives)
        for k, pair in enumerate(nat_pairs):
            lam_e = (TWO_PI * pair.target_hz) ** 2
            rows.append(sens[k] * theta0 / lam_e)
            residual.append((lam_e - selected.omega2[k]) / lam_e)
            sigma.append(2.0 * freq_targets[pair.target].std)
        for group in close_eigenvalue_groups(elastic.omega2, options["close_rtol"]):
            if set(group) & set(idx):
                notes.append("close eigenvalues at " + ", ".join(f"{elastic.freqs[g]:.4f}" for g in group)
                             + " Hz: their sensitivities are not defined")
    for key in sorted({p.frf for p in zero_pairs}):
        these = [p for p in zero_pairs if p.frf == key]
        zm = zero_modes[key]
        idx = [p.model for p in these]
        subset = type(zm)(zeros=zm.zeros, omega2=zm.omega2[idx], right=zm.right[:, idx], left=zm.left[:, idx],
                          rows=zm.rows, cols=zm.cols)
        sens = antiresonance_sensitivities(system, subset, derivatives)
        for k, pair in enumerate(these):
            lam_e = (TWO_PI * pair.target_hz) ** 2
            rows.append(sens[k] * theta0 / lam_e)
            residual.append((lam_e - subset.omega2[k]) / lam_e)
            sigma.append(2.0 * zero_targets[pair.target].std)
        zero_pairs_ordered.extend(these)
    if not rows:
        raise UpdateError("no target could be paired with the model; check frequencies, units and tolerances")
    unpaired = [f"natural {freq_targets[t].freq:.4f} Hz" for t in nat_unpaired]
    unpaired += [f"antiresonance {zero_targets[t].freq:.4f} Hz of H({zero_targets[t].output}, {zero_targets[t].input})"
                 for t in zero_unpaired]
    vectors = {"natural": {p.target: elastic.shapes[:, p.model] for p in nat_pairs},
               "zero": {p.target: zero_modes[p.frf].right[:, p.model] for p in zero_pairs}}
    return _State(system, nat_pairs + zero_pairs_ordered, unpaired, np.array(residual), np.array(sigma),
                  np.vstack(rows), notes, vectors)


def _bounded_step(normal: np.ndarray, gradient: np.ndarray, theta: np.ndarray, theta0: np.ndarray,
                  lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """The penalty step with parameters held at a bound they would cross (an active set).

    Parameters at a bound whose unconstrained step points outward are fixed and the step is
    solved for the rest, repeatedly; the norm of this projected step is what converges.
    """
    free = np.ones(theta.size, dtype=bool)
    step = np.zeros(theta.size)
    # direction in θ of a step in x = θ/θ₀ follows the sign of θ₀
    at_lower = theta <= lower * (1 + 1e-12) + 1e-300
    at_upper = theta >= upper * (1 - 1e-12) - 1e-300
    for _ in range(theta.size + 1):
        step[:] = 0.0
        step[free] = np.linalg.solve(normal[np.ix_(free, free)], gradient[free])
        move = step * np.sign(theta0)
        outward = free & ((at_lower & (move < 0)) | (at_upper & (move > 0)))
        if not outward.any():
            break
        free &= ~outward
        if not free.any():
            step[:] = 0.0
            break
    return step, [int(i) for i in np.flatnonzero(~free)]


def penalty_update(model: Callable[[Mapping[str, float]], System], parameters: Sequence[Parameter],
                   frequency_targets: Sequence[FrequencyTarget] = (),
                   antiresonance_targets: Sequence[AntiresonanceTarget] = (), *,
                   parameter_weight_scale: float = 1.0, tol: float = 1e-3, max_iter: int = 30,
                   scheme: str = "central", rel_step: float = 1e-4, pair_tol: float = 0.15,
                   mac_threshold: float = 0.8, antiresonance_pairing: str = "nearest", track: bool = True,
                   track_threshold: float = 0.5, close_rtol: float = 1e-3,
                   max_step: float | None = None, fixed: Mapping[str, float] | None = None,
                   antiresonance_method: str = "modal",
                   progress: Callable[[str], None] | None = None) -> UpdateResult:
    """Update parameters to measured natural and antiresonant frequencies by the penalty method.

    Parameters
    ----------
    model
        Parametric model: ``{name: value}`` → :class:`~frfdd.System`.
    parameters
        The update parameters (initial values are also the prior θ₀).
    frequency_targets, antiresonance_targets
        Measured data with their relative standard deviations.
    parameter_weight_scale
        Factor on ``W_θθ`` (the paper needed 30 for its frequency-only update).
    tol
        Stop when ``‖δx‖₂ < tol`` (normalised step, x = θ/θ₀).
    max_iter
        Iteration limit (the result says whether it converged).  Parameters held at a bound
        (the step would cross it) are left out of the step, so the update can converge there.
    scheme, rel_step
        Finite differences of the matrices when the model has no analytic ``derivatives``.
    pair_tol
        Largest relative frequency difference of a pair.
    mac_threshold
        For targets with shapes.
    antiresonance_pairing
        ``"nearest"`` (default) or ``"order"`` within each FRF, at the first iteration and for
        targets that cannot be tracked.
    track, track_threshold
        After the first iteration, follow each paired mode and antiresonance to the new model by
        the MAC of its (mode or reduced-pencil) eigenvector with the previous one (at least
        ``track_threshold``), so pairs do not swap as the parameters move; targets that cannot be
        followed are paired afresh by the rules.
    close_rtol
        Relative gap under which paired eigenvalues are reported as close (a warning).
    max_step
        If set, a step whose largest normalised component exceeds it is scaled down to it
        (a safeguard for starts far from the solution; the paper's method has none).
    fixed
        Further model inputs held constant (name → value).
    antiresonance_method
        ``"modal"`` (default): the model's zeros from the modal sum of the iteration's dense modes
        (:func:`~frfdd.dynamics.antiresonance.modal_antiresonance_modes`, which falls back to the
        pencil by itself); ``"pencil"``: the reduced pencils of
        :func:`~frfdd.dynamics.antiresonance_modes` (the reference path; the same zeros to ~1e-11).
        Systems too large for dense modes always use the pencil.
    progress
        Called with one line per iteration.

    Returns
    -------
    UpdateResult
    """
    if not parameters:
        raise UpdateError("penalty_update needs at least one parameter")
    names = [p.name for p in parameters]
    if len(set(names)) != len(names):
        raise UpdateError(f"parameter names repeat: {names}")
    if not frequency_targets and not antiresonance_targets:
        raise UpdateError("penalty_update needs natural-frequency or antiresonance targets")
    if antiresonance_method not in ("modal", "pencil"):
        raise UpdateError(f"antiresonance_method must be 'modal' or 'pencil', got {antiresonance_method!r}")
    if not (parameter_weight_scale > 0):
        raise UpdateError(f"parameter_weight_scale must be positive, got {parameter_weight_scale!r}")
    options = dict(scheme=scheme, rel_step=rel_step, pair_tol=pair_tol, mac_threshold=mac_threshold,
                   antiresonance_pairing=antiresonance_pairing, close_rtol=close_rtol, track=track,
                   track_threshold=track_threshold, antiresonance_method=antiresonance_method)
    started = time.perf_counter()
    theta0 = np.array([p.initial for p in parameters])
    lower = np.array([p.lower for p in parameters])
    upper = np.array([p.upper for p in parameters])
    w_theta = parameter_weight_scale * np.diag(1.0 / np.array([p.std for p in parameters]) ** 2)
    theta = theta0.copy()
    fixed = dict(fixed or {})
    history: list[dict] = []
    notes: list[str] = []
    converged = False
    iterations = 0
    previous = None
    while True:
        values = {**fixed, **dict(zip(names, theta.tolist()))}
        state = _evaluate(model, values, parameters, list(frequency_targets), list(antiresonance_targets), options,
                          previous)
        previous = state.vectors
        for note in state.notes:
            if note not in notes:
                notes.append(note)
                warnings.warn(note, CloseEigenvalueWarning, stacklevel=2)
        w_eps = np.diag(1.0 / state.sigma**2)
        x = theta / theta0
        normal = state.S.T @ w_eps @ state.S + w_theta
        cost = float(state.residual @ w_eps @ state.residual + (x - 1.0) @ w_theta @ (x - 1.0))
        gradient = state.S.T @ w_eps @ state.residual - w_theta @ (x - 1.0)
        step, held = _bounded_step(normal, gradient, theta, theta0, lower, upper)
        step_norm = float(np.linalg.norm(step))
        history.append({"values": dict(zip(names, theta.tolist())), "cost": cost,
                        "residual_norm": float(np.linalg.norm(state.residual / state.sigma)),
                        "step_norm": step_norm, "n_paired": len(state.pairs),
                        "at_bound": [names[i] for i in held]})
        if progress:
            bound = f", at bound: {' '.join(names[i] for i in held)}" if held else ""
            progress(f"iteration {iterations}: cost {cost:.5g}, step {step_norm:.3g}, {len(state.pairs)} paired{bound}")
        if step_norm < tol:
            converged = True
            break
        if iterations >= max_iter:
            break
        iterations += 1
        if max_step is not None and np.abs(step).max() > max_step:
            step = step * (max_step / np.abs(step).max())
        theta = np.clip(theta0 * (x + step), lower, upper)
    covariance = np.linalg.inv(normal) * np.outer(theta0, theta0)
    return UpdateResult(parameters=list(parameters), values=dict(zip(names, theta.tolist())), history=history,
                        converged=converged, iterations=iterations, cost=cost,
                        wall_time=time.perf_counter() - started, covariance=covariance, pairs=state.pairs,
                        unpaired=state.unpaired, system=state.system, warnings=notes)
