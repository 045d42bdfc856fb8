"""Element types and their matrices in global axes.

Each element exposes ``nodes`` (the node ids whose six DOFs it couples) and
``matrices(coords)`` returning ``(k, m)`` of size ``6·len(nodes)`` in global axes,
already carried through any rigid arms or offsets to those nodes.  Units: SI
(N/m, N·m/rad, kg, kg·m²).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from frfdd.errors import GeometryError, PropertyError
from frfdd.fe.geometry import local_frame, rigid_offset
from frfdd.fe.geometry import skew as _skew
from frfdd.fe.properties import Material, Section

__all__ = ["beam_local_stiffness", "beam_local_mass", "local_length_derivatives", "beam_local_batch", "Beam",
           "BeamSet", "Rod", "Spring", "PointMass", "Element"]


_XY_BENDING = [1, 5, 7, 11]  # v1 θz1 v2 θz2
_XZ_BENDING = [2, 4, 8, 10]  # w1 θy1 w2 θy2
_XZ_SIGNS = np.outer([1.0, -1.0, 1.0, -1.0], [1.0, -1.0, 1.0, -1.0])  # θy = −dw/dx
_AXIAL, _TWIST = np.ix_([0, 6], [0, 6]), np.ix_([3, 9], [3, 9])
_XY, _XZ = np.ix_(_XY_BENDING, _XY_BENDING), np.ix_(_XZ_BENDING, _XZ_BENDING)
_PAIR_K = np.array([[1.0, -1.0], [-1.0, 1.0]])
_PAIR_M = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0


def beam_local_stiffness(E: float, G: float, A: float, Iy: float, Iz: float, J: float, L: float) -> np.ndarray:
    """12×12 Euler–Bernoulli stiffness in local axes.

    DOF order ``u1 v1 w1 θx1 θy1 θz1 u2 v2 w2 θx2 θy2 θz2``; ``Iz`` acts in the x–y
    plane (``v``, ``θz``), ``Iy`` in the x–z plane (``w``, ``θy = −dw/dx``).
    """
    return beam_local_batch(np.array([L]), np.array([[E * A, G * J, E * Iy, E * Iz, 0.0, 0.0]]))[0][0]


def beam_local_mass(rho: float, A: float, Ip: float, L: float, lumped: bool = False) -> np.ndarray:
    """12×12 beam mass in local axes (same DOF order as :func:`beam_local_stiffness`).

    Consistent: axial ``ρAL/6 [2 1; 1 2]``, torsional ``ρ Ip L/6 [2 1; 1 2]``, and the
    cubic-Hermite bending mass ``ρAL/420 [156 22L 54 −13L; …]`` in both planes (no rotary
    inertia of the section in bending).  Lumped: ``ρAL/2`` on each end's translations and
    ``ρ Ip L/2`` on each end's twist, nothing on the bending rotations.
    """
    return beam_local_batch(np.array([L]), np.array([[0.0, 0.0, 0.0, 0.0, rho * A, rho * Ip]]), lumped)[1][0]


_HERMITE_K = np.array([[12.0, 6.0, -12.0, 6.0], [6.0, 4.0, -6.0, 2.0], [-12.0, -6.0, 12.0, -6.0],
                       [6.0, 2.0, -6.0, 4.0]])
_HERMITE_M = np.array([[156.0, 22.0, 54.0, -13.0], [22.0, 4.0, 13.0, -3.0], [54.0, 13.0, 156.0, -22.0],
                       [-13.0, -3.0, -22.0, 4.0]])
_HERMITE_Q = np.array([[0.0, 1.0, 0.0, 1.0], [1.0, 2.0, 1.0, 2.0]] * 2)  # entry = c L^q (/ L³ or / 420)
_ALL = slice(None)


def beam_local_batch(L: np.ndarray, coefficients: np.ndarray, lumped: np.ndarray | bool = False
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Local stiffness and mass of ``n`` beams at once, ``(n, 12, 12)`` each.

    ``coefficients`` is ``(n, 6)``: ``EA`` (N), ``GJ``, ``EIy``, ``EIz`` (N·m²), ``ρA`` (kg/m) and
    ``ρ Ip`` (kg·m); ``L`` the flexible lengths (m); ``lumped`` one flag or one per beam.  The
    matrices are linear in the coefficients, so ``∂/∂c`` of either is this function at unit ``c``.
    (:func:`beam_local_stiffness` and :func:`beam_local_mass` are this for one beam.)
    """
    L = np.asarray(L, float)
    c = np.asarray(coefficients, float).reshape(L.size, 6)
    col = lambda j: c[:, j, None, None]  # noqa: E731
    Ln = L[:, None, None]
    once, twice = np.minimum(_HERMITE_Q, 1.0), _HERMITE_Q - np.minimum(_HERMITE_Q, 1.0)
    powers = (Ln ** once, Ln ** twice)  # c L L as (c L) L
    k, m = np.zeros((L.size, 12, 12)), np.zeros((L.size, 12, 12))
    k[(_ALL, *_AXIAL)] = col(0) / Ln * _PAIR_K
    k[(_ALL, *_TWIST)] = col(1) / Ln * _PAIR_K
    cube = np.array([length**3 for length in L.tolist()])[:, None, None]  # Python's pow, as the scalar forms had
    bending = _HERMITE_K * powers[0] * powers[1] / cube
    k[(_ALL, *_XY)] = col(3) * bending
    k[(_ALL, *_XZ)] = col(2) * bending * _XZ_SIGNS
    mass = col(4) * Ln
    m[(_ALL, *_AXIAL)] = mass * _PAIR_M
    m[(_ALL, *_TWIST)] = col(5) * Ln * _PAIR_M
    bending = mass * (_HERMITE_M * powers[0] * powers[1] / 420.0)
    m[(_ALL, *_XY)] = bending
    m[(_ALL, *_XZ)] = bending * _XZ_SIGNS
    lumped = np.broadcast_to(np.asarray(lumped, bool), L.shape)
    if lumped.any():
        diag = np.zeros((L.size, 12))
        diag[:, [0, 1, 2, 6, 7, 8]] = (mass[:, 0, 0] / 2.0)[:, None]
        diag[:, [3, 9]] = (col(5)[:, 0, 0] * L / 2.0)[:, None]
        m[lumped] = diag[lumped, :, None] * np.eye(12)
    return k, m


# Powers of the flexible length L in each entry of the local matrices (entry = c · L^power):
# their L-derivatives are entry · power / L.
_STIFFNESS_POWER = np.zeros((12, 12))
_STIFFNESS_POWER[_AXIAL] = _STIFFNESS_POWER[_TWIST] = -1.0
_STIFFNESS_POWER[_XY] = _STIFFNESS_POWER[_XZ] = _HERMITE_Q - 3.0  # c L^q / L³
_MASS_POWER = np.ones((12, 12))
_MASS_POWER[_XY] = _MASS_POWER[_XZ] = _HERMITE_Q + 1.0  # ρAL · c L^q / 420


def local_length_derivatives(k_local: np.ndarray, m_local: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """``∂k/∂L`` and ``∂m/∂L`` of :func:`beam_local_stiffness` / :func:`beam_local_mass` (exact).

    Every entry is a monomial ``c Lᵖ`` (``EA/L``, ``12EI/L³``, ``ρAL·22L/420``…), so its
    derivative is ``p · entry / L``.
    """
    return k_local * _STIFFNESS_POWER / L, m_local * _MASS_POWER / L


def _block_rotation(frame: np.ndarray, blocks: int) -> np.ndarray:
    t = np.zeros((3 * blocks, 3 * blocks))
    for b in range(blocks):
        t[3 * b : 3 * b + 3, 3 * b : 3 * b + 3] = frame
    return t


@dataclass(frozen=True)
class _Base:
    """Fields shared by every element: a name and the groups it belongs to."""

    name: str = field(default="", kw_only=True)
    tags: frozenset[str] = field(default_factory=frozenset, kw_only=True)

    def __post_init__(self) -> None:
        tags = self.tags
        if isinstance(tags, str):
            tags = (tags,)
        object.__setattr__(self, "tags", frozenset(tags))

    @property
    def label(self) -> str:
        return f"{type(self).__name__} {self.name!r}" if self.name else type(self).__name__

    def check(self, coords: Mapping[int, np.ndarray]) -> None:
        """Raise on geometry that makes the element undefined (called when it is added)."""


@dataclass(frozen=True)
class Beam(_Base):
    """3-D Euler–Bernoulli beam between nodes ``n1`` and ``n2`` on optional rigid end arms.

    Parameters
    ----------
    n1, n2
        Node ids at the member's ends (the arms' masters).
    material, section
        See :class:`~frfdd.fe.Material` and :class:`~frfdd.fe.Section`.
    reference
        A vector in the local x–y plane, not parallel to the member; default global Z
        (global X for near-vertical members).
    arms
        Rigid arm lengths ``(d1, d2)`` in m along the member axis: the flexible element runs
        from ``X1 + d1 e`` to ``X2 − d2 e`` (``e`` the unit vector n1→n2), so its length is
        ``L − d1 − d2``; each arm ties its end to the node by ``u = u_node + θ_node × r``.
    lumped
        Lumped instead of consistent mass.
    """

    n1: int
    n2: int
    material: Material
    section: Section
    reference: Sequence[float] | None = None
    arms: tuple[float, float] = (0.0, 0.0)
    lumped: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n1 == self.n2:
            raise GeometryError(f"{self.label} joins node {self.n1} to itself")
        arms = tuple(float(a) for a in self.arms)
        if len(arms) != 2 or any(not np.isfinite(a) or a < 0.0 for a in arms):
            raise PropertyError(f"{self.label}: arms must be two non-negative lengths in m, got {self.arms!r}")
        object.__setattr__(self, "arms", arms)

    @property
    def nodes(self) -> tuple[int, int]:
        return (self.n1, self.n2)

    def geometry(self, coords: Mapping[int, np.ndarray]) -> tuple[np.ndarray, float, float]:
        """Unit axis, node-to-node length and flexible length (m)."""
        axis = coords[self.n2] - coords[self.n1]
        length = float(np.linalg.norm(axis))
        if length <= 1e-12:
            raise GeometryError(f"{self.label} between nodes {self.n1} and {self.n2} has zero length")
        flexible = length - self.arms[0] - self.arms[1]
        if flexible <= 1e-9 * length:
            raise GeometryError(
                f"{self.label}: arms {self.arms} m leave no flexible length on a member of {length:.6g} m"
            )
        return axis / length, length, flexible

    def check(self, coords: Mapping[int, np.ndarray]) -> None:
        self.transformation(coords)

    def transformation(self, coords: Mapping[int, np.ndarray]) -> np.ndarray:
        """12×12 map from the two nodes' global DOFs to the element's local end DOFs."""
        e, _, _ = self.geometry(coords)
        frame = local_frame(e, None if self.reference is None else np.asarray(self.reference, float), self.label)
        arms = np.zeros((12, 12))
        arms[:6, :6] = rigid_offset(self.arms[0] * e)
        arms[6:, 6:] = rigid_offset(-self.arms[1] * e)
        return _block_rotation(frame, 4) @ arms

    def local_matrices(self, coords: Mapping[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and mass of the flexible part in local axes (12×12)."""
        _, _, flexible = self.geometry(coords)
        mat, sec = self.material, self.section
        return (beam_local_stiffness(mat.E, mat.G, sec.A, sec.Iy, sec.Iz, sec.J, flexible),
                beam_local_mass(mat.rho, sec.A, sec.Ip, flexible, self.lumped))

    def matrices(self, coords: Mapping[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and mass (12×12, global axes, on the two nodes' DOFs through the arms)."""
        k_local, m_local = self.local_matrices(coords)
        t = self.transformation(coords)
        return t.T @ k_local @ t, t.T @ m_local @ t

    def arm_derivatives(self, coords: Mapping[int, np.ndarray]) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """``(∂K/∂d1, ∂M/∂d1), (∂K/∂d2, ∂M/∂d2)``: exact derivatives by the arm lengths (per m).

        ``K = Tᵀ k(L) T`` with ``L = ℓ − d1 − d2`` and ``T`` linear in the arms
        (``u_end = u_node + θ_node × d e``), so
        ``∂K/∂d = ∂Tᵀ k T + Tᵀ k ∂T − Tᵀ (∂k/∂L) T``, and the same for M (``BeamSet``).
        """
        beams, arms = BeamSet([self], coords), np.array([self.arms])
        flexible = beams.flexible(arms)
        t, (k, m) = beams.transformation(arms), beam_local_batch(flexible, BeamSet.coefficients([self]), self.lumped)
        dk, dm = local_length_derivatives(k, m, flexible[:, None, None])
        d_k, d_m = beams.arm_derivatives(t, k, dk), beams.arm_derivatives(t, m, dm)
        return (d_k[0, 0], d_m[0, 0]), (d_k[0, 1], d_m[0, 1])


class BeamSet:
    """Many :class:`Beam` s formed together: arrays over a leading axis of ``n`` beams.

    The geometry (axes, lengths, local frames) is fixed when the set is made; arm lengths
    ``(n, 2)`` (m) and section coefficients ``(n, 6)`` (:func:`beam_local_batch`) are given per
    call, so a parametric model forms every beam of a kind at a new point in a few array
    operations, with the same transformation for the matrices and their arm derivatives.

    Parameters
    ----------
    beams
        The beams (their arms, materials and sections are not used: see :meth:`coefficients`).
    coords
        Node id → position, m.
    """

    def __init__(self, beams: Sequence[Beam], coords: Mapping[int, np.ndarray]):
        beams = list(beams)
        axis = np.array([coords[b.n2] - coords[b.n1] for b in beams], float).reshape(len(beams), 3)
        self.length = np.linalg.norm(axis, axis=1)
        if np.any(self.length <= 1e-12):
            bad = beams[int(np.argmax(self.length <= 1e-12))]
            raise GeometryError(f"{bad.label} between nodes {bad.n1} and {bad.n2} has zero length")
        self.axis = axis / self.length[:, None]
        self.labels = [b.label for b in beams]
        self.lumped = np.array([b.lumped for b in beams], bool)
        self.frames = np.array([local_frame(e, None if b.reference is None else np.asarray(b.reference, float),
                                            b.label) for e, b in zip(self.axis, beams)]).reshape(len(beams), 3, 3)
        self._frame_skew = self.frames @ np.array([_skew(e) for e in self.axis]).reshape(len(beams), 3, 3)

    @staticmethod
    def coefficients(beams: Sequence[Beam]) -> np.ndarray:
        """``(n, 6)``: ``EA, GJ, EIy, EIz, ρA, ρ Ip`` of each beam's material and section (SI)."""
        return np.array([[b.material.E * b.section.A, b.material.G * b.section.J, b.material.E * b.section.Iy,
                          b.material.E * b.section.Iz, b.material.rho * b.section.A, b.material.rho * b.section.Ip]
                         for b in beams], float).reshape(len(beams), 6)

    def flexible(self, arms: np.ndarray) -> np.ndarray:
        """Flexible lengths ``ℓ − d1 − d2`` (m) for arms ``(n, 2)``; refuses arms that leave none."""
        arms = np.asarray(arms, float)
        flexible = self.length - arms[:, 0] - arms[:, 1]
        bad = np.flatnonzero(~(flexible > 1e-9 * self.length) | np.any(arms < 0.0, axis=1))
        if bad.size:
            b = int(bad[0])
            raise GeometryError(f"{self.labels[b]}: arms {tuple(arms[b].tolist())} m leave no flexible length on "
                                f"a member of {self.length[b]:.6g} m")
        return flexible

    def transformation(self, arms: np.ndarray) -> np.ndarray:
        """``(n, 12, 12)`` maps from the nodes' global DOFs to the local end DOFs (:meth:`Beam.transformation`)."""
        arms = np.asarray(arms, float)
        t = np.zeros((self.length.size, 12, 12))
        for b in range(4):
            t[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = self.frames
        t[:, 0:3, 3:6] = -arms[:, 0, None, None] * self._frame_skew
        t[:, 6:9, 9:12] = arms[:, 1, None, None] * self._frame_skew
        return t

    @staticmethod
    def to_global(t: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``Tᵀ a T`` for each beam, ``(n, 12, 12)``."""
        return np.swapaxes(t, 1, 2) @ (a @ t)

    def arm_derivatives(self, t: np.ndarray, a: np.ndarray, da: np.ndarray, at: np.ndarray | None = None
                        ) -> np.ndarray:
        """``∂(Tᵀ a T)/∂d_end`` ``(n, 2, 12, 12)`` of a local matrix ``a(L)`` with ``da = ∂a/∂L`` (``at = a T``
        if formed already).  ``∂T/∂d1`` is ``−F [e]×`` in block (0, 1) and ``∂T/∂d2`` is ``F [e]×`` in
        block (2, 3), so ``∂Tᵀ a T`` has three non-zero rows and ``Tᵀ a ∂T`` is its transpose.
        """
        at, tt = a @ t if at is None else at, np.swapaxes(t, 1, 2)
        common = tt @ (da @ t)
        fs_t = np.swapaxes(self._frame_skew, 1, 2)
        out = np.empty((t.shape[0], 2, 12, 12))
        for end, rows, source, sign in ((0, slice(3, 6), slice(0, 3), -1.0), (1, slice(9, 12), slice(6, 9), 1.0)):
            x = np.zeros_like(at)
            x[:, rows, :] = sign * (fs_t @ at[:, source, :])
            out[:, end] = x + np.swapaxes(x, 1, 2) - common
        return out


@dataclass(frozen=True)
class Rod(_Base):
    """Axial and torsional bar between ``n1`` and ``n2`` (no bending stiffness or bending mass).

    Parameters
    ----------
    material
        ``E``, ``G`` and ``rho`` are used.
    A
        Area, m².
    J
        Torsion constant, m⁴ (0 for a pure truss bar).
    Ip
        Polar moment for the torsional mass, m⁴ (default ``J``).
    """

    n1: int
    n2: int
    material: Material
    A: float
    J: float = 0.0
    Ip: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n1 == self.n2:
            raise GeometryError(f"{self.label} joins node {self.n1} to itself")
        if not (np.isfinite(self.A) and self.A > 0.0):
            raise PropertyError(f"{self.label}: area A must be positive, got {self.A!r}")
        if not (np.isfinite(self.J) and self.J >= 0.0):
            raise PropertyError(f"{self.label}: torsion constant J must be non-negative, got {self.J!r}")

    @property
    def nodes(self) -> tuple[int, int]:
        return (self.n1, self.n2)

    def check(self, coords: Mapping[int, np.ndarray]) -> None:
        if np.linalg.norm(coords[self.n2] - coords[self.n1]) <= 1e-12:
            raise GeometryError(f"{self.label} between nodes {self.n1} and {self.n2} has zero length")

    def matrices(self, coords: Mapping[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and mass (12×12, global axes): axial and torsional stiffness, translational and twist mass."""
        axis = coords[self.n2] - coords[self.n1]
        length = float(np.linalg.norm(axis))
        if length <= 1e-12:
            raise GeometryError(f"{self.label} between nodes {self.n1} and {self.n2} has zero length")
        e = axis / length
        mat = self.material
        ip = self.J if self.Ip is None else self.Ip
        # Project along the axis: translations and rotations about e only.
        proj = np.zeros((4, 12))
        proj[0, 0:3] = e
        proj[1, 3:6] = e
        proj[2, 6:9] = e
        proj[3, 9:12] = e
        ka = mat.E * self.A / length
        kt = mat.G * self.J / length
        k4 = np.zeros((4, 4))
        k4[np.ix_([0, 2], [0, 2])] = ka * np.array([[1.0, -1.0], [-1.0, 1.0]])
        k4[np.ix_([1, 3], [1, 3])] = kt * np.array([[1.0, -1.0], [-1.0, 1.0]])
        pair = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
        m12 = np.zeros((12, 12))
        translational = mat.rho * self.A * length * pair  # the bar's mass moves with both ends in all directions
        for d in range(3):
            m12[np.ix_([d, 6 + d], [d, 6 + d])] = translational
        m4 = np.zeros((4, 4))
        m4[np.ix_([1, 3], [1, 3])] = mat.rho * ip * length * pair
        return proj.T @ k4 @ proj, m12 + proj.T @ m4 @ proj


@dataclass(frozen=True)
class Spring(_Base):
    """Linear spring from ``node`` to ground (``node2=None``) or to ``node2``, in global axes.

    A node-to-node spring acts on the difference of the two nodes' DOFs with no moment arm:
    between nodes at different positions it resists rigid rotation, so join coincident
    nodes with it (a joint or bearing model), or use a beam or rod for a member.

    Parameters
    ----------
    stiffness
        Six values ``(kx, ky, kz, krx, kry, krz)`` in N/m and N·m/rad, a mapping from
        component to value (others zero), or a full symmetric 6×6 matrix.
    """

    node: int
    stiffness: object
    node2: int | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        from frfdd.dofs import COMPONENTS

        value = self.stiffness
        if isinstance(value, Mapping):
            unknown = set(value) - set(COMPONENTS)
            if unknown:
                raise PropertyError(f"{self.label}: unknown components {sorted(unknown)}")
            value = [float(value.get(c, 0.0)) for c in COMPONENTS]
        arr = np.asarray(value, dtype=float)
        if arr.shape == (6,):
            arr = np.diag(arr)
        if arr.shape != (6, 6) or not np.all(np.isfinite(arr)):
            raise PropertyError(f"{self.label}: stiffness must be 6 values or a 6×6 matrix of finite numbers")
        if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
            raise PropertyError(f"{self.label}: 6×6 stiffness matrix is not symmetric")
        if np.linalg.eigvalsh(arr).min() < -1e-12 * max(abs(arr).max(), 1e-300) or not np.any(arr):
            raise PropertyError(f"{self.label}: stiffness must be positive semi-definite and not all zero")
        if self.node2 is not None and self.node2 == self.node:
            raise GeometryError(f"{self.label} joins node {self.node} to itself")
        object.__setattr__(self, "stiffness", arr)

    @property
    def nodes(self) -> tuple[int, ...]:
        return (self.node,) if self.node2 is None else (self.node, self.node2)

    def matrices(self, coords: Mapping[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness (6×6 to ground or 12×12 between nodes, global axes) and a zero mass."""
        k6 = self.stiffness
        if self.node2 is None:
            return k6.copy(), np.zeros((6, 6))
        k = np.block([[k6, -k6], [-k6, k6]])
        return k, np.zeros((12, 12))


@dataclass(frozen=True)
class PointMass(_Base):
    """A rigid mass attached to ``node``, its centre at ``offset`` (m) from the node.

    Parameters
    ----------
    mass
        kg.
    inertia
        Rotary inertia about the mass centre, kg·m²: three principal values in global axes,
        or a symmetric 3×3 tensor.  The offset adds its parallel-axis part ``m (|r|² I − r rᵀ)``.
    offset
        Vector from the node to the mass centre, m.
    """

    node: int
    mass: float
    inertia: object = (0.0, 0.0, 0.0)
    offset: Sequence[float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (np.isfinite(self.mass) and self.mass > 0.0):
            raise PropertyError(f"{self.label} at node {self.node}: mass must be positive, got {self.mass!r} kg")
        inertia = np.asarray(self.inertia, dtype=float)
        if inertia.shape == (3,):  # principal values: finite and non-negative is all there is to check
            if not np.all(np.isfinite(inertia)):
                raise PropertyError(f"{self.label} at node {self.node}: inertia must be 3 values or a symmetric 3×3")
            if inertia.min() < 0.0:
                raise PropertyError(f"{self.label} at node {self.node}: inertia must be positive semi-definite")
            inertia = np.diag(inertia)
        else:
            if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)) or not np.allclose(inertia, inertia.T):
                raise PropertyError(f"{self.label} at node {self.node}: inertia must be 3 values or a symmetric 3×3")
            if np.linalg.eigvalsh(inertia).min() < 0.0:
                raise PropertyError(f"{self.label} at node {self.node}: inertia must be positive semi-definite")
        offset = np.asarray(self.offset, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise PropertyError(f"{self.label} at node {self.node}: offset must be three finite numbers (m)")
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "offset", offset)

    @property
    def nodes(self) -> tuple[int]:
        return (self.node,)

    def matrices(self, coords: Mapping[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Zero stiffness and the 6×6 mass at the node, carried from the offset centre."""
        m6 = np.zeros((6, 6))
        m6[:3, :3] = self.mass * np.eye(3)
        m6[3:, 3:] = self.inertia
        t = rigid_offset(self.offset)
        return np.zeros((6, 6)), t.T @ m6 @ t


Element = Beam | Rod | Spring | PointMass
