"""DOF labels: ``"node:comp"`` strings and ``(node, comp)`` tuples.

A DOF is a node id (a non-negative ``int``) and a component, one of
``ux uy uz rx ry rz`` (translations in m, rotations in rad).  Internally a DOF
is the tuple ``(node, comp)``; both spellings are accepted wherever a DOF is
asked for.

>>> parse_dof("81:ux")
(81, 'ux')
>>> parse_dof((82, "uy"))
(82, 'uy')
>>> format_dof((41, "rz"))
'41:rz'
>>> parse_dofs(("81:ux", "82:uy"))
[(81, 'ux'), (82, 'uy')]
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Union

import numpy as np

from frfdd.errors import UnknownDofError

__all__ = ["COMPONENTS", "Dof", "DofLike", "parse_dof", "parse_dofs", "format_dof", "DofIndex"]

COMPONENTS: tuple[str, ...] = ("ux", "uy", "uz", "rx", "ry", "rz")
"""The six components of a node, in the order used for every node's DOFs."""

_COMP_INDEX = {c: i for i, c in enumerate(COMPONENTS)}

Dof = tuple[int, str]
DofLike = Union[str, tuple[int, str]]


def parse_dof(dof: DofLike) -> Dof:
    """Return the ``(node, comp)`` tuple of a DOF given as ``"node:comp"`` or a tuple.

    Raises
    ------
    UnknownDofError
        If the label is malformed or the component is not one of ``ux uy uz rx ry rz``.
    """
    if isinstance(dof, str):
        node_text, sep, comp = dof.strip().partition(":")
        if not sep:
            raise UnknownDofError(f"DOF label {dof!r} is not of the form 'node:comp', e.g. '81:ux'")
        try:
            node = int(node_text)
        except ValueError:
            raise UnknownDofError(f"DOF label {dof!r}: node {node_text!r} is not an integer") from None
    elif isinstance(dof, tuple) and len(dof) == 2:
        node, comp = dof
        if isinstance(node, (bool, np.bool_)) or not isinstance(node, (int, np.integer)):
            raise UnknownDofError(f"DOF {dof!r}: node must be an integer")
        node = int(node)
    else:
        raise UnknownDofError(f"DOF {dof!r} is neither 'node:comp' nor (node, comp)")
    comp = str(comp).strip().lower()
    if comp not in _COMP_INDEX:
        raise UnknownDofError(f"DOF {dof!r}: component {comp!r} is not one of {' '.join(COMPONENTS)}")
    if node < 0:
        raise UnknownDofError(f"DOF {dof!r}: node id must be non-negative")
    return (node, comp)


def parse_dofs(dofs: DofLike | Iterable[DofLike]) -> list[Dof]:
    """Parse one DOF or an iterable of DOFs into a list of ``(node, comp)`` tuples."""
    single_tuple = (isinstance(dofs, tuple) and len(dofs) == 2 and isinstance(dofs[0], (int, np.integer))
                    and not isinstance(dofs[0], (bool, np.bool_)))
    if isinstance(dofs, str) or single_tuple:
        return [parse_dof(dofs)]
    return [parse_dof(d) for d in dofs]


def format_dof(dof: DofLike) -> str:
    """Return the ``"node:comp"`` label of a DOF."""
    node, comp = parse_dof(dof)
    return f"{node}:{comp}"


def component_index(comp: str) -> int:
    """Position (0..5) of a component in a node's six DOFs."""
    return _COMP_INDEX[comp]


class DofIndex:
    """An ordered, immutable set of DOFs with fast label → position look-up.

    Parameters
    ----------
    dofs
        The DOFs in the order of the matrix rows they label.

    >>> idx = DofIndex([(1, "ux"), (1, "uy"), (2, "ux")])
    >>> idx.index("2:ux")
    2
    >>> idx.indices(["1:uy", (1, "ux")]).tolist()
    [1, 0]
    >>> idx.index("3:ux")
    Traceback (most recent call last):
    ...
    frfdd.errors.UnknownDofError: DOF '3:ux' is not in the system (node 3 has no free DOF)
    """

    __slots__ = ("_dofs", "_pos")

    def __init__(self, dofs: Iterable[DofLike]):
        self._dofs: tuple[Dof, ...] = tuple(parse_dof(d) for d in dofs)
        self._pos = {d: i for i, d in enumerate(self._dofs)}
        if len(self._pos) != len(self._dofs):
            seen: set[Dof] = set()
            dup = next(d for d in self._dofs if d in seen or seen.add(d))
            raise UnknownDofError(f"DOF {format_dof(dup)!r} appears more than once")

    def __len__(self) -> int:
        return len(self._dofs)

    def __iter__(self):
        return iter(self._dofs)

    def __getitem__(self, i: int) -> Dof:
        return self._dofs[i]

    def __contains__(self, dof: object) -> bool:
        try:
            return parse_dof(dof) in self._pos  # type: ignore[arg-type]
        except UnknownDofError:
            return False

    def __eq__(self, other: object) -> bool:
        return isinstance(other, DofIndex) and self._dofs == other._dofs

    def __hash__(self) -> int:
        return hash(self._dofs)

    def __repr__(self) -> str:
        return f"DofIndex({len(self)} DOFs)"

    @property
    def labels(self) -> list[str]:
        """The DOFs as ``"node:comp"`` strings."""
        return [f"{n}:{c}" for n, c in self._dofs]

    @property
    def nodes(self) -> np.ndarray:
        """Node id of each DOF."""
        return np.array([n for n, _ in self._dofs], dtype=int)

    def index(self, dof: DofLike) -> int:
        """Position of one DOF; :class:`~frfdd.errors.UnknownDofError` if it is absent."""
        key = parse_dof(dof)
        try:
            return self._pos[key]
        except KeyError:
            label = format_dof(key)
            if any(n == key[0] for n, _ in self._dofs):
                why = f"node {key[0]} has no free DOF {key[1]!r}"
            else:
                why = f"node {key[0]} has no free DOF"
            raise UnknownDofError(f"DOF {label!r} is not in the system ({why})") from None

    def indices(self, dofs: DofLike | Sequence[DofLike]) -> np.ndarray:
        """Positions of several DOFs (one label is accepted too)."""
        return np.array([self.index(d) for d in parse_dofs(dofs)], dtype=int)
