"""The monitor file: a sealed, pickle-free ``.npz`` of a :class:`~frfdd.monitor.Monitor` (its fitted baseline
and its locator), the file of ``frfdd monitor fit`` and ``frfdd detect --monitor``.

==========================  ============================================================
entry                       content
==========================  ============================================================
``format``, ``version``     ``"frfdd-monitor"``, ``1``
``meta``                    JSON: the spec it was fitted from (relative to the file), the
                            lines' quantity, outputs, inputs, FRF pairs, the parameters'
                            names and sizes, the fit's record, the members, the nuisances'
                            names, the locator's settings and calibrated thresholds
``freqs``                   the lines, Hz
``baseline``                the baseline's features ``(n_sets, n_features)``
``fit.<name>``              the fit's prior (``mean``, ``std``), ``values``, ``covariance``
                            and noise-free ``features``
``noise.<name>``            the feature noise's ``scale`` and ``spread``
``changes.<name>``          the change table: ``losses``, ``change``, ``nuisance``,
                            ``factor_std``, ``modulus_derivative``, ``reference``
``locator.nuisance_std``    the nuisances' prior std (``inf``: free)
``manifest``, ``seal``      as every sealed archive (:mod:`frfdd.sealed`)
==========================  ============================================================

The variant engine is not stored: it is the spec's model, built again on load (or given).  On
load the engine must reproduce the fitted baseline's noise-free features; a spec or a model file
changed since the fit is so refused, not silently used.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from frfdd.errors import FrfddError, MonitorFileError
from frfdd.monitor.baseline import AssemblyParameters, BaselineFit, FeatureNoise, _features
from frfdd.monitor.changes import MemberChanges
from frfdd.monitor.locator import ChangeLocator
from frfdd.monitor.nuisances import NuisanceFit
from frfdd.sealed import ArchiveKind, read_sealed, write_sealed

__all__ = ["save_monitor", "read_monitor", "KIND"]

#: The monitor file's kind of sealed archive.
KIND = ArchiveKind("frfdd-monitor", 1, "monitor file", "fit it again with frfdd monitor fit", MonitorFileError)

#: Largest |Δ log10|H|| between the fitted baseline's stored features and the loading engine's.
_SAME_MODEL = 1e-6

_CHANGE_ARRAYS = ("losses", "change", "nuisance", "factor_std", "modulus_derivative", "reference")


def save_monitor(monitor, path: str | Path) -> Path:
    """Write ``monitor`` to ``path`` (``.npz``; see the module's table), sealed.

    ``monitor.spec`` (the specification it was fitted from) is stored relative to the file's
    folder, so that the two can move together.
    """
    path = Path(path)
    fit, changes, locator, noise = monitor.fit, monitor.changes, monitor.locator, monitor.locator.noise
    nuisances = locator.nuisances
    p = fit.parameters
    arrays = {"freqs": np.asarray(monitor.engine.freqs, float), "baseline": np.asarray(monitor.baseline, float),
              "fit.mean": p.mean, "fit.std": p.std, "fit.values": fit.values, "fit.covariance": fit.covariance,
              "fit.features": fit.features, "noise.scale": noise.scale, "noise.spread": noise.spread,
              "locator.nuisance_std": locator.nuisance_std,
              **{f"changes.{name}": np.asarray(getattr(changes, name), float) for name in _CHANGE_ARRAYS}}
    spec = None
    if monitor.spec is not None:
        spec = os.path.relpath(Path(monitor.spec).resolve(), path.resolve().parent)
    meta = {"spec": spec, "quantity": monitor.engine.quantity, "outputs": list(monitor.engine.outputs),
            "inputs": list(monitor.engine.inputs), "pairs": [list(map(int, q)) for q in monitor.pairs],
            "parameters": {"names": list(p.names), "n_factors": p.n_factors, "has_boundary": p.has_boundary,
                           "n_damping": p.n_damping},
            "fit": {"chi2": fit.chi2, "n_features": fit.n_features, "iterations": fit.iterations,
                    "converged": fit.converged, "message": fit.message},
            "noise": {"cap": noise.cap},
            "changes": {"members": list(changes.members), "nuisance_names": list(changes.nuisance_names),
                        "model_form": changes.model_form},
            "locator": {"false_alarm": locator.false_alarm, "group_ratio": locator.group_ratio,
                        "one_member_share": locator.one_member_share, "change_threshold": locator.change_threshold,
                        "healthy_residual": locator.healthy_residual},
            "nuisances": None if nuisances is None else {
                "damping_std": nuisances.damping_std,
                "factor_std": None if nuisances.factor_std is None else np.ravel(nuisances.factor_std).tolist(),
                "max_iterations": nuisances.max_iterations}}
    return write_sealed(path, KIND, arrays, meta)


def _engine_of(path: Path, meta: dict):
    from frfdd.variants.spec import training_from_spec

    if meta["spec"] is None:
        raise MonitorFileError(f"{path}: the monitor was fitted from Python, not from a spec; load it with "
                               f"Monitor.load(path, engine=...) and the engine it was fitted with")
    spec = path.parent / meta["spec"]
    if not spec.is_file():
        raise MonitorFileError(f"{path}: its spec {meta['spec']!r} (relative to the monitor file) is not there; keep "
                               f"the spec and its model file beside the monitor file")
    try:
        return training_from_spec(spec).engine
    except FrfddError as error:
        raise MonitorFileError(f"{path}: its spec {meta['spec']!r} no longer makes the model: {error}") from None


def read_monitor(path: str | Path, engine=None) -> dict:
    """The fields of a :class:`~frfdd.monitor.Monitor` written by :func:`save_monitor`, checked
    (:meth:`frfdd.monitor.recipe.Monitor.load` builds the monitor from them).

    Parameters
    ----------
    path
        The monitor file.
    engine
        The :class:`~frfdd.variants.VariantEngine` it was fitted with (default: built again from
        the stored spec).

    Returns
    -------
    dict
        ``engine``, ``pairs``, ``fit``, ``changes``, ``locator``, ``baseline`` and ``spec``.

    Raises
    ------
    MonitorFileError
        Naming the file and what is wrong: not a monitor file, another version, a broken seal
        (with the entries that changed), non-finite values, inconsistent shapes, a spec that is
        not there, or an engine that does not reproduce the fitted baseline (the spec or its model
        changed since the fit).
    """
    path = Path(path)
    entries, meta = read_sealed(path, KIND, may_be_infinite=("locator.nuisance_std",))
    try:
        names = tuple(meta["parameters"]["names"])
        parameters = AssemblyParameters(names, entries["fit.mean"], entries["fit.std"],
                                        int(meta["parameters"]["n_factors"]), bool(meta["parameters"]["has_boundary"]),
                                        int(meta["parameters"]["n_damping"]))
        fit = BaselineFit(parameters, entries["fit.values"], entries["fit.covariance"], entries["fit.features"],
                          float(meta["fit"]["chi2"]), int(meta["fit"]["n_features"]), int(meta["fit"]["iterations"]),
                          bool(meta["fit"]["converged"]), str(meta["fit"]["message"]))
        changes = MemberChanges(tuple(meta["changes"]["members"]), entries["changes.losses"], entries["changes.change"],
                                entries["changes.nuisance"], tuple(meta["changes"]["nuisance_names"]),
                                entries["changes.factor_std"], entries["changes.modulus_derivative"],
                                entries["changes.reference"], float(meta["changes"]["model_form"]))
        noise = FeatureNoise(entries["noise.scale"], entries["noise.spread"], float(meta["noise"]["cap"]))
        pairs = [tuple(int(k) for k in q) for q in meta["pairs"]]
        outputs, inputs, quantity = list(meta["outputs"]), list(meta["inputs"]), str(meta["quantity"])
        settings, nuisance_settings = meta["locator"], meta["nuisances"]
    except (KeyError, TypeError, ValueError, IndexError) as error:
        raise MonitorFileError(f"{path}: a monitor file with missing or malformed entries ({error!r}); "
                               f"{KIND.remedy}") from None
    _check_shapes(path, entries, changes, parameters, pairs)
    if engine is None:
        engine = _engine_of(path, meta)
    _check_engine(path, engine, entries, outputs, inputs, quantity, parameters, fit, pairs)
    nuisances = None
    if nuisance_settings is not None:
        factor_std = nuisance_settings["factor_std"]
        nuisances = NuisanceFit(engine, fit, pairs, float(nuisance_settings["damping_std"]),
                                factor_std=None if factor_std is None else np.asarray(factor_std),
                                max_iterations=int(nuisance_settings["max_iterations"]))
    locator = ChangeLocator(changes, noise, entries["locator.nuisance_std"], nuisances=nuisances,
                            false_alarm=float(settings["false_alarm"]), group_ratio=float(settings["group_ratio"]),
                            one_member_share=float(settings["one_member_share"]))
    locator.change_threshold = float(settings["change_threshold"])
    locator.healthy_residual = float(settings["healthy_residual"])
    spec = None if meta["spec"] is None else str(path.parent / meta["spec"])
    return {"engine": engine, "pairs": pairs, "fit": fit, "changes": changes, "locator": locator,
            "baseline": entries["baseline"], "spec": spec}


def _check_shapes(path: Path, entries: dict, changes: MemberChanges, parameters: AssemblyParameters, pairs) -> None:
    n_features = changes.reference.size
    n_members, n_losses = len(changes.members), changes.losses.size
    n_p, n_nuisances = len(parameters.names), len(changes.nuisance_names)
    expected = {"baseline": (None, n_features), "fit.mean": (n_p,), "fit.std": (n_p,), "fit.values": (n_p,),
                "fit.covariance": (n_p, n_p), "fit.features": (n_features,), "noise.scale": (n_features,),
                "noise.spread": (n_features,), "locator.nuisance_std": (n_nuisances,),
                "changes.change": (n_members, n_losses, n_features), "changes.nuisance": (n_features, n_nuisances),
                "changes.factor_std": (n_members,), "changes.modulus_derivative": (n_features,)}
    wrong = [f"{name} {entries[name].shape} (expected {tuple('n' if k is None else k for k in shape)})"
             for name, shape in expected.items()
             if len(entries[name].shape) != len(shape)
             or any(k is not None and k != m for k, m in zip(shape, entries[name].shape))]
    n_lines = entries["freqs"].size
    if n_lines * len(pairs) != n_features:
        wrong.append(f"{len(pairs)} FRFs × {n_lines} lines for {n_features} features")
    if wrong:
        raise MonitorFileError(f"{path}: inconsistent monitor file: {'; '.join(wrong)}; {KIND.remedy}")


def _check_engine(path: Path, engine, entries: dict, outputs, inputs, quantity, parameters: AssemblyParameters,
                  fit: BaselineFit, pairs) -> None:
    """The engine must be the one of the fit: its lines, sensors, factors, and the fitted baseline's FRFs."""
    different = []
    if not np.array_equal(np.asarray(engine.freqs, float), entries["freqs"]):
        different.append("lines")
    if list(engine.outputs) != outputs or list(engine.inputs) != inputs:
        different.append(f"sensors (the file's outputs {outputs}, inputs {inputs})")
    if engine.quantity != quantity:
        different.append(f"quantity ({engine.quantity!r}, the file's {quantity!r})")
    if tuple(engine.parts.factor_names) != parameters.names[:parameters.n_factors] or \
            bool(engine.parts.boundary_elements) != parameters.has_boundary or parameters.n_damping > engine.n_damping:
        different.append("varying groups (the [variability] section)")
    if different:
        raise MonitorFileError(f"{path}: the model differs from the one the monitor was fitted with in its "
                               f"{', '.join(different)}; {KIND.remedy}")
    gap = float(np.max(np.abs(_features(engine, parameters, fit.values, pairs)[0] - fit.features)))
    if not gap <= _SAME_MODEL:
        raise MonitorFileError(f"{path}: the model no longer gives the fitted baseline (max |Δlog10|H|| = {gap:.3g}, "
                               f"allowed {_SAME_MODEL:g}): the spec or its model file changed since the fit; "
                               f"{KIND.remedy}")
