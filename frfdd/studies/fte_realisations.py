"""Realisations of the as-built truss for the detection study, and Table 3 over them.

The as-built structure of ``shared/specs/fte-study.md`` §1 is one random draw: the diagonals'
fixed scatter (``rig.scatter_seed``) and the per-configuration re-assembly scatter
(``rig.reassembly_seed``).  A detector's accuracy is a property of the method only if it holds
over draws, so the detection study tests every detector on K *realisations* — K other draws of
the structure with their own test sets — and reports each figure as mean, min, max and a 95 %
interval over them (:mod:`frfdd.detect.intervals`, which says why that interval); the settings'
own draw (the *default draw*, on which the study's defaults were chosen) is reported beside
them as a detail and kept out of the statistics.

Seeds: realisation ``i`` (1-based) is the ``i``-th child of
``numpy.random.SeedSequence([scatter_seed, reassembly_seed]).spawn(K)``, whose first two
32-bit words are its scatter and re-assembly seeds, and the ``i``-th child of
``SeedSequence([test_seed]).spawn(K)`` gives its test-set seed and the seed of its measured
undamaged baseline (the shift method's).  Children do not depend on K: realisation 3 is the
same in a run of 5 and of 10; a change of either structure seed gives other realisations.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.detect.evaluation import Evaluation
from frfdd.detect.intervals import INTERVAL_METHOD, Spread, spread_over_realisations
from frfdd.errors import OptionError
from frfdd.structures.fte_rig import RigSettings

__all__ = ["Draw", "Outcome", "detection_summary", "configurations_per_draw", "confusion_rows", "default_draw", "draw_record", "draw_rows",
           "figure_names", "per_draw_table", "pooled_confusions", "realisation_draws", "realisation_table",
           "spread_table", "summarise"]


@dataclass(frozen=True)
class Draw:
    """One as-built structure that test sets are measured on.

    Attributes
    ----------
    name
        ``"default"`` (the settings' own seeds) or ``"R1"`` … ``"RK"``.
    index
        0 for the default draw, ``i`` for realisation ``Ri``.
    rig
        The virtual rig of this structure (its scatter and re-assembly seeds).
    test_seed
        Base seed of its test sets.
    baseline_seed
        Seed of its measured undamaged baseline set; ``None``: the study's given baseline (the
        update's measured set, the default draw).
    """

    name: str
    index: int
    rig: RigSettings
    test_seed: int
    baseline_seed: int | None = None

    def seeds(self) -> dict[str, int | None]:
        """The seeds that make this draw, for the outputs."""
        return {"scatter_seed": self.rig.scatter_seed, "reassembly_seed": self.rig.reassembly_seed,
                "test_seed": self.test_seed, "baseline_seed": self.baseline_seed}


def default_draw(rig: RigSettings, test_seed: int) -> Draw:
    """The settings' own structure and test seed (the single draw the study reported before realisations)."""
    return Draw("default", 0, rig, int(test_seed), None)


def realisation_draws(rig: RigSettings, test_seed: int, k: int) -> list[Draw]:
    """K independent realisations of the as-built structure, derived from the settings' seeds.

    Parameters
    ----------
    rig
        The study's rig; each realisation keeps all its values but the two structure seeds.
    test_seed
        The study's test seed (each realisation gets its own, derived from it).
    k
        Number of realisations, ≥ 1.

    Returns
    -------
    list of Draw
        ``R1`` … ``Rk``; the same for the same seeds, whatever the thread or worker count.

    Raises
    ------
    ValueError
        For ``k < 1``.

    Examples
    --------
    >>> draws = realisation_draws(RigSettings(), 1000, 3)
    >>> [d.name for d in draws], draws[0].rig.reassembly_seed != RigSettings().reassembly_seed
    (['R1', 'R2', 'R3'], True)
    >>> realisation_draws(RigSettings(), 1000, 5)[:3] == draws
    True
    """
    if int(k) < 1:
        raise OptionError(f"k = {k}: must be an integer >= 1")
    out = []
    for i in range(int(k)):
        structure = np.random.SeedSequence([rig.scatter_seed, rig.reassembly_seed], spawn_key=(i,))
        sets = np.random.SeedSequence([int(test_seed)], spawn_key=(i,))
        scatter, reassembly = (int(v) for v in structure.generate_state(2))
        test, baseline = (int(v) for v in sets.generate_state(2))
        out.append(Draw(f"R{i + 1}", i + 1, rig.with_values(scatter_seed=scatter, reassembly_seed=reassembly),
                        test, baseline))
    return out


def figure_names(categories: Sequence[str]) -> list[str]:
    """The figures of Table 3, in table order (the keys of :meth:`Evaluation.counts`)."""
    return ["overall", *categories, *(f"configs {c}" for c in categories), "false alarm", "missed damage"]


def summarise(per_realisation: Sequence[Mapping[str, Evaluation]]) -> dict[str, dict[str, Spread]]:
    """Detector → figure → :class:`Spread` over the realisations (each a detector → Evaluation map)."""
    if not per_realisation:
        return {}
    out: dict[str, dict[str, Spread]] = {}
    for name in per_realisation[0]:
        counts = [evaluations[name].counts() for evaluations in per_realisation]
        out[name] = {figure: spread_over_realisations([c[figure][0] for c in counts], [c[figure][1] for c in counts])
                     for figure in counts[0]}
    return out


def configurations_per_draw(s: Spread) -> int:
    """How many configurations (or sets) one realisation holds of a figure."""
    return round(s.trials / max(len(s.values), 1))


def _pct(value: float) -> str:
    return "n/a" if np.isnan(value) else f"{100 * value:.1f}"


def _cell(s: Spread, worst: str = "min") -> str:
    extreme = s.min if worst == "min" else s.max
    return f"{_pct(s.mean)} [{_pct(s.low)}, {_pct(s.high)}] {worst} {_pct(extreme)}"


def realisation_table(summary: Mapping[str, Mapping[str, Spread]], categories: Sequence[str],
                      paper: Mapping[str, Mapping]) -> list[dict]:
    """Table 3 over realisations, one row per detector.

    Hit rates read ``mean [95 % interval] min`` and error rates ``mean [95 % interval] max``
    (per cent of test sets); configurations correct by majority as the mean count and the
    lowest count over the realisations; the paper's numbers beside them.
    """
    rows = []
    for name, figures in summary.items():
        row: dict = {"detector": name, "overall tests %": _cell(figures["overall"])}
        for c in categories:
            row[f"{c} tests %"] = _cell(figures[c])
        configs = [figures[f"configs {c}"] for c in categories]
        totals = [configurations_per_draw(s) for s in configs]
        row["configs correct, mean"] = " ".join(f"{s.mean * n:.1f}/{n}" for s, n in zip(configs, totals))
        row["configs correct, min"] = " ".join(f"{s.min * n:.0f}" for s, n in zip(configs, totals))
        row["false alarm %"] = _cell(figures["false alarm"], "max")
        row["missed damage %"] = _cell(figures["missed damage"], "max")
        row["paper overall %"] = paper.get(name, {}).get("overall_tests_pct", "")
        row["paper configs (u/50/100/double)"] = " ".join(paper[name][c] for c in categories) if name in paper else ""
        rows.append(row)
    return rows


def spread_table(summary: Mapping[str, Mapping[str, Spread]], categories: Sequence[str],
                 paper: Mapping[str, Mapping]) -> list[dict]:
    """Every figure of every detector over the realisations, one row each, in per cent (numbers only)."""
    rows = []
    for name, figures in summary.items():
        for figure in figure_names(categories):
            s = figures[figure]
            paper_value = ""
            if name in paper:
                if figure == "overall":
                    paper_value = paper[name]["overall_tests_pct"]
                elif figure.startswith("configs "):
                    paper_value = paper[name][figure[len("configs "):]]
            rows.append({"detector": name, "figure": figure, "mean %": 100 * s.mean, "min %": 100 * s.min,
                         "max %": 100 * s.max, "95% low %": 100 * s.low, "95% high %": 100 * s.high,
                         "pooled": f"{s.successes}/{s.trials}", "paper": paper_value})
    return rows


def per_draw_table(draws: Sequence[Draw], evaluations: Sequence[Mapping[str, Evaluation]],
                   categories: Sequence[str]) -> list[dict]:
    """One row per draw and detector: its seeds and its Table 3 figures (per cent of test sets)."""
    rows = []
    for draw, by_detector in zip(draws, evaluations):
        for name, e in by_detector.items():
            row: dict = {"draw": draw.name, "scatter_seed": draw.rig.scatter_seed,
                         "reassembly_seed": draw.rig.reassembly_seed, "test_seed": draw.test_seed, "detector": name,
                         "overall tests %": 100 * e.accuracy}
            for c in categories:
                row[f"{c} tests %"] = 100 * e.category_accuracy(c)
            row["configs (u/50/100/double)"] = " ".join(f"{e.configs_correct[c]}/{e.configs_total[c]}"
                                                        for c in categories)
            row["false alarm %"] = 100 * e.false_alarm_rate
            row["missed damage %"] = 100 * e.missed_damage_rate
            rows.append(row)
    return rows


def pooled_confusions(per_realisation: Sequence[Mapping[str, Evaluation]], top: int = 10) -> list[dict]:
    """The most frequent mistakes per detector, counted over all realisations.

    Columns: the pooled count, in how many realisations the mistake occurs, and its count in
    each (``R1 R2 …``, space-separated); ties by (true, identified) label.
    """
    rows: list[dict] = []
    if not per_realisation:
        return rows
    for name in per_realisation[0]:
        counts = [Counter({(t, p): n for t, p, n in evaluations[name].confusions}) for evaluations in per_realisation]
        pooled: Counter = sum(counts, Counter())
        for (t, p), n in sorted(pooled.items(), key=lambda kv: (-kv[1], kv[0]))[:top]:
            rows.append({"detector": name, "true": t, "identified": p, "count": n,
                         "realisations": sum(1 for c in counts if c[(t, p)]),
                         "per realisation": " ".join(str(c[(t, p)]) for c in counts)})
    return rows


def _accuracy(e: Evaluation, categories: Sequence[str]) -> dict[str, float]:
    return {**{c: 100 * e.category_accuracy(c) for c in categories}, "overall": 100 * e.accuracy}


def draw_record(draw: Draw, evaluations: Mapping[str, Evaluation], categories: Sequence[str]) -> dict:
    """One draw's seeds and figures for ``detection_summary.json`` (per cent)."""
    return {"name": draw.name, **draw.seeds(),
            "accuracy": {name: _accuracy(e, categories) for name, e in evaluations.items()},
            "configurations_correct": {name: {c: f"{e.configs_correct[c]}/{e.configs_total[c]}" for c in categories}
                                       for name, e in evaluations.items()},
            "error_rates_pct": {name: {"false_alarm": 100 * e.false_alarm_rate,
                                       "missed_damage": 100 * e.missed_damage_rate}
                                for name, e in evaluations.items()}}


def draw_rows(evaluations: Mapping[str, Evaluation], categories: Sequence[str],
              paper: Mapping[str, Mapping]) -> list[dict]:
    """Table 3 of one draw in the paper's form (configurations correct per category), the paper beside it."""
    table = []
    for name, e in evaluations.items():
        row: dict = {"detector": name}
        for c in categories:
            row[f"{c} tests %"] = 100 * e.category_accuracy(c)
            row[f"{c} configs"] = f"{e.configs_correct[c]}/{e.configs_total[c]}"
        row["overall tests %"] = 100 * e.accuracy
        row["false alarm %"] = 100 * e.false_alarm_rate
        row["missed damage %"] = 100 * e.missed_damage_rate
        row["paper overall %"] = paper.get(name, {}).get("overall_tests_pct", "")
        row["paper configs (u/50/100/double)"] = " ".join(paper[name][c] for c in categories) if name in paper else ""
        table.append(row)
    return table


def confusion_rows(evaluations: Mapping[str, Evaluation]) -> list[dict]:
    """The ten most frequent mistakes per detector of one draw."""
    return [{"detector": name, "true": t, "identified": p, "count": n}
            for name, e in evaluations.items() for t, p, n in e.confusions[:10]]


@dataclass(frozen=True)
class Outcome:
    """The scored draws: default first, then the realisations, and the spread over the realisations."""

    draws: list[Draw]
    evaluations: list[dict[str, Evaluation]]
    summary: dict[str, dict[str, Spread]]


def detection_summary(outcome: Outcome, settings: dict, n_sets: int, table: list[dict], categories: Sequence[str],
                      paper: Mapping[str, Mapping]) -> dict:
    """``detection_summary.json`` without catalogue and times; the top-level figures are realisation means.

    ``settings``: the detection settings as a dict; ``table``: Table 3's rows; ``paper``: the paper's figures.
    """
    means = outcome.summary
    n_states = len(outcome.evaluations[0][next(iter(outcome.evaluations[0]))].per_configuration)

    def configurations(s: Spread) -> str:
        n = configurations_per_draw(s)
        return f"{s.mean * n:.1f}/{n}"

    return {
        "settings": settings, "n_test_sets": n_states * n_sets * len(outcome.draws),
        "n_test_sets_per_draw": n_states * n_sets,
        "accuracy": {name: {**{c: 100 * f[c].mean for c in categories}, "overall": 100 * f["overall"].mean}
                     for name, f in means.items()},
        "configurations_correct": {name: {c: configurations(f[f"configs {c}"]) for c in categories}
                                   for name, f in means.items()},
        "error_rates_pct": {name: {"false_alarm": 100 * f["false alarm"].mean,
                                   "missed_damage": 100 * f["missed damage"].mean} for name, f in means.items()},
        "realisations": {
            "k": len(outcome.draws) - 1, "interval": INTERVAL_METHOD,
            "seeds": "child i of numpy SeedSequence([rig.scatter_seed, rig.reassembly_seed]) and of "
                     "SeedSequence([detection.test_seed]), spawn_key (i,)",
            "summary_pct": {name: {figure: s.as_dict(100.0) for figure, s in f.items()} for name, f in means.items()},
            "per_realisation": [draw_record(d, e, categories)
                                for d, e in zip(outcome.draws[1:], outcome.evaluations[1:])],
            "confusions": pooled_confusions(outcome.evaluations[1:]),
        },
        "default_draw": draw_record(outcome.draws[0], outcome.evaluations[0], categories),
        "table3": table,
        "paper": dict(paper),
    }
