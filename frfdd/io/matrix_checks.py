"""A matrix model checked against itself: its element contributions, its rest part, K and M.

:func:`check_matrix_model` is what :func:`frfdd.io.load_matrices` runs on every file with element
contributions, and what the ``structure = "matrices"`` and ``"python"`` catalogue specifications
run before anything is built:

* every element's ``K_e`` and ``M_e`` is finite, symmetric (to ``SYMMETRY_RTOL`` of its largest
  entry, as :class:`frfdd.System`) and positive semi-definite: no eigenvalue below
  ``-DEFINITE_RTOL`` times its largest one (a negative mass or a negative stiffness is refused);
* the stated rest part (``rest_K``, ``rest_M``: what K and M hold besides the listed elements,
  e.g. supports of another FE code; zero when not stated) is symmetric positive semi-definite
  too (on the DOFs it touches, up to ``DENSE_REST_LIMIT`` of them; above that its diagonal must
  be ≥ 0);
* ``Σ P_e K_e P_eᵀ + rest_K`` reproduces K, and the same for M, to ``SUM_RTOL`` of the largest
  entry ``max |K_ij|`` (``max |M_ij|``).  When one element accounts for the whole difference
  (its matrix held in K at another scale), it is named with that scale; otherwise the largest
  difference is named with the elements on its DOFs.

Every refusal is a :class:`~frfdd.errors.MatrixError` that starts with the source (the file).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from frfdd.errors import MatrixError
from frfdd.system import SYMMETRY_RTOL

__all__ = ["check_matrix_model", "check_element", "SUM_RTOL", "DEFINITE_RTOL", "DENSE_REST_LIMIT"]

#: Largest difference of ``Σ contributions + rest`` from K (or M), relative to ``max |K_ij|``.
SUM_RTOL = 1e-9
#: An eigenvalue of a contribution below ``-DEFINITE_RTOL · max |eigenvalue|`` makes it indefinite.
DEFINITE_RTOL = 1e-9
#: A rest part touching more DOFs than this is checked by its diagonal only (no dense eigenvalues).
DENSE_REST_LIMIT = 2000

_WHAT = {"K": "stiffness", "M": "mass"}


def _lead(source: str) -> str:
    return f"{source}: " if source else ""


def _definite(matrix: np.ndarray, what: str, source: str, labels) -> None:
    """Refuse a symmetric matrix with an eigenvalue below ``-DEFINITE_RTOL`` times its largest one."""
    if matrix.size == 0 or not np.any(matrix):
        return
    diag = np.diagonal(matrix)
    if np.any(diag < 0):
        j = int(np.argmin(diag))
        raise MatrixError(f"{_lead(source)}{what} has a negative diagonal entry {diag[j]:.6g} at DOF {labels[j]}; "
                          f"a {'mass' if 'mass' in what else 'stiffness'} must be ≥ 0 in every direction")
    values = np.linalg.eigvalsh(matrix)
    top = float(np.max(np.abs(values)))
    if values[0] < -DEFINITE_RTOL * top:
        raise MatrixError(f"{_lead(source)}{what} is not positive semi-definite: eigenvalue {values[0]:.6g} against "
                          f"a largest {top:.6g} (tolerance {DEFINITE_RTOL:g} relative); a contribution must store or "
                          f"hold energy ≥ 0 for every motion")


def check_element(name: str, labels, k_e: np.ndarray, m_e: np.ndarray, source: str = "", key: str = "") -> None:
    """Refuse an element whose ``K_e`` or ``M_e`` is not finite, symmetric and positive semi-definite.

    Parameters
    ----------
    name
        The element's name (for the message).
    labels
        Its DOF labels, in the order of its matrices.
    k_e, m_e
        Its stiffness and mass on those DOFs.
    source
        What the element comes from (a file), for the message.
    key
        The index of its arrays in a file (``element_K_{key}``), if any.

    Raises
    ------
    MatrixError
        Naming the source, the element, the matrix and the offending value.
    """
    for symbol, matrix in (("K", k_e), ("M", m_e)):
        what = f"element {name!r} ({_WHAT[symbol]} {symbol}_e{f', array element_{symbol}_{key}' if key != '' else ''})"
        if not np.all(np.isfinite(matrix)):
            raise MatrixError(f"{_lead(source)}{what} holds {np.count_nonzero(~np.isfinite(matrix))} NaN or "
                              f"infinite entries")
        scale = float(np.max(np.abs(matrix))) if matrix.size else 0.0
        worst = float(np.max(np.abs(matrix - matrix.T))) if matrix.size else 0.0
        if worst > SYMMETRY_RTOL * scale:
            raise MatrixError(f"{_lead(source)}{what} is not symmetric: max |{symbol}_e - {symbol}_eᵀ| = {worst:.3e} "
                              f"(max |{symbol}_e| = {scale:.3e}, tolerance {SYMMETRY_RTOL:g} relative)")
        _definite(matrix, what, source, list(labels))


def _rest_definite(rest: sp.csr_matrix, symbol: str, source: str, labels) -> None:
    what = f"the rest part rest_{symbol} (the {_WHAT[symbol]} outside the elements)"
    support = np.unique(np.concatenate([rest.tocoo().row, rest.tocoo().col])) if rest.nnz else np.zeros(0, int)
    if support.size == 0:
        return
    worst = abs(rest - rest.T).max()
    if worst > SYMMETRY_RTOL * abs(rest).max():
        raise MatrixError(f"{_lead(source)}{what} is not symmetric: max |difference| = {worst:.3e}")
    if support.size > DENSE_REST_LIMIT:
        diag = rest.diagonal()
        if np.any(diag < 0):
            j = int(np.argmin(diag))
            raise MatrixError(f"{_lead(source)}{what} has a negative diagonal entry {diag[j]:.6g} at DOF {labels[j]}")
        return
    _definite(rest[support][:, support].toarray(), what, source, [labels[i] for i in support])


def _sum(parts, n: int) -> sp.csr_matrix:
    rows, cols, vals = [], [], []
    for idx, block in parts:
        r, c = np.meshgrid(idx, idx, indexing="ij")
        rows.append(r.ravel())
        cols.append(c.ravel())
        vals.append(np.asarray(block, dtype=float).ravel())
    if not vals:
        return sp.csr_matrix((n, n))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def _culprit(diff: sp.csr_matrix, parts, tol: float) -> tuple[int, float] | None:
    """``(element, factor)`` when ``diff = (factor - 1) · P_e X_e P_eᵀ`` for one element (to ``tol``)."""
    coo = diff.tocoo()
    big = np.abs(coo.data) > tol
    rows = set(coo.row[big].tolist()) | set(coo.col[big].tolist())
    for e, (idx, block) in enumerate(parts):
        if not rows <= set(idx.tolist()):
            continue
        block = np.asarray(block, dtype=float)
        norm = float(np.sum(block * block))
        if norm == 0.0:
            continue
        local = diff[idx][:, idx].toarray()
        alpha = float(np.sum(local * block)) / norm
        if np.max(np.abs(local - alpha * block)) <= tol:
            return e, 1.0 + alpha
    return None


def _check_sum(symbol: str, total: sp.csr_matrix, parts, names, keys, rest, source: str, labels) -> None:
    """Refuse ``Σ contributions + rest`` that differs from ``total`` by more than ``SUM_RTOL · max |total|``."""
    summed = _sum(parts, total.shape[0])
    if rest is not None:
        summed = summed + rest
    diff = (total - summed).tocsr()
    diff.eliminate_zeros()
    scale = max(abs(total).max() if total.nnz else 0.0, abs(summed).max() if summed.nnz else 0.0)
    tol = SUM_RTOL * scale
    worst = abs(diff).max() if diff.nnz else 0.0
    if worst <= tol:
        return
    coo = abs(diff).tocoo()
    k = int(np.argmax(coo.data))
    i, j = int(coo.row[k]), int(coo.col[k])
    rest_text = f" + rest_{symbol}" if rest is not None else ""
    head = (f"{_lead(source)}the element contributions{rest_text} do not add up to {symbol} "
            f"(largest difference {worst:.6g} at {symbol}[{labels[i]}, {labels[j]}]: {symbol} holds "
            f"{total[i, j]:.6g}, the sum {summed[i, j]:.6g}; tolerance {SUM_RTOL:g} × max |{symbol}| = {tol:.3g})")
    found = _culprit(diff, parts, tol)
    if found is not None:
        e, held = found
        key = f"array element_{symbol}_{keys[e]}, " if keys[e] != "" else ""
        share = "none of it" if abs(held) < 1e-12 else f"{held:.6g} times it"
        scale_text = "" if abs(held) < 1e-12 else f", i.e. its {symbol}_e is {1.0 / held:.6g} times its share of {symbol}"
        raise MatrixError(f"{head}: element {names[e]!r} ({key}{_WHAT[symbol]} {symbol}_e) accounts for the whole "
                          f"difference — {symbol} holds {share}{scale_text}; store the element's own "
                          f"contribution (or {symbol} as the sum), or state the part of {symbol} outside the "
                          f"elements as rest_{symbol}")
    touching = [names[e] for e, (idx, _) in enumerate(parts) if i in idx or j in idx]
    listed = ", ".join(repr(n) for n in touching[:10]) + (" …" if len(touching) > 10 else "")
    raise MatrixError(f"{head}; elements on these DOFs: {listed or 'none'} — check their {symbol}_e, or state the "
                      f"part of {symbol} outside the elements as rest_{symbol}")


def check_matrix_model(model, source: str = "") -> None:
    """Check a :class:`frfdd.io.MatrixModel` against itself (see the module notes).

    Parameters
    ----------
    model
        The matrix model: its system, element contributions and stated rest part.
    source
        What the model comes from (a file), the start of every message.

    Raises
    ------
    MatrixError
        For an element that is not finite, symmetric and positive semi-definite (a negative mass or
        stiffness), an indefinite rest part, negative diagonal entries of K or M, and contributions
        that do not add up to K or M (naming the element that accounts for the difference, or the
        largest difference and the elements on its DOFs).

    Examples
    --------
    >>> import numpy as np
    >>> from frfdd.io import MatrixModel
    >>> k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    >>> parts = [("S1", "spring", ["1:ux", "2:ux"], 3 * k, np.zeros((2, 2)))]
    >>> check_matrix_model(MatrixModel(k, np.eye(2), ["1:ux", "2:ux"], elements=parts, rest_M=np.eye(2)), "m.npz")
    Traceback (most recent call last):
    ...
    frfdd.errors.MatrixError: m.npz: the element contributions do not add up to K (largest difference 2 at
    K[1:ux, 1:ux]: K holds 1, the sum 3; tolerance 1e-09 × max |K| = 3e-09): element 'S1' (stiffness K_e)
    accounts for the whole difference — K holds 0.333333 times it, i.e. its K_e is 3 times its share of K;
    store the element's own contribution (or K as the sum), or state the part of K outside the elements as
    rest_K
    """
    system = model.system
    labels = system.labels
    records = model._elements
    keys = getattr(model, "_keys", None) or [""] * len(records)
    for symbol, matrix in (("K", system.K), ("M", system.M)):
        diag = matrix.diagonal()
        if np.any(diag < 0):
            j = int(np.argmin(diag))
            raise MatrixError(f"{_lead(source)}{symbol} has a negative diagonal entry {diag[j]:.6g} at DOF "
                              f"{labels[j]}: a negative {_WHAT[symbol]}; every diagonal entry must be ≥ 0")
    for (name, _, idx, k_e, m_e), key in zip(records, keys):
        check_element(name, [labels[i] for i in idx], k_e, m_e, source, key)
    rests = {"K": getattr(model, "rest_K", None), "M": getattr(model, "rest_M", None)}
    for symbol, rest in rests.items():
        if rest is not None:
            _rest_definite(rest, symbol, source, labels)
    if not records:
        return
    names = [r[0] for r in records]
    _check_sum("K", system.K, [(r[2], r[3]) for r in records], names, keys, rests["K"], source, labels)
    _check_sum("M", system.M, [(r[2], r[4]) for r in records], names, keys, rests["M"], source, labels)
