"""Building a catalogue: batches of cases in parallel, streamed to one HDF5 writer, resumable."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frfdd._version import __version__
from frfdd.catalogue.store import CatalogueWriter, lock_path, partial_path
from frfdd.catalogue.synthesis import Baseline
from frfdd.dofs import format_dof
from frfdd.dynamics import ModalDamping
from frfdd.errors import CatalogueError
from frfdd.interrupts import BuildInterrupted, deferred, raise_if_interrupted, sigint_guard
from frfdd.parallel import dask_client, map_tasks, one_blas_thread, stopping_quietly
from frfdd.parallel import watch_parent  # noqa: F401  (also here)
from frfdd.resources import format_bytes, format_count, require_memory

__all__ = ["CatalogueSpec", "build_catalogue", "BuildReport", "watch_parent", "segment_batches", "SEGMENT_CASES", "plan_workers"]


@dataclass(eq=False)
class CatalogueSpec:
    """What a catalogue holds and how it is computed.

    Attributes
    ----------
    model
        A catalogue model (``cases``, ``baseline()``, ``delta(case)``, ``case_system(case)``,
        ``fingerprint()``), e.g. :class:`~frfdd.catalogue.TaggedModelCatalogue`, or a structure's own
        catalogue model (its adapter in :mod:`frfdd.structures`).
    freqs
        Spectral lines, Hz.
    inputs, outputs
        DOF labels.
    damping
        Modal damping of the baseline, kept as a fixed viscous matrix for every case.
    quantity
        FRF quantity stored.
    method
        ``"woodbury"`` (fast exact) or ``"resolve"`` (direct solve of every case).
    """

    model: object
    freqs: np.ndarray
    inputs: Sequence[str]
    outputs: Sequence[str]
    damping: ModalDamping
    quantity: str = "accelerance"
    method: str = "woodbury"
    name: str = ""
    _hash: str | None = field(default=None, repr=False)

    @property
    def cases(self):
        return self.model.cases

    def spec_hash(self) -> str:
        """SHA-256 over everything that determines the file's content."""
        if self._hash is None:
            payload = {
                "model": self.model.fingerprint(),
                "freqs": np.asarray(self.freqs, dtype=float).tolist(),
                "inputs": [format_dof(d) for d in self.inputs],
                "outputs": [format_dof(d) for d in self.outputs],
                "damping": self.damping_json(),
                "quantity": self.quantity,
                "method": self.method,
                "cases": [c.to_json() for c in self.cases],
            }
            self._hash = hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()
        return self._hash

    def damping_json(self) -> str:
        """The damping description stored in the file."""
        return json.dumps({"type": "modal, fixed C of the baseline", "zeta": self.damping.zeta,
                           "default": self.damping.default})


@dataclass
class BuildReport:
    """What a build did (``n_jobs``: the workers used; ``plan``: why, when they were chosen)."""

    path: Path
    n_cases: int
    n_computed: int
    n_resumed: int
    n_failed: int
    elapsed_s: float
    n_jobs: int = 1
    plan: str = ""

    @property
    def cases_per_second(self) -> float:
        return self.n_computed / self.elapsed_s if self.elapsed_s > 0 else float("inf")


#: Cases per segment: the receptance table of a segment's cases serves all its batches, so a
#: case's numbers depend on the segment (fixed by the case order), not on the batch size.
SEGMENT_CASES = 2048

_WORKER_CACHE: dict[str, Baseline] = {}
_PREPARED_S: dict[str, float] = {}  # seconds the preparation of the cached baseline took


def _baseline(spec: CatalogueSpec) -> Baseline:
    key = spec.spec_hash()
    if key not in _WORKER_CACHE:
        _WORKER_CACHE.clear()
        _PREPARED_S.clear()
        t0 = time.perf_counter()
        _WORKER_CACHE[key] = Baseline(spec.model.baseline(), spec.freqs, spec.inputs, spec.outputs, spec.damping,
                                      quantity=spec.quantity)
        _PREPARED_S[key] = time.perf_counter() - t0
    return _WORKER_CACHE[key]


def segment_batches(indices: Sequence[int], batch_size: int, segment: int = SEGMENT_CASES) -> list[list[int]]:
    """Split sorted case indices into batches of at most ``batch_size`` that stay within one segment."""
    batches: list[list[int]] = []
    for index in indices:
        if batches and len(batches[-1]) < batch_size and batches[-1][0] // segment == index // segment:
            batches[-1].append(int(index))
        else:
            batches.append([int(index)])
    return batches


def run_batch(spec: CatalogueSpec, indices: Sequence[int]) -> list[tuple[int, object]]:
    """Compute one batch of cases, all in one segment (in a worker: BLAS pinned to one thread)."""
    with one_blas_thread():
        baseline = _baseline(spec)
        if spec.method == "resolve":
            cases = [spec.cases[i] for i in indices]
            return list(zip(indices, baseline.run_many(spec.model, cases, "resolve")))
        segment = indices[0] // SEGMENT_CASES
        if any(i // SEGMENT_CASES != segment for i in indices):
            raise CatalogueError("a batch must not span two segments")  # segment_batches forms them
        first = segment * SEGMENT_CASES
        members = spec.cases[first:first + SEGMENT_CASES]
        table, deltas = baseline.table_for_cases(spec.model, members, key=(spec.spec_hash(), segment))
        cases = [spec.cases[i] for i in indices]
        mine = {k: deltas[i - first] for k, i in enumerate(indices) if i - first in deltas}
        return list(zip(indices, baseline.run_many(spec.model, cases, table=table, deltas=mine)))


#: Seconds to start one more loky worker (process start and imports), for ``n_jobs="auto"``.
WORKER_START_S = 1.0


def plan_workers(remaining: int, per_case_s: float, prepare_s: float, available: int) -> tuple[int, str]:
    """The worker count that finishes ``remaining`` cases soonest, and why.

    One worker (this process) needs ``remaining · per_case_s``; ``w`` workers each start
    (:data:`WORKER_START_S`) and prepare the baseline and receptance table again (``prepare_s``,
    measured on the first batch), then share the cases.  Ties go to fewer workers.

    Examples
    --------
    >>> plan_workers(112, 0.003, 0.05, 2)[0]
    1
    >>> plan_workers(100_000, 0.01, 20.0, 2)[0]
    2
    """
    costs = {1: remaining * per_case_s}
    for w in range(2, max(available, 1) + 1):
        costs[w] = WORKER_START_S + prepare_s + remaining * per_case_s / w
    best = min(costs, key=lambda w: (round(costs[w], 6), w))
    others = ", ".join(f"{w} worker{'s' * (w > 1)} ≈ {c:.1f} s" for w, c in costs.items() if w != best)
    why = (f"{best} worker{'s' * (best > 1)}: {remaining} cases × {per_case_s * 1e3:.2f} ms, preparation "
           f"{prepare_s:.2f} s per worker ≈ {costs[best]:.1f} s" + (f" (against {others})" if others else ""))
    return best, why


def _available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _eta(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}" if seconds >= 3600 else \
        f"{seconds // 60}:{seconds % 60:02d}"


def _text_progress(done: int, total: int, rate: float) -> None:
    """A text bar on stderr with the rate of this run and the time left at that rate."""
    width = 30
    filled = int(width * done / max(total, 1))
    left = f", {_eta((total - done) / rate)} left" if rate > 0 and done < total else ""
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} cases, {rate:.1f} cases/s{left}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def build_catalogue(spec: CatalogueSpec, path: str | Path, *, n_jobs: int | str = 1, batch_size: int = 8,
                    backend: str = "loky", scheduler: str | None = None,
                    progress: Callable[[int, int, float], None] | None = _text_progress,
                    on_batch: Callable[[int], None] | None = None) -> BuildReport:
    """Build (or resume) a catalogue file.

    Parameters
    ----------
    spec
        The :class:`CatalogueSpec`.
    path
        Final file; work goes to ``path.partial`` and is renamed when complete.  An existing
        partial file of the same specification is resumed (its done cases are kept).
    n_jobs
        Worker processes (1: in this process), or ``"auto"``: the first batch runs here, timed,
        and :func:`plan_workers` chooses the count for the rest (reported in ``BuildReport.plan``).
    batch_size
        Cases per task, and per HDF5 chunk.
    backend
        ``"loky"`` (joblib's process pool) or ``"dask"`` (a ``dask.distributed`` cluster:
        ``scheduler`` is its address, or ``None`` for a local cluster of ``n_jobs`` workers).
    progress
        Called with ``(done, total, cases per second)`` after each batch (default: a text bar on stderr).
    on_batch
        Called with the number of cases done after each batch is safely written.

    Raises
    ------
    CatalogueError
        For a bad specification, a folder that cannot be written, a build that would not fit in
        memory (``frfdd.resources``) or on the disk, an unfinished file of another
        specification, an unreachable dask scheduler, or when another build of the same ``path``
        is running: a build holds an exclusive lock on ``path + ".lock"`` (an OS-level lock
        through :mod:`filelock`, released by the OS if the build dies; the file itself may stay
        and does not block), and a second build refuses at once without touching the first
        one's files.
    MatrixError
        When the model is a :class:`~frfdd.catalogue.TaggedModelCatalogue` of a
        :class:`~frfdd.io.MatrixModel` refused by :func:`~frfdd.io.matrix_checks.check_matrix_model`.
    KeyboardInterrupt
        On Ctrl-C, as ``frfdd.interrupts.BuildInterrupted``: its ``partial`` names the unfinished
        file, which the next build of the same specification resumes.

    Notes
    -----
    The inputs are checked before any file is written: the folder, the counts against the memory
    and the disk, a matrix model's contributions, the baseline model (its mass matrix and sensors)
    before the lock is taken; with
    one worker or ``"auto"``, the baseline the build uses is prepared before ``.partial`` is made.
    A build that fails or is interrupted before any case is stored removes the ``.partial`` it
    created, so a corrected specification starts afresh.

    Ctrl-C is never lost (``frfdd.interrupts.sigint_guard``): it stops the build at once
    or, if it landed where Python cannot raise it (a finalizer), after the batch in hand; a
    batch is written whole or not at all, so the partial file resumes bit-identically.  Loky
    workers ignore SIGINT and run a watchdog thread that ends them within a fraction of a
    second once the building process is gone (killed, crashed), so no worker outlives its build.
    """
    path = Path(path)
    cases = spec.cases
    if not cases:
        raise CatalogueError("the catalogue has no cases")
    if spec.method not in ("woodbury", "resolve"):
        raise CatalogueError(f"method must be 'woodbury' or 'resolve', got {spec.method!r}")
    if backend not in ("loky", "dask"):
        raise CatalogueError(f"backend must be 'loky' or 'dask', got {backend!r}")
    if not (n_jobs == "auto" or (isinstance(n_jobs, int) and not isinstance(n_jobs, bool) and n_jobs >= 1)):
        raise CatalogueError(f"n_jobs must be an integer >= 1 or 'auto', got {n_jobs!r}")
    if not (isinstance(batch_size, int) and not isinstance(batch_size, bool) and batch_size >= 1):
        raise CatalogueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
    with sigint_guard():
        _check_inputs(spec, path, n_jobs, batch_size)
        header = {"spec_hash": spec.spec_hash(), "model_hash": spec.model.fingerprint()["model"],
                  "quantity": spec.quantity, "method": spec.method, "damping": spec.damping_json(),
                  "created_by": f"frfdd {__version__}", "name": spec.name}
        with _exclusive(path):
            if n_jobs in (1, "auto") and backend == "loky":  # the baseline this build uses, before any file is written
                with one_blas_thread():
                    _baseline(spec)
            return _build_locked(spec, path, header, n_jobs, batch_size, backend, scheduler, progress, on_batch)


def _check_inputs(spec: CatalogueSpec, path: Path, n_jobs: int | str, batch_size: int) -> None:
    """What a build checks before it takes the lock: the folder, a MatrixModel's contributions, memory and disk,
    the baseline's mass and sensors."""
    folder = _existing_folder(path)
    if not _writable(folder):
        raise CatalogueError(f"cannot build {path}: the folder {folder} is not writable (choose another output "
                             f"path with -o); nothing was written")
    _check_matrix_model(getattr(spec.model, "model", None), path)  # a TaggedModelCatalogue's model (Python callers)
    system = spec.model.baseline()
    n_freq, n_out, n_in, n_case = len(spec.freqs), len(spec.outputs), len(spec.inputs), len(spec.cases)
    n_dof = system.n_dof
    workers = n_jobs if isinstance(n_jobs, int) and n_jobs > 1 else 1
    # per process: K and M dense and the modes (8 B · n_dof² each), the modal inverse at the lines (16 B ·
    # n_freq · n_dof), the baseline FRFs and a batch's (16 B · n_freq · n_out · n_in each case)
    batch = min(batch_size, max(n_case, 1))  # a batch holds at most every case
    per_process = 8.0 * 3 * n_dof ** 2 + 16.0 * n_freq * n_dof + 16.0 * n_freq * n_out * n_in * (1 + 2 * batch)
    require_memory(workers * per_process,
                   f"{format_count(n_freq)} lines × {n_out * n_in} FRFs on a model of {n_dof:,} DOFs"
                   f"{f' in each of {workers} workers' if workers > 1 else ''}",
                   "use fewer lines ([lines] n), a smaller batch_size or fewer workers",
                   subject=f"the build of {path}", error=CatalogueError)
    size = 16.0 * n_case * n_freq * n_out * n_in
    partial = partial_path(path)
    held = partial.stat().st_size if partial.exists() else 0
    free = shutil.disk_usage(folder).free
    if size - held > free:
        raise CatalogueError(f"the catalogue {path} needs ~{format_bytes(size)} on disk for {n_case:,} cases × "
                             f"{format_count(n_freq)} lines × {n_out * n_in} FRFs; {folder} has {format_bytes(free)} "
                             f"free: use fewer lines or cases, or another output path (-o)")
    system.check_mass()
    system.indices(list(spec.outputs) + list(spec.inputs))


def _check_matrix_model(model: object, path: Path) -> None:
    """Check a :class:`frfdd.io.MatrixModel`'s element contributions against its K and M
    (:func:`frfdd.io.matrix_checks.check_matrix_model`) before a build of it takes the lock.

    The catalogue layer sits below :mod:`frfdd.io` and never imports it: a MatrixModel exists only
    once its module is loaded, so the check is looked up among the loaded modules.
    """
    matrices = sys.modules.get("frfdd.io.matrices")
    if matrices is not None and isinstance(model, matrices.MatrixModel):
        sys.modules["frfdd.io.matrix_checks"].check_matrix_model(model, f"the catalogue's MatrixModel (build of {path})")


def _writable(folder: Path) -> bool:
    """Whether a file can be made in ``folder`` (tried: ``os.access`` says yes to root everywhere, /proc too)."""
    with deferred():
        try:
            fd, name = tempfile.mkstemp(prefix=".frfdd-probe-", dir=folder)
        except OSError:
            return False
        os.close(fd)
        os.unlink(name)
    return True


def _existing_folder(path: Path) -> Path:
    """The folder of ``path``, or its nearest existing ancestor (a build makes the missing ones)."""
    folder = path.absolute().parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


class _exclusive:
    """Hold the build lock of ``path`` (non-blocking: :class:`CatalogueError` if another build holds it)."""

    def __init__(self, path: Path):
        self.path = path
        self.lock_file = lock_path(path)

    def __enter__(self) -> "_exclusive":
        from filelock import FileLock, Timeout

        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.lock = FileLock(self.lock_file, timeout=0)
            self.lock.acquire()
        except Timeout:
            if not _can_open(self.lock_file):  # filelock reports a file it cannot create as held
                raise CatalogueError(f"cannot build {self.path}: the lock file {self.lock_file} cannot be created "
                                     f"(the folder {self.path.parent} is not writable); choose another output path "
                                     f"with -o; nothing was written") from None
            raise CatalogueError(f"another build of {self.path} is running (it holds the lock {self.lock_file}); "
                                 f"wait for it to finish, or build to another output path (-o); "
                                 f"nothing was changed") from None
        except OSError as error:
            raise CatalogueError(f"cannot lock {self.lock_file} for building {self.path}: "
                                 f"{error.strerror or error}; choose another output path with -o") from None
        return self

    def __exit__(self, *exc_info) -> None:
        with deferred(raise_at_end=False):
            self.lock.release()


def _can_open(path: Path) -> bool:
    """Whether this process can open (or create) ``path`` for writing."""
    try:
        os.close(os.open(path, os.O_RDWR | os.O_CREAT, 0o644))
    except OSError:
        return False
    return True


def _build_locked(spec: CatalogueSpec, path: Path, header: dict, n_jobs: int | str, batch_size: int, backend: str,
                  scheduler: str | None, progress: Callable[[int, int, float], None] | None,
                  on_batch: Callable[[int], None] | None) -> BuildReport:
    cases = spec.cases
    with deferred(raise_at_end=False):  # the partial file is made whole, or not at all
        writer = CatalogueWriter(path, header, spec.freqs, [format_dof(d) for d in spec.outputs],
                                 [format_dof(d) for d in spec.inputs], cases, chunk_cases=batch_size)
    started = time.perf_counter()
    stream = None
    drawn = False
    try:
        raise_if_interrupted()  # one that came while the partial file was made
        done = writer.done
        resumed = int(np.count_nonzero(done))
        todo = np.flatnonzero(~done)
        batches = segment_batches(todo.tolist(), batch_size)
        n_done, computed, plan = resumed, 0, ""

        def store(results: list) -> None:
            nonlocal n_done, computed, drawn
            with deferred():  # a batch is written whole: a SIGINT meanwhile is raised after it
                writer.write(results)
            n_done += len(results)
            computed += len(results)
            if on_batch:
                on_batch(n_done)
            if progress:
                elapsed = time.perf_counter() - started
                progress(n_done, len(cases), computed / elapsed if elapsed > 0 else 0.0)
                drawn = progress is _text_progress and n_done < len(cases)
            raise_if_interrupted()  # one lost in a finalizer meanwhile

        if n_jobs == "auto" and batches:  # the first batch here, timed; then as many workers as pay
            prepared = time.perf_counter()  # (the baseline was prepared, and timed, before the writer)
            store(run_batch(spec, batches[0]))
            per_case = (time.perf_counter() - prepared) / len(batches[0])
            remaining = sum(len(b) for b in batches[1:])
            n_jobs, plan = plan_workers(remaining, per_case, _PREPARED_S.get(spec.spec_hash(), 0.0),
                                        _available_cores())
            batches = batches[1:]
        elif n_jobs == "auto":
            n_jobs = 1
        stream = _results(spec, batches, n_jobs, backend, scheduler)
        for results in stream:
            store(results)
        failed_total = int(np.count_nonzero(writer.failed))
        raise_if_interrupted()
        with deferred(raise_at_end=False):  # sealed and renamed whole (a SIGINT meanwhile: raised by the guard)
            writer.finish()
    except BaseException as stop:
        with deferred(raise_at_end=False):
            _close(stream)
            writer.close()
            if writer.created and not writer.n_written:
                writer.partial.unlink(missing_ok=True)  # nothing stored: a corrected spec must not find it
        if not isinstance(stop, KeyboardInterrupt):
            raise
        if drawn:
            sys.stderr.write("\n")  # end the progress bar's line
        raise BuildInterrupted(writer.partial) from None
    finally:
        with deferred(raise_at_end=False):
            _close(stream)
            writer.close()
    return BuildReport(path, len(cases), computed, resumed, failed_total, time.perf_counter() - started, n_jobs, plan)


def _close(stream) -> None:
    """Stop the results' stream (its workers end at once: :func:`frfdd.parallel.stopping_quietly`)."""
    if stream is not None:
        stream.close()


def _results(spec: CatalogueSpec, batches: list[list[int]], n_jobs: int, backend: str, scheduler: str | None):
    if not batches:
        return
    if n_jobs == 1 and backend == "loky":
        for batch in batches:
            yield run_batch(spec, batch)
        return
    if backend == "loky":
        yield from map_tasks(run_batch, [(spec, batch) for batch in batches], n_jobs, unordered=True)
        return
    from joblib import Parallel, delayed, parallel_config

    tasks = (delayed(run_batch)(spec, batch) for batch in batches)
    client, cluster = dask_client(scheduler, n_jobs)
    try:
        with parallel_config(backend="dask"):
            yield from stopping_quietly(Parallel(n_jobs=-1, return_as="generator_unordered")(tasks))
    finally:
        with deferred(raise_at_end=False):
            client.close()
            if cluster is not None:
                cluster.close()
