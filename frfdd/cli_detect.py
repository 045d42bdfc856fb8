"""The ``frfdd detect`` commands and ``frfdd catalogue train-detector``: thin shells over
:func:`frfdd.detect.matching.rank_catalogue`, :class:`frfdd.detect.TrainedDetector`,
:class:`frfdd.monitor.Monitor` and :func:`frfdd.detect.recipe.train_physics_detector`."""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
import warnings
from pathlib import Path

from frfdd.cli_usage import UsageExit
from frfdd.cli_usage import one_line as _one_line
from frfdd.errors import FrfddError, FrfddWarning

__all__ = ["detect_command", "train_detector_command", "check_csv", "folder_sets", "measured_set", "write_csv"]

_UFF_SUFFIXES = (".uff", ".unv")


def _measured_sets(args: argparse.Namespace) -> list[tuple[str, list[str]]]:
    """``(name, paths)`` of every measured set: each ``--measured`` occurrence, or each entry of ``--batch``."""
    if args.batch is not None:
        return folder_sets(args.batch, "--batch")
    return [(" ".join(paths), list(paths)) for paths in args.measured]


def folder_sets(folder: str, option: str) -> list[tuple[str, list[str]]]:
    """``(name, [path])`` of each set in ``folder``: its subfolders and UFF files, in name order."""
    path = Path(folder)
    if not path.is_dir():
        raise UsageExit(f"{option} {folder!r} is not a folder (give a folder of set folders or UFF files)")
    entries = sorted(p for p in path.iterdir() if p.is_dir() or p.suffix.lower() in _UFF_SUFFIXES)
    if not entries:
        raise UsageExit(f"{option} {folder!r} holds no set folders or UFF files")
    return [(p.name, [str(p)]) for p in entries]


def check_csv(path: str | None) -> None:
    """Refuse an output CSV that cannot be written, before any work."""
    if path is None:
        return
    target = Path(path)
    if target.is_dir():
        raise UsageExit(f"--csv {path!r} is a folder; it must name a file")
    if not target.parent.exists():
        raise UsageExit(f"--csv {path!r}: the folder {str(target.parent)!r} does not exist")
    try:  # a file can be made there (os.access says yes to root everywhere)
        with tempfile.TemporaryFile(dir=target.parent or "."):
            pass
    except OSError:
        raise UsageExit(f"--csv {path!r}: the folder {str(target.parent)!r} is not writable") from None


def detect_command(args: argparse.Namespace) -> int:
    """``frfdd detect``: rank a catalogue's cases, or apply a detector, for one or many measured sets."""
    from frfdd.catalogue import Catalogue
    from frfdd.detect.matching import rank_catalogue

    if args.measured_time is None and args.nperseg is not None:
        raise UsageExit("--nperseg is for --measured-time (time histories); --measured files hold FRFs already")
    check_csv(args.csv)
    if args.detector is not None:
        return _apply_detector(args)
    if args.baseline is not None:
        raise UsageExit("--baseline is for --detector (the change test since the baseline); the curve fit of "
                        "--catalogue ranks absolute FRFs, and a --monitor file holds its baseline")
    if args.monitor is not None:
        return _apply_monitor(args)
    rows = []
    try:
        catalogue = Catalogue.open(args.catalogue)
        sets = [("time histories", None)] if args.measured_time is not None else _measured_sets(args)
        for name, paths in sets:
            measured, note = measured_set(args, catalogue, paths)
            ranking = rank_catalogue(catalogue, measured, frfs=args.frfs, resample_lines=args.resample)
            if note:
                print(note)
            if len(sets) > 1:
                print(f"set {name}:")
            print(f"{len(ranking.frfs)} FRFs × {ranking.n_lines} lines against {len(ranking.labels)} cases of "
                  f"{args.catalogue}")
            print(f"{'rank':>4}  {'case':<14} {'category':<10} {'cost (eq 11)':>12}")
            for row in ranking.rows(args.top):
                print(f"{row['rank']:>4}  {row['case']:<14} {row['category']:<10} {row['cost']:12.3f}")
            rows += [[name, r["rank"], r["case"], r["category"], repr(r["cost"])] for r in ranking.rows()]
    except FrfddError as error:
        print(f"frfdd: {_one_line(str(error))}", file=sys.stderr)
        return 2
    write_csv(args.csv, ["set", "rank", "case", "category", "cost"], rows)
    return 0


def write_csv(path: str | None, header: list[str], rows: list[list]) -> None:
    if path is None:
        return
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)


def _verdict_row(name: str, verdict, categories: dict) -> list:
    change = verdict.change or (float("nan"),) * 3
    severity = verdict.severity or (float("nan"),) * 3
    best = verdict.probabilities[0] if verdict.probabilities else ("", float("nan"))
    return [name, verdict.state, verdict.label, verdict.group_label, categories.get(verdict.label, ""), best[0],
            repr(best[1]), repr(change[0]), repr(change[1]), repr(change[2]), verdict.member or "",
            repr(severity[0]), repr(severity[1]), repr(severity[2])]


_VERDICT_HEADER = ["set", "state", "case", "group", "category", "most probable", "probability", "change statistic",
                   "change threshold", "change p-value", "member", "severity", "severity low", "severity high"]


def _print_verdict(name: str, verdict, detector, many: bool) -> None:
    head = f"set {name}: " if many else ""
    what = "" if not verdict.changed else f" — {verdict.group_label}"
    print(f"{head}verdict: {verdict.state}{what}")
    if verdict.change is not None:
        t, tau, p = verdict.change
        print(f"  change since the baseline: t = {t:.4g} against τ = {tau:.4g} (p-value of no change {p:.3g})")
    if verdict.severity is not None:
        s, low, high = verdict.severity
        print(f"  severity of {verdict.member}: {100 * s:.0f} % [{100 * low:.0f}, {100 * high:.0f}] (±2σ)")
    if verdict.probabilities:
        print(f"  {'class':<24} {'category':<10} {'probability':>11}")
        for label, probability in verdict.probabilities:
            first = label.split(" or ")[0]
            print(f"  {label:<24} {detector.categories.get(first, ''):<10} {probability:11.4f}")


def _measured_batch(args: argparse.Namespace, reader) -> tuple[list, object, list[str]]:
    """Every measured set of the command line as ``reader`` (a detector or a monitor) reads it: ``(sets,
    data (n_sets, n_freq, n_out, n_in), notes)``."""
    import numpy as np

    sets = [("time histories", None)] if args.measured_time is not None else _measured_sets(args)
    data, notes = [], []
    for name, paths in sets:
        measured, note = measured_set(args, reader, paths)
        data.append(reader.measured_data(measured, resample_lines=args.resample)[0])
        notes.append(note)
    return sets, np.stack(data), notes


def _apply_detector(args: argparse.Namespace) -> int:
    """``frfdd detect --detector FILE``: the verdict of every measured set (against ``--baseline`` if given)."""
    from frfdd.detect import TrainedDetector

    rows = []
    try:
        detector = TrainedDetector.load(args.detector)
        if args.baseline is not None and detector.change_test is None:
            raise UsageExit(f"--baseline: {args.detector} has no change test (trained on catalogue FRFs); retrain it "
                            f"on a spec with [variability], or leave --baseline out")
        baseline = None
        if args.baseline is not None:
            measured, _ = measured_set(args, detector, args.baseline)
            baseline = detector.measured_data(measured, resample_lines=args.resample)
        sets, data, notes = _measured_batch(args, detector)
        verdicts = detector.verdicts(data, baseline, top=args.top)
    except FrfddError as error:
        print(f"frfdd: {_one_line(str(error))}", file=sys.stderr)
        return 2
    for note in dict.fromkeys(n for n in notes if n):
        print(note)
    mode = "against the baseline" if baseline is not None else "healthy-first (no baseline)"
    print(f"{len(detector.pairs)} FRFs × {detector.freqs.size} lines, {len(detector.classes)} classes of "
          f"{args.detector}; {mode}")
    for (name, _), verdict in zip(sets, verdicts):
        _print_verdict(name, verdict, detector, len(sets) > 1)
        rows.append(_verdict_row(name, verdict, detector.categories))
    write_csv(args.csv, _VERDICT_HEADER, rows)
    return 0


_LOCATION_HEADER = ["set", "state", "member", "group", "severity", "severity low", "severity high",
                    "change statistic", "change threshold", "unexplained", "modulus change"]


def _apply_monitor(args: argparse.Namespace) -> int:
    """``frfdd detect --monitor FILE``: each measured set's change since the monitor's baseline, located and sized."""
    from frfdd.monitor import Monitor

    try:
        monitor = Monitor.load(args.monitor)
        sets, data, notes = _measured_batch(args, monitor)
        locations = monitor.locations(data)
    except FrfddError as error:
        print(f"frfdd: {_one_line(str(error))}", file=sys.stderr)
        return 2
    for note in dict.fromkeys(n for n in notes if n):
        print(note)
    threshold = monitor.locator.change_threshold
    print(f"{len(monitor.pairs)} FRFs × {monitor.freqs.size} lines, {len(monitor.members)} members of {args.monitor}; "
          f"the change since its baseline ({monitor.baseline.shape[0]} set(s)), threshold Λ > {threshold:.4g}")
    rows = []
    for (name, _), found in zip(sets, locations):
        head = f"set {name}: " if len(sets) > 1 else ""
        if found.state == "no change":
            print(f"{head}no change (Λ = {found.change_statistic:.4g})")
        else:
            low, high = found.interval
            group = "" if len(found.group) <= 1 else f" (or {', '.join(found.group[1:])})"
            print(f"{head}{found.state} — {found.member}{group}: {100 * found.severity:.0f} % [{100 * low:.0f}, "
                  f"{100 * high:.0f}] (±2σ); Λ = {found.change_statistic:.4g}, "
                  f"{100 * found.unexplained:.0f} % of the change unexplained")
        low, high = found.interval if found.state != "no change" else (float("nan"),) * 2
        rows.append([name, found.state, found.member or "", " or ".join(found.group), repr(found.severity), repr(low),
                     repr(high), repr(found.change_statistic), repr(threshold), repr(found.unexplained),
                     repr(found.modulus_change)])
    write_csv(args.csv, _LOCATION_HEADER, rows)
    return 0


def train_detector_command(args: argparse.Namespace) -> int:
    """``frfdd catalogue train-detector``: physics variants of a spec's model (.toml), or a catalogue's FRFs (.h5)."""
    frfs = args.frfs
    if frfs not in ("all", "driving"):
        frfs = [tuple(part.strip().split("/")) for part in frfs.split(",") if part.strip()]
        if any(len(p) != 2 for p in frfs):
            raise UsageExit(f"--frfs {args.frfs!r}: 'all', 'driving' or 'OUT/IN,OUT/IN'")
    if args.false_alarm is not None and not 0.0 < args.false_alarm < 1.0:
        raise UsageExit(f"--false-alarm must lie in (0, 1), got {args.false_alarm:g}")
    if args.noise is not None and not args.noise >= 0.0:
        raise UsageExit(f"--noise must be >= 0, got {args.noise:g}")
    output = Path(args.output)
    if output.is_dir() or not output.parent.exists():
        raise UsageExit(f"--output {args.output!r}: must name a file in an existing folder")
    if Path(args.file).suffix.lower() == ".toml":
        detector = _train_on_spec(args, frfs)
    else:
        from frfdd.catalogue import Catalogue
        from frfdd.detect import train_detector

        if args.no_severity or args.n_jobs != 1:
            raise UsageExit("--no-severity and --n-jobs are for a .toml specification (physics variants)")
        catalogue = Catalogue.open(args.file)
        _check_rows(args, frfs, catalogue.outputs, catalogue.inputs, catalogue.freqs, len(catalogue.cases), held=0)
        detector = train_detector(catalogue, frfs=frfs, n_per_case=args.per_case, n_healthy=args.healthy,
                                  noise=0.01 if args.noise is None else args.noise,
                                  false_alarm=0.01 if args.false_alarm is None else args.false_alarm, seed=args.seed)
    path = detector.save(output)
    print(f"detector ({', '.join(detector.kinds)}) of {len(detector.classes)} classes on {len(detector.pairs)} FRFs × "
          f"{detector.freqs.size} lines written to {path}")
    if detector.groups:
        print(f"cases the data cannot tell apart ({len(detector.groups)} groups): "
              + "; ".join(" or ".join(g) for g in detector.groups[:6]) + (" …" if len(detector.groups) > 6 else ""))
    return 0


def _train_on_spec(args: argparse.Namespace, frfs):
    from frfdd.detect.recipe import train_physics_detector
    from frfdd.variants.spec import training_from_spec

    if args.noise is not None:
        raise UsageExit("--noise: a .toml specification states the noise in [variability] noise")
    training = training_from_spec(args.file)
    engine = training.engine
    _check_rows(args, frfs, engine.outputs, engine.inputs, engine.freqs, len(training.cases), held=10)
    false_alarm = training.false_alarm if args.false_alarm is None else args.false_alarm
    print(f"training on physics variants of {args.file}: {len(training.cases)} cases, {args.per_case} variants each "
          f"({args.healthy} healthy), {args.pairs} remeasured pairs, {training.engine.n_basis} modes in each basis")
    return train_physics_detector(training.engine, training.cases, frfs=frfs, n_per_case=args.per_case,
                                  n_healthy=args.healthy, n_pairs=args.pairs, remeasure=training.remeasure,
                                  severity=not args.no_severity, false_alarm=false_alarm, seed=args.seed,
                                  n_jobs=args.n_jobs)


def _check_rows(args: argparse.Namespace, frfs, outputs, inputs, freqs, n_cases: int, held: int) -> None:
    """Refuse ``--per-case``, ``--healthy`` and ``--pairs`` beyond the memory, before any variant is made."""
    from frfdd.detect.trained import check_training_memory
    from frfdd.detect.trained import frf_pairs

    n_features = len(frf_pairs(outputs, inputs, frfs)) * len(freqs)
    rows = args.healthy + args.per_case * max(n_cases - 1, 0)
    check_training_memory(rows, held * n_cases, args.pairs if held else 0, n_features, n_cases)


def measured_set(args: argparse.Namespace, grid, paths) -> tuple:
    """The measured FRFs of ``paths`` (UFF FRFs) or ``--measured-time`` (H1 on ``grid.freqs``), and a note.

    UFF records outside ``grid``'s outputs × inputs (a catalogue's, a detector's), and any other
    record read and not used, are left out and reported: one ``frfdd: warning:`` line each on stderr."""
    if paths is None:
        return _h1_from_time_files(args, grid)
    from frfdd.io import read_uff

    with warnings.catch_warnings(record=True) as caught:  # records not used: one line each on stderr
        warnings.simplefilter("always")
        measured = read_uff(paths, expected=grid).frf
    for warning in caught:
        if issubclass(warning.category, FrfddWarning):
            print(f"frfdd: warning: {_one_line(str(warning.message))}", file=sys.stderr)
        else:
            warnings.warn_explicit(warning.message, warning.category, warning.filename, warning.lineno)
    return measured, ""


def _h1_from_time_files(args: argparse.Namespace, catalogue) -> tuple:
    """H1 FRFs on the catalogue's lines from UFF time histories, and a line saying how they were estimated."""
    import numpy as np

    from frfdd.io import read_uff_time

    if args.nperseg is None:
        raise UsageExit("--measured-time needs --nperseg N (samples per Welch segment; resolution fs/N)")
    if not 0.0 <= args.overlap < 1.0:
        raise UsageExit(f"--overlap must lie in [0, 1), got {args.overlap:g}")
    histories = read_uff_time(args.measured_time)
    spacing = float(np.min(np.diff(catalogue.freqs))) if catalogue.freqs.size > 1 else float("inf")
    resolution = histories.fs / args.nperseg
    if resolution > spacing:
        smallest = int(np.ceil(histories.fs / spacing))
        raise UsageExit(f"--nperseg {args.nperseg}: resolution {resolution:.4g} Hz is coarser than the catalogue's "
                        f"line spacing {spacing:.4g} Hz; use --nperseg {smallest} or more")
    measured = histories.h1(args.nperseg, freqs=catalogue.freqs, overlap=args.overlap, window=args.window)
    coherence = measured.coherence
    note = (f"H1 from {len(histories.inputs)} force(s) and {len(histories.outputs)} response(s): fs {histories.fs:g} Hz, "
            f"resolution {resolution:.4g} Hz, {measured.n_avg} averages; multiple coherence min {coherence.min():.3f}, "
            f"median {np.median(coherence):.3f}")
    return measured.frf, note
