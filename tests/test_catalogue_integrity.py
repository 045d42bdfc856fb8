"""Catalogue integrity: the seal (every dataset and attribute), the exclusive build lock, and
workers that end with their build."""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from frfdd.catalogue import Catalogue, CatalogueError, build_catalogue, lock_path, partial_path
from test_catalogue import small_fte_spec

TESTS = str(Path(__file__).parent)


@pytest.fixture(scope="module")
def sealed(tmp_path_factory) -> Path:
    """A small complete catalogue (4 cases × 20 lines, one failed-free build)."""
    path = tmp_path_factory.mktemp("sealed") / "cat.h5"
    build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None)
    return path


def _objects(path: Path) -> tuple[list[str], list[str]]:
    """Dataset names and root attribute names of a catalogue (the seal group excluded)."""
    datasets: list[str] = []
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: datasets.append(name)
                     if isinstance(obj, h5py.Dataset) and not name.startswith("seal/") else None)
        attributes = list(f.attrs)
    return datasets, attributes


def _flip_dataset(f: h5py.File, name: str) -> None:
    """Change one stored value of a dataset (in place, through HDF5: the chunk checksums stay valid)."""
    dataset = f[name]
    index = (dataset.shape[0] - 1,) + (0,) * (dataset.ndim - 1)
    value = dataset[index]
    if h5py.check_string_dtype(dataset.dtype) is not None:
        text = value.decode() if isinstance(value, bytes) else str(value)
        dataset[index] = text + " "
    elif dataset.dtype == bool:
        dataset[index] = not value
    else:
        dataset[index] = value + 1


def _change_attribute(f: h5py.File, name: str) -> None:
    value = f.attrs[name]
    if isinstance(value, str):
        f.attrs[name] = value + " "
    elif isinstance(value, (bool, np.bool_)):
        f.attrs[name] = not value
    else:
        f.attrs[name] = value + 1


def _tampered(sealed: Path, tmp_path: Path, change) -> tuple[Catalogue, Path]:
    """A copy of ``sealed`` opened (intact), then changed on disk by ``change(h5py.File)``."""
    copy = tmp_path / "copy.h5"
    shutil.copyfile(sealed, copy)
    opened = Catalogue.open(copy)
    with h5py.File(copy, "r+") as f:
        change(f)
    return opened, copy


# ------------------------------------------------------------------ the seal
def test_a_fresh_catalogue_is_sealed_intact_and_says_so(sealed):
    opened = Catalogue.open(sealed)
    assert len(opened.seal) == 64
    report = opened.verify()
    assert report["seal"] == opened.seal and report["cases"] == 4
    assert "sealed, intact" in opened.info()
    with h5py.File(sealed, "r") as f:
        assert set(f["seal"].attrs) == {"format", "sha256", "manifest"} and len(f["seal"]) == 0
    np.testing.assert_array_equal(opened.load()[1], opened.frf(1).data)


def test_every_dataset_changed_is_caught_by_verify_and_open(sealed, tmp_path):
    datasets, _ = _objects(sealed)
    assert {"frf", "freqs", "done", "failed", "failure", "outputs", "inputs", "cases/label", "cases/category",
            "cases/spec"} <= set(datasets)
    for name in datasets:
        opened, copy = _tampered(sealed, tmp_path, lambda f: _flip_dataset(f, name))
        with pytest.raises(CatalogueError, match=f"/{name} changed: content") as caught:
            opened.verify()
        assert str(copy) in str(caught.value) and "frfdd catalogue build" in str(caught.value)
        with pytest.raises(CatalogueError, match=f"altered or damaged.*/{name} changed"):
            Catalogue.open(copy)
        with pytest.raises(CatalogueError, match="changed on disk since it was opened"):
            opened.load()
        assert "NOT INTACT" in opened.info()


def test_the_changed_frf_case_is_named(sealed, tmp_path):
    opened, copy = _tampered(sealed, tmp_path, lambda f: f["frf"].__setitem__((2, 5, 3, 1), 0.0))
    label = opened.labels[2]
    with pytest.raises(CatalogueError, match=re.escape(f"/frf changed: content (cases 2 ({label}))")):
        Catalogue.open(copy)


def test_every_attribute_changed_is_caught_by_verify_and_open(sealed, tmp_path):
    _, attributes = _objects(sealed)
    assert {"schema_version", "spec_hash", "model_hash", "quantity", "method", "damping", "created_by", "created",
            "complete", "frf_sha256", "name"} <= set(attributes)
    for name in attributes:
        opened, copy = _tampered(sealed, tmp_path, lambda f: _change_attribute(f, name))
        with pytest.raises(CatalogueError, match=f"attribute '{name}' of / changed"):
            opened.verify()
        # schema_version and complete are refused by their own checks before the seal's
        with pytest.raises(CatalogueError, match=f"attribute '{name}' of / changed|schema version|unfinished"):
            Catalogue.open(copy)


def test_same_value_other_dtype_added_and_removed_objects_are_caught(sealed, tmp_path):
    changes = {
        "dtype <i8 → <i4": lambda f: f.attrs.__setitem__("schema_version", np.int32(1)),
        "attribute 'extra' of / was added": lambda f: f.attrs.__setitem__("extra", 1),
        "attribute 'note' of /frf was added": lambda f: f["frf"].attrs.__setitem__("note", "x"),
        "/cases/extra was added": lambda f: f.create_dataset("cases/extra", data=[1, 2]),
        "attribute 'name' of / was removed": lambda f: f.attrs.__delitem__("name"),
        "/failure was removed": lambda f: f.__delitem__("failure"),
    }
    for message, change in changes.items():
        opened, copy = _tampered(sealed, tmp_path, change)
        with pytest.raises(CatalogueError, match=re.escape(message)):
            opened.verify()
        with pytest.raises(CatalogueError):
            Catalogue.open(copy)


def test_an_altered_seal_and_an_unsealed_file_are_refused(sealed, tmp_path):
    def forge(f):
        f["seal"].attrs["sha256"] = "0" * 64

    _, copy = _tampered(sealed, tmp_path, forge)
    with pytest.raises(CatalogueError, match="seal itself was altered"):
        Catalogue.open(copy)
    # what an earlier frfdd wrote: complete, frf_sha256, no seal
    _, copy = _tampered(sealed, tmp_path, lambda f: f.__delitem__("seal"))
    with pytest.raises(CatalogueError, match=rf"{copy} cannot be trusted: it has no seal.*rebuild it with "
                                             r"`frfdd catalogue build SPEC.toml -o"):
        Catalogue.open(copy)


def test_an_unfinished_file_is_refused_by_open(sealed, tmp_path):
    copy = tmp_path / "renamed.h5"
    spec = small_fte_spec(4, 20)
    calls = []

    def stop(done):
        calls.append(done)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        build_catalogue(spec, copy, batch_size=2, progress=None, on_batch=stop)
    shutil.copyfile(partial_path(copy), copy)
    with pytest.raises(CatalogueError, match=r"unfinished build \(2/4 cases done"):
        Catalogue.open(copy)
    with pytest.raises(CatalogueError, match="unfinished build"):
        Catalogue.open(partial_path(copy))


# ------------------------------------------------------------------ the build lock
HELD_BUILD = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {tests!r})
    from test_catalogue import small_fte_spec
    from frfdd.catalogue import build_catalogue

    def on_batch(done):
        print("BATCH", done, flush=True)
        time.sleep(60)  # held here until killed

    build_catalogue(small_fte_spec(4, 20), {path!r}, batch_size=2, progress=None, on_batch=on_batch)
""")

SECOND_BUILD = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from test_catalogue import small_fte_spec
    from frfdd.catalogue import CatalogueError, build_catalogue

    try:
        build_catalogue(small_fte_spec(4, 20), {path!r}, batch_size=2, progress=None)
    except CatalogueError as error:
        print(error, file=sys.stderr)
        sys.exit(3)
""")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_second_build_of_the_same_path_refuses_without_hdf5_locking(tmp_path):
    path = tmp_path / "locked.h5"
    env = {**os.environ, "HDF5_USE_FILE_LOCKING": "FALSE"}
    first = subprocess.Popen([sys.executable, "-c", HELD_BUILD.format(tests=TESTS, path=str(path))],
                             stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert first.stdout.readline().startswith("BATCH")
        before = _digest(partial_path(path))
        second = subprocess.run([sys.executable, "-c", SECOND_BUILD.format(tests=TESTS, path=str(path))],
                                capture_output=True, text=True, env=env, timeout=60)
        assert second.returncode == 3, second.stderr
        assert f"another build of {path} is running" in second.stderr
        assert str(lock_path(path)) in second.stderr
        assert _digest(partial_path(path)) == before and not path.exists()
        assert first.poll() is None
    finally:
        first.kill()
        first.wait(timeout=30)
    # the dead build's lock file may stay; it does not block the next build, which resumes
    report = build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None)
    assert report.n_resumed == 2 and Catalogue.open(path).verify()["cases"] == 4


def test_a_second_build_in_the_same_process_refuses(tmp_path):
    path = tmp_path / "same.h5"
    errors = []

    def on_batch(done):
        if not errors:
            with pytest.raises(CatalogueError, match="another build") as caught:
                build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None)
            errors.append(caught.value)

    build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None, on_batch=on_batch)
    assert errors and Catalogue.open(path).verify()["cases"] == 4


# ------------------------------------------------------------------ workers end with their parent
WORKER_BUILD = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {tests!r})
    from test_catalogue import small_fte_spec
    from frfdd.catalogue import build_catalogue

    def on_batch(done):
        print("BATCH", done, flush=True)
        time.sleep(0.3)

    build_catalogue(small_fte_spec(24, 40), {path!r}, batch_size=1, n_jobs=2, progress=None, on_batch=on_batch)
""")


def test_killing_a_build_leaves_no_live_worker(tmp_path):
    psutil = pytest.importorskip("psutil")
    child = subprocess.Popen([sys.executable, "-c", WORKER_BUILD.format(tests=TESTS, path=str(tmp_path / "w.h5"))],
                             stdout=subprocess.PIPE, text=True)
    descendants = []
    try:
        assert child.stdout.readline().startswith("BATCH")
        descendants = psutil.Process(child.pid).children(recursive=True)
        workers = [p for p in descendants if any("LokyProcess" in part for part in p.cmdline())]
        assert len(workers) == 2
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
        killed_at = time.monotonic()
        _, alive = psutil.wait_procs(descendants, timeout=5.0)
        assert time.monotonic() - killed_at <= 5.5
        assert not alive, [p.cmdline() for p in alive]
    finally:
        if child.poll() is None:
            child.kill()
        for p in descendants:
            if p.is_running():
                p.kill()
