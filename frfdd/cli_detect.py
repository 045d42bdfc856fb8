"""The ``frfdd detect`` commands and ``frfdd catalogue train-detector``: thin shells over
:func:`frfdd.detect.matching.rank_catalogue` and :class:`frfdd.detect.TrainedDetector`."""

from __future__ import annotations

import argparse
import sys

from frfdd.cli import UsageExit, _one_line
from frfdd.errors import FrfddError

__all__ = ["detect_command", "train_detector_command"]


def detect_command(args: argparse.Namespace) -> int:
    """``frfdd detect``: rank a catalogue's cases, or apply a detector, for one measured set."""
    import csv

    from frfdd.catalogue import Catalogue
    from frfdd.detect.matching import rank_catalogue

    if args.measured_time is None and args.nperseg is not None:
        raise UsageExit("--nperseg is for --measured-time (time histories); --measured files hold FRFs already")
    if args.detector is not None:
        return _apply_detector(args)
    try:
        catalogue = Catalogue.open(args.catalogue)
        measured, note = _measured_set(args, catalogue)
        ranking = rank_catalogue(catalogue, measured, frfs=args.frfs, resample_lines=args.resample)
    except FrfddError as error:
        print(f"frfdd: {_one_line(str(error))}", file=sys.stderr)
        return 2
    if note:
        print(note)
    print(f"{len(ranking.frfs)} FRFs × {ranking.n_lines} lines against {len(ranking.labels)} cases of {args.catalogue}")
    print(f"{'rank':>4}  {'case':<14} {'category':<10} {'cost (eq 11)':>12}")
    for row in ranking.rows(args.top):
        print(f"{row['rank']:>4}  {row['case']:<14} {row['category']:<10} {row['cost']:12.3f}")
    if args.csv:
        with open(args.csv, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["rank", "case", "category", "cost"])
            writer.writerows([r["rank"], r["case"], r["category"], repr(r["cost"])] for r in ranking.rows())
    return 0


def _apply_detector(args: argparse.Namespace) -> int:
    """``frfdd detect --detector FILE``: the verdict and class probabilities of one measured set."""
    from frfdd.detect import TrainedDetector

    try:
        detector = TrainedDetector.load(args.detector)
        measured, note = _measured_set(args, detector)
        verdict = detector.verdicts(detector.measured_data(measured, resample_lines=args.resample), top=args.top)[0]
    except FrfddError as error:
        print(f"frfdd: {_one_line(str(error))}", file=sys.stderr)
        return 2
    if note:
        print(note)
    print(f"{len(detector.pairs)} FRFs × {detector.freqs.size} lines, {len(detector.classes)} classes of {args.detector}")
    print(f"verdict: {verdict.state}" + ("" if verdict.state == "healthy" else f" — {verdict.label}"))
    print(f"{'class':<16} {'category':<10} {'probability':>11}")
    for label, probability in verdict.probabilities:
        print(f"{label:<16} {detector.categories.get(label, ''):<10} {probability:11.4f}")
    return 0


def train_detector_command(args: argparse.Namespace) -> int:
    """``frfdd catalogue train-detector``: train on a catalogue's FRF variants and save."""
    from frfdd.catalogue import Catalogue
    from frfdd.detect import train_detector

    frfs = args.frfs
    if frfs not in ("all", "driving"):
        frfs = [tuple(part.strip().split("/")) for part in frfs.split(",") if part.strip()]
        if any(len(p) != 2 for p in frfs):
            raise UsageExit(f"--frfs {args.frfs!r}: 'all', 'driving' or 'OUT/IN,OUT/IN'")
    if not 0.0 < args.false_alarm < 1.0:
        raise UsageExit(f"--false-alarm must lie in (0, 1), got {args.false_alarm:g}")
    if not args.noise >= 0.0:
        raise UsageExit(f"--noise must be >= 0, got {args.noise:g}")
    catalogue = Catalogue.open(args.file)
    detector = train_detector(catalogue, frfs=frfs, n_per_case=args.per_case, noise=args.noise,
                              false_alarm=args.false_alarm, seed=args.seed)
    path = detector.save(args.output)
    print(f"detector of {len(detector.classes)} classes on {len(detector.pairs)} FRFs × {detector.freqs.size} lines "
          f"written to {path}")
    return 0


def _measured_set(args: argparse.Namespace, grid) -> tuple:
    """The measured FRFs of ``--measured`` (UFF FRFs) or ``--measured-time`` (H1 on ``grid.freqs``), and a note."""
    if args.measured_time is not None:
        return _h1_from_time_files(args, grid)
    from frfdd.io import read_uff

    return read_uff(args.measured).frf, ""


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
