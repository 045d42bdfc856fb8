"""The FLOP floor of the exact truss catalogue (113 cases, 16 FRFs × 400 lines), against one core's peak.

Counts the real floating-point operations of the formulation frfdd uses
(:mod:`frfdd.catalogue.synthesis`): the receptance table (each needed entry ``H[a, b]`` once, a
modal sum over all modes at every line and at 0 Hz) and, per case changing ``nu`` rows, at every
line: the capacitance ``I + H_UU D`` (two real products with ``ΔK`` and ``ΔM``), its complex LU
and solve for the inputs, ``D x`` and the correction at the outputs.  Prints the counts, the
matrix-product rate of this core (one BLAS thread) and the yardstick, so the floor reads in
eigh-times:

    python scripts/catalogue_flops.py
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from frfdd.catalogue import Baseline
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import FteCatalogue

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import DAMPING, yardstick  # noqa: E402


def case_flops(nu: int, n_freq: int, n_out: int, n_in: int) -> float:
    """Real FLOPs of one case's Woodbury update over all lines (complex MAC = 8 real FLOPs)."""
    capacitance = 2 * 2 * nu**3 * 2       # [ΔK | ΔM]ᵀ H_UU on real and imaginary parts
    lu = 8 * nu**3 / 3                     # complex LU of the nu × nu capacitance
    solve = 8 * 2 * nu**2 * n_in           # forward and back substitution, n_in right-hand sides
    d_times_x = 2 * 2 * nu**2 * n_in * 2   # ΔK x and ΔM x (real × complex)
    correction = 8 * n_out * nu * n_in     # H_OU (D x)
    return n_freq * (capacitance + lu + solve + d_times_x + correction)


def main() -> None:
    model = FteCatalogue()
    lines = fte.frequency_lines()
    with threadpool_limits(limits=1):
        baseline = Baseline(model.baseline(), lines, fte.INPUTS, fte.OUTPUTS, DAMPING)
        table, deltas = baseline.table_for_cases(model, model.cases)
        sizes = Counter(d.dofs.size for d in deltas.values() if d.dofs.size)
        n_modes = baseline.modes.n_modes
        table_flops = table.keys.size * (n_modes + 2 * n_modes * (2 * lines.size + 1))
        woodbury = {nu: count * case_flops(nu, lines.size, len(fte.OUTPUTS), len(fte.INPUTS))
                    for nu, count in sorted(sizes.items())}
        a = np.random.default_rng(0).standard_normal((1500, 1500))
        seconds = min(_timed(lambda: a @ a) for _ in range(5))
        peak = 2 * 1500**3 / seconds
        eigh = yardstick()
    total = table_flops + sum(woodbury.values())
    print(f"receptance table: {table.keys.size} entries × {n_modes} modes × {2 * lines.size + 1} line parts: "
          f"{table_flops / 1e9:.2f} GFLOP")
    for nu, flops in woodbury.items():
        print(f"cases changing {nu:2d} rows: {sizes[nu]:3d} × {flops / sizes[nu] / 1e6:5.1f} MFLOP = {flops / 1e9:.2f} GFLOP")
    print(f"total {total / 1e9:.2f} GFLOP; one core's dgemm rate {peak / 1e9:.1f} GFLOP/s; eigh {eigh * 1e3:.2f} ms")
    print(f"floor at the dgemm rate: {total / peak * 1e3:.0f} ms = {total / peak / eigh:.0f} eigh-times "
          f"(single-member removal: {case_flops(12, lines.size, 8, 2) / 1e6:.1f} MFLOP, at most "
          f"{peak / case_flops(12, lines.size, 8, 2):,.0f} cases/s at that rate)")


def _timed(function) -> float:
    t0 = time.perf_counter()
    function()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
