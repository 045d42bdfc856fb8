"""The ``frfdd`` command."""

from __future__ import annotations

import argparse
import math
import signal
import sys
from collections.abc import Callable, Sequence

from frfdd._version import __version__
from frfdd.cli_monitor import add_monitor_commands, add_monitor_parser, monitor_command, run_monitor_command
from frfdd.cli_usage import UsageExit, check_output_folder
from frfdd.cli_usage import one_line as _one_line
from frfdd.cli_z24 import add_z24_parser, run_z24_command
from frfdd.errors import FrfddError, OptionError
from frfdd.interrupts import interrupted_message, sigint_guard

__all__ = ["main", "DEFAULT_THREADS", "UsageExit"]

#: BLAS threads of the main process.  One, because the studies' worker processes already use the
#: cores and a second BLAS thread competes with them (timings: ``docs/benchmarks.rst``); results
#: do not depend on it.
DEFAULT_THREADS = 1


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (a :class:`UsageExit`), not usage + message.

    argparse reports a missing required option before an unknown one (``frfdd detect --bogus``
    says that ``--catalogue`` is required); an option this command does not know is named first.
    """

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        self._given = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> None:  # type: ignore[override]
        if "required" in message:
            options = [a for a in getattr(self, "_given", ()) if a[:2] == "--" or (a[:1] == "-" and a[1:2].isalpha())]
            unknown = [a for a in options if a.split("=")[0] not in self._option_string_actions]
            if unknown:
                message = f"unrecognized arguments: {' '.join(unknown)}"
        raise UsageExit(f"{message} (see '{self.prog} --help')")


def _workers(text: str) -> int | str:
    """An argparse ``type=`` for ``--n-jobs`` of a build: an integer >= 1 or ``auto``."""
    if text == "auto":
        return "auto"
    try:
        return _POSITIVE_INT(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1 or 'auto', got {text!r}") from None


def _integer_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type=``: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {value}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def _number_at_least(minimum: float) -> Callable[[str], float]:
    """An argparse ``type=``: a finite number >= ``minimum``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a finite number >= {minimum:g}, got {text!r}") from None
        if not math.isfinite(value) or value < minimum:
            raise argparse.ArgumentTypeError(f"must be a finite number >= {minimum:g}, got {text!r}")
        return value

    parse.__name__ = f"number >= {minimum:g}"
    return parse


def _as_built_item(text: str) -> tuple[str, float]:
    """An argparse ``type=`` for ``--as-built NAME=VALUE``: a truss parameter and a positive finite value."""
    from dataclasses import fields

    from frfdd.structures import fte

    valid = [f.name for f in fields(fte.Parameters)]
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep:
        raise argparse.ArgumentTypeError(f"takes NAME=VALUE with NAME one of {', '.join(valid)}; got {text!r}")
    if name not in valid:
        raise argparse.ArgumentTypeError(f"unknown parameter {name!r}; valid names: {', '.join(valid)}")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not (math.isfinite(number) and number > 0):
        raise argparse.ArgumentTypeError(f"{name}: the value must be a finite number > 0 (SI units), "
                                         f"got {value.strip()!r}")
    return name, number


_POSITIVE_INT = _integer_at_least(1)
_SEED = _integer_at_least(0)
_NON_NEGATIVE = _number_at_least(0.0)


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="frfdd", description="Structural damage detection from FRFs.")
    parser.add_argument("--version", action="version", version=f"frfdd {__version__}")
    parser.add_argument("--threads", type=_POSITIVE_INT, default=DEFAULT_THREADS, metavar="N",
                        help="BLAS/OpenMP threads of this process (default %(default)s; worker processes "
                             "always use 1). Results do not depend on it (docs: concepts, 'Same answer on every "
                             "machine').")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    study = commands.add_parser("study", help="run an end-to-end study")
    studies = study.add_subparsers(dest="study", metavar="STUDY")
    fte = studies.add_parser("fte", help="the 6-m truss study: update, catalogue, detection (Tables 1-3)")
    fte.add_argument("--output", "-o", default="frfdd-output/fte", help="output folder (default: %(default)s)")
    fte.add_argument("--quick", action="store_true",
                     help="a reduced run for CI (2 realisations, 3 test sets per configuration in each draw)")
    fte.add_argument("--sets", type=_POSITIVE_INT, default=None,
                     help="test sets per configuration in each draw of the as-built structure (default 20; "
                          "--realisations 5 --sets 100 is the spec's full protocol)")
    fte.add_argument("--realisations", type=_POSITIVE_INT, default=None, metavar="K",
                     help="independent realisations of the as-built structure (scatter and re-assembly seeds) "
                          "over which Table 3 is reported as mean, min and a 95 %% interval (default 5)")
    fte.add_argument("--n-jobs", type=_POSITIVE_INT, default=None,
                     help="worker processes for the test sets (default 2)")
    fte.add_argument("--test-seed", type=_SEED, default=None, help="seed of the test sets (default 1000)")
    fte.add_argument("--set", action="append", default=[], metavar="SECTION.NAME=VALUE", dest="overrides",
                     help="any setting, e.g. detection.training_per_case=20, update.antiresonance_std=0.02, "
                          "rig.temperature_std=0.005 (repeatable; see frfdd.studies.fte)")
    _add_rig_options(fte)
    update = studies.add_parser("fte-update", help="the truss updating study (Tables 1–2 of the paper)")
    update.add_argument("--output", "-o", default="frfdd-output/fte-update", help="output folder (default: %(default)s)")
    _add_rig_options(update)
    robust = studies.add_parser("fte-robustness", help="the truss detectors against each nuisance and at severities "
                                                        "the catalogue does not hold (about 60 s)")
    robust.add_argument("--output", "-o", default="frfdd-output/fte-robustness",
                        help="output folder (default: %(default)s)")
    robust.add_argument("--sets", type=_POSITIVE_INT, default=None,
                        help="test sets per configuration at each nuisance level (default 3)")
    robust.add_argument("--n-jobs", type=_POSITIVE_INT, default=2, help="worker processes (default %(default)s)")
    add_monitor_parser(studies, _POSITIVE_INT)
    add_z24_parser(studies, _POSITIVE_INT, _SEED)
    catalogue = commands.add_parser("catalogue", help="build, inspect and verify damage catalogues (HDF5)")
    catalogue_commands = catalogue.add_subparsers(dest="catalogue_command", metavar="ACTION")
    build = catalogue_commands.add_parser("build", help="build or resume a catalogue from a TOML specification")
    build.add_argument("spec", help="catalogue specification (TOML), e.g. catalogues/fte.toml")
    build.add_argument("--output", "-o", default=None, help="catalogue file (default: the spec's [catalogue] output)")
    build.add_argument("--n-jobs", type=_workers, default=None,
                       help="worker processes, or 'auto' (the first batch is timed and the count chosen from it; "
                            "default: the spec's n_jobs)")
    build.add_argument("--batch-size", type=_POSITIVE_INT, default=None, help="cases per task")
    build.add_argument("--method", choices=("woodbury", "resolve"), default=None, help="synthesis path")
    build.add_argument("--backend", choices=("loky", "dask"), default=None, help="parallel backend")
    build.add_argument("--scheduler", default=None, help="dask scheduler address (with --backend dask)")
    for action in ("info", "verify"):
        sub = catalogue_commands.add_parser(action, help=f"{action} a catalogue file")
        sub.add_argument("file")
    train = catalogue_commands.add_parser("train-detector", help="train a detector and save it (sealed .npz): on "
                                                                 "physics variants of a spec's model ([variability]), "
                                                                 "or on a catalogue file's FRFs")
    train.add_argument("file", help="catalogue specification (.toml with a [variability] section: physics variants, "
                                    "baseline change test, severity reading) or catalogue file (.h5: FRF variants)")
    train.add_argument("--output", "-o", required=True, help="detector file to write (.npz)")
    train.add_argument("--frfs", default="all", help="'all' (every output × input, default), 'driving', or "
                                                      "'OUT/IN,OUT/IN'")
    train.add_argument("--per-case", type=_POSITIVE_INT, default=30, help="training variants per case (default 30)")
    train.add_argument("--healthy", type=_POSITIVE_INT, default=400,
                       help="training variants of the healthy case (default 400)")
    train.add_argument("--pairs", type=_POSITIVE_INT, default=400,
                       help="remeasured pairs of the change test (.toml; default 400)")
    train.add_argument("--no-severity", action="store_true", help="no severity reading (.toml)")
    train.add_argument("--n-jobs", type=_POSITIVE_INT, default=1, help="worker processes (.toml; default 1)")
    train.add_argument("--noise", type=float, default=None,
                       help="the test's noise ratio (.h5; default 0.01; a .toml states it in [variability])")
    train.add_argument("--false-alarm", type=float, default=None,
                       help="α of the change, healthy and novelty tests (default 0.01, or [variability] false_alarm)")
    train.add_argument("--seed", type=_SEED, default=0, help="seed of the variants (default 0)")
    detect = commands.add_parser("detect", help="match measured FRFs (UFF 58 files) against a catalogue, or apply "
                                                "a trained detector")
    target = detect.add_mutually_exclusive_group(required=True)
    target.add_argument("--catalogue", help="catalogue file (HDF5) from frfdd catalogue build: rank its cases")
    target.add_argument("--detector", help="detector file (.npz) from frfdd catalogue train-detector: the verdict "
                                           "(unchanged / healthy / damaged / not in the catalogue), probabilities, "
                                           "severity")
    target.add_argument("--monitor", help="monitor file (.npz) from frfdd monitor fit: the change since its baseline, "
                                          "located to a member and sized (no change / damaged / changed, not one "
                                          "member)")
    source = detect.add_mutually_exclusive_group(required=True)
    source.add_argument("--measured", nargs="+", action="append",
                        help="UFF files or folders holding one measured set of FRFs; repeat the option for more sets")
    source.add_argument("--batch", metavar="FOLDER",
                        help="a folder whose every subfolder (or UFF file) is one measured set, taken in name order")
    source.add_argument("--measured-time", nargs="+", metavar="PATH",
                        help="UFF files or folders of force and response time histories (function type 1): "
                             "H1 FRFs are estimated on the catalogue's lines (needs --nperseg)")
    detect.add_argument("--baseline", nargs="+", metavar="PATH",
                        help="UFF files or folders of the structure's healthy baseline set (with --detector: the "
                             "change test since the baseline, then the case)")
    detect.add_argument("--nperseg", type=_POSITIVE_INT, default=None,
                        help="samples per Welch segment for --measured-time (resolution fs/N)")
    detect.add_argument("--overlap", type=float, default=0.5, help="Welch segment overlap in [0, 1) (default 0.5)")
    detect.add_argument("--window", default="hann", help="Welch window (scipy.signal.get_window name, default hann)")
    detect.add_argument("--frfs", default="common",
                        help="'common' (every FRF in both, default), 'driving' (driving points), or "
                             "'OUT/IN,OUT/IN' such as 81:ux/81:ux,82:uy/82:uy")
    detect.add_argument("--top", type=_POSITIVE_INT, default=5, help="ranked cases to print (default 5)")
    detect.add_argument("--resample", action="store_true",
                        help="interpolate the measured FRFs onto the catalogue's lines when the grids differ")
    detect.add_argument("--csv", default=None, help="also write every set's result to this CSV file")
    add_monitor_commands(commands, _POSITIVE_INT, _SEED)
    commands.add_parser("info", help="print the version and the available commands")
    return parser


def _add_rig_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=_SEED, default=None, help="seed of the measured set (default 1)")
    parser.add_argument("--noise", type=_NON_NEGATIVE, default=None, help="sensor noise ratio ε (default 0.01)")
    parser.add_argument("--n-avg", type=_POSITIVE_INT, default=None, help="blocks per H1 estimate (default 20)")
    parser.add_argument("--as-built", action="append", default=[], metavar="NAME=VALUE", type=_as_built_item,
                        help="an as-built (truth) parameter in SI units, e.g. E_L=55e9 (repeatable)")
    parser.add_argument("--clamped-base", action="store_true", help="no flexible base in the as-built structure")


def _coerce(text: str, current):
    if isinstance(current, bool):
        if text.lower() in ("1", "true", "yes"):
            return True
        if text.lower() in ("0", "false", "no"):
            return False
        raise OptionError(f"{text!r} is not a boolean (true/false, yes/no, 1/0)")
    if isinstance(current, int):
        return int(text)
    if isinstance(current, float):
        return float(text)
    if isinstance(current, tuple):
        return tuple(_coerce(part.strip(), current[0] if current else 0.0) for part in text.split(",") if part.strip())
    return text


def _with_setting(target, name: str, text: str, key: str):
    """``target`` (a settings dataclass) with its field ``name`` set from the text ``text``; the one
    ``--set`` parser of the studies (``key`` is what the user typed, for the messages)."""
    from dataclasses import fields, replace

    known = {f.name for f in fields(target)}
    if name not in known:
        raise UsageExit(f"--set {key}: no setting {name!r} (known: {', '.join(sorted(known))})")
    current = getattr(target, name)
    if isinstance(current, str):
        try:  # a text setting that also takes a number (e.g. shape_weight = "noise" or 0.2)
            value: object = float(text)
        except ValueError:
            value = text
    else:
        try:
            value = _coerce(text, current)
        except ValueError as error:
            raise UsageExit(f"--set {key}: {error}") from None
    return replace(target, **{name: value})  # the settings check the value (a FrfddError names it)


def _apply_overrides(settings, overrides: list[str], sections: tuple[str, ...] | None = ("rig", "update", "detection")):
    """``SECTION.NAME=VALUE`` on a study's settings (``sections``), or ``NAME=VALUE`` when ``sections`` is None."""
    from dataclasses import replace

    for item in overrides:
        key, sep, text = item.partition("=")
        key, text = key.strip(), text.strip()
        if sections is None:
            if not sep:
                raise UsageExit(f"--set takes NAME=VALUE, got {item!r}")
            settings = _with_setting(settings, key, text, key)
            continue
        section, dot, name = key.partition(".")
        if not sep or not dot:
            raise UsageExit(f"--set takes SECTION.NAME=VALUE, got {item!r}")
        if section not in sections:
            raise UsageExit(f"--set {key}: section must be {', '.join(sections[:-1])} or {sections[-1]}")
        if section == "rig":
            changed = _with_setting(settings.update.rig, name, text, key)
            settings = replace(settings, update=replace(settings.update, rig=changed))
        else:
            settings = replace(settings, **{section: _with_setting(getattr(settings, section), name, text, key)})
    return settings


def _update_settings(args: argparse.Namespace):
    from frfdd.studies.fte_update import UpdateStudySettings
    from frfdd.structures import fte

    rig = UpdateStudySettings().rig
    changes: dict = {}
    if args.noise is not None:
        changes["noise"] = args.noise
    if args.n_avg is not None:
        changes["n_avg"] = args.n_avg
    if args.clamped_base:
        changes["base"] = None
    values = dict(args.as_built)  # (name, value) pairs checked by _as_built_item
    if values:
        changes["as_built"] = fte.AS_BUILT.with_values(**values)
    settings = UpdateStudySettings(rig=rig.with_values(**changes))
    if args.seed is not None:
        settings = settings.with_values(seed=args.seed)
    return settings


def _catalogue(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from dataclasses import replace
    from pathlib import Path

    from frfdd.catalogue import Catalogue, CatalogueError, build_catalogue, load_spec

    try:
        if args.catalogue_command == "train-detector":
            from frfdd.cli_detect import train_detector_command

            return train_detector_command(args)
        if args.catalogue_command == "build":
            spec, output, options = load_spec(args.spec)
            if args.method:
                spec = replace(spec, method=args.method, _hash=None)
            for key in ("n_jobs", "batch_size", "backend", "scheduler"):
                value = getattr(args, key)
                if value is not None:
                    options[key] = value
            if options["scheduler"] is not None and options["backend"] != "dask":
                raise UsageExit(f"--scheduler {options['scheduler']!r} is only used with --backend dask "
                                f"(backend is {options['backend']!r})")
            if args.output is not None and Path(args.output).is_dir():
                raise UsageExit(f"--output {args.output!r} is a folder; it must name the catalogue file")
            report = build_catalogue(spec, args.output or output, **options)
            size = report.path.stat().st_size / 1e6
            print(f"{report.path}: {report.n_cases} cases ({report.n_resumed} resumed, {report.n_computed} computed, "
                  f"{report.n_failed} failed) in {report.elapsed_s:.1f} s, {report.cases_per_second:.1f} cases/s, "
                  f"{size:.2f} MB")
            if report.plan:
                print(f"workers chosen: {report.plan}")
            return 0
        if args.catalogue_command in ("info", "verify"):
            catalogue = Catalogue.open(args.file)
            print(catalogue.info())
            if args.catalogue_command == "verify":
                result = catalogue.verify()
                print(f"verified: {result['cases']} cases, {result['failed']} failed, sha256 {result['frf_sha256'][:16]}…")
            return 0
    except CatalogueError as error:
        print(f"frfdd: {_one_line(str(error))}", file=sys.stderr)
        return 2
    parser.parse_args(["catalogue", "--help"])
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``frfdd`` console command; returns the exit status.

    The command runs under ``threadpool_limits(--threads)`` (threadpoolctl), so the BLAS of the
    main process uses the stated number of threads whatever the environment says; worker
    processes of catalogue builds and studies run single-threaded.

    Every bad input is refused before any work is done, with one line ``frfdd: <reason>`` on
    stderr and no traceback:

    * a bad command line (an unknown command or option, an option value out of its range,
      a bad ``--as-built`` or ``--set``) raises :class:`UsageExit` (a ``SystemExit`` with
      status 2, as argparse does);
    * any other :class:`~frfdd.errors.FrfddError` that a command raises, including a refused
      file (a catalogue specification, a catalogue or a measured set), returns 2.

    Ctrl-C anywhere returns 130 with one line, ``frfdd: interrupted`` (``; the partial catalogue
    at PATH resumes with the same command`` when a build was running); it is never lost
    (``frfdd.interrupts.sigint_guard``).  As the console command (``argv`` None) a Ctrl-C
    after the command has ended is ignored while Python shuts down.
    """
    try:
        with sigint_guard():
            return _main(argv)
    except KeyboardInterrupt as stop:
        print(f"frfdd: {interrupted_message(stop)}", file=sys.stderr, flush=True)
        return 130
    finally:
        if argv is None:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def _main(argv: Sequence[str] | None) -> int:
    try:
        parser = _build_parser()
        args = parser.parse_args(argv)
        # threadpoolctl limits the BLAS libraries loaded when the limit begins: numpy's and scipy's, loaded here
        import scipy.linalg  # noqa: F401
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=args.threads):
            return _run(args, parser)
    except UsageExit as refused:
        print(f"frfdd: {_one_line(str(refused))}", file=sys.stderr)
        raise
    except FrfddError as error:
        print(f"frfdd: {_one_line(str(error))}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if args.command in (None, "info"):
        print(f"frfdd {__version__}")
        from frfdd.cli_info import COMMANDS

        print(COMMANDS)
        return 0
    if args.command == "catalogue":
        return _catalogue(args, parser)
    if args.command == "monitor":
        return monitor_command(args)
    if args.command == "detect":
        from frfdd.cli_detect import detect_command

        return detect_command(args)
    if args.command == "study":
        say = lambda msg: print(msg, flush=True)  # noqa: E731
        if getattr(args, "output", None) is not None:
            check_output_folder(args.output)
        if args.study == "fte":
            from frfdd.studies.fte import FteStudySettings
            from frfdd.studies.fte_report import run_fte_study

            settings = FteStudySettings.quick() if args.quick else FteStudySettings()
            detection = settings.detection
            for option, field_name in (("sets", "sets_per_configuration"), ("realisations", "realisations"),
                                       ("n_jobs", "n_jobs"), ("test_seed", "test_seed")):
                if getattr(args, option) is not None:
                    detection = detection.with_values(**{field_name: getattr(args, option)})
            settings = settings.with_values(update=_update_settings(args), detection=detection)
            settings = _apply_overrides(settings, args.overrides)
            run_fte_study(args.output, settings, progress=say)
            return 0
        if args.study == "fte-update":
            from frfdd.studies.fte_update_report import run_update_study

            run_update_study(args.output, _update_settings(args), progress=say)
            print(f"report in {args.output}/update_report.md")
            return 0
        if args.study == "fte-robustness":
            from frfdd.studies.fte_robustness import RobustnessSettings
            from frfdd.studies.fte_robustness_report import run_robustness_study

            settings = RobustnessSettings()
            if args.sets is not None:
                settings = settings.with_values(sets_per_configuration=args.sets)
            run_robustness_study(args.output, settings, n_jobs=args.n_jobs, progress=say)
            return 0
        if args.study == "fte-monitor":
            return run_monitor_command(args, say)
        if args.study == "z24":
            return run_z24_command(args, say, _apply_overrides)
        parser.parse_args(["study", "--help"])
    return 2


if __name__ == "__main__":
    sys.exit(main())
