"""Finite-element core: nodes, elements, rigid links, supports, sparse assembly.

Knows nothing of frequencies, updating or files.
"""

from frfdd.fe.elements import (
    Beam,
    BeamSet,
    PointMass,
    Rod,
    Spring,
    beam_local_batch,
    beam_local_mass,
    beam_local_stiffness,
)
from frfdd.fe.model import ElementMatrices, Model, RigidLink, stiffness_sum
from frfdd.fe.properties import Material, Section

__all__ = [
    "Model",
    "BeamSet",
    "beam_local_batch",
    "Material",
    "Section",
    "Beam",
    "Rod",
    "Spring",
    "PointMass",
    "RigidLink",
    "ElementMatrices",
    "stiffness_sum",
    "beam_local_stiffness",
    "beam_local_mass",
]
