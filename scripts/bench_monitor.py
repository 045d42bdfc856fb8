"""Monitoring the truss: the change locator's detection curve against the virtual rig (issue 29).

Per realisation ``k``: one assembly of the rig (10 % diagonal scatter, seed ``500 + k``, no
re-assembly), two baseline sets, then every diagonal at each loss (``--sets`` sets each) and
healthy re-tests.  The locator (``frfdd.monitor``) is built on the analyst's updated model; the
rig's exact solve is the truth.  Prints located %, severity within ±5 / ±10 points and the ±2σ
interval's coverage per loss, the healthy re-tests called changed, and the times.

Run: ``python scripts/bench_monitor.py --realisations 2 --sets 2`` (one BLAS thread).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from threadpoolctl import threadpool_limits

from frfdd.measure.features import log_magnitude_features
from frfdd.monitor import (
    ChangeLocator,
    NuisanceFit,
    feature_noise,
    fit_baseline,
    member_changes,
    model_form_std,
    retest_changes,
)
from frfdd.structures import fte
from frfdd.structures.fte_rig import RigSettings, VirtualRig
from frfdd.structures.fte_variants import truss_engine
from frfdd.studies.fte_update import compute_update

PAIRS = [(o, i) for o in range(8) for i in range(2)]


def realisation(k: int, params, damping, losses, n_sets: int, n_healthy: int) -> dict:
    started = time.perf_counter()
    rig = VirtualRig(RigSettings(scatter_std=0.10, scatter_seed=500 + k, reassembly_std=0.0))
    engine = truss_engine(params, damping, rig.lines)
    noise = feature_noise(engine, PAIRS, n_pairs=200)
    base = rig.measure_data(fte.UNDAMAGED, 2, seed=10 + k)
    fit = fit_baseline(engine, base, PAIRS, noise)
    members = list(fte.diagonal_names())
    changes = member_changes(engine, fit, members, PAIRS, model_form=model_form_std(engine, base, PAIRS, noise))
    v = engine.variability
    std = np.r_[np.full(4, np.inf), np.full(fit.parameters.n_damping, np.sqrt(2) * v.damping_std)]
    locator = ChangeLocator(changes, noise, std, nuisances=NuisanceFit(engine, fit, PAIRS, np.sqrt(2) * v.damping_std))
    locator.calibrate(retest_changes(engine, fit, PAIRS, 100, seed=3), 2, 1)
    setup = time.perf_counter() - started
    baseline = log_magnitude_features(base, PAIRS)
    out = {"setup_s": setup, "losses": {}}
    started, n_tests = time.perf_counter(), 0
    healthy = log_magnitude_features(rig.measure_data(fte.UNDAMAGED, n_healthy, seed=77 + k), PAIRS)
    out["false_alarms"] = float(np.mean([locator.locate(baseline, x[None]).state != "no change" for x in healthy]))
    n_tests += n_healthy
    for loss in losses:
        rows = []
        for m in members:
            damage = fte.Damage(area_loss=((m, loss),), label=f"{m}-{round(100 * loss)}", category="ladder")
            for x in log_magnitude_features(rig.measure_data(damage, n_sets, seed=20 + k), PAIRS):
                found = locator.locate(baseline, x[None])
                own = found.member == m
                rows.append((found.state != "no change" and m in found.group, own and abs(found.severity - loss) <= 0.05,
                             own and abs(found.severity - loss) <= 0.10,
                             own and found.interval[0] <= loss <= found.interval[1]))
                n_tests += 1
            rig.forget(damage)
        out["losses"][loss] = np.mean(rows, axis=0)
    out["per_test_s"] = (time.perf_counter() - started) / n_tests
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realisations", type=int, default=2)
    parser.add_argument("--first", type=int, default=0, help="first realisation index")
    parser.add_argument("--sets", type=int, default=2)
    parser.add_argument("--healthy", type=int, default=40)
    parser.add_argument("--losses", default="0.05,0.1,0.15,0.25,0.35,0.5,0.65,0.9")
    args = parser.parse_args()
    losses = [float(x) for x in args.losses.split(",")]
    with threadpool_limits(1):
        update = compute_update()
        for k in range(args.first, args.first + args.realisations):
            r = realisation(k, update.ar_params, update.ar_damping, losses, args.sets, args.healthy)
            print(f"realisation {k}: set-up {r['setup_s']:.1f} s, {r['per_test_s']:.2f} s per test, "
                  f"healthy called changed {100 * r['false_alarms']:.1f} %")
            for loss, (located, five, ten, covered) in r["losses"].items():
                print(f"  loss {100 * loss:4.0f} %: located {100 * located:5.1f}  ±5 {100 * five:5.1f}  "
                      f"±10 {100 * ten:5.1f}  covered {100 * covered:5.1f}", flush=True)


if __name__ == "__main__":
    main()
