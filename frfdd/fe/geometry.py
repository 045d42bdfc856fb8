"""Small geometric helpers: local frames and rigid-offset transformations."""

from __future__ import annotations

import numpy as np

from frfdd.errors import GeometryError

__all__ = ["skew", "local_frame", "rigid_offset", "default_reference"]


def skew(r: np.ndarray) -> np.ndarray:
    """The matrix ``[r]×`` with ``[r]× a = r × a``."""
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def default_reference(axis: np.ndarray) -> np.ndarray:
    """Reference vector for a member along ``axis``: global Z, or global X for near-vertical members."""
    return np.array([1.0, 0.0, 0.0]) if abs(axis[2]) > 0.99 * np.linalg.norm(axis) else np.array([0.0, 0.0, 1.0])


def local_frame(axis: np.ndarray, reference: np.ndarray | None, owner: str) -> np.ndarray:
    """Rotation matrix whose rows are the local axes ``e_x, e_y, e_z`` in global coordinates.

    ``e_x`` is along ``axis``; ``e_y`` lies in the plane of ``e_x`` and ``reference``
    (``e_z = e_x × reference`` normalised, ``e_y = e_z × e_x``).
    """
    length = float(np.linalg.norm(axis))
    if length == 0.0:
        raise GeometryError(f"{owner} has zero length")
    ex = np.asarray(axis, dtype=float) / length
    ref = default_reference(ex) if reference is None else np.asarray(reference, dtype=float)
    if ref.shape != (3,) or not np.all(np.isfinite(ref)):
        raise GeometryError(f"{owner}: reference vector must be three finite numbers, got {reference!r}")
    ez = np.cross(ex, ref)
    norm = np.linalg.norm(ez)
    if norm < 1e-8 * max(np.linalg.norm(ref), 1e-300):
        raise GeometryError(f"{owner}: reference vector {ref.tolist()} is parallel to the member axis")
    ez /= norm
    ey = np.cross(ez, ex)
    return np.vstack([ex, ey, ez])


def rigid_offset(r: np.ndarray) -> np.ndarray:
    """6×6 map from a master node's DOFs to a point at offset ``r`` (m) on the same rigid body.

    ``u_point = u_master + θ_master × r`` and ``θ_point = θ_master``.
    """
    t = np.eye(6)
    t[:3, 3:] = -skew(np.asarray(r, dtype=float))
    return t
