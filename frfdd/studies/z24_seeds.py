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
from frfdd.studies.z24_settings import Z24StudySettings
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


def run_summary(study, seed: int) -> SeedRun:
    """A :class:`SeedRun` from a :class:`~frfdd.studies.z24.SimulatedStudy`."""
    stage = study.stage2
    node_values, node_std, held = {}, {}, {}
    for prop in PROPERTIES:
        functions = stage.fields[prop]
        nodes = functions.nodes
        node_values[prop] = stage.field(prop, nodes)
        std = np.full(nodes.size, np.nan)
        std[functions.free_nodes] = study.uncertainty2.std[stage.columns(prop)]
        node_std[prop] = std
        held[prop] = [float(nodes[j]) for j in functions.held_zero if 0 < j < nodes.size - 1]
    rows = study.stage1.comparison + stage.comparison
    return SeedRun(seed, dict(study.peaks), {prop: stage.field(prop, FIELD_GRID) for prop in PROPERTIES},
                   dict(study.band), node_values, node_std, held,
                   bool(study.stage1.result.converged and stage.result.converged),
                   max(abs(r["after_error"]) for r in rows), min(r["mac_after"] for r in rows))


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
                secondary = secondary_losses(FIELD_GRID, run.fields[prop], run.band[prop], s)
                row[f"{label}_secondary"] = "; ".join(
                    f"{100 * r['loss']:.0f} % at {r['peak_x_m']:.1f} m ({'significant' if r['significant'] else 'within 2σ'})"
                    for r in secondary) or "none"
                row[f"{label}_secondary_uncovered"] = sum(r["significant"] for r in secondary)
            row["converged"] = run.converged
            row["max_frequency_error"] = run.max_frequency_error
            row["min_mac"] = run.min_mac
            rows.append(row)
        return rows

    def counts(self) -> dict:
        """How many realisations meet each target (and the number of realisations)."""
        rows = self.peak_rows()
        return {"runs": len(rows), "bending_ok": sum(r["bending_ok"] for r in rows),
                "torsion_ok": sum(r["torsion_ok"] for r in rows),
                "torsion_value_ok": sum(abs(r["torsion_peak"] - self.settings.torsion_loss) <= TARGETS["G"][0]
                                        for r in rows),
                "no_uncovered_secondary": sum(r["bending_secondary_uncovered"] + r["torsion_secondary_uncovered"] == 0
                                              for r in rows),
                "converged": sum(r["converged"] for r in rows)}


def run_seeds_study(settings: Z24StudySettings | None = None, n_seeds: int = 10, *, bridge: BridgeSetup | None = None,
                    progress: Callable[[str], None] | None = None) -> SeedsStudy:
    """The simulated study on ``n_seeds`` noise realisations (seeds from :func:`realisation_seeds`)."""
    from frfdd.studies.z24 import crack_pattern, run_simulated_study

    s = settings or Z24StudySettings()
    bridge = bridge or BridgeSetup()
    runs = []
    for k, seed in enumerate(realisation_seeds(s.seed, n_seeds)):
        study = run_simulated_study(replace(s, seed=seed), bridge=bridge)
        runs.append(run_summary(study, seed))
        if progress:
            p = study.peaks
            progress(f"bridge seeds {k + 1}/{n_seeds} (seed {seed}): bending {100 * p['bending_peak']:.1f} % at "
                     f"{p['bending_peak_x']:.1f} m, torsion {100 * p['torsion_peak']:.1f} % at {p['torsion_peak_x']:.1f} m")
    truth = dict(zip(PROPERTIES, crack_pattern(FIELD_GRID, s)))
    return SeedsStudy(s, runs, bridge.functions(s.n_damage_elements).nodes, truth)
