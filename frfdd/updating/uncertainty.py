"""Posterior uncertainty and resolution of a least-squares modal fit (bridge paper, eqs 1–3, 20–21).

The estimate ``p̂ = argmin ½‖r(p)‖²`` (``r`` the weighted residuals of a
:class:`~frfdd.updating.ModalFitProblem`, perhaps with prior rows) moves, to first order, by
``δp = −(JᵀJ)⁻¹ Jᵀ δr`` when the data move by ``δr``.  With ``Σ`` the covariance of the
weighted residuals' noise this is the Gauss–Newton (sandwich) covariance

``Cov p̂ = (JᵀJ)⁻¹ Jᵀ Σ J (JᵀJ)⁻¹``,

which is ``(Jᵀ Σ⁻¹ J)⁻¹ = (J_aᵀ W J_a)⁻¹`` when the weights are the data's (``W = Σ_a⁻¹``, the
Gauss–Markov choice of the paper's section 2.4).  Parameters held at a bound are set by the
bound, not by the data: they are left out (their rows and columns are NaN).

The noise of the residuals follows from the noise of the data (:func:`residual_noise_covariance`):

* a frequency with relative standard deviation ``σ_f`` gives ``r_f = λ/λ̃ − 1`` a standard
  deviation ``2 σ_f`` (times ``w_f``);
* a shape whose components carry noise ``σ_s · max|φ̃|`` gives the ratios ``φ̃_l/φ̃_r`` the
  covariance ``σ_s² ρ² (I + q qᵀ)``, ``q_l = φ̃_l/φ̃_r``, ``ρ = max|φ̃|/|φ̃_r|`` (times ``w_s²``):
  the noise of the reference component is common to all ratios of a mode.

What the data can resolve: the singular values ``s_i`` of the *whitened* Jacobian ``L⁻¹ J``
(``Σ = L Lᵀ``, data rows only) give the standard deviation ``1/s_i`` of the best (Gauss–Markov)
estimate along the right singular vector ``v_i``, in the parameters' own units.  A direction
with ``1/s_i`` above ``resolution`` is one the data cannot determine; a parameter whose own
posterior standard deviation is above ``resolution`` is reported as not determined.

How much each group of residuals (frequencies, shapes) is to be trusted can also be estimated
from the fit itself (:func:`variance_components`, Helmert/Förstner variance-component
estimation): the group's sum of squares over its share of the redundancy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.errors import UpdateError

__all__ = [
    "DEFAULT_RESOLUTION",
    "ParameterUncertainty",
    "VarianceComponents",
    "gauss_newton_covariance",
    "maximum_likelihood_shape_weight",
    "residual_noise_covariance",
    "shape_ratio_covariance",
    "shape_whitening",
    "variance_components",
    "whitened_chi_square",
]

DEFAULT_RESOLUTION = 0.1
"""Largest posterior standard deviation (parameter units: a correction factor, 10 points) of a
parameter or direction that counts as determined by the data."""


@dataclass(frozen=True, eq=False)
class ParameterUncertainty:
    """Posterior covariance and resolution of the parameters of a fit.

    Attributes
    ----------
    names
        Parameter names, in the order of ``p``.
    covariance
        Gauss–Newton (sandwich) covariance of the estimate, parameter units squared (n × n);
        NaN in the rows and columns of parameters held at a bound.
    free
        Per parameter: not held at a bound (its value is set by the data).
    singular_values
        Of the whitened Jacobian restricted to the free parameters, descending (1/parameter unit).
    directions
        Right singular vectors (columns, over the free parameters, in ``names`` order).
    resolution
        The criterion: a standard deviation above it is "not determined".
    gauss_markov_covariance
        ``(J̃ᵀ J̃)⁻¹`` of the whitened Jacobian (free parameters; NaN elsewhere): the covariance of
        the best estimate the data allow, whatever the weights used.
    """

    names: list[str]
    covariance: np.ndarray
    free: np.ndarray
    singular_values: np.ndarray
    directions: np.ndarray
    resolution: float = DEFAULT_RESOLUTION
    gauss_markov_covariance: np.ndarray | None = None

    @property
    def std(self) -> np.ndarray:
        """Posterior standard deviation per parameter (NaN when held at a bound)."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def gauss_markov_std(self) -> np.ndarray:
        """Standard deviation of the best (Gauss–Markov) estimate per parameter (NaN when held)."""
        return np.sqrt(np.diag(self.gauss_markov_covariance))

    @property
    def determined(self) -> np.ndarray:
        """Per parameter: free and with a posterior standard deviation within ``resolution``."""
        with np.errstate(invalid="ignore"):
            return self.free & (self.std <= self.resolution)

    @property
    def direction_std(self) -> np.ndarray:
        """``1/s_i``: the standard deviation of the best estimate along each singular direction."""
        with np.errstate(divide="ignore"):
            return 1.0 / self.singular_values

    def undetermined_directions(self, top: int = 3) -> list[dict]:
        """The directions whose ``1/s_i`` exceeds ``resolution``: their std and largest components.

        Tie rule for the components listed: by decreasing magnitude, then by parameter order
        (a stable sort).
        """
        free_names = [name for name, keep in zip(self.names, self.free) if keep]
        rows = []
        for k in np.flatnonzero(self.direction_std > self.resolution):
            v = self.directions[:, k]
            v = v * (1.0 if v[int(np.argmax(np.abs(v) >= (1 - 1e-9) * np.abs(v).max()))] > 0 else -1.0)
            order = np.argsort(-np.round(np.abs(v), 9), kind="stable")[:top]
            rows.append({"std": float(self.direction_std[k]),
                         "components": ", ".join(f"{v[i]:+.2f} {free_names[i]}" for i in order)})
        return rows

    def subset(self, indices: Sequence[int], names: Sequence[str] | None = None) -> ParameterUncertainty:
        """The marginal posterior of some parameters (e.g. one stage's of a joint fit).

        The covariances are the sub-blocks; the singular values and directions are those of
        the marginal Gauss–Markov covariance (``1/s_i`` its eigenvalues' square roots, in
        decreasing ``s_i``; tie rule: numpy's ``eigh`` order, reversed, then the sign of
        :func:`gauss_newton_covariance`).
        """
        index = np.asarray(list(indices), dtype=int)
        free = self.free[index]
        gm = self.gauss_markov_covariance[np.ix_(index, index)]
        values, vectors = np.linalg.eigh(np.nan_to_num(gm[np.ix_(free, free)], nan=0.0))
        values, vectors = values[::-1], vectors[:, ::-1]
        with np.errstate(divide="ignore"):
            s = 1.0 / np.sqrt(np.maximum(values, 0.0))
        order = np.argsort(-s, kind="stable")
        s, vectors = s[order], vectors[:, order]
        for k in range(vectors.shape[1]):
            column = vectors[:, k]
            lead = int(np.argmax(np.abs(column) >= (1 - 1e-9) * np.abs(column).max()))
            if column[lead] < 0:
                vectors[:, k] = -column
        return ParameterUncertainty(list(names) if names is not None else [self.names[k] for k in index],
                                    self.covariance[np.ix_(index, index)], free, s, vectors, self.resolution, gm)

    def field_std(self, matrix: np.ndarray, columns: Sequence[int], *, gauss_markov: bool = False) -> np.ndarray:
        """Standard deviation of a linear field ``f = M p[columns]`` (e.g. a damage field on a grid).

        Held parameters count as exact (zero variance).  ``gauss_markov``: that of the best
        estimate the data allow (``gauss_markov_covariance``, the data's own weights) instead
        of the estimate's with the weights used.
        """
        source = self.gauss_markov_covariance if gauss_markov else self.covariance
        cov = np.nan_to_num(source[np.ix_(columns, columns)], nan=0.0)
        M = np.asarray(matrix, dtype=float)
        return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", M, cov, M), 0.0))


def shape_ratio_covariance(shape: np.ndarray, reference: int) -> np.ndarray:
    """Covariance of the ratios ``φ̃_l/φ̃_r`` per unit shape noise: ``ρ² (I + q qᵀ)``.

    Parameters
    ----------
    shape
        The measured shape (any scale), its components' noise ``σ_s · max|φ̃|``.
    reference
        Index of the reference component ``r``.

    Returns
    -------
    numpy.ndarray
        ``(n − 1, n − 1)``, dimensionless; times ``σ_s²`` it is the ratios' covariance.
    """
    shape = np.asarray(shape, dtype=float)
    q = np.delete(shape, reference) / shape[reference]
    rho = np.abs(shape).max() / abs(shape[reference])
    return rho**2 * (np.eye(q.size) + np.outer(q, q))


def shape_whitening(shapes: Sequence[np.ndarray], references: Sequence[int]) -> list[np.ndarray]:
    """Per mode, ``T = L⁻¹`` with ``L Lᵀ = ρ² (I + q qᵀ)`` (Cholesky): ``T`` times the ratio
    residuals has independent noise of standard deviation ``σ_s`` (dimensionless matrices).

    The common part of the ratios' noise, that of the reference component, is a scaling of
    the whole measured shape; the transform takes it out, which is what weighting each
    ratio alone (eq 21) cannot do.
    """
    out = []
    for shape, ref in zip(shapes, references, strict=True):
        L = np.linalg.cholesky(shape_ratio_covariance(shape, int(ref)))
        out.append(np.linalg.solve(L, np.eye(L.shape[0])))
    return out


def maximum_likelihood_shape_weight(freq_std: float, shape_std: float, freq_weight: float = 1.0) -> float:
    """``w_s = 2 σ_f w_f / σ_s``: the shape weight that gives a (whitened) shape-ratio residual
    the noise standard deviation of a frequency residual (``2 σ_f w_f``, as ``λ ∝ f²``).

    With equal noise on every residual the least-squares estimate is the maximum-likelihood
    one (Gauss–Markov) and the cost at the solution is ``≈ ½ m (2 σ_f w_f)²``, the discrepancy
    principle's level.  0.7 for the stated 0.7 % frequencies and 2 % shapes.

    Raises
    ------
    UpdateError
        For a standard deviation ≤ 0.
    """
    if not (freq_std > 0 and shape_std > 0 and freq_weight > 0):
        raise UpdateError(f"the maximum-likelihood shape weight needs freq_std, shape_std and freq_weight > 0, "
                          f"got {freq_std}, {shape_std}, {freq_weight}")
    return 2.0 * freq_std * freq_weight / shape_std


def residual_noise_covariance(problem, *, freq_std: float, shape_std: float, n_prior: int = 0) -> np.ndarray:
    """Covariance of the noise in ``problem``'s weighted residual vector (in its order).

    Parameters
    ----------
    problem
        A :class:`~frfdd.updating.ModalFitProblem` (its measured modes, weights, references).
    freq_std
        Relative standard deviation of a measured frequency (0.007 for 0.7 %).
    shape_std
        Standard deviation of a measured shape component, as a fraction of the shape's largest
        component (0.02 for 2 %).
    n_prior
        Prior rows appended after the data rows (no noise).

    Returns
    -------
    numpy.ndarray
        ``(m, m)``, block-diagonal: per mode its frequency, then its shape ratios (through the
        problem's ``shape_transforms`` ``T``, if any: ``w_s² σ_s² T ρ²(I + q qᵀ) Tᵀ``; ``q``,
        ``ρ`` of the problem's ``noise_shapes`` if set, else of the measured shapes).
    """
    if freq_std < 0 or shape_std < 0:
        raise UpdateError(f"noise standard deviations must be ≥ 0, got freq_std={freq_std}, shape_std={shape_std}")
    blocks = []
    at = getattr(problem, "noise_shapes", None)
    for k, measured in enumerate(problem.measured):
        blocks.append(np.array([[(problem.w_f * 2.0 * freq_std) ** 2]]))
        if problem.shapes:
            block = shape_ratio_covariance(measured.shape if at is None else at[k], problem.references[k])
            transforms = getattr(problem, "shape_transforms", None)
            if transforms is not None:
                block = transforms[k] @ block @ transforms[k].T
            blocks.append((problem.w_s * shape_std) ** 2 * block)
    m = sum(b.shape[0] for b in blocks) + n_prior
    sigma = np.zeros((m, m))
    start = 0
    for b in blocks:
        sigma[start:start + b.shape[0], start:start + b.shape[0]] = b
        start += b.shape[0]
    return sigma


def gauss_newton_covariance(jacobian: np.ndarray, noise_covariance: np.ndarray, names: Sequence[str], *,
                            free: Sequence[bool] | None = None, resolution: float = DEFAULT_RESOLUTION,
                            upstream: tuple[np.ndarray, np.ndarray] | None = None) -> ParameterUncertainty:
    """The posterior covariance of a least-squares estimate and the resolution of its data.

    Parameters
    ----------
    jacobian
        ``J`` of the weighted residuals at the estimate (m × n), prior rows included.
    noise_covariance
        ``Σ`` of the weighted residuals' noise (m × m); rows of zero variance (priors) are
        treated as exact.
    names
        Parameter names (n).
    free
        Per parameter, whether it is free (default all); held ones are left out.
    resolution
        Largest standard deviation of a determined parameter or direction, parameter units.
    upstream
        ``(J_u, C_u)``: the residuals' Jacobian with respect to the parameters of an earlier
        estimate the model was built on (m × n_u), and that estimate's covariance (n_u × n_u;
        NaN entries count as exact).  Its error moves this estimate by ``−(JᵀJ)⁻¹Jᵀ J_u δu``,
        independent of this stage's noise: ``(JᵀJ)⁻¹Jᵀ (Σ + J_u C_u J_uᵀ) J (JᵀJ)⁻¹``.

    Raises
    ------
    UpdateError
        For mismatched shapes.
    """
    J = np.asarray(jacobian, dtype=float)
    sigma = np.asarray(noise_covariance, dtype=float)
    m, n = J.shape
    if sigma.shape != (m, m) or len(names) != n:
        raise UpdateError(f"Jacobian {J.shape}, noise covariance {sigma.shape} and {len(names)} names do not match")
    keep = np.ones(n, dtype=bool) if free is None else np.asarray(free, dtype=bool)
    Jf = J[:, keep]
    # A⁻¹ by the SVD of J: exact for the normal matrix, no squaring of the condition number
    u, s, vt = np.linalg.svd(Jf, full_matrices=False)
    tiny = s <= 1e-13 * max(s.max(initial=0.0), 1e-300)
    with np.errstate(divide="ignore"):
        s_inv = np.where(tiny, 0.0, 1.0 / s)
    pinv = (vt.T * s_inv) @ u.T  # (JᵀJ)⁻¹Jᵀ
    total = sigma
    if upstream is not None:
        J_u, C_u = (np.asarray(a, dtype=float) for a in upstream)
        if J_u.shape[0] != m or C_u.shape != (J_u.shape[1],) * 2:
            raise UpdateError(f"upstream Jacobian {J_u.shape} and covariance {C_u.shape} do not match {m} residuals")
        total = sigma + J_u @ np.nan_to_num(C_u, nan=0.0) @ J_u.T
    cov_free = pinv @ total @ pinv.T
    if tiny.any():  # directions without any data: the parameters they touch have no finite variance
        touched = np.any(np.abs(vt[tiny]) > 1e-12, axis=0)
        cov_free[touched, :] = np.inf
        cov_free[:, touched] = np.inf
    covariance = np.full((n, n), np.nan)
    covariance[np.ix_(keep, keep)] = cov_free
    # resolution: the whitened Jacobian of the data rows
    data = np.diag(sigma) > 0
    L = np.linalg.cholesky(sigma[np.ix_(data, data)])
    whitened = np.linalg.solve(L, Jf[data])
    _, sw, vwt = np.linalg.svd(whitened, full_matrices=False)
    with np.errstate(divide="ignore"):
        gm_free = (vwt.T / sw**2) @ vwt
    gauss_markov = np.full((n, n), np.nan)
    gauss_markov[np.ix_(keep, keep)] = gm_free
    # a stated sign for each direction: its largest component (the first within 1e-9) positive
    for k in range(vwt.shape[0]):
        row = vwt[k]
        lead = int(np.argmax(np.abs(row) >= (1 - 1e-9) * np.abs(row).max()))
        if row[lead] < 0:
            vwt[k] = -row
    return ParameterUncertainty(list(names), covariance, keep, sw, vwt.T, resolution, gauss_markov)


def whitened_chi_square(residual: np.ndarray, noise_covariance: np.ndarray) -> float:
    """``rᵀ Σ⁻¹ r`` over the rows with noise (prior rows, of zero variance, left out): the misfit
    in units of the data's stated accuracy, whatever the weights of the fit.

    Two nested fits of the same data (the finer one with ``k`` more parameters) differ in it by
    about ``χ²_k`` when the extra parameters only fit noise (Wilks): a larger drop is the data's
    support for them.

    >>> whitened_chi_square(np.array([0.2, -0.1, 0.0]), np.diag([0.01, 0.01, 0.0]))
    5.0
    """
    r = np.asarray(residual, dtype=float)
    sigma = np.asarray(noise_covariance, dtype=float)
    if sigma.shape != (r.size, r.size):
        raise UpdateError(f"residual of {r.size} rows and noise covariance {sigma.shape} do not match")
    data = np.diag(sigma) > 0
    L = np.linalg.cholesky(sigma[np.ix_(data, data)])
    z = np.linalg.solve(L, r[data])
    return float(z @ z)


@dataclass(frozen=True)
class VarianceComponents:
    """Variance components of groups of residuals (:func:`variance_components`).

    Two sets of the same groups (e.g. two stages measured alike) pool by ``+``.

    Attributes
    ----------
    groups
        Group names.
    sum_squares
        Per group, ``Σ e²`` of its *unweighted* residuals ``e = r / w_g`` (residual units²).
    redundancy
        Per group, its share of the redundancy ``m_g − tr H_gg`` (dimensionless).
    rows
        Per group, its number of residuals ``m_g``.
    """

    groups: tuple[str, ...]
    sum_squares: np.ndarray
    redundancy: np.ndarray
    rows: np.ndarray

    @property
    def variances(self) -> np.ndarray:
        """``σ̂_g² = Σ e² / r_g``: the estimated noise variance of one unweighted residual of group ``g``."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.sum_squares / self.redundancy

    def std(self, group: str) -> float:
        """``σ̂_g`` of one group (residual units)."""
        return float(np.sqrt(self.variances[self.groups.index(group)]))

    def weight(self, group: str, reference: str, reference_weight: float = 1.0) -> float:
        """The weight of ``group`` that gives its residuals the noise of ``reference``'s (weighted by
        ``reference_weight``): ``w_g = w_ref σ̂_ref / σ̂_g``, the maximum-likelihood ratio."""
        return float(reference_weight * self.std(reference) / self.std(group))

    def __add__(self, other: VarianceComponents) -> VarianceComponents:
        if other.groups != self.groups:
            raise UpdateError(f"cannot pool variance components of groups {self.groups} and {other.groups}")
        return VarianceComponents(self.groups, self.sum_squares + other.sum_squares,
                                  self.redundancy + other.redundancy, self.rows + other.rows)


def variance_components(residual: np.ndarray, jacobian: np.ndarray, groups, *,
                        free: Sequence[bool] | None = None) -> VarianceComponents:
    """Helmert/Förstner variance components of a least-squares fit, one per group of residuals.

    For weighted residuals ``r = w_g e`` (group ``g`` of ``m_g`` rows, unweighted residuals
    ``e`` of noise variance ``σ_g²``, independent) at the estimate, with hat matrix
    ``H = J (JᵀJ)⁻¹ Jᵀ`` (free parameters only), ``E[‖r_g‖²] ≈ w_g² σ_g² (m_g − tr H_gg)``: the
    estimate ``σ̂_g² = ‖e_g‖² / (m_g − tr H_gg)`` is unbiased to first order when the weights
    are right.  Iterating the fit with ``w_g ∝ 1/σ̂_g`` until the weights no longer change (every
    group's weighted sum of squares equal to its redundancy, in units of one common variance)
    is variance-component estimation; its fixed point does not depend on the start.

    Parameters
    ----------
    residual, jacobian
        ``r`` (m,) and ``J`` (m × n) of the weighted residuals at the estimate (rows in no group,
        e.g. a prior, take part in ``H`` only).
    groups
        Group name → ``(rows, weight)``: a boolean mask (m,) or row indices, and the weight
        ``w_g`` of the group's rows (scalar or per row).
    free
        Per parameter, whether it is free (default all); parameters held at a bound use no
        redundancy.

    Returns
    -------
    VarianceComponents

    Raises
    ------
    UpdateError
        For mismatched shapes or a weight ≤ 0.

    Examples
    --------
    >>> J = np.array([[1.0], [1.0], [1.0], [1.0]])
    >>> vc = variance_components(np.array([1.0, -1.0, 2.0, -2.0]), J,
    ...                          {"a": ([0, 1], 1.0), "b": ([2, 3], 2.0)})
    >>> vc.variances.round(3).tolist(), vc.redundancy.tolist()
    ([1.333, 1.333], [1.5, 1.5])
    """
    r = np.asarray(residual, dtype=float)
    J = np.asarray(jacobian, dtype=float)
    if J.ndim != 2 or J.shape[0] != r.size:
        raise UpdateError(f"residual of {r.size} rows and Jacobian {J.shape} do not match")
    keep = np.ones(J.shape[1], dtype=bool) if free is None else np.asarray(free, dtype=bool)
    u, s, _ = np.linalg.svd(J[:, keep], full_matrices=False)
    u = u[:, s > 1e-13 * max(s.max(initial=0.0), 1e-300)]
    leverage = np.sum(u**2, axis=1)
    names, sums, redundancy, rows = [], [], [], []
    for name, (index, weight) in groups.items():
        index = np.asarray(index)
        index = np.flatnonzero(index) if index.dtype == bool else index.astype(int)
        w = np.broadcast_to(np.asarray(weight, dtype=float), index.shape)
        if np.any(w <= 0):
            raise UpdateError(f"variance components: group {name!r} has a weight <= 0")
        names.append(name)
        sums.append(float(np.sum((r[index] / w) ** 2)))
        redundancy.append(float(index.size - leverage[index].sum()))
        rows.append(index.size)
    return VarianceComponents(tuple(names), np.array(sums), np.array(redundancy), np.array(rows))
