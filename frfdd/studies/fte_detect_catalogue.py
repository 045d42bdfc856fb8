"""The detectors' catalogues: computed in memory (nothing written) or as HDF5 files read back.

Used by :func:`frfdd.studies.fte_detectors.train_detectors`; the report writes the files of
catalogues computed in memory (``frfdd.studies.fte_detect_report.write_catalogue``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from frfdd.catalogue import Catalogue, CatalogueSpec, build_catalogue, run_batch
from frfdd.catalogue.build import segment_batches

__all__ = ["BuiltCatalogue", "build_detection_catalogue", "CATALOGUE_FILE", "CALIBRATION_FILE"]

#: File names of the detectors' catalogues in a study's folder.
CATALOGUE_FILE = "fte_catalogue.h5"
CALIBRATION_FILE = "fte_catalogue_calibration.h5"

#: Cases per batch of a catalogue build (``build_catalogue``'s default; also the HDF5 chunk).
_BATCH = 8


@dataclass(frozen=True, eq=False)
class BuiltCatalogue:
    """A catalogue computed for the detectors: its FRFs in memory, and its file if one was built.

    Attributes
    ----------
    spec
        What it holds and how it was computed (:class:`~frfdd.catalogue.CatalogueSpec`).
    labels
        Configuration labels, in case order.
    categories
        Configuration label → category (``"undamaged"``, ``"50%"``, ``"100%"``, ``"double"``).
    data
        Accelerances ``(n_case, n_freq, n_out, n_in)``, complex, (m/s²)/N; NaN for a failed case.
    cases_per_second
        Rate of the build.
    path
        The HDF5 file it was built to, or ``None`` (built in memory, nothing written).
    """

    spec: CatalogueSpec
    labels: list[str]
    categories: dict[str, str]
    data: np.ndarray
    cases_per_second: float
    path: Path | None = None

    @property
    def undamaged(self) -> int:
        """Index of the undamaged configuration."""
        return self.labels.index("undamaged")


def build_detection_catalogue(spec: CatalogueSpec, path: str | Path | None = None) -> BuiltCatalogue:
    """Compute a catalogue in this process: in memory, or as the HDF5 file ``path`` read back.

    Parameters
    ----------
    spec
        The catalogue (:class:`~frfdd.catalogue.CatalogueSpec`).
    path
        ``None``: nothing is written.  Else the file is built there
        (:func:`~frfdd.catalogue.build_catalogue`, replacing a file already there) and read back.
        Both give the same numbers bit for bit (the same batches through the same kernel).

    Returns
    -------
    BuiltCatalogue
    """
    started = time.perf_counter()
    if path is not None:
        path = Path(path)
        if path.exists():
            path.unlink()  # a study builds its own; resuming is for `frfdd catalogue build`
        report = build_catalogue(spec, path, progress=None)
        catalogue = Catalogue.open(path)
        return BuiltCatalogue(spec, catalogue.labels, {c.label: c.category for c in catalogue.cases},
                              catalogue.load(), report.cases_per_second, path)
    cases = spec.cases
    data = np.full((len(cases), len(spec.freqs), len(spec.outputs), len(spec.inputs)), np.nan, dtype=np.complex128)
    for batch in segment_batches(list(range(len(cases))), _BATCH):
        for index, result in run_batch(spec, batch):
            if result.data is not None:
                data[index] = result.data
    elapsed = time.perf_counter() - started
    return BuiltCatalogue(spec, [c.label for c in cases], {c.label: c.category for c in cases}, data,
                          len(cases) / elapsed if elapsed > 0 else float("inf"))
