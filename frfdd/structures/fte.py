"""The 6-m, 8-bay flexible truss (FTE) of the antiresonance-updating paper.

Built exactly as ``shared/specs/fte-truss.md`` defines it: levels ``L = 0..8`` at
``z = 0.75 L`` m, corner ("master") node ``10 L + c + 1``, level 0 clamped, every
member end on a rigid arm along its axis, lumped end masses on the diagonals and
joint masses on the masters.  The 32 masters of levels 1–8 carry all 192 DOFs.

>>> model = build()
>>> model.assemble().n_dof
192
>>> len(diagonal_names()), diagonal_names()[:3]
(32, ['D1F0', 'D1F1', 'D1F2'])
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from frfdd.errors import ModelError
from frfdd.fe import Material, Model, Section

__all__ = [
    "Parameters",
    "INITIAL",
    "AS_BUILT",
    "UPDATE_PARAMETERS",
    "PARAMETER_STD",
    "Damage",
    "FlexibleBase",
    "build",
    "Member",
    "members",
    "node_id",
    "diagonal_names",
    "thinner_tube_part",
    "diagonal_ends",
    "diagonal_section",
    "arm_parameters",
    "damage_states",
    "INPUTS",
    "OUTPUTS",
    "DRIVING_POINTS",
    "frequency_lines",
]

N_BAYS = 8
BAY_HEIGHT = 0.75  # m
CORNERS = ((0.25, 0.25), (-0.25, 0.25), (-0.25, -0.25), (0.25, -0.25))  # (x, y) of c0..c3, m

#: Shaker DOFs: input 1 at 81 ux, input 2 at 82 uy.
INPUTS: tuple[str, ...] = ("81:ux", "82:uy")
#: Accelerometers at levels 4 and 8: c0 ux, c1 uy, c2 ux, c3 uy.
OUTPUTS: tuple[str, ...] = ("41:ux", "42:uy", "43:ux", "44:uy", "81:ux", "82:uy", "83:ux", "84:uy")
#: The two driving points (output, input).
DRIVING_POINTS: tuple[tuple[str, str], ...] = (("81:ux", "81:ux"), ("82:uy", "82:uy"))

# Sections and materials of the spec (SI).
LONGERON_SECTION = dict(A=1.5675e-4, Iy=1.48073e-8, Iz=1.48073e-8, J=2.21042e-8)
BATTEN_AREA, BATTEN_J = 5.725e-5, 1.87640e-9
DIAGONAL_OD, DIAGONAL_ID = 19.05e-3, 12.69e-3
ALUMINIUM = dict(nu=0.33, rho=2700.0)
POLYCARBONATE = dict(E=2.38e9, nu=0.37, rho=1200.0)
DIAGONAL_END_MASS = 0.06  # kg
JOINT_MASS = {"vertical-plate": 0.05, "regular": 0.01, "mid-plate": 0.10, "top-plate": 0.15}  # kg


def frequency_lines(n: int = 400, fmin: float = 2.0, fmax: float = 56.0) -> np.ndarray:
    """The test's spectral lines, Hz: 400 uniformly spaced from 2 to 56 Hz."""
    return np.linspace(fmin, fmax, n)


@dataclass(frozen=True)
class Parameters:
    """Model parameters of the truss (SI units: Pa, m⁴, m).

    The first seven are the update parameters; ``d_L`` and ``d_M`` are fixed in the study.
    """

    E_L: float = 70e9
    I_batt: float = 0.12e-8
    d_K: float = 0.051
    d_B: float = 0.025
    d_RB: float = 0.013
    d_TP: float = 0.064
    d_MP: float = 0.064
    d_L: float = 0.013
    d_M: float = 0.025

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def with_values(self, **values: float) -> "Parameters":
        unknown = set(values) - {f.name for f in fields(self)}
        if unknown:
            raise ModelError(f"unknown truss parameter(s) {sorted(unknown)}")
        return replace(self, **values)


INITIAL = Parameters()
AS_BUILT = Parameters(E_L=50e9, I_batt=0.09e-8, d_K=0.048, d_B=0.022, d_RB=0.011, d_TP=0.091, d_MP=0.091)
UPDATE_PARAMETERS: tuple[str, ...] = ("E_L", "I_batt", "d_K", "d_B", "d_RB", "d_TP", "d_MP")
#: Relative standard deviations of the update parameters (the W_θθ column of the spec).
PARAMETER_STD: dict[str, float] = {"E_L": 0.10, "I_batt": 0.10, "d_K": 0.50, "d_B": 0.50, "d_RB": 0.50,
                                   "d_TP": 0.20, "d_MP": 0.20}


@dataclass(frozen=True)
class FlexibleBase:
    """Springs and plates at the four level-0 corners instead of a clamp (model-form error).

    Attributes
    ----------
    translational
        Spring stiffness in each translation, N/m.
    rotational
        Spring stiffness in each rotation, N·m/rad.
    plate_mass
        Base-plate mass at each corner, kg.
    plate_inertia
        Rotary inertia of each plate about each axis, kg·m².
    """

    translational: float = 5e7
    rotational: float = 5e4
    plate_mass: float = 0.5
    plate_inertia: float = 1e-4


@dataclass(frozen=True)
class Damage:
    """A damage configuration: diagonals removed and diagonals at half area.

    Attributes
    ----------
    removed
        Diagonal names (``D{bay}F{face}``) taken out with their two end masses.
    half_area
        Diagonals with half the area at the same outer diameter (I and J from the tube
        formula, mass following the area; end masses stay).
    area_loss
        ``(name, loss)`` pairs: diagonals that lost the fraction ``loss`` (0 < loss < 1) of their
        area, at the same outer diameter, like ``half_area`` (which is a loss of 0.5).  Severities
        the catalogue does not hold (the robustness study's unseen severities).
    label
        The configuration's name; ``"undamaged"``, ``"D3F1-50"``, ``"D3F1"``, ``"D3F1+D3F2"``.
    category
        ``undamaged``, ``50%``, ``100%`` or ``double``.
    """

    removed: tuple[str, ...] = ()
    half_area: tuple[str, ...] = ()
    label: str = "undamaged"
    category: str = "undamaged"
    area_loss: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        for name in (*self.removed, *self.half_area, *(n for n, _ in self.area_loss)):
            if not re.fullmatch(r"D[1-9][0-9]*F[0-3]", name):
                raise ModelError(f"damage {self.label!r}: {name!r} is not a diagonal name (D1F0 … D8F3)")
        for name, loss in self.area_loss:
            if isinstance(loss, bool) or not isinstance(loss, (int, float)) or not 0.0 < float(loss) < 1.0:
                raise ModelError(f"damage {self.label!r}: area loss {loss!r} of {name} must lie in (0, 1) "
                                 "(a fraction; removed members go in 'removed')")
        names = [*self.removed, *self.half_area, *(n for n, _ in self.area_loss)]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ModelError(f"damage {self.label!r}: {repeated} given more than once (removed, half area, area loss)")

    @property
    def members(self) -> tuple[str, ...]:
        return (*self.removed, *self.half_area, *(n for n, _ in self.area_loss))

    def area_fraction(self, name: str) -> float:
        """The fraction of its area diagonal ``name`` keeps (0 if removed, 1 if undamaged)."""
        if name in self.removed:
            return 0.0
        if name in self.half_area:
            return 0.5
        return 1.0 - dict(self.area_loss).get(name, 0.0)



def node_id(level: int, corner: int) -> int:
    """Master node id of corner ``c`` (0..3) at level ``L`` (0..8): ``10 L + c + 1``."""
    return 10 * level + corner + 1


def diagonal_names(n_bays: int = N_BAYS) -> list[str]:
    """``D1F0, D1F1, …, D8F3`` in bay-then-face order (the order of the spec's scatter draw)."""
    return [f"D{b}F{f}" for b in range(1, n_bays + 1) for f in range(4)]


_DIAGONAL_CORNERS = {0: (0, 1), 1: (2, 1), 2: (2, 3), 3: (0, 3)}  # odd bays: from (level b−1) → to (level b)


def diagonal_ends(name: str) -> tuple[int, int]:
    """Master nodes (lower end, upper end) of a diagonal ``D{b}F{f}``."""
    bay, face = int(name[1:name.index("F")]), int(name[name.index("F") + 1:])
    lower, upper = _DIAGONAL_CORNERS[face]
    if bay % 2 == 0:
        lower, upper = upper, lower
    return node_id(bay - 1, lower), node_id(bay, upper)


UNDAMAGED = Damage()


def joint_type(level: int, corner: int, n_bays: int = N_BAYS) -> str:
    """``base``, ``vertical-plate``, ``regular``, ``mid-plate`` or ``top-plate``.

    For a truss of other than 8 bays (the scale benchmarks), the mid-plate level is ``n_bays // 2``.
    """
    if level == 0:
        return "base"
    if level == n_bays // 2:
        return "mid-plate"
    if level == n_bays:
        return "top-plate"
    takes_diagonals = corner in ((1, 3) if level % 2 == 1 else (0, 2))
    return "vertical-plate" if takes_diagonals else "regular"


_BATTEN_ARM = {"vertical-plate": "d_B", "regular": "d_RB", "mid-plate": "d_MP", "top-plate": "d_TP"}
_DIAGONAL_ARM = {"vertical-plate": "d_K", "base": "d_K", "mid-plate": "d_MP", "top-plate": "d_TP"}


def arm_parameters(member: str, n_bays: int = N_BAYS) -> tuple[str, str]:
    """Names of the :class:`Parameters` that set the two end arms of a member (its element name).

    >>> arm_parameters("L1C0"), arm_parameters("B4C1"), arm_parameters("D1F0")
    (('d_L', 'd_L'), ('d_MP', 'd_MP'), ('d_K', 'd_K'))
    """
    kind, level = member[0], int(re.match(r"[LBD](\d+)", member).group(1))
    if kind == "L":
        return ("d_L", "d_L")
    if kind == "B":
        c = int(member[member.index("C") + 1:])
        return tuple(_BATTEN_ARM[joint_type(level, corner, n_bays)] for corner in (c, (c + 1) % 4))
    ends = [divmod(node - 1, 10) for node in diagonal_ends(member)]
    return tuple(_DIAGONAL_ARM[joint_type(lv, corner, n_bays)] for lv, corner in ends)


def half_area_diameter(outer: float = DIAGONAL_OD, inner: float = DIAGONAL_ID, fraction: float = 0.5) -> float:
    """Inner diameter of a tube with ``fraction`` of the area at the same outer diameter, m (half: 16.1855 mm)."""
    return math.sqrt(outer**2 - fraction * (outer**2 - inner**2))


def diagonal_section(half_area: bool = False, fraction: float | None = None) -> Section:
    """The diagonals' tube, the half-area one (same outer diameter) of a 50 % case, or one of ``fraction`` of the area."""
    if fraction is not None and fraction != 1.0:
        return Section.round_tube(DIAGONAL_OD, half_area_diameter(fraction=fraction),
                                  name=f"diagonal {100 * (1 - fraction):g}% loss")
    if half_area:
        return Section.round_tube(DIAGONAL_OD, half_area_diameter(), name="diagonal 50%")
    return Section.round_tube(DIAGONAL_OD, DIAGONAL_ID, name="diagonal")


def thinner_tube_part(model: Model, element_id: int, area_fraction: float):
    """The assembled part of diagonal ``element_id`` of a built truss as a tube keeping ``area_fraction`` of its
    area (same outer diameter; 0.5 is the half-area tube exactly): a damaged variant without a rebuild."""
    section = diagonal_section(half_area=True, fraction=None if area_fraction == 0.5 else area_fraction)
    element = replace(model.elements[element_id], section=section)
    return model.element_part(element_id, *element.matrices(model.coordinates))


@dataclass(frozen=True)
class Member:
    """One beam member of the truss, as :func:`build` adds it.

    Attributes
    ----------
    name
        ``L{level}C{corner}``, ``B{level}C{corner}`` or the diagonal's ``D{b}F{f}``.
    kind
        ``longeron``, ``batten`` or ``diagonal``.
    n1, n2
        Master nodes at its ends.
    material, section
        At the parameters it was made for (Pa, kg/m³; m², m⁴).
    arm_names
        The :class:`Parameters` that set its two end arms (:func:`arm_parameters`).
    tags
        Its element tags.
    """

    name: str
    kind: str
    n1: int
    n2: int
    material: Material
    section: Section
    arm_names: tuple[str, str]
    tags: tuple[str, ...]

    def arms(self, params: Parameters) -> tuple[float, float]:
        """The two arm lengths at ``params``, m."""
        return (getattr(params, self.arm_names[0]), getattr(params, self.arm_names[1]))


def _parameters(params: Parameters | Mapping[str, float] | None) -> Parameters:
    if params is None:
        return INITIAL
    if isinstance(params, Parameters):
        return params
    return INITIAL.with_values(**dict(params))


def members(params: Parameters | Mapping[str, float] | None = None, damage: Damage | None = None, *,
            diagonal_modulus_factors: Mapping[str, float] | None = None, modulus_factor: float = 1.0,
            n_bays: int = N_BAYS) -> list[Member]:
    """The beam members of :func:`build` (same arguments), in the order it adds them.

    >>> [(m.name, m.kind, m.arm_names) for m in members()[::40]]
    [('L1C0', 'longeron', ('d_L', 'd_L')), ('B3C0', 'batten', ('d_RB', 'd_B')), ('D5F0', 'diagonal', ('d_MP', 'd_K'))]
    """
    p = _parameters(params)
    damage = UNDAMAGED if damage is None else damage
    factors = dict(diagonal_modulus_factors or {})
    names = diagonal_names(n_bays)
    unknown = set(factors) - set(names)
    if unknown:
        raise ModelError(f"diagonal_modulus_factors: {sorted(unknown)} are not diagonals")
    missing = [n for n in damage.members if n not in set(names)]
    if missing:
        raise ModelError(f"damage {damage.label!r}: {missing} are not diagonals of a {n_bays}-bay truss")
    aluminium = Material(E=p.E_L * modulus_factor, name="longeron aluminium", **ALUMINIUM)
    batten_material = Material(E=70e9 * modulus_factor, name="batten aluminium", **ALUMINIUM)
    longeron = Section(**LONGERON_SECTION, name="longeron")
    batten = Section(A=BATTEN_AREA, Iy=p.I_batt, Iz=p.I_batt, J=BATTEN_J, name="batten")
    full_diagonal, half_diagonal = diagonal_section(), diagonal_section(half_area=True)
    out = []
    for level in range(1, n_bays + 1):
        for c in range(4):
            name = f"L{level}C{c}"
            out.append(Member(name, "longeron", node_id(level - 1, c), node_id(level, c), aluminium, longeron,
                              arm_parameters(name, n_bays), ("longeron", f"bay{level}", f"L{level}")))
    for level in range(1, n_bays + 1):
        for c in range(4):
            name = f"B{level}C{c}"
            out.append(Member(name, "batten", node_id(level, c), node_id(level, (c + 1) % 4), batten_material,
                              batten, arm_parameters(name, n_bays), ("batten", f"level{level}", f"B{level}")))
    materials: dict[float, Material] = {}  # one per modulus factor
    for name in names:
        if name in damage.removed:
            continue
        factor = factors.get(name, 1.0)
        if factor not in materials:
            materials[factor] = Material(E=POLYCARBONATE["E"] * factor * modulus_factor, nu=POLYCARBONATE["nu"],
                                         rho=POLYCARBONATE["rho"], name="polycarbonate")
        material = materials[factor]
        if name in damage.half_area:
            section = half_diagonal
        elif damage.area_fraction(name) != 1.0:
            section = diagonal_section(fraction=damage.area_fraction(name))
        else:
            section = full_diagonal
        out.append(Member(name, "diagonal", *diagonal_ends(name), material, section, arm_parameters(name, n_bays),
                          ("diagonal", f"bay{name[1:name.index('F')]}")))
    return out


def build(params: Parameters | Mapping[str, float] | None = None, damage: Damage | None = None, *,
          base: FlexibleBase | None = None, diagonal_modulus_factors: Mapping[str, float] | None = None,
          modulus_factor: float = 1.0, n_bays: int = N_BAYS, beams: bool = True) -> Model:
    """Build the truss model.

    Parameters
    ----------
    params
        :class:`Parameters` or a mapping of some of them (the rest stay initial).
    damage
        A :class:`Damage` configuration (default undamaged).
    base
        ``None`` for the clamped base of the spec, or a :class:`FlexibleBase` (as-built).
    diagonal_modulus_factors
        Diagonal name → factor on its Young's modulus (as-built member scatter).
    modulus_factor
        Factor on every Young's modulus (temperature variability of the virtual test).
    n_bays
        Bays (8 for the spec's truss; other values build the parametric N-bay truss of the
        scale benchmarks, mid-plate at bay ``n_bays // 2``).
    beams
        ``False`` leaves the members out: nodes, supports, masses and base springs only (the
        fixed part of :class:`~frfdd.structures.fte_parametric.FteParametricModel`; the members
        are :func:`members`).

    Returns
    -------
    Model
        Elements are named (``L{level}C{corner}`` longerons, ``B{level}C{corner}`` battens,
        diagonals by their ``D{b}F{f}`` name) and tagged ``longeron``/``batten``/``diagonal``
        and ``bay{b}`` (longerons also ``L{b}``, battens ``B{level}``: the joint groups of the variants); end
        masses are tagged with their diagonal's name.
    """
    p = _parameters(params)
    damage = UNDAMAGED if damage is None else damage
    specs = members(p, damage, diagonal_modulus_factors=diagonal_modulus_factors, modulus_factor=modulus_factor,
                    n_bays=n_bays)
    model = Model(name=f"FTE truss ({damage.label})")
    for level in range(n_bays + 1):
        for c, (x, y) in enumerate(CORNERS):
            model.add_node(node_id(level, c), (x, y, BAY_HEIGHT * level))
    for member in specs:
        if beams:
            model.add_beam(member.n1, member.n2, member.material, member.section, arms=member.arms(p),
                           name=member.name, tags=member.tags)
        if member.kind != "diagonal":
            continue
        lower, upper, name = member.n1, member.n2, member.name
        axis = model.coords(upper) - model.coords(lower)
        e = axis / np.linalg.norm(axis)
        if (lower - 1) // 10 > 0:
            model.add_mass(lower, DIAGONAL_END_MASS, offset=p.d_M * e, name=f"{name}:m1", tags=(name, "end-mass"))
        model.add_mass(upper, DIAGONAL_END_MASS, offset=-p.d_M * e, name=f"{name}:m2", tags=(name, "end-mass"))

    for level in range(1, n_bays + 1):
        for c in range(4):
            joint = joint_type(level, c, n_bays)
            model.add_mass(node_id(level, c), JOINT_MASS[joint], name=f"J{level}C{c}", tags=("joint-mass", joint))

    for c in range(4):
        node = node_id(0, c)
        if base is None:
            model.fix(node)
        else:
            k = [base.translational] * 3 + [base.rotational] * 3
            model.add_spring(node, k, name=f"base-spring C{c}", tags=("base",))
            model.add_mass(node, base.plate_mass, inertia=[base.plate_inertia] * 3, name=f"base-plate C{c}",
                           tags=("base",))
    return model


def damage_states(n_bays: int = N_BAYS) -> list[Damage]:
    """The 113 configurations: undamaged, 32 × 50 %, 32 × 100 %, 48 × double (pairs within a bay).

    For ``n_bays`` bays: 1 + 4n + 4n + 6n configurations.
    """
    names = diagonal_names(n_bays)
    states = [UNDAMAGED]
    states += [Damage(half_area=(n,), label=f"{n}-50", category="50%") for n in names]
    states += [Damage(removed=(n,), label=n, category="100%") for n in names]
    for bay in range(1, n_bays + 1):
        in_bay = [n for n in names if n.startswith(f"D{bay}F")]
        for i in range(4):
            for j in range(i + 1, 4):
                states.append(Damage(removed=(in_bay[i], in_bay[j]), label=f"{in_bay[i]}+{in_bay[j]}",
                                     category="double"))
    return states
