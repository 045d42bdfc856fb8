"""Damage functions (bridge paper, eqs 9–13 and 18–19): piecewise-linear correction fields.

A correction factor per element, ``X_e = X_e,0 (1 − a_e)``, is approximated on a coarse mesh of
*damage elements* by triangular (hat) functions: ``a = N p``, with ``N[e, j] = N_j(x_e)`` the
j-th hat function at element e's centre.  The Jacobian with respect to the few multipliers
``p`` follows from the element-level one, ``J_p = J_a N``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.updating.parameters import UpdateError

__all__ = ["DamageFunctions", "UniformFunction"]


@dataclass(frozen=True)
class DamageFunctions:
    """Hat functions on a 1-D mesh of damage elements, evaluated at finite-element centres.

    Parameters
    ----------
    centres
        Coordinate of each finite element's centre along the line, m (``n_elements``).
    nodes
        Coordinates of the damage-mesh nodes, m, ascending (``n_damage_elements + 1``).
    held_zero
        Indices of mesh nodes whose function is left out (the correction is held at zero
        there), e.g. ``(0, -1)`` for the two ends.

    Examples
    --------
    Four elements under two damage elements with the ends held: one function, peaked in the middle.

    >>> df = DamageFunctions(centres=[0.5, 1.5, 2.5, 3.5], nodes=[0.0, 2.0, 4.0], held_zero=(0, -1))
    >>> df.matrix.ravel().tolist()
    [0.25, 0.75, 0.75, 0.25]
    """

    centres: Sequence[float]
    nodes: Sequence[float]
    held_zero: Sequence[int] = ()

    def __post_init__(self) -> None:
        centres = np.asarray(self.centres, dtype=float)
        nodes = np.asarray(self.nodes, dtype=float)
        if nodes.ndim != 1 or nodes.size < 2 or np.any(np.diff(nodes) <= 0):
            raise UpdateError("damage-mesh nodes must be at least two ascending coordinates")
        if np.any(centres < nodes[0] - 1e-12) or np.any(centres > nodes[-1] + 1e-12):
            raise UpdateError(f"element centres lie outside the damage mesh [{nodes[0]:g}, {nodes[-1]:g}] m")
        held = sorted({int(h) % nodes.size for h in self.held_zero})
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "held_zero", tuple(held))

    @property
    def free_nodes(self) -> list[int]:
        """Mesh nodes that carry a function."""
        return [j for j in range(self.nodes.size) if j not in self.held_zero]

    @property
    def n_functions(self) -> int:
        return len(self.free_nodes)

    @property
    def matrix(self) -> np.ndarray:
        """``N`` (n_elements × n_functions)."""
        identity = np.eye(self.nodes.size)
        columns = [np.interp(self.centres, self.nodes, identity[j]) for j in self.free_nodes]
        return np.column_stack(columns) if columns else np.zeros((self.centres.size, 0))

    def corrections(self, p: Sequence[float]) -> np.ndarray:
        """Element correction factors ``a = N p``."""
        p = np.asarray(p, dtype=float)
        if p.shape != (self.n_functions,):
            raise UpdateError(f"{self.n_functions} multipliers expected, got shape {p.shape}")
        return self.matrix @ p

    def field(self, p: Sequence[float], x: Sequence[float]) -> np.ndarray:
        """The piecewise-linear correction at coordinates ``x`` (m), for plots."""
        values = np.zeros(self.nodes.size)
        values[self.free_nodes] = np.asarray(p, dtype=float)
        return np.interp(np.asarray(x, dtype=float), self.nodes, values)

    def field_matrix(self, x: Sequence[float]) -> np.ndarray:
        """The functions at coordinates ``x`` (m), ``(len(x), n_functions)``: ``field(p, x) = F p``.

        >>> DamageFunctions([0.5, 1.5], [0.0, 1.0, 2.0], held_zero=(0, -1)).field_matrix([0.5, 1.0]).ravel().tolist()
        [0.5, 1.0]
        """
        identity = np.eye(self.nodes.size)
        x = np.asarray(x, dtype=float)
        columns = [np.interp(x, self.nodes, identity[j]) for j in self.free_nodes]
        return np.column_stack(columns) if columns else np.zeros((x.size, 0))

    def holding(self, nodes: Sequence[int]) -> "DamageFunctions":
        """The same mesh with further nodes held at zero (node indices into ``nodes``)."""
        return DamageFunctions(self.centres, self.nodes, tuple(self.held_zero) + tuple(int(j) for j in nodes))

    def bisected(self, around: Sequence[int], *, min_length: float = 0.0) -> "DamageFunctions":
        """The coarse-to-fine step (bridge paper, section 2.2): the damage elements on either
        side of the nodes ``around`` (indices into ``nodes``) halved, each new mid-node carrying
        a function; held nodes stay held.  An element shorter than ``2 min_length`` (m) is not
        halved.  Any field of this mesh is one of the refined mesh (same values at the old nodes).

        >>> df = DamageFunctions([1.0, 3.0, 5.0, 7.0], [0.0, 4.0, 8.0], held_zero=(0, -1))
        >>> fine = df.bisected([1])
        >>> fine.nodes.tolist(), fine.held_zero
        ([0.0, 2.0, 4.0, 6.0, 8.0], (0, 4))
        """
        nodes = self.nodes
        added = set()
        for j in sorted({int(j) % nodes.size for j in around}):
            for a, b in ((j - 1, j), (j, j + 1)):
                if 0 <= a and b < nodes.size and nodes[b] - nodes[a] >= 2.0 * min_length - 1e-12:
                    added.add(0.5 * (nodes[a] + nodes[b]))
        fine = np.array(sorted(set(nodes.tolist()) | added))
        held = [int(np.flatnonzero(np.isclose(fine, nodes[h], rtol=0.0, atol=1e-9))[0]) for h in self.held_zero]
        return DamageFunctions(self.centres, fine, tuple(held))

    def without(self, nodes: Sequence[int]) -> "DamageFunctions":
        """The mesh with some nodes (indices into ``nodes``, not the two ends) taken out: the
        field is then interpolated across them (a refinement the data do not resolve undone).

        >>> DamageFunctions([1.0, 3.0], [0.0, 2.0, 3.0, 4.0], held_zero=(0, -1)).without([2]).nodes.tolist()
        [0.0, 2.0, 4.0]
        """
        drop = {int(j) % self.nodes.size for j in nodes}
        if drop & {0, self.nodes.size - 1}:
            raise UpdateError("the end nodes of a damage mesh cannot be taken out")
        keep = [j for j in range(self.nodes.size) if j not in drop]
        held = [keep.index(h) for h in self.held_zero if h in keep]
        return DamageFunctions(self.centres, self.nodes[keep], tuple(held))


@dataclass(frozen=True)
class UniformFunction:
    """One constant correction over all elements (``a_e = p``), with the interface of
    :class:`DamageFunctions` (the coarsest mesh: one function, no element held).

    >>> UniformFunction(3).corrections([0.2]).tolist()
    [0.2, 0.2, 0.2]
    """

    n_elements: int

    @property
    def n_functions(self) -> int:
        """Always 1."""
        return 1

    @property
    def matrix(self) -> np.ndarray:
        """``N`` = a column of ones."""
        return np.ones((self.n_elements, 1))

    def corrections(self, p: Sequence[float]) -> np.ndarray:
        """Element correction factors (all ``p[0]``)."""
        return np.full(self.n_elements, float(np.asarray(p, dtype=float).reshape(-1)[0]))

    def field(self, p: Sequence[float], x: Sequence[float]) -> np.ndarray:
        """The constant correction at coordinates ``x``."""
        return np.full(np.shape(x), float(np.asarray(p, dtype=float).reshape(-1)[0]))

    def field_matrix(self, x: Sequence[float]) -> np.ndarray:
        """A column of ones at coordinates ``x``."""
        return np.ones((np.size(x), 1))
