"""Uniform straight beams along global x, for closed-form checks and examples.

>>> system = cantilever(n_elements=4).assemble()
>>> system.n_dof   # 4 free nodes × 6 DOFs
24
"""

from __future__ import annotations

from frfdd.fe import Material, Model, Section

__all__ = ["STEEL", "BAR", "uniform_beam", "cantilever", "free_free"]

#: Structural steel: E = 210 GPa, ρ = 7850 kg/m³, ν = 0.3.
STEEL = Material(E=210e9, rho=7850.0, nu=0.3, name="steel")
#: A 20 mm × 10 mm solid bar (width along local y, height along local z).
BAR = Section.rectangle(0.02, 0.01, name="20x10 bar")


def uniform_beam(length: float = 1.0, n_elements: int = 20, material: Material = STEEL,
                 section: Section = BAR, *, lumped: bool = False) -> Model:
    """Nodes ``0..n_elements`` along x from 0 to ``length`` (m), beam elements between them, no supports."""
    model = Model(name=f"uniform beam, {n_elements} elements")
    for i in range(n_elements + 1):
        model.add_node(i, (length * i / n_elements, 0.0, 0.0))
    for i in range(n_elements):
        model.add_beam(i, i + 1, material, section, lumped=lumped, name=f"E{i}", tags=("beam",))
    return model


def cantilever(length: float = 1.0, n_elements: int = 20, material: Material = STEEL,
               section: Section = BAR, **options) -> Model:
    """:func:`uniform_beam` clamped at node 0 (the tip is node ``n_elements``)."""
    model = uniform_beam(length, n_elements, material, section, **options)
    model.fix(0)
    return model


def free_free(length: float = 1.0, n_elements: int = 20, material: Material = STEEL,
              section: Section = BAR, **options) -> Model:
    """:func:`uniform_beam` with no supports (six rigid-body modes)."""
    return uniform_beam(length, n_elements, material, section, **options)
