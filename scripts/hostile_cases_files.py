"""Cases of the hostile campaign: tampered catalogues and detector files, and UFF files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from hostile_cases import CATALOGUE_ATTRIBUTES, CATALOGUE_DATASETS, DETECTOR_ENTRIES


def _flip(value):
    """One changed value of a stored array or attribute (its kind kept; a JSON text keeps parsing)."""
    if isinstance(value, (str, bytes)):
        return value + (" " if isinstance(value, str) else b" ")
    value = np.asarray(value)
    if value.dtype.kind in "SUO":
        items = [x.decode() if isinstance(x, bytes) else str(x) for x in value.ravel()]
        if value.ndim == 0 and items[0].startswith(("{", "[")):
            parsed = json.loads(items[0])
            if isinstance(parsed, dict) and parsed:
                key = sorted(parsed)[0]
                parsed[key] = {"changed": True} if isinstance(parsed[key], dict) else [parsed[key], "changed"]
            return np.array(json.dumps(parsed, sort_keys=True))
        items[-1] = items[-1] + "x"
        return np.array(items).reshape(value.shape)
    if value.dtype == bool:
        return ~value
    out = value.copy()
    out.flat[-1] = out.flat[-1] + 1
    return out


def catalogue_file_cases(Case) -> list:
    import h5py

    from frfdd.catalogue import Catalogue

    group, out = "catalogue-file", []
    verify = lambda folder: Catalogue.open(folder / "cat.h5").verify()  # noqa: E731
    out.append(Case(group, "control (verify)", "api", verify, expect="ok"))
    out.append(Case(group, "control (CLI verify)", "cli", ["catalogue", "verify", "cat.h5"], expect="ok"))

    def tamper(name, change, argv=None):
        def prepare(folder):
            with h5py.File(folder / "cat.h5", "r+") as f:
                change(f)

        out.append(Case(group, name, "api", verify, names="cat.h5", prepare=prepare))
        if argv:
            out.append(Case(group, f"{name} ({' '.join(argv[:2])})", "cli", argv, names="cat.h5", prepare=prepare))

    clis = [["catalogue", "verify", "cat.h5"], ["catalogue", "info", "cat.h5"],
            ["detect", "--catalogue", "cat.h5", "--measured", "set"],
            ["catalogue", "train-detector", "cat.h5", "-o", "d2.npz", "--per-case", "4", "--healthy", "20"]]
    for k, name in enumerate(CATALOGUE_DATASETS):
        def change(f, name=name):
            data = _flip(f[name][()])
            f[name][...] = data.astype(object) if data.dtype.kind == "U" else data
        tamper(f"dataset {name} changed", change, clis[k % 4] if k % 3 == 0 else None)
    for k, name in enumerate(CATALOGUE_ATTRIBUTES):
        def change(f, name=name):
            f.attrs[name] = _flip(f.attrs[name])
        tamper(f"attribute {name} changed", change, clis[k % 4] if k % 3 == 1 else None)
    tamper("a dataset added", lambda f: f.create_dataset("extra", data=np.zeros(3)), clis[2])
    tamper("dataset freqs removed", lambda f: f.__delitem__("freqs"), clis[0])
    tamper("the seal removed", lambda f: f.__delitem__("seal"), clis[1])
    for name, raw in (("truncated", lambda f: (f / "cat.h5").write_bytes((f / "cat.h5").read_bytes()[:5000])),
                      ("garbage", lambda f: (f / "cat.h5").write_bytes(bytes(range(256)) * 8)),
                      ("empty", lambda f: (f / "cat.h5").write_bytes(b"")),
                      ("a folder", lambda f: ((f / "cat.h5").unlink(), (f / "cat.h5").mkdir())),
                      ("missing", lambda f: (f / "cat.h5").unlink()),
                      ("a detector file", lambda f: shutil.copyfile(f / "det.npz", f / "cat.h5"))):
        out.append(Case(group, f"file {name}", "api", verify, names="cat.h5", prepare=raw))
        out.append(Case(group, f"file {name} (CLI detect)", "cli", ["detect", "--catalogue", "cat.h5", "--measured",
                                                                      "set"], names="cat.h5", prepare=raw))
    return out




def _reseal(entries: dict) -> dict:
    """``entries`` with a fresh manifest and seal (a tampered file that passes the seal: the deeper checks)."""
    from frfdd.detect.detector_file import KIND
    from frfdd.sealed import entry_record, seal_digest

    arrays = {k: v for k, v in entries.items() if k not in ("manifest", "seal")}
    manifest = {name: entry_record(value) for name, value in sorted(arrays.items())}
    arrays["manifest"] = np.array(json.dumps(manifest, sort_keys=True))
    arrays["seal"] = np.array(seal_digest(KIND, manifest, str(arrays["meta"])))
    return arrays


def detector_file_cases(Case) -> list:
    from frfdd.detect import TrainedDetector

    group, out = "detector-file", []
    load = lambda folder: TrainedDetector.load(folder / "det.npz")  # noqa: E731
    detect = ["detect", "--detector", "det.npz", "--measured", "set"]
    out.append(Case(group, "control (load)", "api", load, expect="ok"))
    out.append(Case(group, "control (CLI detect)", "cli", detect, expect="ok"))

    def edit(name, change, names="det.npz", reseal=False, cli=False, raw=None):
        def prepare(folder):
            if raw is not None:
                raw(folder)
                return
            with np.load(folder / "det.npz", allow_pickle=False) as archive:
                entries = {k: archive[k] for k in archive.files}
            change(entries)
            np.savez(folder / "det.npz", **(_reseal(entries) if reseal else entries))

        out.append(Case(group, name, "api", load, names=names, prepare=prepare))
        if cli:
            out.append(Case(group, name + " (CLI detect)", "cli", detect, names="det.npz", prepare=prepare))

    for k, name in enumerate(DETECTOR_ENTRIES):
        edit(f"entry {name} changed", lambda e, name=name: e.__setitem__(name, _flip(e[name])),
             names=None if name in ("format", "version", "manifest", "seal") else name, cli=k % 4 == 0)
    resealed = [n for n in DETECTOR_ENTRIES if (n.endswith("_") or n == "freqs") and not n.endswith("classes_")]
    for k, name in enumerate(resealed):  # (classes relabelled and resealed is a self-consistent detector)
        def nan(e, name=name):
            if e[name].dtype.kind == "f":
                e[name] = e[name].copy()
                e[name].flat[0] = np.nan
            else:
                e[name] = e[name][::-1].copy()
        edit(f"entry {name} NaN (or reversed), resealed", nan, names=name, reseal=True, cli=k % 3 == 0)
    edit("a centroid too few, resealed", lambda e: e.update({"classifier.centroids_": e["classifier.centroids_"][:-1]}),
         names="centroids_", reseal=True, cli=True)
    edit("a component too few, resealed", lambda e: e.update({"classifier.components_": e["classifier.components_"][:-1]}),
         names="components_", reseal=True)
    edit("a line too few, resealed", lambda e: e.update(freqs=e["freqs"][:-1]), names="freqs", reseal=True)

    def meta(change):
        def apply(e):
            m = json.loads(str(e["meta"]))
            change(m)
            e["meta"] = np.array(json.dumps(m))
        return apply

    edit("meta not JSON, resealed", lambda e: e.update(meta=np.array("{not json")), names="meta", reseal=True, cli=True)
    edit("meta without pairs, resealed", meta(lambda m: m.pop("pairs")), names="pairs", reseal=True)
    edit("meta pairs on an unknown DOF, resealed", meta(lambda m: m["pairs"].__setitem__(0, ["99:uy", "6:uy"])),
         names="99:uy", reseal=True)
    edit("meta quantity bogus, resealed", meta(lambda m: m.__setitem__("quantity", "speed")), names="quantity",
         reseal=True)
    edit("meta category of an unknown class, resealed", meta(lambda m: m["categories"].__setitem__("E99@0", "100%")),
         names="E99", reseal=True)
    edit("meta temperature a string, resealed", meta(lambda m: m.__setitem__("temperature", "hot")),
         names="temperature", reseal=True)
    edit("an entry added", lambda e: e.__setitem__("extra", np.zeros(2)), names="extra", cli=True)
    edit("an entry removed", lambda e: e.pop("classifier.mean_"), names="classifier.mean_")
    edit("version 1", lambda e: e.update(version=np.array(1)), names="version 1")
    edit("version 3", lambda e: e.update(version=np.array(3)), names="version")
    edit("format bogus", lambda e: e.update(format=np.array("npz")), names="format")
    for name, raw in (("truncated", lambda f: (f / "det.npz").write_bytes((f / "det.npz").read_bytes()[:2000])),
                      ("garbage", lambda f: (f / "det.npz").write_bytes(bytes(range(256)) * 8)),
                      ("empty", lambda f: (f / "det.npz").write_bytes(b"")),
                      ("a folder", lambda f: ((f / "det.npz").unlink(), (f / "det.npz").mkdir())),
                      ("missing", lambda f: (f / "det.npz").unlink()),
                      ("a catalogue file", lambda f: shutil.copyfile(f / "cat.h5", f / "det.npz")),
                      ("a matrices file", lambda f: shutil.copyfile(f / "beam.npz", f / "det.npz"))):
        edit(f"file {name}", None, raw=raw, cli=True)
    return out


def _uff_records(folder: Path, name: str, change) -> None:
    """``set/set.uff`` rewritten with the FRF changed by ``change(frf) -> frf`` (binary)."""
    from frfdd.catalogue import Catalogue
    from frfdd.io import write_uff

    frf = change(Catalogue.open(folder / "cat.h5").frf(2))
    write_uff(frf, folder / "set" / name, binary=True, overwrite=True)


def uff_cases(Case) -> list:
    from frfdd.dynamics.response import FRF

    group, out = "uff", []
    detect = ["detect", "--catalogue", "cat.h5", "--measured", "set"]

    def add(name, prepare, expect="refuse", names="set", argv=detect, quick=False):
        out.append(Case(group, name, "cli", argv, expect=expect, names=names, prepare=prepare, quick=quick))

    def cut(text_or_binary, fraction):
        def prepare(folder):
            source = folder / ("set_ascii" if text_or_binary == "ascii" else "set") / "set.uff"
            data = source.read_bytes()
            (folder / "set" / "set.uff").write_bytes(data[: int(len(data) * fraction)])
        return prepare

    add("control (binary)", None, "ok")
    add("control (ASCII)", None, "ok", argv=["detect", "--catalogue", "cat.h5", "--measured", "set_ascii"])
    add("records with reference node 999 besides", lambda f: _uff_records(f, "extra.uff", lambda x: FRF(
        x.freqs, x.data, x.outputs, ["999:uy"], x.quantity)), "warn", quick=True)
    add("every record with reference node 999", lambda f: _uff_records(f, "set.uff", lambda x: FRF(
        x.freqs, x.data, x.outputs, ["999:uy"], x.quantity)))
    add("every record with response nodes 99, 98", lambda f: _uff_records(f, "set.uff", lambda x: FRF(
        x.freqs, x.data, ["99:uy", "98:uy"], x.inputs, x.quantity)))
    add("ASCII cut at 60 %", cut("ascii", 0.6), names="set.uff", quick=True)
    add("ASCII cut at 97 %", cut("ascii", 0.97), names="set.uff")
    add("binary cut at 40 %", cut("binary", 0.4), names="set.uff")
    add("binary cut at 99 %", cut("binary", 0.99), names="set.uff")
    add("text after the last dataset", lambda f: (f / "set" / "set.uff").write_bytes(
        (f / "set" / "set.uff").read_bytes() + b"58\n  1.0 2.0\n"), names="set.uff")
    add("garbage bytes", lambda f: (f / "set" / "set.uff").write_bytes(bytes(range(256)) * 16), names="set.uff")
    add("an empty file", lambda f: (f / "set" / "set.uff").write_bytes(b""), names="set.uff")
    def nan(folder):  # (the writer refuses NaN: it is typed into the ASCII file's first data line)
        path = folder / "set_ascii" / "set.uff"
        lines = path.read_text().splitlines(keepends=True)
        first = [k for k, x in enumerate(lines) if x.strip() == "58"][0] + 12
        tokens = lines[first].split()
        lines[first] = "  ".join([tokens[0], "NaN", *tokens[2:]]) + "\n"
        path.write_text("".join(lines))

    add("NaN in the data", nan, names="set.uff", argv=["detect", "--catalogue", "cat.h5", "--measured", "set_ascii"])
    add("the same FRFs twice", lambda f: shutil.copyfile(f / "set" / "set.uff", f / "set" / "again.uff"), "notice")

    def times(folder, keep_frfs):
        from frfdd.io import TimeHistories, write_uff_time

        t = np.arange(64) / 64.0
        hist = TimeHistories(np.sin(9 * t)[:, None], np.cos(9 * t)[:, None], 64.0, inputs=["6:uy"], outputs=["3:uy"])
        write_uff_time(hist, folder / "set" / "time.uff", binary=True)
        if not keep_frfs:
            (folder / "set" / "set.uff").unlink()

    add("time records (function type 1) only", lambda f: times(f, False))
    add("time records beside the FRFs", lambda f: times(f, True), "warn")
    add("a folder without UFF files", lambda f: ((f / "set" / "set.uff").unlink(), (f / "set" / "a.txt").write_text(
        "x")))
    add("records at the end of a file cut at a record boundary (a control)", cut("binary", 0.5), "ok")
    add("a missing folder", None, argv=["detect", "--catalogue", "cat.h5", "--measured", "nope"], names="nope")
    add("other lines (no --resample)", None, argv=["detect", "--catalogue", "cat.h5", "--measured", "other_set"],
        names="other_set")
    return out
