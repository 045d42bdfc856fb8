"""CSV export of FRFs and modal tables (accuracy tables come from :func:`frfdd.studies.tables.write_table`)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from frfdd.dofs import format_dof
from frfdd.dynamics.modes import Modes
from frfdd.dynamics.response import FRF

__all__ = ["write_frf_csv", "write_modes_csv"]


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
