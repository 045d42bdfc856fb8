"""Materials and cross-sections (SI units)."""

from __future__ import annotations

import math

import numpy as np
from dataclasses import dataclass

from frfdd.errors import PropertyError

__all__ = ["Material", "Section"]


def _positive(owner: str, **values: float) -> None:
    for key, value in values.items():
        numeric = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
        number = float(value) if numeric else math.nan  # a string such as "210e9" is refused, not parsed
        if not (math.isfinite(number) and number > 0.0):
            raise PropertyError(f"{owner}: {key} must be positive and finite, got {value!r}")


@dataclass(frozen=True)
class Material:
    """An isotropic linear-elastic material.

    Parameters
    ----------
    E
        Young's modulus, Pa.
    rho
        Density, kg/m³.
    nu
        Poisson's ratio (used for ``G`` when ``G`` is not given).
    G
        Shear modulus, Pa; default ``E / (2 (1 + nu))``.
    name
        Free text.

    >>> Material(E=70e9, rho=2700.0, nu=0.33).G / 1e9  # GPa
    26.31578947368421
    """

    E: float
    rho: float
    nu: float = 0.3
    G: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        label = f"Material {self.name!r}" if self.name else "Material"
        _positive(label, E=self.E, rho=self.rho)
        if not (-1.0 < self.nu < 0.5):
            raise PropertyError(f"{label}: Poisson's ratio nu must lie in (-1, 0.5), got {self.nu!r}")
        if self.G is None:
            object.__setattr__(self, "G", self.E / (2.0 * (1.0 + self.nu)))
        _positive(label, G=self.G)


@dataclass(frozen=True)
class Section:
    """A beam cross-section.

    Parameters
    ----------
    A
        Area, m².
    Iy, Iz
        Second moments of area about the local y and z axes, m⁴ (``Iz`` governs bending in
        the local x–y plane, ``Iy`` in the x–z plane).
    J
        Torsion constant, m⁴ (torsional stiffness ``G J / L``).
    Ip
        Polar moment used for the torsional mass ``rho Ip L / 6 [2 1; 1 2]``, m⁴; default ``Iy + Iz``.
    name
        Free text.
    """

    A: float
    Iy: float
    Iz: float
    J: float
    Ip: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        label = f"Section {self.name!r}" if self.name else "Section"
        _positive(label, A=self.A, Iy=self.Iy, Iz=self.Iz, J=self.J)
        if self.Ip is None:
            object.__setattr__(self, "Ip", self.Iy + self.Iz)
        _positive(label, Ip=self.Ip)

    @classmethod
    def round_tube(cls, outer_diameter: float, inner_diameter: float, name: str = "") -> "Section":
        """Circular tube; ``J = Ip = 2 I``.  Diameters in m (``inner_diameter = 0`` gives a rod).

        >>> s = Section.round_tube(19.05e-3, 12.69e-3)
        >>> round(s.A * 1e4, 5), round(s.Iy * 1e9, 4)   # cm², and 1e-9 m⁴
        (1.58545, 5.1918)
        """
        _positive("round tube", outer_diameter=outer_diameter)
        if not 0.0 <= inner_diameter < outer_diameter:
            raise PropertyError(
                f"round tube: inner diameter {inner_diameter!r} m must lie in [0, {outer_diameter!r}) m"
            )
        area = math.pi / 4.0 * (outer_diameter**2 - inner_diameter**2)
        inertia = math.pi / 64.0 * (outer_diameter**4 - inner_diameter**4)
        return cls(A=area, Iy=inertia, Iz=inertia, J=2.0 * inertia, Ip=2.0 * inertia, name=name)

    @classmethod
    def rectangle(cls, width: float, height: float, name: str = "") -> "Section":
        """Solid rectangle, ``width`` along local y and ``height`` along local z (m).

        The torsion constant uses the series approximation
        ``J = a b³ [1/3 − 0.21 (b/a)(1 − b⁴/(12 a⁴))]`` with ``a ≥ b`` (error below 0.5 %).
        """
        _positive("rectangle", width=width, height=height)
        a, b = max(width, height), min(width, height)
        torsion = a * b**3 * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - b**4 / (12.0 * a**4)))
        return cls(A=width * height, Iy=width * height**3 / 12.0, Iz=height * width**3 / 12.0, J=torsion, name=name)
