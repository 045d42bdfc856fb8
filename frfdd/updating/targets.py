"""Measured modal data to update against: natural and antiresonant frequencies."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.dofs import DofIndex, DofLike, format_dof
from frfdd.updating.parameters import UpdateError

__all__ = ["FrequencyTarget", "AntiresonanceTarget", "frequency_targets", "antiresonance_targets"]


def _check_freq(kind: str, freq: float, std: float) -> None:
    if not (math.isfinite(freq) and freq > 0):
        raise UpdateError(f"{kind}: frequency must be positive and finite (Hz), got {freq!r}")
    if not (math.isfinite(std) and std > 0):
        raise UpdateError(f"{kind} at {freq:g} Hz: relative std must be positive, got {std!r}")


@dataclass(frozen=True, eq=False)
class FrequencyTarget:
    """A measured natural frequency.

    Attributes
    ----------
    freq
        Hz.
    std
        Standard deviation relative to ``freq`` (0.005 = 0.5 %).  On the eigenvalue λ = ω²
        it is twice that.
    mode
        The model's elastic mode number (1-based) it belongs to, if known; otherwise the
        target is paired by MAC (when ``shape`` is given) or by order.
    shape, dofs
        Measured mode shape at the labelled DOFs, for MAC pairing.
    label
        Free text.
    """

    freq: float
    std: float = 0.005
    mode: int | None = None
    shape: np.ndarray | None = None
    dofs: DofIndex | None = None
    label: str = ""

    def __post_init__(self) -> None:
        _check_freq("frequency target", self.freq, self.std)
        if (self.shape is None) != (self.dofs is None):
            raise UpdateError(f"frequency target at {self.freq:g} Hz: give both shape and dofs, or neither")
        if self.shape is not None:
            shape = np.asarray(self.shape)
            dofs = self.dofs if isinstance(self.dofs, DofIndex) else DofIndex(self.dofs)
            if shape.shape != (len(dofs),):
                raise UpdateError(f"frequency target at {self.freq:g} Hz: shape has {shape.size} values for "
                                  f"{len(dofs)} DOFs")
            object.__setattr__(self, "shape", shape)
            object.__setattr__(self, "dofs", dofs)


@dataclass(frozen=True)
class AntiresonanceTarget:
    """A measured antiresonance of the FRF ``H(output, input)``.

    Attributes
    ----------
    freq
        Hz.
    output, input
        DOF labels of the FRF (equal for a driving point).
    std
        Standard deviation relative to ``freq`` (0.01 = 1 %).
    label
        Free text.
    """

    freq: float
    output: str
    input: str
    std: float = 0.01
    label: str = ""

    def __post_init__(self) -> None:
        _check_freq(f"antiresonance target H({self.output}, {self.input})", self.freq, self.std)
        object.__setattr__(self, "output", format_dof(self.output))
        object.__setattr__(self, "input", format_dof(self.input))

    @property
    def frf(self) -> tuple[str, str]:
        return (self.output, self.input)


def frequency_targets(freqs: Sequence[float], std: float = 0.005) -> list[FrequencyTarget]:
    """Targets from a list of natural frequencies (Hz), paired by order."""
    return [FrequencyTarget(float(f), std) for f in freqs]


def antiresonance_targets(freqs: Sequence[float], output: DofLike, input: DofLike,
                          std: float = 0.01) -> list[AntiresonanceTarget]:
    """Targets from a list of antiresonances (Hz) of one FRF."""
    return [AntiresonanceTarget(float(f), format_dof(output), format_dof(input), std) for f in freqs]

