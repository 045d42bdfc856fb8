"""A catalogue of about 110,000 cases streamed to HDF5: the scale benchmark (not part of the tests).

The N-bay truss (default 128 bays, 3,072 DOFs) with every within-bay pair of diagonals and a
12 × 12 grid of stiffness factors (0.10 … 0.95, mass kept): ``N · 6 · 144`` cases plus the
undamaged one, 16 FRFs × 400 lines each, Woodbury, written and sealed.  Reports the preparation
time, the cases per second, the peak resident memory of the process (``ru_maxrss``) and the file
size, with one BLAS thread; the yardstick is one dense ``eigh`` of the 192-DOF truss measured in
the same run.

    python scripts/bench_large.py --out bench-large          # ~110k cases; 15–30 min on one core
    python scripts/bench_large.py --bays 16 --levels 4       # a quick look (1.5k cases)

The catalogue file is deleted at the end unless ``--keep`` is given (it is ~11 GB at full size).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from frfdd.catalogue import Case, CatalogueSpec, Change, TaggedModelCatalogue, build_catalogue
from frfdd.dynamics import ModalDamping
from frfdd.structures import fte

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import yardstick  # noqa: E402  (the same eigh yardstick as bench.py)


def scale_cases(n_bays: int, levels: np.ndarray) -> list[Case]:
    """The undamaged case and every within-bay pair of diagonals at every pair of stiffness factors."""
    cases = [Case("undamaged", "undamaged")]
    for bay in range(1, n_bays + 1):
        names = [f"D{bay}F{f}" for f in range(4)]
        for a, b in itertools.combinations(names, 2):
            for sa, sb in itertools.product(levels, levels):
                cases.append(Case(f"{a}@{sa:.3f}+{b}@{sb:.3f}", "double",
                                  (Change(a, float(sa), 1.0), Change(b, float(sb), 1.0))))
    return cases


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bays", type=int, default=128)
    parser.add_argument("--levels", type=int, default=12, help="stiffness factors per member (grid 0.10–0.95)")
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--out", type=Path, default=Path("bench-large"))
    parser.add_argument("--keep", action="store_true", help="keep the catalogue file")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with threadpool_limits(limits=1):
        eigh_s = yardstick()
        t0 = time.perf_counter()
        levels = np.linspace(0.10, 0.95, args.levels)
        model = fte.build(fte.INITIAL, n_bays=args.bays)
        catalogue = TaggedModelCatalogue(model, scale_cases(args.bays, levels))
        spec = CatalogueSpec(catalogue, fte.frequency_lines(), list(fte.INPUTS), list(fte.OUTPUTS), ModalDamping(0.01),
                             name=f"{args.bays}-bay scale benchmark")
        t_setup = time.perf_counter() - t0
        path = args.out / "scale.h5"
        for stale in (path, path.with_name(path.name + ".partial")):
            stale.unlink(missing_ok=True)
        print(f"{args.bays}-bay truss, {len(catalogue.cases):,} cases; eigh yardstick {eigh_s * 1e3:.2f} ms", flush=True)
        report = build_catalogue(spec, path, batch_size=args.batch_size)
    size = path.stat().st_size
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    result = {"bays": args.bays, "cases": report.n_cases, "failed": report.n_failed, "setup_s": t_setup,
              "build_s": report.elapsed_s, "cases_per_s": report.cases_per_second,
              "eigh_s": eigh_s, "build_eigh_times": report.elapsed_s / eigh_s,
              "peak_rss_mb": peak_mb, "file_gb": size / 1e9, "cpu_count": os.cpu_count()}
    (args.out / "bench_large.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))
    if not args.keep:
        path.unlink()


if __name__ == "__main__":
    main()
