"""The detector file: a sealed, pickle-free NumPy ``.npz`` archive of a :class:`~frfdd.detect.TrainedDetector`.

=========================  ==============================================================
entry                      content
=========================  ==============================================================
``format``                 ``"frfdd-detector"``
``version``                ``2``
``meta``                   JSON: kinds, estimator parameters and scalar fitted values,
                           quantity, outputs, inputs, pairs, categories, groups,
                           novelty threshold, temperature, severity members, training record
``freqs``                  the lines, Hz
``classifier.<name>``      every array fitted attribute of the classifier
``change.<name>``          the change test's (baseline-checked detectors)
``severity.<k>.<name>``    member ``k``'s ladder: severities, class rows, points, precision
``changeclf.<name>``       the change reader's classifier (detectors with a change reader)
``changesev.<k>.<name>``   its severity ladders
``changeres.scale``        the scale of its residual outside the classes' components
``manifest``               JSON: per entry its dtype, shape and SHA-256
``seal``                   SHA-256 of the manifest and ``meta``
=========================  ==============================================================

Reading it back (:func:`read_detector`, then :func:`check_detector` on the detector built) checks, before any object is made: the format and
version (version 1 files hold no seal and are refused with "retrain"), the seal (an entry that
was changed, added or removed is named), that every fitted number is finite, and that the
shapes agree with each other and with the lines and FRF pairs.  The seal catches accidental or
careless edits; it is not a signature (no key).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from frfdd.detect.baseline import BaselineChangeTest
from frfdd.detect.healthy_first import HealthyFirstClassifier
from frfdd.detect.severity import SeverityInterpolator
from frfdd.errors import DetectorFileError
from frfdd.sealed import ArchiveKind, read_sealed, write_sealed

__all__ = ["save_detector", "read_detector", "check_detector", "FORMAT", "VERSION"]

FORMAT = "frfdd-detector"
VERSION = 2
#: The detector file's kind of sealed archive (:mod:`frfdd.sealed`).
KIND = ArchiveKind(FORMAT, VERSION, "detector file", "retrain it with frfdd catalogue train-detector", DetectorFileError)
_PARAMS = ("n_components", "shrinkage", "healthy_class", "false_alarm")
_CHANGE_PARAMS = ("false_alarm", "calibration_fraction")
_LADDER_FIELDS = ("severities", "rows", "points", "precision")


def _fitted(estimator, prefix: str, arrays: dict) -> dict:
    """Array fitted attributes into ``arrays`` (``prefix.name``); the scalar ones returned."""
    scalars = {}
    for name, value in vars(estimator).items():
        if not name.endswith("_") or name.startswith("_"):
            continue
        if isinstance(value, np.ndarray):
            arrays[f"{prefix}.{name}"] = value.astype(str) if value.dtype.kind in "OU" else value
        elif isinstance(value, (bool, int, float, str, type(None), np.generic)):
            scalars[name] = value.item() if isinstance(value, np.generic) else value  # inf: JSON's Infinity
    return scalars


def _severity_arrays(reading: SeverityInterpolator, prefix: str, arrays: dict) -> dict:
    """A severity reading's ladders into ``arrays`` (``prefix.k.field``); its scalars returned."""
    state = reading.state()
    members = list(state["members"])
    for k, member in enumerate(members):
        for name in _LADDER_FIELDS:
            arrays[f"{prefix}.{k}.{name}"] = np.asarray(state["members"][member][name])
    return {"members": members, "k": state["k"], "local_weight": state["local_weight"], "sigma": state["sigma"],
            "healthy": state["healthy"]}


def _severity_from(meta: dict, prefix: str, entries: dict, classifier) -> SeverityInterpolator:
    members = {m: {f: entries[f"{prefix}.{k}.{f}"] for f in _LADDER_FIELDS} for k, m in enumerate(meta["members"])}
    return SeverityInterpolator.from_state(classifier, {**meta, "members": members})


def _classifier_from(meta: dict, prefix: str, entries: dict) -> HealthyFirstClassifier:
    classifier = HealthyFirstClassifier(**{k: meta["params"][k] for k in _PARAMS})
    for key, value in entries.items():
        if key.startswith(prefix + "."):
            setattr(classifier, key[len(prefix) + 1:], value)
    for name, value in meta["scalars"].items():
        setattr(classifier, name, value)
    return classifier


def save_detector(detector, path: str | Path) -> Path:
    """Write ``detector`` (a :class:`~frfdd.detect.TrainedDetector`) to ``path`` (``.npz``; see the module's table),
    sealed."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {"freqs": np.asarray(detector.freqs, float)}
    meta = {"kinds": list(detector.kinds), "params": {k: getattr(detector.classifier, k) for k in _PARAMS},
            "scalars": _fitted(detector.classifier, "classifier", arrays), "quantity": detector.quantity,
            "outputs": list(detector.outputs), "inputs": list(detector.inputs),
            "pairs": [list(p) for p in detector.pairs], "categories": detector.categories,
            "groups": [list(g) for g in detector.groups], "novelty_threshold": detector.novelty_threshold,
            "temperature": detector.temperature, "training": detector.training}
    if detector.change_test is not None:
        meta["change"] = {"params": {k: getattr(detector.change_test, k) for k in _CHANGE_PARAMS},
                          "scalars": _fitted(detector.change_test, "change", arrays)}
    if detector.severity is not None:
        meta["severity"] = _severity_arrays(detector.severity, "severity", arrays)
    if detector.change_reader is not None:
        reader = detector.change_reader
        meta["change_reader"] = {"params": {k: getattr(reader.classifier, k) for k in _PARAMS},
                                 "scalars": _fitted(reader.classifier, "changeclf", arrays),
                                 "novelty_threshold": reader.novelty_threshold, "groups": [list(g) for g in reader.groups],
                                 "temperature": reader.temperature}
        if reader.severity is not None:
            meta["change_reader"]["severity"] = _severity_arrays(reader.severity, "changesev", arrays)
        if reader.residual_scale is not None:
            arrays["changeres.scale"] = np.asarray(reader.residual_scale, float)
            meta["change_reader"]["residual_threshold"] = reader.residual_threshold
    return write_sealed(path, KIND, arrays, meta)


def _meta(path: Path, meta) -> dict:
    """The ``meta`` entry checked: a JSON object with a known quantity and FRF pairs on its DOFs."""
    from frfdd.dynamics.response import QUANTITIES

    if not isinstance(meta, dict):
        raise DetectorFileError(f"{path}: the entry 'meta' is not a JSON object; retrain the detector")
    problems = []
    if meta.get("quantity") not in QUANTITIES:
        problems.append(f"meta quantity {meta.get('quantity')!r} (valid: {', '.join(QUANTITIES)})")
    try:
        outputs, inputs = set(meta["outputs"]), set(meta["inputs"])
        bad = [f"{o}/{i}" for o, i in meta["pairs"] if o not in outputs or i not in inputs]
    except (KeyError, TypeError, ValueError) as error:
        raise DetectorFileError(f"{path}: the entry 'meta' lacks or mangles outputs, inputs or pairs "
                                f"({error!r}); retrain the detector") from None
    if bad:
        problems.append(f"meta pairs {', '.join(bad[:4])} not on its outputs × inputs")
    for key in ("temperature", "novelty_threshold"):
        value = meta.get(key, 1.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
            problems.append(f"meta {key} {value!r} (a number)")
    if problems:
        raise DetectorFileError(f"{path}: inconsistent detector file: {'; '.join(problems)}; retrain the detector")
    return meta


def _classifier_shapes(c, prefix: str, n_features: int) -> list[str]:
    n_classes = len(c.classes_)
    k = c.components_.shape[0] if np.ndim(c.components_) == 2 else -1
    expected = {"components_": (k, n_features), "mean_": (n_features,), "centroids_": (n_classes, k),
                "precision_": (k, k), "whitened_centroids_": (n_classes, k), "projection_": (n_features, k),
                "offset_": (k,), "centroid_norms_": (n_classes,)}
    wrong = [f"{prefix}.{name} {np.shape(getattr(c, name))} (expected {shape})" for name, shape in expected.items()
             if np.shape(getattr(c, name)) != shape]
    if wrong and "components_" not in " ".join(wrong):  # the expected shapes take k from components_: say so
        wrong.append(f"taking k = {k} components from {prefix}.components_ {np.shape(c.components_)}")
    return wrong


def _shapes(path: Path, detector) -> None:
    n_features = len(detector.pairs) * detector.freqs.size
    wrong = _classifier_shapes(detector.classifier, "classifier", n_features)
    if detector.change_reader is not None:
        wrong += _classifier_shapes(detector.change_reader.classifier, "changeclf", n_features)
    if detector.change_test is not None and np.shape(detector.change_test.scale_) != (n_features,):
        wrong.append(f"change.scale_ {np.shape(detector.change_test.scale_)} (expected ({n_features},))")
    if wrong:
        raise DetectorFileError(f"{path}: inconsistent detector file: {'; '.join(wrong)} for {len(detector.pairs)} "
                                f"FRFs (meta pairs) × {detector.freqs.size} lines (freqs); retrain the detector")
    classes = set(detector.classes)
    groups = [*detector.groups, *(detector.change_reader.groups if detector.change_reader is not None else ())]
    unknown = sorted({x for g in groups for x in g} - classes) + sorted(set(detector.categories) - classes)
    if unknown:
        raise DetectorFileError(f"{path}: groups or categories name classes the classifier lacks: {unknown[:5]}")


def read_detector(path: str | Path) -> dict:
    """The parts of a detector written by :func:`save_detector`, checked (see the module notes).

    :meth:`frfdd.detect.TrainedDetector.load` builds the detector from them and then calls
    :func:`check_detector`.

    Returns
    -------
    dict
        ``"detector"``: the :class:`~frfdd.detect.TrainedDetector`'s fields but its change reader;
        ``"reader"``: the change reader's :class:`~frfdd.detect.detector.Reader` fields, or ``None``.

    Raises
    ------
    DetectorFileError
        Naming the file and what is wrong: not a detector file, another format or version, a broken
        seal (with the entries that changed), non-finite fitted values, malformed entries.
    """
    path = Path(path)
    entries, meta = read_sealed(path, KIND, may_be_infinite=("classifier.threshold_",), refused_versions={
        1: "a version 1 detector file (unsealed, healthy-first only); retrain it with frfdd catalogue train-detector"})
    meta = _meta(path, meta)
    try:
        classifier = _classifier_from(meta, "classifier", entries)
        change = None
        if "change" in meta:
            change = BaselineChangeTest(**{k: meta["change"]["params"][k] for k in _CHANGE_PARAMS})
            for key, value in entries.items():
                if key.startswith("change."):
                    setattr(change, key[len("change."):], value)
            for name, value in meta["change"]["scalars"].items():
                setattr(change, name, value)
        severity = _severity_from(meta["severity"], "severity", entries, classifier) if "severity" in meta else None
        reader = None
        if "change_reader" in meta:
            r = meta["change_reader"]
            change_classifier = _classifier_from(r, "changeclf", entries)
            reader = {"classifier": change_classifier, "novelty_threshold": float(r["novelty_threshold"]),
                      "severity": _severity_from(r["severity"], "changesev", entries, change_classifier)
                      if "severity" in r else None, "groups": tuple(tuple(g) for g in r["groups"]),
                      "temperature": float(r["temperature"]), "residual_scale": entries.get("changeres.scale"),
                      "residual_threshold": float(r.get("residual_threshold", float("inf")))}
        pairs = tuple((str(o), str(i)) for o, i in meta["pairs"])
        detector = {"classifier": classifier, "freqs": np.asarray(entries["freqs"], float),
                    "outputs": tuple(meta["outputs"]), "inputs": tuple(meta["inputs"]), "pairs": pairs,
                    "quantity": str(meta["quantity"]), "categories": dict(meta["categories"]),
                    "novelty_threshold": float(meta["novelty_threshold"]), "change_test": change, "severity": severity,
                    "groups": tuple(tuple(g) for g in meta.get("groups", ())),
                    "temperature": float(meta.get("temperature", 1.0)), "training": dict(meta.get("training", {}))}
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
        raise DetectorFileError(f"{path}: a detector file with missing or malformed entries ({error!r})") from None
    for fitted in [classifier] + ([reader["classifier"]] if reader is not None else []):
        for name in ("classes_", "mean_", "components_", "centroids_", "precision_", "projection_", "offset_",
                     "whitened_centroids_", "centroid_norms_"):
            if not hasattr(fitted, name):
                raise DetectorFileError(f"{path}: the classifier's {name} is missing")
    return {"detector": detector, "reader": reader}


def check_detector(path: str | Path, detector) -> None:
    """Refuse a detector built from :func:`read_detector`'s parts whose shapes, groups or classes disagree.

    Raises
    ------
    DetectorFileError
        Naming the file and the entries that disagree.
    """
    path = Path(path)
    _shapes(path, detector)
    reader = detector.change_reader
    if reader is not None and [str(c) for c in reader.classifier.classes_] != detector.classes:
        raise DetectorFileError(f"{path}: inconsistent detector file: the change reader's classes differ from the "
                                f"classifier's; retrain the detector")
