"""Damage catalogues: scenarios, fast exact variants (Woodbury), parallel builds, the HDF5 store.

Knows nothing of classifiers, nor of particular structures: a model comes in through the
catalogue-model protocol (``cases``, ``baseline()``, ``delta(case)``, ``case_system(case)``,
``fingerprint()``), e.g. :class:`TaggedModelCatalogue` for any FE or matrix model, or a
structure's own catalogue model (its adapter in :mod:`frfdd.structures`).
"""

from frfdd.catalogue.build import BuildReport, CatalogueSpec, build_catalogue, run_batch
from frfdd.catalogue.scenarios import (
    Case,
    CaseDelta,
    CatalogueError,  # noqa: F401  (documented in frfdd.errors)
    Change,
    TaggedModelCatalogue,
    combine_blocks,
    pair_cases,
    single_cases,
    system_hash,
)
from frfdd.catalogue.spec import load_spec
from frfdd.catalogue.store import (
    SCHEMA_VERSION,
    Catalogue,
    CatalogueWriter,
    check_seal,
    lock_path,
    partial_path,
)
from frfdd.catalogue.synthesis import Baseline, CaseResult

__all__ = [
    "Case",
    "Change",
    "CaseDelta",
    "TaggedModelCatalogue",
    "combine_blocks",
    "single_cases",
    "pair_cases",
    "system_hash",
    "Baseline",
    "CaseResult",
    "CatalogueSpec",
    "build_catalogue",
    "run_batch",
    "BuildReport",
    "Catalogue",
    "CatalogueWriter",
    "SCHEMA_VERSION",
    "partial_path",
    "lock_path",
    "check_seal",
    "load_spec",
]

