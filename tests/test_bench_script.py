"""The benchmark script's sections run (on tiny sizes); the numbers themselves live in scripts/, not in tests."""

import importlib.util
from pathlib import Path

import numpy as np

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench.py"


def load():
    spec = importlib.util.spec_from_file_location("frfdd_bench", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_sections_run_and_write_their_tables(tmp_path):
    bench = load()
    results = {
        "frf": {"seconds": {"frfdd modal (modes given)": 1.0, "frfdd direct": 50.0}, "max_rel_difference_vs_frfdd_direct": {}},
        "catalogue": {"woodbury_cases_per_s": 80.0, "resolve_cases_per_s": 2.0, "speedup": 40.0,
                      "builds": {"1": {"seconds": 2.0, "cases_per_s": 56.5, "file_mb": 12.3}}},
        "update": {"seconds": 8.0, "iterations": 9, "paired": 33, "targets": 39},
        "matching": bench.bench_matching(50),
        "scale": bench.bench_scale((8,), np.linspace(2, 56, 40)),
        "variants": bench.bench_variants(n_variants=8, n_direct=1, repeats=1),
    }
    assert results["scale"]["8"]["dofs"] == 192 and results["scale"]["8"]["cases"] == 48
    bench.write_outputs(results, tmp_path)
    text = (tmp_path / "bench.md").read_text()
    assert "| Woodbury | 80.0 | 40 |" in text and "| 8 | 192 | 48 |" in text
    for name in ("truss", "frame"):  # the engine beside the direct solve, accurate to its tested level
        v = results["variants"][name]
        assert f"| {name} | {v['dofs']} | {v['basis']} |" in text and v["log10_error_p95"] < 0.05
        assert f"{name} variants engine / direct" in text.splitlines()[-1]
    assert (tmp_path / "bench_scale.png").is_file() and (tmp_path / "bench.json").is_file()


def test_scale_benchmark_cases_cover_every_within_bay_pair_and_level():
    spec = importlib.util.spec_from_file_location("frfdd_bench_large", SCRIPT.with_name("bench_large.py"))
    large = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(large)
    cases = large.scale_cases(3, np.array([0.2, 0.5]))
    assert len(cases) == 1 + 3 * 6 * 4 and len({c.label for c in cases}) == len(cases)
    assert {ch.mass for c in cases[1:] for ch in c.changes} == {1.0}
    assert {ch.stiffness for c in cases[1:] for ch in c.changes} == {0.2, 0.5}
