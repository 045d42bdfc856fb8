"""Exceptions raised by frfdd.

Every error names the input that caused it.  All of them derive from
:class:`FrfddError` and from the built-in exception a user would expect
(``ValueError`` for bad values, ``KeyError``-like lookups are ``ValueError`` too so
the message prints unquoted).
"""

from __future__ import annotations

__all__ = [
    "FrfddError",
    "ModelError",
    "UnknownNodeError",
    "UnknownDofError",
    "GeometryError",
    "PropertyError",
    "RigidLinkError",
    "UnconnectedNodeError",
    "MatrixError",
    "RigidBodyError",
    "DampingError",
    "FrequencyGridError",
    "PairingError",
    "OptionError",
    "UpdateError",
    "CatalogueError",
    "SpecError",
    "SpecValueError",
    "UFFError",
    "TimeDataError",
    "ExcitationError",
    "FrfddWarning",
    "DetectorFileError",
    "MonitorFileError",
]


class FrfddError(Exception):
    """Base class of every error raised by frfdd."""


class ModelError(FrfddError, ValueError):
    """A finite-element model is ill-defined."""


class UnknownNodeError(ModelError):
    """A node id that the model does not hold."""


class UnknownDofError(FrfddError, ValueError):
    """A DOF label that is malformed or not in the system."""


class GeometryError(ModelError):
    """Zero-length elements, arms longer than their member, parallel reference vectors."""


class PropertyError(ModelError):
    """Non-positive or non-finite material or section values."""


class RigidLinkError(ModelError):
    """A rigid link onto a fixed node, a slave slaved twice, or a chain of slaves."""


class UnconnectedNodeError(ModelError):
    """A node that no element, mass, spring or link touches."""


class MatrixError(FrfddError, ValueError):
    """Mass, stiffness or damping matrices that are not usable (shape, NaN, symmetry, definiteness)."""


class RigidBodyError(FrfddError, ValueError):
    """A request that is undefined for a system with rigid-body modes (e.g. an FRF at 0 Hz)."""


class DampingError(FrfddError, ValueError):
    """A damping model that does not fit the system or the request."""


class FrequencyGridError(FrfddError, ValueError):
    """Frequencies that are not finite, not increasing, or that do not match another grid."""


class PairingError(FrfddError, ValueError):
    """Inputs of a pairing (assignment) that are malformed: shapes, order, non-finite scores."""


class OptionError(FrfddError, ValueError):
    """An option outside its valid values: a method, a quantity, a count, a band."""


class UpdateError(FrfddError, ValueError):
    """Ill-posed update input: parameters, targets, or a model that cannot be evaluated."""


class CatalogueError(FrfddError, ValueError):
    """A catalogue that cannot be built or read: bad specification, corrupt or foreign file."""


class SpecError(CatalogueError):
    """A catalogue specification that is refused: its file, a section, a key or a value."""


class SpecValueError(SpecError):
    """A value that a specification key's check refuses; the text says what is valid.

    Raised by the value checks of :mod:`frfdd.catalogue.spec_fields`, which know the value but not
    where it stands: :func:`~frfdd.catalogue.spec.check_spec` adds the section and the key and
    raises one :class:`SpecError` for every problem of a file.
    """


class UFFError(FrfddError, ValueError):
    """A UFF file that cannot be used: wrong dataset types, missing FRFs, inconsistent data."""


class TimeDataError(FrfddError, ValueError):
    """Time histories or Welch settings that cannot give an H1 estimate (shapes, lengths, rates, segments, NaN)."""


class DetectorFileError(FrfddError, ValueError):
    """A file that is not a detector written by :meth:`frfdd.detect.TrainedDetector.save` (format, version, entries)."""


class MonitorFileError(FrfddError, ValueError):
    """A file that is not a monitor written by :meth:`frfdd.monitor.recipe.Monitor.save` (format, version, entries), or
    whose spec no longer makes the model it was fitted with."""


class ExcitationError(TimeDataError):
    """Forces that do not determine H1 at some lines: inputs correlated (``G_ff`` ill-conditioned) or without power."""


class FrfddWarning(UserWarning):
    """Something read and not used, or a result that holds with a caveat: named, never silent."""
