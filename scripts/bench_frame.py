"""A detector for a structure that is not the truss, from the TOML spec and the CLI alone: the braced frame.

Usage::

    python scripts/bench_frame.py [--realisations 3] [--sets 2] [--healthy 40] [--n-jobs 2] [--out DIR]
                                  [--locator detector|monitor] [--only R]

The truth comes from code independent of frfdd (``tests/frame_truth.py``: its own FE model of a
4-storey, 2 × 2-bay steel frame with 64 X-braces, its own modal FRFs and its own H1 simulation).
The analyst's side is what a user does:

1. the analyst's model (nominal braces, nominal base) as a matrices file with element
   contributions, written by the independent code as another FE code would export it;
2. a TOML spec: ``[scenarios] each = ["braces"]`` at removal and 50 % stiffness, a flat 1.5 %
   damping, and a ``[variability]`` (braces ± 8 % each, columns by storey and beams ± 2 %,
   base 0.2–5 ×, modulus, damping, noise);
3. ``frfdd catalogue train-detector frame.toml -o frame_detector.npz``;
4. per as-built realisation (7 % brace scatter, 2 % column and beam scatter, a base drawn in
   2e8–5e9 N/m, modal damping 1–2 %, 1 % noise, temperature 0.2 %): a baseline set, healthy sets,
   every brace removed and at 50 % (``--sets`` sets each), and damage of other kinds (a column
   at 40 %, two braces of different storeys removed, both braces of a panel at 70 %), each set
   written as UFF; ``frfdd detect --detector --baseline --batch --csv``.

Scored from the CSV: a damaged set is *located* when its decided case's member, or a member of
its group of indistinguishable cases, is the damaged brace; healthy sets called changed are
false alarms; other-kind damage should be "changed, not in the catalogue".

With ``--locator monitor`` the same sets go through the monitoring route instead: per
realisation, ``frfdd monitor fit frame.toml --baseline … --period …`` (two baseline sets and five
healthy re-tests of the as-built structure, other seeds than the scored sets), then ``frfdd detect
--monitor --batch --csv``.  A damaged set is located when the state is "damaged" and the brace is
the member or in its group; other-kind damage should be "changed, not one member".
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import frame_truth as truth  # noqa: E402  (independent of frfdd)

from frfdd.cli import main  # noqa: E402

SPEC = """[catalogue]
structure = "matrices"
model = "frame.npz"
inputs = {inputs}
outputs = {outputs}

[scenarios]
each = ["braces"]
stiffness = [0.0, 0.5]
mass = [0.0, 1.0]

[damping]
zeta = 0.015

[lines]
n = {n}
fmin = {fmin}
fmax = {fmax}

[variability]
boundary = "base"
boundary_range = [0.2, 5.0]
modulus_std = 0.003
damping_std = 0.2
noise = 0.01
n_avg = 20
false_alarm = 0.01

[[variability.groups]]
target = "braces"
std = 0.08
per_element = true
{storeys}
[[variability.groups]]
target = "beams"
std = 0.02
"""

STOREY = """
[[variability.groups]]
target = "columns-storey{s}"
std = 0.02
"""


def member_of(label: str) -> str:
    """The member of a case label ``S1F0B0a@0.5`` (``undamaged`` for the healthy class)."""
    return label.split("@")[0]


def write_spec(folder: Path) -> None:
    freqs, outputs, inputs = truth.write_frfdd_matrices(folder / "frame.npz")
    storeys = "".join(STOREY.format(s=s) for s in (1, 2, 3, 4))
    (folder / "frame.toml").write_text(SPEC.format(inputs=json.dumps(inputs), outputs=json.dumps(outputs),
                                                   n=freqs.size, fmin=freqs[0], fmax=freqs[-1], storeys=storeys))


def write_sets(folder: Path, realisation: int, n_sets: int, n_healthy: int) -> dict[str, tuple[str, str]]:
    """Every set of one realisation as UFF; set name → (kind, truth)."""
    built = truth.as_built(realisation)
    truths: dict[str, tuple[str, str]] = {}
    seed = 1000 * realisation

    def put(name: str, kind: str, label: str, H: np.ndarray) -> None:
        truth.write_set_uff(folder / "sets" / name, freqs, outputs, inputs, H)
        truths[name] = (kind, label)

    freqs, outputs, inputs, H = truth.measure(built, None, 1, seed)
    truth.write_set_uff(folder / "baseline", freqs, outputs, inputs, H[0])
    _, _, _, H = truth.measure(built, None, n_healthy, seed + 1)
    for k in range(n_healthy):
        put(f"healthy-{k:03d}", "healthy", "undamaged", H[k])
    for j, brace in enumerate(truth.brace_names()):
        for level, (stiffness, mass) in (("0", (0.0, 0.0)), ("0.5", (0.5, 1.0))):
            _, _, _, H = truth.measure(built, {brace: (stiffness, mass)}, n_sets, seed + 10 + 2 * j + (level == "0.5"))
            for k in range(n_sets):
                put(f"{brace}@{level}-{k}", "single", f"{brace}@{level}", H[k])
    for j, (name, damage) in enumerate(truth.outside_patterns().items()):
        _, _, _, H = truth.measure(built, damage, 10, seed + 500 + j)
        for k in range(10):
            put(f"other{j}-{k}", "other", name, H[k])
    return truths


def score(rows: list[dict], truths: dict[str, tuple[str, str]]) -> dict:
    """Located %, exact-case %, false alarms %, "not in the catalogue" % for other damage."""
    by_kind: dict[str, list] = {"healthy": [], "single": [], "other": []}
    for row in rows:
        kind, label = truths[row["set"]]
        by_kind[kind].append((row, label))
    single = by_kind["single"]
    located = [member_of(label) in {member_of(c) for c in row["group"].split(" or ")} and row["state"] == "damaged"
               for row, label in single]
    exact = [row["case"] == label for row, label in single]
    removal = [ok for ok, (row, label) in zip(located, single) if label.endswith("@0")]
    half = [ok for ok, (row, label) in zip(located, single) if label.endswith("@0.5")]
    severity = [abs(float(row["severity"]) - (1.0 if label.endswith("@0") else 0.5)) <= 0.1
                for row, label in single if row["severity"] not in ("", "nan")]
    false_alarms = [row["state"] != "unchanged" for row, _ in by_kind["healthy"]]
    novel = [row["state"] == "changed, not in the catalogue" for row, _ in by_kind["other"]]
    pct = lambda x: 100.0 * float(np.mean(x)) if x else float("nan")  # noqa: E731
    return {"located %": pct(located), "removal located %": pct(removal), "50 % located %": pct(half),
            "exact case %": pct(exact), "severity within ±10 points %": pct(severity),
            "false alarms %": pct(false_alarms), "other damage not in the catalogue %": pct(novel),
            "sets": {k: len(v) for k, v in by_kind.items()}}


def write_monitor_sets(folder: Path, realisation: int) -> None:
    """A second baseline set and a baseline period of five healthy re-tests (seeds unlike the scored sets')."""
    built, seed = truth.as_built(realisation), 1000 * realisation
    freqs, outputs, inputs, H = truth.measure(built, None, 1, seed + 3)
    truth.write_set_uff(folder / "baseline-b", freqs, outputs, inputs, H[0])
    _, _, _, H = truth.measure(built, None, 5, seed + 4)
    for k in range(5):
        truth.write_set_uff(folder / "period" / f"retest-{k}", freqs, outputs, inputs, H[k])


def score_monitor(rows: list[dict], truths: dict[str, tuple[str, str]]) -> dict:
    """Located %, best member %, severity ±10 points %, false alarms %, other damage "not one member" %."""
    by_kind: dict[str, list] = {"healthy": [], "single": [], "other": []}
    for row in rows:
        kind, label = truths[row["set"]]
        by_kind[kind].append((row, label))
    single = by_kind["single"]
    located = [row["state"] == "damaged" and member_of(label) in row["group"].split(" or ") for row, label in single]
    best = [row["member"] == member_of(label) for row, label in single]
    removal = [ok for ok, (row, label) in zip(located, single) if label.endswith("@0")]
    half = [ok for ok, (row, label) in zip(located, single) if label.endswith("@0.5")]
    severity = [row["state"] != "no change" and abs(float(row["severity"]) - (1.0 if label.endswith("@0") else 0.5))
                <= 0.1 for row, label in single]
    false_alarms = [row["state"] != "no change" for row, _ in by_kind["healthy"]]
    other = {state: [row["state"] == state for row, _ in by_kind["other"]]
             for state in ("changed, not one member", "damaged", "no change")}
    pct = lambda x: 100.0 * float(np.mean(x)) if x else float("nan")  # noqa: E731
    return {"located %": pct(located), "removal located %": pct(removal), "50 % located %": pct(half),
            "best member %": pct(best), "severity within ±10 points %": pct(severity),
            "false alarms %": pct(false_alarms), **{f"other damage {k} %": pct(v) for k, v in other.items()},
            "sets": {k: len(v) for k, v in by_kind.items()}}


def run_monitor(out: Path, realisations: list[int], n_sets: int, n_healthy: int, n_jobs: int) -> dict:
    """The monitoring route through the CLI, per realisation (see the module notes)."""
    out.mkdir(parents=True, exist_ok=True)
    write_spec(out)
    results: dict = {"realisations": {}}
    for r in realisations:
        folder = out / f"realisation{r}"
        truths = write_sets(folder, r, n_sets, n_healthy)
        write_monitor_sets(folder, r)
        t0 = time.perf_counter()
        assert main(["monitor", "fit", str(out / "frame.toml"), "--baseline", str(folder / "baseline"),
                     "--baseline", str(folder / "baseline-b"), "--period", str(folder / "period"),
                     "-o", str(folder / "monitor.npz"), "--n-jobs", str(n_jobs), "--seed", str(r)]) == 0
        fitted = time.perf_counter() - t0
        t0 = time.perf_counter()
        assert main(["detect", "--monitor", str(folder / "monitor.npz"), "--batch", str(folder / "sets"),
                     "--csv", str(folder / "located.csv")]) == 0
        elapsed = time.perf_counter() - t0
        rows = list(csv.DictReader(open(folder / "located.csv")))
        results["realisations"][r] = {**score_monitor(rows, truths), "fit_s": fitted,
                                      "per_set_s": elapsed / len(rows), "base k_t": truth.as_built(r).k_t}
        print(json.dumps({r: results["realisations"][r]}, default=float), flush=True)
    return results


def run(out: Path, realisations: int, n_sets: int, n_healthy: int, n_jobs: int) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    write_spec(out)
    t0 = time.perf_counter()
    code = main(["catalogue", "train-detector", str(out / "frame.toml"), "-o", str(out / "frame_detector.npz"),
                 "--n-jobs", str(n_jobs)])
    assert code == 0, code
    results = {"train_s": time.perf_counter() - t0, "realisations": {}}
    for r in range(realisations):
        folder = out / f"realisation{r}"
        truths = write_sets(folder, r, n_sets, n_healthy)
        t0 = time.perf_counter()
        assert main(["detect", "--detector", str(out / "frame_detector.npz"), "--baseline", str(folder / "baseline"),
                     "--batch", str(folder / "sets"), "--csv", str(folder / "verdicts.csv"), "--top", "1"]) == 0
        elapsed = time.perf_counter() - t0
        rows = list(csv.DictReader(open(folder / "verdicts.csv")))
        results["realisations"][r] = {**score(rows, truths), "detect_s": elapsed, "base k_t": truth.as_built(r).k_t}
    keys = [k for k in results["realisations"][0] if k.endswith("%")]
    results["min over realisations"] = {k: min(v[k] for v in results["realisations"].values()) for k in keys}
    results["max false alarms %"] = max(v["false alarms %"] for v in results["realisations"].values())
    return results


def main_cli() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realisations", type=int, default=3)
    parser.add_argument("--sets", type=int, default=2, help="sets per brace and level")
    parser.add_argument("--healthy", type=int, default=40, help="healthy sets per realisation")
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--out", default="frfdd-output/bench_frame")
    parser.add_argument("--locator", choices=("detector", "monitor"), default="detector",
                        help="the trained detector (default) or the monitoring route")
    parser.add_argument("--only", type=int, default=None, metavar="R", help="monitor: realisation R only")
    args = parser.parse_args()
    if args.locator == "monitor":
        chosen = [args.only] if args.only is not None else list(range(args.realisations))
        results = run_monitor(Path(args.out), chosen, args.sets, args.healthy, args.n_jobs)
        name = "bench_frame_monitor.json" if args.only is None else f"bench_frame_monitor_{args.only}.json"
    else:
        results = run(Path(args.out), args.realisations, args.sets, args.healthy, args.n_jobs)
        name = "bench_frame.json"
    print(json.dumps(results, indent=2, default=float))
    (Path(args.out) / name).write_text(json.dumps(results, indent=2, default=float))


if __name__ == "__main__":
    main_cli()
