"""The ``frfdd`` command."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["main"]


def _version() -> str:
    from frfdd import __version__

    return __version__


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="frfdd", description="Structural damage detection from FRFs.")
    parser.add_argument("--version", action="version", version=f"frfdd {_version()}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    study = commands.add_parser("study", help="run an end-to-end study")
    studies = study.add_subparsers(dest="study", metavar="STUDY")
    fte = studies.add_parser("fte", help="the 6-m truss study (what is built so far; see its report)")
    fte.add_argument("--output", "-o", default="frfdd-output/fte", help="output folder (default: %(default)s)")
    commands.add_parser("info", help="print the version and the available commands")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``frfdd`` console command; returns the exit status."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command in (None, "info"):
        print(f"frfdd {_version()}")
        print("commands:")
        print("  frfdd study fte [--output DIR]   the truss study (stages built so far)")
        return 0
    if args.command == "study":
        if args.study == "fte":
            from frfdd.studies.fte import FteStudySettings, run_fte_study

            run_fte_study(args.output, FteStudySettings(), progress=lambda msg: print(msg, flush=True))
            return 0
        parser.parse_args(["study", "--help"])
    return 2


if __name__ == "__main__":
    sys.exit(main())
