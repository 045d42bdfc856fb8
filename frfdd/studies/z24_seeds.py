"""The bridge study over many noise realisations (``frfdd study z24 --seeds N``).

Realisation ``k`` (``k = 0 … N−1``) is the simulated study with seed ``seed + 2k``: its stage 1
draws its noise from ``seed + 2k`` and its stage 2 from ``seed + 2k + 1``, so no two
realisations share a noise draw and realisation 0 is the single study of the same seed.
Per damage-mesh node and property it reports the mean, the spread and the 5–95 % range of the
identified loss over the realisations beside the truth and the median posterior standard
deviation of a single run (:mod:`frfdd.updating.uncertainty`), and per realisation the peak
of each loss, scored against the targets of the issue (bending within ±5 points of the true
peak and ±3 m of the crack centre, torsion within ±6 points).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from frfdd.errors import OptionError
from frfdd.parallel import map_tasks
from frfdd.structures.z24_states import BridgeSetup
from frfdd.studies.z24_refinement import refinement_support
from frfdd.studies.z24_settings import (
    Z24StudySettings,
    check_seed_count,
    check_worker_count,
)
from frfdd.studies.z24_simulated import crack_pattern, run_simulated_study
from frfdd.studies.z24_stages import FIELD_GRID, PROPERTIES, StageResult
from frfdd.updating.familywise import familywise_test
from frfdd.updating.staged import best_representation
from frfdd.updating.uncertainty import ParameterUncertainty

__all__ = [
    "TARGETS",
    "SeedRun",
    "SeedsStudy",
    "realisation_run",
    "realisation_seeds",
    "run_seeds_study",
    "run_summary",
    "secondary_losses",
    "secondary_test",
]

#: The issue's targets: (loss tolerance in points, location tolerance in m) per property.
TARGETS = {"E": (0.05, 3.0), "G": (0.06, 3.0)}
#: A loss this large (fraction) away from the crack zone is a secondary loss.
SECONDARY_LOSS = 0.10
LABELS = {"E": "bending", "G": "torsion"}
#: The secondary test's alternative: a loss (``a > 0``) of some function away from the crack.
SECONDARY_ALTERNATIVE = "greater"


def realisation_seeds(seed: int, n_seeds: int) -> list[int]:
    """The seeds of ``n_seeds`` realisations: ``seed, seed + 2, …`` (stage 2 adds 1 to each).

    Raises
    ------
    OptionError
        For an ``n_seeds`` that is not an integer >= 1.
    """
    if isinstance(n_seeds, bool) or int(n_seeds) != n_seeds or n_seeds < 1:
        raise OptionError(f"n_seeds = {n_seeds!r}: must be an integer >= 1 (noise realisations)")
    return [int(seed) + 2 * k for k in range(int(n_seeds))]


@dataclass(frozen=True, eq=False)
class SeedRun:
    """One realisation, reduced to what the seeds study reports (losses as fractions, x in m).

    Attributes
    ----------
    seed
        Its seed (stage 1; stage 2 used ``seed + 1``).
    peaks
        :func:`frfdd.studies.z24_stages.damage_peaks` of stage 2.
    fields, band
        ``"E"`` / ``"G"`` → identified loss and its posterior standard deviation on
        :data:`~frfdd.studies.z24_stages.FIELD_GRID`.
    node_values, node_std
        ``"E"`` / ``"G"`` → at every damage-mesh node, the identified loss and its posterior
        standard deviation (NaN at a node held as not determined, or at a bound).
    held
        Per property, the nodes (m) held at zero in stage 2 as not determined.
    converged, max_frequency_error, min_mac
        Both stages converged; the largest absolute frequency error and the smallest MAC after updating.
    refinement
        :func:`~frfdd.studies.z24_refinement.refinement_support` of the coarse-to-fine step (None
        without one), and ``added_nodes``: per property the nodes it added and kept (m).
    weights
        The final fit's shape weight and, for ``weight_rule = "discrepancy"``, the data's accuracy
        the misfit estimates: ``shape_weight``, ``freq_std``, ``shape_std`` (NaN for a fixed weight).
    secondary
        :func:`secondary_test` of stage 2.
    node_gm_std
        ``"E"`` / ``"G"`` → at every node the Gauss–Markov (best achievable, Cramér–Rao) standard
        deviation of the field from the run's Jacobian and the data's accuracy (NaN as ``node_std``).
    """

    seed: int
    peaks: dict
    fields: dict
    band: dict
    node_values: dict
    node_std: dict
    held: dict
    converged: bool
    max_frequency_error: float
    min_mac: float
    refinement: dict | None = None
    weights: dict | None = None
    secondary: dict | None = None
    node_gm_std: dict | None = None


def run_summary(study, seed: int, nodes: np.ndarray | None = None,
                settings: Z24StudySettings | None = None) -> SeedRun:
    """A :class:`SeedRun` from a :class:`~frfdd.studies.z24.SimulatedStudy`.

    ``nodes`` (m): where the per-node values are taken (default: the coarse mesh's nodes,
    ``settings.n_damage_elements`` equal elements), the same for every realisation whatever
    its refined mesh.  The posterior std there is that of the field (:meth:`~frfdd.updating.uncertainty.ParameterUncertainty.field_std`);
    NaN at a node held at zero as not determined or where a function there is at a bound.
    ``settings`` (default: the defaults): the stated accuracy for the refinement's support.
    """
    stage = study.stage2
    if nodes is None:
        first = study.refinement.coarse[0] if study.refinement is not None and study.refinement.coarse else stage
        nodes = first.fields["E"].nodes
    nodes = np.asarray(nodes, dtype=float)
    node_values, node_std, node_gm_std, held = {}, {}, {}, {}
    for prop in PROPERTIES:
        functions = stage.fields[prop]
        node_values[prop] = stage.field(prop, nodes)
        std = study.uncertainty2.field_std(functions.field_matrix(nodes), stage.columns(prop))
        gm = study.uncertainty2.field_std(functions.field_matrix(nodes), stage.columns(prop), gauss_markov=True)
        own = study.uncertainty2.std[stage.columns(prop)]
        held_x = [float(functions.nodes[j]) for j in functions.held_zero if 0 < j < functions.nodes.size - 1]
        for i, x in enumerate(nodes):
            at = [k for k, j in enumerate(functions.free_nodes) if abs(functions.nodes[j] - x) <= 1e-9]
            if any(abs(x - h) <= 1e-9 for h in held_x) or (at and not np.isfinite(own[at[0]])) or x in (nodes[0], nodes[-1]):
                std[i] = gm[i] = np.nan
        node_std[prop], node_gm_std[prop] = std, gm
        held[prop] = held_x
    rows = study.stage1.comparison + stage.comparison
    refinement = None
    if study.refinement is not None and study.refinement.coarse:
        fine = study.sequential[1] if study.sequential is not None else stage
        refinement = {**refinement_support(study.refinement.coarse[0], fine, settings or Z24StudySettings()),
                      "added_nodes": {prop: list(study.refinement.refined[prop]) for prop in PROPERTIES}}
    elif study.refinement is not None and study.refinement.rejected:  # refine_test: tried, not supported
        tried = study.refinement.rejected[0]
        refinement = {key: tried[key] for key in ("delta_chi2", "added", "p_value")}
        refinement["added_nodes"] = {prop: [] for prop in PROPERTIES}
    return SeedRun(seed, dict(study.peaks), {prop: stage.field(prop, FIELD_GRID) for prop in PROPERTIES},
                   dict(study.band), node_values, node_std, held,
                   bool(study.stage1.result.converged and stage.result.converged),
                   max(abs(r["after_error"]) for r in rows), min(r["mac_after"] for r in rows), refinement,
                   _weights(stage), secondary_test(stage, study.uncertainty2, settings or Z24StudySettings()),
                   node_gm_std)


def _weights(stage) -> dict:
    estimate = stage.weights
    if estimate is None:
        return {"shape_weight": float(stage.problem.w_s), "freq_std": float("nan"), "shape_std": float("nan")}
    return {"shape_weight": float(estimate.shape_weight), "freq_std": float(estimate.freq_std),
            "shape_std": float(estimate.shape_std)}


def secondary_losses(x: np.ndarray, loss: np.ndarray, std: np.ndarray, settings: Z24StudySettings) -> list[dict]:
    """Stretches away from the crack zone (beyond ``crack_centre ± (crack_half_width + 3 m)``)
    where the loss exceeds ``SECONDARY_LOSS``; each with its largest loss, where, and
    whether it exceeds twice its standard deviation (significant) or lies within it (covered).

    Tie rule for the largest loss of a stretch: the first grid point (smallest x).
    """
    outside = np.abs(np.asarray(x) - settings.crack_centre) > settings.crack_half_width + 3.0
    above = outside & (loss > SECONDARY_LOSS)
    rows = []
    k = 0
    while k < x.size:
        if not above[k]:
            k += 1
            continue
        end = k
        while end + 1 < x.size and above[end + 1]:
            end += 1
        segment = np.arange(k, end + 1)
        top = segment[int(np.argmax(loss[segment] >= loss[segment].max()))]
        rows.append({"from_m": float(x[k]), "to_m": float(x[end]), "peak_x_m": float(x[top]),
                     "loss": float(loss[top]), "std": float(std[top]),
                     "significant": bool(loss[top] > 2.0 * std[top])})
        k = end + 1
    return rows


def secondary_test(stage: StageResult, uncertainty: ParameterUncertainty, settings: Z24StudySettings) -> dict:
    """The family-wise test for a secondary loss: does any damage function away from the crack
    show a loss, at the level ``settings.secondary_level``?

    The family: the free functions of both properties whose support (the hat between its two
    neighbouring nodes) lies wholly outside the crack zone ``crack_centre ± crack_half_width``;
    the statistic the largest ``z = p / σ`` among them (one-sided: a loss), against the
    ``(1 − α)`` quantile of its distribution under the posterior with the model error
    ``settings.secondary_model_error`` allowed for (:func:`frfdd.updating.familywise.familywise_test`).

    Returns
    -------
    dict
        ``tested`` and ``flagged`` (function names, e.g. ``"E at 14.5 m"``), ``max_z``,
        ``threshold``, ``bonferroni``, ``p_value``, ``level``, ``model_error`` and ``rejected``
        (some function flagged).
    """
    columns, names = [], []
    low, high = settings.crack_centre - settings.crack_half_width, settings.crack_centre + settings.crack_half_width
    for prop in PROPERTIES:
        functions = stage.fields[prop]
        for column, node in zip(stage.columns(prop), functions.free_nodes):
            if functions.nodes[node + 1] <= low or functions.nodes[node - 1] >= high:
                columns.append(column)
                names.append(f"{prop} at {functions.nodes[node]:g} m")
    test = familywise_test(stage.result.p, uncertainty.covariance, columns, level=settings.secondary_level,
                           alternative=SECONDARY_ALTERNATIVE, model_error=settings.secondary_model_error)
    label = dict(zip(columns, names))
    return {"tested": [label[j] for j in test.tested], "flagged": [label[j] for j in test.flagged],
            "max_z": float(test.z.max()) if test.z.size else float("nan"), "threshold": test.threshold,
            "bonferroni": test.bonferroni, "p_value": test.p_value, "level": test.level,
            "model_error": test.model_error, "rejected": test.rejected}


@dataclass(frozen=True, eq=False)
class SeedsStudy:
    """The seeds study: its realisations and their statistics.

    Attributes
    ----------
    settings
        The settings of realisation 0 (the others differ in ``seed`` only).
    runs
        One :class:`SeedRun` per realisation.
    nodes
        The damage-mesh nodes, m.
    truth
        ``"E"`` / ``"G"`` → true loss at :data:`~frfdd.studies.z24_stages.FIELD_GRID` (relative to the as-built truth).
    best
        ``"E"`` / ``"G"`` → the coarse mesh's best representation of the true loss at ``nodes``
        (:func:`frfdd.updating.staged.best_representation` of the truth at the elements): what an
        unbiased estimate on that mesh would give, the representation error aside.
    """

    settings: Z24StudySettings
    runs: list
    nodes: np.ndarray
    truth: dict
    best: dict | None = None

    def node_rows(self) -> list[dict]:
        """Per property and interior node: truth, mean, std, 5 % and 95 % of the identified loss
        over the realisations, the median single-run posterior std and their ratio, and in how
        many realisations the node was held as not determined.  With ``best``: the mesh's
        best representation there (``best``), the mean's bias against it in median posterior
        std (``bias_sigma``), the median Gauss–Markov std (``cramer_rao_std``, the best
        achievable) and the spread's ratio to it (``std_over_cr``), and the share of runs whose
        ±2σ band covers the best representation (``coverage_2sigma``)."""
        rows = []
        for prop in PROPERTIES:
            true_at_nodes = np.interp(self.nodes, FIELD_GRID, self.truth[prop])
            values = np.array([run.node_values[prop] for run in self.runs])
            stds = np.array([run.node_std[prop] for run in self.runs])
            gm = np.array([run.node_gm_std[prop] if run.node_gm_std is not None else np.full(self.nodes.size, np.nan)
                           for run in self.runs])
            for j in range(1, self.nodes.size - 1):
                held = int(np.sum([self.nodes[j] in run.held[prop] for run in self.runs]))
                v = values[:, j]
                predicted = float(np.nanmedian(stds[:, j])) if np.any(np.isfinite(stds[:, j])) else float("nan")
                spread = float(np.std(v, ddof=1)) if v.size > 1 else float("nan")
                rows.append({"property": prop, "x_m": float(self.nodes[j]), "truth": float(true_at_nodes[j]),
                             "mean": float(v.mean()), "std": spread,
                             "p5": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95)),
                             "posterior_std": predicted, "std_ratio": spread / predicted if predicted > 0 else float("nan"),
                             "held_in": held})
                if self.best is not None:
                    best = float(self.best[prop][j])
                    cr = float(np.nanmedian(gm[:, j])) if np.any(np.isfinite(gm[:, j])) else float("nan")
                    covered = np.abs(v - best) <= 2.0 * stds[:, j]
                    rows[-1].update({"best": best, "bias_sigma": (float(v.mean()) - best) / predicted
                                     if predicted > 0 else float("nan"), "cramer_rao_std": cr,
                                     "std_over_cr": spread / cr if cr > 0 else float("nan"),
                                     "coverage_2sigma": float(np.mean(covered)) if np.any(np.isfinite(stds[:, j]))
                                     else float("nan")})
        return rows

    def peak_rows(self) -> list[dict]:
        """Per realisation: the peaks, whether each meets its target, secondary losses, fit quality."""
        s = self.settings
        true_peak = {"E": s.bending_loss, "G": s.torsion_loss}
        rows = []
        for run in self.runs:
            row = {"seed": run.seed}
            for prop in PROPERTIES:
                label = LABELS[prop]
                value, x = run.peaks[f"{label}_peak"], run.peaks[f"{label}_peak_x"]
                loss_tol, x_tol = TARGETS[prop]
                row[f"{label}_peak"] = value
                row[f"{label}_x_m"] = x
                row[f"{label}_ok"] = bool(abs(value - true_peak[prop]) <= loss_tol and abs(x - s.crack_centre) <= x_tol)
                near = np.abs(FIELD_GRID - s.crack_centre) <= x_tol
                row[f"{label}_at_crack"] = float(run.fields[prop][near].max())  # the largest loss within ±x_tol
                secondary = secondary_losses(FIELD_GRID, run.fields[prop], run.band[prop], s)
                row[f"{label}_secondary"] = "; ".join(
                    f"{100 * r['loss']:.0f} % at {r['peak_x_m']:.1f} m ({'significant' if r['significant'] else 'within 2σ'})"
                    for r in secondary) or "none"
                row[f"{label}_secondary_uncovered"] = sum(r["significant"] for r in secondary)
            if run.refinement is not None:
                row["refined_nodes"] = "; ".join(f"{prop} {', '.join(f'{x:g}' for x in nodes)}"
                                                 for prop, nodes in run.refinement["added_nodes"].items() if nodes) \
                    or "none"
                row["refinement_p"] = run.refinement["p_value"]
            if run.weights is not None:
                row["shape_weight"] = run.weights["shape_weight"]
            if run.secondary is not None:
                row["secondary_max_z"] = run.secondary["max_z"]
                row["secondary_threshold"] = run.secondary["threshold"]
                row["secondary_flagged"] = ", ".join(run.secondary["flagged"]) or "none"
            row["converged"] = run.converged
            row["max_frequency_error"] = run.max_frequency_error
            row["min_mac"] = run.min_mac
            rows.append(row)
        return rows

    def counts(self) -> dict:
        """How many realisations meet each target (and the number of realisations).

        ``torsion_value_ok`` scores the torsion peak wherever it lies (a secondary peak of the
        right size counts); ``torsion_at_crack_ok`` the largest torsion loss within ±3 m of the
        crack centre; ``torsion_ok`` the peak's value and place; ``secondary_flagged`` the runs in
        which the family-wise test (:func:`secondary_test`) flags a loss away from the crack."""
        rows = self.peak_rows()
        return {"runs": len(rows), "bending_ok": sum(r["bending_ok"] for r in rows),
                "torsion_ok": sum(r["torsion_ok"] for r in rows),
                "torsion_value_ok": sum(abs(r["torsion_peak"] - self.settings.torsion_loss) <= TARGETS["G"][0]
                                        for r in rows),
                "torsion_at_crack_ok": sum(abs(r["torsion_at_crack"] - self.settings.torsion_loss) <= TARGETS["G"][0]
                                           for r in rows),
                "no_uncovered_secondary": sum(r["bending_secondary_uncovered"] + r["torsion_secondary_uncovered"] == 0
                                              for r in rows),
                "secondary_flagged": sum(run.secondary is not None and run.secondary["rejected"] for run in self.runs),
                "refinement_supported": sum(run.refinement is not None and run.refinement["p_value"] < 0.05
                                            for run in self.runs),
                "converged": sum(r["converged"] for r in rows)}


def realisation_run(settings: Z24StudySettings, nodes: np.ndarray, bridge: BridgeSetup | None = None) -> SeedRun:
    """One realisation: the simulated study of ``settings`` reduced to its :class:`SeedRun` (per-node
    values at ``nodes``, m).  What a worker of :func:`run_seeds_study` runs (``bridge``: default
    the default bridge model, built in the worker)."""
    study = run_simulated_study(settings, bridge=bridge or BridgeSetup())
    return run_summary(study, settings.seed, nodes, settings)


def run_seeds_study(settings: Z24StudySettings | None = None, n_seeds: int = 10, *, bridge: BridgeSetup | None = None,
                    progress: Callable[[str], None] | None = None, first=None, n_jobs: int = 1) -> SeedsStudy:
    """The simulated study on ``n_seeds`` noise realisations (seeds from :func:`realisation_seeds`).

    ``first``: the :class:`~frfdd.studies.z24.SimulatedStudy` of ``settings`` itself, if already
    run (it is realisation 0; ``frfdd study z24 --seeds N`` passes its single run).  An
    ``n_seeds`` that is not an integer >= 0, or whose realisations do not fit in memory, is
    refused before any work (:func:`~frfdd.studies.z24_settings.check_seed_count`).
    ``n_jobs``: worker processes (:func:`frfdd.parallel.map_tasks`; each realisation runs with
    one BLAS thread wherever it runs, so the results do not depend on ``n_jobs``); a custom
    ``bridge`` is sent to every worker, the default one built there.
    """
    check_seed_count(n_seeds, name="n_seeds")
    check_worker_count(n_jobs)

    s = settings or Z24StudySettings()
    custom = bridge
    bridge = bridge or BridgeSetup()
    nodes = bridge.functions(s.n_damage_elements).nodes
    seeds = realisation_seeds(s.seed, n_seeds)
    runs: list[SeedRun] = []

    def keep(run: SeedRun) -> None:
        runs.append(run)
        if progress:
            p = run.peaks
            progress(f"bridge seeds {len(runs)}/{n_seeds} (seed {run.seed}): bending {100 * p['bending_peak']:.1f} % "
                     f"at {p['bending_peak_x']:.1f} m, torsion {100 * p['torsion_peak']:.1f} % at "
                     f"{p['torsion_peak_x']:.1f} m")

    if first is not None:
        keep(run_summary(first, seeds[0], nodes, s))
    shared = bridge if n_jobs == 1 else custom  # a worker builds the default bridge itself
    tasks = [(replace(s, seed=seed), nodes, shared) for seed in seeds[len(runs):]]
    for run in map_tasks(realisation_run, tasks, n_jobs):
        keep(run)
    truth = dict(zip(PROPERTIES, crack_pattern(FIELD_GRID, s)))
    coarse = bridge.functions(s.n_damage_elements)
    at_elements = dict(zip(PROPERTIES, crack_pattern(coarse.centres, s)))
    best = {prop: coarse.field(best_representation(coarse, at_elements[prop]), nodes) for prop in PROPERTIES}
    return SeedsStudy(s, runs, nodes, truth, best)
