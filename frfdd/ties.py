"""Discrete decisions with explicit tie rules: pairings (assignments) and peak picking.

A discrete choice that round-off can flip makes results depend on BLAS threads, LAPACK
blocking or the order of a sum.  Every such choice in frfdd goes through this module, and each
function states its tie rule.

:func:`first_minimum` picks the least cost (the catalogue case that matches best, the nearest
class) as the first index within a margin of the minimum: two catalogue cases of a symmetric
structure can have the same features, and their costs then differ by round-off only.
:func:`peak_index` picks "the largest entry" (a mode shape's sign, a reference point) as the
first entry within a relative margin of the largest: on a symmetric structure two mirror points
have equal amplitudes, and the plain ``argmax`` between them is decided by round-off.

Two kinds of pairing decide which measured quantity meets which model quantity:

* :func:`best_assignment` — by a score matrix (MAC of shapes or vectors).  Scores are compared
  on a grid of ``resolution``, so values that differ by round-off only (different BLAS thread
  counts, another LAPACK blocking) are equal, and equal totals are decided by a stated rule
  instead of by the solver's internal order.
* :func:`order_preserving_pairs` — of two sets of frequencies on one axis by a distance
  (``|log f_b/f_a|``).  The optimal assignment is sought among the order-preserving ones only
  (no two pairs cross).  For a distance ``|x − y|`` on a line every crossed assignment has a
  non-crossed one that is at least as good, and when all points of one set lie on one side of
  all points of the other the crossed and the non-crossed totals are *exactly* equal — a tie
  that a general assignment solver resolves by round-off.

Both maximise the number of admissible pairs first, then the score (or minimise the distance).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from frfdd.errors import PairingError

__all__ = ["best_assignment", "order_preserving_pairs", "peak_index", "first_minimum", "MINIMUM_TIE", "TIE_RESOLUTION", "DISTANCE_TIE", "PEAK_MARGIN"]

TIE_RESOLUTION = 1e-9
"""Scores (MAC) closer than this are equal in :func:`best_assignment`."""

DISTANCE_TIE = 1e-9
"""Total distances closer than this are equal in :func:`order_preserving_pairs`."""

PEAK_MARGIN = 1e-6
"""Entries within this fraction of the largest magnitude count as the peak in :func:`peak_index`."""

MINIMUM_TIE = 1e-10
"""Relative margin (of each row's scale) within which values tie for the minimum in :func:`first_minimum`."""

_EXACT = 2.0**52  # integers below this are exact in float64, sums included


def best_assignment(score: np.ndarray, admissible: np.ndarray | None = None, *,
                    resolution: float = TIE_RESOLUTION) -> list[tuple[int, int]]:
    """One-to-one pairs of rows and columns: most admissible pairs, then the largest total score.

    Tie rule: scores are rounded to multiples of ``resolution`` before they are compared; among
    assignments of equal rounded total the one closest to the diagonal (least ``Σ |i − j|``:
    rows and columns are expected in frequency order) is taken.  The objective is encoded in
    integers that are exact in floating point, so the solver's result depends on the rounded
    scores alone.

    Parameters
    ----------
    score
        ``(n_rows, n_cols)``, finite, ≥ 0 (e.g. a MAC matrix).
    admissible
        Boolean mask of allowed pairs (default: all).
    resolution
        Grid of the score comparison; coarsened automatically if the integer encoding of a large
        problem would not be exact (it stays below ``1e-6`` up to 1,000 × 1,000).

    Returns
    -------
    list of (int, int)
        ``(row, col)`` pairs, sorted by row; only admissible pairs.

    Examples
    --------
    Two rows that score the same against two columns: the diagonal is taken.

    >>> import numpy as np
    >>> best_assignment(np.array([[0.9, 0.9], [0.9, 0.9 + 1e-13]]))
    [(0, 0), (1, 1)]
    >>> best_assignment(np.array([[0.2, 0.9], [0.3, 0.1]]), np.array([[True, True], [False, True]]))
    [(0, 0), (1, 1)]
    """
    score = np.asarray(score, dtype=float)
    if score.ndim != 2:
        raise PairingError(f"best_assignment: score must be a 2-D matrix, got shape {score.shape}")
    n, m = score.shape
    allowed = np.ones((n, m), dtype=bool) if admissible is None else np.asarray(admissible, dtype=bool)
    if allowed.shape != score.shape:
        raise PairingError(f"best_assignment: admissible has shape {allowed.shape}, the score {score.shape}")
    if n == 0 or m == 0 or not allowed.any():
        return []
    if not np.all(np.isfinite(score[allowed])) or score[allowed].min() < 0:
        raise PairingError("best_assignment: admissible scores must be finite and non-negative")
    k = min(n, m)
    spread = max(n, m)  # largest |i - j| + 1
    top = float(score[allowed].max())
    # integer levels: the score q on a grid, the diagonal preference d in [0, spread)
    per_pair = k * spread + 1                      # Σ d over an assignment stays below this
    levels = max(int(np.floor(_EXACT / (4.0 * k * per_pair))) - 1, 1)
    resolution = max(resolution, top / levels) if top > 0 else resolution
    q = np.rint(score / resolution)
    rows, cols = np.indices((n, m))
    d = spread - 1 - np.abs(rows - cols)           # larger is closer to the diagonal
    value = q * per_pair + d
    pair_weight = k * (float(value[allowed].max()) + 1.0)  # one more pair beats any score
    benefit = np.where(allowed, pair_weight + value, 0.0)
    r, c = linear_sum_assignment(benefit, maximize=True)
    return sorted((int(i), int(j)) for i, j in zip(r, c) if allowed[i, j])


def order_preserving_pairs(a: np.ndarray, b: np.ndarray, admissible: np.ndarray | None = None, *,
                           tie: float = DISTANCE_TIE) -> list[tuple[int, int]]:
    """Pairs of two ascending frequency lists that never cross: most pairs, then least ``Σ|log b/a|``.

    An exact dynamic programme over order-preserving assignments (``O(n m)``).  Tie rule:
    totals within ``tie`` are equal, and then the lower-frequency partner is kept (a target at
    the geometric mean of two zeros takes the lower one; two targets at equal distance from one
    zero, the lower target does).

    Parameters
    ----------
    a, b
        Ascending positive frequencies, Hz.
    admissible
        ``(len(a), len(b))`` boolean mask of allowed pairs (e.g. within a relative tolerance).
    tie
        Totals (in units of ``log f``) closer than this are equal.

    Returns
    -------
    list of (int, int)
        ``(index in a, index in b)``, ascending in both.

    Examples
    --------
    Both measured zeros lie below both model zeros: every assignment costs the same in
    ``Σ|log ratio|``, and the order-preserving one is returned.

    >>> order_preserving_pairs([10.0, 11.0], [12.0, 13.0])
    [(0, 0), (1, 1)]
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim != 1 or b.ndim != 1 or np.any(np.diff(a) < 0) or np.any(np.diff(b) < 0):
        raise PairingError("order_preserving_pairs: a and b must be 1-D and ascending")
    if a.size and a.min() <= 0 or b.size and b.min() <= 0:
        raise PairingError("order_preserving_pairs: frequencies must be positive")
    n, m = a.size, b.size
    allowed = np.ones((n, m), dtype=bool) if admissible is None else np.asarray(admissible, dtype=bool)
    if allowed.shape != (n, m):
        raise PairingError(f"order_preserving_pairs: admissible has shape {allowed.shape}, expected {(n, m)}")
    distance = np.abs(np.log(b[None, :]) - np.log(a[:, None]))
    count = np.zeros((n + 1, m + 1), dtype=int)
    total = np.zeros((n + 1, m + 1))
    move = np.zeros((n + 1, m + 1), dtype=np.int8)  # 0: b[j-1] unused, 1: a[i-1] unused, 2: paired

    def better(c1: int, t1: float, c0: int, t0: float) -> bool:
        return c1 > c0 or (c1 == c0 and t1 < t0 - tie)

    for i in range(n + 1):
        for j in range(m + 1):
            if i == 0 and j == 0:
                continue
            # preference on ties, in this order: leave b[j-1] unused, leave a[i-1] unused, pair
            if j > 0:
                c, t, mv = count[i, j - 1], total[i, j - 1], 0
            else:
                c, t, mv = count[i - 1, j], total[i - 1, j], 1
            if i > 0 and j > 0 and better(count[i - 1, j], total[i - 1, j], c, t):
                c, t, mv = count[i - 1, j], total[i - 1, j], 1
            if i > 0 and j > 0 and allowed[i - 1, j - 1]:
                c2, t2 = count[i - 1, j - 1] + 1, total[i - 1, j - 1] + distance[i - 1, j - 1]
                if better(c2, t2, c, t):
                    c, t, mv = c2, t2, 2
            count[i, j], total[i, j], move[i, j] = c, t, mv
    pairs = []
    i, j = n, m
    while i > 0 and j > 0:
        if move[i, j] == 2:
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif move[i, j] == 1:
            i -= 1
        else:
            j -= 1
    return pairs[::-1]


def peak_index(values: np.ndarray, axis: int = 0, *, margin: float = PEAK_MARGIN) -> np.ndarray | int:
    """Index of the largest magnitude, the first one when several are equal within ``margin``.

    Tie rule: among entries with ``|v| ≥ (1 − margin) · max |v|``, the lowest index wins — so
    two mirror points of a symmetric shape, equal to round-off, always give the same answer.

    Parameters
    ----------
    values
        Real or complex array.
    axis
        Axis along which the peak is sought (a 2-D array gives one index per column for
        ``axis=0``).
    margin
        Relative margin of the tie.

    Returns
    -------
    int or numpy.ndarray
        An int for 1-D input, otherwise an array of indices.

    Examples
    --------
    >>> peak_index([0.3, -1.0, 1.0 + 1e-12, 0.2])
    1
    """
    magnitude = np.abs(np.asarray(values))
    if magnitude.shape[axis] == 0:
        raise PairingError("peak_index: no values along the axis")
    if magnitude.size == 0:
        return np.zeros(np.delete(magnitude.shape, axis), dtype=int)
    top = magnitude.max(axis=axis, keepdims=True)
    index = np.argmax(magnitude >= (1.0 - margin) * top, axis=axis)
    return int(index) if np.ndim(index) == 0 else index


def first_minimum(values: np.ndarray, axis: int = -1, *, scale: np.ndarray | float | None = None,
                  margin: float = MINIMUM_TIE) -> np.ndarray | int:
    """Index of the least value, the first one among values within ``margin · scale`` of it.

    Tie rule: the lowest index among the (near-)minimal entries.

    Parameters
    ----------
    values
        Costs or distances.
    axis
        Axis of the choice.
    scale
        Size against which round-off is judged (broadcast against the reduced shape); default
        the largest magnitude along ``axis``.  A cost computed as ``‖t‖² + ‖f‖² − 2 t·f`` carries
        round-off of order ``ε (‖t‖² + ‖f‖²)``: pass that.
    margin
        Relative margin of the tie.

    Examples
    --------
    >>> first_minimum([3.0, 1.0 + 1e-14, 1.0, 2.0])
    1
    """
    v = np.asarray(values, dtype=float)
    low = v.min(axis=axis, keepdims=True)
    size = np.abs(v).max(axis=axis, keepdims=True) if scale is None else np.expand_dims(np.asarray(scale, float), axis)
    index = np.argmax(v <= low + margin * size, axis=axis)
    return int(index) if np.ndim(index) == 0 else index
