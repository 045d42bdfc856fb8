"""The FRF container: frequency-first complex arrays with DOF labels."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.dofs import DofIndex, DofLike, format_dof
from frfdd.errors import FrequencyGridError, MatrixError, OptionError

#: 2π, the factor between frequencies in Hz and angular frequencies in rad/s.
TWO_PI = 2.0 * np.pi


def modal_inverse(omega: np.ndarray, stiffness: np.ndarray, damping: np.ndarray, dtype=complex) -> np.ndarray:
    """Modal receptance of every mode at every line: ``1 / (k_r − ω² + i ω c_r)``, ``(..., n_freq, n_modes)``.

    The one modal denominator of frfdd (FRF synthesis, catalogues, the virtual rig, training
    variants, modal fits).

    Parameters
    ----------
    omega
        ``(n_freq,)`` angular frequencies, rad/s.
    stiffness
        ``(..., n_modes)`` modal stiffness of mass-normalised modes, ``ω_r²`` in rad²/s²
        (complex ``ω_r² (1 + iη)`` with hysteretic damping); leading axes are a batch of
        systems (e.g. one per measured set), each computed exactly as on its own.
    damping
        ``(..., n_modes)`` modal viscous damping ``c_r = 2 ζ_r ω_r``, rad/s.
    dtype
        ``complex`` (double, the reference) or ``numpy.complex64``: the denominator is formed
        in double precision and inverted in single (about 1e-7 relative, for training data
        where that is far below the nuisance scatter).

    Examples
    --------
    >>> import numpy as np
    >>> h = modal_inverse(np.array([0.0, 10.0]), np.array([100.0]), np.array([2.0]))
    >>> complex(h[0, 0]), complex(h[1, 0])
    ((0.01+0j), -0.05j)
    >>> modal_inverse(np.array([0.0, 10.0]), np.array([[100.0], [400.0]]), np.array([[2.0], [2.0]])).shape
    (2, 2, 1)
    """
    real, imag = _denominator(omega, stiffness, damping)
    denominator = real + 1j * imag
    if np.dtype(dtype) == np.complex128:
        return 1.0 / denominator
    return 1.0 / denominator.astype(dtype)


def _denominator(omega: np.ndarray, stiffness: np.ndarray, damping: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real and imaginary parts of the modal denominator ``k_r − ω² + i ω c_r``, ``(..., n_freq, n_modes)``."""
    omega = np.asarray(omega, dtype=float)
    stiffness, damping = np.asarray(stiffness), np.asarray(damping, dtype=float)
    real = stiffness.real[..., None, :] - omega[:, None] ** 2
    imag = omega[:, None] * damping[..., None, :]
    if np.iscomplexobj(stiffness):  # hysteretic: k_r (1 + iη)
        imag = stiffness.imag[..., None, :] + imag
    return real, imag

def modal_inverse_parts(omega: np.ndarray, stiffness: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """:func:`modal_inverse` in real arithmetic: ``(..., 2, n_freq, n_modes)``, real part then imaginary part.

    For viscous damping (real ``stiffness``) ``1/(a + ib) = (a − ib)/(a² + b²)`` with
    ``a = k_r − ω²`` and ``b = ω c_r``: no complex division, and the two parts stacked so that a
    modal sum over real mode-shape products is one real matrix product (the virtual rig's sets).
    Agrees with :func:`modal_inverse` to round-off (``tests/test_frf.py``).

    Examples
    --------
    >>> import numpy as np
    >>> modal_inverse_parts(np.array([0.0, 10.0]), np.array([100.0]), np.array([2.0]))[:, :, 0] + 0.0
    array([[ 0.01,  0.  ],
           [ 0.  , -0.05]])
    """
    if np.iscomplexobj(stiffness):
        raise OptionError("modal_inverse_parts is for viscous damping (real modal stiffness); use modal_inverse")
    real, imag = _denominator(omega, stiffness, damping)
    scale = 1.0 / (real * real + imag * imag)
    out = np.empty(real.shape[:-2] + (2,) + real.shape[-2:])
    np.multiply(real, scale, out=out[..., 0, :, :])
    np.multiply(imag, scale, out=out[..., 1, :, :])
    np.negative(out[..., 1, :, :], out=out[..., 1, :, :])
    return out


__all__ = ["FRF", "QUANTITIES", "check_frequencies", "quantity_factor", "modal_inverse", "modal_inverse_parts"]

#: FRF quantity → power n of (iω)ⁿ relative to receptance.
QUANTITIES: dict[str, int] = {"receptance": 0, "mobility": 1, "accelerance": 2}

_UNITS = {"receptance": "m/N", "mobility": "m/(N·s)", "accelerance": "m/(N·s²)"}


def check_frequencies(freqs, name: str = "freqs") -> np.ndarray:
    """Return ``freqs`` (Hz) as a 1-D float array; refuse NaN, negatives and non-increasing grids."""
    try:
        arr = np.atleast_1d(np.asarray(freqs, dtype=float))
    except (TypeError, ValueError):
        raise FrequencyGridError(f"{name} must be numbers (frequencies in Hz), got {freqs!r}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise FrequencyGridError(f"{name} must be a non-empty 1-D array of frequencies in Hz")
    if not np.all(np.isfinite(arr)):
        raise FrequencyGridError(f"{name} holds {np.count_nonzero(~np.isfinite(arr))} NaN or infinite values")
    if np.any(arr < 0):
        raise FrequencyGridError(f"{name} holds negative frequencies (min {arr.min():g} Hz)")
    if arr.size > 1 and np.any(np.diff(arr) <= 0):
        i = int(np.flatnonzero(np.diff(arr) <= 0)[0])
        raise FrequencyGridError(f"{name} is not strictly increasing: {arr[i]:g} Hz then {arr[i + 1]:g} Hz at index {i}")
    return arr


def quantity_factor(freqs_hz: np.ndarray, source: str, target: str) -> np.ndarray:
    """Factor ``(iω)^(n_target − n_source)`` that converts one FRF quantity into another."""
    for q in (source, target):
        if q not in QUANTITIES:
            raise OptionError(f"quantity must be one of {sorted(QUANTITIES)}, got {q!r}")
    power = QUANTITIES[target] - QUANTITIES[source]
    iw = 1j * TWO_PI * np.asarray(freqs_hz, dtype=float)
    if power < 0 and np.any(iw == 0):
        raise FrequencyGridError(f"cannot convert {source} to {target} at 0 Hz (division by iω = 0)")
    return iw**power


@dataclass(frozen=True, eq=False)
class FRF:
    """Frequency response functions on a grid, frequency first.

    Attributes
    ----------
    freqs
        Frequencies, Hz, strictly increasing, ``(n_freq,)``.
    data
        Complex values, ``(n_freq, n_out, n_in)``, in the SI unit of ``quantity``
        (receptance m/N, mobility m/(N·s), accelerance m/(N·s²); rotations in rad).
    outputs, inputs
        DOF labels of the response and excitation axes.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``.

    Examples
    --------
    >>> import numpy as np
    >>> H = FRF(freqs=[1.0, 2.0], data=np.ones((2, 1, 1)), outputs=["1:ux"], inputs=["1:ux"])
    >>> H.to("accelerance").data[:, 0, 0].real.round(3).tolist()   # −ω²
    [-39.478, -157.914]
    """

    freqs: np.ndarray
    data: np.ndarray
    outputs: DofIndex
    inputs: DofIndex
    quantity: str = "receptance"

    def __post_init__(self) -> None:
        freqs = check_frequencies(self.freqs)
        data = np.asarray(self.data)
        outputs = self.outputs if isinstance(self.outputs, DofIndex) else DofIndex(self.outputs)
        inputs = self.inputs if isinstance(self.inputs, DofIndex) else DofIndex(self.inputs)
        if data.shape != (freqs.size, len(outputs), len(inputs)):
            raise FrequencyGridError(
                f"FRF data has shape {data.shape}, expected (n_freq, n_out, n_in) = "
                f"({freqs.size}, {len(outputs)}, {len(inputs)})"
            )
        if not np.all(np.isfinite(data)):
            raise MatrixError(f"FRF data holds {np.count_nonzero(~np.isfinite(data))} NaN or infinite values")
        if self.quantity not in QUANTITIES:
            raise OptionError(f"quantity must be one of {sorted(QUANTITIES)}, got {self.quantity!r}")
        object.__setattr__(self, "freqs", freqs)
        object.__setattr__(self, "data", data.astype(complex, copy=False))
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "inputs", inputs)

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.data.shape  # type: ignore[return-value]

    @property
    def unit(self) -> str:
        """SI unit of the values (for translational DOFs)."""
        return _UNITS[self.quantity]

    def to(self, quantity: str) -> "FRF":
        """The same FRFs as another quantity (multiplying by powers of iω)."""
        factor = quantity_factor(self.freqs, self.quantity, quantity)
        return FRF(self.freqs, self.data * factor[:, None, None], self.outputs, self.inputs, quantity)

    def get(self, output: DofLike, input: DofLike) -> np.ndarray:
        """One FRF as a complex vector over frequency."""
        return self.data[:, self.outputs.index(output), self.inputs.index(input)]

    def select(self, outputs: Sequence[DofLike] | None = None, inputs: Sequence[DofLike] | None = None) -> "FRF":
        """A sub-set of outputs and/or inputs, in the order given."""
        out_idx = np.arange(len(self.outputs)) if outputs is None else self.outputs.indices(outputs)
        in_idx = np.arange(len(self.inputs)) if inputs is None else self.inputs.indices(inputs)
        return FRF(self.freqs, self.data[:, out_idx][:, :, in_idx], [self.outputs[i] for i in out_idx],
                   [self.inputs[i] for i in in_idx], self.quantity)

    def log_magnitude(self) -> np.ndarray:
        """``log10 |H|``, same shape as ``data`` (−inf where H = 0)."""
        with np.errstate(divide="ignore"):
            return np.log10(np.abs(self.data))

    def check_same_grid(self, other: "FRF", rtol: float = 1e-9) -> None:
        """Raise :class:`~frfdd.errors.FrequencyGridError` unless ``other`` has the same lines."""
        if other.freqs.size != self.freqs.size or not np.allclose(other.freqs, self.freqs, rtol=rtol, atol=0.0):
            raise FrequencyGridError(
                f"frequency grids differ: {self.freqs.size} lines {self.freqs[0]:g}–{self.freqs[-1]:g} Hz vs "
                f"{other.freqs.size} lines {other.freqs[0]:g}–{other.freqs[-1]:g} Hz (resample one explicitly)"
            )

    def pairs(self) -> list[tuple[str, str]]:
        """All (output, input) labels in data order (output-major)."""
        return [(format_dof(o), format_dof(i)) for o in self.outputs for i in self.inputs]

    def __repr__(self) -> str:
        return (f"<FRF {self.quantity}: {self.freqs.size} lines {self.freqs[0]:g}–{self.freqs[-1]:g} Hz, "
                f"{len(self.outputs)} outputs × {len(self.inputs)} inputs>")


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
