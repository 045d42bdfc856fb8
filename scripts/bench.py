"""frfdd benchmarks, side by side in one process: python scripts/bench.py [--out DIR] [--quick]

Sections (ratios measured in one run; medians of repeated runs where cheap):

1. FRF synthesis on the truss (192 DOFs, 400 lines, 8 × 2 accelerances): frfdd's modal path,
   frfdd's direct solve, and pyyeti's frequency-domain solvers (``FreqDirect`` on the physical
   matrices, ``SolveUnc`` on modal coordinates) when pyyeti is installed (``pip install pyyeti``).
2. Catalogue: Woodbury vs re-solve cases/s; full 113-case builds on 1 and 2 workers.
3. Updating: the truss antiresonant update (wall time, iterations).
4. Matching: test sets per second for the curve-fit matcher and the pattern classifier.
5. Study unit costs: a rig configuration's set-up, one test set, one training variant.
6. Variant engine: variants/s/core on the truss and on a braced frame (a matrices file, not the
   truss) beside its floor (the reduced eigenproblems alone) and the direct solve (one dense
   ``eigh`` of the assembled variant and its modal FRF), and its accuracy against the direct solve.
7. Scale: the N-bay truss (N = 8, 32, 128) with every double-damage case within a bay:
   cases/s and peak memory against N.

The last line of ``bench.md`` is the summary of ratios (each figure against its reference).

Every section runs with one BLAS thread (threadpoolctl) and is also reported in *eigh-times*:
multiples of one dense ``scipy.linalg.eigh(K, M)`` of the 192-DOF truss, measured in the same run
(the yardstick; the median of 21, before and after the sections).

Writes ``bench.json``, ``bench.md`` and ``bench_scale.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

import frfdd as fd
from frfdd.catalogue import Baseline, CatalogueSpec, build_catalogue
from frfdd.detect import CurveFitMatcher, NearestRegionClassifier
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import FteCatalogue

DAMPING = fd.ModalDamping((0.012, 0.010, 0.008, 0.009, 0.011, 0.007, 0.010, 0.008, 0.012, 0.009, 0.010), default=0.01)


def median_time(function, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        function()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def yardstick() -> float:
    """Seconds of one dense generalized ``eigh`` of the truss (192 DOFs): the unit of every ratio."""
    import scipy.linalg

    system = fte.build().assemble()
    K, M = system.K.toarray(), system.M.toarray()
    return median_time(lambda: scipy.linalg.eigh(K, M), 21)


def bench_frf(repeats: int) -> dict:
    system = fte.build().assemble()
    lines = fte.frequency_lines()
    modes = fd.modes(system)
    out = {}
    out["frfdd modal (modes given)"] = median_time(lambda: fd.frf(system, lines, fte.INPUTS, fte.OUTPUTS, damping=DAMPING,
                                                                  quantity="accelerance", modes=modes), repeats)
    out["frfdd modal (with eigensolution)"] = median_time(
        lambda: fd.frf(system, lines, fte.INPUTS, fte.OUTPUTS, damping=DAMPING, quantity="accelerance"), repeats)
    out["frfdd direct"] = median_time(lambda: fd.frf(system, lines, fte.INPUTS, fte.OUTPUTS, damping=DAMPING,
                                                     quantity="accelerance", method="direct"), max(1, repeats // 2))
    reference = fd.frf(system, lines, fte.INPUTS, fte.OUTPUTS, damping=DAMPING, quantity="accelerance",
                       method="direct").data
    accuracy = {}
    try:
        from pyyeti import ode
    except ImportError:
        out["pyyeti"] = None
        return {"seconds": out, "max_rel_difference": accuracy}
    C = fd.modal_damping_matrix(system, DAMPING, modes).C.toarray()
    M, K = system.M.toarray(), system.K.toarray()
    in_idx, out_idx = system.indices(list(fte.INPUTS)), system.indices(list(fte.OUTPUTS))

    def pyyeti_direct():
        solver = ode.FreqDirect(M, C, K)
        result = np.empty((lines.size, len(out_idx), len(in_idx)), complex)
        for j, col in enumerate(in_idx):
            force = np.zeros((system.n_dof, lines.size))
            force[col] = 1.0
            result[:, :, j] = solver.fsolve(force, lines).a[out_idx].T
        return result

    phi = modes.shapes
    zeta = DAMPING.per_mode(modes)

    def pyyeti_modal():
        solver = ode.SolveUnc(np.ones(modes.n_modes), 2 * zeta * modes.omega, modes.omega2, pre_eig=False)
        result = np.empty((lines.size, len(out_idx), len(in_idx)), complex)
        for j, col in enumerate(in_idx):
            force = np.outer(phi[col], np.ones(lines.size))
            result[:, :, j] = (phi[out_idx] @ solver.fsolve(force, lines).a).T
        return result

    out["pyyeti FreqDirect"] = median_time(pyyeti_direct, max(1, repeats // 2))
    out["pyyeti SolveUnc (modes given)"] = median_time(pyyeti_modal, repeats)
    for name, data in (("pyyeti FreqDirect", pyyeti_direct()), ("pyyeti SolveUnc", pyyeti_modal()),
                       ("frfdd modal", fd.frf(system, lines, fte.INPUTS, fte.OUTPUTS, damping=DAMPING,
                                              quantity="accelerance", modes=modes).data)):
        accuracy[name] = float(np.abs(data - reference).max() / np.abs(reference).max())
    return {"seconds": out, "max_rel_difference_vs_frfdd_direct": accuracy}


def bench_catalogue(n_resolve: int, workers: tuple[int, ...]) -> dict:
    model = FteCatalogue()
    lines = fte.frequency_lines()
    sample = [model.cases[i] for i in np.linspace(0, len(model.cases) - 1, n_resolve).astype(int)]
    removals = [c for c in model.cases if c.category == "100%"]
    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        baseline = Baseline(model.baseline(), lines, fte.INPUTS, fte.OUTPUTS, DAMPING)
        t_prepare = time.perf_counter() - t0
        t0 = time.perf_counter()
        fast = baseline.run_many(model, sample)
        t_fast = time.perf_counter() - t0
        t0 = time.perf_counter()
        slow = [baseline.run(model, c, "resolve") for c in sample]
        t_slow = time.perf_counter() - t0
        t_removals = median_time(lambda: baseline.run_many(model, removals), 5)  # their table included
    worst = max(np.abs(a.data - b.data).max() / np.abs(b.data).max() for a, b in zip(fast, slow))
    builds = {}
    spec = CatalogueSpec(model, lines, list(fte.INPUTS), list(fte.OUTPUTS), DAMPING)
    with tempfile.TemporaryDirectory() as tmp:
        for n_jobs in workers:
            path = Path(tmp) / f"c{n_jobs}.h5"
            report = build_catalogue(spec, path, n_jobs=n_jobs, progress=None)
            builds[str(n_jobs)] = {"seconds": report.elapsed_s, "cases_per_s": report.cases_per_second,
                                   "file_mb": path.stat().st_size / 1e6}
    return {"woodbury_cases_per_s": len(sample) / t_fast, "resolve_cases_per_s": len(sample) / t_slow,
            "speedup": t_slow / t_fast, "max_rel_difference": worst, "builds": builds, "prepare_s": t_prepare,
            "removal_cases": len(removals), "removal_seconds": t_removals,
            "removal_cases_per_s": len(removals) / t_removals}


def bench_update() -> dict:
    from frfdd.structures.fte_rig import VirtualRig
    from frfdd.studies.fte_update import identified_targets
    from frfdd.updating import Parameter, penalty_update

    rig = VirtualRig()
    measured = rig.measure(fte.UNDAMAGED, 1, seed=1)[0]
    _, naturals, zeros, _ = identified_targets(measured, natural_std=0.005, antiresonance_std=0.01, fmin=2, fmax=56)
    params = [Parameter(n, getattr(fte.INITIAL, n), fte.PARAMETER_STD[n], lower=0.05 * getattr(fte.INITIAL, n),
                        upper=3 * getattr(fte.INITIAL, n)) for n in fte.UPDATE_PARAMETERS]
    from frfdd.structures.fte_parametric import FteParametricModel

    t0 = time.perf_counter()
    result = penalty_update(FteParametricModel(), params, naturals, zeros, tol=1e-3)
    seconds = time.perf_counter() - t0
    t0 = time.perf_counter()  # the same update with the antiresonances from the pencils (reference path)
    pencil = penalty_update(FteParametricModel(), params, naturals, zeros, tol=1e-3, antiresonance_method="pencil")
    seconds_pencil = time.perf_counter() - t0
    t0 = time.perf_counter()  # the reference path: central differences of the whole model
    reference = penalty_update(lambda v: fte.build(v).assemble(), params, naturals, zeros, tol=1e-3)
    seconds_fd = time.perf_counter() - t0
    difference = max(abs(result.values[k] / reference.values[k] - 1) for k in result.values)
    return {"seconds": seconds, "iterations": result.iterations, "converged": result.converged,
            "targets": len(naturals) + len(zeros), "paired": len(result.pairs),
            "seconds_pencil": seconds_pencil, "iterations_pencil": pencil.iterations,
            "max_rel_difference_vs_pencil": max(abs(result.values[k] / pencil.values[k] - 1) for k in result.values),
            "seconds_finite_differences": seconds_fd, "iterations_finite_differences": reference.iterations,
            "max_rel_difference_vs_finite_differences": difference}


def bench_matching(n_tests: int) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    for name, n_features in (("2 driving points", 800), ("16 FRFs", 6400)):
        catalogue = rng.standard_normal((113, n_features))
        labels = [f"c{k}" for k in range(113)]
        tests = catalogue[rng.integers(0, 113, n_tests)] + 0.1 * rng.standard_normal((n_tests, n_features))
        matcher = CurveFitMatcher(catalogue, labels)
        t_cf = median_time(lambda: matcher.predict(tests), 3)
        train = np.repeat(catalogue, 10, axis=0) + 0.1 * rng.standard_normal((1130, n_features))
        classifier = NearestRegionClassifier(40).fit(train, np.repeat(labels, 10))
        t_pc = median_time(lambda: classifier.predict(tests), 3)
        out[name] = {"curve_fit_sets_per_s": n_tests / t_cf, "classifier_sets_per_s": n_tests / t_pc}
    return out


def bench_study_parts(repeats: int) -> dict:
    """The truss study's unit costs: a rig configuration's set-up, one test set, one training variant."""
    from frfdd.detect import pair_indices
    from frfdd.structures.fte_rig import VirtualRig
    from frfdd.structures.fte_catalogue import case_of
    from frfdd.structures.fte_variants import truss_engine
    from frfdd.variants import variant_features

    rig = VirtualRig()
    states = fte.damage_states()
    chosen = [states[k] for k in (0, 5, 40, 90)]

    def set_ups():
        for state in chosen:
            rig.forget(state)
            rig._reduced(state)

    t_setup = median_time(set_ups, repeats) / len(chosen)
    state = states[40]
    t_sets = median_time(lambda: rig.measure(state, 20, seed=1), repeats) / 20
    t_data = median_time(lambda: rig.measure_data(state, 20, seed=1), repeats) / 20
    truth = rig.measure(state, 2, seed=3, return_truth=True)
    error = max(float(np.abs(m.meta["fast_truth"] - m.meta["truth"].data).max() / np.abs(m.meta["truth"].data).max())
                for m in truth)
    engine = truss_engine(fte.INITIAL, fd.ModalDamping(0.01), rig.lines)
    pairs = {"16 FRFs": pair_indices(fte.OUTPUTS, fte.INPUTS, None)}
    variant_features(engine, [case_of(states[0])], 2, 1, pairs)
    t_variants = median_time(lambda: variant_features(engine, [case_of(states[7])], 60, 1, pairs), repeats) / 60
    return {"rig_setup_s": t_setup, "rig_set_s": t_sets, "rig_set_data_s": t_data, "rig_max_rel_error": error,
            "training_variant_s": t_variants}


def _frame_engine(folder: Path):
    """The variant engine of the braced frame (``tests/frame_truth.py``: 4 storeys, 2 × 2 bays, 64 braces), given
    to frfdd as a user would, a matrices file with element contributions; its variability as ``bench_frame.py``."""
    import sys

    from frfdd.io import load_matrices
    from frfdd.variants import Scatter, Variability, VariantEngine

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import frame_truth as truth  # independent of frfdd

    lines, outputs, inputs = truth.write_frfdd_matrices(folder / "frame.npz")
    groups = (Scatter("braces", 0.08, per_element=True), *(Scatter(f"columns-storey{s}", 0.02) for s in range(1, 5)),
              Scatter("beams", 0.02))
    variability = Variability(groups, boundary="base", boundary_range=(0.2, 5.0), modulus_std=0.003, damping_std=0.2,
                              noise=0.01, n_avg=20)
    return VariantEngine(load_matrices(folder / "frame.npz"), variability, fd.ModalDamping(0.015), lines, outputs, inputs)


def _direct_variant(engine, draws, row: int) -> tuple:
    """``(K, M)`` dense of variant ``row`` of the undamaged case, assembled element by element with its factors."""
    parts, t = engine.parts, draws["modulus"][row]
    stiffness = {eid: t for eid in parts.rest_elements}
    for k, ids in enumerate(parts.factor_elements):
        stiffness.update({eid: t * draws["factors"][row, k] for eid in ids})
    stiffness.update({eid: draws["boundary"][row] for eid in parts.boundary_elements})
    system = engine.model.assemble(stiffness_factors=stiffness)
    return system.K.toarray(), system.M.toarray(), system.dofs.indices(engine.outputs), system.dofs.indices(engine.inputs)


def _direct_frf(engine, K, M, out_idx, in_idx, damping: np.ndarray) -> np.ndarray:
    """The direct solve of one variant: one dense ``eigh(K, M)`` and its modal accelerances, every mode."""
    import scipy.linalg

    w2, phi = scipy.linalg.eigh(K, M, check_finite=False)
    w2 = np.maximum(w2, 0.0)
    zeta = engine.damping.ratios(w2.size)
    zeta[:min(damping.size, w2.size)] *= damping[:w2.size]
    omega = 2 * np.pi * engine.freqs
    denom = w2[None] - omega[:, None] ** 2 + 2j * zeta * np.sqrt(w2) * omega[:, None]
    return -(omega**2)[:, None, None] * np.einsum("om,im,fm->foi", phi[out_idx], phi[in_idx], 1 / denom, optimize=True)


def bench_variants(n_variants: int = 256, n_direct: int = 12, repeats: int = 5,
                   models: tuple[str, ...] = ("truss", "frame")) -> dict:
    """The variant engine per core against the direct solve and its own floor, on the truss and a braced frame.

    Per model (undamaged case, its basis formed once beforehand): the engine's noise-free and
    measured (H1) variants per second; its floor, the batched eigenproblems of the reduced
    stiffness alone (the one step per variant that cannot be shared); the direct solve, one dense
    ``eigh`` of the assembled variant and its modal FRF (assembly not timed); and the engine's
    accuracy against the direct solve, ``|Δ log10|H||`` over every line and FRF of ``n_direct`` variants.
    """
    from frfdd.structures.fte_variants import truss_engine
    from frfdd.variants import UNDAMAGED_CASE

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in models:
            t0 = time.perf_counter()
            engine = (truss_engine(fte.INITIAL, fd.ModalDamping(0.01), fte.frequency_lines()) if name == "truss"
                      else _frame_engine(Path(tmp)))
            basis = engine.basis(UNDAMAGED_CASE)
            t_setup = time.perf_counter() - t0
            draws = engine.draw(n_variants, np.random.default_rng(1))
            t_free = median_time(lambda: engine.noise_free(UNDAMAGED_CASE, draws), repeats)
            t_measured = median_time(lambda: engine.variants(UNDAMAGED_CASE, n_variants, 1), repeats)
            columns = [draws["modulus"][:, None] * draws["factors"]]
            columns += [draws["modulus"][:, None]] * basis.has_rest + [draws["boundary"][:, None]] * basis.has_boundary
            reduced = basis.stiffness.batch(np.concatenate(columns, axis=1))
            t_floor = median_time(lambda: np.linalg.eigh(reduced), repeats)
            fast = engine.noise_free(UNDAMAGED_CASE, draws)
            errors, t_direct = [], []
            for row in range(min(n_direct, n_variants)):
                K, M, o, i = _direct_variant(engine, draws, row)
                t1 = time.perf_counter()
                exact = _direct_frf(engine, K, M, o, i, draws["damping"][row])
                t_direct.append(time.perf_counter() - t1)
                errors.append(np.abs(np.log10(np.abs(fast[row])) - np.log10(np.abs(exact))).ravel())
            errors = np.concatenate(errors)
            rate = {"engine_noise_free": n_variants / t_free, "engine_measured": n_variants / t_measured,
                    "floor": n_variants / t_floor, "direct": 1.0 / float(np.median(t_direct))}
            out[name] = {"dofs": int(K.shape[0]), "basis": int(basis.omega2.size), "factors": engine.parts.n_factors,
                         "lines": int(engine.freqs.size), "frfs": len(engine.outputs) * len(engine.inputs),
                         "setup_s": t_setup, "variants_per_s": rate,
                         "speedup_vs_direct": rate["engine_measured"] / rate["direct"],
                         "fraction_of_floor": rate["engine_measured"] / rate["floor"],
                         "log10_error_median": float(np.median(errors)),
                         "log10_error_p95": float(np.percentile(errors, 95))}
            print(f"  {name}: {rate['engine_measured']:.0f} variants/s/core measured "
                  f"({rate['engine_noise_free']:.0f} noise-free), floor {rate['floor']:.0f}, direct {rate['direct']:.0f}; "
                  f"|Δlog10|H|| median {out[name]['log10_error_median']:.1e}, p95 {out[name]['log10_error_p95']:.1e}",
                  flush=True)
    return out


def bench_scale(bays: tuple[int, ...], lines: np.ndarray) -> dict:
    out = {}
    for n in bays:
        tracemalloc.start()
        t0 = time.perf_counter()
        states = [s for s in fte.damage_states(n) if s.category == "double"]
        model = FteCatalogue(fte.INITIAL, states, n_bays=n)
        baseline = Baseline(model.baseline(), lines, fte.INPUTS, fte.OUTPUTS, fd.ModalDamping(0.01))
        t_prepare = time.perf_counter() - t0
        t0 = time.perf_counter()
        baseline.run_many(model, model.cases)  # one receptance table for all, as a build's segment
        t_cases = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out[str(n)] = {"dofs": baseline.system.n_dof, "cases": len(model.cases), "prepare_s": t_prepare,
                       "cases_per_s": len(model.cases) / t_cases, "peak_memory_mb": peak / 2**20}
        print(f"  N = {n}: {baseline.system.n_dof} DOFs, {len(model.cases)} cases, {len(model.cases) / t_cases:.1f} "
              f"cases/s, prepare {t_prepare:.1f} s, peak {peak / 2**20:.0f} MB", flush=True)
    return out


def summary_ratios(results: dict) -> list[str]:
    """The one line a reader checks: each section's figure as a ratio to its reference (floor or direct path)."""
    out = []
    if "catalogue" in results:
        out.append(f"catalogue Woodbury / re-solve {results['catalogue']['speedup']:.0f}×")
    for name, v in results.get("variants", {}).items():
        out.append(f"{name} variants engine / direct {v['speedup_vs_direct']:.1f}×, engine / floor "
                   f"{v['fraction_of_floor']:.2f}, p95 |Δlog10|H|| {v['log10_error_p95']:.0e}")
    return out or ["none measured"]


def write_outputs(results: dict, out: Path) -> None:
    (out / "bench.json").write_text(json.dumps(results, indent=2))
    eigh = results.get("eigh_s")

    def times(seconds: float) -> str:
        return f"{seconds / eigh:.1f}" if eigh else "–"

    lines = ["# frfdd benchmarks", "", "One BLAS thread. Yardstick: one dense `eigh(K, M)` of the 192-DOF truss = "
             + (f"{eigh * 1e3:.2f} ms (\"eigh-times\" below)." if eigh else "not measured."), "",
             "## FRF synthesis (truss, 192 DOFs, 400 lines, 8 × 2)", "",
             "| path | seconds (median) | ratio to frfdd modal | eigh-times |", "|---|---|---|---|"]
    frf = results["frf"]["seconds"]
    base = frf["frfdd modal (modes given)"]
    for name, value in frf.items():
        if value is not None:
            lines.append(f"| {name} | {value:.4f} | {value / base:.1f} | {times(value)} |")
    lines += ["", "Accuracy against frfdd's direct solve (max relative difference): " + ", ".join(
        f"{k} {v:.1e}" for k, v in results["frf"].get("max_rel_difference_vs_frfdd_direct", {}).items()), ""]
    cat = results["catalogue"]
    lines += ["## Catalogue (113 truss cases)", "", "| path | cases/s | ratio |", "|---|---|---|",
              f"| re-solve | {cat['resolve_cases_per_s']:.2f} | 1 |",
              f"| Woodbury | {cat['woodbury_cases_per_s']:.1f} | {cat['speedup']:.0f} |", ""]
    if "removal_cases" in cat:
        lines += [f"Single-member removals ({cat['removal_cases']} cases, their receptance table included): "
                  f"{cat['removal_cases_per_s']:.0f} cases/s ({times(cat['removal_seconds'] / cat['removal_cases'])} "
                  f"eigh-times per case); baseline preparation {cat['prepare_s']:.3f} s "
                  f"({times(cat['prepare_s'])} eigh-times).", ""]
    for n_jobs, b in cat["builds"].items():
        lines.append(f"- full build on {n_jobs} worker(s): {b['seconds']:.2f} s ({times(b['seconds'])} eigh-times), "
                     f"{b['cases_per_s']:.1f} cases/s, {b['file_mb']:.1f} MB")
    up = results["update"]
    lines += ["", "## Updating", "", f"Truss antiresonant update: {up['seconds']:.2f} s ({times(up['seconds'])} "
              f"eigh-times), {up['iterations']} iterations, {up['paired']}/{up['targets']} targets paired "
              "(paper: 5 iterations, 19.5 min on a 166-MHz PC)."]
    if "seconds_pencil" in up:
        lines.append(f"With the antiresonances from the reduced pencils (the reference path): {up['seconds_pencil']:.2f} s "
                     f"({times(up['seconds_pencil'])} eigh-times), {up['iterations_pencil']} iterations, values within "
                     f"{up['max_rel_difference_vs_pencil']:.1e}.")
    if "seconds_finite_differences" in up:
        lines.append(f"With central differences of the whole model instead of exact derivatives: "
                     f"{up['seconds_finite_differences']:.2f} s ({times(up['seconds_finite_differences'])} eigh-times), "
                     f"{up['iterations_finite_differences']} iterations, values within "
                     f"{up['max_rel_difference_vs_finite_differences']:.1e}.")
    lines += ["",
              "## Matching (test sets per second, 113 cases)", "", "| FRFs | curve fit | classifier |", "|---|---|---|"]
    for name, m in results["matching"].items():
        lines.append(f"| {name} | {m['curve_fit_sets_per_s']:.0f} | {m['classifier_sets_per_s']:.0f} |")
    if "study" in results:
        st = results["study"]
        lines += ["", "## The truss study's unit costs", "", "| item | ms | eigh-times |", "|---|---|---|",
                  f"| rig: a configuration's set-up (its modes, the higher modes per line) | {st['rig_setup_s'] * 1e3:.2f} "
                  f"| {times(st['rig_setup_s'])} |",
                  f"| rig: one test set (`measure`, with coherence) | {st['rig_set_s'] * 1e3:.3f} | {times(st['rig_set_s'])} |",
                  f"| rig: one test set (`measure_data`, the study's path) | {st['rig_set_data_s'] * 1e3:.3f} "
                  f"| {times(st['rig_set_data_s'])} |",
                  f"| training: one physics variant (reduced basis) | {st['training_variant_s'] * 1e3:.3f} "
                  f"| {times(st['training_variant_s'])} |", "",
                  f"Rig accuracy: noise-free FRFs within {st['rig_max_rel_error']:.1e} of the exact solve (of the largest).",
                  "The default study measures 678 configurations (113 × 6 draws), 13,560 sets and 3,790 + 1,200 "
                  "variants: " + (f"{(678 * st['rig_setup_s'] + 13560 * st['rig_set_data_s'] + 4990 * st['training_variant_s']) / eigh:,.0f}"
                                  if eigh else "–") + " eigh-times of CPU in these alone."]
    if "variants" in results:
        lines += ["", "## Variant engine (undamaged case, per core)", "",
                  ("The engine's variants beside its floor (the batched eigenproblems of the reduced stiffness "
                   "alone) and the direct solve (one dense `eigh` of the assembled variant and its modal FRF); "
                   "accuracy `|Δ log10|H||` of its noise-free FRFs against the direct solve, every line and FRF."), "",
                  ("| model | DOFs | basis | factors | variants/s measured | noise-free | floor | direct | "
                   "engine / floor | engine / direct | median | 95th pct |"), "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, v in results["variants"].items():
            r = v["variants_per_s"]
            lines.append(f"| {name} | {v['dofs']} | {v['basis']} | {v['factors']} | {r['engine_measured']:.0f} | "
                         f"{r['engine_noise_free']:.0f} | {r['floor']:.0f} | {r['direct']:.0f} | "
                         f"{v['fraction_of_floor']:.2f} | {v['speedup_vs_direct']:.1f} | "
                         f"{v['log10_error_median']:.1e} | {v['log10_error_p95']:.1e} |")
    lines += ["", "## Scale (N-bay truss, all double-damage cases within bays)", "",
              "| N | DOFs | cases | cases/s | prepare s | peak MB |", "|---|---|---|---|---|---|"]
    for n, s in results["scale"].items():
        lines.append(f"| {n} | {s['dofs']} | {s['cases']} | {s['cases_per_s']:.1f} | {s['prepare_s']:.1f} | "
                     f"{s['peak_memory_mb']:.0f} |")
    lines += ["", "**Summary (ratios):** " + "; ".join(summary_ratios(results))]
    (out / "bench.md").write_text("\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = [int(n) for n in results["scale"]]
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ax.loglog(ns, [1 / results["scale"][str(n)]["cases_per_s"] for n in ns], "o-", label="seconds per case")
    ax.loglog(ns, [results["scale"][str(n)]["prepare_s"] for n in ns], "s--", label="baseline preparation, s")
    ax.set_xlabel("bays N")
    ax.set_ylabel("seconds")
    ax.set_title("Catalogue cost against truss size")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(out / "bench_scale.png", dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description="frfdd benchmarks")
    parser.add_argument("--out", default="bench-results")
    parser.add_argument("--quick", action="store_true", help="smaller scale section (N = 8, 16) and fewer repeats")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    repeats = 3 if args.quick else 7
    with threadpool_limits(limits=1):
        results = run(args, repeats)
    results["total_seconds"] = time.perf_counter() - started
    write_outputs(results, out)
    print((out / "bench.md").read_text())
    print(f"total {results['total_seconds']:.0f} s")


def run(args: argparse.Namespace, repeats: int) -> dict:
    """Every section, between two measurements of the yardstick."""
    results = {}
    print("[0/7] yardstick: dense eigh of the truss", flush=True)
    first = yardstick()
    print("[1/7] FRF synthesis", flush=True)
    results["frf"] = bench_frf(repeats)
    print("[2/7] catalogue", flush=True)
    results["catalogue"] = bench_catalogue(6 if args.quick else 12, (1, 2))
    print("[3/7] updating", flush=True)
    results["update"] = bench_update()
    print("[4/7] matching", flush=True)
    results["matching"] = bench_matching(2000)
    print("[5/7] the truss study's unit costs: rig set-up and sets, training variants", flush=True)
    results["study"] = bench_study_parts(repeats)
    print("[6/7] the variant engine: truss and braced frame, beside the direct solve", flush=True)
    results["variants"] = bench_variants(64 if args.quick else 256, 6 if args.quick else 12, repeats)
    print("[7/7] scale", flush=True)
    bays = (8, 16) if args.quick else (8, 32, 128)
    results["scale"] = bench_scale(bays, fte.frequency_lines(400))
    last = yardstick()
    results["eigh_s"] = 0.5 * (first + last)
    results["eigh_s_before_after"] = [first, last]
    return results


if __name__ == "__main__":
    main()
