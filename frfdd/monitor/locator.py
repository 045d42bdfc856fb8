"""Locate and size damage from the change since a monitored structure's own baseline.

Given the change table of the fitted assembly (:class:`~frfdd.monitor.MemberChanges`), a later
test's change ``Δ = mean log10|H_test| − mean log10|H_baseline|`` is fitted member by member:

    ``χ²_m(l) = min_η ‖(Δ − D_m(l) − J η)/σ_Δ‖² + ηᵀ P η``,

the nuisances ``η`` (temperature: the common modulus; each band mode's damping) profiled out in
closed form with their prior precision ``P``, and ``σ_Δ = σ √(1/n_baseline + 1/n_test)`` from one
test's feature noise ``σ``.  Then, by stated criteria:

* **change:** the likelihood ratio ``Λ = χ²_0 − min_m,l χ²_m(l)`` of the best member against no
  change; below its threshold (a ``χ²₁`` quantile at the false-alarm rate over the members, or
  higher when calibrated on simulated or measured healthy re-tests, :meth:`ChangeLocator.calibrate`,
  :meth:`ChangeLocator.calibrate_retests`) → ``"no change"``;
* **one member:** the share of the change the best member leaves unexplained, above
  ``one_member_share`` → ``"changed, not one member"`` (two members, or a change the table does
  not hold);
* **which member:** the least ``χ²`` (every member has the same parameters: the likelihood
  ratio and any information criterion agree); the members within a likelihood ratio of
  ``group_ratio`` (``Δχ²/s² < 2 ln group_ratio``) are reported with it as its group;
* **how much:** ``l`` minimises the spline ``χ²_m(l)`` (grid, then a fine search); its std is the
  Gauss–Newton one, ``s/√(dᵀΠd)`` (``d = ∂D/∂l`` whitened, ``Π`` the projection off the
  nuisances, ``s² = max(1, χ²/(n_features − n_η − 1))``), combined with what the member's own
  as-built stiffness leaves unknown, ``l · std(log f_m)`` from the baseline fit's posterior, and
  with what the model's form leaves: the share ``u`` of the change the member does not explain,
  taken as the relative error of the change's amplitude too, ``√u · √(DᵀΠD / dᵀΠd)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2 as chi2_distribution

from frfdd.errors import OptionError
from frfdd.monitor.baseline import FeatureNoise
from frfdd.monitor.changes import MemberChanges
from frfdd.monitor.nuisances import NuisanceFit

__all__ = ["ChangeLocator", "Location", "STATES"]

#: The states of a :class:`Location`.
STATES = ("no change", "damaged", "changed, not one member")

_FINE = 41  # fine search points between a grid minimum's neighbours
_REFINED = 6  # members refined beyond the grid (the least grid χ² first)


@dataclass(frozen=True)
class Location:
    """What the change since the baseline says.

    Attributes
    ----------
    state
        One of :data:`STATES`.
    member
        The best member (``None`` for ``"no change"``).
    group
        The members within the group's likelihood ratio of the best (the best first).
    severity, severity_std
        The fitted loss (fraction) and its std (NaN for ``"no change"``).
    change_statistic
        ``Λ``, the likelihood ratio of the best member against no change.
    residual
        The best fit's ``χ²/n_features``.
    unexplained
        The share of the change the best member leaves: ``(χ²_best − n ρ)/(χ²_0 − n ρ)``, ``ρ`` the
        healthy re-tests' ``χ²/n`` (0 when it fits to the noise, 1 for no fit at all).
    modulus_change
        The fitted relative change of the common modulus (temperature) since the baseline.
    chi2
        ``(n_members,)`` each member's least ``χ²``.
    severity_noise_std
        The part of ``severity_std`` the fit's noise gives (Gauss–Newton along the spline); the
        rest is the member's own stiffness factor's uncertainty.
    """

    state: str
    member: str | None
    group: tuple[str, ...]
    severity: float
    severity_std: float
    change_statistic: float
    residual: float
    unexplained: float
    modulus_change: float
    chi2: np.ndarray = field(repr=False)
    severity_noise_std: float = float("nan")

    @property
    def interval(self) -> tuple[float, float]:
        """The severity's ±2σ interval, clipped to [0, 1]."""
        return (max(0.0, self.severity - 2.0 * self.severity_std), min(1.0, self.severity + 2.0 * self.severity_std))


class ChangeLocator:
    """Locate and size one member's damage from the change since the baseline (see the module notes).

    Parameters
    ----------
    changes
        :func:`~frfdd.monitor.member_changes`'s table.
    noise
        One test's :class:`~frfdd.monitor.FeatureNoise` (:func:`~frfdd.monitor.feature_noise`):
        the grid screens the members with its std at the fitted assembly, every reported
        ``χ²`` uses its std at the measured features themselves.
    nuisance_std
        Prior std of each nuisance's change between two tests ``(n_nuisances,)``, in log factor;
        ``inf`` leaves one free.
    nuisances
        :class:`~frfdd.monitor.NuisanceFit`: temperature and damping fitted through the engine
        first (and again with the best member's change taken out), the linear columns then
        take what is left.  ``None``: linear columns only (changes of a few tenths of the peaks'
        widths).
    false_alarm
        The change test's level on a healthy re-test.
    group_ratio
        Members whose likelihood is within this ratio of the best's are its group.
    one_member_share
        A change whose best member leaves more than this share of it unexplained is "changed,
        not one member" (the analyst's model reproduces a real member's change to a few percent:
        on the truss rig, 4–25 % is left at 5 % loss, 4–10 % at 10 %).
    """

    def __init__(self, changes: MemberChanges, noise: np.ndarray, nuisance_std: np.ndarray, *,
                 nuisances: NuisanceFit | None = None, false_alarm: float = 0.01, group_ratio: float = 20.0,
                 one_member_share: float = 0.4):
        self.changes, self.nuisances = changes, nuisances
        n_features = changes.change.shape[2]
        if not isinstance(noise, FeatureNoise) or noise.scale.shape != (n_features,):
            raise OptionError(f"noise: a FeatureNoise of {n_features} features (frfdd.monitor.feature_noise)")
        self.noise = noise
        self.n_features = n_features
        self.nuisance_std = np.asarray(nuisance_std, dtype=float)
        if self.nuisance_std.shape != (changes.nuisance.shape[1],) or np.any(self.nuisance_std <= 0):
            raise OptionError(f"nuisance_std: one positive std per nuisance {list(changes.nuisance_names)}")
        if not 0.0 < false_alarm < 0.5:
            raise OptionError(f"false_alarm = {false_alarm!r}: a level in (0, 0.5)")
        if not 0.0 < one_member_share < 1.0:
            raise OptionError(f"one_member_share = {one_member_share!r}: a share in (0, 1)")
        if not group_ratio >= 1.0:
            raise OptionError(f"group_ratio = {group_ratio!r}: a likelihood ratio >= 1")
        self.false_alarm, self.group_ratio = float(false_alarm), float(group_ratio)
        n_members = len(changes.members)
        #: The change test's threshold on Λ: χ²₁ at the level over the members, until calibrated.
        self.change_threshold = float(chi2_distribution.isf(self.false_alarm / n_members, 1))
        #: The share of a change one member may leave unexplained and still be "damaged".
        self.one_member_share = float(one_member_share)
        #: The healthy re-tests' χ²/n_features (the noise's level of a fit; 1 until calibrated).
        self.healthy_residual = 1.0
        self._tables: dict[tuple[int, int], dict] = {}
        self._splines: dict[int, object] = {}

    # --- the whitened tables -------------------------------------------------------------------------------------
    def _table(self, n_baseline: int, n_test: int) -> dict:
        key = (int(n_baseline), int(n_test))
        if key not in self._tables:
            sigma = self.noise.std(self.changes.reference) * np.sqrt(1.0 / key[0] + 1.0 / key[1])
            table = self._local(sigma)
            J, inverse = table["J"], table["inverse"]
            D = (self.changes.change / sigma).reshape(-1, sigma.size)  # (n_members · n_losses, F)
            projected = D - (D @ J) @ inverse @ J.T  # Π D
            self._tables = {key: {"key": key, "sigma": sigma, "J": J, "inverse": inverse, "projected": projected,
                                  "energy": np.einsum("ij,ij->i", D, projected)}}
        return self._tables[key]

    def _local(self, sigma: np.ndarray) -> dict:
        """The whitened nuisance columns and their regularised inverse for feature std ``sigma``."""
        J = self.changes.nuisance / sigma[:, None]
        return {"sigma": sigma, "J": J, "inverse": np.linalg.inv(J.T @ J + np.diag(1.0 / self.nuisance_std**2))}

    def _spline(self, member: int):
        if member not in self._splines:
            self._splines[member] = self.changes.spline(member)
        return self._splines[member]

    @staticmethod
    def _profiled(r: np.ndarray, table: dict) -> np.ndarray:
        """``rᵀΠr`` of whitened residual rows ``r``."""
        b = r @ table["J"]
        return np.einsum("ij,ij->i", r, r) - np.einsum("ij,jk,ik->i", b, table["inverse"], b)

    def grid_chi2(self, delta: np.ndarray, n_baseline: int = 1, n_test: int = 1) -> np.ndarray:
        """``χ²_m(l)`` on the grid for change rows ``delta`` ``(n, n_features)``: ``(n, n_members, n_losses)``."""
        table = self._table(n_baseline, n_test)
        w = np.atleast_2d(delta) / table["sigma"]
        a = self._profiled(w, table)
        scores = a[:, None] - 2.0 * w @ table["projected"].T + table["energy"][None]
        return scores.reshape(w.shape[0], len(self.changes.members), self.changes.losses.size)

    # --- calibration ---------------------------------------------------------------------------------------------
    def calibrate(self, healthy: np.ndarray, n_baseline: int = 1, n_test: int = 1) -> "ChangeLocator":
        """Set both thresholds from healthy changes ``(n, n_features)``, later − baseline (re-tests of the
        undamaged assembly, e.g. :func:`~frfdd.monitor.retest_changes`).

        Each row is located as a change of ``n_test`` sets against ``n_baseline``, from the fitted
        assembly's features.  The change
        threshold becomes the larger of the ``χ²₁`` one and the healthy ``Λ``'s ``1 − false_alarm``
        quantile, and the healthy residual level ``ρ`` their median ``χ²/n_features``.
        """
        healthy = np.atleast_2d(np.asarray(healthy, dtype=float))
        if healthy.shape[0] < 20 or healthy.shape[1] != self.n_features:
            raise OptionError(f"healthy: at least 20 re-tests of {self.n_features} features calibrate the thresholds, "
                              f"got {healthy.shape}")
        threshold, self.change_threshold = self.change_threshold, np.inf
        try:
            reference = np.repeat(self.changes.reference[None], int(n_baseline), axis=0)
            found = [self.locate(reference, np.repeat(self.changes.reference[None] + row[None], int(n_test), axis=0))
                     for row in healthy]
        finally:
            self.change_threshold = threshold
        level = 1.0 - self.false_alarm
        self.change_threshold = max(threshold, float(np.quantile([f.change_statistic for f in found], level)))
        self.healthy_residual = float(np.median([f.residual for f in found]))
        return self

    def calibrate_retests(self, baseline: np.ndarray, retests: np.ndarray, *, margin: float = 10.0) -> "ChangeLocator":
        """Raise the change threshold to ``margin`` × the largest ``Λ`` of measured healthy re-tests.

        A baseline period: the structure measured healthy a few more times (other days, other
        temperatures).  The analyst's model reproduces a temperature change only to its model
        form, which simulated re-tests cannot know; on the truss rig a healthy re-test reached
        ``Λ`` = 18–115 against ~13 for the χ²₁ threshold, while a 5 % loss gave 5e5 and more.
        The healthy residual level ``ρ`` becomes their median ``χ²/n_features``.
        """
        retests = np.atleast_2d(retests)
        if retests.shape[0] < 3 or not margin >= 1.0:
            raise OptionError(f"retests: at least 3 healthy re-tests (got {retests.shape[0]}), margin >= 1 "
                              f"(got {margin!r})")
        threshold, self.change_threshold = self.change_threshold, np.inf
        try:
            found = [self.locate(baseline, row[None]) for row in retests]
        finally:
            self.change_threshold = threshold
        self.change_threshold = max(threshold, float(margin) * max(f.change_statistic for f in found))
        self.healthy_residual = max(self.healthy_residual, float(np.median([f.residual for f in found])))
        return self

    def _modulus(self, r: np.ndarray, table: dict, q: np.ndarray | None) -> float:
        """The relative modulus change: the nonlinear fit's, plus what the linear temperature span of residual
        ``r`` reads as (least squares on the modulus derivative)."""
        eta = table["inverse"] @ (table["J"].T @ r)
        fitted = table["J"][:, :4] @ eta[:4]
        d = self.changes.modulus_derivative / table["sigma"]
        return float(np.expm1(fitted @ d / (d @ d) + (0.0 if q is None else q[0])))

    # --- one test ------------------------------------------------------------------------------------------------
    def _refine(self, w: np.ndarray, table: dict, member: int, g: int) -> tuple[float, float, np.ndarray]:
        """The least ``χ²`` of ``member`` near grid point ``g``: ``(χ², loss, whitened residual)``."""
        losses = self.changes.losses
        low, high = losses[max(g - 1, 0)], losses[min(g + 1, losses.size - 1)]
        fine = np.linspace(low, high, _FINE)
        r = w[None] - self._spline(member)(fine) / table["sigma"][None]
        values = self._profiled(r, table)
        best = int(np.argmin(values))
        return float(values[best]), float(fine[best]), r[best]

    def _members(self, target: np.ndarray, key: tuple[int, int], table: dict) -> tuple[np.ndarray, dict, float]:
        """Each member's least ``χ²`` for a change ``target``, the refined fits, and ``χ²_0``.

        The grid (at the assembly's noise) ranks the members; the best ``_REFINED`` are fitted on the
        fine search with the test's own ``table``: the best member and its group are among them.
        The others' ``χ²`` is the grid's, scaled to the test's noise by the ratio of the null fits.
        """
        grid = self.grid_chi2(target, *key)[0]  # (n_members, n_losses)
        w = target / table["sigma"]
        null = float(self._profiled(w[None], table)[0])
        screened = grid.min(axis=1)
        per_member = screened * (null / max(float(grid[0, 0]), 1e-300))
        refined = {}
        for m in np.argsort(screened)[:_REFINED]:
            refined[int(m)] = self._refine(w, table, int(m), int(np.argmin(grid[m])))
            per_member[m] = refined[int(m)][0]
        return per_member, refined, null

    def locate(self, baseline: np.ndarray, test: np.ndarray) -> Location:
        """The :class:`Location` of a test's features against the baseline's.

        Parameters
        ----------
        baseline, test
            Feature rows ``(n_sets, n_features)`` (or one row each) of the baseline and the later
            test, in the table's order (the same FRFs and lines).
        """
        baseline, test = np.atleast_2d(baseline), np.atleast_2d(test)
        n_features = self.n_features
        if baseline.shape[1] != n_features or test.shape[1] != n_features:
            raise OptionError(f"baseline, test: feature rows of {n_features} values, got {baseline.shape}, {test.shape}")
        key = (baseline.shape[0], test.shape[0])
        y_baseline, y_test = baseline.mean(axis=0), test.mean(axis=0)
        sigma = np.sqrt(self.noise.std(y_baseline) ** 2 / key[0] + self.noise.std(y_test) ** 2 / key[1])
        table = self._local(sigma)
        delta = y_test - y_baseline
        # pass 1: the nuisances of no change fitted through the engine, then every member
        offset, q = (np.zeros(n_features), None) if self.nuisances is None else self.nuisances(delta, sigma)
        per_member, refined, null = self._members(delta - offset, key, table)
        best = min(refined, key=lambda m: refined[m][0])
        statistic = null - float(per_member[best])
        if statistic <= self.change_threshold:
            return Location("no change", None, (), float("nan"), float("nan"), statistic, null / n_features, 1.0,
                            self._modulus((delta - offset) / table["sigma"], table, q), per_member)
        if self.nuisances is not None:  # pass 2: the nuisances refitted with the best member's change taken out
            offset, q = self.nuisances(delta - self._spline(best)(refined[best][1]), sigma)
            per_member, refined, _ = self._members(delta - offset, key, table)
            best = min(refined, key=lambda m: refined[m][0])
            statistic = null - float(per_member[best])
        chi2_best, loss, residual = refined[best]
        n_nuisances = table["J"].shape[1]
        scale = max(1.0, chi2_best / max(n_features - n_nuisances - 1, 1))
        members = self.changes.members
        order = np.argsort(per_member)
        group = tuple(members[m] for m in order if m in refined
                      and per_member[m] - per_member[best] < 2.0 * np.log(self.group_ratio) * scale)
        floor = n_features * self.healthy_residual
        unexplained = float(np.clip((chi2_best - floor) / max(chi2_best + statistic - floor, 1e-300), 0.0, 1.0))
        # the severity's std: Gauss–Newton along the spline, the member's own factor, and the model's form
        d = self._spline(best)(loss, 1) / table["sigma"]
        information = float(self._profiled(d[None], table)[0])
        noise_std = np.sqrt(scale / max(information, 1e-300))
        change = self._spline(best)(loss) / table["sigma"]
        amplitude = np.sqrt(max(float(self._profiled(change[None], table)[0]), 0.0) / max(information, 1e-300))
        model_std = np.sqrt(unexplained) * amplitude
        std = float(np.sqrt(noise_std**2 + (loss * self.changes.factor_std[best]) ** 2 + model_std**2))
        state = "damaged" if unexplained <= self.one_member_share else "changed, not one member"
        return Location(state, members[best], group, loss, std, statistic, chi2_best / n_features, unexplained,
                        self._modulus(residual, table, q), per_member, float(noise_std))
