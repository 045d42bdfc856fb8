"""A trained detector users keep: train it from a catalogue, save it to a plain file, load and apply it.

:func:`train_detector` trains a :class:`~frfdd.detect.healthy_first.HealthyFirstClassifier` on
variants of a catalogue's FRFs (:func:`~frfdd.detect.augment.augment_log_magnitudes`: a common
modulus stretch and the test's H1 noise, any structure) and keeps with it what its features
mean: the spectral lines (Hz), the catalogue's outputs and inputs, the FRF pairs read and the FRF
quantity.  :class:`TrainedDetector` predicts on FRF arrays ``(n_sets, n_freq, n_out, n_in)`` on
those lines and gives per set the class probabilities and a verdict: healthy, damaged as a
catalogue case, or damaged but not like any case ("not in the catalogue": its nearest class is
farther than the ``1 − α`` quantile of the training rows' distances to their own class).

The file (:meth:`TrainedDetector.save`) is a NumPy ``.npz`` archive read with
``allow_pickle=False`` — numbers, strings and one JSON text, nothing executable:

=====================  ==============================================================
entry                  content
=====================  ==============================================================
``format``             ``"frfdd-detector"``
``version``            ``1``
``meta``               JSON: estimator parameters, scalar fitted values, quantity,
                       outputs, inputs, pairs, categories, training settings, ``novelty_threshold``
``freqs``              the lines, Hz
``fitted.<name>``      every array fitted attribute of the classifier (``mean_``,
                       ``components_``, ``centroids_``, ``precision_``, ``classes_`` …)
=====================  ==============================================================
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frfdd.detect.augment import augment_log_magnitudes
from frfdd.detect.features import log_magnitude_features, pair_indices
from frfdd.detect.healthy_first import HealthyFirstClassifier
from frfdd.dofs import format_dof
from frfdd.dynamics.response import FRF, resample, same_lines
from frfdd.errors import DetectorFileError, FrequencyGridError, OptionError

__all__ = ["TrainedDetector", "Verdict", "train_detector", "novelty_threshold", "FORMAT", "VERSION"]

FORMAT = "frfdd-detector"
VERSION = 1
_PARAMS = ("n_components", "shrinkage", "healthy_class", "false_alarm")


@dataclass(frozen=True)
class Verdict:
    """What a detector says of one measured set.

    Attributes
    ----------
    label
        The decided class (the healthy label, or a catalogue case).
    state
        ``"healthy"``, ``"damaged"`` or ``"damaged, not in the catalogue"``.
    probabilities
        The most probable classes and their probabilities, best first.
    """

    label: str
    state: str
    probabilities: tuple[tuple[str, float], ...]


@dataclass(frozen=True, eq=False)
class TrainedDetector:
    """A fitted healthy-first classifier with the meaning of its features.

    Attributes
    ----------
    classifier
        The fitted :class:`~frfdd.detect.healthy_first.HealthyFirstClassifier`.
    freqs
        Spectral lines of the features, Hz.
    outputs, inputs
        DOF labels of the FRF arrays it reads (their axes 2 and 3).
    pairs
        ``(output, input)`` of the FRFs its features are made of, in feature order.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``.
    categories
        Class label → category (``undamaged``, …).
    novelty_threshold
        Squared distance beyond which a damaged set is "not in the catalogue".
    training
        The training settings (for the record).
    """

    classifier: HealthyFirstClassifier
    freqs: np.ndarray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    pairs: tuple[tuple[str, str], ...]
    quantity: str
    categories: dict[str, str]
    novelty_threshold: float
    training: dict = field(default_factory=dict)

    def features(self, data) -> np.ndarray:
        """Log-magnitude features of FRF arrays ``(n_sets, n_freq, n_out, n_in)`` on :attr:`freqs`."""
        data = np.asarray(data)
        if data.ndim == 3:
            data = data[None]
        expected = (self.freqs.size, len(self.outputs), len(self.inputs))
        if data.ndim != 4 or data.shape[1:] != expected:
            raise OptionError(f"data: FRF arrays (n_sets, n_freq, n_out, n_in) with (n_freq, n_out, n_in) = {expected} "
                              f"(the detector's lines, outputs {list(self.outputs)} and inputs {list(self.inputs)}), "
                              f"got shape {data.shape}")
        if not np.all(np.isfinite(data)) or np.any(np.abs(data) == 0):
            raise OptionError("data: FRFs must be finite and non-zero (their log-magnitudes are the features)")
        return log_magnitude_features(data, pair_indices(list(self.outputs), list(self.inputs), list(self.pairs)))

    def predict(self, data) -> list[str]:
        """The decided class of each set."""
        return [str(c) for c in self.classifier.predict(self.features(data))]

    def predict_proba(self, data) -> np.ndarray:
        """Class probabilities ``(n_sets, n_classes)`` in the order of :attr:`classes`."""
        return self.classifier.predict_proba(self.features(data))

    @property
    def classes(self) -> list[str]:
        """The class labels."""
        return [str(c) for c in self.classifier.classes_]

    def verdicts(self, data, top: int = 3) -> list[Verdict]:
        """Per set: the decision, healthy / damaged / damaged but not in the catalogue, and the ``top`` probabilities."""
        X = self.features(data)
        labels = self.classifier.predict(X)
        proba = self.classifier.predict_proba(X)
        d = self.classifier._distances(X)
        h = getattr(self.classifier, "healthy_index_", None)
        out = []
        for row, label, p in zip(d, labels, proba):
            label = str(label)
            if h is not None and label == self.classes[h]:
                state = "healthy"
            else:
                nearest = np.delete(row, h).min() if h is not None else row.min()
                state = "damaged" if nearest <= self.novelty_threshold else "damaged, not in the catalogue"
            order = np.argsort(-p, kind="stable")[:top]
            out.append(Verdict(label, state, tuple((self.classes[k], float(p[k])) for k in order)))
        return out

    def measured_data(self, measured: FRF, *, resample_lines: bool = False) -> np.ndarray:
        """A measured set as the array ``(1, n_freq, n_out, n_in)`` this detector reads.

        The quantity is converted; the lines must be the detector's (or, with ``resample_lines``,
        are interpolated onto them); the outputs and inputs are taken in the detector's order.

        Raises
        ------
        FrequencyGridError
            Other lines without ``resample_lines``.
        OptionError
            A DOF of the detector that the measured set does not hold.
        """
        if measured.quantity != self.quantity:
            measured = measured.to(self.quantity)
        if same_lines(measured.freqs, self.freqs):
            pass
        elif resample_lines:
            measured = resample(measured, self.freqs)
        else:
            raise FrequencyGridError(
                f"measured lines ({measured.freqs.size}, {measured.freqs[0]:g}–{measured.freqs[-1]:g} Hz) differ from "
                f"the detector's ({self.freqs.size}, {self.freqs[0]:g}–{self.freqs[-1]:g} Hz); pass --resample "
                "(resample_lines=True) to interpolate onto the detector's lines explicitly")
        have_out = {format_dof(d) for d in measured.outputs}
        have_in = {format_dof(d) for d in measured.inputs}
        missing = [o for o in self.outputs if o not in have_out] + [i for i in self.inputs if i not in have_in]
        if missing:
            raise OptionError(f"the measured set lacks {missing} (the detector reads outputs {list(self.outputs)} and "
                              f"inputs {list(self.inputs)})")
        return measured.select(outputs=list(self.outputs), inputs=list(self.inputs)).data[None]

    def save(self, path: str | Path) -> Path:
        """Write the detector to ``path`` (``.npz``; see the module's table)."""
        path = Path(path)
        fitted = {}
        scalars = {}
        for name, value in vars(self.classifier).items():
            if not name.endswith("_") or name.startswith("_"):
                continue
            if isinstance(value, np.ndarray):
                fitted[f"fitted.{name}"] = value.astype(str) if value.dtype.kind in "OU" else value
            elif isinstance(value, (bool, int, float, str, type(None), np.generic)):
                scalars[name] = value.item() if isinstance(value, np.generic) else value  # inf: JSON's Infinity
        meta = {"kind": "healthy-first", "params": {k: getattr(self.classifier, k) for k in _PARAMS},
                "scalars": scalars, "quantity": self.quantity, "outputs": list(self.outputs),
                "inputs": list(self.inputs), "pairs": [list(p) for p in self.pairs], "categories": self.categories,
                "novelty_threshold": self.novelty_threshold, "training": self.training}
        with path.open("wb") as handle:
            np.savez(handle, format=np.array(FORMAT), version=np.array(VERSION), meta=np.array(json.dumps(meta)),
                     freqs=np.asarray(self.freqs, float), **fitted)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "TrainedDetector":
        """Read a detector written by :meth:`save` (refused with :class:`~frfdd.errors.DetectorFileError` if it is not one)."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as archive:
                entries = {k: archive[k] for k in archive.files}
        except FileNotFoundError:
            raise DetectorFileError(f"{path}: no such detector file") from None
        except (OSError, ValueError) as error:
            raise DetectorFileError(f"{path}: not a detector file (.npz without pickles): {error}") from None
        if str(entries.get("format", "")) != FORMAT:
            raise DetectorFileError(f"{path}: format {str(entries.get('format', 'missing'))!r}, expected {FORMAT!r}")
        if int(entries.get("version", -1)) != VERSION:
            raise DetectorFileError(f"{path}: version {entries.get('version')}, this frfdd reads version {VERSION}")
        try:
            meta = json.loads(str(entries["meta"]))
            classifier = HealthyFirstClassifier(**{k: meta["params"][k] for k in _PARAMS})
            for key, value in entries.items():
                if key.startswith("fitted."):
                    setattr(classifier, key[len("fitted."):], value)
            for name, value in meta["scalars"].items():
                setattr(classifier, name, value)
            pairs = tuple((str(o), str(i)) for o, i in meta["pairs"])
            detector = cls(classifier, np.asarray(entries["freqs"], float), tuple(meta["outputs"]), tuple(meta["inputs"]),
                           pairs, str(meta["quantity"]), dict(meta["categories"]), float(meta["novelty_threshold"]),
                           dict(meta.get("training", {})))
        except (KeyError, TypeError, ValueError) as error:
            raise DetectorFileError(f"{path}: a detector file with missing or malformed entries ({error!r})") from None
        for name in ("classes_", "mean_", "components_", "centroids_", "precision_"):
            if not hasattr(classifier, name):
                raise DetectorFileError(f"{path}: the classifier's {name} is missing")
        return detector


def train_detector(catalogue, *, frfs: str | Sequence[tuple[str, str]] = "all", n_per_case: int = 30,
                   n_healthy: int = 400, modulus_std: float = 0.002, noise: float = 0.01, n_avg: int = 20,
                   n_components: int = 40, shrinkage: float = 0.1, false_alarm: float = 0.01,
                   seed: int = 0) -> TrainedDetector:
    """Train a healthy-first detector on variants of a catalogue's FRFs.

    Parameters
    ----------
    catalogue
        An open :class:`frfdd.catalogue.Catalogue` (failed cases are left out); its case of category
        ``undamaged`` is the healthy class (without one: no healthy test).
    frfs
        ``"all"`` (every output × input), ``"driving"`` (outputs equal to inputs) or
        ``(output, input)`` pairs.
    n_per_case, n_healthy
        Training variants of each case, and of the healthy case.
    modulus_std, noise, n_avg
        The variants' common modulus scatter (relative std), the test's noise ratio and its H1
        averages (:func:`~frfdd.detect.augment.augment_log_magnitudes`).
    n_components, shrinkage, false_alarm
        Of the classifier (``false_alarm``: α of the healthy test and of the novelty threshold).
    seed
        The variants' seed.

    Returns
    -------
    TrainedDetector
    """
    outputs, inputs = list(catalogue.outputs), list(catalogue.inputs)
    if isinstance(frfs, str):
        if frfs == "all":
            pairs = [(o, i) for o in outputs for i in inputs]
        elif frfs == "driving":
            pairs = [(o, o) for o in outputs if o in inputs]
        else:
            raise OptionError(f"frfs = {frfs!r}: 'all', 'driving' or a list of (output, input) pairs")
    else:
        pairs = [(str(o), str(i)) for o, i in frfs]
    if not pairs:
        raise OptionError("frfs: no FRF pair selected (the catalogue has no driving point?)")
    for n, name in ((n_per_case, "n_per_case"), (n_healthy, "n_healthy")):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise OptionError(f"{name} = {n!r}: must be an integer >= 2")
    index = pair_indices(outputs, inputs, pairs)
    ok = ~np.asarray(catalogue.failed)
    labels = [label for label, good in zip(catalogue.labels, ok) if good]
    categories = {c.label: c.category for c in catalogue.cases if c.label in labels}
    healthy = [k for k, label in enumerate(labels) if categories[label] == "undamaged"]
    data = np.asarray(catalogue.load())[ok]
    rng = np.random.default_rng(seed)
    rows, y = [], []
    reference = healthy[0] if healthy else 0
    for k in range(n_per_case):  # one variant of every case per draw (the same stream as all at once)
        variant = augment_log_magnitudes(data, catalogue.freqs, 1, rng, modulus_std=modulus_std, noise=noise,
                                         n_avg=n_avg, undamaged_index=reference)[:, 0]
        rows.append(_from_logs(variant, index))
        y += labels
    if healthy:
        extra = augment_log_magnitudes(data[reference:reference + 1], catalogue.freqs, n_healthy - n_per_case, rng,
                                       modulus_std=modulus_std, noise=noise, n_avg=n_avg, undamaged_index=0)[0]
        rows.append(_from_logs(extra, index))
        y += [labels[reference]] * extra.shape[0]
    X, y = np.vstack(rows), np.array(y)
    classifier = HealthyFirstClassifier(n_components=n_components, shrinkage=shrinkage,
                                        healthy_class=labels[reference] if healthy else None,
                                        false_alarm=false_alarm).fit(X, y)
    novelty = novelty_threshold(classifier, X, y, false_alarm)
    settings = {"frfs": frfs if isinstance(frfs, str) else [list(p) for p in pairs], "n_per_case": n_per_case,
                "n_healthy": n_healthy, "modulus_std": modulus_std, "noise": noise, "n_avg": n_avg, "seed": seed}
    return TrainedDetector(classifier, np.asarray(catalogue.freqs, float), tuple(outputs), tuple(inputs),
                           tuple(pairs), str(catalogue.attrs.get("quantity", "accelerance")), categories, novelty,
                           settings)


def novelty_threshold(classifier, X, y, false_alarm: float) -> float:
    """The ``⌈(n + 1)(1 − α)⌉``-th smallest squared distance of training rows ``X`` to their own class ``y``.

    A set whose nearest class is farther than this is unlike the training data of every class
    ("not in the catalogue"); for rows like the training ones the rate of that verdict is at most α.
    """
    own = classifier._distances(X)[np.arange(len(y)), np.searchsorted(classifier.classes_, np.asarray(y))]
    rank = math.ceil((own.size + 1) * (1.0 - float(false_alarm)))
    return float(np.sort(own)[min(rank, own.size) - 1])


def _from_logs(logs: np.ndarray, index: list[tuple[int, int]]) -> np.ndarray:
    """Features (FRF-major, as :func:`~frfdd.detect.features.log_magnitude_features`) of log-magnitudes
    ``(n, n_freq, n_out, n_in)``."""
    o, i = np.array([q[0] for q in index]), np.array([q[1] for q in index])
    return logs[:, :, o, i].transpose(0, 2, 1).reshape(logs.shape[0], -1)
