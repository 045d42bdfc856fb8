"""Catalogue build speed: Woodbury vs re-solve on the truss, measured in one run.

    python scripts/bench_catalogue.py [--resolve-cases 20] [--out bench-catalogue.json]

Times the two synthesis paths on the same cases in one process (BLAS pinned to one
thread, as in the build's workers), then a full 113-case build to HDF5 with 1 and 2
workers.  Prints a Markdown table of cases/s and ratios, and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from frfdd.catalogue import Baseline, build_catalogue, load_spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolve-cases", type=int, default=20, help="cases timed on the re-solve path")
    parser.add_argument("--out", default="bench-catalogue.json")
    args = parser.parse_args()
    spec, _, _ = load_spec(Path(__file__).resolve().parent.parent / "catalogues" / "fte.toml")
    model = spec.model
    sample = [model.cases[i] for i in np.linspace(0, len(model.cases) - 1, args.resolve_cases).astype(int)]
    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        baseline = Baseline(model.baseline(), spec.freqs, spec.inputs, spec.outputs, spec.damping)
        t_baseline = time.perf_counter() - t0
        t0 = time.perf_counter()
        fast = [baseline.run(model, case, "woodbury") for case in sample]
        t_fast = time.perf_counter() - t0
        t0 = time.perf_counter()
        slow = [baseline.run(model, case, "resolve") for case in sample]
        t_slow = time.perf_counter() - t0
    worst = max(np.abs(a.data - b.data).max() / np.abs(b.data).max() for a, b in zip(fast, slow))
    builds = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n_jobs in (1, 2):
            path = Path(tmp) / f"fte-{n_jobs}.h5"
            report = build_catalogue(spec, path, n_jobs=n_jobs, progress=None)
            builds[n_jobs] = {"seconds": report.elapsed_s, "cases_per_s": report.cases_per_second,
                              "file_mb": path.stat().st_size / 1e6}
    result = {
        "cases_timed": len(sample), "baseline_s": t_baseline,
        "woodbury_cases_per_s": len(sample) / t_fast, "resolve_cases_per_s": len(sample) / t_slow,
        "speedup": t_slow / t_fast, "max_rel_difference": worst, "builds": builds,
    }
    Path(args.out).write_text(json.dumps(result, indent=2))
    print("| path | cases/s | ratio |\n|---|---|---|")
    print(f"| re-solve (direct, fixed C) | {result['resolve_cases_per_s']:.2f} | 1 |")
    print(f"| Woodbury | {result['woodbury_cases_per_s']:.1f} | {result['speedup']:.0f} |")
    print(f"\nbaseline preparation {t_baseline:.2f} s; max relative difference {worst:.1e}")
    for n_jobs, b in builds.items():
        print(f"full build, {n_jobs} worker(s): {b['seconds']:.1f} s ({b['cases_per_s']:.1f} cases/s incl. "
              f"baseline), file {b['file_mb']:.1f} MB")


if __name__ == "__main__":
    main()
