"""Robustness of the truss detectors: accuracy against each nuisance, and severities not in the catalogue.

Implements the robustness part of ``shared/specs/fte-study.md`` §3.  The detectors of Table 3 are
trained once (the updated model, physics-based training, :func:`~frfdd.studies.fte_detectors.train_detectors`)
and then tested on as-built structures that differ from the study's rig in one nuisance at a time:

=====================  =========================================  ===========================
nuisance               levels (default)                           the rig's setting
=====================  =========================================  ===========================
sensor noise           ε = 0.5, 1 (spec), 2, 4 %                  ``rig.noise``
re-assembly scatter    0, 5, 10 (spec), 15 % per diagonal         ``rig.reassembly_std``
base stiffness         1e7, 5e7 (spec), 2.5e8 N/m, clamped        ``rig.base`` (rotational × 1e-3)
temperature            δ std 0.2 (spec), 0.5, 1 %                  ``rig.temperature_std``
=====================  =========================================  ===========================

Each level is one draw of the as-built structure (the spec's scatter seed, a re-assembly and test
seed of its own) with ``sets_per_configuration`` sets of all 113 configurations.

*Unseen severities.*  Diagonals that lost 25–90 % of their area (the catalogue holds 50 % and
removal) are measured on the study's realisations; the member and its severity come from the
16-FRF classifier by interpolation along each member's ladder (:mod:`frfdd.detect.severity`):
intact, the mean of physics variants at 10 … 90 % loss, half area, removed.  The member is the
nearest ladder in the classifier's pooled metric; its severity is read in a metric that mixes
the pooled covariance with the scatter of that member's ladder variants (weight
``severity_local_weight``).  Measured on the five realisations (320 sets per loss): within ±10
points at 65 % loss in 99.4 % of sets against 93.1 % with 20 variants per step and the pooled
metric (25 / 35 % loss: member located in 49.1 / 76.2 % against 39.7 / 69.4 %).  The interval's σ
is calibrated on physics variants drawn with a seed the training did not use.  Beside each
rate stands the best any detector could reach, knowing every diagonal's stiffness exactly
(:func:`~frfdd.detect.severity.known_factor_bound` with the rig's member and re-assembly
scatter): a 25 % loss is within the re-assembly scatter of the other 31 diagonals.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from frfdd.detect.severity import SeverityInterpolator, known_factor_bound, ladder_scatter
from frfdd.dynamics import ModalDamping
from frfdd.measure.features import log_magnitude_features, pair_indices
from frfdd.parallel import map_tasks
from frfdd.settings_checks import SettingCheck, check_settings, integer_at_least, is_sequence, number_in
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import case_of
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from frfdd.studies.fte_detect_settings import DetectionSettings
from frfdd.studies.fte_detectors import TrainedDetectors, training_engine
from frfdd.variants import VariantEngine, variant_features
from frfdd.variants.ladders import ladder_variants
from frfdd.studies.fte_realisations import Draw, realisation_draws
from frfdd.studies.fte_test_sets import baseline_features, run_test_sets

__all__ = ["RobustnessSettings", "robustness_bytes", "NuisanceLevel", "SeverityResult", "RobustnessResult", "nuisance_levels",
           "test_nuisances", "severity_ladders", "test_unseen_severities", "compute_robustness", "LADDER_GRID"]

#: Interpolation points of each member's ladder between the catalogue's severities (area lost).
LADDER_GRID = (0.1, 0.2, 0.3, 0.4, 0.6, 0.7, 0.8, 0.9)
_SEVERITY_DETECTOR = "healthy-first classifier, 16 FRFs"
_BASELINE_DETECTOR = "baseline-checked classifier, 16 FRFs"


def _non_negative_numbers(v) -> bool:
    return is_sequence(v) and len(v) > 0 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                  and x >= 0 for x in v)


def _bases(v) -> bool:
    return is_sequence(v) and len(v) > 0 and all(x is None or (isinstance(x, (int, float)) and not isinstance(x, bool)
                                                                and x > 0) for x in v)


def _losses(v) -> bool:
    return is_sequence(v) and len(v) > 0 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                  and 0 < x < 1 for x in v)


_CHECKS: dict[str, SettingCheck] = {
    "sets_per_configuration": integer_at_least(1),
    "noise": SettingCheck("a non-empty sequence of noise ratios >= 0", _non_negative_numbers, tuple),
    "reassembly_std": SettingCheck("a non-empty sequence of relative stds >= 0", _non_negative_numbers, tuple),
    "base_translational": SettingCheck("a non-empty sequence of spring stiffnesses > 0 N/m or None (clamped)",
                                       _bases, tuple),
    "temperature_std": SettingCheck("a non-empty sequence of relative stds >= 0", _non_negative_numbers, tuple),
    "severities": SettingCheck("a non-empty sequence of area-loss fractions in (0, 1)", _losses, tuple),
    "severity_sets": integer_at_least(1),
    "ladder_variants": integer_at_least(1),
    "severity_local_weight": number_in(0.0, 1.0),
    "seed": integer_at_least(0),
}


#: The FRFs of every truss test set (8 outputs × 2 inputs) and its default lines (``RigSettings().n_lines``).
_FRFS, _LINES = len(fte.OUTPUTS) * len(fte.INPUTS), 400
#: A lower bound of the memory one unseen-severity estimate (a small dict) holds, bytes.
_ESTIMATE_BYTES = 200.0


def robustness_bytes(settings: "RobustnessSettings", n_lines: int = _LINES, realisations: int = 5) -> list[tuple]:
    """Lower bounds of what the study holds at once, bytes, each with its product and a way down.

    * the nuisance test: one configuration's test sets (complex H1 estimates, 16 B per value) and
      every detector's label of every set at every level (8 B each);
    * the unseen severities: one state's sets on one realisation, and every set's estimate under
      both rules;
    * the ladders: one member's physics variants (features, 8 B each) at every ladder step.
    """
    from frfdd.resources import format_count
    from frfdd.studies.fte_detect_settings import DETECTORS_PER_SENSOR_SET, SENSOR_SETS

    n_sets, n_severity, n_variants = (int(settings.sets_per_configuration), int(settings.severity_sets),
                                      int(settings.ladder_variants))
    levels = len(settings.noise) + len(settings.reassembly_std) + len(settings.base_translational) + \
        len(settings.temperature_std)
    detectors, configurations = DETECTORS_PER_SENSOR_SET * len(SENSOR_SETS), len(fte.damage_states())
    diagonals, features = len(fte.diagonal_names()), _FRFS * n_lines
    states = diagonals * len(settings.severities)
    return [
        (16.0 * n_sets * features + 8.0 * configurations * n_sets * (levels * detectors + 1),
         f"{format_count(n_sets)} sets × {configurations} configurations × {levels} nuisance levels × {detectors} "
         f"detectors (and one configuration's {format_count(n_sets)} sets × {n_lines} lines × {_FRFS} FRFs)",
         "use fewer sets (--sets, robustness.sets_per_configuration)",
         f"robustness.sets_per_configuration = {n_sets}: the nuisance test"),
        (16.0 * n_severity * features + _ESTIMATE_BYTES * 2 * states * realisations * n_severity,
         f"{format_count(n_severity)} sets × {states} (diagonal, loss) states × {realisations} realisations × 2 rules",
         "use fewer severity sets (robustness.severity_sets)",
         f"robustness.severity_sets = {n_severity}: the unseen-severity test"),
        (8.0 * n_variants * len(LADDER_GRID) * features,
         f"{format_count(n_variants)} variants × {len(LADDER_GRID)} ladder steps × {n_lines} lines × {_FRFS} FRFs",
         "use fewer ladder variants (robustness.ladder_variants)",
         f"robustness.ladder_variants = {n_variants}: one member's ladder")]


def _check_memory(settings: "RobustnessSettings") -> None:
    from frfdd.errors import ModelError
    from frfdd.resources import require_memory

    for nbytes, product, way_down, subject in robustness_bytes(settings):
        require_memory(nbytes, product, way_down, subject=subject, error=ModelError)


@dataclass(frozen=True)
class RobustnessSettings:
    """What the robustness study varies (ratios as fractions, SI units).

    Attributes
    ----------
    sets_per_configuration
        Test sets of each of the 113 configurations at each nuisance level.
    noise, reassembly_std, base_translational, temperature_std
        The levels of each nuisance (``None`` in ``base_translational``: a clamped base).
    severities
        Area losses of the unseen-severity test (each diagonal at each loss on every realisation).
    severity_sets
        Test sets of each (diagonal, loss, realisation).
    ladder_variants
        Physics variants averaged into each ladder step between the catalogue's classes (their
        scatter about the steps' means also gives each member's severity metric).
    severity_local_weight
        Weight of a member's variant scatter in its severity metric
        (:class:`~frfdd.detect.severity.SeverityInterpolator` ``local_weight``; 0: the pooled metric).
    seed
        Base of the levels' re-assembly and test seeds and of the severity calibration variants.

    Raises
    ------
    OptionError
        At construction, for a value out of its range (named ``robustness.<name>``).
    ModelError
        At construction, when the test sets, severity sets or ladder variants multiply out beyond
        the memory (:func:`robustness_bytes`, :mod:`frfdd.resources`), before anything is trained
        or drawn.
    """

    sets_per_configuration: int = 3
    noise: tuple[float, ...] = (0.005, 0.01, 0.02, 0.04)
    reassembly_std: tuple[float, ...] = (0.0, 0.05, 0.10, 0.15)
    base_translational: tuple[float | None, ...] = (1e7, 5e7, 2.5e8, None)
    temperature_std: tuple[float, ...] = (0.002, 0.005, 0.01)
    severities: tuple[float, ...] = (0.25, 0.35, 0.65, 0.75, 0.9)
    severity_sets: int = 2
    ladder_variants: int = 100
    severity_local_weight: float = 0.75
    seed: int = 3000

    def __post_init__(self) -> None:
        check_settings(self, "robustness", _CHECKS)
        _check_memory(self)

    def with_values(self, **values) -> "RobustnessSettings":
        """A copy with some settings replaced (validated like a new instance)."""
        return replace(self, **values)


@dataclass(frozen=True)
class NuisanceLevel:
    """One level of one nuisance: its name, value (for tables), and the as-built structure tested."""

    nuisance: str
    value: str
    draw: Draw


def nuisance_levels(rig: RigSettings, settings: RobustnessSettings) -> list[NuisanceLevel]:
    """Every (nuisance, level) as a draw of the as-built structure, seeds derived from ``settings.seed``.

    Examples
    --------
    >>> levels = nuisance_levels(RigSettings(), RobustnessSettings())
    >>> [(x.nuisance, x.value) for x in levels][:3]
    [('noise', '0.5 %'), ('noise', '1 %'), ('noise', '2 %')]
    """
    out: list[tuple[str, str, RigSettings]] = []
    out += [("noise", f"{100 * v:g} %", rig.with_values(noise=float(v))) for v in settings.noise]
    out += [("re-assembly scatter", f"{100 * v:g} %", rig.with_values(reassembly_std=float(v)))
            for v in settings.reassembly_std]
    for k in settings.base_translational:
        if k is None:
            out.append(("base stiffness", "clamped", rig.with_values(base=None)))
        else:
            base = fte.FlexibleBase() if rig.base is None else rig.base
            out.append(("base stiffness", f"{k:.3g} N/m", rig.with_values(
                base=replace(base, translational=float(k), rotational=float(k) * 1e-3))))
    out += [("temperature", f"{100 * v:g} %", rig.with_values(temperature_std=float(v)))
            for v in settings.temperature_std]
    levels = []
    for i, (nuisance, value, level_rig) in enumerate(out):
        seeds = np.random.SeedSequence([int(settings.seed)], spawn_key=(i,)).generate_state(3)
        level_rig = level_rig.with_values(reassembly_seed=int(seeds[0]))
        levels.append(NuisanceLevel(nuisance, value, Draw(f"{nuisance} {value}", i + 1, level_rig, int(seeds[1]),
                                                          int(seeds[2]))))
    return levels


def test_nuisances(trained: TrainedDetectors, levels: Sequence[NuisanceLevel], n_sets: int, *, n_jobs: int = 1,
                   progress: Callable[[str], None] | None = None) -> list[dict]:
    """Every detector's accuracy, false-alarm and missed-damage rates at each level (one row per level and detector)."""
    evaluated = run_test_sets(trained, [level.draw for level in levels], n_sets, n_jobs=n_jobs, progress=progress)
    rows = []
    for level, evaluations in zip(levels, evaluated.evaluations):
        for name, e in evaluations.items():
            rows.append({"nuisance": level.nuisance, "level": level.value, "detector": name,
                         "overall %": 100 * e.accuracy, "50 % cases %": 100 * e.category_accuracy("50%"),
                         "false alarm %": 100 * e.false_alarm_rate, "missed damage %": 100 * e.missed_damage_rate,
                         "sets": sum(e.tests_total.values())})
    return rows


# --- unseen severities ------------------------------------------------------------------------------------
def severity_ladders(engine: VariantEngine, n_variants: int, seed: int, classifier, *,
                     n_jobs: int = 1) -> tuple[dict[str, list], dict[str, np.ndarray]]:
    """Each diagonal's ladder (intact, the mean of physics variants at each :data:`LADDER_GRID` loss, half area,
    removed) and the scatter of its variants (:func:`~frfdd.detect.severity.ladder_scatter`, ``classifier``'s coordinates).

    The steps between the catalogue's classes are the mean features of ``n_variants`` variants
    of the analyst's model (:func:`frfdd.variants.ladders.ladder_variants`, the training's
    nuisances) with the diagonal at that area loss, so that they lie where the classes'
    centroids lie (the classes are means of the same kind of variants).
    """
    names = fte.diagonal_names()
    pairs = pair_indices(fte.OUTPUTS, fte.INPUTS, None)
    by_label, scatter = {}, {}
    for name, variants in ladder_variants(engine, names, LADDER_GRID, int(n_variants), seed, pairs, n_jobs=n_jobs):
        by_label.update({f"{name}-{round(100 * s)}": v.mean(axis=0, dtype=float) for s, v in zip(LADDER_GRID, variants)})
        if int(n_variants) > 1:
            scatter[name] = ladder_scatter(classifier, list(variants))
    ladders = {}
    for name in names:
        steps: list = [(0.0, "undamaged")]
        for s in sorted((*LADDER_GRID, 0.5)):
            steps.append((0.5, f"{name}-50") if s == 0.5 else (s, by_label[f"{name}-{round(100 * s)}"]))
        steps.append((1.0, name))
        ladders[name] = steps
    return ladders, scatter


_SEVERITY_RIGS: dict[str, VirtualRig] = {}  # a worker's rigs (one per realisation)


def _severity_task(rigs: list[RigSettings], seeds: list[int], states: list[fte.Damage], n_sets: int) -> list:
    """Features of ``n_sets`` test sets of each state on each rig: ``(label, rig index, features)``."""
    pairs = pair_indices(fte.OUTPUTS, fte.INPUTS, None)
    out = []
    for state in states:
        for r, (rig_settings, seed) in enumerate(zip(rigs, seeds)):
            key = repr(rig_settings)
            if key not in _SEVERITY_RIGS:
                _SEVERITY_RIGS[key] = VirtualRig(rig_settings)
            rig = _SEVERITY_RIGS[key]
            sets = rig.measure(state, n_sets, seed=seed)
            rig.forget(state)
            out.append((state.label, r, log_magnitude_features(np.stack([s.frf.data for s in sets]), pairs)))
    return out


@dataclass(frozen=True)
class SeverityResult:
    """The unseen-severity test: one row per loss, and every set's estimate."""

    rows: list[dict]
    estimates: list[dict] = field(repr=False)
    sigma: float = float("nan")


def test_unseen_severities(classifier, params: fte.Parameters, damping: ModalDamping, lines: np.ndarray,
                           draws: Sequence[Draw], settings: RobustnessSettings, training: DetectionSettings,
                           rig: RigSettings, *, change_test=None, baselines: Sequence[np.ndarray] | None = None,
                           n_jobs: int = 1) -> SeverityResult:
    """Member located and severity estimated for diagonals at losses the catalogue does not hold.

    With ``change_test`` (a fitted :class:`~frfdd.detect.baseline.BaselineChangeTest`) and each
    draw's measured baseline features (``baselines``), a set that changed since its baseline gets
    the nearest damaged member (the baseline-checked rule); rows for both rules are reported.
    """
    # the ladders' steps and σ of the interval from physics variants, seeds the training did not use
    engine = training_engine(training, rig, params, damping, lines)
    ladders, scatter = severity_ladders(engine, settings.ladder_variants, settings.seed + 2, classifier,
                                        n_jobs=n_jobs)
    calibration_states = [s for s in fte.damage_states() if s.category in ("50%", "100%")]
    pairs = {"16 FRFs": pair_indices(fte.OUTPUTS, fte.INPUTS, None)}
    X = variant_features(engine, [case_of(s) for s in calibration_states], 10, settings.seed + 1, pairs,
                         n_jobs=n_jobs)["16 FRFs"]
    y = np.repeat([s.label for s in calibration_states], 10)
    interpolator = SeverityInterpolator(classifier, ladders, scatter=scatter,
                                        local_weight=settings.severity_local_weight).fit(X, y)
    states = [fte.Damage(area_loss=((name, float(s)),), label=f"{name}-{round(100 * s)}", category="unseen")
              for s in settings.severities for name in fte.diagonal_names()]
    chunks = [states[k:k + 16] for k in range(0, len(states), 16)]
    results = map_tasks(_severity_task, [([d.rig for d in draws], [d.test_seed for d in draws], c,
                                          settings.severity_sets) for c in chunks], n_jobs)
    estimates = []
    by_label = {s.label: s for s in states}
    for batch in results:
        for label, r, features in batch:
            (name, loss), = by_label[label].area_loss
            rules = [("classifier", None)]
            if change_test is not None and baselines is not None:
                rules.append(("baseline-checked", change_test.predict(features - baselines[r][None])))
            for rule, changed in rules:
                e = interpolator.estimate(features, changed)
                for member, severity, low, high in zip(e.member, e.severity, e.low, e.high):
                    estimates.append({"rule": rule, "member": name, "loss": loss, "draw": draws[r].name,
                                      "located": member == name, "estimated member": member or "healthy",
                                      "severity": float(severity), "low": float(low), "high": float(high)})
    rows, bounds = [], {float(loss): known_factor_bound(float(loss), (rig.scatter_std, rig.reassembly_std),
                                                         len(fte.diagonal_names())) for loss in settings.severities}
    for rule, loss in [(rule, loss) for rule in dict.fromkeys(e["rule"] for e in estimates)
                       for loss in settings.severities]:
        sel = [e for e in estimates if e["loss"] == float(loss) and e["rule"] == rule]
        hit = [e for e in sel if e["located"]]
        err = np.array([e["severity"] - e["loss"] for e in hit])
        rows.append({"rule": rule, "area loss %": 100 * float(loss), "sets": len(sel),
                     "member located %": 100 * len(hit) / len(sel),
                     "called healthy %": 100 * sum(e["estimated member"] == "healthy" for e in sel) / len(sel),
                     "severity within ±10 points %": 100 * float(np.count_nonzero(np.abs(err) <= 0.1)) / len(sel),
                     "truth in interval %": 100 * float(sum(e["low"] <= e["loss"] <= e["high"] for e in hit)) / len(sel),
                     "bias (points)": 100 * float(err.mean()) if err.size else float("nan"),
                     "rms error (points)": 100 * float(np.sqrt(np.mean(err**2))) if err.size else float("nan"),
                     "best possible: located %": 100 * bounds[float(loss)].located,
                     "best possible: within ±10 points %": 100 * bounds[float(loss)].within})
    return SeverityResult(rows, estimates, interpolator.sigma_)


@dataclass(frozen=True)
class RobustnessResult:
    """Everything the robustness report shows."""

    settings: RobustnessSettings
    nuisance_rows: list[dict]
    severity: SeverityResult
    elapsed_s: float


def compute_robustness(settings: RobustnessSettings, rig: RigSettings, detection: DetectionSettings,
                       trained: TrainedDetectors, params: fte.Parameters, damping: ModalDamping, *, n_jobs: int = 1,
                       realisations: int = 5, progress: Callable[[str], None] | None = None) -> RobustnessResult:
    """The nuisance table and the unseen-severity test for trained detectors."""
    say = progress or (lambda message: None)
    started = time.perf_counter()
    levels = nuisance_levels(rig, settings)
    say(f"[robustness 1/2] {len(levels)} nuisance levels × 113 configurations × {settings.sets_per_configuration} sets")
    rows = test_nuisances(trained, levels, settings.sets_per_configuration, n_jobs=n_jobs,
                          progress=lambda m: say(m) if m.split("/")[0].endswith(("56", "113")) else None)
    draws = realisation_draws(rig, detection.test_seed, realisations)
    say(f"[robustness 2/2] unseen severities {[round(100 * s) for s in settings.severities]} % of 32 diagonals "
        f"× {len(draws)} realisations × {settings.severity_sets} sets")
    classifier = trained.detectors[_SEVERITY_DETECTOR].model
    checked = trained.detectors.get(_BASELINE_DETECTOR)
    baselines = [b["16 FRFs"] for b in baseline_features(draws)]
    severity = test_unseen_severities(classifier, params, damping, trained.lines, draws, settings, detection, rig,
                                      change_test=None if checked is None else checked.model.change_test,
                                      baselines=baselines, n_jobs=n_jobs)
    return RobustnessResult(settings, rows, severity, time.perf_counter() - started)
