"""Monitoring a structure that is not the truss: the braced frame, its baseline, and a 25 % brace loss.

Usage::

    python scripts/bench_frame_monitor.py [--realisations 3] [--sets 2] [--loss 0.25] [--out DIR]

The truth is ``tests/frame_truth.py`` (independent of frfdd: its own FE model, modal FRFs and H1
simulation).  The analyst's side is the spec of ``scripts/bench_frame.py`` (the matrices file and
its ``[variability]``) read by :func:`frfdd.variants.spec.training_from_spec`, and the same
locator as the truss's monitoring study (:mod:`frfdd.monitor`).  Per as-built realisation: two
baseline sets, five healthy re-tests as the baseline period, every brace at ``--loss`` stiffness
loss (``--sets`` sets each), and 20 healthy re-tests scored.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import frame_truth as truth  # noqa: E402  (independent of frfdd)
from bench_frame import write_spec  # noqa: E402

from frfdd.measure.features import log_magnitude_features  # noqa: E402
from frfdd.monitor import monitor_baseline  # noqa: E402
from frfdd.variants.spec import training_from_spec  # noqa: E402


def realisation(engine, r: int, loss: float, n_sets: int) -> dict:
    started = time.perf_counter()
    pairs = [(o, i) for o in range(len(engine.outputs)) for i in range(len(engine.inputs))]
    built, seed = truth.as_built(r), 1000 * r
    braces = truth.brace_names()
    monitor = monitor_baseline(engine, truth.measure(built, None, 2, seed)[3], braces, pairs=pairs,
                               period=truth.measure(built, None, 5, seed + 1)[3], seed=r)
    locator, baseline = monitor.locator, monitor.baseline
    setup = time.perf_counter() - started
    started = time.perf_counter()
    healthy = log_magnitude_features(truth.measure(built, None, 20, seed + 2)[3], pairs)
    false_alarms = np.mean([locator.locate(baseline, x[None]).state != "no change" for x in healthy])
    located, single, within, groups = [], [], [], []
    for j, brace in enumerate(braces):
        for x in log_magnitude_features(truth.measure(built, {brace: (1.0 - loss, 1.0)}, n_sets, seed + 10 + j)[3], pairs):
            found = locator.locate(baseline, x[None])
            located.append(found.state != "no change" and brace in found.group)
            single.append(found.member == brace)
            within.append(found.member == brace and abs(found.severity - loss) <= 0.05)
            groups.append(len(found.group))
    n = 20 + len(located)
    return {"located": float(np.mean(located)), "best member": float(np.mean(single)),
            "within 5": float(np.mean(within)), "mean group": float(np.mean(groups)),
            "false alarms": float(false_alarms), "setup_s": setup, "per_test_s": (time.perf_counter() - started) / n}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realisations", type=int, default=3)
    parser.add_argument("--sets", type=int, default=2)
    parser.add_argument("--loss", type=float, default=0.25)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    folder = Path(args.out or tempfile.mkdtemp(prefix="frame-monitor-"))
    folder.mkdir(parents=True, exist_ok=True)
    write_spec(folder)
    with threadpool_limits(1):
        engine = training_from_spec(folder / "frame.toml").engine
        for r in range(args.realisations):
            out = realisation(engine, r, args.loss, args.sets)
            print(f"realisation {r}: " + ", ".join(f"{k} {v:.3f}" for k, v in out.items()), flush=True)


if __name__ == "__main__":
    main()
