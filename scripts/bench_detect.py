"""Detection-side benchmark of ``frfdd study fte``: python scripts/bench_detect.py [--quick] [--out DIR]

Times, in one process with one BLAS thread (threadpoolctl), the parts that the physics training
generator (:mod:`frfdd.structures.fte_training`) and the detectors (:mod:`frfdd.detect`) own,
each *before* (the implementations they replaced, kept below as ``legacy_*``) and *after* (the
library's), in seconds and in *eigh-times*: multiples of one dense ``scipy.linalg.eigh(K, M)``
of the 192-DOF truss, measured in the same run (median of 21, before and after the sections).

1. Training features: the study's physics variants (30 per damaged configuration, 400 of the
   undamaged one) and their float32 log-magnitude features, every configuration (``--quick``:
   every 4th); the parts for one configuration of 30 variants (its basis, the noise-free FRFs,
   the H1 draws, the features).
2. The classifier fits of the study (16 FRFs and the 2 driving points; one algorithm before
   and after: timed once).
3. Prediction per configuration as the study does it (120 test sets: 6 draws × 20): features
   of both sensor sets, the five curve-fit matchers, the four classifier detectors; after, also
   with the healthy-first and nearest-region rules from one distance evaluation
   (:meth:`~frfdd.detect.HealthyFirstClassifier.predict_with_nearest`).  Per configuration and
   × 113 (the study's total on one core).

Checks in the same run: the training features of both paths equal bit for bit, every predicted
label equal, the largest difference of the classifier distances.
"""

from __future__ import annotations

import argparse
import json
import time
import zlib
from pathlib import Path

import numpy as np
import scipy.linalg
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

from frfdd.detect import (
    CurveFitMatcher,
    HealthyFirstClassifier,
    NearestOnly,
    log_magnitude_features,
    pair_indices,
)
from frfdd.dynamics import ModalDamping
from frfdd.errors import MatrixError
from frfdd.structures import fte
from frfdd.structures.fte_rig import AS_BUILT_DAMPING
from frfdd.structures.fte_training import (
    TrainingGenerator,
    _CaseBasis,
    _features_task,
    training_features,
)
from frfdd.ties import first_minimum

from bench import median_time  # scripts/bench.py: the same timing rule (run from scripts/ or as a path)

DAMPING = ModalDamping(AS_BUILT_DAMPING, default=0.01)
SETS = {"2 driving points": list(fte.DRIVING_POINTS), "16 FRFs": None}
N_CONFIGURATIONS = 113


def paired_times(before, after, repeats: int) -> dict:
    """Best of ``repeats`` of each, measured in turn (the machine's load drifts; the best is its cost)."""
    times = {"before_s": [], "after_s": []}
    for _ in range(repeats):
        for key, function in (("before_s", before), ("after_s", after)):
            t0 = time.perf_counter()
            function()
            times[key].append(time.perf_counter() - t0)
    return {key: float(np.min(v)) for key, v in times.items()}


def yardstick() -> float:
    """Seconds of one dense generalized ``eigh`` of the truss (192 DOFs): the unit of every ratio."""
    system = fte.build().assemble()
    K, M = system.K.toarray(), system.M.toarray()
    return median_time(lambda: scipy.linalg.eigh(K, M), 21)


# ------------------------------------------------------------------ the replaced implementations
def legacy_case(gen: TrainingGenerator, damage: fte.Damage) -> _CaseBasis:
    """``TrainingGenerator._case`` before: the element terms projected one element at a time."""
    parts = gen._parts()
    K, M = parts["K"].copy(), parts["M"].copy()
    groups = dict(parts["groups"])
    for name in damage.removed:
        for part in [*groups[name], *parts["masses"][name]]:
            K[np.ix_(part.dofs, part.dofs)] -= part.K
            M[np.ix_(part.dofs, part.dofs)] -= part.M
        groups[name] = []
    for name in damage.half_area:
        old, new = groups[name][0], parts["halves"][name]
        K[np.ix_(old.dofs, old.dofs)] += new.K - old.K
        M[np.ix_(old.dofs, old.dofs)] += new.M - old.M
        groups[name] = [new]
    K, M = 0.5 * (K + K.T), 0.5 * (M + M.T)
    n = K.shape[0]
    factor = scipy.linalg.cho_factor(K, check_finite=False)
    loads = [parts["base_loads"]]
    for name in fte.diagonal_names():
        for part in groups[name]:
            load = np.zeros((n, gen.n_member_shapes))
            load[np.asarray(part.dofs)] = parts["axial"][(name, name in damage.half_area)][:, :gen.n_member_shapes]
            loads.append(load)
    for name in damage.members:
        part = parts["groups"][name][0]
        load = np.zeros((n, 6))
        load[np.asarray(part.dofs)] = parts["axial"][(name, False)]
        loads.append(load)
    static = scipy.linalg.cho_solve(factor, np.hstack(loads), check_finite=False)
    trial = np.linalg.qr(np.hstack([parts["shapes"], static]))[0]
    small_k, small_m = trial.T @ K @ trial, trial.T @ M @ trial
    lam, rot = scipy.linalg.eigh(0.5 * (small_k + small_k.T), 0.5 * (small_m + small_m.T), driver="gvd",
                                 check_finite=False)
    psi = trial @ rot
    names = gen.group_names()
    terms = np.zeros((len(names) + 1, psi.shape[1], psi.shape[1]))
    for g, name in enumerate(names):
        for part in groups[name]:
            p = psi[np.asarray(part.dofs)]
            terms[g] += p.T @ part.K @ p
    for part in parts["springs"]:
        p = psi[np.asarray(part.dofs)]
        terms[-1] += p.T @ part.K @ p / gen.base_nominal
    terms = 0.5 * (terms + terms.transpose(0, 2, 1))
    out_idx, in_idx = parts["dofs"].indices(list(fte.OUTPUTS)), parts["dofs"].indices(list(fte.INPUTS))
    flex = scipy.linalg.cho_solve(factor, np.eye(n)[:, in_idx], check_finite=False)
    flex2 = scipy.linalg.cho_solve(factor, M @ flex, check_finite=False)
    po, pi = psi[out_idx], psi[in_idx]
    return _CaseBasis(lam, terms, po, pi, flex[out_idx] - (po / lam) @ pi.T, flex2[out_idx] - (po / lam**2) @ pi.T)


def legacy_exact_frf(gen: TrainingGenerator, c: _CaseBasis, draws: dict) -> np.ndarray:
    """``TrainingGenerator.exact_frf`` before: whole-array temporaries, one batched eigh."""
    nb = c.omega2.size
    n = draws["modulus"].size
    scale = draws["modulus"][:, None] * draws["factors"] - 1.0
    coefficients = np.concatenate([scale, (draws["base"] - gen.base_nominal)[:, None]], axis=1)
    stiffness = np.tensordot(coefficients, c.terms, axes=(1, 0))
    stiffness[:, np.arange(nb), np.arange(nb)] += c.omega2
    omega2, rotation = np.linalg.eigh(stiffness)
    omega2 = np.maximum(omega2, 1e-300)
    omega = 2.0 * np.pi * gen.lines
    keep = max(1, min(int(np.searchsorted(omega2.min(axis=0), (gen.mode_cutoff * omega[-1]) ** 2)), nb))
    phi_out = np.matmul(c.phi_out[None], rotation)
    phi_in = np.matmul(c.phi_in[None], rotation)
    zeta = gen.damping.ratios(keep)[None, :] * draws["damping"][:, :keep]
    w = omega2[:, :keep]
    denom = (w[:, None, :] - (omega**2)[None, :, None]).astype(np.complex64)
    denom.imag = (2.0 * zeta * np.sqrt(w))[:, None, :] * omega[None, :, None]
    n_out, n_in = c.residual.shape
    pairs = np.ascontiguousarray((phi_out.transpose(0, 2, 1)[:, :keep, :, None]
                                  * phi_in.transpose(0, 2, 1)[:, :keep, None, :]).reshape(n, keep, n_out * n_in))
    receptance = np.matmul(1.0 / denom, pairs.astype(np.float32)).reshape(n, omega.size, n_out, n_in)
    receptance = receptance.astype(complex)
    high_out = phi_out[:, :, keep:]
    static = np.matmul(high_out / omega2[:, None, keep:], phi_in[:, :, keep:].transpose(0, 2, 1))
    dynamic = np.matmul(high_out / omega2[:, None, keep:] ** 2, phi_in[:, :, keep:].transpose(0, 2, 1))
    m = draws["modulus"][:, None, None]
    static, dynamic = static + c.residual[None] / m, dynamic + c.residual2[None] / m**2
    receptance += static[:, None] + (omega**2)[None, :, None, None] * dynamic[:, None]
    return -(omega**2)[None, :, None, None] * receptance


def legacy_measure(gen: TrainingGenerator, H: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``TrainingGenerator.measure`` before: the back substitution as loops over whole arrays."""
    n, n_freq, _, n_in = H.shape
    L = np.zeros((n, n_freq, n_in, n_in), dtype=complex)
    for j in range(n_in):
        L[..., j, j] = np.sqrt(rng.gamma(gen.variability.n_avg - j, 1.0, (n, n_freq)))
        for k in range(j):
            L[..., j, k] = (rng.standard_normal((n, n_freq)) + 1j * rng.standard_normal((n, n_freq))) / np.sqrt(2)
    A = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2) \
        * gen.noise_std[None, None, :, None]
    X = np.empty_like(A)
    for j in range(n_in - 1, -1, -1):
        rest = A[..., j].copy()
        for k in range(j + 1, n_in):
            rest -= X[..., k] * L[:, :, None, k, j]
        X[..., j] = rest / L[:, :, None, j, j]
    return H + X


def legacy_features(data: np.ndarray, pairs, dtype=np.float64) -> np.ndarray:
    """``log_magnitude_features`` before: the whole array gathered, then ``log10|H|``."""
    data = np.asarray(data)
    data = data[None] if data.ndim == 3 else data
    o, i = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    with np.errstate(divide="ignore"):
        logs = np.log10(np.abs(data[:, :, o, i]))
    if not np.all(np.isfinite(logs)):
        raise MatrixError("FRF data hold zeros, NaN or infinities")
    return np.ascontiguousarray(logs.transpose(0, 2, 1).reshape(data.shape[0], -1), dtype=dtype)


def legacy_rng(damage: fte.Damage, seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(damage.label.encode())], spawn_key=(7,)))


def legacy_features_task(gen: TrainingGenerator, states, counts, seed: int, pairs: dict, cache: dict) -> dict:
    """``_features_task`` before: whole variant arrays (basis, FRFs, H1), then the features of each set."""
    n_freq = gen.lines.size
    out = {name: np.empty((sum(counts), len(p) * n_freq), dtype=np.float32) for name, p in pairs.items()}
    row = 0
    for state, count in zip(states, counts):
        rng = legacy_rng(state, seed)
        basis = cache[state.label] if state.label in cache else legacy_case(gen, state)
        data = legacy_measure(gen, legacy_exact_frf(gen, basis, gen.draw(count, rng)), rng)
        for name, p in pairs.items():
            out[name][row:row + count] = legacy_features(data, p, dtype=np.float32)
        row += count
    return out


class LegacyHealthyFirst(HealthyFirstClassifier):
    """The healthy-first classifier with the distances before (the three-term form for every input)."""

    def _distances(self, X):
        check_is_fitted(self, "centroids_")
        return self._reference_distances(validate_data(self, X, reset=False))


class LegacyMatcher(CurveFitMatcher):
    """The curve-fit matcher with the costs before (temporaries, the norms twice per prediction)."""

    def costs(self, tests):
        tests = np.atleast_2d(np.asarray(tests, dtype=float))
        cost = np.einsum("ij,ij->i", tests, tests)[:, None] + self._norms[None, :] - 2.0 * tests @ self.features.T
        return np.maximum(cost, 0.0)

    def predict(self, tests):
        best = first_minimum(self.costs(tests), axis=1, scale=self._scale(tests))
        return np.array(self.labels, dtype=object)[best]


# ------------------------------------------------------------------ sections
def bench_training(gen: TrainingGenerator, pairs: dict, quick: bool, repeats: int) -> tuple[dict, dict, list]:
    states = fte.damage_states()
    chosen = states[::4] if quick else states
    counts = [400 if s.label == "undamaged" else 30 for s in chosen]
    out = {"configurations": len(chosen), "variants": int(sum(counts)), "before_s": 0.0, "after_s": 0.0,
           "before_cpu_s": 0.0, "after_cpu_s": 0.0}
    cache = {"undamaged": gen._case(fte.UNDAMAGED)}  # built with the generator, before and after
    before, after = {name: [] for name in pairs}, {name: [] for name in pairs}
    for k in range(0, len(chosen), 8):  # the study's tasks of 8 configurations, before and after in turn
        task = (chosen[k:k + 8], counts[k:k + 8], 2000, pairs)
        runs = [("before", lambda task=task: legacy_features_task(gen, *task, cache)),
                ("after", lambda task=task: _features_task(gen, *task))]
        for key, run in runs if (k // 8) % 2 else runs[::-1]:
            t0, c0 = time.perf_counter(), time.process_time()
            rows = run()
            out[f"{key}_s"] += time.perf_counter() - t0
            out[f"{key}_cpu_s"] += time.process_time() - c0
            for name in pairs:
                (before if key == "before" else after)[name].append(rows[name])
        gen._basis = {"undamaged": cache["undamaged"]}  # each task builds its own bases, as on a worker
    before = {name: np.concatenate(v) for name, v in before.items()}
    after = {name: np.concatenate(v) for name, v in after.items()}
    out["features_equal"] = all(np.array_equal(before[k], after[k]) for k in pairs)
    out["features_max_difference"] = max(float(np.max(np.abs(before[k] - after[k]))) for k in pairs)
    state = states[5]
    parts = {"basis (one configuration)": (lambda: legacy_case(gen, state),
                                           lambda: (gen._basis.pop(state.label, None), gen._case(state)))}
    draws = gen.draw(30, np.random.default_rng(1))
    H = gen.exact_frf(state, draws)
    data = gen.measure(H, np.random.default_rng(2))
    basis = gen._case(state)
    parts["noise-free FRFs (30 variants)"] = (lambda: legacy_exact_frf(gen, basis, draws),
                                              lambda: gen.exact_frf(state, draws))
    parts["H1 draws (30 variants)"] = (lambda: legacy_measure(gen, H, np.random.default_rng(2)),
                                       lambda: gen.measure(H, np.random.default_rng(2)))
    parts["features, both sets (30 variants)"] = (
        lambda: [legacy_features(data, p, np.float32) for p in pairs.values()],
        lambda: [log_magnitude_features(data, p, np.float32) for p in pairs.values()])
    out["parts"] = {name: paired_times(old, new, repeats) for name, (old, new) in parts.items()}
    y = np.repeat(np.array([s.label for s in chosen], dtype=object), counts)
    return out, after, y


def bench_fits(X: dict, y: np.ndarray) -> tuple[dict, dict]:
    fitted, seconds = {}, {}
    for name in SETS:
        t0 = time.perf_counter()
        fitted[name] = HealthyFirstClassifier(n_components=120, healthy_class="undamaged", false_alarm=0.01).fit(X[name], y)
        seconds[name] = time.perf_counter() - t0
    return fitted, seconds


def bench_prediction(gen: TrainingGenerator, pairs: dict, fitted: dict, repeats: int) -> dict:
    states = fte.damage_states()
    catalogue = np.stack([gen.nominal_frf(s) for s in states])
    labels = [s.label for s in states]
    cat = {name: log_magnitude_features(catalogue, p) for name, p in pairs.items()}
    baseline = {name: log_magnitude_features(gen.variants(fte.UNDAMAGED, 1, 77), p)[0] for name, p in pairs.items()}

    def detectors(legacy: bool) -> dict:
        matcher = LegacyMatcher if legacy else CurveFitMatcher
        out = {}
        for name in SETS:
            classifier = fitted[name]
            if legacy:
                copy = LegacyHealthyFirst.__new__(LegacyHealthyFirst)
                copy.__dict__.update(classifier.__dict__)
                classifier = copy
            out[f"curve-fit, {name}"] = ("direct", name, matcher(cat[name], labels))
            out[f"shift, {name}"] = ("shift", name, matcher(cat[name], labels, reference=cat[name][0]))
            out[f"classifier, {name}"] = ("direct", name, NearestOnly(classifier))
            out[f"healthy-first classifier, {name}"] = ("direct", name, classifier)
        out["curve-fit, calibration"] = ("direct", "2 driving points", matcher(1.001 * cat["2 driving points"], labels))
        return out

    def predict(found: dict, data: np.ndarray, legacy: bool, shared: bool) -> dict:
        features = {name: (legacy_features if legacy else log_magnitude_features)(data, p) for name, p in pairs.items()}
        out = {}
        for name, (kind, sensors, model) in found.items():
            x = features[sensors] - baseline[sensors][None] if kind == "shift" else features[sensors]
            if shared and isinstance(model, NearestOnly):
                continue
            if shared and isinstance(model, HealthyFirstClassifier):
                out[name], out[name.replace("healthy-first classifier", "classifier")] = model.predict_with_nearest(x)
                continue
            out[name] = model.predict(x)
        return out

    before, after = detectors(True), detectors(False)
    rng = np.random.default_rng(5)
    batches = [np.concatenate([gen.variants(states[k], 20, 500 + k) for k in rng.choice(len(states), 6)])
               for _ in range(repeats)]
    times = {"before": [], "after": [], "after, shared distances": []}
    same, largest = True, 0.0
    for data in batches:
        for key, (found, legacy, shared) in {"before": (before, True, False), "after": (after, False, False),
                                             "after, shared distances": (after, False, True)}.items():
            t0 = time.perf_counter()
            result = predict(found, data, legacy, shared)
            times[key].append(time.perf_counter() - t0)
            if key == "before":
                reference = result
            else:
                same = same and all(np.array_equal(reference[k], result[k]) for k in reference)
        for name, p in pairs.items():
            x = log_magnitude_features(data, p)
            d_old, d_new = before[f"healthy-first classifier, {name}"][2]._distances(x), fitted[name]._distances(x)
            largest = max(largest, float(np.max(np.abs(d_old - d_new) / np.abs(d_old).max(axis=1, keepdims=True))))
    parts = {}
    data = batches[0]
    x = {name: log_magnitude_features(data, p) for name, p in pairs.items()}
    parts["features, both sets"] = (lambda: [legacy_features(data, p) for p in pairs.values()],
                                    lambda: [log_magnitude_features(data, p) for p in pairs.values()])
    parts["curve-fit predictions (5 matchers)"] = (
        lambda: [m.predict(x[s]) for k, s, m in before.values() if isinstance(m, CurveFitMatcher)],
        lambda: [m.predict(x[s]) for k, s, m in after.values() if isinstance(m, CurveFitMatcher)])
    parts["classifier distances (4 detectors)"] = (
        lambda: [before[f"healthy-first classifier, {s}"][2]._distances(x[s]) for s in SETS for _ in range(2)],
        lambda: [fitted[s]._distances(x[s]) for s in SETS for _ in range(2)])
    out = {"sets": int(data.shape[0]), "labels_equal": bool(same), "distances_max_rel_difference": largest,
           "per_configuration_s": {k: float(np.median(v)) for k, v in times.items()},
           "parts_per_configuration": {name: paired_times(old, new, repeats) for name, (old, new) in parts.items()}}
    return out


def report(results: dict) -> str:
    e = results["eigh_s"]
    rows = ["| part | before s | after s | before eigh-times | after eigh-times | ratio |", "|---|---|---|---|---|---|"]

    def row(name: str, before: float, after: float) -> None:
        rows.append(f"| {name} | {before:.4f} | {after:.4f} | {before / e:.1f} | {after / e:.1f} | {before / after:.1f} |")

    t = results["training"]
    row(f"training features, {t['configurations']} configurations ({t['variants']} variants)", t["before_s"], t["after_s"])
    row("  (the same, CPU time of this process)", t["before_cpu_s"], t["after_cpu_s"])
    for name, p in t["parts"].items():
        row(f"  {name}", p["before_s"], p["after_s"])
    p = results["prediction"]
    per = p["per_configuration_s"]
    row(f"prediction, one configuration ({p['sets']} sets, 13 detectors)", per["before"], per["after"])
    row("  … with shared classifier distances", per["before"], per["after, shared distances"])
    for name, q in p["parts_per_configuration"].items():
        row(f"  {name}", q["before_s"], q["after_s"])
    row(f"prediction × {N_CONFIGURATIONS} configurations (one core)", N_CONFIGURATIONS * per["before"],
        N_CONFIGURATIONS * per["after"])
    fits = results["fits_s"]
    lines = [(f"# Detection-side benchmark (1 BLAS thread; eigh of the truss {1e3 * e:.2f} ms, before/after "
              f"{results['eigh_s_before_after'][0] * 1e3:.2f}/{results['eigh_s_before_after'][1] * 1e3:.2f} ms)"),
             "", *rows, "",
             "Classifier fits (one algorithm before and after): " + ", ".join(
                 f"{k} {v:.2f} s ({v / e:.0f} eigh-times)" for k, v in fits.items()) + ".",
             (f"Checks: training features equal bit for bit: {t['features_equal']} (largest difference "
              f"{t['features_max_difference']:.1e}); every predicted label equal: {p['labels_equal']}; classifier "
              f"distances within {p['distances_max_rel_difference']:.1e} of each row's largest.")]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description="frfdd detection-side benchmark (before/after)")
    parser.add_argument("--out", default=None, help="folder for bench_detect.json and bench_detect.md")
    parser.add_argument("--quick", action="store_true", help="every 4th configuration, fewer repeats")
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    started = time.perf_counter()
    with threadpool_limits(limits=1):
        print("[0/3] yardstick: dense eigh of the truss", flush=True)
        first = yardstick()
        gen = TrainingGenerator(fte.INITIAL, DAMPING, fte.frequency_lines(400, 2.0, 56.0))
        pairs = {name: pair_indices(fte.OUTPUTS, fte.INPUTS, p) for name, p in SETS.items()}
        print("[1/3] training features (before, after)", flush=True)
        training, X, y = bench_training(gen, pairs, args.quick, repeats)
        print("[2/3] classifier fits", flush=True)
        if args.quick:  # every class needs rows: the quick run fits on all configurations' features
            states = fte.damage_states()
            counts = [400 if s.label == "undamaged" else 30 for s in states]
            X = training_features(gen, states, counts, 2000, pairs)
            y = np.repeat(np.array([s.label for s in states], dtype=object), counts)
        fitted, fits = bench_fits(X, y)
        print("[3/3] prediction per configuration (before, after)", flush=True)
        prediction = bench_prediction(gen, pairs, fitted, repeats)
        last = yardstick()
    results = {"eigh_s": 0.5 * (first + last), "eigh_s_before_after": [first, last], "training": training,
               "fits_s": fits, "prediction": prediction, "total_s": time.perf_counter() - started}
    text = report(results)
    print(text)
    print(f"total {results['total_s']:.0f} s")
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench_detect.json").write_text(json.dumps(results, indent=2, default=float))
        (out / "bench_detect.md").write_text(text)


if __name__ == "__main__":
    main()
