"""What each member's damage does to the fitted assembly's FRFs: the change table of a monitored structure.

For every candidate member ``m`` and every loss ``l`` of a grid, the noise-free change of the
features of the fitted assembly (:func:`~frfdd.monitor.fit_baseline`),

    ``D_m(l) = g(case_at(m, l), p̂) − g(undamaged, p̂)``,

with the structure's own damage model (``case_at`` of the engine's catalogue model: a stiffness
fraction lost, or a thinner tube), evaluated by the variant engine.  Between the grid's losses
``D_m`` is a cubic spline in ``l`` (the change is smooth in the loss; the grid is finer where it
bends).  The nuisances of a second test enter linearly: each band mode's damping by its
derivative, the common modulus (temperature) by the span of the changes it makes at four
values (a shift of a sharp peak is far from linear in it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from frfdd.errors import OptionError
from frfdd.measure.features import log_magnitude_features
from frfdd.monitor.baseline import _STEP, BaselineFit
from frfdd.parallel import map_tasks
from frfdd.variants import UNDAMAGED_CASE, VariantEngine

__all__ = ["MemberChanges", "member_changes", "check_members", "DEFAULT_LOSSES", "REMOVAL_LOSSES"]

#: The loss grid of the change table: finer at small losses, where the change grows fastest
#: relative to its size, and up to 95 %.
DEFAULT_LOSSES = (0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6,
                  0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95)
#: The grid up to removal (a loss of 1): for structures whose members may be lost whole
#: (``frfdd monitor fit``'s default).
REMOVAL_LOSSES = (*DEFAULT_LOSSES, 1.0)


@dataclass(frozen=True, eq=False)
class MemberChanges:
    """The change table of a fitted assembly.

    Attributes
    ----------
    members
        The candidate members (targets of ``case_at``).
    losses
        ``(n_losses,)`` the grid, starting at 0.
    change
        ``(n_members, n_losses, n_features)`` ``D_m(l)`` in ``log10|H|``.
    nuisance
        ``(n_features, n_nuisances)`` the nuisances' columns: four orthonormal ones spanning what a
        change of the common modulus does (to fourth order), then the derivative by each band
        mode's log damping factor (and, for a re-assembled structure, by each factor's).
    nuisance_names
        ``"temperature 1"`` … ``"temperature 4"``, ``"damping {r}"`` per band mode, then
        ``"factor {name}"`` per factor when re-assembled.
    factor_std
        ``(n_members,)`` posterior std of each member's log stiffness factor in the fit
        (0 for a member with no factor of its own).
    modulus_derivative
        ``(n_features,)`` the features' derivative by the log modulus (reads a fitted temperature).
    reference
        ``(n_features,)`` the fitted assembly's undamaged features.
    model_form
        The factors' model-form error (for the record: the locator's severity std takes the model's
        form from each test's own unexplained share instead).
    """

    members: tuple[str, ...]
    losses: np.ndarray
    change: np.ndarray
    nuisance: np.ndarray
    nuisance_names: tuple[str, ...]
    factor_std: np.ndarray
    modulus_derivative: np.ndarray
    reference: np.ndarray
    model_form: float = 0.0

    def spline(self, member: int) -> CubicSpline:
        """``D_member(l)`` between the grid's losses (not-a-knot cubic, per feature)."""
        return CubicSpline(self.losses, self.change[member], axis=0)


def _member_task(engine: VariantEngine, fit_draws, members: list[str], losses: np.ndarray, pairs,
                 reference: np.ndarray) -> np.ndarray:
    out = np.empty((len(members), losses.size, reference.size))
    keep = engine.kept_modes(UNDAMAGED_CASE)  # one count of damped modes for every case: D_m(l) is smooth in l
    out[:, 0] = 0.0
    for k, member in enumerate(members):
        for j, loss in enumerate(losses[1:], start=1):
            H = engine.noise_free(engine.cases_model.case_at(member, float(loss)), fit_draws, keep)
            out[k, j] = log_magnitude_features(H, pairs)[0] - reference
    return out


def check_members(engine: VariantEngine, members: Sequence[str], losses: Sequence[float]) -> tuple[list[str], np.ndarray]:
    """``members`` and ``losses`` checked for a change table of ``engine``'s model, before any work.

    Raises
    ------
    OptionError
        A grid that is not at least 4 increasing fractions from 0 up to 1, no or repeated members,
        or a model without ``case_at``.
    FrfddError
        The model's own error for a member it does not know (e.g. a
        :class:`~frfdd.errors.CatalogueError` naming it).
    """
    losses = np.asarray(losses, dtype=float)
    if losses.ndim != 1 or losses.size < 4 or losses[0] != 0.0 or np.any(np.diff(losses) <= 0) or losses[-1] > 1.0:
        raise OptionError(f"losses = {list(losses)}: at least 4 increasing fractions from 0, up to 1 (removal)")
    members = list(members)
    if not members or len(set(members)) != len(members):
        raise OptionError(f"members = {members}: give distinct member names or tags")
    if not hasattr(engine.cases_model, "case_at"):
        raise OptionError(f"engine: its model ({type(engine.cases_model).__name__}) has no case_at(member, loss)")
    for member in members:
        engine.cases_model.case_at(member, 0.5)
    return members, losses


def member_changes(engine: VariantEngine, fit: BaselineFit, members: Sequence[str], pairs, *,
                   losses: Sequence[float] = DEFAULT_LOSSES, temperature_range: float | None = None,
                   model_form: float = 0.0, reassembled: bool = False, n_jobs: int = 1) -> MemberChanges:
    """The change table of ``members`` at the fitted assembly (see the module notes).

    Parameters
    ----------
    engine
        The variant engine of the analyst's model (its catalogue model gives ``case_at``).
    fit
        :func:`~frfdd.monitor.fit_baseline`'s result.
    members
        Candidate members: names or tags ``case_at`` takes.
    pairs
        ``(output index, input index)`` of the FRFs (as the fit's).
    losses
        The grid: increasing, starting at 0, up to 1 (removal: :data:`REMOVAL_LOSSES`).
    temperature_range
        The largest change of the common modulus between two tests that the temperature's span
        follows to fourth order (default: 4 × the variability's ``modulus_std``, at least 0.4 %).
    model_form
        The factors' model-form error (:func:`~frfdd.monitor.model_form_std`), kept with the table.
    reassembled
        Also a nuisance column per factor (its derivative at the fit): the later tests are of a
        re-assembly, whose members' factors have changed since the baseline.
    n_jobs
        Worker processes (members are the tasks; the table does not depend on it).
    """
    if temperature_range is None:
        temperature_range = max(4.0 * engine.variability.modulus_std, 0.004)
    if not (isinstance(temperature_range, (int, float)) and 0.0 < temperature_range < 0.5):
        raise OptionError(f"temperature_range = {temperature_range!r}: a relative change in (0, 0.5)")
    members, losses = check_members(engine, members, losses)
    draws = fit.draws(engine)
    reference = fit.features
    step = max(1, -(-len(members) // max(1, 2 * n_jobs))) if n_jobs != 1 else len(members)
    tasks = [(engine, draws, members[k:k + step], losses, pairs, reference) for k in range(0, len(members), step)]
    change = np.concatenate(list(map_tasks(_member_task, tasks, n_jobs)))
    # the nuisances: temperature (the common modulus) as the span of the changes it makes at ±τ, ±2τ (its
    # shifts of sharp peaks are far from linear), and each band mode's damping by its derivative
    p = fit.parameters
    tau = float(temperature_range) / 2.0
    modulus, damping = p.n_factors, [p.n_factors + 1 + int(p.has_boundary) + r for r in range(p.n_damping)]
    trial = np.repeat(fit.values[None], 5 + len(damping), axis=0)
    trial[:5, modulus] += np.array([tau, -tau, 2 * tau, -2 * tau, _STEP])
    trial[5 + np.arange(len(damping)), damping] += _STEP
    shifted = log_magnitude_features(engine.noise_free(UNDAMAGED_CASE, p.draws(trial, engine), engine.kept_modes(UNDAMAGED_CASE)), pairs) - reference[None]
    temperature = np.linalg.qr(shifted[:4].T)[0]  # (F, 4) orthonormal: an unknown temperature's change, to 4th order
    nuisance = np.hstack([temperature, shifted[5:].T / _STEP])
    names = (*(f"temperature {k + 1}" for k in range(4)), *(f"damping {r + 1}" for r in range(p.n_damping)))
    if reassembled:  # every factor's derivative: a structure re-assembled since its baseline
        trial = np.repeat(fit.values[None], p.n_factors, axis=0)
        trial[np.arange(p.n_factors), np.arange(p.n_factors)] += _STEP
        columns = log_magnitude_features(engine.noise_free(UNDAMAGED_CASE, p.draws(trial, engine),
                                                           engine.kept_modes(UNDAMAGED_CASE)), pairs) - reference[None]
        nuisance = np.hstack([nuisance, columns.T / _STEP])
        names = (*names, *(f"factor {name}" for name in engine.parts.factor_names))
    index = {name: k for k, name in enumerate(engine.parts.factor_names)}
    factor_std = fit.factor_std()
    own = np.array([factor_std[index[m]] if m in index else 0.0 for m in members])
    return MemberChanges(tuple(members), losses, change, nuisance, names, own, shifted[4] / _STEP, reference,
                         float(model_form))
