"""Accuracy tables: per category over tests, configurations correct by majority, confusions."""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from frfdd.errors import OptionError

__all__ = ["Evaluation", "evaluate"]


@dataclass(frozen=True)
class Evaluation:
    """How a detector did on labelled test sets.

    Attributes
    ----------
    categories
        Category names in table order.
    tests_correct, tests_total
        Per category: test sets identified correctly, and test sets.
    configs_correct, configs_total
        Per category: configurations whose sets were identified correctly in a strict majority
        (more than half), and configurations.
    confusions
        ``(true, predicted, count)`` of the mistakes, most frequent first.
    per_configuration
        Configuration label → fraction of its sets identified correctly.
    false_alarms, healthy_total
        Test sets of the healthy category identified as any damaged configuration, and the
        healthy sets.
    missed, damaged_total
        Test sets of damaged configurations identified as a healthy one (the damage missed,
        whatever its location), and the damaged sets.
    """

    categories: list[str]
    tests_correct: dict[str, int]
    tests_total: dict[str, int]
    configs_correct: dict[str, int]
    configs_total: dict[str, int]
    confusions: list[tuple[str, str, int]]
    per_configuration: dict[str, float]
    false_alarms: int = 0
    healthy_total: int = 0
    missed: int = 0
    damaged_total: int = 0

    @property
    def false_alarm_rate(self) -> float:
        """Fraction of healthy test sets called damaged (``nan`` without healthy sets)."""
        return self.false_alarms / self.healthy_total if self.healthy_total else float("nan")

    @property
    def missed_damage_rate(self) -> float:
        """Fraction of damaged test sets called healthy (``nan`` without damaged sets)."""
        return self.missed / self.damaged_total if self.damaged_total else float("nan")

    @property
    def accuracy(self) -> float:
        """Overall fraction of test sets identified correctly."""
        total = sum(self.tests_total.values())
        return sum(self.tests_correct.values()) / total if total else float("nan")

    def category_accuracy(self, category: str) -> float:
        """Fraction of a category's test sets identified correctly."""
        return self.tests_correct[category] / self.tests_total[category] if self.tests_total[category] else float("nan")

    def counts(self) -> dict[str, tuple[int, int]]:
        """Every figure of the table as ``(counted, out of)``: the sets or configurations behind each rate.

        Keys: ``"overall"`` and each category (test sets correct), ``"configs <category>"``
        (configurations correct by majority), ``"false alarm"`` (healthy sets called damaged)
        and ``"missed damage"`` (damaged sets called healthy).  For pooling over realisations
        (``frfdd.detect.intervals.spread_over_realisations``).

        Examples
        --------
        >>> e = evaluate(["u", "u", "d", "d"], ["d", "u", "d", "d"], {"u": "undamaged", "d": "100%"})
        >>> e.counts()["overall"], e.counts()["false alarm"], e.counts()["configs undamaged"]
        ((3, 4), (1, 2), (0, 1))
        """
        out = {"overall": (sum(self.tests_correct.values()), sum(self.tests_total.values()))}
        out.update({c: (self.tests_correct[c], self.tests_total[c]) for c in self.categories})
        out.update({f"configs {c}": (self.configs_correct[c], self.configs_total[c]) for c in self.categories})
        out["false alarm"] = (self.false_alarms, self.healthy_total)
        out["missed damage"] = (self.missed, self.damaged_total)
        return out

    def rows(self) -> list[dict]:
        """Table 3 form: one row per category plus the overall one."""
        out = [{"category": c, "tests_pct": 100 * self.category_accuracy(c),
                "configurations": f"{self.configs_correct[c]}/{self.configs_total[c]}"} for c in self.categories]
        out.append({"category": "overall", "tests_pct": 100 * self.accuracy,
                    "configurations": f"{sum(self.configs_correct.values())}/{sum(self.configs_total.values())}"})
        return out


def evaluate(true: Sequence[str], predicted: Sequence[str], category_of: Mapping[str, str],
             categories: Sequence[str] | None = None, healthy: str = "undamaged") -> Evaluation:
    """Score predictions against the truth.

    Parameters
    ----------
    true, predicted
        One label per test set.
    category_of
        Configuration label → category.
    categories
        Table order (default: order of first appearance in ``category_of``).
    healthy
        The category of the undamaged structure, for the false-alarm and missed-damage rates.

    Examples
    --------
    >>> e = evaluate(["a", "a", "a", "b"], ["a", "a", "b", "b"], {"a": "x", "b": "y"})
    >>> e.tests_correct, e.configs_correct, e.confusions
    ({'x': 2, 'y': 1}, {'x': 1, 'y': 1}, [('a', 'b', 1)])
    >>> h = evaluate(["u", "u", "d", "d"], ["d", "u", "u", "d"], {"u": "undamaged", "d": "100%"})
    >>> h.false_alarm_rate, h.missed_damage_rate
    (0.5, 0.5)
    """
    true = [str(t) for t in true]
    predicted = [str(p) for p in predicted]
    if len(true) != len(predicted):
        raise OptionError(f"{len(true)} true labels but {len(predicted)} predictions")
    unknown = sorted(set(true) - set(category_of))
    if unknown:
        raise OptionError(f"true labels without a category: {unknown[:5]}")
    order = list(categories) if categories is not None else list(dict.fromkeys(category_of.values()))
    tests_correct = {c: 0 for c in order}
    tests_total = {c: 0 for c in order}
    by_config: dict[str, list[bool]] = {}
    mistakes: Counter = Counter()
    false_alarms = healthy_total = missed = damaged_total = 0
    for t, p in zip(true, predicted):
        c = category_of[t]
        ok = t == p
        called_healthy = category_of.get(p) == healthy
        if c == healthy:
            healthy_total += 1
            false_alarms += int(not called_healthy)
        else:
            damaged_total += 1
            missed += int(called_healthy)
        tests_total[c] += 1
        tests_correct[c] += int(ok)
        by_config.setdefault(t, []).append(ok)
        if not ok:
            mistakes[(t, p)] += 1
    configs_correct = {c: 0 for c in order}
    configs_total = {c: 0 for c in order}
    for label, hits in by_config.items():
        c = category_of[label]
        configs_total[c] += 1
        configs_correct[c] += int(np.count_nonzero(hits) * 2 > len(hits))
    confusions = [(t, p, n) for (t, p), n in sorted(mistakes.items(), key=lambda kv: (-kv[1], kv[0]))]
    per_config = {label: float(np.mean(hits)) for label, hits in by_config.items()}
    return Evaluation(order, tests_correct, tests_total, configs_correct, configs_total, confusions, per_config,
                      false_alarms, healthy_total, missed, damaged_total)
