"""Damage catalogues: Woodbury vs re-solve, failures, HDF5 store, resume after a kill, dask, CLI."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from frfdd.catalogue import (
    Baseline,
    Case,
    Catalogue,
    CatalogueError,
    CatalogueSpec,
    Change,
    TaggedModelCatalogue,
    build_catalogue,
    partial_path,
    single_cases,
)
from frfdd.cli import main
from frfdd.dynamics import ModalDamping
from frfdd.fe import Model
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import FteCatalogue
from frfdd.structures.fte_rig import AS_BUILT_DAMPING

DAMPING = ModalDamping(AS_BUILT_DAMPING, default=0.01)


def small_fte_spec(n_cases=24, n_lines=60, method="woodbury") -> CatalogueSpec:
    states = fte.damage_states()
    chosen = [states[i] for i in np.linspace(0, len(states) - 1, n_cases).astype(int)]
    return CatalogueSpec(FteCatalogue(fte.INITIAL, chosen), fte.frequency_lines(n_lines), list(fte.INPUTS),
                         list(fte.OUTPUTS), DAMPING, method=method, name="small")


def same_content(a: Path, b: Path) -> None:
    """Every dataset and attribute equal, creation time aside."""
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        attrs_a = {k: v for k, v in fa.attrs.items() if k != "created"}
        attrs_b = {k: v for k, v in fb.attrs.items() if k != "created"}
        assert attrs_a.keys() == attrs_b.keys()
        for key in attrs_a:
            assert attrs_a[key] == attrs_b[key], key
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        assert sorted(names_a) == sorted(names_b)
        for name in names_a:
            if isinstance(fa[name], h5py.Dataset):
                x, y = fa[name][()], fb[name][()]
                if np.asarray(x).dtype.kind in "fc":
                    np.testing.assert_array_equal(x, y)
                else:
                    assert np.array_equal(np.asarray(x), np.asarray(y)), name


# ------------------------------------------------------------------ exact synthesis
def test_woodbury_equals_resolve_on_sampled_truss_cases():
    model = FteCatalogue()
    baseline = Baseline(model.baseline(), fte.frequency_lines(120), fte.INPUTS, fte.OUTPUTS, DAMPING)
    labels = ["undamaged", "D1F0-50", "D4F3", "D8F2", "D5F0+D5F2", "D1F1+D1F3"]
    for case in [c for c in model.cases if c.label in labels]:
        fast = baseline.run(model, case, "woodbury")
        slow = baseline.run(model, case, "resolve")
        assert not fast.failure and not slow.failure
        assert np.abs(fast.data - slow.data).max() <= 1e-8 * np.abs(slow.data).max(), case.label


def test_damage_changes_the_frf_and_the_undamaged_case_is_the_baseline():
    model = FteCatalogue()
    baseline = Baseline(model.baseline(), fte.frequency_lines(80), fte.INPUTS, fte.OUTPUTS, DAMPING)
    undamaged = baseline.run(model, model.cases[0]).data
    np.testing.assert_array_equal(undamaged, baseline.baseline_frf())
    removed = baseline.run(model, next(c for c in model.cases if c.label == "D1F0")).data
    assert np.abs(removed - undamaged).max() > 1e-3 * np.abs(undamaged).max()


def spring_chain() -> Model:
    """Masses on springs along x, grounded at node 0; springs tagged s1..s3."""
    model = Model()
    for i in range(4):
        model.add_node(i, (float(i), 0.0, 0.0))
    model.fix(0)
    for i in range(1, 4):
        model.add_spring(i - 1, {"ux": 1000.0 * i, "uy": 500.0, "uz": 500.0, "rx": 10.0, "ry": 10.0, "rz": 10.0},
                         node2=i, name=f"s{i}", tags=("spring",))
        model.add_mass(i, 1.0, inertia=(0.01, 0.01, 0.01))
    return model


def test_tagged_model_woodbury_equals_resolve_and_mechanism_is_recorded(tmp_path):
    model = spring_chain()
    cases = [Case("undamaged", "undamaged")] + single_cases(["s2", "s3"], stiffness=0.5, mass=1.0, category="50%")
    cases += [Case("s2-removed", "100%", (Change("s2", 0.0, 1.0),))]
    catalogue = TaggedModelCatalogue(model, cases)
    freqs = np.linspace(0.5, 20.0, 50)
    baseline = Baseline(catalogue.baseline(), freqs, ["3:ux"], ["1:ux", "3:ux"], ModalDamping(0.02))
    for case in cases[:3]:
        fast, slow = baseline.run(catalogue, case), baseline.run(catalogue, case, "resolve")
        assert np.abs(fast.data - slow.data).max() <= 1e-8 * np.abs(slow.data).max()
    mechanism = baseline.run(catalogue, cases[3])
    assert mechanism.data is None and "mechanism" in mechanism.failure
    spec = CatalogueSpec(catalogue, freqs, ["3:ux"], ["1:ux", "3:ux"], ModalDamping(0.02), quantity="receptance")
    report = build_catalogue(spec, tmp_path / "chain.h5", progress=None)
    assert report.n_failed == 1
    opened = Catalogue.open(tmp_path / "chain.h5")
    assert opened.failed.tolist() == [False, False, False, True]
    assert "mechanism" in opened.failure[3]
    assert np.all(np.isnan(opened.load()[3]))
    with pytest.raises(CatalogueError, match="s2-removed.*failed"):
        opened.frf("s2-removed")
    assert "failed s2-removed: mechanism" in opened.info()


def test_unknown_scenario_target_is_refused():
    with pytest.raises(CatalogueError, match="'s9'"):
        TaggedModelCatalogue(spring_chain(), single_cases(["s9"]))
    with pytest.raises(CatalogueError, match="repeat"):
        TaggedModelCatalogue(spring_chain(), single_cases(["s1", "s1"]))


# ------------------------------------------------------------------ store
def test_file_layout_and_round_trip(tmp_path):
    spec = small_fte_spec(8, 40)
    path = tmp_path / "cat.h5"
    build_catalogue(spec, path, batch_size=3, progress=None)
    assert not partial_path(path).exists()
    with h5py.File(path, "r") as f:
        assert f["frf"].shape == (8, 40, 8, 2) and f["frf"].chunks[0] == 3 and f["frf"].fletcher32
        assert f.attrs["schema_version"] == 1 and f.attrs["complete"]
        for key in ("spec_hash", "model_hash", "damping", "created_by", "created", "frf_sha256", "quantity"):
            assert key in f.attrs
    opened = Catalogue.open(path)
    assert opened.complete and opened.verify()["cases"] == 8
    baseline = Baseline(spec.model.baseline(), spec.freqs, spec.inputs, spec.outputs, DAMPING)
    case = spec.cases[5]
    stored, fresh = opened.frf(case.label).data, baseline.run(spec.model, case).data
    # the build pins BLAS to one thread: the eigensolution then differs from this process's in the
    # last digits (measured 2e-11 relative), not more
    assert np.abs(stored - fresh).max() <= 1e-9 * np.abs(fresh).max()
    assert [c.label for c in opened.cases] == [c.label for c in spec.cases]


def test_foreign_schema_and_corrupt_files_are_refused(tmp_path):
    spec = small_fte_spec(4, 30)
    path = tmp_path / "cat.h5"
    build_catalogue(spec, path, batch_size=2, progress=None)
    # another schema version
    other = tmp_path / "other.h5"
    other.write_bytes(path.read_bytes())
    with h5py.File(other, "r+") as f:
        f.attrs["schema_version"] = 99
    with pytest.raises(CatalogueError, match="schema version 99"):
        Catalogue.open(other)
    # not HDF5 at all
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not a catalogue" * 100)
    with pytest.raises(CatalogueError, match="not a readable HDF5"):
        Catalogue.open(junk)
    # HDF5 without the layout
    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as f:
        f["x"] = 1
    with pytest.raises(CatalogueError, match="not a frfdd catalogue"):
        Catalogue.open(plain)
    # flipped bytes inside the FRF data: the checksums or the content hash catch it
    corrupt = tmp_path / "corrupt.h5"
    raw = bytearray(path.read_bytes())
    with h5py.File(path, "r") as f:
        offset = f["frf"].id.get_chunk_info(1).byte_offset
    for k in range(64):
        raw[offset + 100 + k] ^= 0xFF
    corrupt.write_bytes(bytes(raw))
    with pytest.raises(CatalogueError, match="corrupt"):
        Catalogue.open(corrupt).verify()


def test_partial_file_of_another_spec_is_refused(tmp_path):
    path = tmp_path / "cat.h5"
    spec = small_fte_spec(4, 30)
    from frfdd.catalogue import CatalogueWriter

    writer = CatalogueWriter(path, {"spec_hash": "0" * 64, "model_hash": "", "quantity": "accelerance",
                                    "method": "woodbury", "damping": "", "created_by": "", "name": ""},
                             spec.freqs, list(fte.OUTPUTS), list(fte.INPUTS), spec.cases)
    writer.close()
    with pytest.raises(CatalogueError, match="another specification"):
        build_catalogue(spec, path, progress=None)


# ------------------------------------------------------------------ resume after a kill
KILLED_BUILD = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {tests!r})
    from test_catalogue import small_fte_spec
    from frfdd.catalogue import build_catalogue

    def on_batch(done):
        print("BATCH", done, flush=True)
        # the kill lands here, after the batch is written and flushed (the third waits for it: a
        # loaded machine may take a while to deliver it)
        time.sleep(60 if done == 12 else 0.5)

    build_catalogue(small_fte_spec(), {path!r}, batch_size=4, progress=None, on_batch=on_batch)
""")


def test_a_killed_build_resumes_to_the_same_content(tmp_path):
    path = tmp_path / "killed.h5"
    script = KILLED_BUILD.format(tests=str(Path(__file__).parent), path=str(path))
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    seen = 0
    for line in child.stdout:
        if line.startswith("BATCH"):
            seen += 1
            if seen == 3:
                child.send_signal(signal.SIGKILL)
                break
    child.wait(timeout=60)
    assert child.returncode == -signal.SIGKILL
    assert partial_path(path).exists() and not path.exists()
    with h5py.File(partial_path(path), "r") as f:
        assert int(np.count_nonzero(f["done"][:])) == 12
    with pytest.raises(CatalogueError, match="unfinished build"):
        Catalogue.open(path)
    report = build_catalogue(small_fte_spec(), path, batch_size=4, progress=None)
    assert report.n_resumed == 12 and report.n_computed == 12
    reference = tmp_path / "reference.h5"
    build_catalogue(small_fte_spec(), reference, batch_size=4, progress=None)
    same_content(path, reference)


# ------------------------------------------------------------------ parallel backends
def test_loky_with_two_workers_gives_the_same_content_as_one_process(tmp_path):
    build_catalogue(small_fte_spec(16, 40), tmp_path / "serial.h5", batch_size=4, progress=None)
    build_catalogue(small_fte_spec(16, 40), tmp_path / "loky.h5", batch_size=4, n_jobs=2, progress=None)
    same_content(tmp_path / "serial.h5", tmp_path / "loky.h5")


def test_dask_local_cluster_gives_the_same_content_as_loky(tmp_path):
    pytest.importorskip("dask.distributed")
    build_catalogue(small_fte_spec(12, 40), tmp_path / "loky.h5", batch_size=4, n_jobs=2, progress=None)
    build_catalogue(small_fte_spec(12, 40), tmp_path / "dask.h5", batch_size=4, n_jobs=2, backend="dask",
                    progress=None)
    same_content(tmp_path / "loky.h5", tmp_path / "dask.h5")


# ------------------------------------------------------------------ CLI
def test_cli_build_info_verify(tmp_path, capsys):
    spec = tmp_path / "small.toml"
    spec.write_text(Path(__file__).parent.parent.joinpath("catalogues", "fte.toml").read_text()
                    .replace("n = 400", "n = 30").replace('output = "fte.h5"', 'output = "small.h5"')
                    .replace("n_jobs = 2", "n_jobs = 1"))
    assert main(["catalogue", "build", str(spec)]) == 0
    out = capsys.readouterr().out
    assert "113 cases (0 resumed, 113 computed, 0 failed)" in out and "cases/s" in out
    assert main(["catalogue", "info", str(tmp_path / "small.h5")]) == 0
    assert "1 undamaged, 32 50%, 32 100%, 48 double" in capsys.readouterr().out
    assert main(["catalogue", "verify", str(tmp_path / "small.h5")]) == 0
    assert "verified: 113 cases, 0 failed" in capsys.readouterr().out
    assert main(["catalogue", "verify", str(tmp_path / "missing.h5")]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('[catalogue]\nstructure = "bridge"\n')
    assert main(["catalogue", "build", str(bad)]) == 2
    assert "supported: 'fte'" in capsys.readouterr().err


def test_receptance_table_equals_the_modal_sum_and_the_static_flexibility():
    """Entries of the table against a direct modal sum at every line, and its 0 Hz row against K⁻¹."""
    from frfdd.catalogue.receptance import ReceptanceTable, pair_keys

    model = FteCatalogue()
    system = model.baseline()
    lines = fte.frequency_lines(30)
    baseline = Baseline(system, lines, fte.INPUTS, fte.OUTPUTS, DAMPING)
    rows = np.array([0, 5, 17, 100, 191])
    table = baseline.table_for_rows([rows])
    phi, inverse = baseline.modes.shapes, baseline._inverse
    direct = np.einsum("am,bm,fm->abf", phi[rows], phi[rows], inverse)
    got = table.complex_at_lines(rows[:, None], rows[None, :])
    assert np.abs(got - direct).max() <= 1e-13 * np.abs(direct).max()
    flexibility = np.linalg.inv(system.K.toarray())[np.ix_(rows, rows)]
    assert np.abs(table.static(rows[:, None], rows[None, :]) - flexibility).max() <= 1e-9 * np.abs(flexibility).max()
    # an entry's value depends on the table's key set only, not on where its block falls
    wider = ReceptanceTable(phi, inverse, 1 / baseline.modes.omega2, table.keys[::-1])
    np.testing.assert_array_equal(wider.lines, table.lines)
    with pytest.raises(KeyError):
        table.positions(np.array([1]), np.array([2]))
    assert pair_keys(np.array([3]), np.array([1]), 10).tolist() == [13]


def test_batched_cases_equal_one_by_one_and_do_not_depend_on_the_batch():
    """Groups of cases in one batched solve give each case's numbers bit for bit as alone with the
    same table, and within 1e-12 of a table of the case's own (other blocks, other rounding)."""
    model = FteCatalogue()
    lines = fte.frequency_lines(50)
    baseline = Baseline(model.baseline(), lines, fte.INPUTS, fte.OUTPUTS, DAMPING)
    cases = model.cases[::7]
    table, deltas = baseline.table_for_cases(model, cases, key="sample")
    assert baseline.table_for_cases(model, [], key="sample")[0] is table  # kept under its key
    together = baseline.run_many(model, cases, table=table, deltas=deltas)
    reversed_ = baseline.run_many(model, cases[::-1], table=table)[::-1]
    for k, case in enumerate(cases):
        alone = baseline.run_many(model, [case], table=table)[0]
        np.testing.assert_array_equal(together[k].data, alone.data)
        np.testing.assert_array_equal(together[k].data, reversed_[k].data)
        own = baseline.run(model, case).data
        assert np.abs(own - alone.data).max() <= 1e-12 * np.abs(alone.data).max(), case.label
    assert baseline.nbytes > table.nbytes


def test_segment_batches_stay_within_segments():
    from frfdd.catalogue.build import segment_batches

    assert segment_batches([0, 1, 2, 3, 4], 2, segment=3) == [[0, 1], [2], [3, 4]]
    assert segment_batches([1, 5, 6, 7], 8, segment=4) == [[1], [5, 6, 7]]
    assert segment_batches([], 4) == []


def test_auto_workers_time_the_first_batch_and_give_the_same_content(tmp_path):
    from frfdd.catalogue.build import plan_workers

    build_catalogue(small_fte_spec(12, 40), tmp_path / "one.h5", batch_size=4, progress=None)
    report = build_catalogue(small_fte_spec(12, 40), tmp_path / "auto.h5", batch_size=4, n_jobs="auto", progress=None)
    assert report.n_jobs == 1 and report.plan.startswith("1 worker: 8 cases")  # 12 cases, 4 timed here
    same_content(tmp_path / "one.h5", tmp_path / "auto.h5")
    assert plan_workers(10_000, 0.01, 2.0, 4)[0] == 4 and plan_workers(10, 0.01, 2.0, 4)[0] == 1
    for bad in (0, -1, 1.5, "two", True):
        with pytest.raises(CatalogueError, match="n_jobs must be an integer >= 1 or 'auto'"):
            build_catalogue(small_fte_spec(4, 10), tmp_path / "bad.h5", n_jobs=bad, progress=None)
    assert not (tmp_path / "bad.h5.partial").exists() and not (tmp_path / "bad.h5.lock").exists()
