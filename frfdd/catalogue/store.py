"""The catalogue file (HDF5): schema, streaming writer, reader and verification.

Layout (schema version 1)::

    /freqs (n_freq,) Hz              /outputs, /inputs  DOF labels
    /cases/label, /cases/category, /cases/spec (JSON of each case)
    /frf (n_case, n_freq, n_out, n_in) complex128, chunked by batches of cases, fletcher32
    /done, /failed (n_case,) bool    /failure (n_case,) text
    attributes: schema_version, spec_hash, model_hash, quantity, method, damping (JSON),
                created_by, created, complete, frf_sha256 (set when complete)
    /seal (group, set when complete): attributes ``sha256`` and ``manifest``

A build writes ``NAME.partial`` and renames it to ``NAME`` when every case is done.  Just before
the rename it *seals* the file: ``/seal`` records, for every object outside ``/seal`` (groups,
datasets, links, and the attributes of each), its kind, dtype, shape and the SHA-256 of its bytes
(the manifest), and the SHA-256 of that manifest in canonical JSON (the seal).  Readers refuse a
file whose seal is missing or does not match its content, naming what changed.  The seal lives
in its own group rather than among the root attributes so that two builds of the same
specification keep identical root attributes (creation time aside), as before.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import h5py
import numpy as np

from frfdd.catalogue.scenarios import Case
from frfdd.catalogue.seal import (
    SEAL_GROUP,
    _rebuild_hint,
    _text,
    check_seal,
    dataset_record,
    seal_file,
)
from frfdd.dynamics.response import FRF
from frfdd.errors import CatalogueError

__all__ = ["SCHEMA_VERSION", "SEAL_GROUP", "CatalogueWriter", "Catalogue", "partial_path", "lock_path", "seal_file",
           "check_seal", "build_running", "RUNNING"]

SCHEMA_VERSION = 1
_TEXT = h5py.string_dtype()
_REQUIRED = ("freqs", "outputs", "inputs", "cases/label", "cases/category", "cases/spec", "frf", "done", "failed",
             "failure")


def partial_path(path: str | Path) -> Path:
    """Where an unfinished build of ``path`` lives."""
    path = Path(path)
    return path.with_name(path.name + ".partial")


def lock_path(path: str | Path) -> Path:
    """The lock file that keeps a second build of ``path`` out while one runs."""
    path = Path(path)
    return path.with_name(path.name + ".lock")


#: What a reader says of a file whose build holds its lock (:func:`build_running`).
RUNNING = "a build of this file is running; run again when it ends"
_REPLACED = "it was replaced by another catalogue"


def build_running(path: str | Path) -> bool:
    """Whether a build of the catalogue ``path`` holds its lock now (``path`` may name its ``.partial``).

    The lock file is opened read-only, never created; on systems without ``fcntl.flock`` this
    says ``False``.
    """
    path = Path(path)
    if path.name.endswith(".partial"):
        path = path.with_name(path.name[:-len(".partial")])
    try:
        import fcntl

        fd = os.open(lock_path(path), os.O_RDONLY)
    except (ImportError, OSError):
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        os.close(fd)  # (closing releases the shared lock)
    return False


def _advice(path: Path) -> str:
    """What to do about a refused catalogue: wait for the build that is running, or rebuild it."""
    return RUNNING if build_running(path) else _rebuild_hint(path)


def frf_digest(dataset, n_case: int, batch: int = 16) -> str:
    """SHA-256 of the FRF array in case order (read in batches)."""
    digest = hashlib.sha256()
    for start in range(0, n_case, batch):
        digest.update(np.ascontiguousarray(dataset[start:start + batch]).tobytes())
    return digest.hexdigest()


def _fingerprint(path: Path) -> tuple:
    """What changes whenever a file is written or replaced (ctime cannot be set by a user)."""
    st = path.stat()
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns


def _check_replaceable(path: Path) -> None:
    """Refuse a build whose finished file would replace a file that is not a catalogue (a model, a spec)."""
    if not path.exists() or path.is_dir():
        return
    try:
        with h5py.File(path, "r") as f:
            if "schema_version" in f.attrs:
                return
    except OSError:
        pass
    raise CatalogueError(f"cannot build {path}: the file exists and is not a frfdd catalogue, and the build would "
                         f"replace it; choose another output path (-o) or delete the file; nothing was written")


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

    Attributes
    ----------
    created
        Whether this writer made the partial file (a new one is written next to it and moved into
        place whole, so a killed build never leaves one half made) rather than resuming one.
    n_written
        Cases this writer has stored.

    Raises
    ------
    CatalogueError
        Before any file is made, when ``path`` is a file that is not a catalogue (the finished build
        would replace it: a model or a specification given as the output); when the partial file
        cannot be opened or belongs to another specification.
    """

    def __init__(self, path: str | Path, header: dict, freqs: np.ndarray, outputs: list[str], inputs: list[str],
                 cases: list[Case], chunk_cases: int = 8):
        self.path = Path(path)
        self.partial = partial_path(self.path)
        self.n_case = len(cases)
        self.created = False  # this writer made the partial file (it did not resume one)
        self.n_written = 0    # cases stored by this writer
        _check_replaceable(self.path)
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
        self._create(header, freqs, outputs, inputs, cases, chunk_cases)

    def _create(self, header: dict, freqs: np.ndarray, outputs: list[str], inputs: list[str], cases: list[Case],
                chunk_cases: int) -> None:
        """Write a new partial file next to it and move it into place whole (a killed build leaves none half-made)."""
        self.partial.parent.mkdir(parents=True, exist_ok=True)
        fresh = self.partial.with_name(self.partial.name + ".new")
        try:
            with h5py.File(fresh, "w") as f:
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
                f.create_dataset("frf", shape=shape, dtype=np.complex128,
                                 chunks=(min(chunk_cases, self.n_case), *shape[1:]), fletcher32=True,
                                 fillvalue=np.complex128(np.nan))
                f.create_dataset("done", shape=(self.n_case,), dtype=bool, fillvalue=False)
                f.create_dataset("failed", shape=(self.n_case,), dtype=bool, fillvalue=False)
                f.create_dataset("failure", shape=(self.n_case,), dtype=_TEXT, fillvalue="")
            os.replace(fresh, self.partial)
        except BaseException:
            fresh.unlink(missing_ok=True)
            raise
        self.created = True
        self.file = h5py.File(self.partial, "r+")

    @property
    def done(self) -> np.ndarray:
        return self.file["done"][:]

    def write(self, results: list[tuple[int, object]]) -> None:
        """Store ``(case index, CaseResult)`` pairs, then mark them done and flush.

        Runs of consecutive cases go to ``/frf`` in one write each; the flags in one write per flag.
        """
        f = self.file
        computed = sorted((i, r.data) for i, r in results if r.data is not None)
        start = 0
        while start < len(computed):
            stop = start + 1
            while stop < len(computed) and computed[stop][0] == computed[stop - 1][0] + 1:
                stop += 1
            f["frf"][computed[start][0]:computed[stop - 1][0] + 1] = np.stack([d for _, d in computed[start:stop]])
            start = stop
        failed = sorted((i, r.failure) for i, r in results if r.data is None)
        if failed:
            f["failed"][[i for i, _ in failed]] = True
            for index, why in failed:
                f["failure"][index] = why
        f["done"][sorted(i for i, _ in results)] = True
        f.flush()
        self.n_written += len(results)

    @property
    def failed(self) -> np.ndarray:
        return self.file["failed"][:]

    def finish(self) -> Path:
        """Seal a complete build (content hash, ``complete``, ``/seal``) and move it into place atomically.

        Safe to repeat on a partial file that was killed while finishing (the seal is rewritten).
        """
        f = self.file
        if not np.all(f["done"][:]):
            raise CatalogueError(f"{np.count_nonzero(~f['done'][:])} cases are not done; cannot finish {self.path}")
        f.flush()
        frf = dataset_record(f["frf"], self.partial)  # read back once: its digest is frf_sha256 and its seal record
        f.attrs["frf_sha256"] = frf["sha256"]
        f.attrs["complete"] = True
        seal_file(f, self.partial, known={"/frf": frf})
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
    seal: str = ""
    _checked: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def open(cls, path: str | Path) -> "Catalogue":
        """Open and check a catalogue file.

        The whole file is read once to check its seal (and every fletcher32 checksum).

        Raises
        ------
        CatalogueError
            For a missing, foreign, old-schema, unfinished, unsealed, corrupt or altered file; the
            message names the file, what is wrong, and what to do.
        """
        path = Path(path)
        if not path.exists():
            hint = f" ({RUNNING}: its unfinished file is {partial_path(path)})" if build_running(path) else \
                f" (an unfinished build is at {partial_path(path)}; run the build again to resume)" \
                if partial_path(path).exists() else ""
            raise CatalogueError(f"catalogue file {path} does not exist{hint}")
        try:
            before = _fingerprint(path)
            f = h5py.File(path, "r")
        except OSError as error:
            if build_running(path):  # the build holds the file (HDF5 locks it while it writes)
                raise CatalogueError(f"{path} cannot be read now: {RUNNING}") from None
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
                raise CatalogueError(f"{path} is corrupt: missing datasets {missing}; {_advice(path)}")
            if not bool(f.attrs.get("complete", False)):
                done = f["done"][:] if isinstance(f.get("done"), h5py.Dataset) else np.zeros(0, bool)
                state = f"{path} is an unfinished build ({int(np.count_nonzero(done))}/{done.size} cases done, not " \
                        f"marked complete)"
                if build_running(path):
                    raise CatalogueError(f"{state}: {RUNNING}")
                raise CatalogueError(f"{state}; finish it by running the build again (`frfdd catalogue build "
                                     f"SPEC.toml`), or {_rebuild_hint(path)}")
            seal, _, problems = check_seal(f, path)
            if seal is None:
                raise CatalogueError(f"{path} cannot be trusted: {problems[0]}; {_advice(path)}")
            if problems:
                raise CatalogueError(f"{path} was altered or damaged after it was built: {'; '.join(problems)}; "
                                     f"{_advice(path)}")
            try:
                attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
                cases = [Case.from_json(s) for s in _text(f["cases/spec"][:])]
                catalogue = cls(path=path, attrs=attrs, freqs=f["freqs"][:], outputs=_text(f["outputs"][:]),
                                inputs=_text(f["inputs"][:]), cases=cases, done=f["done"][:], failed=f["failed"][:],
                                failure=_text(f["failure"][:]), seal=seal)
            except (OSError, KeyError, ValueError) as error:
                raise CatalogueError(f"{path} is corrupt: {error}; {_advice(path)}") from None
        if _fingerprint(path) != before:
            raise CatalogueError(f"{path} changed while it was being checked; "
                                 f"{RUNNING if build_running(path) else 'open it again'}")
        catalogue._checked["fingerprint"] = before
        return catalogue

    @property
    def labels(self) -> list[str]:
        return [c.label for c in self.cases]

    @property
    def complete(self) -> bool:
        return bool(self.attrs.get("complete")) and bool(np.all(self.done))

    def _still_sealed(self) -> bool:
        """Whether the file is unchanged since its seal was last checked (cheap: one ``stat``)."""
        try:
            return self._checked.get("fingerprint") == _fingerprint(self.path)
        except OSError:
            return False

    def _recheck(self) -> list[str]:
        """Check the seal again (the file changed on disk since it was opened); the problems found."""
        try:
            before = _fingerprint(self.path)
            with h5py.File(self.path, "r") as f:
                seal, _, problems = check_seal(f, self.path)
        except OSError as error:
            return [f"it cannot be read any more ({error})"]
        except CatalogueError as error:
            return [str(error)]
        if seal != self.seal and not problems:
            problems = [_REPLACED]
        if not problems:
            self._checked["fingerprint"] = before
        return problems

    def _read(self, selection) -> np.ndarray:
        if not self._still_sealed():
            problems = self._recheck()
            if problems == [_REPLACED]:  # a sealed catalogue in its place: a build of it ended meanwhile
                raise CatalogueError(f"{self.path} was replaced by a new build since it was opened; "
                                     f"{RUNNING if build_running(self.path) else 'run again'}")
            if problems:
                raise CatalogueError(f"{self.path} changed on disk since it was opened: {'; '.join(problems)}; "
                                     f"{_advice(self.path)}")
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
        """All FRFs ``(n_case, n_freq, n_out, n_in)`` (NaN for failed cases), checked against the seal."""
        data = self._read(slice(None))
        digest = hashlib.sha256(np.ascontiguousarray(data).tobytes()).hexdigest()
        if digest != self.attrs.get("frf_sha256"):
            raise CatalogueError(f"{self.path} is corrupt: the FRFs read differ from the sealed ones; "
                                 f"{_advice(self.path)}")
        return data

    def verify(self) -> dict:
        """Read every chunk (fletcher32), recompute the content hash and the seal, check the done mask.

        Returns
        -------
        dict
            ``path``, ``cases``, ``failed``, ``frf_sha256``, ``seal``, ``schema_version``.

        Raises
        ------
        CatalogueError
            Naming every inconsistency found (what changed, where the seal can tell).
        """
        problems = []
        if not self.attrs.get("complete"):
            problems.append(f"it is not complete ({int(np.count_nonzero(self.done))}/{len(self.cases)} done)")
        try:
            with h5py.File(self.path, "r") as f:
                seal, manifest, seal_problems = check_seal(f, self.path)
                digest = manifest["/frf"]["sha256"] if "/frf" in manifest else frf_digest(f["frf"], len(self.cases))
                done = f["done"][:]
        except OSError as error:
            raise CatalogueError(f"{self.path} is corrupt: a checksum failed while reading it ({error}); "
                                 f"{_advice(self.path)}") from None
        if digest != self.attrs.get("frf_sha256"):
            problems.append("/frf content hash differs from the one recorded at build time")
        if not np.all(done):
            problems.append(f"it is marked complete but {np.count_nonzero(~done)} cases are not done")
        if seal is not None and seal != self.seal and not seal_problems:
            seal_problems = ["it was replaced by another catalogue since it was opened"]
        problems += seal_problems
        if problems:
            raise CatalogueError(f"{self.path} is corrupt: {'; '.join(problems)}; {_advice(self.path)}")
        return {"path": str(self.path), "cases": len(self.cases), "failed": int(np.count_nonzero(self.failed)),
                "frf_sha256": digest, "seal": seal, "schema_version": SCHEMA_VERSION}

    def seal_status(self) -> str:
        """``"sealed, intact"`` (checked at open and unchanged since, or checked again now) or what is wrong."""
        if self._still_sealed():
            return f"sealed, intact (seal {self.seal[:16]}…, checked when opened; file unchanged since)"
        problems = self._recheck()
        if problems:
            return f"NOT INTACT: {'; '.join(problems)}"
        return f"sealed, intact (seal {self.seal[:16]}…, checked again: the file was touched since it was opened)"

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
            self.seal_status(),
        ]
        for label, reason in zip(self.labels, self.failure):
            if reason:
                lines.append(f"  failed {label}: {reason}")
        return "\n".join(lines)
