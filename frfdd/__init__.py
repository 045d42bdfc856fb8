"""frfdd — structural damage detection from frequency response functions.

The public face::

    import frfdd as fd
    system = fd.structures.fte.build().assemble()
    modes = fd.modes(system, n=20)
    H = fd.frf(system, freqs_hz, inputs=["81:ux"], outputs=["41:ux", "81:ux"],
               damping=fd.ModalDamping(0.01), quantity="accelerance")
    z = fd.antiresonances(system, output="81:ux", input="81:ux", fmax=60.0)

The names are loaded on first use (module ``__getattr__``, PEP 562, as in SPEC 1): ``import
frfdd`` imports no numerical code and no structure or study, so a layer that needs one
module (``frfdd.errors``, ``frfdd.catalogue``) pays for that module only, and the ``frfdd``
command can answer a Ctrl-C during its own imports (``frfdd.__main__``).
"""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # (typing.TYPE_CHECKING without importing typing)
if TYPE_CHECKING:  # the same names, eagerly, for type checkers and the import graph
    from frfdd import errors, fe, structures
    from frfdd._version import __version__ as __version__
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

#: Public name → the module that defines it (imported when the name is first read).
_NAMES: dict[str, str] = {
    "__version__": "frfdd._version",
    "System": "frfdd.system",
    "DofIndex": "frfdd.dofs",
    "parse_dof": "frfdd.dofs",
    "format_dof": "frfdd.dofs",
    **dict.fromkeys(
        ("Modes", "modes", "normal_modes", "mac", "pair_modes", "ModePairing", "ModalDamping",
         "RayleighDamping", "HystereticDamping", "ViscousDamping", "modal_damping_matrix", "FRF", "frf",
         "Antiresonances", "antiresonances"),
        "frfdd.dynamics",
    ),
}

#: Subpackages reachable as attributes (``fd.structures.fte``), imported on first access.
_SUBPACKAGES = ("errors", "fe", "structures")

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


def __getattr__(name: str):
    """A public name or subpackage, imported on first access (PEP 562) and kept in the module."""
    if name in _SUBPACKAGES:
        value = importlib.import_module(f"{__name__}.{name}")
    elif name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name]), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}; public names: {', '.join(__all__)}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
