"""Catalogue specifications in TOML (``frfdd catalogue build SPEC.toml``).

Example (``catalogues/fte.toml``)::

    [catalogue]
    structure = "fte"          # the truss's 113 configurations
    output = "fte.h5"          # relative to this file
    quantity = "accelerance"
    method = "woodbury"        # or "resolve"
    batch_size = 8
    n_jobs = 2

    [parameters]               # truss parameters (SI); missing ones stay initial
    E_L = 70e9

    [damping]                  # modal ratios of the baseline, kept as a fixed C
    zeta = [0.012, 0.010]
    default = 0.01

    [lines]
    n = 400
    fmin = 2.0
    fmax = 56.0
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from frfdd.catalogue.build import CatalogueSpec
from frfdd.catalogue.scenarios import CatalogueError, FteCatalogue
from frfdd.dynamics import ModalDamping
from frfdd.structures import fte

__all__ = ["load_spec"]

_SECTIONS = {"catalogue", "parameters", "damping", "lines"}


def load_spec(path: str | Path) -> tuple[CatalogueSpec, Path, dict]:
    """Read a TOML specification; returns the spec, the output path and the build options."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CatalogueError(f"catalogue specification {path} does not exist") from None
    except tomllib.TOMLDecodeError as error:
        raise CatalogueError(f"{path} is not valid TOML: {error}") from None
    unknown = set(data) - _SECTIONS
    if unknown:
        raise CatalogueError(f"{path}: unknown section(s) {sorted(unknown)} (known: {sorted(_SECTIONS)})")
    head = data.get("catalogue", {})
    structure = head.get("structure")
    if structure != "fte":
        raise CatalogueError(f"{path}: [catalogue] structure = {structure!r}; supported: 'fte'")
    try:
        params = fte.INITIAL.with_values(**{k: float(v) for k, v in data.get("parameters", {}).items()})
    except ValueError as error:
        raise CatalogueError(f"{path}: [parameters]: {error}") from None
    damping_table = data.get("damping", {"zeta": 0.01})
    damping = ModalDamping(damping_table.get("zeta", 0.01), default=damping_table.get("default"))
    lines_table = data.get("lines", {})
    lines = fte.frequency_lines(int(lines_table.get("n", 400)), float(lines_table.get("fmin", 2.0)),
                                float(lines_table.get("fmax", 56.0)))
    spec = CatalogueSpec(model=FteCatalogue(params), freqs=lines, inputs=list(fte.INPUTS), outputs=list(fte.OUTPUTS),
                         damping=damping, quantity=head.get("quantity", "accelerance"),
                         method=head.get("method", "woodbury"), name=head.get("name", path.stem))
    output = Path(head.get("output", path.with_suffix(".h5").name))
    if not output.is_absolute():
        output = path.parent / output
    options = {"n_jobs": int(head.get("n_jobs", 1)), "batch_size": int(head.get("batch_size", 8)),
               "backend": head.get("backend", "loky"), "scheduler": head.get("scheduler")}
    return spec, output, options
