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

from frfdd.errors import ModelError
from frfdd.structures.z24_states import BridgeSetup
from frfdd.studies.z24_settings import Z24StudySettings, check_seed_count
from frfdd.studies.z24_stages import FIELD_GRID, PROPERTIES

__all__ = [
    "TARGETS",
    "SeedRun",
    "SeedsStudy",
    "realisation_seeds",
    "run_seeds_study",
    "run_summary",
    "secondary_losses",
]

#: The issue's targets: (loss tolerance in points, location tolerance in m) per property.
TARGETS = {"E": (0.05, 3.0), "G": (0.06, 3.0)}
#: A loss this large (fraction) away from the crack zone is a secondary loss.
SECONDARY_LOSS = 0.10
LABELS = {"E": "bending", "G": "torsion"}


def realisation_seeds(seed: int, n_seeds: int) -> list[int]:
    """The seeds of ``n_seeds`` realisations: ``seed, seed + 2, …`` (stage 2 adds 1 to each)."""
    if int(n_seeds) != n_seeds or n_seeds < 1:
        raise ModelError(f"the number of seeds must be an integer >= 1, got {n_seeds!r}")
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
    node_values, node_std, held = {}, {}, {}
    for prop in PROPERTIES:
        functions = stage.fields[prop]
        node_values[prop] = stage.field(prop, nodes)
        std = study.uncertainty2.field_std(functions.field_matrix(nodes), stage.columns(prop))
        own = study.uncertainty2.std[stage.columns(prop)]
        held_x = [float(functions.nodes[j]) for j in functions.held_zero if 0 < j < functions.nodes.size - 1]
        for i, x in enumerate(nodes):
            at = [k for k, j in enumerate(functions.free_nodes) if abs(functions.nodes[j] - x) <= 1e-9]
            if any(abs(x - h) <= 1e-9 for h in held_x) or (at and not np.isfinite(own[at[0]])) or x in (nodes[0], nodes[-1]):
                std[i] = np.nan
        node_std[prop] = std
        held[prop] = held_x
    rows = study.stage1.comparison + stage.comparison
    refinement = None
    if study.refinement is not None and study.refinement.coarse:
        from frfdd.studies.z24_refinement import refinement_support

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
                   _weights(stage))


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
    """

    settings: Z24StudySettings
    runs: list
    nodes: np.ndarray
    truth: dict

    def node_rows(self) -> list[dict]:
        """Per property and interior node: truth, mean, std, 5 % and 95 % of the identified loss
        over the realisations, the median single-run posterior std and their ratio, and in how
        many realisations the node was held as not determined."""
        rows = []
        for prop in PROPERTIES:
            true_at_nodes = np.interp(self.nodes, FIELD_GRID, self.truth[prop])
            values = np.array([run.node_values[prop] for run in self.runs])
            stds = np.array([run.node_std[prop] for run in self.runs])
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
            row["converged"] = run.converged
            row["max_frequency_error"] = run.max_frequency_error
            row["min_mac"] = run.min_mac
            rows.append(row)
        return rows

    def counts(self) -> dict:
        """How many realisations meet each target (and the number of realisations).

        ``torsion_value_ok`` scores the torsion peak wherever it lies (a secondary peak of the
        right size counts); ``torsion_at_crack_ok`` the largest torsion loss within ±3 m of the
        crack centre; ``torsion_ok`` the peak's value and place."""
        rows = self.peak_rows()
        return {"runs": len(rows), "bending_ok": sum(r["bending_ok"] for r in rows),
                "torsion_ok": sum(r["torsion_ok"] for r in rows),
                "torsion_value_ok": sum(abs(r["torsion_peak"] - self.settings.torsion_loss) <= TARGETS["G"][0]
                                        for r in rows),
                "torsion_at_crack_ok": sum(abs(r["torsion_at_crack"] - self.settings.torsion_loss) <= TARGETS["G"][0]
                                           for r in rows),
                "no_uncovered_secondary": sum(r["bending_secondary_uncovered"] + r["torsion_secondary_uncovered"] == 0
                                              for r in rows),
                "refinement_supported": sum(run.refinement is not None and run.refinement["p_value"] < 0.05
                                            for run in self.runs),
                "converged": sum(r["converged"] for r in rows)}


def run_seeds_study(settings: Z24StudySettings | None = None, n_seeds: int = 10, *, bridge: BridgeSetup | None = None,
                    progress: Callable[[str], None] | None = None, first=None) -> SeedsStudy:
    """The simulated study on ``n_seeds`` noise realisations (seeds from :func:`realisation_seeds`).

    ``first``: the :class:`~frfdd.studies.z24.SimulatedStudy` of ``settings`` itself, if already
    run (it is realisation 0; ``frfdd study z24 --seeds N`` passes its single run).  An
    ``n_seeds`` that is not an integer >= 0, or whose realisations do not fit in memory, is
    refused before any work (:func:`~frfdd.studies.z24_settings.check_seed_count`).
    """
    from frfdd.studies.z24 import crack_pattern, run_simulated_study

    check_seed_count(n_seeds, name="n_seeds")

    s = settings or Z24StudySettings()
    bridge = bridge or BridgeSetup()
    runs = []
    for k, seed in enumerate(realisation_seeds(s.seed, n_seeds)):
        if k == 0 and first is not None:
            study = first
        else:
            study = run_simulated_study(replace(s, seed=seed), bridge=bridge)
        runs.append(run_summary(study, seed, bridge.functions(s.n_damage_elements).nodes, replace(s, seed=seed)))
        if progress:
            p = study.peaks
            progress(f"bridge seeds {k + 1}/{n_seeds} (seed {seed}): bending {100 * p['bending_peak']:.1f} % at "
                     f"{p['bending_peak_x']:.1f} m, torsion {100 * p['torsion_peak']:.1f} % at {p['torsion_peak_x']:.1f} m")
    truth = dict(zip(PROPERTIES, crack_pattern(FIELD_GRID, s)))
    return SeedsStudy(s, runs, bridge.functions(s.n_damage_elements).nodes, truth)
