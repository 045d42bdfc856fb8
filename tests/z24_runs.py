"""Bridge-study runs shared by the bridge test modules (each is computed once per test session)."""

from __future__ import annotations

from functools import lru_cache


@lru_cache(maxsize=None)
def simulated(seed: int = 1, **values):
    """The simulated two-stage study with the default settings but ``seed`` and ``values``.

    The refinement is kept whatever the data-support test says (``refine_test=False``, unless
    given): the tests check the refined path; the default's test is checked on its own.
    """
    from frfdd.studies import z24

    return z24.run_simulated_study(z24.Z24StudySettings(seed=seed).with_values(**{"refine_test": False, **values}))


@lru_cache(maxsize=None)
def bridge():
    """The default bridge model's reusable pieces."""
    from frfdd.studies import z24

    return z24.BridgeSetup()
