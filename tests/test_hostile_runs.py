"""Nothing wrong gets through, part 2 (issue 33): Ctrl-C, misleading messages, huge counts.

* **Interrupts**: SIGINT at random moments of a parallel build run as ``python -m frfdd catalogue
  build`` ends within 5 s with one line and exit 130, its workers gone, and the partial file
  resumes bit-identically; a SIGINT whose ``KeyboardInterrupt`` lands in a finalizer (Python
  drops it there) still stops the build.
* **Messages**: an unwritable output folder, a model refused before any file is written, a bad
  ``n_jobs``, a detect run during a build of its file, an unreachable dask scheduler, a CSV in a
  missing folder.
* **Resource estimates**: test sets, realisations, lines, training variants and seeds multiplied
  out and refused before anything is allocated (:mod:`frfdd.resources`).
"""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import time
import weakref
from pathlib import Path

import h5py
import numpy as np
import pytest

from frfdd.catalogue import Catalogue, CatalogueError, build_catalogue, load_spec, partial_path
from frfdd.catalogue.store import RUNNING, build_running
from frfdd.cli import main
from frfdd.errors import FrfddError, ModelError, OptionError
from frfdd.interrupts import BuildInterrupted, interrupted, interrupted_message, raise_if_interrupted, sigint_guard
from frfdd.resources import format_bytes, format_count, memory_limit, require_memory
from test_catalogue import same_content, small_fte_spec

ROOT = Path(__file__).parent.parent
FTE_TOML = ROOT / "catalogues" / "fte.toml"
MESSAGE = "frfdd: interrupted; the partial catalogue at {partial} resumes with the same command"


def fte_spec(folder: Path, *, n_lines: int = 40, batch_size: int = 2, n_jobs: int = 2, name: str = "cat") -> Path:
    """``catalogues/fte.toml`` (the truss's 113 cases) on fewer lines, small batches, ``n_jobs`` workers."""
    text = FTE_TOML.read_text()
    for old, new in (("n = 400", f"n = {n_lines}"), ("batch_size = 8", f"batch_size = {batch_size}"),
                     ("n_jobs = 2", f"n_jobs = {n_jobs}"), ('output = "fte.h5"', f'output = "{name}.h5"')):
        assert old in text
        text = text.replace(old, new)
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


# ------------------------------------------------------------------ interrupts
def _descendants(pid: int) -> list[int]:
    """PIDs of every descendant of ``pid`` (Linux /proc)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            children.setdefault(int(fields[1]), []).append(int(entry.name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start_build(spec: Path, output: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "frfdd", "catalogue", "build", str(spec), "-o", str(output)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, cwd=ROOT,
                            bufsize=0)


def _interrupt(child: subprocess.Popen, delay: float, *, group: bool) -> tuple[bytes, list[int], float]:
    """SIGINT ``delay`` s after the build began to store cases (its progress bar's first byte)."""
    first = child.stderr.read(1)  # (unbuffered: communicate() reads the rest)
    time.sleep(delay)
    workers = _descendants(child.pid)
    if group:  # as Ctrl-C in a terminal: the whole process group, workers too
        os.killpg(child.pid, signal.SIGINT)
    else:
        os.kill(child.pid, signal.SIGINT)
    return first, workers, time.monotonic()


def _interrupt_all(children: list[subprocess.Popen], delays: list[float], groups: list[bool]) -> list[tuple]:
    """:func:`_interrupt` of every child at once, each at its own moment (one thread each)."""
    import threading

    sent: list = [None] * len(children)

    def one(k: int) -> None:
        sent[k] = _interrupt(children[k], delays[k], group=groups[k])

    threads = [threading.Thread(target=one, args=(k,)) for k in range(len(children))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert all(s is not None for s in sent), "a build never began to store cases"
    return sent


def _check_interrupted(child: subprocess.Popen, output: Path, first: bytes, workers: list[int], sent: float) -> None:
    """One line, exit 130 within 5 s of the SIGINT, no worker left, a partial file that opens."""
    try:
        _, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    took = time.monotonic() - sent
    text = (first + err).decode()
    lines = [part for part in text.replace("\r", "\n").splitlines() if part.strip() and not part.startswith("[")]
    partial = partial_path(output)
    assert child.returncode == 130 and lines == [MESSAGE.format(partial=partial)], (child.returncode, text[-2000:])
    assert "Traceback" not in text and "Exception ignored" not in text
    assert took <= 5.0, took
    assert not output.exists() and partial.exists()
    with h5py.File(partial, "r") as f:
        assert not f.attrs["complete"] and 0 < np.count_nonzero(f["done"][:]) < 113
    deadline = time.monotonic() + 5.0
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in workers if _alive(pid)], "workers outlived their build"


def _reference(spec: Path, folder: Path) -> Path:
    reference = folder / "reference.h5"
    loaded, _, options = load_spec(spec)
    build_catalogue(loaded, reference, batch_size=options["batch_size"], progress=None)
    return reference


def _resumes_bit_identically(spec: Path, output: Path, reference: Path, *options: str) -> None:
    assert main(["catalogue", "build", str(spec), "-o", str(output), *options]) == 0  # the same command resumes
    same_content(output, reference)
    assert Catalogue.open(output).verify()["frf_sha256"] == Catalogue.open(reference).verify()["frf_sha256"]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_sigint_at_random_moments_of_parallel_builds_ends_in_one_line_and_resumes_bit_identically(tmp_path):
    """Three builds at once (two workers each), each sent SIGINT at its own random moment, the last one as
    Ctrl-C in a terminal sends it (to the process group, workers too)."""
    rng, spec = random.Random(33), fte_spec(tmp_path)
    outputs = [tmp_path / f"interrupted{k}.h5" for k in range(3)]
    children = [_start_build(spec, output) for output in outputs]
    sent = _interrupt_all(children, [rng.uniform(0.0, 0.3) for _ in children], [False, False, True])
    for child, output, signalled in zip(children, outputs, sent):
        _check_interrupted(child, output, *signalled)
    reference = _reference(spec, tmp_path)
    for output in outputs:  # (in this process, on one worker: the slow test resumes with the very same command)
        _resumes_bit_identically(spec, output, reference, "--n-jobs", "1")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_twenty_four_sigints_at_random_moments_all_end_in_one_line_and_resume_bit_identically(tmp_path):
    """Six files, each interrupted four times in a row (every run resumes the last one's partial file), half of
    the SIGINTs to the process group; then the same command to the end."""
    rng, spec = random.Random(2033), fte_spec(tmp_path)
    reference = _reference(spec, tmp_path)
    sent = 0
    for k in range(6):
        output = tmp_path / f"interrupted{k}.h5"
        for _ in range(4):
            child = _start_build(spec, output)
            _check_interrupted(child, output, *_interrupt(child, rng.uniform(0.0, 0.3), group=bool(sent % 2)))
            sent += 1
        _resumes_bit_identically(spec, output, reference)
    assert sent >= 20


def _lost_sigint() -> None:
    """A SIGINT whose KeyboardInterrupt is raised inside a weakref callback, where Python drops it."""
    class Thing:
        pass

    thing = Thing()
    ref = weakref.ref(thing, lambda _: signal.raise_signal(signal.SIGINT))
    del thing  # the callback runs now: the handler raises in it, and Python ignores the exception
    assert ref() is None


def test_a_sigint_lost_in_a_finalizer_is_raised_at_the_next_safe_point(capsys):
    with sigint_guard():
        _lost_sigint()
        assert interrupted()
        with pytest.raises(KeyboardInterrupt):
            raise_if_interrupted()
    with pytest.raises(KeyboardInterrupt):  # and the guard raises it when its block ends unchecked
        with sigint_guard():
            _lost_sigint()
    assert "Exception ignored" not in capsys.readouterr().err
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_build_stops_after_the_batch_in_which_a_sigint_was_lost_and_resumes_bit_identically(tmp_path):
    spec = small_fte_spec(6, 20)
    reference, path = tmp_path / "reference.h5", tmp_path / "cat.h5"
    build_catalogue(spec, reference, batch_size=2, progress=None)
    seen = []

    def lose_one(done: int) -> None:
        seen.append(done)
        if done == 2:
            _lost_sigint()

    with pytest.raises(BuildInterrupted) as stopped:
        build_catalogue(small_fte_spec(6, 20), path, batch_size=2, progress=None, on_batch=lose_one)
    assert seen == [2] and stopped.value.partial == partial_path(path)
    with h5py.File(partial_path(path), "r") as f:
        assert np.count_nonzero(f["done"][:]) == 2
    report = build_catalogue(small_fte_spec(6, 20), path, batch_size=2, progress=None)
    assert report.n_resumed == 2 and report.n_computed == 4
    same_content(path, reference)


def test_ctrl_c_outside_a_build_is_one_line_and_130(tmp_path, capsys, monkeypatch):
    import frfdd.cli

    def interrupted_run(args, parser):
        raise KeyboardInterrupt

    monkeypatch.setattr(frfdd.cli, "_run", interrupted_run)
    assert main(["info"]) == 130
    assert capsys.readouterr().err == "frfdd: interrupted\n"


# ------------------------------------------------------------------ messages
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
def test_an_unwritable_output_folder_is_named_not_taken_for_a_running_build(tmp_path, capsys):
    spec = fte_spec(tmp_path, n_lines=10, n_jobs=1)
    assert main(["catalogue", "build", str(spec), "-o", "/proc/x.h5"]) == 2
    err = capsys.readouterr().err
    assert "the folder /proc is not writable" in err and "another build" not in err and err.count("\n") == 1


def _beam_spec(folder: Path, negative_mass: bool) -> Path:
    from frfdd.io import save_matrices
    from frfdd.io.matrices import matrix_model_from_fe
    from test_matrix_catalogue import SPEC, tagged_beam

    save_matrices(matrix_model_from_fe(tagged_beam()), folder / "beam.npz")
    if negative_mass:
        with np.load(folder / "beam.npz", allow_pickle=False) as stored:
            data = dict(stored)
        data["M"] = data["M"].copy()
        data["M"][3, 3] = -10 * abs(data["M"][3, 3])
        np.savez(folder / "beam.npz", **data)
    (folder / "beam.toml").write_text(SPEC)
    return folder / "beam.toml"


def test_a_model_file_with_a_negative_mass_leaves_no_file_and_the_corrected_build_runs(tmp_path, capsys):
    spec = _beam_spec(tmp_path, negative_mass=True)
    assert main(["catalogue", "build", str(spec)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mass" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["beam.npz", "beam.toml"]  # no .partial, no .lock
    _beam_spec(tmp_path, negative_mass=False)
    assert main(["catalogue", "build", str(spec)]) == 0
    assert Catalogue.open(tmp_path / "beam.h5").verify()["cases"] == 11


class _MasslessDof:
    """A catalogue model whose baseline has a DOF without mass (what only the build's own check finds)."""

    def __init__(self, inner) -> None:
        self.inner, self.cases = inner, inner.cases

    def baseline(self):
        system = self.inner.baseline()
        M = system.M.toarray()
        M[0, :] = M[:, 0] = 0.0
        return system.with_matrices(M=M)

    def fingerprint(self) -> dict:
        return {**self.inner.fingerprint(), "massless": "dof 0"}

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.mark.parametrize("n_jobs", [1, 2, "auto"])
def test_a_model_the_build_refuses_leaves_no_file_behind(tmp_path, n_jobs):
    spec = small_fte_spec(4, 20)
    spec.model = _MasslessDof(spec.model)
    with pytest.raises(FrfddError, match="M is not positive definite"):
        build_catalogue(spec, tmp_path / "cat.h5", n_jobs=n_jobs, progress=None)
    assert list(tmp_path.iterdir()) == []  # no .partial, no .lock: a corrected model starts afresh


def test_a_build_that_fails_or_stops_before_its_first_batch_removes_its_partial(tmp_path, monkeypatch):
    import frfdd.catalogue.build as build

    def broken(spec, indices):
        raise CatalogueError("broken batch")

    path = tmp_path / "cat.h5"
    with monkeypatch.context() as patch:
        patch.setattr(build, "run_batch", broken)
        with pytest.raises(CatalogueError, match="broken batch"):
            build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None)
    assert not partial_path(path).exists() and not path.exists()
    # nor does one interrupted before its first batch: nothing to resume, nothing to block a corrected spec

    def stopped(spec, indices):
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(build, "run_batch", stopped)
        with pytest.raises(BuildInterrupted) as caught:
            build_catalogue(small_fte_spec(4, 30), path, batch_size=2, progress=None)
    assert not partial_path(path).exists() and interrupted_message(caught.value) == "interrupted"
    assert build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None).n_computed == 4


def test_negative_n_jobs_says_what_is_valid(tmp_path, capsys):
    spec = fte_spec(tmp_path, n_lines=10)
    spec.write_text(spec.read_text().replace("n_jobs = 2", "n_jobs = -5"))
    assert main(["catalogue", "build", str(spec)]) == 2
    err = capsys.readouterr().err
    assert 'n_jobs = -5: must be an integer >= 1 or "auto"' in err and "not an integer" not in err


def test_a_reader_during_a_build_of_its_file_is_told_to_run_again_when_it_ends(tmp_path, capsys):
    path = tmp_path / "cat.h5"
    said: list[str] = []

    def read_meanwhile(done: int) -> None:
        if said:
            return
        for target in (path, partial_path(path)):
            assert main(["detect", "--catalogue", str(target), "--measured", str(tmp_path / "set")]) == 2
            said.append(capsys.readouterr().err)
        with pytest.raises(CatalogueError, match=RUNNING):
            Catalogue.open(partial_path(path))

    build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None, on_batch=read_meanwhile)
    assert len(said) == 2 and all(RUNNING in text and "rebuild it" not in text for text in said), said
    assert not build_running(path)  # (the build has ended)


def test_an_unfinished_file_without_a_running_build_keeps_its_advice(tmp_path):
    path = tmp_path / "cat.h5"

    def stop(done: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(BuildInterrupted):
        build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None, on_batch=stop)
    with pytest.raises(CatalogueError, match=r"unfinished build \(2/4 cases done.*rebuild it") as caught:
        Catalogue.open(partial_path(path))
    assert RUNNING not in str(caught.value)


def test_a_catalogue_replaced_by_a_new_build_while_open_says_run_again(tmp_path):
    path = tmp_path / "cat.h5"
    build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None)
    opened = Catalogue.open(path)
    build_catalogue(small_fte_spec(4, 21), path, batch_size=2, progress=None)  # a new build in its place
    with pytest.raises(CatalogueError, match="was replaced by a new build since it was opened; run again") as caught:
        opened.frf(0)
    assert "rebuild" not in str(caught.value)


def test_an_unreachable_dask_scheduler_fails_fast_in_one_line(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    spec = fte_spec(tmp_path, n_lines=10, n_jobs=1)
    started = time.monotonic()
    assert main(["catalogue", "build", str(spec), "--backend", "dask", "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    assert time.monotonic() - started < 5.0
    err = capsys.readouterr().err
    assert err.startswith(f"frfdd: the dask scheduler 'tcp://127.0.0.1:{port}' cannot be reached") and \
        err.count("\n") == 1 and "OSError" not in err
    assert not partial_path(tmp_path / "cat.h5").exists()


@pytest.fixture(scope="module")
def small_catalogue(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("hostile") / "cat.h5"
    build_catalogue(small_fte_spec(4, 20), path, batch_size=2, progress=None)
    return path


def test_a_csv_in_a_missing_folder_is_refused_before_the_ranking(small_catalogue, tmp_path, capsys):
    from frfdd.io import write_uff

    catalogue = Catalogue.open(small_catalogue)
    (tmp_path / "set").mkdir()
    write_uff(catalogue.frf(1), tmp_path / "set" / "set.uff", binary=True)
    with pytest.raises(SystemExit) as refused:
        main(["detect", "--catalogue", str(small_catalogue), "--measured", str(tmp_path / "set"),
              "--csv", str(tmp_path / "missing_dir" / "x.csv")])
    out, err = capsys.readouterr()
    assert refused.value.code == 2 and out == "" and "does not exist" in err and err.count("\n") == 1
    assert main(["detect", "--catalogue", str(small_catalogue), "--measured", str(tmp_path / "set"),
                 "--csv", str(tmp_path / "x.csv")]) == 0
    assert "rank" in capsys.readouterr().out and (tmp_path / "x.csv").exists()


# ------------------------------------------------------------------ resource estimates
BILLION = str(10**9)


def _refused_fast(argv: list[str], capsys, *fragments: str) -> str:
    started = time.monotonic()
    assert main(argv) == 2
    assert time.monotonic() - started < 10.0  # (mostly imports) nothing was computed
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("frfdd: "), err
    for fragment in fragments:
        assert fragment in err, err
    return err


@pytest.mark.parametrize("option, fragment", [
    ("--sets", "10**9 sets × 113 configurations × 6 draws"),
    ("--realisations", "20 sets × 113 configurations × 1,000,000,001 draws")])
def test_huge_test_set_counts_are_refused_before_the_study_starts(tmp_path, capsys, option, fragment):
    out = tmp_path / "study"
    _refused_fast(["study", "fte", "-o", str(out), option, BILLION], capsys, fragment, "keeping the test sets' labels",
                  "use fewer sets (--sets")
    assert not out.exists()


def test_huge_line_counts_are_refused_before_any_line_is_made(tmp_path, capsys):
    spec = fte_spec(tmp_path, n_lines=10**9)
    _refused_fast(["catalogue", "build", str(spec)], capsys, "[lines] n = 1000000000", "10**9 lines",
                  "use fewer lines")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cat.toml"]


def test_a_build_beyond_the_cap_is_refused_with_the_models_numbers(tmp_path, monkeypatch):
    monkeypatch.setenv("FRFDD_MEMORY_LIMIT", "1MiB")
    path = tmp_path / "cat.h5"
    with pytest.raises(CatalogueError, match=r"the build of .* needs ~.* for 400 lines × 16 FRFs on a model of .* "
                                             r"DOFs; the cap FRFDD_MEMORY_LIMIT is 1.0 MiB: use fewer lines"):
        build_catalogue(small_fte_spec(4, 400), path, progress=None)
    assert list(tmp_path.iterdir()) == []


def test_a_build_beyond_the_free_disk_is_refused(tmp_path, monkeypatch):
    import frfdd.catalogue.build as build

    monkeypatch.setattr(build.shutil, "disk_usage", lambda folder: type("Usage", (), {"free": 1000})())
    with pytest.raises(CatalogueError, match=r"needs ~.* on disk for 4 cases × 20 lines × 16 FRFs; .* has 1000 B "
                                             r"free"):
        build_catalogue(small_fte_spec(4, 20), tmp_path / "cat.h5", progress=None)
    assert list(tmp_path.iterdir()) == []


def test_huge_training_counts_are_refused_before_any_variant(small_catalogue, tmp_path, capsys):
    _refused_fast(["catalogue", "train-detector", str(small_catalogue), "-o", str(tmp_path / "d.npz"),
                   "--per-case", BILLION], capsys, "training needs", "use a smaller n_per_case (--per-case)")
    assert not (tmp_path / "d.npz").exists()


def test_huge_training_counts_of_a_physics_spec_are_refused_before_any_variant(tmp_path, capsys):
    import json

    from frfdd.io import save_matrices
    from frfdd.io.matrices import matrix_model_from_fe
    from test_physics_detector import INPUTS, LINES, OUTPUTS
    from test_variants import braced_frame

    save_matrices(matrix_model_from_fe(braced_frame()), tmp_path / "frame.npz")
    (tmp_path / "frame.toml").write_text(f"""
[catalogue]
structure = "matrices"
model = "frame.npz"
inputs = {json.dumps(INPUTS)}
outputs = {json.dumps(OUTPUTS)}

[scenarios]
each = ["brace"]
stiffness = [0.0, 0.5]

[lines]
n = {LINES.size}
fmin = {LINES[0]}
fmax = {LINES[-1]}

[variability]
modulus_std = 0.003
""")
    err = _refused_fast(["catalogue", "train-detector", str(tmp_path / "frame.toml"), "-o", str(tmp_path / "d.npz"),
                         "--per-case", BILLION], capsys, "training needs", "--per-case")
    assert "training on physics variants" not in capsys.readouterr().out and "rows" in err


def test_huge_seed_counts_are_refused_before_the_single_study(tmp_path, capsys):
    from frfdd.studies.z24_settings import _FIELD_POINTS
    from frfdd.studies.z24_stages import FIELD_GRID

    assert _FIELD_POINTS == FIELD_GRID.size
    out = tmp_path / "z24"
    _refused_fast(["study", "z24", "-o", str(out), "--seeds", BILLION], capsys, "--seeds 1000000000",
                  "10**9 realisations", "use fewer seeds (--seeds)")
    assert not out.exists()


def test_the_estimates_refuse_in_one_line_that_names_the_product_and_a_way_down(monkeypatch):
    monkeypatch.delenv("FRFDD_MEMORY_LIMIT", raising=False)
    limit, source = memory_limit()
    assert limit == os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") and source.startswith("this machine has")
    with pytest.raises(OptionError, match=r"^the run needs ~7.5 GiB for 10\*\*9 lines × 1 FRF; the cap "
                                          r"FRFDD_MEMORY_LIMIT is 4.0 GiB: use fewer lines$"):
        monkeypatch.setenv("FRFDD_MEMORY_LIMIT", "4GiB")
        require_memory(8e9, f"{format_count(10**9)} lines × 1 FRF", "use fewer lines")
    require_memory(3e9, "3 GB", "never")  # fits under the cap
    monkeypatch.setenv("FRFDD_MEMORY_LIMIT", "lots")
    with pytest.raises(OptionError, match="FRFDD_MEMORY_LIMIT='lots': must be a positive number of bytes"):
        require_memory(1.0, "1 B", "never")
    assert format_bytes(8e9) == "7.5 GiB" and format_count(10**9) == "10**9" and format_count(1234) == "1,234"


def test_settings_counts_are_refused_at_construction():
    from frfdd.studies.fte_detect_settings import DetectionSettings
    from frfdd.studies.z24_settings import check_seed_count

    with pytest.raises(ModelError, match="detection.sets_per_configuration = 1000000000"):
        DetectionSettings(sets_per_configuration=10**9)
    DetectionSettings(sets_per_configuration=100, realisations=5)  # the full protocol fits
    with pytest.raises(ModelError, match="seeds = -1: must be an integer >= 0"):
        check_seed_count(-1)
    check_seed_count(10)
