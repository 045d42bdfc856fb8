"""Compare two output folders of a study number by number (refactor checks).

Usage::

    python scripts/compare_outputs.py BEFORE_DIR AFTER_DIR [--rtol 1e-10] [--atol 1e-12]

Every ``*.json`` file present in both folders is walked recursively and every number compared
with ``|a - b| <= atol + rtol·|b|``; strings, booleans and list lengths must be equal.  Every
``*.csv`` file is compared cell by cell the same way (cells that parse as numbers) or as text.
Every HDF5 file's datasets are compared the same way (needs h5py).  Files present in only one
folder are listed.  Exit status 0 when everything agrees, 1 otherwise; the largest relative
difference found is printed either way.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np


class Comparison:
    """Running record of the differences found."""

    def __init__(self, rtol: float, atol: float):
        self.rtol, self.atol = rtol, atol
        self.problems: list[str] = []
        self.largest = (0.0, "")
        self.values = 0

    def number(self, a: float, b: float, where: str) -> None:
        self.values += 1
        if math.isnan(a) and math.isnan(b):
            return
        if a == b:
            return
        diff = abs(a - b)
        rel = diff / max(abs(b), 1e-300)
        if rel > self.largest[0]:
            self.largest = (rel, where)
        if not diff <= self.atol + self.rtol * abs(b):
            self.problems.append(f"{where}: {a!r} vs {b!r} (rel {rel:.2e})")

    def text(self, a: str, b: str, where: str) -> None:
        self.values += 1
        if a != b:
            self.problems.append(f"{where}: {a!r} vs {b!r}")

    def tree(self, a, b, where: str) -> None:
        if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
            if a != b:
                self.problems.append(f"{where}: {a!r} vs {b!r}")
        elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
            self.number(float(a), float(b), where)
        elif isinstance(a, str) and isinstance(b, str):
            self.cell(a, b, where)
        elif isinstance(a, dict) and isinstance(b, dict):
            for key in sorted(set(a) | set(b)):
                if key not in a or key not in b:
                    self.problems.append(f"{where}/{key}: only in {'after' if key in b else 'before'}")
                else:
                    self.tree(a[key], b[key], f"{where}/{key}")
        elif isinstance(a, list) and isinstance(b, list):
            if len(a) != len(b):
                self.problems.append(f"{where}: length {len(a)} vs {len(b)}")
            for i, (x, y) in enumerate(zip(a, b)):
                self.tree(x, y, f"{where}[{i}]")
        else:
            self.problems.append(f"{where}: {type(a).__name__} vs {type(b).__name__}")

    def cell(self, a: str, b: str, where: str) -> None:
        try:
            x, y = float(a), float(b)
        except ValueError:
            self.text(a, b, where)
        else:
            self.number(x, y, where)

    def arrays(self, a: np.ndarray, b: np.ndarray, where: str) -> None:
        if a.shape != b.shape:
            self.problems.append(f"{where}: shape {a.shape} vs {b.shape}")
            return
        if a.dtype.kind in "fc" or b.dtype.kind in "fc":
            a, b = np.asarray(a, complex).ravel(), np.asarray(b, complex).ravel()
            self.values += a.size
            diff = np.abs(a - b)
            scale = np.abs(b)
            rel = np.where(diff > 0, diff / np.maximum(scale, 1e-300), 0.0)
            if rel.size and rel.max() > self.largest[0]:
                self.largest = (float(rel.max()), where)
            bad = ~(diff <= self.atol + self.rtol * scale) & ~(np.isnan(a) & np.isnan(b))
            if bad.any():
                self.problems.append(f"{where}: {int(bad.sum())} of {a.size} values differ (max rel {rel.max():.2e})")
        elif not np.array_equal(a, b):
            self.problems.append(f"{where}: values differ")


def compare_folders(before: Path, after: Path, rtol: float = 1e-10, atol: float = 1e-12) -> Comparison:
    """Compare every JSON, CSV and HDF5 file the two folders share (recursively)."""
    result = Comparison(rtol, atol)
    names_a = {p.relative_to(before) for p in before.rglob("*") if p.is_file()}
    names_b = {p.relative_to(after) for p in after.rglob("*") if p.is_file()}
    for name in sorted(names_a ^ names_b):
        if name.suffix in (".json", ".csv", ".h5"):
            result.problems.append(f"{name}: only in {'after' if name in names_b else 'before'}")
    for name in sorted(names_a & names_b):
        a, b = before / name, after / name
        if name.suffix == ".json":
            result.tree(json.loads(a.read_text()), json.loads(b.read_text()), str(name))
        elif name.suffix == ".csv":
            rows_a = list(csv.reader(a.read_text().splitlines()))
            rows_b = list(csv.reader(b.read_text().splitlines()))
            if len(rows_a) != len(rows_b):
                result.problems.append(f"{name}: {len(rows_a)} vs {len(rows_b)} rows")
            for i, (ra, rb) in enumerate(zip(rows_a, rows_b)):
                if len(ra) != len(rb):
                    result.problems.append(f"{name}:{i + 1}: {len(ra)} vs {len(rb)} cells")
                for j, (x, y) in enumerate(zip(ra, rb)):
                    result.cell(x, y, f"{name}:{i + 1}:{j + 1}")
        elif name.suffix == ".h5":
            import h5py

            with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
                keys_a, keys_b = [], []
                fa.visit(lambda k: keys_a.append(k) if isinstance(fa[k], h5py.Dataset) else None)
                fb.visit(lambda k: keys_b.append(k) if isinstance(fb[k], h5py.Dataset) else None)
                for key in sorted(set(keys_a) ^ set(keys_b)):
                    result.problems.append(f"{name}/{key}: only in one file")
                for key in sorted(set(keys_a) & set(keys_b)):
                    result.arrays(np.asarray(fa[key][()]), np.asarray(fb[key][()]), f"{name}/{key}")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--rtol", type=float, default=1e-10)
    parser.add_argument("--atol", type=float, default=1e-12)
    args = parser.parse_args(argv)
    result = compare_folders(args.before, args.after, args.rtol, args.atol)
    for line in result.problems[:50]:
        print(line)
    if len(result.problems) > 50:
        print(f"... and {len(result.problems) - 50} more")
    rel, where = result.largest
    print(f"{result.values} values compared; largest relative difference {rel:.3g}"
          + (f" ({where})" if where else "") + f"; {len(result.problems)} beyond rtol {args.rtol:g}")
    return 0 if not result.problems else 1


if __name__ == "__main__":
    sys.exit(main())
