"""Fixtures shared by the test modules."""

import pytest

from frfdd.structures import beams


@pytest.fixture(scope="session")
def cantilever():
    """The 20-element steel cantilever of :mod:`frfdd.structures.beams` (node 20 = tip)."""
    return beams.cantilever().assemble()


@pytest.fixture(scope="session")
def free_free():
    """The same beam with no supports (six rigid-body modes)."""
    return beams.free_free().assemble()
