"""The bridge study's frequency-only update on the paper's Table 2 (no mode shapes were published).

Stage P1 fits uniform E and G factors and two soil values to the five undamaged frequencies;
stage P2 fits 7 + 7 damage functions to the four damaged bending frequencies with a zero
prior; one-hat fits over each pier show that frequencies cannot tell which pier settled (the
bridge maps onto itself under a half-turn about the vertical axis through mid-span).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.dynamics.mac import mac
from frfdd.dynamics.modes import normal_modes
from frfdd.structures import z24
from frfdd.structures.z24_states import BridgeSetup
from frfdd.studies.z24_settings import Z24StudySettings
from frfdd.studies.z24_stages import VERTICAL_MODES, StageResult, run_stage
from frfdd.system import System
from frfdd.ties import best_assignment
from frfdd.updating import DamageFunctions, MeasuredMode, UniformFunction

__all__ = ["PaperUpdate", "run_paper_update"]


def _paired_shapes(system: System, observation, tracked: Sequence[np.ndarray], freqs: Sequence[float],
                   labels: Sequence[str]) -> list[MeasuredMode]:
    """Measured frequencies carrying ``system``'s shapes (on the grid) of the modes that best match
    (MAC) the ``tracked`` shapes: for pairing only, as no shapes were measured."""
    model_modes = normal_modes(system, n=len(tracked) + 6)
    observed = observation @ model_modes.shapes
    macs = mac(np.column_stack(tracked), observed)
    partner = dict(best_assignment(macs))
    return [MeasuredMode(float(f), np.asarray(observed[:, partner[k]]).ravel(), label=label)
            for k, (f, label) in enumerate(zip(freqs, labels))]


@dataclass(frozen=True, eq=False)
class PaperUpdate:
    """The frequency-only update on the paper's Table 2.

    Attributes
    ----------
    reference
        Stage P1: uniform E and G factors and the two soil values from the five undamaged
        frequencies (4 unknowns).
    damaged
        Stage P2: 7 + 7 damage functions from the four damaged bending frequencies, with a
        zero prior of weight ``paper_tikhonov`` (14 unknowns, 4 data).
    mirror
        One bending and one torsion hat at the mesh node over each pier: node → stage result.
        On a bridge symmetric under a half-turn about the vertical axis through mid-span the
        two fit the frequencies equally well: frequencies cannot tell which pier settled.
    mirrored_cost
        P2's cost at its solution mirrored about mid-span (the E and G multipliers reversed):
        equal to P2's own cost, so P2's minimum has a mirror image and the pier it lands on is
        decided by round-off.
    """

    reference: StageResult
    damaged: StageResult
    mirror: dict
    mirrored_cost: float = float("nan")


def run_paper_update(settings: Z24StudySettings | None = None, *, bridge: BridgeSetup | None = None,
                     progress: Callable[[str], None] | None = None) -> PaperUpdate:
    """Frequency-only, regularised update on the paper's Table 2 frequencies (no shapes were published).

    The measured modes are paired with the model's by tracking the initial model's shapes
    (MAC), since the measured shapes are not available.  ``bridge`` defaults to the default
    bridge model.
    """
    s = settings or Z24StudySettings()
    bridge = bridge or BridgeSetup()
    n = bridge.centres.size
    initial = bridge.initial_state()
    initial_modes = normal_modes(initial.system, n=5)
    initial_shapes = [np.asarray(bridge.observation @ initial_modes.shapes[:, k]).ravel() for k in range(5)]
    labels = [f"mode {k + 1}" for k in range(5)]
    undamaged = [MeasuredMode(float(f), shape, label=label)
                 for f, shape, label in zip(z24.PAPER_MEASURED_HZ["undamaged"], initial_shapes, labels)]
    if progress:
        progress("bridge, paper data P1: 5 frequencies, 4 unknowns (uniform E, uniform G, K_vp, K_ha), "
                 f"zero prior of weight {s.paper_tikhonov}")
    reference = run_stage(bridge, initial, undamaged, update_soil=True, settings=s, name="paper P1", shapes=False,
                          tikhonov=s.paper_tikhonov, functions=UniformFunction(n), progress=progress)
    damaged_modes = _paired_shapes(reference.state.system, bridge.observation, [initial_shapes[k] for k in VERTICAL_MODES],
                                   [z24.PAPER_MEASURED_HZ["damaged"][k] for k in VERTICAL_MODES],
                                   [labels[k] for k in VERTICAL_MODES])
    if progress:
        progress(f"bridge, paper data P2: 4 frequencies, 14 unknowns, zero prior of weight {s.paper_tikhonov}")
    damaged = run_stage(bridge, reference.state, damaged_modes, update_soil=False, settings=s, name="paper P2",
                        shapes=False, tikhonov=s.paper_tikhonov, progress=progress)
    mirror = {}
    mesh = bridge.functions(s.n_damage_elements).nodes
    for pier in z24.PIER_X:
        index = int(np.argmin(np.abs(mesh - pier)))
        node = float(mesh[index])
        hat = DamageFunctions(bridge.centres, mesh, held_zero=[j for j in range(mesh.size) if j != index])
        mirror[node] = run_stage(bridge, reference.state, damaged_modes, update_soil=False, settings=s,
                                 name=f"paper P2, hat at {node:g} m", shapes=False, functions=hat, select=False)
    mirrored = np.r_[damaged.multipliers("E")[::-1], damaged.multipliers("G")[::-1]]
    return PaperUpdate(reference, damaged, mirror, damaged.cost_function(mirrored))
