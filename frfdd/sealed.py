"""Sealed, pickle-free NumPy ``.npz`` archives: the form of frfdd's detector and monitor files.

An archive holds named arrays, a JSON ``meta`` string, its ``format`` and ``version``, a
``manifest`` (per entry its dtype, shape and SHA-256) and a ``seal`` (the SHA-256 of a
format-specific prefix, the manifest and ``meta``).  :func:`read_sealed` checks, before anything
is built from it: that the file is an archive without pickles, its format and version, that the
seal matches the manifest and the manifest the entries (an entry that was changed, added or
removed is named), and that every floating-point entry is finite.  The seal catches accidental
or careless edits; it is not a signature (there is no key).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from frfdd.errors import FrfddError

__all__ = ["ArchiveKind", "write_sealed", "read_sealed", "entry_record", "seal_digest"]


@dataclass(frozen=True)
class ArchiveKind:
    """What one kind of sealed archive is called and how a broken one is mended.

    Attributes
    ----------
    format, version
        The ``format`` entry's text and the version this frfdd writes and reads.
    what
        The file's name in messages, e.g. ``"detector file"``.
    remedy
        What the user does about a broken file, e.g. ``"retrain it with frfdd catalogue train-detector"``.
    error
        The :class:`~frfdd.errors.FrfddError` subclass raised for this kind.
    """

    format: str
    version: int
    what: str
    remedy: str
    error: type[FrfddError]

    @property
    def seal_prefix(self) -> bytes:
        return f"frfdd {self.what.split()[0]} seal, format {self.version}\n".encode()


def entry_record(value: np.ndarray) -> dict:
    """An entry's manifest record: dtype, shape and SHA-256 of its bytes."""
    array = np.ascontiguousarray(value)
    return {"dtype": array.dtype.str, "shape": list(array.shape), "sha256": hashlib.sha256(array.tobytes()).hexdigest()}


def seal_digest(kind: ArchiveKind, manifest: dict, meta: str) -> str:
    """The seal of a manifest and a ``meta`` text: SHA-256 of the kind's prefix, the manifest (compact JSON) and ``meta``."""
    digest = hashlib.sha256(kind.seal_prefix)
    digest.update(json.dumps(manifest, sort_keys=True, separators=(",", ":")).encode())
    digest.update(meta.encode())
    return digest.hexdigest()


def write_sealed(path: str | Path, kind: ArchiveKind, arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write ``arrays`` and ``meta`` (JSON-able) to ``path`` as a sealed archive of ``kind``.

    Raises
    ------
    FrfddError
        ``kind.error``, naming the file, when it cannot be written.
    """
    path = Path(path)
    text = json.dumps(meta)
    entries = {**arrays, "meta": np.array(text), "format": np.array(kind.format), "version": np.array(kind.version)}
    manifest = {name: entry_record(value) for name, value in sorted(entries.items())}
    entries["manifest"] = np.array(json.dumps(manifest, sort_keys=True))
    entries["seal"] = np.array(seal_digest(kind, manifest, text))
    try:
        with path.open("wb") as handle:
            np.savez(handle, **entries)
    except OSError as error:
        raise kind.error(f"cannot write the {kind.what} {path}: {error.strerror or error}; choose another output "
                         f"path") from None
    return path


def _entries(path: Path, kind: ArchiveKind) -> dict[str, np.ndarray]:
    if not path.exists():
        raise kind.error(f"{path}: no such {kind.what}")
    if path.is_dir():
        raise kind.error(f"{path} is a folder, not a {kind.what}")
    try:
        with np.load(path, allow_pickle=False) as archive:
            return {k: archive[k] for k in archive.files}
    except Exception as error:  # a truncated or foreign file: zipfile, numpy and OS errors alike
        raise kind.error(f"{path}: not a {kind.what} (.npz without pickles): {type(error).__name__}: {error}") from None


def _check_seal(path: Path, kind: ArchiveKind, entries: dict[str, np.ndarray]) -> None:
    try:
        stored = json.loads(str(entries["manifest"]))
        seal = str(entries["seal"])
    except (KeyError, ValueError):
        raise kind.error(f"{path}: the {kind.what} has no seal (manifest and seal entries); {kind.remedy}") from None
    found = {name: entry_record(value) for name, value in entries.items() if name not in ("manifest", "seal")}
    changed = sorted(n for n in stored.keys() & found.keys() if stored[n] != found[n])
    missing, added = sorted(stored.keys() - found.keys()), sorted(found.keys() - stored.keys())
    problems = ([f"changed: {', '.join(changed)}"] if changed else []) + \
               ([f"missing: {', '.join(missing)}"] if missing else []) + ([f"added: {', '.join(added)}"] if added else [])
    if problems:
        raise kind.error(f"{path}: the {kind.what}'s seal does not match its contents ({'; '.join(problems)}); "
                         f"{kind.remedy}, or restore the file")
    if seal_digest(kind, stored, str(entries["meta"])) != seal:
        raise kind.error(f"{path}: the {kind.what}'s seal does not match its manifest (the seal or the manifest was "
                         f"edited); {kind.remedy}, or restore the file")


def read_sealed(path: str | Path, kind: ArchiveKind, *, refused_versions: dict[int, str] | None = None,
                may_be_infinite: tuple[str, ...] = ()) -> tuple[dict[str, np.ndarray], dict]:
    """The entries and the decoded ``meta`` of a sealed archive of ``kind`` (see the module notes).

    Parameters
    ----------
    refused_versions
        Older versions with the message that refuses each (e.g. an unsealed version 1).
    may_be_infinite
        Entries whose values may be ``inf`` (never NaN).

    Raises
    ------
    FrfddError
        ``kind.error``, naming the file and what is wrong.
    """
    path = Path(path)
    entries = _entries(path, kind)
    if str(entries.get("format", "")) != kind.format:
        raise kind.error(f"{path}: format {str(entries.get('format', 'missing'))!r}, expected {kind.format!r}")
    try:
        version = int(entries.get("version", -1))
    except (TypeError, ValueError):
        version = -1
    if version in (refused_versions or {}):
        raise kind.error(f"{path}: {refused_versions[version]}")
    if version != kind.version:
        raise kind.error(f"{path}: version {entries.get('version')}, this frfdd reads version {kind.version}")
    _check_seal(path, kind, entries)
    bad = sorted(n for n, v in entries.items() if v.dtype.kind in "fc" and (
        not np.all(np.isfinite(v)) if n not in may_be_infinite else bool(np.any(np.isnan(v)))))
    if bad:
        raise kind.error(f"{path}: non-finite values in {', '.join(bad)}; {kind.remedy}")
    try:
        meta = json.loads(str(entries["meta"]))
    except (KeyError, ValueError):
        raise kind.error(f"{path}: the {kind.what}'s meta entry is not JSON; {kind.remedy}") from None
    return entries, meta
