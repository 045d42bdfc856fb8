"""States of the Z24-type bridge: the initial model's reusable pieces and girder corrections.

:class:`BridgeSetup` builds the bridge once and keeps what every updating stage needs (the
girder's stiffness parts per modulus, the soil spring groups, the measurement grid);
:meth:`BridgeSetup.state` and :func:`bridge_state` give the bridge with correction factors
``X = X₀ (1 − a)`` on each girder element's bending (``a_E``) and torsional (``a_G``) stiffness
and other soil values — a damaged bridge in one call.

>>> import numpy as np
>>> softer = bridge_state(np.zeros(82), np.full(82, 0.1))
>>> softer.system.n_dof == BridgeSetup().system.n_dof
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from frfdd.errors import ModelError
from frfdd.fe.model import stiffness_sum
from frfdd.structures import z24
from frfdd.system import System
from frfdd.updating import DamageFunctions

__all__ = ["BridgeState", "BridgeSetup", "bridge_state"]


@dataclass(frozen=True, eq=False)
class BridgeState:
    """A girder state: the assembled system and its girder correction factors and soil values.

    ``a_E``, ``a_G`` are relative to the initial model (``X = X₀ (1 − a)``), per girder element;
    ``soil`` holds ``K_vp`` and ``K_ha`` in N/m³.
    """

    system: System
    a_E: np.ndarray
    a_G: np.ndarray
    soil: dict


class BridgeSetup:
    """The initial bridge model's pieces a study re-uses.

    Attributes
    ----------
    params, model, system
        The bridge's parameters, model and assembled initial system.
    parts
        ``"E"`` / ``"G"`` → per girder element, the stiffness part proportional to that modulus.
    soil
        ``"K_vp"`` / ``"K_ha"`` → stiffness of the spring group the soil parameter scales.
    observation, labels
        The measurement grid's observation matrix (148 × n_dof, sparse) and its labels (148
        quantities); ``C`` is the same matrix under its former name.
    centres
        Girder element centres, m.
    """

    def __init__(self, params: z24.BridgeParameters | None = None):
        self.params = params or z24.BridgeParameters()
        self.model = z24.build(self.params)
        self.system = self.model.assemble()
        self.parts = z24.girder_stiffness_parts(self.params)
        self.soil = {name: z24.soil_stiffness(self.model, self.system, tag) for name, tag in z24.SOIL_PARAMETERS.items()}
        self.observation, self.labels = z24.measurement_grid(self.system)
        self.centres = z24.girder_element_centres()

    @property
    def C(self):
        """The observation matrix under its former name (``C`` is the damping matrix elsewhere)."""
        return self.observation

    @property
    def initial_soil(self) -> dict[str, float]:
        """The initial model's values of the updated soil parameters, N/m³."""
        return {key: getattr(self.params, key) for key in z24.SOIL_PARAMETERS}

    def initial_state(self) -> BridgeState:
        """The initial model as a state (no corrections, initial soil)."""
        n = self.centres.size
        return self.state(np.zeros(n), np.zeros(n), self.initial_soil, name="initial")

    def state(self, a_E: np.ndarray, a_G: np.ndarray, soil: Mapping[str, float], name: str = "") -> BridgeState:
        """The state with girder corrections ``a_E``, ``a_G`` (relative to the initial model) and soil values (N/m³)."""
        initial = self.initial_soil
        n = self.centres.size
        for label, values in (("a_E", a_E), ("a_G", a_G)):
            if np.shape(values) != (n,):
                raise ModelError(f"{label} needs one correction factor per girder element ({n}), got shape "
                                 f"{np.shape(values)}")
            if not np.all(np.isfinite(values)) or np.any(np.asarray(values) >= 1.0):
                raise ModelError(f"{label}: correction factors must be finite and below 1 (X = X₀ (1 − a) > 0)")
        if set(soil) != set(initial):
            raise ModelError(f"soil values needed for exactly {sorted(initial)} (N/m³), got {sorted(soil)}")
        n_dof = self.system.n_dof
        K = self.system.K - stiffness_sum(self.parts["E"], a_E, n_dof) - stiffness_sum(self.parts["G"], a_G, n_dof)
        for key, value in soil.items():
            K = K + (value / initial[key] - 1.0) * self.soil[key]
        system = System(M=self.system.M, K=sp.csr_matrix(K), dofs=self.system.dofs, name=name)
        return BridgeState(system, np.asarray(a_E, dtype=float), np.asarray(a_G, dtype=float), dict(soil))

    def functions(self, n_damage_elements: int) -> DamageFunctions:
        """Hat functions on ``n_damage_elements`` equal damage elements, outer nodes held at zero."""
        return DamageFunctions(self.centres, np.linspace(0.0, sum(z24.SPANS), n_damage_elements + 1), held_zero=(0, -1))


def bridge_state(a_E: Sequence[float], a_G: Sequence[float], soil: Mapping[str, float] | None = None,
                 params: z24.BridgeParameters | None = None) -> BridgeState:
    """The bridge with girder correction factors ``a_E``, ``a_G`` (82 each) and soil values (N/m³)."""
    bridge = BridgeSetup(params)
    soil = soil or bridge.initial_soil
    return bridge.state(np.asarray(a_E, dtype=float), np.asarray(a_G, dtype=float), soil)
