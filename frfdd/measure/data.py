"""Measured-FRF container."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from frfdd.dynamics.response import FRF
from frfdd.errors import MatrixError

__all__ = ["MeasuredFRF"]


@dataclass(frozen=True, eq=False)
class MeasuredFRF:
    """FRFs estimated from a test, with their multiple coherence.

    Attributes
    ----------
    frf
        The estimate (:class:`~frfdd.FRF`, frequency first).
    coherence
        Multiple coherence of each output with all inputs, ``(n_freq, n_out)``, in [0, 1].
    n_avg
        Number of averaged blocks.
    meta
        Provenance: seeds, noise ratio, configuration, … (JSON-serialisable values).
    """

    frf: FRF
    coherence: np.ndarray
    n_avg: int = 1
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        coherence = np.asarray(self.coherence, dtype=float)
        expected = (self.frf.freqs.size, len(self.frf.outputs))
        if coherence.shape != expected:
            raise MatrixError(f"coherence has shape {coherence.shape}, expected (n_freq, n_out) = {expected}")
        if not np.all(np.isfinite(coherence)):
            raise MatrixError("coherence holds NaN or infinite values")
        object.__setattr__(self, "coherence", np.clip(coherence, 0.0, 1.0))

    @property
    def freqs(self) -> np.ndarray:
        return self.frf.freqs
