"""Tables out: CSV of FRFs and modal tables, and result tables as Markdown and CSV (the studies' reports)."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from frfdd.dofs import format_dof
from frfdd.dynamics.modes import Modes
from frfdd.dynamics.response import FRF

__all__ = ["write_frf_csv", "write_modes_csv", "write_table", "write_rows_csv", "markdown_table"]


def write_frf_csv(frf: FRF, path: str | Path) -> Path:
    """One row per line: ``freq_hz`` then ``re`` and ``im`` of every FRF (``H(out,in)``), full precision."""
    path = Path(path)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        header = ["freq_hz"]
        for o in frf.outputs:
            for i in frf.inputs:
                label = f"H({format_dof(o)};{format_dof(i)})"
                header += [f"{label} re", f"{label} im"]
        writer.writerow(header)
        flat = frf.data.reshape(frf.freqs.size, -1)
        for f, row in zip(frf.freqs, flat):
            values = np.column_stack([row.real, row.imag]).ravel()
            writer.writerow([repr(float(f))] + [repr(float(v)) for v in values])
    return path


def write_modes_csv(modes: Modes, path: str | Path, dofs=None) -> Path:
    """Mode table: frequency (Hz), rigid flag, and the shape at ``dofs`` (default: all DOFs)."""
    path = Path(path)
    labels = [format_dof(d) for d in (dofs if dofs is not None else modes.dofs)]
    shapes = modes.at(labels)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["mode", "freq_hz", "rigid"] + labels)
        for k in range(modes.n_modes):
            writer.writerow([k + 1, repr(float(modes.freqs[k])), int(modes.rigid[k])]
                            + [repr(float(v)) for v in shapes[:, k]])
    return path


def _text(value, digits: int) -> str:
    if isinstance(value, float):
        if value != 0.0 and not 1e-3 <= abs(value) < 1e6:
            return f"{value:.{digits}e}"
        return f"{value:.{digits}f}"
    return str(value)


def markdown_table(rows: Sequence[dict], digits: int = 4) -> str:
    """A GitHub-flavoured Markdown table of dict rows (keys of the first row are the columns)."""
    if not rows:
        return "(no rows)\n"
    columns = list(rows[0])
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_text(row.get(c, ""), digits) for c in columns) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_rows_csv(rows: Sequence[dict], path: str | Path) -> Path:
    """Write ``rows`` (dicts with the same keys) to the CSV file ``path``, full precision."""
    path = Path(path)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]) if rows else [])
        writer.writeheader()
        writer.writerows(rows)
    return path


def write_table(rows: Sequence[dict], stem: str | Path, title: str = "", digits: int = 4) -> tuple[Path, Path]:
    """Write ``stem.csv`` (full precision) and ``stem.md`` (rounded); returns both paths."""
    stem = Path(stem)
    csv_path, md_path = write_rows_csv(rows, stem.with_suffix(".csv")), stem.with_suffix(".md")
    header = f"# {title}\n\n" if title else ""
    md_path.write_text(header + markdown_table(rows, digits))
    return csv_path, md_path
