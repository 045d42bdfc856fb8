"""What a test can differ in from the analyst's model: the stated uncertainty of variants.

A :class:`Variability` lists, per element group of the model, how its stiffness may differ from
the model (:class:`Scatter`: a relative std of a normal factor, or a log-uniform range; one
factor per element or one shared by the group), the boundary springs' range, a common modulus
factor (temperature, the update's accuracy of the moduli), the scatter of the modal damping
ratios, and the test itself: its noise ratio and its H1 averages.  :class:`Remeasure` says which of
these a second test of the *same assembly* draws again.

Everything is checked when it is made: a refused value raises :class:`~frfdd.errors.OptionError`
naming the field and its valid values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from frfdd.errors import OptionError

__all__ = ["Scatter", "Variability", "Remeasure", "DISTRIBUTIONS", "NUISANCES"]

#: Distributions of a group's stiffness factor.
DISTRIBUTIONS = ("normal", "log-uniform")

#: The nuisances of a variant, by the name :class:`Remeasure` uses.
NUISANCES = ("factors", "boundary", "modulus", "damping", "noise")


def _number(owner: str, name: str, value, low: float, high: float, *, open_high: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not low <= value or not (value < high if open_high else value <= high):
        bound = f"[{low:g}, {high:g}{')' if open_high else ']'}"
        raise OptionError(f"{owner}.{name} = {value!r}: must be a finite number in {bound}")
    return float(value)


@dataclass(frozen=True)
class Scatter:
    """The uncertainty of the stiffness of the elements an element name or tag selects.

    A variant multiplies the stiffness of the selected elements by a factor ``f``:

    * ``distribution = "normal"``: ``f = max(1 + std·z, 0.05)``, ``z`` standard normal;
    * ``distribution = "log-uniform"``: ``log f`` uniform on ``[log low, log high]`` (a range
      known only in order of magnitude, e.g. a support).

    Attributes
    ----------
    target
        An element name or tag of the model.
    std
        Relative std of a normal factor, in [0, 1).
    distribution
        ``"normal"`` or ``"log-uniform"``.
    low, high
        The log-uniform range of the factor (``0 < low <= high``); unused for a normal one.
    per_element
        ``True``: one independent factor per element (bolted members re-seated one by one);
        ``False``: one factor shared by the group (a storey's columns, a joint type).
    shapes
        Static deformation shapes per element added to each case's reduced basis (its stiffest
        deformations): the members whose own factors vary need them for the basis to follow
        local changes; ``None``: 1 for ``per_element`` groups, else 0.

    Examples
    --------
    >>> Scatter("braces", 0.07, per_element=True).element_shapes
    1
    >>> Scatter("base", distribution="log-uniform", low=0.2, high=5.0).element_shapes
    0
    """

    target: str
    std: float = 0.0
    distribution: str = "normal"
    low: float = 1.0
    high: float = 1.0
    per_element: bool = False
    shapes: int | None = None

    def __post_init__(self) -> None:
        where = f"Scatter({self.target!r})"
        if not isinstance(self.target, str) or not self.target:
            raise OptionError(f"Scatter.target = {self.target!r}: must be an element name or tag")
        if self.distribution not in DISTRIBUTIONS:
            raise OptionError(f"{where}.distribution = {self.distribution!r}: valid values are {list(DISTRIBUTIONS)}")
        _number(where, "std", self.std, 0.0, 1.0)
        if self.distribution == "log-uniform":
            _number(where, "low", self.low, 1e-12, math.inf)
            _number(where, "high", self.high, 1e-12, math.inf)
            if not self.low <= self.high:
                raise OptionError(f"{where}: low = {self.low!r} must not exceed high = {self.high!r}")
        if not isinstance(self.per_element, bool):
            raise OptionError(f"{where}.per_element = {self.per_element!r}: must be true or false")
        if self.shapes is not None and (isinstance(self.shapes, bool) or not isinstance(self.shapes, int)
                                        or not 0 <= self.shapes <= 12):
            raise OptionError(f"{where}.shapes = {self.shapes!r}: must be an integer in [0, 12] or None")

    @property
    def element_shapes(self) -> int:
        """Static deformation shapes per element of the group in the reduced basis."""
        return (1 if self.per_element else 0) if self.shapes is None else int(self.shapes)


@dataclass(frozen=True)
class Variability:
    """The stated uncertainty of variants of an analyst's model, and how its tests are measured.

    Attributes
    ----------
    groups
        :class:`Scatter` of element groups, in factor order (an element in two groups gets the
        first).  Elements in no group vary only with the common modulus.
    boundary
        Element name or tag of the boundary springs (``None``: none).  They vary by one common
        factor, log-uniform in ``boundary_range``, not by the modulus; the reduced basis holds
        the static shapes of unit loads at their DOFs (a support that varies over a decade moves
        the modes more than fixed-support modes can follow).
    boundary_range
        ``(low, high)`` factor on the boundary springs as modelled, ``0 < low <= high``.
    modulus_std
        Relative std of one factor on every elastic stiffness (boundary excluded): temperature
        and the accuracy of the moduli.
    damping_std
        Relative std of each modal damping ratio (``ζ·max(1 + σ z, 0.05)`` per mode).
    noise
        The test's noise ratio ε: per output, noise std ``ε·RMS_lines(|H_c F|)`` of the undamaged model.
    n_avg
        Blocks averaged by the H1 estimate (at least the number of inputs).

    Examples
    --------
    >>> v = Variability((Scatter("braces", 0.07, per_element=True),), boundary="base",
    ...                 boundary_range=(0.2, 5.0), noise=0.01)
    >>> v.n_avg, v.modulus_std
    (20, 0.005)
    """

    groups: tuple[Scatter, ...] = ()
    boundary: str | None = None
    boundary_range: tuple[float, float] = (1.0, 1.0)
    modulus_std: float = 0.005
    damping_std: float = 0.15
    noise: float = 0.01
    n_avg: int = 20

    def __post_init__(self) -> None:
        groups = tuple(self.groups)
        object.__setattr__(self, "groups", groups)
        for g in groups:
            if not isinstance(g, Scatter):
                raise OptionError(f"Variability.groups: give Scatter values, got {type(g).__name__}")
        targets = [g.target for g in groups]
        repeated = sorted({t for t in targets if targets.count(t) > 1})
        if repeated:
            raise OptionError(f"Variability.groups: targets {repeated} are given more than once")
        if self.boundary is not None and (not isinstance(self.boundary, str) or not self.boundary):
            raise OptionError(f"Variability.boundary = {self.boundary!r}: an element name or tag, or None")
        if self.boundary in targets:
            raise OptionError(f"Variability.boundary = {self.boundary!r} is also a scatter group")
        try:
            low, high = (float(x) for x in self.boundary_range)
        except (TypeError, ValueError):
            raise OptionError(f"Variability.boundary_range = {self.boundary_range!r}: give (low, high)") from None
        if not (0.0 < low <= high < math.inf):
            raise OptionError(f"Variability.boundary_range = {self.boundary_range!r}: must be (low, high) "
                              f"with 0 < low <= high")
        object.__setattr__(self, "boundary_range", (low, high))
        for name in ("modulus_std", "damping_std", "noise"):
            _number("Variability", name, getattr(self, name), 0.0, 1.0)
        if isinstance(self.n_avg, bool) or not isinstance(self.n_avg, int) or self.n_avg < 1:
            raise OptionError(f"Variability.n_avg = {self.n_avg!r}: must be an integer >= 1 "
                              f"(and at least the number of inputs)")

    def as_dict(self) -> dict:
        """A JSON-ready record (stored with a detector)."""
        return {"groups": [dict(vars(g)) for g in self.groups], "boundary": self.boundary,
                "boundary_range": list(self.boundary_range), "modulus_std": self.modulus_std,
                "damping_std": self.damping_std, "noise": self.noise, "n_avg": self.n_avg}


@dataclass(frozen=True)
class Remeasure:
    """Which nuisances a second test of the same assembly draws again.

    A monitored structure is not re-assembled between its baseline and a later test: its members,
    joints and support (``"factors"``, ``"boundary"``) stay, while temperature (``"modulus"``),
    the damping ratios and the sensor noise differ from test to test.  The baseline change test is
    calibrated on pairs measured this way.  A structure that *is* re-assembled between tests
    (members re-seated) redraws ``"factors"`` too; calibrating on that looser pairing makes the
    test blind to damage of the size of the re-assembly scatter.

    Attributes
    ----------
    redrawn
        The nuisances drawn anew for the second test, a subset of ``NUISANCES`` (``factors``, ``boundary``, ``modulus``, ``damping``, ``noise``).

    Examples
    --------
    >>> Remeasure().redrawn
    ('modulus', 'damping', 'noise')
    """

    redrawn: tuple[str, ...] = field(default=("modulus", "damping", "noise"))

    def __post_init__(self) -> None:
        redrawn = tuple(self.redrawn)
        unknown = [n for n in redrawn if n not in NUISANCES]
        if unknown:
            raise OptionError(f"Remeasure.redrawn: {unknown} are not nuisances; valid values are {list(NUISANCES)}")
        if "noise" not in redrawn:
            raise OptionError(f"Remeasure.redrawn = {list(redrawn)}: a second test always has noise of its own "
                              f"(include 'noise')")
        object.__setattr__(self, "redrawn", tuple(n for n in NUISANCES if n in redrawn))

    @property
    def kept(self) -> tuple[str, ...]:
        """The nuisances both tests share (the assembly)."""
        return tuple(n for n in NUISANCES if n not in self.redrawn)
