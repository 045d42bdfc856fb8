"""The finite-element model: nodes, elements, rigid links, supports, assembly.

Assembly works in two spaces.  Every node owns six *node DOFs*; elements add
their matrices there.  A sparse constraint map ``T`` then takes node DOFs to the
*system DOFs* — the free DOFs of the nodes that are not slaves of a rigid link —
and the system matrices are ``Tᵀ K T`` and ``Tᵀ M T``.  Slave DOFs are
eliminated exactly (``u_s = u_m + θ_m × r``, ``θ_s = θ_m``), fixed DOFs are dropped.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import scipy.sparse as sp

from frfdd.dofs import COMPONENTS, Dof, DofIndex
from frfdd.errors import GeometryError, ModelError, RigidLinkError, UnconnectedNodeError, UnknownNodeError
from frfdd.fe.elements import Beam, Element, PointMass, Rod, Spring
from frfdd.fe.geometry import rigid_offset
from frfdd.fe.properties import Material, Section
from frfdd.system import System

__all__ = ["Model", "RigidLink", "ElementMatrices", "stiffness_sum"]


@dataclass(frozen=True)
class RigidLink:
    """Node ``slave`` rides rigidly on node ``master`` (offset = slave − master position)."""

    slave: int
    master: int


@dataclass(frozen=True)
class ElementMatrices:
    """One element's contribution in system DOFs.

    Attributes
    ----------
    dofs
        Positions (rows of the system matrices) the element touches.
    K, M
        Dense stiffness and mass blocks on those rows, ``K_sys[ix_(dofs, dofs)] += K``.
    """

    dofs: np.ndarray
    K: np.ndarray
    M: np.ndarray


def stiffness_sum(elements: Sequence[ElementMatrices], weights: Sequence[float], n_dof: int) -> sp.csr_matrix:
    """``Σ_e w_e K_e`` in system DOFs (``n_dof × n_dof``), skipping zero weights.

    >>> a = ElementMatrices(np.array([0, 1]), np.array([[1.0, -1.0], [-1.0, 1.0]]), np.zeros((2, 2)))
    >>> b = ElementMatrices(np.array([1, 2]), np.array([[1.0, -1.0], [-1.0, 1.0]]), np.zeros((2, 2)))
    >>> stiffness_sum([a, b], [2.0, 3.0], 3).toarray().tolist()
    [[2.0, -2.0, 0.0], [-2.0, 5.0, -3.0], [0.0, -3.0, 3.0]]
    """
    rows, cols, vals = [], [], []
    for element, weight in zip(elements, weights, strict=True):
        if weight == 0.0:
            continue
        r, c = np.meshgrid(element.dofs, element.dofs, indexing="ij")
        rows.append(r.ravel())
        cols.append(c.ravel())
        vals.append((weight * np.asarray(element.K)).ravel())
    if not vals:
        return sp.csr_matrix((n_dof, n_dof))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_dof, n_dof))


class Model:
    """A 3-D finite-element model built by ``add_*`` calls and assembled to a :class:`~frfdd.System`.

    Examples
    --------
    A steel cantilever, 1 m, 10 elements; its first bending frequency against
    ``(1.8751)² / (2π L²) · √(EI/ρA)``:

    >>> import numpy as np
    >>> model = Model()
    >>> steel = Material(E=210e9, rho=7850.0, nu=0.3)
    >>> section = Section.rectangle(0.02, 0.01)
    >>> for i in range(11):
    ...     _ = model.add_node(i, (0.1 * i, 0.0, 0.0))
    >>> for i in range(10):
    ...     _ = model.add_beam(i, i + 1, steel, section)
    >>> model.fix(0)
    >>> system = model.assemble()
    >>> system.n_dof
    60
    >>> import scipy.linalg
    >>> f = np.sqrt(scipy.linalg.eigh(system.K.toarray(), system.M.toarray(), eigvals_only=True)[0]) / (2 * np.pi)
    >>> exact = 1.8751**2 / (2 * np.pi) * np.sqrt(210e9 * section.Iy / (7850.0 * section.A))
    >>> bool(abs(f / exact - 1) < 1e-4)
    True
    """

    def __init__(self, name: str = ""):
        self.name = name
        self._coords: dict[int, np.ndarray] = {}
        self._elements: dict[int, Element] = {}
        self._names: dict[str, int] = {}
        self._links: dict[int, RigidLink] = {}
        self._fixed: dict[int, set[str]] = {}
        self._next_id = 0
        self._constraint_cache: tuple | None = None  # reset by every change of nodes, links or supports
        self._beam_matrices: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # formed when the beam is added
        self._transforms: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # see _element_transform
        self._transforms_of: tuple | None = None  # the constraint map they belong to

    # ------------------------------------------------------------------ nodes
    def add_node(self, node: int, xyz: Sequence[float]) -> int:
        """Add node ``node`` (a non-negative int) at ``xyz`` (m); returns the id."""
        if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or node < 0:
            raise ModelError(f"node id must be a non-negative integer, got {node!r}")
        node = int(node)
        if node in self._coords:
            raise ModelError(f"node {node} already exists (at {self._coords[node].tolist()} m)")
        xyz_arr = np.asarray(xyz, dtype=float)
        if xyz_arr.shape != (3,) or not np.all(np.isfinite(xyz_arr)):
            raise GeometryError(f"node {node}: coordinates must be three finite numbers (m), got {xyz!r}")
        xyz_arr.setflags(write=False)  # positions are fixed once given (element matrices are cached)
        self._coords[node] = xyz_arr
        self._constraint_cache = None
        return node

    def coords(self, node: int) -> np.ndarray:
        """Position of a node, m."""
        self._require_node(node, "coords")
        return self._coords[node].copy()

    @property
    def nodes(self) -> list[int]:
        """Node ids in ascending order."""
        return sorted(self._coords)

    def _require_node(self, node: int, where: str) -> None:
        if node not in self._coords:
            raise UnknownNodeError(f"{where}: node {node!r} does not exist in the model")

    # --------------------------------------------------------------- elements
    def add_element(self, element: Element) -> int:
        """Add any element object; returns its element id (an int, in order of addition)."""
        for node in element.nodes:
            self._require_node(node, element.label)
        if element.name:
            if element.name in self._names:
                raise ModelError(f"element name {element.name!r} is already used by element {self._names[element.name]}")
        # Geometry checks (zero length, arms, reference vector) happen now, not at assembly time;
        # a beam's check is the forming of its matrices, which are kept for assembly.
        eid = self._next_id
        if isinstance(element, Beam):
            self._beam_matrices[eid] = element.matrices(self._coords)
        else:
            element.check(self._coords)
        self._next_id += 1
        self._elements[eid] = element
        if element.name:
            self._names[element.name] = eid
        return eid

    def add_beam(self, n1: int, n2: int, material: Material, section: Section, *, reference=None,
                 arms: tuple[float, float] = (0.0, 0.0), lumped: bool = False, name: str = "",
                 tags: Iterable[str] = ()) -> int:
        """Add a 3-D Euler–Bernoulli beam (see :class:`~frfdd.fe.Beam`); returns its element id."""
        return self.add_element(Beam(n1, n2, material, section, reference, arms, lumped, name=name,
                                     tags=frozenset(tags)))

    def add_rod(self, n1: int, n2: int, material: Material, A: float, J: float = 0.0, *, Ip=None,
                name: str = "", tags: Iterable[str] = ()) -> int:
        """Add an axial–torsional rod (see :class:`~frfdd.fe.Rod`); returns its element id."""
        return self.add_element(Rod(n1, n2, material, A, J, Ip, name=name, tags=frozenset(tags)))

    def add_spring(self, node: int, stiffness, node2: int | None = None, *, name: str = "",
                   tags: Iterable[str] = ()) -> int:
        """Add a spring to ground or between two nodes (see :class:`~frfdd.fe.Spring`)."""
        return self.add_element(Spring(node, stiffness, node2, name=name, tags=frozenset(tags)))

    def add_mass(self, node: int, mass: float, *, inertia=(0.0, 0.0, 0.0), offset=(0.0, 0.0, 0.0),
                 name: str = "", tags: Iterable[str] = ()) -> int:
        """Add a point mass with rotary inertia and an offset (see :class:`~frfdd.fe.PointMass`)."""
        return self.add_element(PointMass(node, mass, inertia, offset, name=name, tags=frozenset(tags)))

    @property
    def elements(self) -> dict[int, Element]:
        """Element id → element (a copy of the mapping)."""
        return dict(self._elements)

    def element_id(self, name: str) -> int:
        """Element id of a named element."""
        try:
            return self._names[name]
        except KeyError:
            raise ModelError(f"no element is named {name!r}") from None

    def group(self, tag: str) -> list[int]:
        """Ids of the elements carrying ``tag`` (an error if none does)."""
        ids = [eid for eid, el in self._elements.items() if tag in el.tags]
        if not ids:
            known = sorted({t for el in self._elements.values() for t in el.tags})
            raise ModelError(f"no element carries the tag {tag!r} (tags in the model: {known})")
        return ids

    # -------------------------------------------------------- constraints
    def add_rigid_link(self, slave: int, master: int) -> None:
        """Tie node ``slave`` rigidly to node ``master``: ``u_s = u_m + θ_m × r``, ``θ_s = θ_m``.

        The slave's DOFs are eliminated from the system.  A slave may not be fixed, slaved
        twice, or a master of another link, and the master may not be a slave.  Supports go
        on the master (before or after linking).
        """
        self._require_node(slave, "rigid link slave")
        self._require_node(master, "rigid link master")
        if slave == master:
            raise RigidLinkError(f"rigid link ties node {slave} to itself")
        if slave in self._links:
            raise RigidLinkError(f"node {slave} is already a slave of node {self._links[slave].master}")
        if master in self._links:
            raise RigidLinkError(
                f"master node {master} is itself a slave of node {self._links[master].master}; "
                "link the slave to that node instead"
            )
        if any(link.master == slave for link in self._links.values()):
            raise RigidLinkError(f"node {slave} is the master of another rigid link and cannot become a slave")
        if self._fixed.get(slave):
            raise RigidLinkError(
                f"rigid link onto fixed node: slave node {slave} has fixed DOFs {sorted(self._fixed[slave])}; "
                "a slave's DOFs are eliminated through its master, so support the master instead"
            )
        self._links[slave] = RigidLink(slave, master)
        self._constraint_cache = None

    def fix(self, node: int, components: str | Iterable[str] = "all") -> None:
        """Fix (support) DOFs of a node: ``"all"``, one component or several (``"ux uy"``)."""
        self._require_node(node, "support")
        comps = COMPONENTS if components == "all" else (
            components.split() if isinstance(components, str) else list(components))
        for comp in comps:
            if comp not in COMPONENTS:
                raise ModelError(f"support at node {node}: unknown component {comp!r}")
        if node in self._links:
            raise RigidLinkError(f"node {node} is a slave of node {self._links[node].master}; fix the master instead")
        self._fixed.setdefault(node, set()).update(comps)
        self._constraint_cache = None

    # ---------------------------------------------------------- assembly
    def _check_connected(self) -> None:
        touched: set[int] = set()
        for el in self._elements.values():
            touched.update(el.nodes)
        for link in self._links.values():
            if link.slave in touched:
                touched.add(link.master)
            touched.add(link.slave)  # a slave has no DOFs of its own: its link is enough
        loose = [n for n in self.nodes if n not in touched and len(self._fixed.get(n, ())) < 6]
        if loose:
            raise UnconnectedNodeError(
                f"node(s) {loose[:10]}{'…' if len(loose) > 10 else ''} carry no element, mass or spring "
                "and are not fully fixed"
            )

    def system_dofs(self) -> DofIndex:
        """The system's DOFs: free components of the nodes that are not slaves, by node then component."""
        dofs: list[Dof] = []
        for node in self.nodes:
            if node in self._links:
                continue
            fixed = self._fixed.get(node, set())
            dofs.extend((node, c) for c in COMPONENTS if c not in fixed)
        return DofIndex(dofs)

    def constraint_map(self) -> tuple[sp.csr_matrix, DofIndex, dict[int, int]]:
        """Sparse map ``T`` (node DOFs → system DOFs), the system DOFs, and node → first node-DOF row."""
        if self._constraint_cache is None:
            self._constraint_cache = self._build_constraint_map()
        return self._constraint_cache

    def _build_constraint_map(self) -> tuple[sp.csr_matrix, DofIndex, dict[int, int]]:
        dofs = self.system_dofs()
        node_row = {node: 6 * i for i, node in enumerate(self.nodes)}
        rows, cols, vals = [], [], []
        for node in self.nodes:
            base = node_row[node]
            if node in self._links:
                master = self._links[node].master
                t = rigid_offset(self._coords[node] - self._coords[master])
                for a in range(6):
                    for b in range(6):
                        if t[a, b] != 0.0 and (master, COMPONENTS[b]) in dofs:
                            rows.append(base + a)
                            cols.append(dofs.index((master, COMPONENTS[b])))
                            vals.append(t[a, b])
                continue
            for a, comp in enumerate(COMPONENTS):
                if (node, comp) in dofs:
                    rows.append(base + a)
                    cols.append(dofs.index((node, comp)))
                    vals.append(1.0)
        t_map = sp.csr_matrix((vals, (rows, cols)), shape=(6 * len(self.nodes), len(dofs)))
        return t_map, dofs, node_row

    def _element_rows(self, element: Element, node_row: Mapping[int, int]) -> np.ndarray:
        return np.concatenate([np.arange(node_row[n], node_row[n] + 6) for n in element.nodes])

    def assemble(self, *, stiffness_factors: Mapping[int, float] | None = None,
                 mass_factors: Mapping[int, float] | None = None, removed: Iterable[int] = (),
                 name: str | None = None) -> System:
        """Assemble the sparse system matrices.

        Parameters
        ----------
        stiffness_factors, mass_factors
            Element id → factor on that element's stiffness or mass (default 1).
        removed
            Element ids left out (a removed member and, if listed, its masses).

        Returns
        -------
        System
            ``M`` (kg, kg·m²) and ``K`` (N/m, N·m/rad) over the free master DOFs.
        """
        self._check_connected()
        if not self._elements:
            raise ModelError("the model has no elements")
        removed_set = set(removed)
        for eid in list(removed_set) + list(stiffness_factors or {}) + list(mass_factors or {}):
            if eid not in self._elements:
                raise ModelError(f"element id {eid!r} does not exist in the model")
        factors_k, factors_m = stiffness_factors or {}, mass_factors or {}
        parts = []
        for eid, element in self._elements.items():
            if eid not in removed_set:
                k, m = self._element_km(eid)
                parts.append((eid, k * factors_k.get(eid, 1.0), m * factors_m.get(eid, 1.0)))
        K, M = self.assemble_parts(parts)
        return System(M=M, K=K, dofs=self.constraint_map()[1], name=self.name if name is None else name)

    def assemble_parts(self, parts: Iterable[tuple[int, np.ndarray, np.ndarray]]) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Sum element-level matrices into system DOFs: ``Σ Tᵀ k_e T``, ``Σ Tᵀ m_e T`` (sparse, symmetrised).

        Parameters
        ----------
        parts
            ``(element id, k, m)`` with ``k``, ``m`` on the element's node DOFs (6 per node, the
            element's node order): its matrices, or their derivatives by a parameter.
        """
        t_map, dofs, node_row = self.constraint_map()
        k_rows, k_cols, k_vals, m_vals = [], [], [], []
        for eid, k, m in parts:
            idx = self._element_rows(self._elements[eid], node_row)
            r, c = np.meshgrid(idx, idx, indexing="ij")
            k_rows.append(r.ravel())
            k_cols.append(c.ravel())
            k_vals.append(np.asarray(k).ravel())
            m_vals.append(np.asarray(m).ravel())
        n_all = 6 * len(self.nodes)
        if not k_vals:
            empty = sp.csr_matrix((len(dofs), len(dofs)))
            return empty, empty.copy()
        rows, cols = np.concatenate(k_rows), np.concatenate(k_cols)
        k_all = sp.csr_matrix((np.concatenate(k_vals), (rows, cols)), shape=(n_all, n_all))
        m_all = sp.csr_matrix((np.concatenate(m_vals), (rows, cols)), shape=(n_all, n_all))
        t_t = t_map.T.tocsr()
        K = t_t @ k_all @ t_map
        M = t_t @ m_all @ t_map
        # Symmetrise away round-off of the products (exact symmetry is part of the contract).
        return ((K + K.T) * 0.5).tocsr(), ((M + M.T) * 0.5).tocsr()

    @property
    def coordinates(self) -> Mapping[int, np.ndarray]:
        """Node id → position (m), read-only: what element ``matrices(coords)`` methods take."""
        return MappingProxyType(self._coords)

    def element_matrices(self, element_id: int) -> ElementMatrices:
        """One element's stiffness and mass in system DOFs (for low-rank updates and sensitivities)."""
        if element_id not in self._elements:
            raise ModelError(f"element id {element_id!r} does not exist in the model")
        return self.element_part(element_id, *self._element_km(element_id))

    def _element_km(self, element_id: int) -> tuple[np.ndarray, np.ndarray]:
        cached = self._beam_matrices.get(element_id)
        return cached if cached is not None else self._elements[element_id].matrices(self._coords)

    def element_part(self, element_id: int, k: np.ndarray, m: np.ndarray) -> ElementMatrices:
        """Any pair of matrices on an element's node DOFs (e.g. its derivatives) in system DOFs."""
        if element_id not in self._elements:
            raise ModelError(f"element id {element_id!r} does not exist in the model")
        used, t_e = self._element_transform(element_id)
        return ElementMatrices(dofs=used, K=t_e.T @ k @ t_e, M=t_e.T @ m @ t_e)

    def _element_transform(self, element_id: int) -> tuple[np.ndarray, np.ndarray]:
        """System DOFs an element touches and its dense map from them to its node DOFs; kept until
        the constraint map changes (a catalogue forms thousands of element parts)."""
        current = self.constraint_map()
        if self._transforms_of is not current:  # another constraint map: the kept maps are stale
            self._transforms, self._transforms_of = {}, current
        cached = self._transforms.get(element_id)
        if cached is None:
            t_map, _, node_row = current
            t_e = t_map[self._element_rows(self._elements[element_id], node_row), :].toarray()
            used = np.flatnonzero(np.any(t_e != 0.0, axis=0))
            t_e = np.ascontiguousarray(t_e[:, used])
            used.flags.writeable = t_e.flags.writeable = False  # shared by every part of this element
            cached = self._transforms[element_id] = (used, t_e)
        return cached

    def __repr__(self) -> str:
        return (f"<Model {self.name!r}: {len(self._coords)} nodes, {len(self._elements)} elements, "
                f"{len(self._links)} rigid links>")
