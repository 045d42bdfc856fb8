"""The truss as an adapter of the variant engine: its groups, its base, its nuisance ranges.

The physics-based training data of the truss detectors are variants of the *updated model*
(never the rig's as-built truth) made by :class:`frfdd.variants.VariantEngine` with the
uncertainty an engineer would assume for a bolted, re-assembled truss on a not-quite-rigid base::

    =====================  ===============================================  ==========================
    nuisance               group                                            default range (why)
    =====================  ===============================================  ==========================
    diagonal stiffness     each diagonal (tag ``diagonal``, one factor per   σ_d = 12 % (bolt-in members
                           element, one static shape each)                  re-seated between tests;
                                                                            ~10 % is the usual figure)
    joints / arms          longerons of each bay (``L1``…``L8``) and        σ_j = 3 % (welded frame:
                           battens of each level (``B1``…``B8``)            arm lengths known to a few mm)
    base                   springs at the four corners with 0.5 kg plates   log-uniform in [2e7, 1e9] N/m
                           (tag ``base``); rotational = translational ×     translational (the update
                           1e-3 m²/rad                                      cannot tell)
    temperature / modulus  every member (springs not)                       σ_t = 0.5 %
    damping                each identified ζ                                σ_ζ = 15 %
    sensor noise           the test's H1 (``n_avg`` blocks, noise ε · RMS   the measured noise ratio
                           of the undamaged response)
    =====================  ===============================================  ==========================

The variant model is the truss of the given parameters on the base springs at the geometric
middle of their range; the range becomes the boundary's factor range.
"""

from __future__ import annotations

import math

import numpy as np

from frfdd.dynamics import ModalDamping
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import FteCatalogue
from frfdd.variants import Scatter, Variability, VariantEngine

__all__ = ["truss_variability", "truss_engine", "BASE_ROTATIONAL_RATIO", "BASE_PLATE"]

#: Rotational / translational base stiffness of the variants' base, m²/rad.
BASE_ROTATIONAL_RATIO = 1e-3
#: The base plate at each corner: mass, kg, and rotary inertia, kg·m².
BASE_PLATE = (0.5, 1e-4)


def truss_variability(diagonal_std: float = 0.12, joint_std: float = 0.03,
                      base_stiffness: tuple[float, float] = (2e7, 1e9), *, modulus_std: float = 0.005,
                      damping_std: float = 0.15, noise: float = 0.01, n_avg: int = 20,
                      n_bays: int = fte.N_BAYS) -> tuple[Variability, fte.FlexibleBase]:
    """The truss's :class:`~frfdd.variants.Variability` and the nominal base of its variant model.

    Parameters
    ----------
    diagonal_std, joint_std
        Relative std of each diagonal's stiffness, and of each bay's longerons' and each level's battens'.
    base_stiffness
        ``(low, high)`` translational base stiffness, N/m, drawn log-uniformly.
    modulus_std, damping_std, noise, n_avg
        As :class:`~frfdd.variants.Variability`.

    Examples
    --------
    >>> v, base = truss_variability()
    >>> [g.target for g in v.groups][:3], round(base.translational / 1e8, 3)
    (['diagonal', 'L1', 'L2'], 1.414)
    """
    low, high = (float(x) for x in base_stiffness)
    nominal = math.sqrt(low * high) if 0.0 < low <= high else 1.0  # (the Variability refuses a bad range)
    groups = (Scatter("diagonal", diagonal_std, per_element=True),
              *(Scatter(f"L{b}", joint_std) for b in range(1, n_bays + 1)),
              *(Scatter(f"B{b}", joint_std) for b in range(1, n_bays + 1)))
    variability = Variability(groups, boundary="base", boundary_range=(low / nominal, high / nominal),
                              modulus_std=modulus_std, damping_std=damping_std, noise=noise, n_avg=n_avg)
    base = fte.FlexibleBase(nominal, nominal * BASE_ROTATIONAL_RATIO, *BASE_PLATE)
    return variability, base


def truss_engine(params: fte.Parameters, damping: ModalDamping, lines: np.ndarray,
                 variability: tuple[Variability, fte.FlexibleBase] | None = None, *, n_basis: int = 24,
                 states: list[fte.Damage] | None = None) -> VariantEngine:
    """The variant engine of the truss of ``params`` (its sensors, accelerances).

    Parameters
    ----------
    params, damping
        The analyst's (updated) parameters and identified modal damping.
    lines
        Spectral lines, Hz.
    variability
        :func:`truss_variability`'s result (default: its defaults).
    n_basis
        Modes kept in each case's basis.  The truss's engine sums the modes below twice the top
        line with damping, expands the rest in two terms and its bases hold no input shapes
        (``mode_cutoff=2``, ``expansion=2``, ``input_shapes=False``): its static shapes at the base
        and of each diagonal already hold the inputs' flexibility (held to the direct solve in
        ``tests/test_training.py``).
    states
        The configurations of the engine's cases (default: the 113 of the catalogue).

    Examples
    --------
    >>> from frfdd.variants import UNDAMAGED_CASE
    >>> engine = truss_engine(fte.INITIAL, ModalDamping(0.01), fte.frequency_lines(40))
    >>> engine.variants(UNDAMAGED_CASE, 3, seed=1).shape
    (3, 40, 8, 2)
    """
    variability, base = truss_variability() if variability is None else variability
    catalogue = FteCatalogue(params, states, base=base)
    return VariantEngine(catalogue, variability, damping, lines, fte.OUTPUTS, fte.INPUTS, n_basis=n_basis,
                         mode_cutoff=2.0, expansion=2, input_shapes=False)
