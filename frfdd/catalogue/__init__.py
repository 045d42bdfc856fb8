"""Damage catalogues: scenarios, fast exact variants (Woodbury), parallel builds, the HDF5 store.

Knows nothing of classifiers.
"""

from frfdd.catalogue.build import BuildReport, CatalogueSpec, build_catalogue, run_batch
from frfdd.catalogue.scenarios import (
    Case,
    CaseDelta,
    CatalogueError,
    Change,
    FteCatalogue,
    TaggedModelCatalogue,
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
    "CatalogueError",
    "TaggedModelCatalogue",
    "FteCatalogue",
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
