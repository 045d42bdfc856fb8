"""A table of baseline receptance entries, synthesised once for many catalogue cases.

Catalogue cases share their rows: neighbouring members meet at joints and every case needs the
receptance between its rows and the sensors.  A :class:`ReceptanceTable` holds each needed entry
``H[a, b]`` (``a ≤ b``; the receptance is symmetric) once, at every spectral line and at 0 Hz,
from one modal sum

    H[a, b](ω) = Σ_m φ_am φ_bm / d_m(ω),      d_m(ω) = ω_m² − ω² + 2 i ζ_m ω_m ω,

written as real matrix products of the real coefficients ``φ_am φ_bm`` with the real and
imaginary parts of ``1/d``.  The products run over blocks of :data:`BLOCK_KEYS` entries in sorted
key order, the last block zero-padded, so the value of an entry depends only on the table's key
set, never on how the cases were batched: BLAS kernels may round a row differently with the
shape of the product it sits in, and a catalogue must not change with its batch size.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ReceptanceTable", "BLOCK_KEYS", "pair_keys"]

#: Entries per matrix product of the synthesis (fixed, so every entry is rounded the same way).
BLOCK_KEYS = 256


def pair_keys(a: np.ndarray, b: np.ndarray, n_rows: int) -> np.ndarray:
    """Keys of the unordered row pairs ``{a, b}`` (broadcast), ``min·n_rows + max``, int64."""
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    return np.minimum(a, b) * n_rows + np.maximum(a, b)


class ReceptanceTable:
    """Receptance entries among rows of a modal model, at every line (and optionally at 0 Hz).

    Parameters
    ----------
    shapes
        ``(n_rows, n_modes)`` mass-normalised mode shapes at the rows (1/√kg).
    inverse
        ``(n_freq, n_modes)`` complex ``1/d_m(ω)`` at the lines (s²/rad²).
    static
        ``(n_modes,)`` ``1/ω_m²`` for the static flexibility (m/N per unit modal force), or
        ``None`` (a structure with rigid-body modes has none).
    keys
        :func:`pair_keys` of the entries to hold (repeats allowed).

    Attributes
    ----------
    keys
        Sorted unique keys.
    lines
        ``(n_keys, 2 n_freq)``: real parts at every line, then imaginary parts (m/N).
    flexibility
        ``(n_keys,)`` static flexibility (m/N), or ``None``.
    """

    def __init__(self, shapes: np.ndarray, inverse: np.ndarray, static: np.ndarray | None, keys: np.ndarray):
        self.n_rows, n_modes = shapes.shape
        self.n_freq = inverse.shape[0]
        self.keys = np.unique(np.asarray(keys, dtype=np.int64).ravel())
        parts = np.concatenate([inverse.real, inverse.imag] + ([static[None, :]] if static is not None else []))
        parts_t = np.ascontiguousarray(parts.T)  # (n_modes, 2 n_freq [+ 1])
        a, b = np.divmod(self.keys, self.n_rows)
        values = np.empty((self.keys.size, parts_t.shape[1]))
        block = np.zeros((BLOCK_KEYS, n_modes))
        for start in range(0, self.keys.size, BLOCK_KEYS):
            stop = min(start + BLOCK_KEYS, self.keys.size)
            block[:stop - start] = shapes[a[start:stop]] * shapes[b[start:stop]]
            block[stop - start:] = 0.0
            values[start:stop] = (block @ parts_t)[:stop - start]
        self.lines = np.ascontiguousarray(values[:, :2 * self.n_freq])
        self.flexibility = values[:, -1].copy() if static is not None else None

    @property
    def nbytes(self) -> int:
        return int(self.lines.nbytes + (self.flexibility.nbytes if self.flexibility is not None else 0))

    def positions(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Table rows of the entries ``H[a, b]`` (broadcast); every pair must be in the table."""
        wanted = pair_keys(a, b, self.n_rows)
        where = np.searchsorted(self.keys, wanted)
        inside = np.minimum(where, self.keys.size - 1)
        if self.keys.size == 0 or not np.array_equal(self.keys[inside], wanted):
            raise KeyError("receptance entries outside the table were requested")  # a programming error
        return where

    def at_lines(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``H[a, b]`` as real parts, then imaginary parts: shape ``(*broadcast, 2 n_freq)``."""
        return self.lines[self.positions(a, b)]

    def complex_at_lines(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``H[a, b]`` complex, shape ``(*broadcast, n_freq)``."""
        both = self.at_lines(a, b)
        return both[..., :self.n_freq] + 1j * both[..., self.n_freq:]

    def static(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Static flexibility ``F[a, b]`` (broadcast)."""
        if self.flexibility is None:
            raise KeyError("this table holds no static flexibility (the structure has rigid-body modes)")
        return self.flexibility[self.positions(a, b)]
