"""Pairing measured frequencies and antiresonances with the model's, explicitly and reported."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from frfdd.dynamics.mac import mac
from frfdd.dynamics.modes import Modes
from frfdd.errors import PairingError
from frfdd.ties import best_assignment, order_preserving_pairs
from frfdd.updating.targets import AntiresonanceTarget, FrequencyTarget

__all__ = ["Pair", "pair_frequency_targets", "pair_antiresonance_targets", "track_pairs", "paired_damping"]


@dataclass(frozen=True)
class Pair:
    """One paired target.

    Attributes
    ----------
    kind
        ``"natural"`` or ``"antiresonance"``.
    target
        Index of the target in its list.
    model
        Index of the model quantity: elastic mode index, or zero index within its FRF.
    target_hz, model_hz
        The two frequencies, Hz.
    rule
        How the pair was made: ``"mode"`` (given), ``"mac"``, ``"order"`` or ``"nearest"``.
    mac
        MAC of the pair (MAC pairing only).
    frf
        ``(output, input)`` for antiresonances.
    """

    kind: str
    target: int
    model: int
    target_hz: float
    model_hz: float
    rule: str
    mac: float | None = None
    frf: tuple[str, str] | None = None

    @property
    def error_pct(self) -> float:
        """Model minus target, % of target."""
        return 100.0 * (self.model_hz / self.target_hz - 1.0)


def paired_damping(targets: Sequence[FrequencyTarget], modes: Modes, zetas: Sequence[float], *,
                   rel_tol: float = 0.15, mac_threshold: float = 0.8) -> tuple[np.ndarray, float]:
    """Identified damping ratios placed on the model's modes: ``(ζ by elastic model mode, ζ of the others)``.

    Each measured mode (``targets[k]`` with its ratio ``zetas[k]``) is paired with a model mode as
    :func:`pair_frequency_targets` pairs them (MAC on the shapes, else order and frequency); the
    model's modes that no measured mode pairs with take the mean identified ratio, which is also
    the ratio of every mode beyond.  ``ModalDamping(*paired_damping(...))`` is the damping of a
    catalogue or of variants of the model (``[damping] zeta``/``default`` of a specification).

    Examples
    --------
    >>> from frfdd.dofs import DofIndex
    >>> from frfdd.dynamics import Modes
    >>> m = Modes((2 * np.pi * np.array([2.0, 5.0, 9.0])) ** 2, np.eye(3), DofIndex(["1:ux", "2:ux", "3:ux"]), np.zeros(3, bool))
    >>> targets = [FrequencyTarget(5.1, 0.01, mode=2), FrequencyTarget(9.2, 0.01, mode=3)]  # (or paired by MAC)
    >>> zeta, rest = paired_damping(targets, m, [0.02, 0.01])
    >>> zeta.tolist(), rest
    ([0.015, 0.02, 0.01], 0.015)
    """
    if len(zetas) != len(targets):
        raise PairingError(f"zetas: one ratio per target ({len(targets)}), got {len(zetas)}")
    pairs, _ = pair_frequency_targets(targets, modes, rel_tol=rel_tol, mac_threshold=mac_threshold)
    mean = float(np.mean(zetas)) if len(zetas) else 0.01
    zeta = np.full(max((p.model for p in pairs), default=-1) + 1, mean)
    for p in pairs:
        zeta[p.model] = float(zetas[p.target])
    return (zeta if zeta.size else np.array([mean])), mean


def pair_frequency_targets(targets: Sequence[FrequencyTarget], modes: Modes, *, rel_tol: float = 0.15,
                           mac_threshold: float = 0.8) -> tuple[list[Pair], list[int]]:
    """Pair natural-frequency targets with elastic modes.

    Targets with ``mode`` set take that mode; targets with a shape are paired by MAC
    (optimal one-to-one, MAC ≥ ``mac_threshold``, among modes within ``rel_tol`` in frequency);
    the rest — and shaped targets that found no MAC partner — by order among the modes still
    free, provided the frequencies agree within ``rel_tol``.

    Returns
    -------
    pairs, unpaired
        The pairs, and the indices of targets left without a mode.
    """
    elastic = modes.elastic()
    freqs = elastic.freqs
    taken: set[int] = set()
    pairs: list[Pair] = []
    unpaired: list[int] = []
    for t, target in enumerate(targets):
        if target.mode is not None:
            m = target.mode - 1
            if 0 <= m < freqs.size and m not in taken:
                pairs.append(Pair("natural", t, m, target.freq, float(freqs[m]), "mode"))
                taken.add(m)
            else:
                unpaired.append(t)
    shaped = [t for t, target in enumerate(targets) if target.mode is None and target.shape is not None]
    if shaped:
        free = [m for m in range(freqs.size) if m not in taken]
        matrix = np.zeros((len(shaped), len(free)))
        for a, t in enumerate(shaped):
            target = targets[t]
            matrix[a] = mac(target.shape, elastic.at(list(target.dofs))[:, free]).ravel()
            far = np.abs(freqs[free] / target.freq - 1.0) > rel_tol
            matrix[a, far] = 0.0  # a shape match far away in frequency is no pair
        done = set()
        for a, b in best_assignment(matrix, matrix >= mac_threshold):
            t, m = shaped[a], free[b]
            pairs.append(Pair("natural", t, m, targets[t].freq, float(freqs[m]), "mac", float(matrix[a, b])))
            taken.add(m)
            done.add(a)
        mac_failed = [shaped[a] for a in range(len(shaped)) if a not in done]
    else:
        mac_failed = []
    # Targets without shapes, and shaped ones whose MAC found no partner (e.g. a near-degenerate
    # pair whose model shapes are arbitrary mixes), are paired by order among the free modes.
    ordered = sorted([t for t, target in enumerate(targets) if target.mode is None and target.shape is None]
                     + mac_failed, key=lambda t: targets[t].freq)
    free = [m for m in range(freqs.size) if m not in taken]
    for k, t in enumerate(ordered):
        if k < len(free) and abs(freqs[free[k]] / targets[t].freq - 1.0) <= rel_tol:
            pairs.append(Pair("natural", t, free[k], targets[t].freq, float(freqs[free[k]]), "order"))
        else:
            unpaired.append(t)
    pairs.sort(key=lambda p: p.target)
    return pairs, sorted(unpaired)


def pair_antiresonance_targets(targets: Sequence[AntiresonanceTarget], model_zeros: Mapping[tuple[str, str], np.ndarray],
                               *, rel_tol: float = 0.15, rule: str = "nearest") -> tuple[list[Pair], list[int]]:
    """Pair antiresonance targets with model zeros of the same FRF.

    ``rule="nearest"`` pairs one-to-one within ``rel_tol``: the most pairs, then the least total
    ``|log(f_model/f_target)|``, among order-preserving assignments (the k-th lowest paired target
    of an FRF meets the k-th lowest paired zero).  Order preservation is the tie rule: with this
    cost a crossed assignment is never better than the non-crossed one, and when all targets of a
    group lie on one side of all zeros the two totals are exactly equal, so without the rule
    round-off would pick (see :func:`~frfdd.ties.order_preserving_pairs`; exact
    ties among non-crossed choices go to the lower frequency).  A target outside ``rel_tol`` of
    every zero takes no part, so it cannot take a zero from a target that has one in reach.
    ``rule="order"`` pairs the k-th measured zero of an FRF with the k-th model zero (refusing
    pairs outside ``rel_tol``).

    Parameters
    ----------
    model_zeros
        ``(output, input)`` → model antiresonances of that FRF, Hz ascending.
    """
    if rule not in ("nearest", "order"):
        raise PairingError(f"rule must be 'nearest' or 'order', got {rule!r}")
    pairs: list[Pair] = []
    unpaired: list[int] = []
    by_frf: dict[tuple[str, str], list[int]] = {}
    for t, target in enumerate(targets):
        by_frf.setdefault(target.frf, []).append(t)
    for key, indices in by_frf.items():
        zeros = np.asarray(model_zeros.get(key, np.zeros(0)), dtype=float)
        indices = sorted(indices, key=lambda t: (targets[t].freq, t))
        if zeros.size == 0:
            unpaired += indices
            continue
        measured = np.array([targets[t].freq for t in indices])
        within = np.abs(zeros[None, :] / measured[:, None] - 1.0) <= rel_tol
        if rule == "order":
            chosen = [(a, a) for a in range(min(len(indices), zeros.size)) if within[a, a]]
        else:
            chosen = order_preserving_pairs(measured, zeros, within)
        for a, b in chosen:
            pairs.append(Pair("antiresonance", indices[a], int(b), float(measured[a]), float(zeros[b]), rule, frf=key))
        done = {a for a, _ in chosen}
        unpaired += [indices[a] for a in range(len(indices)) if a not in done]
    pairs.sort(key=lambda p: p.target)
    return pairs, sorted(unpaired)


def track_pairs(previous: Mapping[int, np.ndarray], vectors: np.ndarray, freqs: np.ndarray,
                target_freqs: Mapping[int, float], *, rel_tol: float = 0.15,
                threshold: float = 0.5) -> dict[int, tuple[int, float]]:
    """Follow paired model quantities from one model to the next by their vectors.

    Parameters
    ----------
    previous
        Target index → the vector (mode shape or antiresonance eigenvector) of its partner in
        the previous model.
    vectors, freqs
        Candidates in the new model: vectors as columns, frequencies in Hz.
    target_freqs
        Target index → measured frequency, Hz (a tracked pair must stay within ``rel_tol``).
    threshold
        Least MAC between old and new vector.

    Returns
    -------
    dict
        Target index → (candidate index, MAC) for the targets that could be followed; the
        assignment is one-to-one: the most pairs above ``threshold`` and within ``rel_tol``,
        then the largest total MAC, ties decided by
        :func:`~frfdd.ties.best_assignment`'s rule.
    """
    targets = list(previous)
    if not targets or vectors.shape[1] == 0:
        return {}
    old = np.column_stack([previous[t] for t in targets])
    matrix = mac(old, vectors)
    near = np.abs(np.asarray(freqs)[None, :] / np.array([target_freqs[t] for t in targets])[:, None] - 1.0) <= rel_tol
    return {targets[a]: (b, float(matrix[a, b])) for a, b in best_assignment(matrix, (matrix >= threshold) & near)}
