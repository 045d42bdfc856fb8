"""A Z24-type three-span box-girder bridge (``shared/specs/z24-bridge.md``), for the
damage-function study of the bridge paper.

The girder (14 + 30 + 14 m, 82 beam elements along x, z up) is monolithic with two skewed
piers and rests on three short columns at each abutment; every foundation point carries soil
springs: the paper's stiffness per unit area (N/m³) times a footprint (m²), or times the
footprint's second moment of area (m⁴) for rocking.  Choices made here, beyond the spec:

* **Girder**: A = 4.3 m², concrete 2500 kg/m³ plus 3 t/m of deck finish smeared into the
  density.  Equivalent vertical and lateral bending inertias (0.5 and 40 m⁴), torsion
  constant (2.7 m⁴) and torsional mass moment (35 m⁴) were calibrated once so that the
  initial model meets the spec's check.  Over the piers (±4 m) every stiffness is 1.1 × and
  the area and the torsional mass moment 1.3 × (thicker slabs).  Material ``E₀ = 37.5 GPa``, ``G₀ = 16 GPa``.
* **Piers** (x = 14 and 44 m): a wall 8 m wide and 9 m high, skewed by 10° about the vertical
  (its plane makes 10° with the bridge's transverse axis).  It is modelled as two columns at
  the wall's ends, each tied to the girder node by a rigid link (the width of the pier),
  each on a 6 m × 6 m footing (springs along the global axes; the 10° skew of the footing
  itself is neglected).  The transverse horizontal spring under a pier column acts
  on an *effective* 0.3 m²: calibrated, it stands for the lateral flexibility of the
  pier (cracked wall, footing sliding) that the beam model does not have, and it places
  the transverse mode.
* **Abutments**: three columns (1 m × 1 m, 2 m high, at y = −3.5, 0, +3.5 m) per end, tied to
  the girder's end node by rigid links, on 2 m × 2 m footings (``K_v,c``, ``K_h,c``), with
  ``K_h,ac`` (both horizontal directions) and ``K_v,ac`` (vertical, skin friction) on 4 m²
  around each column's mid-height.  The abutment itself is a
  spring set at the girder end: vertical on 5 m × 2 m (``K_v,a``), horizontal on 26 m² of
  back wall longitudinally and 20 m² transversely (``K_h,a``).
* **Measurement grid**: vertical displacement at 39 girder stations on the centreline and
  on both sidelines 4.3 m either side (``u_z ± 4.3 m · r_x``: a rigid arm across the deck),
  and transverse displacement at 31 centreline stations: 148 quantities.

``scripts/z24_calibration.py`` tabulates how each calibrated value moves each of the first
five frequencies.

>>> model = build()
>>> len(girder_elements(model)), model.assemble().n_dof
(82, 594)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np
import scipy.sparse as sp

from frfdd.errors import ModelError
from frfdd.fe import Material, Model, Section
from frfdd.fe.model import ElementMatrices, stiffness_sum
from frfdd.system import System

__all__ = [
    "BridgeParameters",
    "SPANS",
    "PIER_X",
    "SIDELINE",
    "PAPER_INITIAL_HZ",
    "PAPER_MEASURED_HZ",
    "EXPECTED_TYPES",
    "SOIL_PARAMETERS",
    "build",
    "girder_x",
    "girder_element_centres",
    "girder_elements",
    "girder_stiffness_parts",
    "soil_stiffness",
    "measurement_grid",
    "mode_energy",
    "mode_type",
    "initial_check",
]

SPANS = (14.0, 30.0, 14.0)  # m
ELEMENTS_PER_SPAN = (20, 42, 20)  # 82 girder elements
PIER_X = (14.0, 44.0)  # m
SIDELINE = 4.3  # m from the centreline
PIER_ZONE = 4.0  # m either side of a pier: the thicker section
FIRST_PIER_NODE = 1000  # nodes of the substructure are numbered from here
#: The paper's initial-model frequencies (Hz) of its first five modes.
PAPER_INITIAL_HZ = (3.73, 5.14, 9.64, 10.25, 12.52)
#: The paper's experimental frequencies (Table 2), Hz.
PAPER_MEASURED_HZ = {"undamaged": (3.89, 5.02, 9.80, 10.30, 12.67), "damaged": (3.67, 4.95, 9.21, 9.69, 12.03)}
#: Mode types of the first five modes, in order (spec's check).
EXPECTED_TYPES = ("vertical", "transverse", "bending-torsion", "bending-torsion", "vertical")
#: Updated soil parameters → tag of the springs they scale.
SOIL_PARAMETERS = {"K_vp": "pier-soil-vertical", "K_ha": "abutment-soil-horizontal"}


@dataclass(frozen=True)
class BridgeParameters:
    """Section, material, geometry and soil values of the bridge model (SI).

    Soil stiffnesses are per unit area, N/m³ (the paper's initial values); inertias m⁴;
    lengths and areas m and m²; ``skew_deg`` in degrees.
    """

    E: float = 37.5e9
    G: float = 16.0e9
    rho: float = 2500.0 + 3000.0 / 4.3  # kg/m³: concrete plus 3 t/m of deck finish over A
    A: float = 4.3
    I_vertical: float = 0.5
    I_lateral: float = 40.0
    J: float = 2.7
    I_polar: float = 35.0  # torsional mass moment per unit density and length
    pier_factor: float = 1.1  # stiffness factor over the piers (the area takes 1.3)
    pier_height: float = 9.0
    pier_width: float = 8.0
    skew_deg: float = 10.0
    pier_footing: tuple[float, float] = (6.0, 6.0)  # per column: along the wall × across it
    pier_lateral_area: float = 0.3  # effective area of the transverse spring per column
    abutment_long_area: float = 26.0
    abutment_lat_area: float = 20.0
    K_vp: float = 180e6
    K_hp: float = 210e6
    K_vc: float = 100e6
    K_hc: float = 100e6
    K_va: float = 180e6
    K_ha: float = 200e6
    K_vac: float = 100e6
    K_hac: float = 100e6

    def with_values(self, **values) -> "BridgeParameters":
        """A copy with some values replaced."""
        unknown = set(values) - set(asdict(self))
        if unknown:
            raise ModelError(f"unknown bridge parameter(s) {sorted(unknown)}; known: {sorted(asdict(self))}")
        return replace(self, **values)

    def as_dict(self) -> dict:
        """All values by name."""
        return asdict(self)


def girder_x() -> np.ndarray:
    """Girder node positions along x, m (83 nodes, ids 0…82)."""
    xs = [0.0]
    start = 0.0
    for length, n in zip(SPANS, ELEMENTS_PER_SPAN):
        xs.extend(start + length * (np.arange(1, n + 1) / n))
        start += length
    return np.array(xs)


def girder_element_centres() -> np.ndarray:
    """Centres of the 82 girder elements along x, m (for damage functions)."""
    x = girder_x()
    return 0.5 * (x[:-1] + x[1:])


def _girder_section(p: BridgeParameters, centre: float) -> Section:
    """The box section at an element centre (thicker over the piers), in the beam's local axes.

    The beams' reference vector is global Y, so local y = Y (lateral) and local z = Z:
    ``Iz`` (bending in the local x–y plane) is the lateral inertia.
    """
    over_pier = min(abs(centre - px) for px in PIER_X) < PIER_ZONE
    stiff, heavy = (p.pier_factor, 1.3) if over_pier else (1.0, 1.0)
    return Section(A=p.A * heavy, Iy=p.I_vertical * stiff, Iz=p.I_lateral * stiff, J=p.J * stiff,
                   Ip=p.I_polar * heavy, name="box girder over a pier" if over_pier else "box girder")


def _footing(x_extent: float, y_extent: float) -> tuple[float, float, float]:
    """Area (m²) of a footing ``x_extent × y_extent`` (m, along global x and y) and its second
    moments (m⁴) about the global x axis (rocking r_x: ``x y³/12``) and the y axis (``y x³/12``)."""
    return x_extent * y_extent, x_extent * y_extent**3 / 12.0, y_extent * x_extent**3 / 12.0


def build(params: BridgeParameters | None = None) -> Model:
    """The bridge model.

    Girder elements are named ``G0``…``G81`` (tag ``girder``), girder nodes are ``0``…``82``
    at :func:`girder_x`, the substructure's nodes start at 1000.  Soil springs are split by
    direction so that one soil parameter scales one tag (``pier-soil-vertical``,
    ``pier-soil-horizontal``, ``column-soil``, ``column-around-soil``,
    ``abutment-soil-vertical``, ``abutment-soil-horizontal``; all also ``soil``).
    """
    p = params or BridgeParameters()
    model = Model(name="Z24-type bridge")
    concrete = Material(E=p.E, G=p.G, rho=p.rho, nu=0.2, name="girder concrete")  # nu unused: G is given
    x = girder_x()
    for i, xi in enumerate(x):
        model.add_node(i, (xi, 0.0, 0.0))
    for e in range(x.size - 1):
        model.add_beam(e, e + 1, concrete, _girder_section(p, 0.5 * (x[e] + x[e + 1])), reference=(0.0, 1.0, 0.0),
                       name=f"G{e}", tags=("girder",))
    substructure = Material(E=34e9, rho=2500.0, nu=0.2, name="pier and column concrete")
    next_node = FIRST_PIER_NODE
    skew = math.radians(p.skew_deg)
    along_wall = np.array([math.sin(skew), math.cos(skew), 0.0])
    thickness = 0.8
    half = p.pier_width / 2.0
    column = Section(A=thickness * half, Iy=half * thickness**3 / 12, Iz=thickness * half**3 / 12,
                     J=0.29 * half * thickness**3, name="pier wall half")
    # the wall runs (nearly) along y: its footing's along-wall side is the y extent
    along, across = p.pier_footing
    area, i_about_x, i_about_y = _footing(across, along)
    for k, px in enumerate(PIER_X):
        girder_node = int(np.argmin(np.abs(x - px)))
        for side in (-1.0, 1.0):
            top, base = next_node, next_node + 1
            next_node += 2
            xyz = np.array([x[girder_node], 0.0, 0.0]) + side * half * along_wall
            model.add_node(top, xyz)
            model.add_node(base, xyz + np.array([0.0, 0.0, -p.pier_height]))
            model.add_rigid_link(top, girder_node)
            # reference along the wall: local z lies in the wall's plane (Iz: in-plane bending)
            model.add_beam(base, top, substructure, column, reference=tuple(along_wall), name=f"P{k}{'ab'[side > 0]}",
                           tags=("pier",))
            label = f"pier{k}{'ab'[side > 0]}"
            model.add_spring(base, [0.0, 0.0, p.K_vp * area, p.K_vp * i_about_x, p.K_vp * i_about_y, 0.0],
                             name=f"{label}-v", tags=("pier-soil-vertical", "soil"))
            model.add_spring(base, [p.K_hp * area, p.K_hp * p.pier_lateral_area, 0.0, 0.0, 0.0,
                                    p.K_hp * (i_about_x + i_about_y)], name=f"{label}-h",
                             tags=("pier-soil-horizontal", "soil"))
    col = Section.rectangle(1.0, 1.0, name="abutment column")
    col_area, col_i, _ = _footing(2.0, 2.0)
    ab_area, ab_ix, ab_iy = _footing(2.0, 5.0)
    for k, girder_node in enumerate((0, x.size - 1)):
        for j, y in enumerate((-3.5, 0.0, 3.5)):
            top, mid, base = next_node, next_node + 1, next_node + 2
            next_node += 3
            model.add_node(top, (x[girder_node], y, 0.0))
            model.add_node(mid, (x[girder_node], y, -1.0))
            model.add_node(base, (x[girder_node], y, -2.0))
            model.add_rigid_link(top, girder_node)
            model.add_beam(mid, top, substructure, col, reference=(1.0, 0.0, 0.0), name=f"C{k}{j}u", tags=("column",))
            model.add_beam(base, mid, substructure, col, reference=(1.0, 0.0, 0.0), name=f"C{k}{j}l",
                           tags=("column",))
            model.add_spring(base, [p.K_hc * col_area, p.K_hc * col_area, p.K_vc * col_area, p.K_vc * col_i,
                                    p.K_vc * col_i, p.K_hc * 2 * col_i], name=f"column{k}{j}",
                             tags=("column-soil", "soil"))
            model.add_spring(mid, [p.K_hac * 4.0, p.K_hac * 4.0, p.K_vac * 4.0, 0, 0, 0], name=f"around{k}{j}",
                             tags=("column-around-soil", "soil"))
        model.add_spring(girder_node, [0.0, 0.0, p.K_va * ab_area, p.K_va * ab_ix, p.K_va * ab_iy, 0.0],
                         name=f"abutment{k}-v", tags=("abutment-soil-vertical", "soil"))
        model.add_spring(girder_node, [p.K_ha * p.abutment_long_area, p.K_ha * p.abutment_lat_area, 0.0, 0.0, 0.0,
                                       p.K_ha * (ab_ix + ab_iy)], name=f"abutment{k}-h",
                         tags=("abutment-soil-horizontal", "soil"))
    return model


def girder_elements(model: Model) -> list[int]:
    """Element ids of the girder, ordered along x."""
    ids = [eid for eid, element in model.elements.items() if "girder" in element.tags]
    return sorted(ids, key=lambda eid: int(model.elements[eid].name[1:]))


def girder_stiffness_parts(params: BridgeParameters | None = None) -> dict[str, list[ElementMatrices]]:
    """Per girder element (in x order), the stiffness parts proportional to ``E`` and to ``G``.

    A beam's stiffness is linear in both (``G`` enters only through ``G J``), so the ``G``
    part is the difference of two models whose shear moduli differ by ``G₀``, and the ``E``
    part is the rest.  In the paper's words: the DOFs ``u_x, u_y, u_z, rot_y, rot_z`` carry
    the bending (E) part and ``rot_x`` the torsional (G) part (eqs 14–15).
    """
    p = params or BridgeParameters()
    model = build(p)
    doubled = build(p.with_values(G=2.0 * p.G))
    parts: dict[str, list[ElementMatrices]] = {"E": [], "G": []}
    for eid in girder_elements(model):
        base, more = model.element_matrices(eid), doubled.element_matrices(eid)
        g_part = (more.K - base.K)
        parts["E"].append(ElementMatrices(base.dofs, base.K - g_part, base.M))
        parts["G"].append(ElementMatrices(base.dofs, g_part, base.M))
    return parts


def soil_stiffness(model: Model, system: System, tag: str) -> sp.csr_matrix:
    """The stiffness of the springs tagged ``tag``, in ``system``'s DOFs (a soil-parameter group)."""
    springs = [model.element_matrices(eid) for eid in model.group(tag)]
    return stiffness_sum(springs, np.ones(len(springs)), system.n_dof)


def measurement_grid(system: System) -> tuple[sp.csr_matrix, list[str]]:
    """Observation matrix (measured quantities ``= observation @ u``) and labels of the 148 quantities.

    Vertical displacement at 39 girder stations on the centreline and on both sidelines
    (``u_z ± b r_x`` through a rigid arm of ``b = 4.3`` m across the deck), transverse
    displacement at 31 centreline stations.
    """
    x = girder_x()
    vertical = np.unique(np.round(np.linspace(0, x.size - 1, 39)).astype(int))
    transverse = np.unique(np.round(np.linspace(0, x.size - 1, 31)).astype(int))
    rows, cols, vals, labels = [], [], [], []

    def add(terms: Sequence[tuple[tuple[int, str], float]], label: str) -> None:
        row = len(labels)
        for dof, value in terms:
            if dof in system.dofs and value != 0.0:
                rows.append(row)
                cols.append(system.index(dof))
                vals.append(value)
        labels.append(label)

    for line, b in (("centre", 0.0), ("side+", SIDELINE), ("side-", -SIDELINE)):
        for n in vertical:
            add([((int(n), "uz"), 1.0), ((int(n), "rx"), b)], f"{line} uz @ {x[n]:.2f} m")
    for n in transverse:
        add([((int(n), "uy"), 1.0)], f"centre uy @ {x[n]:.2f} m")
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(labels), system.n_dof)), labels


def mode_energy(shape: np.ndarray, system: System) -> dict[str, float]:
    """Fractions of a mode's girder kinetic energy in ``vertical`` (u_z), ``transverse`` (u_y),
    ``torsion`` (r_x) and ``axial`` (u_x) motion (bending rotations are left out)."""
    shape = np.asarray(shape, dtype=float)
    weighted = system.M @ shape
    names = {"uz": "vertical", "uy": "transverse", "rx": "torsion", "ux": "axial"}
    energy = dict.fromkeys(names.values(), 0.0)
    for i, (node, comp) in enumerate(system.dofs):
        if node < FIRST_PIER_NODE and comp in names:
            energy[names[comp]] += shape[i] * weighted[i]
    total = sum(energy.values())
    return {key: value / total for key, value in energy.items()}


def mode_type(shape: np.ndarray, system: System) -> str:
    """``vertical`` (≥ 75 % of the girder's energy in u_z), ``transverse`` (≥ 60 % in u_y),
    ``bending-torsion`` (≥ 15 % in each of u_z and r_x) or ``other``."""
    energy = mode_energy(shape, system)
    if energy["vertical"] >= 0.75:
        return "vertical"
    if energy["transverse"] >= 0.60:
        return "transverse"
    if energy["vertical"] >= 0.15 and energy["torsion"] >= 0.15:
        return "bending-torsion"
    return "other"


def initial_check(system: System, modes, tolerance: float = 0.10) -> list[dict]:
    """The spec's initial-model check, per mode: type, frequency and deviation from the paper's.

    Parameters
    ----------
    system, modes
        The assembled model and (at least) its first five modes.
    tolerance
        Allowed relative frequency deviation.

    Returns
    -------
    list of dict
        ``mode, expected_type, type, model_hz, paper_hz, deviation, ok``.
    """
    rows = []
    for k, (expected, paper) in enumerate(zip(EXPECTED_TYPES, PAPER_INITIAL_HZ)):
        kind = mode_type(modes.shapes[:, k], system)
        freq = float(modes.freqs[k])
        deviation = freq / paper - 1.0
        rows.append({"mode": k + 1, "expected_type": expected, "type": kind, "model_hz": freq, "paper_hz": paper,
                     "deviation": deviation, "ok": kind == expected and abs(deviation) <= tolerance})
    return rows
