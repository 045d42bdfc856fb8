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

Reading it back (:func:`load_detector`) checks, before any object is made: the format and
version (version 1 files hold no seal and are refused with "retrain"), the seal (an entry that
was changed, added or removed is named), that every fitted number is finite, and that the
shapes agree with each other and with the lines and FRF pairs.  The seal catches accidental or
careless edits; it is not a signature (no key).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from frfdd.detect.baseline import BaselineChangeTest
from frfdd.detect.detector import Reader, TrainedDetector
from frfdd.detect.healthy_first import HealthyFirstClassifier
from frfdd.detect.severity import SeverityInterpolator
from frfdd.errors import DetectorFileError

__all__ = ["save_detector", "load_detector", "FORMAT", "VERSION"]

FORMAT = "frfdd-detector"
VERSION = 2
_PARAMS = ("n_components", "shrinkage", "healthy_class", "false_alarm")
_CHANGE_PARAMS = ("false_alarm", "calibration_fraction")
_SEAL_PREFIX = b"frfdd detector seal, format 2\n"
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


def _record(value: np.ndarray) -> dict:
    array = np.ascontiguousarray(value)
    return {"dtype": array.dtype.str, "shape": list(array.shape), "sha256": hashlib.sha256(array.tobytes()).hexdigest()}


def _seal(manifest: dict, meta: str) -> str:
    digest = hashlib.sha256(_SEAL_PREFIX)
    digest.update(json.dumps(manifest, sort_keys=True, separators=(",", ":")).encode())
    digest.update(meta.encode())
    return digest.hexdigest()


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


def save_detector(detector: TrainedDetector, path: str | Path) -> Path:
    """Write ``detector`` to ``path`` (``.npz``; see the module's table), sealed."""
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
    text = json.dumps(meta)
    arrays["meta"] = np.array(text)
    arrays["format"], arrays["version"] = np.array(FORMAT), np.array(VERSION)
    manifest = {name: _record(value) for name, value in sorted(arrays.items())}
    arrays["manifest"] = np.array(json.dumps(manifest, sort_keys=True))
    arrays["seal"] = np.array(_seal(manifest, text))
    with path.open("wb") as handle:
        np.savez(handle, **arrays)
    return path


def _entries(path: Path) -> dict[str, np.ndarray]:
    if not path.exists():
        raise DetectorFileError(f"{path}: no such detector file")
    if path.is_dir():
        raise DetectorFileError(f"{path} is a folder, not a detector file")
    try:
        with np.load(path, allow_pickle=False) as archive:
            return {k: archive[k] for k in archive.files}
    except Exception as error:  # a truncated or foreign file: zipfile, numpy and OS errors alike
        raise DetectorFileError(f"{path}: not a detector file (.npz without pickles): {type(error).__name__}: "
                                f"{error}") from None


def _check_seal(path: Path, entries: dict[str, np.ndarray]) -> None:
    try:
        stored = json.loads(str(entries["manifest"]))
        seal = str(entries["seal"])
    except (KeyError, ValueError):
        raise DetectorFileError(f"{path}: the detector file has no seal (manifest and seal entries); retrain it with "
                                f"frfdd catalogue train-detector") from None
    found = {name: _record(value) for name, value in entries.items() if name not in ("manifest", "seal")}
    changed = sorted(n for n in stored.keys() & found.keys() if stored[n] != found[n])
    missing, added = sorted(stored.keys() - found.keys()), sorted(found.keys() - stored.keys())
    problems = ([f"changed: {', '.join(changed)}"] if changed else []) + \
               ([f"missing: {', '.join(missing)}"] if missing else []) + ([f"added: {', '.join(added)}"] if added else [])
    if problems:
        raise DetectorFileError(f"{path}: the detector file's seal does not match its contents ({'; '.join(problems)}); "
                                f"retrain it or restore the file")
    if _seal(stored, str(entries["meta"])) != seal:
        raise DetectorFileError(f"{path}: the detector file's seal does not match its manifest (the seal or the "
                                f"manifest was edited); retrain it or restore the file")


def _finite(path: Path, entries: dict[str, np.ndarray]) -> None:
    bad = sorted(n for n, v in entries.items() if v.dtype.kind in "fc" and not np.all(np.isfinite(v))
                 and n not in ("classifier.threshold_",))
    if bad:
        raise DetectorFileError(f"{path}: non-finite fitted values in {', '.join(bad)}; retrain the detector")


def _classifier_shapes(c, prefix: str, n_features: int) -> list[str]:
    n_classes = len(c.classes_)
    k = c.components_.shape[0] if np.ndim(c.components_) == 2 else -1
    expected = {"components_": (k, n_features), "mean_": (n_features,), "centroids_": (n_classes, k),
                "precision_": (k, k), "whitened_centroids_": (n_classes, k), "projection_": (n_features, k),
                "offset_": (k,), "centroid_norms_": (n_classes,)}
    return [f"{prefix}.{name} {np.shape(getattr(c, name))} (expected {shape})" for name, shape in expected.items()
            if np.shape(getattr(c, name)) != shape]


def _shapes(path: Path, detector: TrainedDetector) -> None:
    n_features = len(detector.pairs) * detector.freqs.size
    wrong = _classifier_shapes(detector.classifier, "classifier", n_features)
    if detector.change_reader is not None:
        wrong += _classifier_shapes(detector.change_reader.classifier, "changeclf", n_features)
    if detector.change_test is not None and np.shape(detector.change_test.scale_) != (n_features,):
        wrong.append(f"change.scale_ {np.shape(detector.change_test.scale_)} (expected ({n_features},))")
    if wrong:
        raise DetectorFileError(f"{path}: inconsistent detector file: {'; '.join(wrong)} for {len(detector.pairs)} "
                                f"FRFs × {detector.freqs.size} lines; retrain the detector")
    classes = set(detector.classes)
    groups = [*detector.groups, *(detector.change_reader.groups if detector.change_reader is not None else ())]
    unknown = sorted({x for g in groups for x in g} - classes) + sorted(set(detector.categories) - classes)
    if unknown:
        raise DetectorFileError(f"{path}: groups or categories name classes the classifier lacks: {unknown[:5]}")


def load_detector(path: str | Path) -> TrainedDetector:
    """Read a detector written by :func:`save_detector` (see the module notes for what is checked).

    Raises
    ------
    DetectorFileError
        Naming the file and what is wrong: not a detector file, another format or version, a broken
        seal (with the entries that changed), non-finite fitted values, inconsistent shapes.
    """
    path = Path(path)
    entries = _entries(path)
    if str(entries.get("format", "")) != FORMAT:
        raise DetectorFileError(f"{path}: format {str(entries.get('format', 'missing'))!r}, expected {FORMAT!r}")
    try:
        version = int(entries.get("version", -1))
    except (TypeError, ValueError):
        version = -1
    if version == 1:
        raise DetectorFileError(f"{path}: a version 1 detector file (unsealed, healthy-first only); retrain it with "
                                f"frfdd catalogue train-detector")
    if version != VERSION:
        raise DetectorFileError(f"{path}: version {entries.get('version')}, this frfdd reads version {VERSION}")
    _check_seal(path, entries)
    _finite(path, entries)
    try:
        meta = json.loads(str(entries["meta"]))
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
            reader = Reader(change_classifier, float(r["novelty_threshold"]),
                            _severity_from(r["severity"], "changesev", entries, change_classifier)
                            if "severity" in r else None, tuple(tuple(g) for g in r["groups"]), float(r["temperature"]),
                            entries.get("changeres.scale"), float(r.get("residual_threshold", float("inf"))))
        pairs = tuple((str(o), str(i)) for o, i in meta["pairs"])
        detector = TrainedDetector(classifier, np.asarray(entries["freqs"], float), tuple(meta["outputs"]),
                                   tuple(meta["inputs"]), pairs, str(meta["quantity"]), dict(meta["categories"]),
                                   float(meta["novelty_threshold"]), change, severity,
                                   tuple(tuple(g) for g in meta.get("groups", ())), float(meta.get("temperature", 1.0)),
                                   dict(meta.get("training", {})), reader)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
        raise DetectorFileError(f"{path}: a detector file with missing or malformed entries ({error!r})") from None
    for fitted in [classifier] + ([reader.classifier] if reader is not None else []):
        for name in ("classes_", "mean_", "components_", "centroids_", "precision_", "projection_", "offset_",
                     "whitened_centroids_", "centroid_norms_"):
            if not hasattr(fitted, name):
                raise DetectorFileError(f"{path}: the classifier's {name} is missing")
    _shapes(path, detector)
    if reader is not None and [str(c) for c in reader.classifier.classes_] != detector.classes:
        raise DetectorFileError(f"{path}: inconsistent detector file: the change reader's classes differ from the "
                                f"classifier's; retrain the detector")
    return detector
