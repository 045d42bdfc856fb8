"""frfdd — structural damage detection from frequency response functions.

The public face::

    import frfdd as fd
    system = fd.structures.fte.build().assemble()
    modes = fd.modes(system, n=20)
    H = fd.frf(system, freqs_hz, inputs=["81:ux"], outputs=["41:ux", "81:ux"],
               damping=fd.ModalDamping(0.01), quantity="accelerance")
    z = fd.antiresonances(system, output="81:ux", input="81:ux", fmax=60.0)
"""

from importlib.metadata import PackageNotFoundError, version

from frfdd import errors, fe, structures
from frfdd.dofs import DofIndex, format_dof, parse_dof
from frfdd.dynamics import (
    FRF,
    Antiresonances,
    HystereticDamping,
    ModalDamping,
    ModePairing,
    Modes,
    RayleighDamping,
    ViscousDamping,
    antiresonances,
    frf,
    mac,
    modal_damping_matrix,
    modes,
    normal_modes,
    pair_modes,
)
from frfdd.system import System

try:
    __version__ = version("frfdd")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = [
    "System",
    "DofIndex",
    "parse_dof",
    "format_dof",
    "Modes",
    "modes",
    "normal_modes",
    "mac",
    "pair_modes",
    "ModePairing",
    "ModalDamping",
    "RayleighDamping",
    "HystereticDamping",
    "ViscousDamping",
    "modal_damping_matrix",
    "FRF",
    "frf",
    "Antiresonances",
    "antiresonances",
    "errors",
    "fe",
    "structures",
]
