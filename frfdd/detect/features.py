"""Log-magnitude features of FRF sets."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from frfdd.dofs import format_dof
from frfdd.errors import MatrixError, OptionError

__all__ = ["log_magnitude_features", "pair_indices"]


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

    Parameters
    ----------
    data
        FRF sets ``(n_sets, n_freq, n_out, n_in)`` or one set ``(n_freq, n_out, n_in)``.
    pairs
        ``(output index, input index)`` of the FRFs to use.

    Returns
    -------
    numpy.ndarray
        ``(n_sets, len(pairs) · n_freq)``, FRF-major (all lines of the first FRF, then the next).
    """
    data = np.asarray(data)
    if data.ndim == 3:
        data = data[None]
    o = np.array([p[0] for p in pairs])
    i = np.array([p[1] for p in pairs])
    chosen = data[:, :, o, i]  # (n_sets, n_freq, n_pairs)
    with np.errstate(divide="ignore"):
        logs = np.log10(np.abs(chosen))
    if not np.all(np.isfinite(logs)):
        raise MatrixError("FRF data hold zeros, NaN or infinities: log-magnitudes are undefined")
    return np.ascontiguousarray(logs.transpose(0, 2, 1).reshape(data.shape[0], -1), dtype=dtype)
