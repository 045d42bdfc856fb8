"""One call from a baseline to a locator: the monitoring recipe for any structure.

:func:`monitor_baseline` composes the steps of :mod:`frfdd.monitor` as the truss study and the
frame benchmark use them: the feature noise, the baseline fit and its model-form error, the
change table of the members, the nuisance fit, and the thresholds from simulated healthy
re-tests and, when given, a baseline period of measured ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from frfdd.dynamics.response import FRF
from frfdd.measure.features import frf_sets, log_magnitude_features, measured_array
from frfdd.monitor.baseline import (
    BaselineFit,
    engine_shape,
    feature_noise,
    fit_baseline,
    model_form_std,
    retest_changes,
)
from frfdd.monitor.changes import DEFAULT_LOSSES, MemberChanges, check_members, member_changes
from frfdd.monitor.locator import ChangeLocator, Location
from frfdd.monitor.monitor_file import read_monitor, save_monitor
from frfdd.monitor.nuisances import NuisanceFit
from frfdd.variants import VariantEngine

__all__ = ["Monitor", "monitor_baseline"]


@dataclass(frozen=True, eq=False)
class Monitor:
    """A monitored structure: its fitted baseline and the locator of the change since then.

    Attributes
    ----------
    engine, pairs
        The variant engine and the FRFs used (``(output index, input index)``).
    fit, changes, locator
        :class:`~frfdd.monitor.BaselineFit`, :class:`~frfdd.monitor.MemberChanges`,
        :class:`~frfdd.monitor.ChangeLocator`.
    baseline
        The baseline's features ``(n_sets, n_features)``.
    spec
        The specification the engine was built from (``frfdd monitor fit``), or ``None``: a
        saved monitor builds its engine again from it.
    """

    engine: VariantEngine
    pairs: list
    fit: BaselineFit
    changes: MemberChanges
    locator: ChangeLocator
    baseline: np.ndarray
    spec: str | None = None

    @property
    def freqs(self) -> np.ndarray:
        """The lines it reads, Hz."""
        return self.engine.freqs

    @property
    def outputs(self) -> list[str]:
        """The response DOFs it reads (the FRF arrays' axis 2)."""
        return list(self.engine.outputs)

    @property
    def inputs(self) -> list[str]:
        """The force DOFs it reads (the FRF arrays' axis 3)."""
        return list(self.engine.inputs)

    @property
    def members(self) -> tuple[str, ...]:
        """The candidate members."""
        return self.changes.members

    def features(self, frfs: np.ndarray) -> np.ndarray:
        """The features of measured FRF sets ``(n_sets, n_freq, n_out, n_in)`` (or one set)."""
        return log_magnitude_features(frf_sets(frfs, engine_shape(self.engine), "frfs", "the engine's lines and sensors"),
                                      self.pairs)

    def measured_data(self, measured: FRF, *, resample_lines: bool = False) -> np.ndarray:
        """A measured set (an :class:`~frfdd.dynamics.FRF`) as the array ``(1, n_freq, n_out, n_in)`` it reads
        (:func:`~frfdd.measure.measured_array`)."""
        return measured_array(measured, self.freqs, self.outputs, self.inputs, self.engine.quantity,
                              reader="the monitor", resample_lines=resample_lines)

    def locate(self, frfs: np.ndarray) -> Location:
        """The :class:`~frfdd.monitor.Location` of a later test (its sets averaged)."""
        return self.locator.locate(self.baseline, self.features(frfs))

    def locations(self, frfs: np.ndarray) -> list[Location]:
        """The :class:`~frfdd.monitor.Location` of each set of ``frfs`` ``(n_sets, n_freq, n_out, n_in)``, each
        a later test of its own."""
        return [self.locator.locate(self.baseline, row[None]) for row in self.features(frfs)]

    def save(self, path) -> Path:
        """Write the monitor to a sealed ``.npz`` (:func:`~frfdd.monitor.monitor_file.save_monitor`)."""
        return save_monitor(self, path)

    @classmethod
    def load(cls, path, engine: VariantEngine | None = None) -> "Monitor":
        """Read a monitor file (:func:`~frfdd.monitor.monitor_file.read_monitor`); its engine is built again from
        its spec unless given.

        Raises
        ------
        MonitorFileError
            Naming the file and what is wrong (a changed model included).
        """
        return cls(**read_monitor(path, engine))


def monitor_baseline(engine: VariantEngine, baseline: np.ndarray, members: Sequence[str], *, pairs=None,
                     period: np.ndarray | None = None, retests: int = 100, seed: int = 0,
                     losses: Sequence[float] = DEFAULT_LOSSES, damping_std: float | None = None,
                     false_alarm: float = 0.01, n_jobs: int = 1) -> Monitor:
    """The :class:`Monitor` of a structure from its baseline measurement.

    Parameters
    ----------
    engine
        The :class:`~frfdd.variants.VariantEngine` of the analyst's model, at the test's lines
        and sensors.
    baseline
        Baseline FRF sets ``(n_sets, n_freq, n_out, n_in)`` (or one set).
    members
        The candidate members (names or tags of the model's ``case_at``).
    pairs
        The FRFs used (default: all).
    period
        Measured healthy re-tests after the baseline (a baseline period, FRF sets): the change
        threshold at 10 × their largest statistic (:meth:`~frfdd.monitor.ChangeLocator.calibrate_retests`).
    retests
        Simulated healthy re-tests that calibrate the thresholds.
    seed
        Seed of the simulated re-tests.
    losses
        The change table's grid.
    damping_std
        Prior std of a band mode's log damping change between tests (default √2 × the
        variability's ``damping_std``).
    false_alarm
        The change test's level.
    n_jobs
        Worker processes for the change table.
    """
    where = "the engine's lines and sensors"
    baseline = frf_sets(baseline, engine_shape(engine), "baseline", where)
    pairs = [(o, i) for o in range(len(engine.outputs)) for i in range(len(engine.inputs))] if pairs is None \
        else list(pairs)
    period = None if period is None else frf_sets(period, engine_shape(engine), "period", where)
    members = check_members(engine, members, losses)[0]  # before the fit
    noise = feature_noise(engine, pairs)
    fit = fit_baseline(engine, baseline, pairs, noise)
    changes = member_changes(engine, fit, list(members), pairs, losses=losses, n_jobs=n_jobs,
                             model_form=model_form_std(engine, baseline, pairs, noise))
    damping_std = np.sqrt(2.0) * engine.variability.damping_std if damping_std is None else float(damping_std)
    std = np.r_[np.full(4, np.inf), np.full(fit.parameters.n_damping, damping_std)]
    locator = ChangeLocator(changes, noise, std, nuisances=NuisanceFit(engine, fit, pairs, damping_std),
                            false_alarm=false_alarm)
    locator.calibrate(retest_changes(engine, fit, pairs, retests, seed), baseline.shape[0], 1)
    features = log_magnitude_features(baseline, pairs)
    if period is not None:
        locator.calibrate_retests(features, log_magnitude_features(period, pairs))
    return Monitor(engine, pairs, fit, changes, locator, features)
