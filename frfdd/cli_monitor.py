"""The ``frfdd study fte-monitor`` command: a thin shell over :mod:`frfdd.studies.fte_monitor`."""

from __future__ import annotations

import argparse
from collections.abc import Callable

__all__ = ["add_monitor_parser", "run_monitor_command"]


def add_monitor_parser(studies, positive_int: Callable[[str], int]) -> argparse.ArgumentParser:
    """Add ``fte-monitor`` to the ``study`` sub-commands."""
    monitor = studies.add_parser("fte-monitor", help="the truss monitored from its own baseline: members located "
                                                     "and sized from the change (about 10 min on 2 workers)")
    monitor.add_argument("--output", "-o", default="frfdd-output/fte-monitor", help="output folder (default: %(default)s)")
    monitor.add_argument("--realisations", type=positive_int, default=None, metavar="K",
                         help="assemblies, each with its own baseline (default 5)")
    monitor.add_argument("--sets", type=positive_int, default=None, help="sets per member and loss (default 2)")
    monitor.add_argument("--quick", action="store_true",
                         help="a reduced run for CI (1 realisation, 4 members, 2 losses)")
    monitor.add_argument("--n-jobs", type=positive_int, default=2, help="worker processes (default %(default)s)")
    return monitor


def run_monitor_command(args: argparse.Namespace, say: Callable[[str], None]) -> int:
    """Run the study of the parsed ``args``; the report's path is the last line."""
    from frfdd.studies.fte_monitor import QUICK, MonitorSettings
    from frfdd.studies.fte_monitor_report import run_monitor_study

    settings = MonitorSettings(**QUICK) if args.quick else MonitorSettings()
    if args.realisations is not None:
        settings = settings.with_values(realisations=args.realisations)
    if args.sets is not None:
        settings = settings.with_values(sets=args.sets)
    run_monitor_study(args.output, settings, n_jobs=args.n_jobs, progress=say)
    print(f"report in {args.output}/monitor_report.md")
    return 0
