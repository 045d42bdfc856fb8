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

Units (read by :func:`read_uff`): the ordinate's unit labels (records 9 and 10,
``ordinate_axis_units_lab`` over ``orddenom_axis_units_lab``, or one label ``"g/N"``) state the
quantity and the unit; non-SI units are converted to SI (g = 9.80665 m/s², mm, cm, µm, in, ft,
lbf, kgf, kN, deg; see ``VALID_UNITS``), others are refused.  Without labels the length and force
factors of a units dataset 164 earlier in the file are applied; a file that states neither is
taken to be SI, as before.  A label contradicting the specific data type, the response or
reference direction (translation/rotation) or the ``quantity`` asked for is refused.  The
abscissa must be frequency (Hz; kHz and rad/s labels are converted) and strictly increasing; FRF
values must be finite and non-zero; an FRF given twice or a missing one is an error.

Nothing is dropped silently: a file that ends inside a dataset (its last ``    -1`` line opens a
record that is never closed: a cut or truncated file) is an error naming the file and the record,
and every dataset 58 record that is read and not used (another function type, an FRF outside
``expected``, a coherence without its FRFs) is named in a :class:`~frfdd.errors.FrfddWarning`, or refused with
``strict=True``.

Binary double-precision files written here round-trip exactly (frequencies included: they are
stored per line).  ASCII ones keep 12 significant digits of the data but only 6 of each
frequency (E13.5), and an even abscissa is described by a six-digit increment; so grids read
from files are compared line by line to a thousandth of the line spacing (:func:`same_lines`).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frfdd.dofs import COMPONENTS, format_dof
from frfdd.dynamics.response import FRF, resample, same_lines  # noqa: F401  (resample: public as frfdd.io.resample)
from frfdd.errors import FrequencyGridError, FrfddWarning
from frfdd.io.uff_units import (
    QUANTITY_CODES,
    VALID_UNITS,
    UFFError,
    _abscissa_factor,
    _ordinate,
    _Units164,
    _units_164,
)
from frfdd.measure import MeasuredFRF

__all__ = ["read_uff", "write_uff", "resample", "same_lines", "UFFError", "QUANTITY_CODES", "VALID_UNITS",
           "FUNCTION_TYPES"]

FRF_FUNCTION, COHERENCE_FUNCTION = 4, 6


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


_DELIMITER = b"    -1"


def _delimiters(data: bytes) -> list[int]:
    """Offsets of the ``    -1`` lines that open and close datasets (pyuff's rule: the tag ends its line,
    or is followed by blanks to column 80)."""
    found, at, size = [], -1, len(data)
    while (at := data.find(_DELIMITER, at + 1)) != -1:
        end = at + len(_DELIMITER)
        if end == size or data[end] in (10, 13) or (end + 74 < size and data[end:at + 80] == b" " * 74):
            found.append(at)
    return found


def _check_complete(path: Path) -> None:
    """Refuse a file that ends inside a dataset (cut or truncated): pyuff would drop the fragment silently."""
    try:
        data = path.read_bytes()
    except OSError as error:
        raise UFFError(f"{path} cannot be read: {error.strerror or error}") from None
    tags = _delimiters(data)
    if not tags:
        if data.strip():
            raise UFFError(f"{path}: not a readable UFF file (no dataset delimiter line '    -1' in it)")
        return
    if len(tags) % 2:
        start, k = tags[-1], len(tags) // 2
        line = data.count(b"\n", 0, start) + 1
        head = data[start:].splitlines()[1:2]
        kind = f" (dataset type {head[0][:6].decode('latin-1').strip()})" if head and head[0][:6].strip() else ""
        raise UFFError(f"{path}: the file ends inside dataset {k}{kind}, record {k + 1} of the file (opened at line "
                       f"{line}, never closed by a '    -1' line): the file is truncated; write it again, or remove "
                       f"the unfinished record")
    tail = data[tags[-1]:].split(b"\n", 1)
    if len(tail) > 1 and tail[1].strip():
        line = data.count(b"\n", 0, tags[-1]) + 2
        raise UFFError(f"{path}: text after the last dataset (from line {line}) is not inside a dataset (no opening "
                       f"'    -1' line): the file is damaged; remove that text or write the file again")


@dataclass
class _Scan:
    """What a scan of dataset 58 records saw besides the records it yielded (``unused``: records read
    and left out, with why)."""

    files: list[Path]
    seen_types: set[int] = field(default_factory=set)
    other_functions: dict[int, int] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    unused: list[str] = field(default_factory=list)

    def report_unused(self, strict: bool) -> None:
        """Warn about every record read and not used (``skipped`` and ``unused``), or, if ``strict``, refuse them.

        Raises
        ------
        UFFError
            Under ``strict``, naming the records.
        """
        records = self.skipped + self.unused
        if not records:
            return
        listed = "; ".join(records[:10]) + (f"; … ({len(records)} in all)" if len(records) > 10 else "")
        message = f"{len(records)} dataset 58 record(s) read but not used: {listed}"
        if strict:
            raise UFFError(f"{message} (strict=True refuses records that are not used: remove them from the files, "
                           f"or read without strict)")
        warnings.warn(message, FrfddWarning, stacklevel=3)

    def nothing_found(self, wanted: str, hint: str = "") -> UFFError:
        """The error for files that hold no record of the ``wanted`` kind, saying what they hold."""
        functions = ", ".join(f"{f} ({_function_name(f)}) ×{n}" for f, n in sorted(self.other_functions.items()))
        held = f"; its dataset 58 records hold function types {functions}" if functions else ""
        return UFFError(f"no {wanted} in {list(map(str, self.files))}; dataset types found: "
                        f"{sorted(self.seen_types)}{held}{hint}")


def _records(scan: _Scan, functions: tuple[int, ...]):
    """Yield ``(where, record, units)`` for every dataset 58 record of the given function types in the
    scanned files (the units of the latest dataset 164 before it in its file, or ``None``); other
    records are counted and listed in ``scan``."""
    pyuff = _pyuff()
    for path in scan.files:
        _check_complete(path)
        try:
            uff = pyuff.UFF(str(path))
            types = [int(t) for t in uff.get_set_types()]
        except Exception as error:  # pyuff raises bare Exceptions on malformed files
            raise UFFError(f"{path}: not a readable UFF file ({error})") from None
        scan.seen_types.update(types)
        units: _Units164 | None = None
        for k, set_type in enumerate(types):
            if set_type not in (58, 164):
                continue
            record = _read_record(uff, path, k)
            if set_type == 164:
                units = _units_164(record, path, k)
                continue
            where = f"{path}, dataset {k}"
            func = int(record.get("func_type", 0))
            if func not in functions:
                scan.other_functions[func] = scan.other_functions.get(func, 0) + 1
                scan.skipped.append(f"{where}: function type {func} ({_function_name(func)})")
                continue
            yield where, record, units


def read_uff(paths: str | Path | Iterable[str | Path], *, node_map: Mapping[int, int] | None = None,
             quantity: str | None = None, expected=None, strict: bool = False) -> MeasuredFRF:
    """Read FRFs (function type 4) and coherences (type 6) of dataset 58 from one or several files.

    Every FRF is checked before it is used (see the module notes on units): its quantity and unit,
    an increasing frequency abscissa, finite non-zero values, no FRF twice, a complete output ×
    input matrix.  A file that ends inside a dataset (cut, truncated) is refused.  Every dataset 58
    record that is read and not used is reported — a :class:`~frfdd.errors.FrfddWarning` naming the records, or an
    error under ``strict``: records of other function types (time responses, spectra, …; listed in
    ``meta["skipped"]``), FRFs outside ``expected`` and coherences of outputs without FRFs or given
    twice (listed in ``meta["unused"]``).

    Parameters
    ----------
    paths
        A file, a folder (every ``.uff``/``.unv`` in it) or a list of them: one measured set.
    node_map
        UFF node → frfdd node (default: the same numbers).
    quantity
        The quantity expected (``"receptance"``, ``"mobility"`` or ``"accelerance"``): a file
        stating another one is refused, and it is used for FRFs whose file states none
        (ordinate specific data type 0 or 1 and no unit label).  Default: what the files state.
    expected
        The FRFs that will be used: ``(output, input)`` DOF pairs, or an object with ``outputs``
        and ``inputs`` (a :class:`~frfdd.catalogue.Catalogue`, a detector: all their pairs).  FRF
        records outside them (after ``node_map``) are left out and reported.  Default: every FRF.
    strict
        Refuse records that are read and not used (instead of a warning).

    Returns
    -------
    MeasuredFRF
        Outputs and inputs in order of first appearance, values in SI units; coherence 1 where the
        files hold none.

    Raises
    ------
    UFFError
        A file that pyuff cannot read, a unit or quantity that cannot be used, a duplicate or missing
        FRF, a non-increasing abscissa, a value exactly 0, a file that ends inside a dataset, no FRF
        among ``expected``, records not used under ``strict``; each message names the file and dataset.
    FrequencyGridError
        Datasets on different frequency lines.
    """
    if quantity is not None and quantity not in QUANTITY_CODES:
        raise UFFError(f"quantity must be one of {sorted(QUANTITY_CODES)} or None, got {quantity!r}")
    node_map = dict(node_map or {})
    wanted = _expected_pairs(expected)
    scan = _Scan(_files(paths))
    frfs: dict[tuple[tuple[int, str], tuple[int, str]], np.ndarray] = {}
    sources: dict[tuple[tuple[int, str], tuple[int, str]], str] = {}
    coherences: dict[tuple[int, str], np.ndarray] = {}
    coherence_sources: dict[tuple[int, str], str] = {}
    grid: np.ndarray | None = None
    grid_source = ""
    found_quantity: str | None = None
    quantity_source = ""
    for where, record, units in _records(scan, (FRF_FUNCTION, COHERENCE_FUNCTION)):
        func = int(record.get("func_type", 0))
        try:
            x = np.asarray(record["x"], dtype=float) * _abscissa_factor(record, where)
            data = np.asarray(record["data"])
            rsp_dir, ref_dir = int(record["rsp_dir"]), int(record["ref_dir"])
            out = _dof(record["rsp_node"], rsp_dir, node_map, where, "response")
            ref = _dof(record["ref_node"], ref_dir, node_map, where, "reference")
        except KeyError as error:
            raise UFFError(f"{where}: dataset 58 without the field {error}") from None
        for what, values in (("abscissa", x), ("data", data)):
            if not np.all(np.isfinite(values)):
                raise UFFError(f"{where}: {np.count_nonzero(~np.isfinite(values))} NaN or infinite "
                               f"values in its {what}")
        _check_abscissa(x, where)
        if grid is None:
            grid, grid_source = x, where
        elif not same_lines(x, grid):
            raise FrequencyGridError(
                f"{where}: abscissa ({x.size} lines {x[0]:g}–{x[-1]:g} Hz) differs from {grid_source} "
                f"({grid.size} lines {grid[0]:g}–{grid[-1]:g} Hz); resample explicitly with frfdd.io.resample")
        sign = np.sign(rsp_dir) * np.sign(ref_dir)
        if func == COHERENCE_FUNCTION:
            if out in coherences:
                scan.unused.append(f"{where} (coherence {format_dof(out)}): a second coherence of this output "
                                   f"(the first, in {coherence_sources[out]}, is used)")
                continue
            coherences[out] = np.real(data).astype(float)
            coherence_sources[out] = where
            continue
        label = f"FRF {format_dof(out)} / {format_dof(ref)}"
        if wanted is not None and (format_dof(out), format_dof(ref)) not in wanted:
            scan.unused.append(f"{where} ({label}): not among the {len(wanted)} FRFs expected")
            continue
        q, factor = _ordinate(record, out, ref, units, quantity, f"{where} ({label})")
        if found_quantity is not None and q != found_quantity:
            raise UFFError(f"{where} ({label}): {q} among {found_quantity} FRFs (first in {quantity_source}); "
                           f"convert them to one quantity")
        if found_quantity is None:
            found_quantity, quantity_source = q, where
        zeros = np.flatnonzero(data == 0)
        if zeros.size:
            j = int(zeros[0])
            more = f" (and {zeros.size - 1} more lines)" if zeros.size > 1 else ""
            raise UFFError(f"{where} ({label}): value exactly 0 at line {j} ({x[j]:g} Hz){more}; frfdd's "
                           f"log-magnitude features need non-zero FRF values — remove that line (e.g. a 0 Hz "
                           f"line) from the set, or the whole band, before reading")
        if (out, ref) in frfs:
            raise UFFError(f"duplicate {label} (response {format_dof(out)}, reference {format_dof(ref)}): "
                           f"in {sources[(out, ref)]} and in {where}; keep one of them")
        frfs[(out, ref)] = sign * factor * data.astype(complex)
        sources[(out, ref)] = where
    if not frfs and wanted is not None and scan.unused:
        shown = ", ".join(f"{o}/{i}" for o, i in sorted(wanted)[:8]) + (" …" if len(wanted) > 8 else "")
        raise UFFError(f"none of the FRFs in {list(map(str, scan.files))} is among the {len(wanted)} expected "
                       f"({shown}): {'; '.join(scan.unused[:4])}{' …' if len(scan.unused) > 4 else ''} "
                       f"(a node_map maps the file's node numbers to the model's)")
    if not frfs:
        hint = " (time histories are read by frfdd.io.read_uff_time)" if 1 in scan.other_functions else ""
        raise scan.nothing_found("FRF (dataset 58, function type 4)", hint)
    outputs = list(dict.fromkeys(o for o, _ in frfs))
    inputs = list(dict.fromkeys(i for _, i in frfs))
    for out, where in coherence_sources.items():
        if out not in outputs:
            scan.unused.append(f"{where} (coherence {format_dof(out)}): no FRF has this output")
    missing = [f"{format_dof(o)} / {format_dof(i)}" for o in outputs for i in inputs if (o, i) not in frfs]
    if missing:
        shown = ", ".join(missing[:12]) + (f", … ({len(missing)} in all)" if len(missing) > 12 else "")
        raise UFFError(f"incomplete FRF matrix ({len(outputs)} outputs × {len(inputs)} inputs, {len(frfs)} FRFs "
                       f"in {list(map(str, scan.files))}): missing response / reference {shown}")
    assert grid is not None and found_quantity is not None
    scan.report_unused(strict)
    data = np.stack([np.stack([frfs[(o, i)] for i in inputs], axis=-1) for o in outputs], axis=1)
    coherence = np.stack([coherences.get(o, np.ones(grid.size)) for o in outputs], axis=1)
    return MeasuredFRF(FRF(grid, data, outputs, inputs, found_quantity), coherence, meta={
        "files": [str(p) for p in scan.files], "coherence_given": sorted(format_dof(o) for o in coherences
                                                                         if o in outputs),
        "skipped": scan.skipped, "unused": scan.unused,
        "sources": {f"{format_dof(o)}/{format_dof(i)}": where for (o, i), where in sources.items()}})


def _expected_pairs(expected) -> set[tuple[str, str]] | None:
    """``expected`` of :func:`read_uff` as a set of ``("out", "in")`` labels (``None``: every FRF)."""
    if expected is None:
        return None
    try:
        if hasattr(expected, "outputs") and hasattr(expected, "inputs"):
            return {(format_dof(o), format_dof(i)) for o in expected.outputs for i in expected.inputs}
        pairs = {(format_dof(o), format_dof(i)) for o, i in expected}
    except (TypeError, ValueError):  # (UnknownDofError is a ValueError)
        raise UFFError(f"expected must be (output, input) DOF pairs such as [('4:uy', '8:uy')], or an object with "
                       f"outputs and inputs (a catalogue), got {expected!r}") from None
    if not pairs:
        raise UFFError("expected holds no (output, input) pair; give the FRFs to use, or None for every FRF")
    return pairs


#: Names of dataset 58 function types (record 6, field 1).
FUNCTION_TYPES = {
    0: "general or unknown", 1: "time response", 2: "auto spectrum", 3: "cross spectrum",
    4: "frequency response function", 5: "transmissibility", 6: "coherence", 7: "auto correlation",
    8: "cross correlation", 9: "power spectral density", 10: "energy spectral density",
    11: "probability density function", 12: "spectrum", 13: "cumulative frequency distribution",
    14: "peaks valley", 15: "stress/cycles", 16: "strain/cycles", 17: "orbit", 18: "mode indicator function",
    19: "force pattern", 20: "partial power", 21: "partial coherence", 22: "eigenvalue", 23: "eigenvector",
    24: "shock response spectrum", 25: "finite impulse response filter", 26: "multiple coherence",
    27: "order function"}


def _function_name(func: int) -> str:
    return FUNCTION_TYPES.get(func, "not a dataset 58 function type")


def _read_record(uff, path: Path, k: int) -> dict:
    try:
        return uff.read_sets(k)
    except Exception as error:  # pyuff raises bare Exceptions on malformed records
        raise UFFError(f"{path}, dataset {k}: pyuff cannot read it ({error})") from None


def _dof(node, direction: int, node_map: Mapping[int, int], where: str, role: str,
         record: str = "an FRF or coherence") -> tuple[int, str]:
    """frfdd DOF of a UFF node and direction (``record`` names what the record is, for the messages)."""
    if direction == 0:
        raise UFFError(f"{where}: {role} direction 0 (scalar) in {record}; frfdd DOFs need "
                       f"±1…±6 (x, y, z, rx, ry, rz)")
    if not 1 <= abs(direction) <= 6:
        raise UFFError(f"{where}: {role} direction {direction} is not ±1…±6 (x, y, z, rx, ry, rz)")
    node = int(node)
    return (node_map.get(node, node), COMPONENTS[abs(direction) - 1])


def _check_abscissa(x: np.ndarray, where: str) -> None:
    if x.size == 0:
        raise UFFError(f"{where}: no lines")
    steps = np.diff(x)
    if np.all(steps > 0):
        return
    if x.size > 1 and np.all(steps < 0):
        raise UFFError(f"{where}: abscissa is decreasing ({x[0]:g} → {x[-1]:g} Hz); frfdd needs strictly "
                       f"increasing frequencies — reverse the lines when writing the file")
    j = int(np.flatnonzero(steps <= 0)[0]) + 1
    raise UFFError(f"{where}: abscissa is not strictly increasing: line {j} is {x[j]:g} Hz after "
                   f"{x[j - 1]:g} Hz at line {j - 1}")
