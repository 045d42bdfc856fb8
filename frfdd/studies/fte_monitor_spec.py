"""The model-based identifier on the truss paper's protocol: every configuration a new re-assembly of the diagonals.

Per realisation ``k`` the rig keeps its member scatter (``scatter_seed + k``) and re-assembles
every diagonal for each configuration (``reassembly_seed + k``, the rig's ``reassembly_std``), as
the detection study's test sets are.  Each damaged set is fitted on its own
(:func:`frfdd.monitor.reassembled.identify_softest`, started from a fit of the healthy
configuration) and its softest diagonal named.  Reported per loss: located (the softest is the
damaged one), located with the change test passed, severity within ±10 points, and beside them
:func:`~frfdd.detect.severity.known_factor_bound` for the rig's scatter: what a detector that knew
every diagonal's stiffness exactly would reach.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from frfdd.detect.severity import known_factor_bound
from frfdd.dynamics import ModalDamping
from frfdd.monitor import feature_noise, fit_baseline
from frfdd.monitor.reassembled import identify_softest
from frfdd.parallel import map_tasks
from frfdd.settings_checks import check_settings, integer_at_least
from frfdd.studies.fte_monitor import DIAGONAL_MEMBERS, PAIRS, loss_fractions, monitor_bytes
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from frfdd.structures.fte_variants import truss_engine

__all__ = ["SpecProtocolSettings", "spec_protocol_realisation", "compute_spec_protocol", "spec_protocol_rows"]

_CHECKS = {
    "realisations": integer_at_least(1),
    "scatter_seed": integer_at_least(0),
    "reassembly_seed": integer_at_least(0),
    "losses": loss_fractions(1.0),
    "sets": integer_at_least(1),
    "members": DIAGONAL_MEMBERS,
    "seed": integer_at_least(0),
}


@dataclass(frozen=True)
class SpecProtocolSettings:
    """What the spec-protocol run measures.

    Attributes
    ----------
    realisations
        Realisations of the rig's member scatter and re-assembly seeds.
    scatter_seed, reassembly_seed
        The first realisation's seeds (``+ k`` for realisation ``k``).
    losses
        Area losses of each diagonal.
    sets
        Sets per member and loss, each fitted alone.
    members
        The diagonals damaged (``None``: all 32).
    seed
        Base seed of the measured sets.
    """

    realisations: int = 5
    scatter_seed: int = 500
    reassembly_seed: int = 2003
    losses: tuple[float, ...] = (0.25, 0.35)
    sets: int = 2
    members: tuple[str, ...] | None = None
    seed: int = 20

    def __post_init__(self) -> None:
        check_settings(self, "spec protocol", _CHECKS)
        from frfdd.resources import require_memory

        for nbytes, product, way_down, subject in monitor_bytes(self, name="spec protocol"):
            require_memory(nbytes, product, way_down, subject=subject)

    def with_values(self, **values) -> "SpecProtocolSettings":
        """A copy with some settings replaced (validated like a new instance)."""
        return replace(self, **values)


def spec_protocol_realisation(k: int, settings: SpecProtocolSettings, params: fte.Parameters,
                              damping: ModalDamping) -> dict:
    """Realisation ``k``: per loss, ``(located, located and changed, within 10 points)`` fractions, and the time."""
    started = time.perf_counter()
    rig = VirtualRig(RigSettings(scatter_seed=settings.scatter_seed + k, reassembly_seed=settings.reassembly_seed + k))
    engine = truss_engine(params, damping, rig.lines)
    noise = feature_noise(engine, PAIRS)
    start = fit_baseline(engine, rig.measure_data(fte.UNDAMAGED, 2, seed=settings.seed + 1000 + k), PAIRS, noise)
    diagonals = list(fte.diagonal_names())
    members = list(settings.members or diagonals)
    curve, n_tests = {}, 0
    for loss in settings.losses:
        rows = []
        for m in members:
            damage = fte.Damage(area_loss=((m, loss),), label=f"{m}-{round(100 * loss)}", category="ladder")
            for x in rig.measure_data(damage, settings.sets, seed=settings.seed + k):
                found = identify_softest(engine, x, diagonals, PAIRS, noise, start=start)
                rows.append((found.member == m, found.member == m and found.state == "damaged",
                             found.member == m and abs(found.severity - loss) <= 0.10))
            rig.forget(damage)
        n_tests += len(rows)
        curve[float(loss)] = tuple(float(v) for v in np.mean(rows, axis=0))
    return {"index": k, "curve": curve, "per_test_s": (time.perf_counter() - started) / max(n_tests, 1),
            "scatter": (rig.settings.scatter_std, rig.settings.reassembly_std)}


def compute_spec_protocol(settings: SpecProtocolSettings, params: fte.Parameters, damping: ModalDamping, *,
                          n_jobs: int = 1, progress: Callable[[str], None] | None = None) -> list[dict]:
    """Every realisation (one task each, on ``n_jobs`` workers; the figures do not depend on them)."""
    say = progress or (lambda message: None)
    tasks = [(k, settings, params, damping) for k in range(settings.realisations)]
    out = []
    for r in map_tasks(spec_protocol_realisation, tasks, n_jobs):
        say(f"  spec protocol, realisation {r['index']}: {r['per_test_s']:.2f} s per test")
        out.append(r)
    return out


def spec_protocol_rows(settings: SpecProtocolSettings, realisations: list[dict]) -> list[dict]:
    """Per loss: the mean and range over the realisations (%), and the known-factor bound (%)."""
    rows = []
    for loss in settings.losses:
        values = np.array([r["curve"][float(loss)] for r in realisations]) * 100.0
        bound = known_factor_bound(float(loss), realisations[0]["scatter"], len(fte.diagonal_names()))
        row = {"loss_pct": round(100 * loss)}
        for j, name in enumerate(("located", "located_changed", "within_10")):
            row[f"{name}_pct"] = round(float(values[:, j].mean()), 1)
            row[f"{name}_min_pct"] = round(float(values[:, j].min()), 1)
        row["bound_located_pct"] = round(100 * bound.located, 1)
        row["bound_within_10_pct"] = round(100 * bound.within, 1)
        rows.append(row)
    return rows
