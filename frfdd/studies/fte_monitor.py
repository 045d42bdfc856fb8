"""The monitoring study: the truss measured healthy once, then damaged, located and sized from the change.

Per realisation ``k`` the rig is one assembly (diagonal scatter ``scatter_std``, seed
``scatter_seed + k``; no re-assembly between tests).  Its baseline is ``baseline_sets`` sets;
then every diagonal at each loss is measured ``sets`` times, and the healthy structure is
re-measured ``healthy`` times at the rig's temperature spread and ``healthy`` times at a later,
wider one (``later_temperature``).  The locator (:mod:`frfdd.monitor`) is built on the analyst's
updated model from the baseline alone; the rig's own solve is the truth.  Reported per loss:
located (the member, or its group), severity within ±5 and ±10 points, and the ±2σ interval's
coverage, with their spread over the realisations, and the healthy re-tests called changed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from frfdd.dynamics import ModalDamping
from frfdd.measure.features import log_magnitude_features
from frfdd.monitor import monitor_baseline
from frfdd.parallel import map_tasks
from frfdd.settings_checks import SettingCheck, check_settings, integer_at_least, is_sequence, number_in
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from frfdd.structures.fte_variants import truss_engine

__all__ = ["MonitorSettings", "MonitorRealisation", "MonitorResult", "compute_monitor", "monitor_realisation",
           "curve_rows", "monitor_bytes", "QUICK"]

PAIRS = [(o, i) for o in range(len(fte.OUTPUTS)) for i in range(len(fte.INPUTS))]


def loss_fractions(high: float) -> SettingCheck:
    """The check of a setting that is a non-empty sequence of area-loss fractions in ``(0, high)``."""
    def valid(v) -> bool:
        return is_sequence(v) and len(v) > 0 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                      and 0 < x < high for x in v)

    return SettingCheck(f"a non-empty sequence of area-loss fractions in (0, {high:g})", valid, tuple)


def _members(v) -> bool:
    names = set(fte.diagonal_names())
    return v is None or (is_sequence(v) and len(v) > 0 and all(m in names for m in v) and len(set(v)) == len(v))


#: The check of a setting naming damaged diagonals.
DIAGONAL_MEMBERS = SettingCheck("None (all 32 diagonals) or distinct diagonal names (D1F0 … D8F3)", _members,
                                lambda v: None if v is None else tuple(v))


_CHECKS = {
    "realisations": integer_at_least(1),
    "scatter_seed": integer_at_least(0),
    "scatter_std": number_in(0.0, 0.3),
    "losses": loss_fractions(0.95),
    "sets": integer_at_least(1),
    "baseline_sets": integer_at_least(1),
    "healthy": integer_at_least(1),
    "later_temperature": number_in(0.0, 0.05),
    "retests": integer_at_least(20),
    "baseline_period": integer_at_least(3),
    "members": DIAGONAL_MEMBERS,
    "seed": integer_at_least(0),
}


@dataclass(frozen=True)
class MonitorSettings:
    """What the monitoring study measures (ratios as fractions).

    Attributes
    ----------
    realisations
        Assemblies of the rig, each its own structure with its own baseline.
    scatter_seed, scatter_std
        The first assembly's seed (``+ k`` for realisation ``k``) and its diagonals' scatter.
    losses
        Area losses of each diagonal.
    sets, baseline_sets
        Sets per member and loss (each located alone), and the baseline's sets.
    healthy
        Healthy re-tests at the rig's temperature spread, and as many at ``later_temperature``.
    later_temperature
        The temperature std (common modulus) of the later healthy re-tests.
    retests
        Simulated healthy re-tests of the fitted assembly that calibrate the locator's thresholds.
    baseline_period
        Measured healthy re-tests after the baseline (:meth:`~frfdd.monitor.ChangeLocator.calibrate_retests`:
        the change threshold at 10 × their largest statistic); the healthy re-tests that are scored
        are others.
    members
        The diagonals damaged (``None``: all 32).
    seed
        Base seed of the measured sets.
    """

    realisations: int = 5
    scatter_seed: int = 500
    scatter_std: float = 0.10
    losses: tuple[float, ...] = (0.05, 0.1, 0.15, 0.25, 0.35, 0.5, 0.65, 0.9)
    sets: int = 2
    baseline_sets: int = 2
    healthy: int = 40
    later_temperature: float = 0.005
    retests: int = 100
    baseline_period: int = 5
    members: tuple[str, ...] | None = None
    seed: int = 20

    def __post_init__(self) -> None:
        check_settings(self, "monitor", _CHECKS)
        from frfdd.resources import require_memory

        for nbytes, product, way_down, subject in monitor_bytes(self):
            require_memory(nbytes, product, way_down, subject=subject)

    def with_values(self, **values) -> "MonitorSettings":
        """A copy with some settings replaced (validated like a new instance)."""
        return replace(self, **values)


#: Bytes per located set's record, and per realisation's task (its settings and parameters).
_RECORD_BYTES, _TASK_BYTES = 200, 2048


def monitor_bytes(settings, n_lines: int = 400, name: str = "monitor") -> list[tuple]:
    """Lower bounds of what a monitoring run holds at once, bytes, each with its product, a way down and what it
    is (``settings``: :class:`MonitorSettings` or another run's with ``realisations``, ``members``,
    ``losses`` and ``sets``; ``name``: its settings' name in the messages).

    * the largest batch of sets measured at once (complex H1 estimates, 16 B per value);
    * the record of every located set of every realisation;
    * the task of every realisation.
    """
    from frfdd.resources import format_count

    n_members = len(settings.members or fte.diagonal_names())
    batch, key = max((int(getattr(settings, k, 0)), k) for k in ("sets", "healthy", "baseline_sets", "baseline_period"))
    realisations = int(settings.realisations)
    located = realisations * n_members * len(settings.losses) * int(settings.sets)
    features = len(PAIRS) * n_lines
    return [
        (16.0 * batch * features, f"{format_count(batch)} sets × {n_lines} lines × {len(PAIRS)} FRFs",
         f"use fewer ({name}.{key})", f"{name}.{key} = {batch}: one batch of measured sets"),
        (float(_RECORD_BYTES) * located,
         f"{format_count(realisations)} realisations × {n_members} members × {len(settings.losses)} losses × "
         f"{format_count(int(settings.sets))} sets", "use fewer sets or realisations (--sets, --realisations)",
         f"{name}.realisations = {realisations}, {name}.sets = {settings.sets}: the located sets' records"),
        (float(_TASK_BYTES) * realisations, f"{format_count(realisations)} realisation tasks",
         "use fewer realisations (--realisations)", f"{name}.realisations = {realisations}: the tasks")]


#: The reduced run for CI: one realisation, four members, two losses, few re-tests.
QUICK = dict(realisations=1, losses=(0.25, 0.5), sets=1, healthy=5, retests=20,
             members=("D1F0", "D3F2", "D6F1", "D8F3"))


@dataclass(frozen=True)
class MonitorRealisation:
    """One realisation's figures.

    Attributes
    ----------
    index
        Realisation ``k``.
    curve
        Loss → ``(located, within 5 points, within 10 points, covered)`` fractions.
    false_alarms, later_false_alarms
        Healthy re-tests called changed, at the rig's and at the later temperature spread.
    factor_error
        RMS error of the fitted diagonals' log factors against the rig's (mean removed).
    model_form
        :func:`~frfdd.monitor.model_form_std`'s estimate of it.
    setup_s, per_test_s
        The locator's set-up, and the time per located test, s.
    sets
        Per damaged set: ``(member, loss, located member, severity, severity std, its noise part)``.
    """

    index: int
    curve: dict
    false_alarms: float
    later_false_alarms: float
    factor_error: float
    model_form: float
    setup_s: float
    per_test_s: float
    sets: tuple = ()


@dataclass(frozen=True)
class MonitorResult:
    """The study's realisations and its time."""

    settings: MonitorSettings
    realisations: list
    elapsed_s: float


def monitor_realisation(k: int, settings: MonitorSettings, params: fte.Parameters, damping: ModalDamping
                        ) -> MonitorRealisation:
    """Realisation ``k`` of the study (see the module notes)."""
    started = time.perf_counter()
    rig = VirtualRig(RigSettings(scatter_std=settings.scatter_std, scatter_seed=settings.scatter_seed + k,
                                 reassembly_std=0.0))
    engine = truss_engine(params, damping, rig.lines)
    base = rig.measure_data(fte.UNDAMAGED, settings.baseline_sets, seed=settings.seed + 1000 + k)
    period = rig.measure_data(fte.UNDAMAGED, settings.baseline_period, seed=settings.seed + 4000 + k)
    members = list(settings.members or fte.diagonal_names())
    monitor = monitor_baseline(engine, base, members, pairs=PAIRS, period=period, retests=settings.retests, seed=k)
    fit, locator, baseline = monitor.fit, monitor.locator, monitor.baseline
    names = engine.parts.factor_names
    error = np.log([rig.scatter[n] for n in names[:32]]) - fit.values[:32]
    setup = time.perf_counter() - started
    started, n_tests = time.perf_counter(), 0

    def changed(rows) -> float:
        return float(np.mean([locator.locate(baseline, x[None]).state != "no change" for x in rows]))

    healthy = log_magnitude_features(rig.measure_data(fte.UNDAMAGED, settings.healthy, seed=settings.seed + 2000 + k), PAIRS)
    later_rig = VirtualRig(rig.settings.with_values(temperature_std=settings.later_temperature))
    later = log_magnitude_features(later_rig.measure_data(fte.UNDAMAGED, settings.healthy,
                                                          seed=settings.seed + 3000 + k), PAIRS)
    false_alarms, later_false_alarms = changed(healthy), changed(later)
    n_tests += 2 * settings.healthy
    curve, sets = {}, []
    for loss in settings.losses:
        rows = []
        for m in members:
            damage = fte.Damage(area_loss=((m, loss),), label=f"{m}-{round(100 * loss)}", category="ladder")
            for x in log_magnitude_features(rig.measure_data(damage, settings.sets, seed=settings.seed + k), PAIRS):
                found = locator.locate(baseline, x[None])
                own = found.member == m
                rows.append((found.state != "no change" and m in found.group,
                             own and abs(found.severity - loss) <= 0.05, own and abs(found.severity - loss) <= 0.10,
                             own and found.interval[0] <= loss <= found.interval[1]))
                sets.append((m, float(loss), found.member or "", found.severity, found.severity_std,
                             found.severity_noise_std))
            rig.forget(damage)
        n_tests += len(rows)
        curve[float(loss)] = tuple(float(v) for v in np.mean(rows, axis=0))
    return MonitorRealisation(k, curve, false_alarms, later_false_alarms, float(np.std(error)),
                              monitor.changes.model_form, setup,
                              (time.perf_counter() - started) / n_tests, tuple(sets))


def compute_monitor(settings: MonitorSettings, params: fte.Parameters, damping: ModalDamping, *, n_jobs: int = 1,
                    progress: Callable[[str], None] | None = None) -> MonitorResult:
    """Every realisation of the study (one task each, on ``n_jobs`` workers; the figures do not depend on them)."""
    say = progress or (lambda message: None)
    started = time.perf_counter()
    say(f"[monitor] {settings.realisations} realisation(s) × {len(settings.members or fte.diagonal_names())} members "
        f"× {len(settings.losses)} losses × {settings.sets} set(s), {2 * settings.healthy} healthy re-tests each")
    tasks = [(k, settings, params, damping) for k in range(settings.realisations)]
    realisations = []
    for r in map_tasks(monitor_realisation, tasks, n_jobs):
        say(f"  realisation {r.index}: set-up {r.setup_s:.0f} s, {r.per_test_s:.2f} s per test")
        realisations.append(r)
    return MonitorResult(settings, realisations, time.perf_counter() - started)


def curve_rows(result: MonitorResult) -> list[dict]:
    """The detection curve: per loss, the mean and range over the realisations of each figure (%)."""
    rows = []
    for loss in result.settings.losses:
        values = np.array([r.curve[float(loss)] for r in result.realisations]) * 100.0
        row = {"loss_pct": round(100 * loss)}
        for j, name in enumerate(("located", "within_5", "within_10", "covered")):
            row[f"{name}_pct"] = round(float(values[:, j].mean()), 1)
            row[f"{name}_min_pct"] = round(float(values[:, j].min()), 1)
            row[f"{name}_max_pct"] = round(float(values[:, j].max()), 1)
        rows.append(row)
    return rows


def settings_record(settings: MonitorSettings) -> dict:
    """The settings as written to the report."""
    return asdict(settings)
