"""The bridge study's family-wise secondary-loss test: its false-flag rate and its power.

Usage::

    python scripts/bench_z24_secondary.py [--null N] [--power M] [--draws K] [--n-jobs J] [-o OUT.json]

Two paths, both with the study's defaults (the crack over the pier at 44 m; the test at
``secondary_level`` with ``secondary_model_error`` allowed for,
:func:`frfdd.studies.z24_seeds.secondary_test`):

* **linearised** (``--draws K``, default 200000): the identification run once on noise-free
  data (shape weight fixed at the stated accuracies' maximum-likelihood value), without and
  with a secondary loss (15 % bending at 15 m, ``secondary_bending_loss``).  To first order the
  estimate of noisy data is that fit plus ``δp ~ N(0, C)``, ``C`` the joint posterior (the
  Gauss–Newton sandwich with the data's own weights), so the test's z-scores are
  ``z = z₀ + N(0, R)``, ``z₀`` the noise-free fit's (its bias, in posterior σ).  The rates
  follow from ``K`` draws of that, exactly to first order; a false flag beyond the level can
  only come from ``z₀`` (the mesh's and the reference stage's bias) away from the crack.
* **full** (``--null N``, ``--power M``; default 0): the whole identification on ``N`` (``M``)
  noise realisations without (with) the secondary loss, seeds 1001, 1003, … (not used by the
  project's other runs), each scored by the test with its own posterior.  About 10 s of one
  core per realisation; ``--n-jobs`` spreads them over worker processes (same results).

Prints one line per part and writes the numbers as JSON (``-o``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace

import numpy as np

from frfdd.parallel import map_tasks
from frfdd.studies.z24_seeds import realisation_run, realisation_seeds, secondary_test
from frfdd.studies.z24_settings import Z24StudySettings
from frfdd.studies.z24_simulated import run_simulated_study
from frfdd.updating.familywise import max_z_statistic, max_z_threshold

SECONDARY = {"secondary_bending_loss": 0.15, "secondary_centre": 15.0}
FIRST_SEED = 1001


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson's 95 % interval of a rate ``k / n``."""
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def linearised(settings: Z24StudySettings, draws: int, seed: int = 2) -> dict:
    """The test's flag rate to first order about the noise-free fit of ``settings``' truth."""
    clean = replace(settings, freq_noise=0.0, shape_noise=0.0, weight_rule="fixed")
    study = run_simulated_study(clean)
    test = secondary_test(study.stage2, study.uncertainty2, clean)
    stage, cov = study.stage2, study.uncertainty2.covariance
    names = {f"{prop} at {stage.fields[prop].nodes[node]:g} m": column for prop in ("E", "G")
             for column, node in zip(stage.columns(prop), stage.fields[prop].free_nodes)}
    columns = [names[name] for name in test["tested"]]
    std = np.sqrt(np.diag(cov)[columns])
    z0 = stage.result.p[columns] / std
    R = cov[np.ix_(columns, columns)] / np.outer(std, std)
    z = z0 + np.random.default_rng(seed).multivariate_normal(np.zeros(len(columns)), R, size=draws)
    flags = max_z_statistic(z, "greater") > test["threshold"]
    two_sided = max_z_threshold(R, settings.secondary_level) * np.sqrt(1 + settings.secondary_model_error**2)
    noise_only = max_z_threshold(R, settings.secondary_level, alternative="greater")
    return {"tested": test["tested"], "bias_z": z0.round(3).tolist(), "threshold": test["threshold"],
            "model_error": test["model_error"],
            "rate": float(flags.mean()), "draws": draws,
            "two_sided_threshold": two_sided,
            "two_sided_rate": float((max_z_statistic(z, "two-sided") > two_sided).mean()),
            "noise_only_threshold": noise_only,
            "noise_only_rate": float((max_z_statistic(z, "greater") > noise_only).mean()),
            "pointwise_2sigma_rate": float((z > 2.0).any(axis=1).mean())}


def full(settings: Z24StudySettings, n: int, n_jobs: int) -> dict:
    """The test over ``n`` whole identifications of noisy data."""
    if n == 0:
        return {"runs": 0}
    started = time.perf_counter()
    nodes = np.linspace(0.0, 58.0, settings.n_damage_elements + 1)
    tasks = [(replace(settings, seed=seed), nodes) for seed in realisation_seeds(FIRST_SEED, n)]
    runs = []
    for run in map_tasks(realisation_run, tasks, n_jobs):
        runs.append(run)
        print(f"  seed {run.seed}: max z {run.secondary['max_z']:.2f} against {run.secondary['threshold']:.2f}"
              f"{', flagged ' + ', '.join(run.secondary['flagged']) if run.secondary['rejected'] else ''}", flush=True)
    flagged = [run.secondary["rejected"] for run in runs]
    low, high = wilson(sum(flagged), n)
    return {"runs": n, "flagged": int(sum(flagged)), "rate": sum(flagged) / n, "wilson95": [low, high],
            "max_z": [round(run.secondary["max_z"], 3) for run in runs],
            "threshold": [round(run.secondary["threshold"], 3) for run in runs],
            "flagged_functions": [run.secondary["flagged"] for run in runs],
            "pointwise_2sigma": int(sum(run.secondary["max_z"] > 2.0 for run in runs)),
            "wall_time_s": time.perf_counter() - started}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--null", type=int, default=0, help="full identifications without a secondary loss")
    parser.add_argument("--power", type=int, default=0, help="full identifications with the secondary loss")
    parser.add_argument("--draws", type=int, default=200_000, help="draws of the linearised path (0: skip it)")
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("-o", "--output", default=None, help="JSON file of the numbers")
    args = parser.parse_args(argv)
    base = Z24StudySettings()
    damaged = replace(base, **SECONDARY)
    out: dict = {"level": base.secondary_level, "secondary": SECONDARY}
    if args.draws:
        for key, settings in (("linearised_null", base), ("linearised_power", damaged)):
            out[key] = result = linearised(settings, args.draws)
            print(f"{key}: flags {100 * result['rate']:.2f} % of {args.draws} draws (threshold "
                  f"{result['threshold']:.2f}; noise-free z {result['bias_z']} at {result['tested']}; without the "
                  f"model error {100 * result['noise_only_rate']:.2f} %, two-sided "
                  f"{100 * result['two_sided_rate']:.2f} %, "
                  f"pointwise 2σ {100 * result['pointwise_2sigma_rate']:.1f} %)", flush=True)
    for key, settings, n in (("full_null", base, args.null), ("full_power", damaged, args.power)):
        out[key] = result = full(settings, n, args.n_jobs)
        if n:
            print(f"{key}: flags {result['flagged']} of {n} ({100 * result['rate']:.1f} %, Wilson 95 % "
                  f"{100 * result['wilson95'][0]:.1f}–{100 * result['wilson95'][1]:.1f} %) in "
                  f"{result['wall_time_s']:.0f} s", flush=True)
    if args.output:
        with open(args.output, "w") as handle:
            json.dump(out, handle, indent=2)
    return out


if __name__ == "__main__":
    main()
