"""Dynamics on matrices and DOF labels: modes, MAC, damping, FRFs, antiresonances.

Works on any :class:`~frfdd.System`, whether built by :mod:`frfdd.fe` or brought from
another FE code.
"""

from frfdd.dynamics.antiresonance import (
    AntiresonanceModes,
    Antiresonances,
    antiresonance_modes,
    antiresonances,
    coupling_labels,
    modal_antiresonance_modes,
)
from frfdd.dynamics.damping import (
    HystereticDamping,
    ModalDamping,
    RayleighDamping,
    ViscousDamping,
    modal_damping_matrix,
)
from frfdd.dynamics.mac import ModePairing, mac, pair_modes
from frfdd.dynamics.modes import Modes, normal_modes
from frfdd.dynamics.response import FRF, QUANTITIES, modal_inverse, modal_inverse_parts
from frfdd.dynamics.synthesis import direct_frf, frf, modal_frf, residual_flexibility
from frfdd.system import System

#: The short public name of :func:`normal_modes` (``frfdd.modes(system)``).
modes = normal_modes

__all__ = [
    "System",
    "Modes",
    "modes",
    "normal_modes",
    "modal_inverse",
    "modal_inverse_parts",
    "mac",
    "pair_modes",
    "ModePairing",
    "ModalDamping",
    "RayleighDamping",
    "HystereticDamping",
    "ViscousDamping",
    "modal_damping_matrix",
    "FRF",
    "QUANTITIES",
    "frf",
    "modal_frf",
    "direct_frf",
    "residual_flexibility",
    "Antiresonances",
    "antiresonances",
    "AntiresonanceModes",
    "antiresonance_modes",
    "modal_antiresonance_modes",
    "coupling_labels",
]
