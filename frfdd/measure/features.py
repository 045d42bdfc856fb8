"""Log-magnitude features of FRF sets: what detectors and variants read of measured or simulated FRFs."""

from __future__ import annotations

import mmap
from collections.abc import Sequence

import numpy as np

from frfdd.dofs import format_dof
from frfdd.errors import FrequencyGridError, MatrixError, OptionError

__all__ = ["log_magnitude_features", "pair_indices", "scratch_array", "frf_sets", "measured_array"]

#: FRF values per block of :func:`log_magnitude_features` (a block's temporaries stay within the cache).
BLOCK_VALUES = 32768
#: Bytes from which numpy asks the kernel for transparent huge pages (and ``scratch_array`` does not).
LARGE_ARRAY = 1 << 22


def scratch_array(shape: tuple[int, ...], dtype) -> np.ndarray:
    """An uninitialised array; one of ``LARGE_ARRAY`` bytes or more in anonymous memory of small pages.

    Numpy advises the kernel to back its large arrays with transparent huge pages, which a
    virtual machine can be slow to supply the first time: measured on this project's machine,
    96 MB of float32 features faulted in 0.4–1.1 s that way and in 0.07–0.1 s in small pages
    (``mmap``; the memory goes back when the array is collected).

    Examples
    --------
    >>> scratch_array((2, 3), np.float32).shape
    (2, 3)
    """
    dtype = np.dtype(dtype)
    count = int(np.prod(shape))
    if count * dtype.itemsize < LARGE_ARRAY:
        return np.empty(shape, dtype=dtype)
    return np.frombuffer(mmap.mmap(-1, count * dtype.itemsize), dtype=dtype, count=count).reshape(shape)


def pair_indices(outputs: Sequence[str], inputs: Sequence[str], pairs: Sequence[tuple[str, str]] | None
                 ) -> list[tuple[int, int]]:
    """Indices ``(output, input)`` of the FRFs ``pairs`` (all of them when ``None``)."""
    outs = [format_dof(o) for o in outputs]
    ins = [format_dof(i) for i in inputs]
    if pairs is None:
        return [(o, i) for o in range(len(outs)) for i in range(len(ins))]
    try:
        return [(outs.index(format_dof(o)), ins.index(format_dof(i))) for o, i in pairs]
    except ValueError:
        raise OptionError(f"FRF pairs {list(pairs)} are not all among outputs {outs} × inputs {ins}") from None


def log_magnitude_features(data: np.ndarray, pairs: Sequence[tuple[int, int]], dtype=np.float64) -> np.ndarray:
    """``log10 |H|`` of the chosen FRFs, flattened per set.

    Computed in blocks of sets of about ``BLOCK_VALUES`` values (the FRFs are read in place
    when ``pairs`` are all of them in order, else gathered per block), each value as
    ``log10(abs(H))`` in the data's precision and then rounded to ``dtype``: the same numbers as
    a whole-array evaluation.

    Parameters
    ----------
    data
        FRF sets ``(n_sets, n_freq, n_out, n_in)`` or one set ``(n_freq, n_out, n_in)``.
    pairs
        ``(output index, input index)`` of the FRFs to use.
    dtype
        Type of the features.

    Returns
    -------
    numpy.ndarray
        ``(n_sets, len(pairs) · n_freq)``, FRF-major (all lines of the first FRF, then the next).

    Raises
    ------
    MatrixError
        If a chosen value is zero, NaN or infinite.
    """
    data = np.asarray(data)
    if data.ndim == 3:
        data = data[None]
    n, n_freq = data.shape[:2]
    index = np.array([p[0] for p in pairs], dtype=int) * data.shape[3] + np.array([p[1] for p in pairs], dtype=int)
    if index.size and (index.min() < 0 or index.max() >= data.shape[2] * data.shape[3]):
        raise IndexError(f"FRF pairs {list(pairs)} out of range for {data.shape[2]} outputs × {data.shape[3]} inputs")
    if n == 0:
        return np.empty((0, index.size * n_freq), dtype=dtype)
    flat = data.reshape(n, n_freq, -1)
    everything = index.size == flat.shape[2] and bool(np.all(index == np.arange(index.size)))
    out = np.empty((n, index.size, n_freq), dtype=dtype)
    step = max(1, BLOCK_VALUES // max(1, n_freq * index.size))
    for start in range(0, n, step):
        chunk = flat[start:start + step] if everything else flat[start:start + step][:, :, index]
        logs = np.abs(chunk)
        with np.errstate(divide="ignore"):
            np.log10(logs, out=logs)
        if not np.all(np.isfinite(logs)):
            raise MatrixError("FRF data hold zeros, NaN or infinities: log-magnitudes are undefined")
        out[start:start + step] = logs.transpose(0, 2, 1)
    return out.reshape(n, -1)


def frf_sets(data, shape: tuple[int, int, int], name: str, where: str) -> np.ndarray:
    """``data`` as FRF sets ``(n_sets, n_freq, n_out, n_in)`` of the given ``(n_freq, n_out, n_in)``
    (one set ``(n_freq, n_out, n_in)`` becomes one row).

    Raises
    ------
    OptionError
        Naming ``name``, the expected shape and ``where`` it comes from (e.g. "the detector's
        lines and sensors"), for any other shape.
    """
    data = np.asarray(data)
    if data.ndim == 3:
        data = data[None]
    if data.ndim != 4 or data.shape[1:] != tuple(shape):
        raise OptionError(f"{name}: FRF sets (n_sets, n_freq, n_out, n_in) with (n_freq, n_out, n_in) = "
                          f"{tuple(shape)} ({where}), got shape {np.shape(data)}")
    return data


def measured_array(measured, freqs: np.ndarray, outputs: Sequence[str], inputs: Sequence[str], quantity: str, *,
                   reader: str, resample_lines: bool = False) -> np.ndarray:
    """A measured set (an :class:`~frfdd.dynamics.FRF`) as the array ``(1, n_freq, n_out, n_in)`` a reader
    of ``freqs``, ``outputs``, ``inputs`` and ``quantity`` takes.

    The quantity is converted; the lines must be ``freqs`` (or, with ``resample_lines``, are
    interpolated onto them); the outputs and inputs are taken in the reader's order.

    Parameters
    ----------
    reader
        What reads the set, for the messages (e.g. ``"the detector"``).

    Raises
    ------
    FrequencyGridError
        Other lines without ``resample_lines``.
    OptionError
        Naming the sensors (outputs) and shakers (inputs) of the reader that the set lacks.
    """
    from frfdd.dynamics.response import resample, same_lines

    if measured.quantity != quantity:
        measured = measured.to(quantity)
    if same_lines(measured.freqs, freqs):
        pass
    elif resample_lines:
        measured = resample(measured, freqs)
    else:
        raise FrequencyGridError(
            f"measured lines ({measured.freqs.size}, {measured.freqs[0]:g}–{measured.freqs[-1]:g} Hz) differ from "
            f"{reader}'s ({freqs.size}, {freqs[0]:g}–{freqs[-1]:g} Hz); pass --resample (resample_lines=True) to "
            "interpolate onto its lines explicitly")
    have_out = {format_dof(d) for d in measured.outputs}
    have_in = {format_dof(d) for d in measured.inputs}
    outs = [o for o in outputs if o not in have_out]
    ins = [i for i in inputs if i not in have_in]
    if outs or ins:
        lacks = " and ".join(([f"the outputs (responses) {outs}"] if outs else [])
                             + ([f"the inputs (forces, shakers) {ins}"] if ins else []))
        raise OptionError(f"the measured set lacks {lacks}: {reader} reads outputs {list(outputs)} and inputs "
                          f"{list(inputs)}")
    return measured.select(outputs=list(outputs), inputs=list(inputs)).data[None]
