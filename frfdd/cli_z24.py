"""The ``frfdd study z24`` command: a thin shell over :func:`frfdd.studies.z24.run_z24_study`."""

from __future__ import annotations

import argparse
from collections.abc import Callable

__all__ = ["add_z24_parser", "run_z24_command"]


def add_z24_parser(studies, positive_int: Callable[[str], int], seed: Callable[[str], int]) -> argparse.ArgumentParser:
    """Add ``z24`` to the ``study`` sub-commands."""
    bridge = studies.add_parser("z24", help="the bridge study: damage functions, trust-region Gauss-Newton "
                                             "(simulated two-stage update and the paper's frequencies)")
    bridge.add_argument("--output", "-o", default="frfdd-output/z24", help="output folder (default: %(default)s)")
    bridge.add_argument("--seed", type=seed, default=None, help="seed of the simulated noise (default 1)")
    bridge.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="overrides",
                        help="any setting of frfdd.studies.z24.Z24StudySettings, e.g. shape_weight=0.2 (repeatable)")
    bridge.add_argument("--seeds", type=positive_int, default=0, metavar="N",
                        help="also run the simulated study on N noise realisations (seeds SEED, SEED+2, ...) and "
                             "report the spread of the identified damage (default: none)")
    bridge.add_argument("--n-jobs", type=positive_int, default=1, metavar="J",
                        help="worker processes of the seeds study (default %(default)s; the results do not depend "
                             "on it)")
    return bridge


def run_z24_command(args: argparse.Namespace, say: Callable[[str], None], apply_overrides: Callable) -> int:
    """Run the bridge study of the parsed ``args`` (``apply_overrides``: the CLI's ``--set`` reader)."""
    from frfdd.studies.z24 import Z24StudySettings, run_z24_study
    from frfdd.studies.z24_settings import check_seed_count, check_worker_count

    check_seed_count(args.seeds, name="--seeds")  # (before the single study runs)
    check_worker_count(args.n_jobs, name="--n-jobs")
    settings = Z24StudySettings() if args.seed is None else Z24StudySettings(seed=args.seed)
    settings = apply_overrides(settings, args.overrides, sections=None)
    run_z24_study(args.output, settings, seeds=args.seeds, n_jobs=args.n_jobs, progress=say)  # its last line names the report
    return 0
