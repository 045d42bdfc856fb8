"""Independent simulator of a braced 3-D steel frame: the "truth" of a damage-detection benchmark.

Nothing here uses frfdd: elements, FRFs and the simulated test are written from textbook formulas
with numpy, scipy and pyuff only.  The structure: 4 storeys of 3.5 m, 2 x 2 bays of 6 m, floor
beams along x and y at levels 1-4, an X of two pin-ended rods on every perimeter panel (64
braces), base springs in all 6 DOFs.  SI units throughout (m, kg, s, N, Pa; frequencies in Hz).

Node ids: ``100 * level + 10 * ix + iy + 1`` with grid indices ``ix, iy`` in 0..2, so 101 is level
1 at (0, 0) m and 423 level 4 at (12, 12) m (the formula has no node 433).  Midspan nodes of
subdivided members (not used by default) are numbered 1001, 1002, ...  DOF labels are
``"node:comp"`` with comp in ux uy uz rx ry rz.

Elements (tags in brackets): columns ``S{s}C{ix}{iy}``, storey s = 1..4 [columns,
columns-storey{s}]; beams ``L{l}X{ix}{iy}`` from grid (ix, iy) to (ix + 1, iy) and ``L{l}Y{ix}{iy}``
to (ix, iy + 1) at level l [beams, beams-level{l}]; braces ``S{s}F{f}B{b}{a|b}`` [braces,
storey{s}, S{s}F{f}B{b}]: face F0 is y = 0, F1 x = 12, F2 y = 12, F3 x = 0 m, bay B0/B1 spans grid
index 0-1 / 1-2 along the face, diagonal ``a`` rises towards larger coordinates, ``b`` crosses
it; base springs ``G{ix}{iy}`` [base]; slab masses ``P{node}`` [masses, level{l}].
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg

COMPONENTS = ("ux", "uy", "uz", "rx", "ry", "rz")
GRID = (0, 1, 2)
LEVELS = (0, 1, 2, 3, 4)
FACES = {0: ((0, 0), (1, 0)), 1: ((2, 0), (0, 1)), 2: ((0, 2), (1, 0)), 3: ((0, 0), (0, 1))}
"""Face -> (grid index of its first column line, grid step along the face)."""
INPUTS = ("401:ux", "423:uy")
OUTPUTS = tuple(f"{lv}{corner}:{c}" for lv in (1, 2, 3, 4) for corner in ("01", "23") for c in ("ux", "uy"))
N_LINES = 400
F_MIN, F_MAX = 2.0, 27.0
"""Frequency band, Hz: about half the first and a bit above the 16th natural frequency."""


def lines() -> np.ndarray:
    """The 400 uniform frequency lines of the test, Hz.

    >>> f = lines(); (f.size, float(f[0]), float(f[-1]))
    (400, 2.0, 27.0)
    """
    return np.linspace(F_MIN, F_MAX, N_LINES)


def node_id(level: int, ix: int, iy: int) -> int:
    """Node number of a grid node.

    >>> node_id(1, 0, 0), node_id(4, 2, 2)
    (101, 423)
    """
    return 100 * level + 10 * ix + iy + 1


@dataclass(frozen=True)
class FrameParams:
    """Geometry, sections, materials, supports and slab masses of the frame (SI units).

    Columns are HE 240 B with the strong axis bending in x; beams IPE 360 with the web vertical.
    ``beam_I_plan`` (m^4) is the in-plane bending inertia of a floor beam with its slab strip,
    steel-equivalent (a 0.15 m concrete slab, E = 30 GPa, 3.8 m effective width): it makes
    each floor a nearly rigid diaphragm (the steel alone, 1.04e-5 m^4, would let the inner
    column lines sway on their own).  Braces are CHS 193.7 x 6 tubes.  The base springs are
    ``k_t`` (N/m) in ux, uy, uz and ``k_t * rotation_ratio`` (N m/rad) in rx, ry, rz.  Slab masses
    (kg) are lumped at the level nodes by tributary area: corner, edge-middle and centre nodes.
    ``column_elements``/``beam_elements`` > 1 subdivide the members (one is within 0.25 % of four up
    to the 24th mode; subdivided open-section beams then need ``beam_J`` ~ 1e-4 m^4 for their
    slab-restrained torsion, else local St-Venant torsion modes appear near 14 Hz).
    """

    E: float = 210e9
    nu: float = 0.3
    rho: float = 7850.0
    bay: float = 6.0
    storey_height: float = 3.5
    column_A: float = 1.06e-2
    column_I_strong: float = 1.126e-4
    column_I_weak: float = 3.923e-5
    column_J: float = 1.027e-6
    beam_A: float = 7.27e-3
    beam_I_strong: float = 1.627e-4
    beam_I_weak: float = 1.043e-5
    beam_I_plan: float = 0.1
    beam_J: float = 3.73e-7
    brace_A: float = 3.5e-3
    k_t: float = 1e9
    rotation_ratio: float = 1.0
    mass_corner: float = 4.5e3
    mass_edge: float = 9.0e3
    mass_centre: float = 18.0e3
    column_elements: int = 1
    beam_elements: int = 1


@dataclass(frozen=True)
class Element:
    """One element: its name, member (the name damage factors refer to), tags, DOF labels and
    stiffness ``K`` (N/m, N m/rad) and mass ``M`` (kg, kg m^2) in the order of ``dofs``."""

    name: str
    member: str
    tags: tuple[str, ...]
    dofs: tuple[str, ...]
    K: np.ndarray
    M: np.ndarray


@dataclass
class Model:
    """An assembled model: ``K`` and ``M`` over ``dofs``, its elements, and ``K_base`` (the base
    springs' part of ``K``, which does not follow the steel's Young's modulus)."""

    K: np.ndarray
    M: np.ndarray
    dofs: list[str]
    elements: list[Element]
    K_base: np.ndarray


# --------------------------------------------------------------------------- elements
def _hermite(EI: float, m: float, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Cubic-Hermite bending stiffness and consistent mass for (v1, v1', v2, v2')."""
    k = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                              [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L**2, -6 * L, 4 * L**2]])
    mm = m * L / 420 * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                                 [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L**2, -22 * L, 4 * L**2]])
    return k, mm


def local_axes(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Rows e1 (along the member), e2, e3 of a member's local frame (local = R @ global): e2 is
    global z made normal to the member, or global x for a (near-)vertical member; e3 = e1 x e2."""
    e1 = np.asarray(x2, float) - np.asarray(x1, float)
    e1 /= np.linalg.norm(e1)
    ref = np.array([1.0, 0.0, 0.0]) if abs(e1[2]) > 0.9 else np.array([0.0, 0.0, 1.0])
    e2 = ref - (ref @ e1) * e1
    e2 /= np.linalg.norm(e2)
    return np.vstack([e1, e2, np.cross(e1, e2)])


def beam_element(x1, x2, *, E: float, G: float, rho: float, A: float, Iy: float, Iz: float,
                 J: float, Ip: float) -> tuple[np.ndarray, np.ndarray]:
    """12 x 12 Euler-Bernoulli beam stiffness and consistent mass in global axes.

    Axial EA/L [1 -1; -1 1] and rho A L/6 [2 1; 1 2]; torsion GJ/L and rho Ip L/6 [2 1; 1 2];
    bending in both planes by the cubic-Hermite stiffness and rho A L/420 mass matrices.

    Parameters
    ----------
    x1, x2
        End positions, m.
    E, G, rho
        Young's and shear moduli (Pa), density (kg/m^3).
    A, Iy, Iz, J, Ip
        Area (m^2); second moments (m^4) for bending in the local e1-e3 plane (``Iy``) and e1-e2
        plane (``Iz``, displacement along e2); torsion constant and polar moment (m^4).

    Returns
    -------
    K, M
        (12, 12) in N/m, N/rad, N m/rad and kg, kg m, kg m^2; DOFs ux uy uz rx ry rz of node 1,
        then node 2.
    """
    R = local_axes(x1, x2)
    L = float(np.linalg.norm(np.asarray(x2, float) - np.asarray(x1, float)))
    k, m = np.zeros((12, 12)), np.zeros((12, 12))
    for idx, stiff, inertia in (([0, 6], E * A, rho * A), ([3, 9], G * J, rho * Ip)):
        k[np.ix_(idx, idx)] += stiff / L * np.array([[1.0, -1.0], [-1.0, 1.0]])
        m[np.ix_(idx, idx)] += inertia * L / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    # x-y plane: (v, rz) with rz = dv/dx; x-z plane: (w, ry) with ry = -dw/dx
    for idx, inertia_2, sign in (([1, 5, 7, 11], Iz, 1.0), ([2, 4, 8, 10], Iy, -1.0)):
        kb, mb = _hermite(E * inertia_2, rho * A, L)
        s = np.diag([1.0, sign, 1.0, sign])
        k[np.ix_(idx, idx)] += s @ kb @ s
        m[np.ix_(idx, idx)] += s @ mb @ s
    T = np.kron(np.eye(4), R)
    return T.T @ k @ T, T.T @ m @ T


def rod_element(x1, x2, *, E: float, rho: float, A: float) -> tuple[np.ndarray, np.ndarray]:
    """Pin-ended rod from ``x1`` to ``x2`` (m) of modulus ``E`` (Pa), density ``rho`` (kg/m^3)
    and area ``A`` (m^2): K = EA/L [n n^T, -n n^T; -n n^T, n n^T] (N/m), n the unit axis, and the
    consistent mass rho A L/6 [2 I, I; I, 2 I] (kg), on ux uy uz of node 1 then node 2."""
    d = np.asarray(x2, float) - np.asarray(x1, float)
    L = float(np.linalg.norm(d))
    n = d / L
    return (np.kron(np.array([[1.0, -1.0], [-1.0, 1.0]]), np.outer(n, n)) * E * A / L,
            np.kron(np.array([[2.0, 1.0], [1.0, 2.0]]), np.eye(3)) * rho * A * L / 6.0)


# --------------------------------------------------------------------------- the frame
def brace_names() -> list[str]:
    """The 64 braces: storey 1..4, then face F0..F3, bay B0/B1, diagonal a/b."""
    return [f"S{s}F{f}B{b}{d}" for s in (1, 2, 3, 4) for f in FACES for b in (0, 1) for d in "ab"]


def panels() -> dict[str, tuple[str, str]]:
    """The 32 X panels ``S{s}F{f}B{b}`` -> their two braces (hardly distinguishable by FRFs)."""
    return {f"S{s}F{f}B{b}": (f"S{s}F{f}B{b}a", f"S{s}F{f}B{b}b")
            for s in (1, 2, 3, 4) for f in FACES for b in (0, 1)}


def column_names() -> list[str]:
    """The 36 columns ``S{s}C{ix}{iy}``."""
    return [f"S{s}C{ix}{iy}" for s in (1, 2, 3, 4) for ix in GRID for iy in GRID]


def beam_names() -> list[str]:
    """The 48 floor beams ``L{l}X{ix}{iy}`` and ``L{l}Y{ix}{iy}``."""
    return [f"L{lv}{d}{ix}{iy}" for lv in (1, 2, 3, 4) for d in "XY" for ix in GRID for iy in GRID
            if (d == "X" and ix < 2) or (d == "Y" and iy < 2)]


def outside_patterns() -> dict[str, dict[str, tuple[float, float]]]:
    """Damage patterns not of the kind "one brace removed or at 50 %", name -> damage."""
    return {"column S1C00 at 40 %": {"S1C00": (0.4, 1.0)},
            "braces S1F0B0a and S3F1B1b removed": {"S1F0B0a": (0.0, 0.0), "S3F1B1b": (0.0, 0.0)},
            "panel S2F3B0 both braces at 70 %": {"S2F3B0a": (0.7, 1.0), "S2F3B0b": (0.7, 1.0)}}


def coordinates(params: FrameParams = FrameParams()) -> dict[int, np.ndarray]:
    """Grid node -> (x, y, z) position, m."""
    return {node_id(lv, ix, iy): np.array([ix * params.bay, iy * params.bay, lv * params.storey_height])
            for lv in LEVELS for ix in GRID for iy in GRID}


def _members(params: FrameParams) -> list[tuple[str, str, tuple[str, ...], int, int]]:
    """(member name, kind, tags, node 1, node 2) of every column, beam and brace."""
    out = []
    for s, ix, iy in itertools.product((1, 2, 3, 4), GRID, GRID):
        out.append((f"S{s}C{ix}{iy}", "column", ("columns", f"columns-storey{s}"),
                    node_id(s - 1, ix, iy), node_id(s, ix, iy)))
    for name in beam_names():
        lv, d, ix, iy = int(name[1]), name[2], int(name[3]), int(name[4])
        jx, jy = (ix + 1, iy) if d == "X" else (ix, iy + 1)
        out.append((name, "beam", ("beams", f"beams-level{lv}"), node_id(lv, ix, iy), node_id(lv, jx, jy)))
    for name in brace_names():
        s, f, b, d = int(name[1]), int(name[3]), int(name[5]), name[6]
        (gx, gy), (sx, sy) = FACES[f]
        lo, hi = (gx + b * sx, gy + b * sy), (gx + (b + 1) * sx, gy + (b + 1) * sy)
        ends = (node_id(s - 1, *lo), node_id(s, *hi)) if d == "a" else (node_id(s - 1, *hi), node_id(s, *lo))
        out.append((name, "brace", ("braces", f"storey{s}", name[:6]), *ends))
    return out


def _labels(node: int, comps=COMPONENTS) -> tuple[str, ...]:
    return tuple(f"{node}:{c}" for c in comps)


@functools.lru_cache(maxsize=8)
def _nominal_elements(params: FrameParams) -> tuple[Element, ...]:
    """Columns, beams and braces at factor 1, then the slab masses (cached per ``params``)."""
    p, xyz, elements, next_node = params, coordinates(params), [], 1001
    G = p.E / (2.0 * (1.0 + p.nu))  # shear modulus, Pa
    col = dict(A=p.column_A, Iz=p.column_I_strong, Iy=p.column_I_weak, J=p.column_J,
               Ip=p.column_I_strong + p.column_I_weak)
    beam = dict(A=p.beam_A, Iz=p.beam_I_strong, Iy=p.beam_I_plan, J=p.beam_J, Ip=p.beam_I_strong + p.beam_I_weak)
    for name, kind, tags, n1, n2 in _members(params):
        if kind == "brace":
            k_e, m_e = rod_element(xyz[n1], xyz[n2], E=p.E, rho=p.rho, A=p.brace_A)
            elements.append(Element(name, name, tags, _labels(n1, COMPONENTS[:3]) + _labels(n2, COMPONENTS[:3]),
                                    k_e, m_e))
            continue
        n_sub = p.column_elements if kind == "column" else p.beam_elements
        chain = [n1, *range(next_node, next_node + n_sub - 1), n2]
        for j, node in enumerate(chain[1:-1], start=1):  # midspan nodes of a subdivided member
            xyz[node] = xyz[n1] + j / n_sub * (xyz[n2] - xyz[n1])
        next_node += n_sub - 1
        for j, (a, b) in enumerate(itertools.pairwise(chain)):
            k_e, m_e = beam_element(xyz[a], xyz[b], E=p.E, G=G, rho=p.rho, **(col if kind == "column" else beam))
            elements.append(Element(name if n_sub == 1 else f"{name}.{j}", name, tags,
                                    _labels(a) + _labels(b), k_e, m_e))
    for lv, ix, iy in itertools.product(LEVELS[1:], GRID, GRID):
        n = node_id(lv, ix, iy)
        m = (p.mass_corner, p.mass_edge, p.mass_centre)[(ix == 1) + (iy == 1)]
        elements.append(Element(f"P{n}", f"P{n}", ("masses", f"level{lv}"), _labels(n, COMPONENTS[:3]),
                                np.zeros((3, 3)), m * np.eye(3)))
    return tuple(elements)


def assemble(elements: list[Element]) -> Model:
    """Dense K and M over every DOF of the elements (nodes ascending, components in order)."""
    nodes = sorted({int(d.split(":")[0]) for e in elements for d in e.dofs})
    dofs = [lab for n in nodes for lab in _labels(n)]
    index = {lab: i for i, lab in enumerate(dofs)}
    K, M, K_base = (np.zeros((len(dofs), len(dofs))) for _ in range(3))
    for e in elements:
        ix = np.ix_(*(2 * [[index[d] for d in e.dofs]]))
        K[ix] += e.K
        M[ix] += e.M
        if "base" in e.tags:
            K_base[ix] += e.K
    return Model(K, M, dofs, elements, K_base)


def build(params: FrameParams = FrameParams(), brace_factors: dict[str, float] | None = None,
          column_factors: dict[str, float] | None = None, brace_mass_factors: dict[str, float] | None = None,
          *, mass_factors: dict[str, float] | None = None, k_t: float | None = None) -> Model:
    """Assemble the frame.

    Parameters
    ----------
    params
        The frame.
    brace_factors, column_factors
        Stiffness factors of braces, and of columns or beams, by member name (default 1).
    brace_mass_factors, mass_factors
        Mass factors of braces, and of any member (default 1).  A brace with stiffness and mass
        factor 0 is removed (its DOFs stay, held by the rest of the frame).  Unknown names fail.
    k_t
        Base translational spring, N/m (default ``params.k_t``).

    Returns
    -------
    Model
        ``K`` (N/m ...), ``M`` (kg ...), DOF labels and the elements, whose contributions add up
        to ``K`` and ``M``.
    """
    stiffness = {**(brace_factors or {}), **(column_factors or {})}
    mass = {**(brace_mass_factors or {}), **(mass_factors or {})}
    unknown = (set(stiffness) | set(mass)) - {m[0] for m in _members(params)}
    if unknown:
        raise KeyError(f"unknown members {sorted(unknown)}")
    elements = [dataclasses.replace(e, K=stiffness.get(e.member, 1.0) * e.K, M=mass.get(e.member, 1.0) * e.M)
                for e in _nominal_elements(params)]
    kt = params.k_t if k_t is None else k_t
    for ix, iy in itertools.product(GRID, GRID):
        elements.append(Element(f"G{ix}{iy}", f"G{ix}{iy}", ("base",), _labels(node_id(0, ix, iy)),
                                np.diag([kt] * 3 + [kt * params.rotation_ratio] * 3), np.zeros((6, 6))))
    return assemble(elements)


# --------------------------------------------------------------------------- dynamics
def modes(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (Hz, ascending) and mass-normalised real mode shapes (columns)."""
    lam, phi = scipy.linalg.eigh(K, M)
    return np.sqrt(np.abs(lam)) / (2 * np.pi), phi


def accelerance(freq_hz: np.ndarray, phi: np.ndarray, zeta: np.ndarray, freqs: np.ndarray,
                rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Accelerance (m/s^2 per N) by modal superposition over ALL given modes.

    H(w) = -w^2 sum_k phi_k phi_k^T / (w_k^2 - w^2 + 2 i zeta_k w_k w); ``phi`` mass-normalised,
    ``rows``/``cols`` DOF indices of outputs/inputs.  Returns (n_freq, n_out, n_in) complex.
    """
    wk, w = 2 * np.pi * np.asarray(freq_hz), 2 * np.pi * np.asarray(freqs)[:, None]
    d = -w**2 / (wk**2 - w**2 + 2j * np.asarray(zeta) * wk * w)  # (n_freq, n_modes)
    residues = phi[rows][:, None, :] * phi[cols][None, :, :]  # (n_out, n_in, n_modes)
    return (d @ residues.reshape(-1, residues.shape[2]).T).reshape(len(w), len(rows), len(cols))


@dataclass
class AsBuilt:
    """One realisation of the real structure (see :func:`as_built`).

    ``stiffness`` holds the member stiffness factors (braces, columns, beams), ``k_t`` the base
    spring (N/m) and ``zeta`` one modal damping ratio per mode, by mode order.
    """

    realisation: int
    params: FrameParams
    stiffness: dict[str, float]
    k_t: float
    zeta: np.ndarray = field(repr=False)

    def model(self, damage: dict[str, tuple[float, float]] | None = None) -> Model:
        """The assembled structure with ``damage`` (member -> (stiffness, mass factor))."""
        damage = damage or {}
        stiffness = {n: f * damage.get(n, (1.0, 1.0))[0] for n, f in self.stiffness.items()}
        mass = {n: float(v[1]) for n, v in damage.items()}  # an unknown name fails in build
        return build(self.params, stiffness, mass_factors=mass, k_t=self.k_t)


def as_built(realisation: int, params: FrameParams = FrameParams()) -> AsBuilt:
    """The as-built structure number ``realisation``, drawn with ``default_rng([2024, realisation])``.

    Braces x (1 + 0.07 z), columns and beams x (1 + 0.02 z) (independent z each); base k_t
    log-uniform in [2e8, 5e9] N/m; modal damping ratios uniform in [0.01, 0.02].
    """
    rng = np.random.default_rng([2024, realisation])
    braces, frame = brace_names(), column_names() + beam_names()
    stiffness = dict(zip(braces, 1.0 + 0.07 * rng.standard_normal(len(braces))))
    stiffness.update(zip(frame, 1.0 + 0.02 * rng.standard_normal(len(frame))))
    k_t = float(np.exp(rng.uniform(np.log(2e8), np.log(5e9))))
    return AsBuilt(realisation, params, stiffness, k_t, rng.uniform(0.01, 0.02, len(build(params).dofs)))


def measure(as_built: AsBuilt, damage: dict[str, tuple[float, float]] | None, n_sets: int, seed: int, *,
            noise: float = 0.01, n_avg: int = 20, temperature_std: float = 0.002,
            damping_std: float = 0.10) -> tuple[np.ndarray, list[str], list[str], np.ndarray]:
    """Simulate ``n_sets`` measured sets of H1 accelerances of the as-built structure.

    Parameters
    ----------
    as_built, damage
        The structure and its damage, member -> (stiffness factor, mass factor), or None.
    n_sets, seed
        Sets to draw; set k uses ``default_rng([seed, realisation, k])`` whatever the damage.
    noise
        Output noise std of channel c relative to sqrt(mean over lines of sum_i |H0_ci|^2),
        H0 the undamaged as-built accelerances (so it is fixed per channel).
    n_avg
        Blocks per line: unit-variance circular complex Gaussian forces F, responses
        Y = H F + N (N circular complex Gaussian), H1 = S_YF S_FF^-1 per line.
    temperature_std, damping_std
        Per set, every Young's modulus x (1 + N(0, temperature_std^2)) (not the base springs)
        and every modal damping ratio x (1 + N(0, damping_std^2)).

    Returns
    -------
    freqs, outputs, inputs, H1
        Lines (Hz), output and input labels, and H1 (n_sets, n_freq, 16, 2) in m/s^2 per N.
    """
    freqs, outputs, inputs = lines(), list(OUTPUTS), list(INPUTS)
    model, nominal = as_built.model(damage), as_built.model()
    rows, cols = (np.array([model.dofs.index(d) for d in labels]) for labels in (outputs, inputs))
    H0 = accelerance(*modes(nominal.K, nominal.M), as_built.zeta, freqs, rows, cols)
    sigma = noise * np.sqrt(np.mean(np.sum(np.abs(H0) ** 2, axis=2), axis=0))  # (n_out,)
    n_f, n_o, n_i = len(freqs), len(outputs), len(inputs)
    out = np.empty((n_sets, n_f, n_o, n_i), dtype=complex)
    # K(d) = K_base + (1 + d) K_steel; with M = L L^T the problem becomes the standard symmetric
    # eigenproblem of L^-1 K(d) L^-T, whose eigenvectors v give phi = L^-T v (mass-normalised)
    L_inv = scipy.linalg.solve_triangular(np.linalg.cholesky(model.M), np.eye(len(model.dofs)), lower=True)
    A_base, A_steel = (L_inv @ X @ L_inv.T for X in (model.K_base, model.K - model.K_base))
    back = L_inv.T[np.r_[rows, cols]]  # rows of L^-T at the sensor DOFs
    for k in range(n_sets):
        rng = np.random.default_rng([seed, as_built.realisation, k])
        delta = temperature_std * rng.standard_normal()
        zeta = as_built.zeta * (1.0 + damping_std * rng.standard_normal(as_built.zeta.size))
        lam, v = scipy.linalg.eigh(A_base + (1.0 + delta) * A_steel)
        H = accelerance(np.sqrt(np.abs(lam)) / (2 * np.pi), back @ v, zeta, freqs, np.arange(n_o),
                        np.arange(n_o, n_o + n_i))
        F = (rng.standard_normal((n_f, n_avg, n_i)) + 1j * rng.standard_normal((n_f, n_avg, n_i))) / np.sqrt(2)
        N = (rng.standard_normal((n_f, n_avg, n_o)) + 1j * rng.standard_normal((n_f, n_avg, n_o))) / np.sqrt(2)
        Y = F @ np.swapaxes(H, 1, 2) + sigma * N  # (n_freq, n_avg, n_out): Y = H F + N per block
        Syf = np.swapaxes(Y, 1, 2) @ F.conj()  # sum over blocks of Y F^H
        Sff = np.swapaxes(F, 1, 2) @ F.conj()  # sum over blocks of F F^H
        # H1 = Syf Sff^-1  <=>  Sff^T H1^T = Syf^T
        out[k] = np.swapaxes(np.linalg.solve(np.swapaxes(Sff, 1, 2), np.swapaxes(Syf, 1, 2)), 1, 2)
    return freqs, outputs, inputs, out


# --------------------------------------------------------------------------- files
def write_frfdd_matrices(path: str | Path, params: FrameParams = FrameParams()
                         ) -> tuple[np.ndarray, list[str], list[str]]:
    """Write the analyst's model (nominal braces, members and base springs) as ``.npz``.

    Arrays (``numpy.savez``, no pickles): ``K`` (N/m ...), ``M`` (kg ...), ``dofs``,
    ``element_names``, ``element_tags`` (``;``-joined) and per element k ``element_dofs_{k}``,
    ``element_K_{k}``, ``element_M_{k}``; the contributions add up to K and M.

    Returns
    -------
    freqs, outputs, inputs
        The test's lines (Hz) and sensor labels.
    """
    model = build(params)
    arrays = {"K": model.K, "M": model.M, "dofs": np.array(model.dofs),
              "element_names": np.array([e.name for e in model.elements]),
              "element_tags": np.array([";".join(e.tags) for e in model.elements])}
    for k, e in enumerate(model.elements):
        arrays[f"element_dofs_{k}"] = np.array(e.dofs)
        arrays[f"element_K_{k}"], arrays[f"element_M_{k}"] = e.K, e.M
    np.savez(path, **arrays)
    return lines(), list(OUTPUTS), list(INPUTS)


def write_set_uff(folder: str | Path, freqs: np.ndarray, outputs: list[str], inputs: list[str],
                  H: np.ndarray, name: str = "set.uff") -> Path:
    """Write one set of accelerances H (n_freq, n_out, n_in), m/s^2 per N, as binary UFF 58b.

    Function type 4 (FRF), ordinate 12 (acceleration) over 13 (force), uneven abscissa in Hz so
    that every line is stored exactly; directions 1..6 = ux uy uz rx ry rz.  Replaces
    ``folder/name``.
    """
    import pyuff

    path = Path(folder) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        path.unlink()
    x, records = np.asarray(freqs, dtype=float), []
    for (o, out), (i, inp) in itertools.product(enumerate(outputs), enumerate(inputs)):
        (rn, rc), (fn, fc) = out.split(":"), inp.split(":")
        records.append(pyuff.prepare_58(
            binary=1, id1=f"FRF {out} / {inp}", func_type=4, rsp_node=int(rn), rsp_dir=COMPONENTS.index(rc) + 1,
            ref_node=int(fn), ref_dir=COMPONENTS.index(fc) + 1, ord_data_type=6, abscissa_spacing=0,
            abscissa_spec_data_type=18, abscissa_axis_units_lab="Hz", ordinate_spec_data_type=12,
            ordinate_axis_units_lab="m/s^2", orddenom_spec_data_type=13, orddenom_axis_units_lab="N",
            x=x, data=np.asarray(H[:, o, i], dtype=complex)))
    pyuff.UFF(str(path)).write_sets(records, mode="add")
    return path
