"""The catalogue file (HDF5): schema, streaming writer, reader and verification.

Layout (schema version 1)::

    /freqs (n_freq,) Hz              /outputs, /inputs  DOF labels
    /cases/label, /cases/category, /cases/spec (JSON of each case)
    /frf (n_case, n_freq, n_out, n_in) complex128, chunked by batches of cases, fletcher32
    /done, /failed (n_case,) bool    /failure (n_case,) text
    attributes: schema_version, spec_hash, model_hash, quantity, method, damping (JSON),
                created_by, created, complete, frf_sha256 (set when complete)

A build writes ``NAME.partial`` and renames it to ``NAME`` when every case is done.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import h5py
import numpy as np

from frfdd.catalogue.scenarios import Case, CatalogueError
from frfdd.dynamics.response import FRF

__all__ = ["SCHEMA_VERSION", "CatalogueWriter", "Catalogue", "partial_path"]

SCHEMA_VERSION = 1
_TEXT = h5py.string_dtype()
_REQUIRED = ("freqs", "outputs", "inputs", "cases/label", "cases/category", "cases/spec", "frf", "done", "failed",
             "failure")


def partial_path(path: str | Path) -> Path:
    """Where an unfinished build of ``path`` lives."""
    path = Path(path)
    return path.with_name(path.name + ".partial")


def _text(values) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in values]


def frf_digest(dataset, n_case: int, batch: int = 16) -> str:
    """SHA-256 of the FRF array in case order (read in batches)."""
    digest = hashlib.sha256()
    for start in range(0, n_case, batch):
        digest.update(np.ascontiguousarray(dataset[start:start + batch]).tobytes())
    return digest.hexdigest()


class CatalogueWriter:
    """Create or resume ``NAME.partial`` and stream batches of cases into it.

    Parameters
    ----------
    path
        The final file name (the writer works on ``path + ".partial"``).
    header
        ``spec_hash``, ``model_hash``, ``quantity``, ``method``, ``damping``, ``created_by``.
    freqs, outputs, inputs, cases
        The catalogue's axes.
    chunk_cases
        Cases per HDF5 chunk (the build's batch size).
    """

    def __init__(self, path: str | Path, header: dict, freqs: np.ndarray, outputs: list[str], inputs: list[str],
                 cases: list[Case], chunk_cases: int = 8):
        self.path = Path(path)
        self.partial = partial_path(self.path)
        self.n_case = len(cases)
        if self.partial.exists():
            try:
                self.file = h5py.File(self.partial, "r+")
            except OSError as error:
                raise CatalogueError(f"the unfinished build {self.partial} cannot be opened ({error}); "
                                     "delete it to start over") from None
            found = self.file.attrs.get("spec_hash", "")
            if found != header["spec_hash"]:
                self.file.close()
                raise CatalogueError(f"the unfinished build {self.partial} belongs to another specification "
                                     f"(spec hash {found[:12]}… ≠ {header['spec_hash'][:12]}…); delete it or build elsewhere")
            return
        self.partial.parent.mkdir(parents=True, exist_ok=True)
        f = self.file = h5py.File(self.partial, "w")
        f.attrs["schema_version"] = SCHEMA_VERSION
        for key, value in header.items():
            f.attrs[key] = value
        f.attrs["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
        f.attrs["complete"] = False
        f.create_dataset("freqs", data=np.asarray(freqs, dtype=float))
        f.create_dataset("outputs", data=outputs, dtype=_TEXT)
        f.create_dataset("inputs", data=inputs, dtype=_TEXT)
        f.create_dataset("cases/label", data=[c.label for c in cases], dtype=_TEXT)
        f.create_dataset("cases/category", data=[c.category for c in cases], dtype=_TEXT)
        f.create_dataset("cases/spec", data=[c.to_json() for c in cases], dtype=_TEXT)
        shape = (self.n_case, len(freqs), len(outputs), len(inputs))
        f.create_dataset("frf", shape=shape, dtype=np.complex128, chunks=(min(chunk_cases, self.n_case), *shape[1:]),
                         fletcher32=True, fillvalue=np.complex128(np.nan))
        f.create_dataset("done", shape=(self.n_case,), dtype=bool, fillvalue=False)
        f.create_dataset("failed", shape=(self.n_case,), dtype=bool, fillvalue=False)
        f.create_dataset("failure", shape=(self.n_case,), dtype=_TEXT, fillvalue="")
        f.flush()

    @property
    def done(self) -> np.ndarray:
        return self.file["done"][:]

    def write(self, results: list[tuple[int, object]]) -> None:
        """Store ``(case index, CaseResult)`` pairs, then mark them done and flush."""
        f = self.file
        for index, result in results:
            if result.data is not None:
                f["frf"][index] = result.data
            else:
                f["failed"][index] = True
                f["failure"][index] = result.failure
        for index, _ in results:
            f["done"][index] = True
        f.flush()

    def finish(self) -> Path:
        """Seal a complete build (content hash, ``complete``) and move it into place atomically."""
        f = self.file
        if not np.all(f["done"][:]):
            raise CatalogueError(f"{np.count_nonzero(~f['done'][:])} cases are not done; cannot finish {self.path}")
        f.attrs["frf_sha256"] = frf_digest(f["frf"], self.n_case)
        f.attrs["complete"] = True
        f.close()
        os.replace(self.partial, self.path)
        return self.path

    def close(self) -> None:
        """Close the partial file (it stays for a later resume)."""
        if self.file.id.valid:
            self.file.close()


@dataclass(frozen=True, eq=False)
class Catalogue:
    """A catalogue file opened for reading (everything but ``/frf`` is loaded).

    Use :meth:`open`; :meth:`frf` reads one case, :meth:`load` all of them.
    """

    path: Path
    attrs: dict
    freqs: np.ndarray
    outputs: list[str]
    inputs: list[str]
    cases: list[Case]
    done: np.ndarray
    failed: np.ndarray
    failure: list[str]

    @classmethod
    def open(cls, path: str | Path) -> "Catalogue":
        """Open and check a catalogue file; :class:`CatalogueError` for a foreign, old or corrupt one."""
        path = Path(path)
        if not path.exists():
            hint = f" (an unfinished build is at {partial_path(path)}; run the build again to resume)" \
                if partial_path(path).exists() else ""
            raise CatalogueError(f"catalogue file {path} does not exist{hint}")
        try:
            f = h5py.File(path, "r")
        except OSError as error:
            raise CatalogueError(f"{path} is not a readable HDF5 catalogue (corrupt or another format: {error})") from None
        with f:
            version = f.attrs.get("schema_version")
            if version is None:
                raise CatalogueError(f"{path} is an HDF5 file but not a frfdd catalogue (no schema_version)")
            if int(version) != SCHEMA_VERSION:
                raise CatalogueError(f"{path} has catalogue schema version {int(version)}; this frfdd reads version "
                                     f"{SCHEMA_VERSION} (rebuild it with this version)")
            missing = [name for name in _REQUIRED if name not in f]
            if missing:
                raise CatalogueError(f"{path} is corrupt: missing datasets {missing}")
            try:
                attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
                cases = [Case.from_json(s) for s in _text(f["cases/spec"][:])]
                return cls(path=path, attrs=attrs, freqs=f["freqs"][:], outputs=_text(f["outputs"][:]),
                           inputs=_text(f["inputs"][:]), cases=cases, done=f["done"][:], failed=f["failed"][:],
                           failure=_text(f["failure"][:]))
            except (OSError, KeyError, ValueError) as error:
                raise CatalogueError(f"{path} is corrupt: {error}") from None

    @property
    def labels(self) -> list[str]:
        return [c.label for c in self.cases]

    @property
    def complete(self) -> bool:
        return bool(self.attrs.get("complete")) and bool(np.all(self.done))

    def _read(self, selection) -> np.ndarray:
        try:
            with h5py.File(self.path, "r") as f:
                return f["frf"][selection]
        except OSError as error:
            raise CatalogueError(f"{self.path} is corrupt: reading /frf failed ({error})") from None

    def frf(self, case: int | str) -> FRF:
        """One case's FRFs as an :class:`~frfdd.FRF`."""
        index = self.labels.index(case) if isinstance(case, str) else int(case)
        if self.failed[index]:
            raise CatalogueError(f"case {self.labels[index]!r} failed at build time: {self.failure[index]}")
        return FRF(self.freqs, self._read(index), self.outputs, self.inputs, self.attrs.get("quantity", "accelerance"))

    def load(self) -> np.ndarray:
        """All FRFs ``(n_case, n_freq, n_out, n_in)`` (NaN for failed cases)."""
        return self._read(slice(None))

    def verify(self) -> dict:
        """Read every chunk (fletcher32), recompute the content hash, check the done mask.

        Returns a report dict; raises :class:`CatalogueError` on any inconsistency.
        """
        if not self.attrs.get("complete"):
            raise CatalogueError(f"{self.path} is not complete ({int(np.count_nonzero(self.done))}/{len(self.cases)} done)")
        try:
            with h5py.File(self.path, "r") as f:
                digest = frf_digest(f["frf"], len(self.cases))
        except OSError as error:
            raise CatalogueError(f"{self.path} is corrupt: a checksum failed while reading /frf ({error})") from None
        if digest != self.attrs.get("frf_sha256"):
            raise CatalogueError(f"{self.path} is corrupt: /frf content hash differs from the one recorded at build time")
        if not np.all(self.done):
            raise CatalogueError(f"{self.path} is marked complete but {np.count_nonzero(~self.done)} cases are not done")
        return {"path": str(self.path), "cases": len(self.cases), "failed": int(np.count_nonzero(self.failed)),
                "frf_sha256": digest, "schema_version": SCHEMA_VERSION}

    def info(self) -> str:
        """A human-readable summary."""
        size = self.path.stat().st_size
        categories: dict[str, int] = {}
        for c in self.cases:
            categories[c.category] = categories.get(c.category, 0) + 1
        lines = [
            f"catalogue {self.path} ({size / 1e6:.2f} MB), schema {self.attrs.get('schema_version')}, "
            f"built by {self.attrs.get('created_by')} on {self.attrs.get('created')}",
            f"{len(self.cases)} cases ({', '.join(f'{v} {k}' for k, v in categories.items())}); "
            f"{int(np.count_nonzero(self.done))} done, {int(np.count_nonzero(self.failed))} failed",
            f"{self.freqs.size} lines {self.freqs[0]:g}–{self.freqs[-1]:g} Hz; {len(self.outputs)} outputs × "
            f"{len(self.inputs)} inputs; quantity {self.attrs.get('quantity')}; method {self.attrs.get('method')}",
            f"spec hash {str(self.attrs.get('spec_hash'))[:16]}…, model hash {str(self.attrs.get('model_hash'))[:16]}…",
        ]
        for label, reason in zip(self.labels, self.failure):
            if reason:
                lines.append(f"  failed {label}: {reason}")
        return "\n".join(lines)
