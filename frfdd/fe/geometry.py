"""Small geometric helpers: local frames and rigid-offset transformations."""

from __future__ import annotations

import math

import numpy as np

from frfdd.errors import GeometryError

__all__ = ["skew", "local_frame", "rigid_offset", "default_reference"]


def skew(r: np.ndarray) -> np.ndarray:
    """The matrix ``[r]×`` with ``[r]× a = r × a``."""
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def default_reference(axis: np.ndarray) -> np.ndarray:
    """Reference vector for a member along ``axis``: global Z, or global X for near-vertical members."""
    x, y, z = (float(v) for v in axis)
    return np.array([1.0, 0.0, 0.0]) if abs(z) > 0.99 * math.sqrt(x * x + y * y + z * z) else np.array([0.0, 0.0, 1.0])


def _cross(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def local_frame(axis: np.ndarray, reference: np.ndarray | None, owner: str) -> np.ndarray:
    """Rotation matrix whose rows are the local axes ``e_x, e_y, e_z`` in global coordinates.

    ``e_x`` is along ``axis``; ``e_y`` lies in the plane of ``e_x`` and ``reference``
    (``e_z = e_x × reference`` normalised, ``e_y = e_z × e_x``).

    A horizontal member along global X: its local y is global Z (the default reference).

    >>> (local_frame(np.array([2.0, 0.0, 0.0]), None, "bar") + 0.0).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]
    """
    ax, ay, az = (float(v) for v in axis)
    length = math.sqrt(ax * ax + ay * ay + az * az)
    if length == 0.0:
        raise GeometryError(f"{owner} has zero length")
    ex = (ax / length, ay / length, az / length)
    ref = default_reference(np.array(ex)) if reference is None else np.asarray(reference, dtype=float)
    if ref.shape != (3,) or not np.all(np.isfinite(ref)):
        raise GeometryError(f"{owner}: reference vector must be three finite numbers, got {reference!r}")
    r = (float(ref[0]), float(ref[1]), float(ref[2]))
    ez = _cross(ex, r)
    norm = math.sqrt(ez[0] ** 2 + ez[1] ** 2 + ez[2] ** 2)
    if norm < 1e-8 * max(math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2), 1e-300):
        raise GeometryError(f"{owner}: reference vector {ref.tolist()} is parallel to the member axis")
    ez = (ez[0] / norm, ez[1] / norm, ez[2] / norm)
    return np.array([ex, _cross(ez, ex), ez])


def rigid_offset(r: np.ndarray) -> np.ndarray:
    """6×6 map from a master node's DOFs to a point at offset ``r`` (m) on the same rigid body.

    ``u_point = u_master + θ_master × r`` and ``θ_point = θ_master``.
    """
    t = np.eye(6)
    t[:3, 3:] = -skew(np.asarray(r, dtype=float))
    return t
