"""Gauss–Newton with a trust region and bounds (bridge paper, eqs 6–8).

Each iteration minimises the linearised cost ``½‖r + J z‖²`` within ``‖z‖ ≤ Δ`` (the
Levenberg–Marquardt form of the trust-region step, its multiplier found by bisection) and
inside the bounds (parameters at a bound that the step would cross are held there).  The
ratio of actual to predicted reduction ``ρ`` (eq 8) accepts or rejects the step and grows or
shrinks ``Δ``; a rejected step leaves the parameters and the cost unchanged, so the cost never
increases.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from frfdd.updating.parameters import UpdateError

__all__ = ["trust_region_gauss_newton", "TrustRegionResult"]


@dataclass
class TrustRegionResult:
    """Outcome of :func:`trust_region_gauss_newton`.

    Attributes
    ----------
    p
        Final parameters.
    cost
        Final ``½‖r‖²``.
    converged
        Whether a stopping test (step, cost change or gradient) was met.
    iterations
        Iterations (evaluations of a candidate step).
    history
        Per iteration: ``radius``, ``rho``, ``cost`` (after the decision), ``step_norm``,
        ``accepted``, ``held`` (parameters held at a bound).
    residual, jacobian
        At the final parameters.
    wall_time
        Seconds.
    message
        Why it stopped.
    """

    p: np.ndarray
    cost: float
    converged: bool
    iterations: int
    history: list[dict] = field(default_factory=list)
    residual: np.ndarray | None = None
    jacobian: np.ndarray | None = None
    wall_time: float = 0.0
    message: str = ""


def _lm_step(J: np.ndarray, r: np.ndarray, radius: float) -> np.ndarray:
    """argmin ‖r + J z‖ with ‖z‖ ≤ radius (exact for the linear model, via the SVD of J)."""
    u, s, vt = np.linalg.svd(J, full_matrices=False)
    g = u.T @ r

    def step(mu: float) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            coef = np.where(s > 0, -s * g / (s**2 + mu), 0.0)
        return vt.T @ coef

    keep = s > 1e-12 * max(s.max(initial=0.0), 1e-300)
    gauss_newton = vt.T[:, keep] @ (-g[keep] / s[keep])
    if np.linalg.norm(gauss_newton) <= radius:
        return gauss_newton
    lo, hi = 0.0, max(s.max(initial=1.0), 1.0) ** 2 * 1e12
    for _ in range(200):
        mid = np.sqrt(lo * hi) if lo > 0 else hi * 1e-12
        if np.linalg.norm(step(mid)) > radius:
            lo = mid
        else:
            hi = mid
        if lo > 0 and hi < lo * (1.0 + 1e-10):
            break
    return step(hi)


def _bounded(J, r, p, radius, lower, upper):
    """Trust-region step with parameters at a bound held there; a step that would leave the box
    is shortened along its own direction to the boundary (so it stays a descent step)."""
    free = np.ones(p.size, dtype=bool)
    z = np.zeros(p.size)
    for _ in range(p.size + 1):
        z[:] = 0.0
        if free.any():
            z[free] = _lm_step(J[:, free], r, radius)
        at_low = (p <= lower + 1e-14) & (z < 0)
        at_high = (p >= upper - 1e-14) & (z > 0)
        outward = free & (at_low | at_high)
        if not outward.any():
            break
        free &= ~outward
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(z > 0, (upper - p) / z, np.where(z < 0, (lower - p) / z, np.inf))
    alpha = min(1.0, float(np.min(room))) if room.size else 1.0
    return max(alpha, 0.0) * z, [int(i) for i in np.flatnonzero(~free)]


def trust_region_gauss_newton(fun: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], p0: Sequence[float], *,
                              lower: Sequence[float] | None = None, upper: Sequence[float] | None = None,
                              radius: float = 0.1, max_radius: float = 10.0, max_iter: int = 50,
                              xtol: float = 1e-8, ftol: float = 1e-12, gtol: float = 1e-10, eta: float = 1e-4,
                              progress: Callable[[str], None] | None = None) -> TrustRegionResult:
    """Minimise ``½‖r(p)‖²`` by trust-region Gauss–Newton within bounds.

    Parameters
    ----------
    fun
        ``p → (r, J)``: residuals (m,) and their Jacobian (m × n).
    p0
        Start (inside the bounds; it is clipped to them).
    lower, upper
        Bounds (default unbounded).
    radius, max_radius
        Initial and largest trust-region radius (in the units of ``p``).
    max_iter
        Iteration limit.
    xtol, ftol, gtol
        Stop when an accepted step is below ``xtol (1 + ‖p‖)``, the relative cost decrease (actual,
        or predicted by the linearised model before a step is tried) below ``ftol``, or the
        projected gradient's norm below ``gtol``.
    eta
        Least ρ for accepting a step (the paper: 0.0001).
    progress
        Called with one line per iteration.

    A trust region that collapses (radius below ``xtol`` after rejected steps) is reported as
    not converged: the linearised model then fails to predict the cost, as when a mode pairing
    switches between two evaluations.
    """
    started = time.perf_counter()
    p = np.asarray(p0, dtype=float).copy()
    n = p.size
    lo = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
    hi = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
    if np.any(lo >= hi):
        raise UpdateError("every lower bound must lie below its upper bound")
    p = np.clip(p, lo, hi)
    r, J = fun(p)
    cost = 0.5 * float(r @ r)
    history: list[dict] = []
    converged, message = False, "iteration limit reached"
    for iteration in range(1, max_iter + 1):
        gradient = J.T @ r
        free = ~(((p <= lo) & (gradient > 0)) | ((p >= hi) & (gradient < 0)))
        if np.linalg.norm(gradient[free]) < gtol:
            converged, message = True, "projected gradient below tolerance"
            break
        z, held = _bounded(J, r, p, radius, lo, hi)
        Jz = J @ z
        # ½‖r‖² − ½‖r + Jz‖², written without the difference of two nearly equal costs
        predicted = -float(r @ Jz) - 0.5 * float(Jz @ Jz)
        step_norm = float(np.linalg.norm(z))
        if step_norm == 0.0 or predicted <= 0.0:
            converged, message = True, "no descent step left within the bounds"
            break
        if predicted < ftol * cost:
            converged, message = True, "predicted cost decrease below tolerance"
            break
        r_new, J_new = fun(p + z)
        cost_new = 0.5 * float(r_new @ r_new)
        actual = 0.5 * float((r - r_new) @ (r + r_new))  # = cost − cost_new, without the cancellation
        rho = actual / predicted
        accepted = rho > eta
        old_radius = radius
        if rho < 0.25:
            radius = 0.25 * step_norm
        elif rho > 0.75 and step_norm >= 0.99 * old_radius:
            radius = min(2.0 * old_radius, max_radius)
        if accepted:
            decrease = actual
            p, r, J, cost = p + z, r_new, J_new, cost_new
        history.append({"iteration": iteration, "radius": old_radius, "rho": float(rho), "cost": cost,
                        "predicted": predicted,
                        "step_norm": step_norm, "accepted": bool(accepted), "held": held})
        if progress:
            progress(f"iteration {iteration}: cost {cost:.6g}, ρ {rho:.3f}, Δ {old_radius:.3g}, "
                     f"step {step_norm:.3g}{'' if accepted else ' (rejected)'}")
        if accepted and (step_norm < xtol * (1.0 + np.linalg.norm(p)) or decrease < ftol * max(cost, 1e-300)):
            converged, message = True, "step or cost change below tolerance"
            break
        if not accepted and radius < xtol * (1.0 + np.linalg.norm(p)):
            converged, message = False, "trust region collapsed: the linearised model does not predict the cost"
            break
    return TrustRegionResult(p=p, cost=cost, converged=converged, iterations=len(history), history=history,
                             residual=r, jacobian=J, wall_time=time.perf_counter() - started, message=message)
