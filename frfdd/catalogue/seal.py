"""The seal of a catalogue file: a digest over every object and attribute, checked by readers.

For every object outside ``/seal`` (groups, datasets, links, and the attributes of each) the
manifest records its kind, dtype, shape and the SHA-256 of its bytes (``/frf`` also per block of
cases, so a change can be located); the seal is the SHA-256 of that manifest in canonical JSON.
It catches accidental or careless edits; it is not a signature (no key).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np

from frfdd.errors import CatalogueError

__all__ = ["SEAL_GROUP", "seal_manifest", "seal_file", "check_seal"]


def _rebuild_hint(path: Path) -> str:
    return f"rebuild it with `frfdd catalogue build SPEC.toml -o {path}`"


def _text(values) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in values]


SEAL_GROUP = "seal"
_SEAL_FORMAT = 1
_SEAL_PREFIX = b"frfdd catalogue seal, format 1\n"
_MAX_BLOCKS = 256  # datasets of two or more dimensions get at most this many digests along their first axis


def _dtype_label(dtype: np.dtype) -> str:
    """A stable text description of an HDF5 element type (string encoding and length included)."""
    string = h5py.check_string_dtype(dtype)
    if string is not None:
        return f"string[{string.encoding}, {'variable' if string.length is None else string.length}]"
    vlen = h5py.check_vlen_dtype(dtype)
    if vlen is not None:
        return f"vlen[{_dtype_label(vlen)}]"
    dtype = np.dtype(dtype)
    return dtype.str if dtype.fields is None else str(dtype.descr)


def _element_bytes(item: object) -> bytes:
    if isinstance(item, str):
        return item.encode("utf-8")
    if isinstance(item, bytes):
        return item
    return np.ascontiguousarray(item).tobytes()


def _hash_into(digests: list, data: object) -> None:
    """Feed ``data`` (array, scalar, str or bytes) into every digest of ``digests``.

    Numbers go in as their raw bytes (C order, the stored byte order); strings and other
    variable-length items as an 8-byte length followed by their bytes, so that no two
    sequences of items give the same stream.
    """
    if isinstance(data, (str, bytes)):
        chunks = [_element_bytes(data)]
    else:
        array = np.asarray(data)
        if array.dtype.kind == "O":
            chunks = []
            for item in array.ravel():
                raw = _element_bytes(item)
                chunks += [len(raw).to_bytes(8, "little"), raw]
        else:
            chunks = [np.ascontiguousarray(array).tobytes()]
    for digest in digests:
        for chunk in chunks:
            digest.update(chunk)


def _shape(shape: tuple | None) -> list | None:
    return None if shape is None else [int(n) for n in shape]


def _dataset_record(dataset: h5py.Dataset) -> dict:
    """Kind, dtype, shape and SHA-256 of a dataset's bytes; datasets of ndim >= 2 are read in blocks
    along axis 0 and also record one digest per block (so a change can be placed)."""
    record = {"kind": "dataset", "dtype": _dtype_label(dataset.dtype), "shape": _shape(dataset.shape)}
    whole = hashlib.sha256()
    if dataset.shape is None:  # null dataspace
        pass
    elif dataset.ndim >= 2:
        n = dataset.shape[0]
        block = max(1, -(-n // _MAX_BLOCKS))
        blocks = []
        for start in range(0, n, block):
            part = hashlib.sha256()
            _hash_into([whole, part], dataset[start:start + block])
            blocks.append(part.hexdigest())
        record["block"], record["blocks"] = block, blocks
    else:
        _hash_into([whole], dataset[()])
    record["sha256"] = whole.hexdigest()
    return record


def _attribute_record(attrs: h5py.AttributeManager, name: str) -> dict:
    """Kind, dtype, shape and SHA-256 of one attribute's value."""
    attr = attrs.get_id(name)
    value = attrs[name]
    digest = hashlib.sha256()
    if not isinstance(value, h5py.Empty):
        _hash_into([digest], value)
    return {"kind": "attribute", "dtype": _dtype_label(attr.dtype), "shape": _shape(attr.shape),
            "sha256": digest.hexdigest()}


def _outside_seal(name: str) -> bool:
    return name != SEAL_GROUP and not name.startswith(SEAL_GROUP + "/")


def seal_manifest(f: h5py.File, path: str | Path, known: dict[str, dict] | None = None) -> dict[str, dict]:
    """The record of every object and attribute outside ``/seal``, keyed ``/name`` and ``/name@attr``.

    ``known`` holds records of datasets already read and hashed in this session (by
    :func:`dataset_record`, e.g. ``/frf`` while finishing a build); they are not read again.

    Raises
    ------
    CatalogueError
        When a dataset cannot be read (e.g. a fletcher32 checksum fails).
    """
    records: dict[str, dict] = {}

    def add_attributes(key: str, obj: h5py.HLObject) -> None:
        for attr in obj.attrs:
            records[f"{key}@{attr}"] = _attribute_record(obj.attrs, attr)

    def add(name: str) -> None:
        if not _outside_seal(name):
            return
        key = "/" + name
        link = f.get(name, getlink=True)
        if isinstance(link, h5py.SoftLink):
            records[key] = {"kind": "soft link", "target": link.path}
            return
        if isinstance(link, h5py.ExternalLink):
            records[key] = {"kind": "external link", "file": link.filename, "target": link.path}
            return
        obj = f[name]
        try:
            if known is not None and key in known and isinstance(obj, h5py.Dataset):
                records[key] = known[key]
            else:
                records[key] = _dataset_record(obj) if isinstance(obj, h5py.Dataset) else {"kind": "group"}
        except OSError as error:
            raise CatalogueError(f"{path} is corrupt: a checksum failed while reading {key} ({error}); "
                                 f"{_rebuild_hint(Path(path))}") from None
        add_attributes(key, obj)

    records["/"] = {"kind": "group"}
    add_attributes("/", f)
    names: list[str] = []
    if hasattr(f, "visit_links"):  # h5py >= 3.11: soft and external links too, without following them
        f.visit_links(names.append)
    else:
        f.visit(names.append)
    for name in names:  # outside the visit: HDF5 callbacks must not raise
        add(name)
    return records


def _seal_of(records: dict[str, dict]) -> str:
    """SHA-256 of a manifest in canonical JSON (sorted keys, fixed separators)."""
    text = json.dumps(records, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(_SEAL_PREFIX + text.encode("ascii")).hexdigest()


def dataset_record(dataset: h5py.Dataset, path: str | Path) -> dict:
    """The seal's record of one dataset (kind, dtype, shape, SHA-256 of its bytes in C order and of
    its blocks along axis 0), read from the file.

    Raises
    ------
    CatalogueError
        When the dataset cannot be read (e.g. a fletcher32 checksum fails).
    """
    try:
        return _dataset_record(dataset)
    except OSError as error:
        raise CatalogueError(f"{path} is corrupt: a checksum failed while reading {dataset.name} ({error}); "
                             f"{_rebuild_hint(Path(path))}") from None


def seal_file(f: h5py.File, path: str | Path, known: dict[str, dict] | None = None) -> str:
    """Write (or rewrite) ``/seal`` of an open, writable file; returns the seal (``known``: see
    :func:`seal_manifest`)."""
    if SEAL_GROUP in f:
        del f[SEAL_GROUP]
    f.flush()
    records = seal_manifest(f, path, known)
    seal = _seal_of(records)
    group = f.create_group(SEAL_GROUP)
    group.attrs["format"] = _SEAL_FORMAT
    group.attrs["sha256"] = seal
    group.attrs["manifest"] = json.dumps(records, sort_keys=True, separators=(",", ":"))
    return seal


def _describe(key: str) -> str:
    owner, at, attr = key.rpartition("@") if "@" in key else (key, "", "")
    return f"attribute {attr!r} of {owner}" if at else key


def _changed_blocks(old: dict, new: dict, labels: list[str] | None) -> str:
    if ("block" not in new or old.get("block") != new["block"] or not isinstance(old.get("blocks"), list)
            or len(old["blocks"]) != len(new["blocks"])):
        return ""
    block = int(new["block"])
    changed = [k for k, (a, b) in enumerate(zip(old["blocks"], new["blocks"])) if a != b]
    if not changed:
        return ""
    rows = [row for k in changed for row in range(k * block, min((k + 1) * block, new["shape"][0]))]
    if labels is not None and len(labels) == new["shape"][0]:
        noun, named = "cases", [f"{row} ({labels[row]})" for row in rows[:8]]
    else:
        noun, named = "rows", [str(row) for row in rows[:8]]
    more = f" and {len(rows) - 8} more" if len(rows) > 8 else ""
    return f" ({noun} {', '.join(named)}{more})"


def _differences(stored: dict[str, dict], found: dict[str, dict], labels: list[str] | None) -> list[str]:
    problems = []
    for key in sorted(stored.keys() | found.keys()):
        old, new = stored.get(key), found.get(key)
        if old == new:
            continue
        what = _describe(key)
        if new is None:
            problems.append(f"{what} was removed")
        elif old is None:
            problems.append(f"{what} was added")
        elif old.get("kind") != new.get("kind"):
            problems.append(f"{what} changed from a {old.get('kind')} to a {new.get('kind')}")
        else:
            parts = [f"{name} {old.get(name)} → {new.get(name)}" for name in ("dtype", "shape", "target", "file")
                     if old.get(name) != new.get(name)]
            if old.get("sha256") != new.get("sha256"):
                parts.append("content" + _changed_blocks(old, new, labels if key == "/frf" else None))
            problems.append(f"{what} changed: {', '.join(parts) or 'record'}")
    return problems


def check_seal(f: h5py.File, path: str | Path) -> tuple[str | None, dict[str, dict], list[str]]:
    """Recompute the seal of an open file and compare it with the stored one.

    Returns
    -------
    seal, manifest, problems
        The recomputed seal and manifest, and what differs (empty when the file is intact).
        ``seal`` is ``None`` (and ``problems`` says why) when the file has no usable seal.

    Raises
    ------
    CatalogueError
        When a dataset cannot be read at all (checksum failure).
    """
    group = f.get(SEAL_GROUP)
    if not isinstance(group, h5py.Group) or "sha256" not in group.attrs or "manifest" not in group.attrs:
        return None, {}, ["it has no seal (written by an earlier frfdd, or not finished)"]
    try:
        stored_seal = str(group.attrs["sha256"])
        stored = json.loads(group.attrs["manifest"])
    except (ValueError, TypeError) as error:  # json's own errors
        return None, {}, [f"its seal is unreadable ({error})"]
    if not isinstance(stored, dict):
        return None, {}, ["its seal is unreadable (manifest is not a mapping)"]
    if int(group.attrs.get("format", -1)) != _SEAL_FORMAT:
        return None, {}, [f"its seal has format {group.attrs.get('format')}; this frfdd reads format {_SEAL_FORMAT}"]
    found = seal_manifest(f, path)
    seal = _seal_of(found)
    problems = []
    if len(group) or set(group.attrs) != {"format", "sha256", "manifest"}:
        problems.append(f"/{SEAL_GROUP} holds objects or attributes that a seal does not have")
    if seal == stored_seal and _seal_of(stored) == stored_seal:
        return seal, found, problems
    labels = None
    if found.get("/cases/label") == stored.get("/cases/label") and "cases/label" in f:
        labels = _text(f["cases/label"][:])
    problems += _differences(stored, found, labels)
    if _seal_of(stored) != stored_seal:
        problems.append("the seal does not match its own manifest (the seal itself was altered)")
    elif not problems:
        problems.append("the content does not match the seal")
    return seal, found, problems
