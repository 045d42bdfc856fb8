"""Pairing measured frequencies and antiresonances with the model's, explicitly and reported."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from frfdd.dynamics.mac import mac
from frfdd.dynamics.modes import Modes
from frfdd.updating.targets import AntiresonanceTarget, FrequencyTarget

__all__ = ["Pair", "pair_frequency_targets", "pair_antiresonance_targets", "track_pairs"]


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
        rows, cols = linear_sum_assignment(-matrix)
        done = set()
        for a, b in zip(rows, cols):
            if matrix[a, b] >= mac_threshold:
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

    ``rule="nearest"`` pairs one-to-one by least total ``|log(f_model/f_target)|`` within
    ``rel_tol``; ``rule="order"`` pairs the k-th measured zero of an FRF with the k-th model
    zero (refusing pairs outside ``rel_tol``).

    Parameters
    ----------
    model_zeros
        ``(output, input)`` → model antiresonances of that FRF, Hz ascending.
    """
    if rule not in ("nearest", "order"):
        raise ValueError(f"rule must be 'nearest' or 'order', got {rule!r}")
    pairs: list[Pair] = []
    unpaired: list[int] = []
    by_frf: dict[tuple[str, str], list[int]] = {}
    for t, target in enumerate(targets):
        by_frf.setdefault(target.frf, []).append(t)
    for key, indices in by_frf.items():
        zeros = np.asarray(model_zeros.get(key, np.zeros(0)))
        indices = sorted(indices, key=lambda t: targets[t].freq)
        if zeros.size == 0:
            unpaired += indices
            continue
        measured = np.array([targets[t].freq for t in indices])
        if rule == "order":
            chosen = [(a, a) for a in range(min(len(indices), zeros.size))]
        else:
            distance = np.abs(np.log(zeros[None, :] / measured[:, None]))
            rows, cols = linear_sum_assignment(distance)
            chosen = list(zip(rows.tolist(), cols.tolist()))
        done = set()
        for a, b in chosen:
            if abs(zeros[b] / measured[a] - 1.0) <= rel_tol:
                t = indices[a]
                pairs.append(Pair("antiresonance", t, int(b), float(measured[a]), float(zeros[b]), rule, frf=key))
                done.add(a)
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
        assignment is one-to-one and maximises the total MAC.
    """
    targets = list(previous)
    if not targets or vectors.shape[1] == 0:
        return {}
    old = np.column_stack([previous[t] for t in targets])
    matrix = mac(old, vectors)
    rows, cols = linear_sum_assignment(-matrix)
    out = {}
    for a, b in zip(rows, cols):
        t = targets[a]
        if matrix[a, b] >= threshold and abs(freqs[b] / target_freqs[t] - 1.0) <= rel_tol:
            out[t] = (int(b), float(matrix[a, b]))
    return out
