"""Monitoring: a structure's own healthy baseline, and the change since then, located and sized.

* :func:`fit_baseline`: the analyst's model fitted to the baseline (the assembly's factors,
  modulus, support and damping, with their posterior);
* :func:`member_changes`: what each member's damage does to that assembly, on a grid of losses;
* :class:`ChangeLocator`: a later test's change fitted member by member, with temperature and
  damping as nuisances: "no change", the member (or its group) and the loss with its std, or
  "changed, not one member".

* :func:`monitor_baseline`: all of it in one call, a :class:`Monitor` whose ``locate`` takes a
  later test's FRFs; :meth:`Monitor.save` keeps it in a sealed file (:mod:`frfdd.monitor.monitor_file`),
  the file of ``frfdd monitor fit`` and ``frfdd detect --monitor``.

Generic: it works on the variant engine (:mod:`frfdd.variants`) of any model with element
contributions and a ``case_at(member, loss)`` damage model.
"""

from frfdd.monitor.baseline import (
    AssemblyParameters,
    BaselineFit,
    FeatureNoise,
    band_modes,
    feature_noise,
    fit_baseline,
    model_form_std,
    retest_changes,
)
from frfdd.monitor.changes import DEFAULT_LOSSES, REMOVAL_LOSSES, MemberChanges, member_changes
from frfdd.monitor.locator import STATES, ChangeLocator, Location
from frfdd.monitor.nuisances import NuisanceFit
from frfdd.monitor.recipe import Monitor, monitor_baseline

__all__ = [
    "Monitor",
    "monitor_baseline",
    "AssemblyParameters",
    "BaselineFit",
    "fit_baseline",
    "FeatureNoise",
    "NuisanceFit",
    "feature_noise",
    "model_form_std",
    "retest_changes",
    "band_modes",
    "MemberChanges",
    "member_changes",
    "DEFAULT_LOSSES",
    "REMOVAL_LOSSES",
    "ChangeLocator",
    "Location",
    "STATES",
]
