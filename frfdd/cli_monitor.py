"""The monitoring commands: ``frfdd monitor fit``, a thin shell over :func:`frfdd.monitor.monitor_baseline`
(its file is read by ``frfdd detect --monitor``), and ``frfdd study fte-monitor`` over
:mod:`frfdd.studies.fte_monitor`."""

from __future__ import annotations

import argparse
from collections.abc import Callable

__all__ = ["add_monitor_parser", "run_monitor_command", "add_monitor_commands", "monitor_command"]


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
    monitor.add_argument("--protocol", choices=("monitor", "spec"), default="monitor",
                         help="'monitor' (one assembly and its baseline, default) or 'spec' (the paper's protocol: "
                              "every configuration re-assembled, each test fitted on its own)")
    return monitor


def run_monitor_command(args: argparse.Namespace, say: Callable[[str], None]) -> int:
    """Run the study of the parsed ``args``; the report's path is the last line."""
    from frfdd.studies.fte_monitor import QUICK, MonitorSettings
    from frfdd.studies.fte_monitor_report import run_monitor_study, run_spec_protocol_study

    if args.protocol == "spec":
        from frfdd.studies.fte_monitor_spec import SpecProtocolSettings

        settings = SpecProtocolSettings(realisations=1, sets=1, members=QUICK["members"]) if args.quick \
            else SpecProtocolSettings()
        run, report = run_spec_protocol_study, "monitor_spec_report.md"
    else:
        settings = MonitorSettings(**QUICK) if args.quick else MonitorSettings()
        run, report = run_monitor_study, "monitor_report.md"
    for option in ("realisations", "sets"):
        if getattr(args, option) is not None:
            settings = settings.with_values(**{option: getattr(args, option)})
    run(args.output, settings, n_jobs=args.n_jobs, progress=say)
    print(f"report in {args.output}/{report}")
    return 0


def add_monitor_commands(commands, positive_int: Callable[[str], int], seed: Callable[[str], int]) -> argparse.ArgumentParser:
    """Add ``frfdd monitor fit``: a structure's baseline fitted and its locator saved (the file of
    ``frfdd detect --monitor``)."""
    monitor = commands.add_parser("monitor", help="monitor a structure from its own baseline: fit the model to the "
                                                  "baseline and save the locator (frfdd detect --monitor uses it)")
    actions = monitor.add_subparsers(dest="monitor_command", metavar="ACTION")
    fit = actions.add_parser("fit", help="fit the spec's model to the structure's baseline and save the monitor "
                                         "(sealed .npz)")
    fit.add_argument("spec", help="catalogue specification (.toml with a [variability] section: what the as-built "
                                  "structure may differ in from the model)")
    fit.add_argument("--baseline", nargs="+", action="append", required=True, metavar="PATH",
                     help="UFF files or folders of one healthy baseline set; repeat the option for more sets")
    fit.add_argument("--period", metavar="FOLDER", default=None,
                     help="a folder of later healthy re-tests (each subfolder or UFF file one set): a baseline "
                          "period, which raises the change threshold to 10 × their largest statistic")
    fit.add_argument("--members", nargs="+", default=None, metavar="NAME",
                     help="candidate members: element names or tags (a tag is each of its elements); default: "
                          "the targets of the spec's single-element cases")
    fit.add_argument("--output", "-o", required=True, help="monitor file to write (.npz)")
    fit.add_argument("--frfs", default="all", help="'all' (every output × input, default), 'driving', or "
                                                    "'OUT/IN,OUT/IN'")
    fit.add_argument("--retests", type=positive_int, default=100,
                     help="simulated healthy re-tests that calibrate the thresholds (default %(default)s)")
    fit.add_argument("--false-alarm", type=float, default=None,
                     help="α of the change test (default: [variability] false_alarm, or 0.01)")
    fit.add_argument("--losses", default=None, metavar="L,L,...",
                     help="the change table's grid of losses (fractions, increasing from 0, up to 1 = removal); "
                          "default 0, 0.025, ..., 0.95, and 1 when the spec's scenarios remove members")
    fit.add_argument("--resample", action="store_true",
                     help="interpolate the measured FRFs onto the spec's lines when the grids differ")
    fit.add_argument("--seed", type=seed, default=0, help="seed of the simulated re-tests (default 0)")
    fit.add_argument("--n-jobs", type=positive_int, default=1, help="worker processes (default 1)")
    return monitor


def monitor_command(args: argparse.Namespace) -> int:
    """``frfdd monitor ACTION`` (today ``fit``)."""
    from frfdd.cli_usage import UsageExit

    if args.monitor_command != "fit":
        raise UsageExit("frfdd monitor: give an action: fit (frfdd monitor fit --help)")
    return _fit_command(args)


def _losses(text: str | None, cases) -> tuple[float, ...]:
    """``--losses``, or the default grid: up to removal when the spec's scenarios remove members (a removal is
    then no mechanism), else to 95 %."""
    from frfdd.cli_usage import UsageExit
    from frfdd.monitor import DEFAULT_LOSSES, REMOVAL_LOSSES

    if text is None:
        removals = any(len(c.changes) == 1 and c.changes[0].stiffness == 0.0 for c in cases)
        return REMOVAL_LOSSES if removals else DEFAULT_LOSSES
    try:
        return tuple(float(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise UsageExit(f"--losses {text!r}: fractions separated by commas, e.g. 0,0.1,0.2,0.5,1") from None


def _fit_command(args: argparse.Namespace) -> int:
    """``frfdd monitor fit``: the spec's model fitted to the baseline, the locator calibrated, the file saved."""
    import dataclasses
    from pathlib import Path

    import numpy as np

    from frfdd.cli_usage import UsageExit
    from frfdd.cli_detect import folder_sets, measured_set
    from frfdd.detect.trained import frf_pairs
    from frfdd.measure.features import measured_array, pair_indices
    from frfdd.monitor import monitor_baseline
    from frfdd.variants.spec import training_from_spec

    output = Path(args.output)
    if output.is_dir() or not output.parent.exists():
        raise UsageExit(f"--output {args.output!r}: must name a file in an existing folder")
    if args.false_alarm is not None and not 0.0 < args.false_alarm < 0.5:
        raise UsageExit(f"--false-alarm must lie in (0, 0.5), got {args.false_alarm:g}")
    frfs = args.frfs
    if frfs not in ("all", "driving"):
        frfs = [tuple(part.strip().split("/")) for part in frfs.split(",") if part.strip()]
        if any(len(q) != 2 for q in frfs):
            raise UsageExit(f"--frfs {args.frfs!r}: 'all', 'driving' or 'OUT/IN,OUT/IN'")
    training = training_from_spec(args.spec)
    losses = _losses(args.losses, training.cases)
    engine = training.engine
    pairs = pair_indices(engine.outputs, engine.inputs, frf_pairs(engine.outputs, engine.inputs, frfs))
    members = _members(args.members, engine, training.cases, args.spec)

    def sets(groups) -> np.ndarray:
        arrays = []
        for paths in groups:
            measured, _ = measured_set(args, engine, paths)
            arrays.append(measured_array(measured, engine.freqs, engine.outputs, engine.inputs, engine.quantity,
                                         reader=f"the model of {args.spec}", resample_lines=args.resample)[0])
        return np.stack(arrays)

    baseline = sets(args.baseline)
    period = None if args.period is None else sets([paths for _, paths in folder_sets(args.period, "--period")])
    false_alarm = training.false_alarm if args.false_alarm is None else args.false_alarm
    print(f"fitting {args.spec}'s model to {baseline.shape[0]} baseline set(s): {len(members)} members, "
          f"{len(pairs)} FRFs × {engine.freqs.size} lines, {len(engine.parts.factor_names)} varying groups", flush=True)
    monitor = monitor_baseline(engine, baseline, members, pairs=pairs, period=period, retests=args.retests,
                               seed=args.seed, losses=losses, false_alarm=false_alarm, n_jobs=args.n_jobs)
    monitor = dataclasses.replace(monitor, spec=str(args.spec))
    path = monitor.save(output)
    fit, parameters = monitor.fit, monitor.fit.parameters
    named = dict(zip(parameters.names, np.exp(fit.values)))
    print(f"baseline fit: χ²/n = {fit.chi2 / fit.n_features:.3g} after {fit.iterations} steps ({fit.message}); "
          f"modulus × {named['modulus']:.4f}" + (f", boundary × {named['boundary']:.3g}" if "boundary" in named else ""))
    source = "simulated re-tests" + ("" if period is None else f" and {period.shape[0]} measured ones")
    print(f"change threshold Λ > {monitor.locator.change_threshold:.4g} ({args.retests} {source}); "
          f"monitor written to {path}")
    return 0


def _members(given, engine, cases, spec) -> list[str]:
    """The candidate members: ``--members`` (a tag stands for each of its elements) or the targets of the
    spec's single-change cases."""
    from frfdd.cli_usage import UsageExit
    from frfdd.errors import FrfddError
    from frfdd.io.matrix_catalogue import expand_tags

    if given:
        try:
            return list(dict.fromkeys(expand_tags(engine.model, given)))
        except FrfddError as error:  # names the target that is neither an element nor a tag
            raise UsageExit(f"--members: {error}") from None
    members = list(dict.fromkeys(c.changes[0].target for c in cases if len(c.changes) == 1))
    if not members:
        raise UsageExit(f"{spec}: its [scenarios] hold no single-member case; name the candidates with --members")
    return members
