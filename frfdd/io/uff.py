"""Measured FRFs as UFF dataset 58 (ASCII and binary 58b), read and written through pyuff.

Mapping to frfdd:

* DOF: UFF node → frfdd node (identity, or a ``node_map``); UFF direction 1…6 → ``ux uy uz
  rx ry rz``, a negative direction flips the sign of the data;
* function type 4 (FRF) becomes an :class:`~frfdd.FRF` entry, function type 6 (coherence)
  the coherence of a :class:`~frfdd.measure.MeasuredFRF`;
* the ordinate's specific data type gives the quantity: 8 displacement → receptance,
  11 velocity → mobility, 12 acceleration → accelerance (denominator 13, force);
* the abscissa (Hz) must be the same in every dataset — different grids are refused; use
  :func:`resample` explicitly.

Binary double-precision files written here round-trip exactly (frequencies included: they are
stored per line).  ASCII ones keep 12 significant digits of the data but only 6 of each
frequency (E13.5), and an even abscissa is described by a six-digit increment; so grids read
from files are compared line by line to a thousandth of the line spacing (:func:`same_lines`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from frfdd.dofs import COMPONENTS, format_dof
from frfdd.dynamics.response import FRF
from frfdd.errors import FrequencyGridError, FrfddError
from frfdd.measure import MeasuredFRF

__all__ = ["read_uff", "write_uff", "resample", "same_lines", "UFFError", "QUANTITY_CODES"]

#: UFF ordinate specific data type of each quantity (the denominator is 13, excitation force).
QUANTITY_CODES = {"receptance": 8, "mobility": 11, "accelerance": 12}
_CODE_QUANTITY = {v: k for k, v in QUANTITY_CODES.items()}
FRF_FUNCTION, COHERENCE_FUNCTION = 4, 6


class UFFError(FrfddError, ValueError):
    """A UFF file that cannot be used: wrong dataset types, missing FRFs, inconsistent data."""


def _pyuff():
    try:
        import pyuff
    except ImportError:
        raise UFFError("UFF files need the optional extra: pip install 'frfdd[uff]'") from None
    return pyuff


def _direction(comp: str) -> int:
    return COMPONENTS.index(comp) + 1


def write_uff(frf: FRF, path: str | Path, *, binary: bool = False, coherence: np.ndarray | None = None,
              node_map: Mapping[int, int] | None = None, overwrite: bool = False) -> Path:
    """Write every FRF of ``frf`` (and optionally the coherence per output) as dataset 58 records.

    Parameters
    ----------
    frf
        The FRFs; their frequencies become an even or uneven abscissa in Hz.
    path
        File to write (``.uff``/``.unv``).
    binary
        Binary 58b (double precision, exact) instead of ASCII.
    coherence
        ``(n_freq, n_out)`` multiple coherence, written as function type 6 against input 1.
    node_map
        frfdd node → UFF node (default: the same numbers).
    overwrite
        Replace an existing file (otherwise it is an error).
    """
    pyuff = _pyuff()
    path = Path(path)
    if path.exists():
        if not overwrite:
            raise UFFError(f"{path} exists; pass overwrite=True to replace it")
        path.unlink()
    node_map = dict(node_map or {})
    freqs = frf.freqs
    # Record 7 holds the abscissa start and increment as E13.5 text (six digits, in 58b too), so
    # every line's frequency is stored with its value instead (an uneven abscissa): exact in 58b,
    # six digits in ASCII.
    common = dict(binary=int(binary), ord_data_type=6, abscissa_spacing=0, abscissa_spec_data_type=18,
                  abscissa_axis_units_lab="Hz", orddenom_spec_data_type=13, x=freqs)
    records = []
    for o, (out_node, out_comp) in enumerate(frf.outputs):
        for i, (in_node, in_comp) in enumerate(frf.inputs):
            records.append(pyuff.prepare_58(
                id1=f"FRF {format_dof((out_node, out_comp))} / {format_dof((in_node, in_comp))}",
                id2=f"frfdd {frf.quantity}", func_type=FRF_FUNCTION,
                rsp_node=node_map.get(out_node, out_node), rsp_dir=_direction(out_comp),
                ref_node=node_map.get(in_node, in_node), ref_dir=_direction(in_comp),
                ordinate_spec_data_type=QUANTITY_CODES[frf.quantity], data=frf.data[:, o, i], **common))
    if coherence is not None:
        coherence = np.asarray(coherence, dtype=float)
        if coherence.shape != (freqs.size, len(frf.outputs)):
            raise UFFError(f"coherence has shape {coherence.shape}, expected {(freqs.size, len(frf.outputs))}")
        in_node, in_comp = frf.inputs[0]
        for o, (out_node, out_comp) in enumerate(frf.outputs):
            records.append(pyuff.prepare_58(
                id1=f"coherence {format_dof((out_node, out_comp))}", func_type=COHERENCE_FUNCTION,
                rsp_node=node_map.get(out_node, out_node), rsp_dir=_direction(out_comp),
                ref_node=node_map.get(in_node, in_node), ref_dir=_direction(in_comp),
                ordinate_spec_data_type=0, data=coherence[:, o].astype(complex), **common))
    uff = pyuff.UFF(str(path))
    uff.write_sets(records, mode="add")
    return path


def _files(paths: str | Path | Iterable[str | Path]) -> list[Path]:
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[Path] = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            out.extend(sorted(q for q in p.iterdir() if q.suffix.lower() in (".uff", ".unv")))
        elif p.exists():
            out.append(p)
        else:
            raise UFFError(f"{p} does not exist")
    if not out:
        raise UFFError(f"no .uff or .unv files in {list(map(str, paths))}")
    return out


def read_uff(paths: str | Path | Iterable[str | Path], *, node_map: Mapping[int, int] | None = None
             ) -> MeasuredFRF:
    """Read FRFs (function type 4) and coherences (type 6) of dataset 58 from one or several files.

    Parameters
    ----------
    paths
        A file, a folder (every ``.uff``/``.unv`` in it) or a list of them: one measured set.
    node_map
        UFF node → frfdd node (default: the same numbers).

    Returns
    -------
    MeasuredFRF
        Outputs and inputs in order of first appearance; coherence 1 where the files hold none.
    """
    pyuff = _pyuff()
    node_map = dict(node_map or {})
    frfs: dict[tuple[tuple[int, str], tuple[int, str]], np.ndarray] = {}
    coherences: dict[tuple[int, str], np.ndarray] = {}
    grid: np.ndarray | None = None
    grid_source = ""
    quantity = None
    seen_types: set[int] = set()
    for path in _files(paths):
        try:
            uff = pyuff.UFF(str(path))
            types = [int(t) for t in uff.get_set_types()]
        except Exception as error:  # pyuff raises bare Exceptions on malformed files
            raise UFFError(f"{path}: not a readable UFF file ({error})") from None
        seen_types.update(types)
        indices = [k for k, t in enumerate(types) if t == 58]
        for k in indices:
            record = uff.read_sets(k)
            func = int(record.get("func_type", 0))
            x = np.asarray(record["x"], dtype=float)
            data = np.asarray(record["data"])
            for what, values in (("abscissa", x), ("data", data)):
                if not np.all(np.isfinite(values)):
                    raise UFFError(f"{path}, dataset {k}: {np.count_nonzero(~np.isfinite(values))} NaN or infinite "
                                   f"values in its {what}")
            if grid is None:
                grid, grid_source = x, f"{path}, dataset {k}"
            elif not same_lines(x, grid):
                raise FrequencyGridError(
                    f"{path}, dataset {k}: abscissa ({x.size} lines {x[0]:g}–{x[-1]:g} Hz) differs from {grid_source} "
                    f"({grid.size} lines {grid[0]:g}–{grid[-1]:g} Hz); resample explicitly with frfdd.io.resample")
            out = _dof(record["rsp_node"], record["rsp_dir"], node_map, path, k)
            ref = _dof(record["ref_node"], record["ref_dir"], node_map, path, k)
            sign = np.sign(record["rsp_dir"]) * np.sign(record["ref_dir"])
            if func == FRF_FUNCTION:
                q = _CODE_QUANTITY.get(int(record.get("ordinate_spec_data_type", 12)))
                if q is None:
                    raise UFFError(f"{path}, dataset {k}: ordinate data type {record.get('ordinate_spec_data_type')} "
                                   f"is not displacement (8), velocity (11) or acceleration (12)")
                if quantity is not None and q != quantity:
                    raise UFFError(f"{path}, dataset {k}: {q} among {quantity} FRFs; convert them to one quantity")
                quantity = q
                frfs[(out, ref)] = sign * data.astype(complex)
            elif func == COHERENCE_FUNCTION:
                coherences[out] = np.real(data).astype(float)
    if not frfs:
        found = sorted(seen_types)
        raise UFFError(f"no FRF (dataset 58, function type 4) in {list(map(str, _files(paths)))}; "
                       f"dataset types found: {found}")
    outputs = list(dict.fromkeys(o for o, _ in frfs))
    inputs = list(dict.fromkeys(i for _, i in frfs))
    missing = [(format_dof(o), format_dof(i)) for o in outputs for i in inputs if (o, i) not in frfs]
    if missing:
        raise UFFError(f"incomplete FRF matrix: missing {missing[:6]}{'…' if len(missing) > 6 else ''}")
    data = np.stack([np.stack([frfs[(o, i)] for i in inputs], axis=-1) for o in outputs], axis=1)
    coherence = np.stack([coherences.get(o, np.ones(grid.size)) for o in outputs], axis=1)
    return MeasuredFRF(FRF(grid, data, outputs, inputs, quantity), coherence, meta={
        "files": [str(p) for p in _files(paths)], "coherence_given": sorted(format_dof(o) for o in coherences)})


def _dof(node, direction, node_map, path, k) -> tuple[int, str]:
    direction = int(direction)
    if not 1 <= abs(direction) <= 6:
        raise UFFError(f"{path}, dataset {k}: direction {direction} is not ±1…±6 (x, y, z, rx, ry, rz)")
    node = int(node)
    return (node_map.get(node, node), COMPONENTS[abs(direction) - 1])


def same_lines(a: np.ndarray, b: np.ndarray, fraction: float = 1e-3) -> bool:
    """Whether two grids are the same lines: equal counts, each within ``fraction`` of the line spacing.

    ASCII UFF stores frequencies to six digits (pyuff's E13.5), so a grid read back differs from
    the written one in the last digits; a different grid differs by a good part of a spacing.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size != b.size:
        return False
    spacing = np.min(np.diff(b)) if b.size > 1 else max(abs(b[0]), 1.0)
    return bool(np.max(np.abs(a - b)) <= fraction * spacing)


def resample(frf: FRF, freqs: Sequence[float]) -> FRF:
    """FRFs on another grid (Hz) by linear interpolation of real and imaginary parts (explicitly, never silently).

    The new lines must lie within the old band.
    """
    new = np.asarray(freqs, dtype=float)
    if new.min() < frf.freqs[0] - 1e-12 or new.max() > frf.freqs[-1] + 1e-12:
        raise FrequencyGridError(f"cannot resample to {new.min():g}–{new.max():g} Hz outside the measured "
                                 f"{frf.freqs[0]:g}–{frf.freqs[-1]:g} Hz")
    flat = frf.data.reshape(frf.freqs.size, -1)
    out = np.stack([np.interp(new, frf.freqs, flat[:, j].real) + 1j * np.interp(new, frf.freqs, flat[:, j].imag)
                    for j in range(flat.shape[1])], axis=1)
    return FRF(new, out.reshape(new.size, *frf.data.shape[1:]), frf.outputs, frf.inputs, frf.quantity)
