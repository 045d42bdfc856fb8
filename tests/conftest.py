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


@pytest.fixture(scope="session")
def truss_targets():
    """The truss update study's parameters, identified targets and tolerance (one virtual measurement),
    shared by the tests that compare update paths."""
    from frfdd.structures import fte
    from frfdd.structures.fte_rig import VirtualRig
    from frfdd.studies.fte_update import PARAMETER_UNITS, UpdateStudySettings, identified_targets
    from frfdd.updating import Parameter

    settings = UpdateStudySettings()
    measured = VirtualRig(settings.rig).measure(fte.UNDAMAGED, 1, seed=settings.seed)[0]
    _, naturals, zeros, _ = identified_targets(measured, natural_std=settings.natural_std,
                                               antiresonance_std=settings.antiresonance_std,
                                               fmin=settings.rig.fmin, fmax=settings.rig.fmax)
    parameters = [Parameter(name, getattr(fte.INITIAL, name), fte.PARAMETER_STD[name],
                            lower=0.05 * getattr(fte.INITIAL, name), upper=3.0 * getattr(fte.INITIAL, name),
                            unit=PARAMETER_UNITS[name]) for name in fte.UPDATE_PARAMETERS]
    return parameters, naturals, zeros, settings.tol
