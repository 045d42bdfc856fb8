"""Raw time data from UFF files: force and response time histories (dataset 58, function type 1).

Each dataset 58 record of function type 1 (time response) is one channel, at the record's response
node and direction (record 6 ``rsp_node``, ``rsp_dir``; the reference fields are not used).  The
ordinate (record 9) says what it measures:

* specific data type 13 (excitation force), or a force/moment unit label (``N``, ``kN``, ``lbf``,
  ``kgf``, ``N*m``, ``lbf*in``, …): a **force** channel, an input of H1;
* 8 displacement, 11 velocity, 12 acceleration, or a response unit label (``m``, ``mm/s``,
  ``m/s^2``, ``g``, ``rad/s^2``, …): a **response** channel, whose quantity gives the FRFs'
  (receptance, mobility, accelerance).

Values are converted to SI (N, N·m, m, m/s, m/s², rad, …) with the factors of
``frfdd.io.uff_units``; without a unit label the length and force factors of a units dataset
164 earlier in the file apply, and SI without one.  A negative direction flips the sign.  The
abscissa must be time (specific data type 17, or 0/1; label ``s``, ``ms`` or ``us``), equally
spaced: an even abscissa is read from its start and increment fields, an uneven one must be
uniform to within ``STEP_TOLERANCE`` of a step.  The increment field holds six significant digits
(E13.5, in binary files too), so the sampling rate is the shortest decimal within that precision
of ``1 / increment``: 1024, 2000 or 51200 Hz come back exactly, other rates to six digits.

Checked before anything is returned, each refusal a :class:`~frfdd.errors.UFFError` naming the file,
the dataset and the valid values: units, direction (0, a scalar, is refused: a channel needs a
direction), finite real samples, one sampling rate, length and start for all channels, no channel
twice, at least one force and one response, responses of one quantity; a file that ends inside a
dataset is refused.  Records of other function types are skipped, listed in ``meta["skipped"]``
and reported (a ``UserWarning`` naming them, or an error with ``strict=True``).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frfdd.dofs import COMPONENTS, DofIndex, DofLike, format_dof
from frfdd.dynamics.response import QUANTITIES
from frfdd.errors import TimeDataError, UFFError
from frfdd.io.uff import _direction, _dof, _files, _pyuff, _records, _Scan
from frfdd.io.uff_units import (
    _CODE_QUANTITY,
    _EXCITATION_UNITS,
    _QUANTITY_TIME,
    _RESPONSE_UNITS,
    QUANTITY_CODES,
    _general_exponents,
    _normalise,
    _stated,
    _Units164,
)
from frfdd.measure.data import MeasuredFRF
from frfdd.measure.time_data import _channels, _labels, h1_from_time

__all__ = ["TimeHistories", "read_uff_time", "write_uff_time", "STEP_TOLERANCE", "VALID_TIME_UNITS"]

TIME_FUNCTION = 1  #: dataset 58 function type of a time response
FORCE_CODE = 13  #: ordinate specific data type of an excitation force
TIME_CODE = 17  #: abscissa specific data type of time

#: Largest deviation of an uneven abscissa's sample from a uniform grid, as a fraction of a step.
STEP_TOLERANCE: float = 0.01

VALID_TIME_UNITS = ("force N, kN, lbf, kgf; moment N*m, kN*m, lbf*in, lbf*ft; response m, mm, cm, um, in, ft "
                    "(and /s, /s^2 of each), g; angle rad, mrad, deg (and /s, /s^2)")
_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
_DATA_TYPES = {0: "unknown", 1: "general", 2: "stress", 3: "strain", 5: "temperature", 6: "heat flux",
               8: "displacement", 9: "reaction force", 11: "velocity", 12: "acceleration", 13: "excitation force",
               15: "pressure", 16: "mass", 17: "time", 18: "frequency", 19: "rpm", 20: "order"}
_DIRECTION_NOTE = "a time history (a force or response channel needs a direction)"
_FIXED = ("forces", "responses", "fs", "inputs", "outputs", "quantity", "nperseg")
_H1_SETTINGS = tuple(name for name, p in inspect.signature(h1_from_time).parameters.items()
                     if p.kind is p.KEYWORD_ONLY and name not in _FIXED)


@dataclass(frozen=True, eq=False)
class TimeHistories:
    """Force and response time histories sampled together, in SI units.

    Attributes
    ----------
    forces
        ``(n_samples, n_in)`` forces, N (moments N·m at rotational inputs).
    responses
        ``(n_samples, n_out)`` responses: m, m/s or m/s² according to ``quantity`` (rad, rad/s,
        rad/s² at rotational outputs).
    fs
        Sampling rate, Hz.
    inputs, outputs
        DOF labels of the force and response columns (a :class:`~frfdd.DofIndex` once built).
    quantity
        What the responses measure, as the FRFs it gives: ``"receptance"`` (displacement),
        ``"mobility"`` (velocity) or ``"accelerance"`` (acceleration).
    meta
        Provenance (``files``, ``skipped``, ``start_s``, ``channels``: label → file and dataset).

    Raises
    ------
    TimeDataError
        Arrays that are not 2-D, real and finite, different numbers of samples, labels that do not
        match the columns, fewer than 2 samples, ``fs`` not a positive number, an unknown quantity.
    """

    forces: np.ndarray
    responses: np.ndarray
    fs: float
    inputs: Sequence[DofLike] | DofIndex
    outputs: Sequence[DofLike] | DofIndex
    quantity: str = "accelerance"
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.quantity, str) or self.quantity not in QUANTITIES:
            raise TimeDataError(f"quantity must be one of {sorted(QUANTITIES)}, got {self.quantity!r}")
        unit = {"receptance": "m", "mobility": "m/s"}.get(self.quantity, "m/s²")
        f = np.array(_channels(self.forces, "forces", "N"), dtype=float)
        y = np.array(_channels(self.responses, "responses", unit), dtype=float)
        inputs = _labels(self.inputs, f.shape[1], "inputs", "forces", f.shape)
        outputs = _labels(self.outputs, y.shape[1], "outputs", "responses", y.shape)
        if f.shape[0] != y.shape[0]:
            raise TimeDataError(f"forces have {f.shape[0]} samples but responses {y.shape[0]}; both must be sampled "
                                f"together, (n_samples, n_channels) with the same n_samples")
        if f.shape[0] < 2 or f.shape[1] == 0 or y.shape[1] == 0:
            raise TimeDataError(f"time histories need at least 2 samples, one force and one response; got forces "
                                f"{f.shape}, responses {y.shape}")
        fs = self.fs
        if isinstance(fs, bool) or not isinstance(fs, (int, float, np.integer, np.floating)) \
                or not math.isfinite(fs) or fs <= 0:
            raise TimeDataError(f"fs (sampling rate) must be a finite number of Hz > 0, got {fs!r}")
        f.setflags(write=False), y.setflags(write=False)
        for name, value in (("forces", f), ("responses", y), ("fs", float(fs)), ("inputs", inputs),
                            ("outputs", outputs), ("meta", dict(self.meta))):
            object.__setattr__(self, name, value)

    @property
    def n_samples(self) -> int:
        """Samples per channel."""
        return int(self.forces.shape[0])

    def h1(self, nperseg: int, **kwargs) -> MeasuredFRF:
        """H1 FRFs and multiple coherence of these histories (:func:`frfdd.measure.h1_from_time`).

        Parameters
        ----------
        nperseg
            Samples per Welch segment: the resolution is ``fs / nperseg`` Hz.
        **kwargs
            Welch settings of :func:`~frfdd.measure.h1_from_time`: ``window``, ``overlap``,
            ``freqs`` (Hz), ``band`` (Hz), ``detrend``, ``max_condition``.  Forces, responses,
            ``fs``, DOFs and quantity are these histories' own.

        Returns
        -------
        MeasuredFRF
            H1 in the SI unit of ``quantity``, the multiple coherence, ``n_avg`` and the
            settings in ``meta`` (with the files read, if any).
        """
        fixed = sorted(set(kwargs) & set(_FIXED))
        if fixed:
            raise TimeDataError(f"{', '.join(fixed)} come from the time histories; pass only the Welch settings "
                                f"{', '.join(_H1_SETTINGS)}")
        unknown = sorted(set(kwargs) - set(_H1_SETTINGS))
        if unknown:
            raise TimeDataError(f"unknown H1 setting(s) {', '.join(unknown)}; valid: {', '.join(_H1_SETTINGS)}")
        est = h1_from_time(self.forces, self.responses, self.fs, inputs=self.inputs, outputs=self.outputs,
                           nperseg=nperseg, quantity=self.quantity, **kwargs)
        files = {"files": list(self.meta["files"])} if "files" in self.meta else {}
        return MeasuredFRF(est.frf, est.coherence, n_avg=est.n_avg, meta={**est.meta, **files})


@dataclass(frozen=True)
class _Channel:
    kind: str  # "force" or the quantity of a response
    dof: tuple[int, str]
    values: np.ndarray
    fs: float
    start: float
    source: str  # file and dataset

    @property
    def label(self) -> str:
        return f"{'force' if self.kind == 'force' else 'response'} {format_dof(self.dof)}"

    @property
    def where(self) -> str:
        return f"{self.source} ({self.label})"


def read_uff_time(paths: str | Path | Iterable[str | Path], *,
                  node_map: Mapping[int, int] | None = None, strict: bool = False) -> TimeHistories:
    """Read force and response time histories (dataset 58, function type 1) from one or several files.

    See the module notes for what makes a channel a force or a response, the units and the checks.

    Parameters
    ----------
    paths
        A file, a folder (every ``.uff``/``.unv`` in it) or a list of them: one test, every channel
        sampled together.
    node_map
        UFF node → frfdd node (default: the same numbers).
    strict
        Refuse dataset 58 records of other function types (read and not used) instead of warning
        about them.

    Returns
    -------
    TimeHistories
        Forces and responses in SI units, in order of first appearance; ``meta`` holds the files,
        the skipped records (also reported by a ``UserWarning`` that names them), the start time (s)
        and where each channel came from.

    Raises
    ------
    UFFError
        A file pyuff cannot read, a unit, abscissa, direction or value that cannot be used, channels
        that differ in rate, length or start, a channel twice, no force or no response, responses of
        different quantities, no time history at all, a file that ends inside a dataset (truncated),
        records not used under ``strict``; each message names the file and dataset.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> t = np.arange(4096) / 1024.0
    >>> hist = TimeHistories(np.sin(40 * t)[:, None], 0.5 * np.sin(40 * t)[:, None], 1024.0,
    ...                      inputs=["1:uz"], outputs=["2:uz"])
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     back = read_uff_time(write_uff_time(hist, pathlib.Path(folder) / "run.uff", binary=True))
    >>> back.fs, back.inputs.labels, back.outputs.labels, back.quantity
    (1024.0, ['1:uz'], ['2:uz'], 'accelerance')
    """
    node_map = dict(node_map or {})
    scan = _Scan(_files(paths))
    channels = [_channel(record, where, node_map, units) for where, record, units in _records(scan, (TIME_FUNCTION,))]
    if not channels:
        hint = " (FRFs are read by frfdd.io.read_uff)" if 4 in scan.other_functions else ""
        raise scan.nothing_found("time history (dataset 58, function type 1)", hint)
    scan.report_unused(strict)
    return _assemble(channels, scan.files, scan.skipped)


def _assemble(channels: list[_Channel], files: list[Path], skipped: list[str]) -> TimeHistories:
    """Check that the channels form one test and stack them."""
    seen: dict[tuple[bool, tuple[int, str]], _Channel] = {}
    for c in channels:
        if (other := seen.setdefault((c.kind == "force", c.dof), c)) is not c:
            raise UFFError(f"duplicate {c.label}: in {other.where} and in {c.where}; keep one of them")
    first = channels[0]
    _agree(channels, lambda c: float(f"{c.fs:.12g}"), "sampling rate", lambda v: f"{v:g} Hz")
    _agree(channels, lambda c: c.values.size, "number of samples", lambda v: f"{v} samples")
    _agree(channels, lambda c: round(c.start * first.fs), "start time", lambda v: f"{v / first.fs:g} s")
    forces = [c for c in channels if c.kind == "force"]
    responses = [c for c in channels if c.kind != "force"]
    for name, group, other, kinds in (
            ("force", forces, responses, "ordinate specific data type 13 or a unit such as N, lbf, N*m"),
            ("response", responses, forces, "ordinate specific data type 8, 11 or 12 or a unit such as m/s^2, g")):
        if not group:
            raise UFFError(f"no {name} channel ({kinds}) among the {len(channels)} time histories in "
                           f"{list(map(str, files))}, only {', '.join(c.label for c in other[:8])}"
                           f"{' …' if len(other) > 8 else ''}; H1 needs at least one force and one response")
    quantities = {c.kind for c in responses}
    if len(quantities) > 1:
        groups = "; ".join(f"{q}: {_listing([c for c in responses if c.kind == q])}" for q in sorted(quantities))
        raise UFFError(f"responses of different quantities ({groups}); H1 needs responses of one quantity "
                       f"(all displacements, velocities or accelerations) — convert them or read them separately")
    meta = {"files": [str(p) for p in files], "skipped": skipped, "start_s": first.start,
            "channels": {c.label: c.source for c in channels}}
    return TimeHistories(np.column_stack([c.values for c in forces]), np.column_stack([c.values for c in responses]),
                         first.fs, inputs=[c.dof for c in forces], outputs=[c.dof for c in responses],
                         quantity=responses[0].kind, meta=meta)


def _listing(channels: list[_Channel], limit: int = 4) -> str:
    shown = ", ".join(c.where for c in channels[:limit])
    return shown + (f" and {len(channels) - limit} more" if len(channels) > limit else "")


def _agree(channels: list[_Channel], key, what: str, fmt) -> None:
    groups: dict = {}
    for c in channels:
        groups.setdefault(key(c), []).append(c)
    if len(groups) > 1:
        listed = "; ".join(f"{fmt(v)}: {_listing(cs)}" for v, cs in groups.items())
        raise UFFError(f"channels differ in {what} ({listed}); every channel of a test must be sampled together "
                       f"(one rate, one length, one start)")


def _channel(record: dict, where: str, node_map: Mapping[int, int], units: _Units164 | None) -> _Channel:
    """One time-history record as a channel in SI units."""
    try:
        code = int(record.get("ordinate_spec_data_type", 0) or 0)
        label = _stated(record.get("ordinate_axis_units_lab"))
        role = "force" if code == FORCE_CODE or (label is not None and _normalise(label).lower()
                                                  in _EXCITATION_UNITS) else "response"
        direction = int(record["rsp_dir"])
        dof = _dof(record["rsp_node"], direction, node_map, where, role, record=_DIRECTION_NOTE)
        data = np.asarray(record["data"])
    except KeyError as error:
        raise UFFError(f"{where}: dataset 58 without the field {error}") from None
    source, where = where, f"{where} ({role} {format_dof(dof)})"
    kind, factor = _channel_unit(record, dof[1], units, where)
    if np.iscomplexobj(data):
        raise UFFError(f"{where}: complex ordinate (ordinate data type {record.get('ord_data_type')}); a time "
                       f"history is real (ordinate data type 2 or 4)")
    data = data.astype(float)
    bad = ~np.isfinite(data)
    if bad.any():
        raise UFFError(f"{where}: {int(bad.sum())} NaN or infinite samples (first at sample "
                       f"{int(np.flatnonzero(bad)[0])}); every sample must be finite")
    fs, start = _time_axis(record, data.size, where)
    return _Channel(kind, dof, np.sign(direction) * factor * data, fs, start, source)


def _channel_unit(record: dict, comp: str, units: _Units164 | None, where: str) -> tuple[str, float]:
    """("force" or the response quantity, factor to SI) from the ordinate's data type and unit label."""
    code = int(record.get("ordinate_spec_data_type", 0) or 0)
    denom = int(record.get("orddenom_spec_data_type", 0) or 0)
    denom_label = _stated(record.get("orddenom_axis_units_lab"))
    if denom not in (0, 1) or denom_label is not None:
        raise UFFError(f"{where}: a time history has no denominator, but its ordinate denominator states specific "
                       f"data type {denom}{f', unit {denom_label!r}' if denom_label else ''}; valid: 0 and no unit")
    if code == FORCE_CODE:
        code_kind: str | None = "force"
    elif code in _CODE_QUANTITY or code in (0, 1):
        code_kind = _CODE_QUANTITY.get(code)
    else:
        raise UFFError(f"{where}: ordinate specific data type {code} ({_DATA_TYPES.get(code, 'not a UFF type')}) is "
                       f"not excitation force (13), displacement (8), velocity (11), acceleration (12), or "
                       f"unknown/general (0/1) with a unit label; remove the channel or give one of these")
    rotational = comp in COMPONENTS[3:]
    label = _stated(record.get("ordinate_axis_units_lab"))
    if label is not None:
        norm = _normalise(label)
        if norm.lower() in _EXCITATION_UNITS:
            label_rot, factor = _EXCITATION_UNITS[norm.lower()]
            kind = "force"
        elif norm in _RESPONSE_UNITS:
            kind, label_rot, factor = _RESPONSE_UNITS[norm]
        else:
            raise UFFError(f"{where}: ordinate unit {label!r} is not a unit frfdd can convert; valid: "
                           f"{VALID_TIME_UNITS}")
        if code_kind is not None and code_kind != kind:
            raise UFFError(f"{where}: ordinate specific data type {code} ({_DATA_TYPES[code]}) but unit {label!r} "
                           f"is {'a force' if kind == 'force' else 'a response (' + kind + ')'}; the file "
                           f"contradicts itself")
        if label_rot != rotational:
            if kind == "force":
                what, valid = f"a {'moment' if label_rot else 'force'}", \
                    "a moment: N*m, kN*m, lbf*in, lbf*ft" if rotational else "a force: N, kN, lbf, kgf"
            else:
                what, valid = f"{'an angular' if label_rot else 'a translational'} response", \
                    "an angle: rad, mrad, deg (and /s, /s^2)" if rotational else "a length: m, mm, … or g"
            raise UFFError(f"{where}: unit {label!r} is {what} but the direction is {comp}, which needs {valid}")
    elif code_kind is None:
        raise UFFError(f"{where}: the record states neither what it measures (ordinate specific data type {code}) "
                       f"nor a unit label; give specific data type 13 (force), 8, 11 or 12 (response), or a unit: "
                       f"{VALID_TIME_UNITS}")
    else:
        kind, factor = code_kind, 1.0
        if units is not None:  # dataset 164: file value = SI value × factor^exponent
            if kind == "force":  # N, or N·m at a rotational DOF
                factor = 1.0 / (units.force * (units.length if rotational else 1.0))
            else:  # m, m/s, m/s², or rad… (no length) at a rotational DOF
                factor = 1.0 if rotational else 1.0 / units.length
    if code == 1:
        expected = ((1, 1, 0) if rotational else (0, 1, 0)) if kind == "force" else \
            ((0, 0, 0) if rotational else (1, 0, 0))
        _general_exponents(record, "ordinate", (expected,), where, "ordinate",
                           needs=f"a {'moment' if rotational else 'force'}" if kind == "force" else
                           f"an {'angular' if rotational else 'translational'} response")
    return kind, factor


def _time_axis(record: dict, n: int, where: str) -> tuple[float, float]:
    """(sampling rate in Hz, start in s) of an equally spaced time abscissa."""
    code = int(record.get("abscissa_spec_data_type", 0) or 0)
    if code not in (0, 1, TIME_CODE):
        raise UFFError(f"{where}: abscissa specific data type {code} ({_DATA_TYPES.get(code, 'not a UFF type')}) "
                       f"is not time (17) or unknown/general (0/1); a time history needs a time abscissa in s")
    text = _stated(record.get("abscissa_axis_units_lab"))
    factor = 1.0 if text is None else _TIME_UNITS.get(_normalise(text).lower())
    if factor is None:
        raise UFFError(f"{where}: abscissa unit {text!r} is not a time unit ({', '.join(_TIME_UNITS)})")
    if n < 2:
        raise UFFError(f"{where}: {n} sample(s); a time history needs at least 2")
    if int(record.get("abscissa_spacing", 0) or 0) == 1:
        start, inc = float(record.get("abscissa_min", 0.0) or 0.0), float(record.get("abscissa_inc", 0.0) or 0.0)
        if not (math.isfinite(start) and math.isfinite(inc) and inc > 0):
            raise UFFError(f"{where}: even abscissa with start {start:g} and increment {inc:g} {text or 's'}; "
                           f"the increment must be a positive time step")
        half = 0.5 * 10.0 ** (math.floor(math.log10(inc)) - 5)  # the field's six digits (E13.5): ± half a unit
        return _shortest_decimal(1.0 / (inc * factor), 1.0 / ((inc + half) * factor),
                                 1.0 / ((inc - half) * factor)), start * factor
    x = np.asarray(record["x"], dtype=float) * factor
    if x.size != n or not np.all(np.isfinite(x)):
        raise UFFError(f"{where}: abscissa of {x.size} values ({np.count_nonzero(~np.isfinite(x))} NaN or infinite) "
                       f"for {n} samples")
    step = (x[-1] - x[0]) / (n - 1)
    if not step > 0:
        raise UFFError(f"{where}: abscissa is not increasing ({x[0]:g} → {x[-1]:g} s); a time history needs "
                       f"samples in time order")
    deviation = np.abs(x - (x[0] + np.arange(n) * step))
    j = int(np.argmax(deviation))
    if deviation[j] > STEP_TOLERANCE * step:
        raise UFFError(f"{where}: abscissa is not equally spaced: sample {j} is at {x[j]:.9g} s, "
                       f"{deviation[j] / step:.3g} steps from {x[0] + j * step:.9g} s on a uniform step of {step:g} s; "
                       f"a time history needs uniform sampling (within {STEP_TOLERANCE:g} of a step)")
    ascii_digits = 0.0 if record.get("binary") else 5e-6 * float(np.max(np.abs(x)))  # E13.5 per value
    precision = max(1e-12, (2.0 * deviation[j] + ascii_digits) / ((n - 1) * step))
    return _shortest_decimal(1.0 / step, (1.0 - precision) / step, (1.0 + precision) / step), float(x[0])


def _shortest_decimal(value: float, low: float, high: float) -> float:
    """The decimal number with the fewest significant digits in ``[low, high]`` (nearest ``value``)."""
    slack = 1e-9 * value
    for digits in range(1, 18):
        for candidate in sorted({float(f"{v:.{digits - 1}e}") for v in (value, low, high)},
                                key=lambda c: abs(c - value)):
            if low - slack <= candidate <= high + slack:
                return candidate
    return value


def write_uff_time(histories: TimeHistories, path: str | Path, *, binary: bool = False,
                   node_map: Mapping[int, int] | None = None, overwrite: bool = False) -> Path:
    """Write every channel of ``histories`` as a dataset 58 record of function type 1 (time response).

    Forces get ordinate specific data type 13 and unit ``N`` (``N*m`` at rotational DOFs),
    responses 8, 11 or 12 and ``m``, ``m/s`` or ``m/s^2`` (``rad…`` at rotational DOFs); the
    abscissa is even, time in s from 0, its increment ``1 / fs`` with six digits (the format's).

    Parameters
    ----------
    histories
        The time histories (SI units).
    path
        File to write (``.uff``/``.unv``).
    binary
        Binary 58b (double precision, samples exact) instead of ASCII (12 significant digits).
    node_map
        frfdd node → UFF node (default: the same numbers).
    overwrite
        Replace an existing file (otherwise it is an error).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    if not isinstance(histories, TimeHistories):
        raise UFFError(f"write_uff_time needs TimeHistories, got {type(histories).__name__}")
    pyuff, path = _pyuff(), Path(path)
    if path.exists():
        if not overwrite:
            raise UFFError(f"{path} exists; pass overwrite=True to replace it")
        path.unlink()
    node_map = dict(node_map or {})
    common = dict(binary=int(binary), func_type=TIME_FUNCTION, ord_data_type=4, abscissa_spacing=1,
                  abscissa_spec_data_type=TIME_CODE, abscissa_axis_units_lab="s", orddenom_spec_data_type=0,
                  ref_node=0, ref_dir=0, id2="frfdd time history", x=np.arange(histories.n_samples) / histories.fs)
    records = []
    channels = [("force", dof, histories.forces[:, i]) for i, dof in enumerate(histories.inputs)]
    channels += [("response", dof, histories.responses[:, o]) for o, dof in enumerate(histories.outputs)]
    for role, (node, comp), values in channels:
        rotational = comp in COMPONENTS[3:]
        code, unit = (FORCE_CODE, "N*m" if rotational else "N") if role == "force" else \
            (QUANTITY_CODES[histories.quantity], ("rad" if rotational else "m") + _QUANTITY_TIME[histories.quantity])
        records.append(pyuff.prepare_58(
            id1=f"{role} {format_dof((node, comp))}", rsp_node=int(node_map.get(node, node)),
            rsp_dir=_direction(comp), ordinate_spec_data_type=code, ordinate_axis_units_lab=unit,
            data=np.ascontiguousarray(values, dtype=float), **common))
    pyuff.UFF(str(path)).write_sets(records, mode="add")
    return path
