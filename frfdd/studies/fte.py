"""The truss study, ``frfdd study fte``.

Stages built so far: the analyst's (initial) model against the spec check, the
as-built structure with its model-form error (flexible base, diagonal scatter), their
modes paired by MAC, accelerances on the test's 400 lines, antiresonances of the
input-1 column, and the log-magnitude FRF cost between the two.  The virtual test,
the updates, the catalogue and the detectors are added by later stages; the report
says which ran.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from frfdd.dynamics import FRF, ModalDamping, antiresonances, frf, modes, pair_modes
from frfdd.studies.tables import markdown_table, write_table
from frfdd.structures import fte

__all__ = ["FteStudySettings", "run_fte_study", "member_scatter", "frf_cost", "AS_BUILT_DAMPING"]

#: Modal damping of the as-built structure by mode order (ratios); 1 % beyond.
AS_BUILT_DAMPING = (0.012, 0.010, 0.008, 0.009, 0.011, 0.007, 0.010, 0.008, 0.012, 0.009, 0.010)
SPEC_FREQUENCIES_HZ = (8.031, 8.132, 11.356, 25.757, 25.790, 33.640)


@dataclass(frozen=True)
class FteStudySettings:
    """Settings of the truss study (defaults from ``shared/specs/fte-study.md``).

    Attributes
    ----------
    as_built
        Truth parameters of the as-built structure.
    scatter_seed, scatter_std
        Seed and relative std of the per-diagonal Young's modulus scatter.
    base
        Flexible base of the as-built structure (``None``: clamped, no model-form error there).
    n_lines, fmin, fmax
        Spectral lines, Hz.
    """

    as_built: fte.Parameters = fte.AS_BUILT
    scatter_seed: int = 2002
    scatter_std: float = 0.03
    base: fte.FlexibleBase | None = field(default_factory=fte.FlexibleBase)
    n_lines: int = 400
    fmin: float = 2.0
    fmax: float = 56.0

    def with_values(self, **values) -> "FteStudySettings":
        return replace(self, **values)


def member_scatter(seed: int = 2002, std: float = 0.03) -> dict[str, float]:
    """Diagonal name → Young's modulus factor ``1 + std·z``, z drawn in the order D1F0 … D8F3."""
    z = np.random.default_rng(seed).standard_normal(32)
    return {name: 1.0 + std * zi for name, zi in zip(fte.diagonal_names(), z)}


def frf_cost(measured: FRF, model: FRF) -> float:
    """``Σ_j Σ_i (log10|H_e| − log10|H_m|)²`` over all lines and FRFs of two sets on one grid."""
    measured.check_same_grid(model)
    model = model.select(measured.outputs, measured.inputs)
    return float(np.sum((measured.log_magnitude() - model.log_magnitude()) ** 2))


def run_fte_study(output_dir: str | Path, settings: FteStudySettings | None = None,
                  progress: Callable[[str], None] | None = None) -> dict:
    """Run the stages of the truss study built so far and write tables, plots and a report.

    Parameters
    ----------
    output_dir
        Folder for ``report.md``, ``*.csv``/``*.md`` tables, ``*.png`` plots and ``summary.json``.
    settings
        :class:`FteStudySettings` (defaults from the spec).
    progress
        Called with a short message at each stage.

    Returns
    -------
    dict
        The summary written to ``summary.json``.
    """
    settings = settings or FteStudySettings()
    say = progress or (lambda message: None)
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    lines = fte.frequency_lines(settings.n_lines, settings.fmin, settings.fmax)

    say("[1/4] analyst's model: spec check")
    initial = fte.build(fte.INITIAL).assemble()
    initial_modes = modes(initial)
    spec_rows = [{"mode": i + 1, "spec_hz": s, "model_hz": float(f), "diff_pct": 100 * (f / s - 1)}
                 for i, (s, f) in enumerate(zip(SPEC_FREQUENCIES_HZ, initial_modes.freqs))]
    write_table(spec_rows, out / "spec_check", "Initial model vs fte-truss.md spec check")

    say("[2/4] as-built structure (flexible base, diagonal scatter): modes paired by MAC")
    scatter = member_scatter(settings.scatter_seed, settings.scatter_std)
    as_built = fte.build(settings.as_built, base=settings.base, diagonal_modulus_factors=scatter).assemble()
    built_modes = modes(as_built)
    common = [d for d in initial.dofs if d in as_built.dofs]
    a, b = (m.select((m.freqs >= settings.fmin) & (m.freqs <= settings.fmax)) for m in (initial_modes, built_modes))
    pairing = pair_modes(a.at(common), b.at(common), threshold=0.7)
    mode_rows = [{"initial_mode": i + 1, "initial_hz": float(a.freqs[i]), "as_built_mode": j + 1,
                  "as_built_hz": float(b.freqs[j]), "mac": float(v)} for (i, j), v in zip(pairing.pairs, pairing.mac)]
    write_table(mode_rows, out / "modes", "Modes in the band: initial model vs as-built structure (MAC pairing)")

    say("[3/4] accelerances on the test lines and antiresonances of the input-1 column")
    damping_initial = ModalDamping(AS_BUILT_DAMPING, default=0.01)
    H_initial = frf(initial, lines, fte.INPUTS, fte.OUTPUTS, damping=damping_initial, quantity="accelerance",
                    modes=initial_modes)
    H_built = frf(as_built, lines, fte.INPUTS, fte.OUTPUTS, damping=damping_initial, quantity="accelerance",
                  modes=built_modes)
    zero_rows = []
    zeros = {}
    for output in fte.OUTPUTS:
        z_init = antiresonances(initial, output, fte.INPUTS[0], settings.fmin, settings.fmax)
        z_built = antiresonances(as_built, output, fte.INPUTS[0], settings.fmin, settings.fmax)
        zeros[output] = (z_init, z_built)
        zero_rows.append({"output": output, "input": fte.INPUTS[0], "kind": z_init.kind,
                          "n_initial": z_init.freqs.size, "n_as_built": z_built.freqs.size,
                          "initial_hz": " ".join(f"{f:.3f}" for f in z_init.freqs),
                          "as_built_hz": " ".join(f"{f:.3f}" for f in z_built.freqs)})
    write_table(zero_rows, out / "antiresonances", f"Antiresonances in {settings.fmin:g}–{settings.fmax:g} Hz, input {fte.INPUTS[0]}")

    say("[4/4] FRF cost (eq 10) and plots")
    column1 = [fte.INPUTS[0]]
    cost_input1 = frf_cost(H_built.select(inputs=column1), H_initial.select(inputs=column1))
    cost_input2 = frf_cost(H_built.select(inputs=[fte.INPUTS[1]]), H_initial.select(inputs=[fte.INPUTS[1]]))
    from frfdd.plot import plot_frf_overlay

    for output, input in fte.DRIVING_POINTS:
        markers = {"as-built antiresonances": zeros[output][1].freqs} if input == fte.INPUTS[0] else {}
        plot_frf_overlay({"as-built (noise-free)": H_built, "initial model": H_initial}, output, input,
                         out / f"frf_{output.replace(':', '')}_{input.replace(':', '')}.png", markers=markers,
                         title=f"Truss accelerance H({output}, {input})")

    elapsed = time.perf_counter() - started
    summary = {
        "stages_run": ["spec check", "as-built modes and MAC", "accelerances", "antiresonances", "FRF cost"],
        "stages_pending": ["virtual test (noise, H1)", "antiresonant / frequency updates", "catalogue", "detection"],
        "settings": {**asdict(settings), "as_built": settings.as_built.as_dict(),
                     "base": None if settings.base is None else asdict(settings.base)},
        "spec_max_abs_diff_pct": max(abs(r["diff_pct"]) for r in spec_rows),
        "n_modes_in_band": {"initial": a.n_modes, "as_built": b.n_modes, "paired": len(pairing.pairs)},
        "n_antiresonances_input1": {"initial": int(sum(r["n_initial"] for r in zero_rows)),
                                    "as_built": int(sum(r["n_as_built"] for r in zero_rows))},
        "frf_cost_initial_vs_as_built": {"input1": cost_input1, "input2": cost_input2},
        "elapsed_s": elapsed,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    report = [
        "# FTE truss study",
        "",
        "Stages run: " + ", ".join(summary["stages_run"]) + ".",
        "Stages not built yet: " + ", ".join(summary["stages_pending"]) + ".",
        "",
        "## Spec check (initial model)",
        markdown_table(spec_rows),
        "## Modes in the band (MAC pairing, threshold 0.7)",
        markdown_table(mode_rows),
        "## Antiresonances, input 81:ux",
        markdown_table([{k: v for k, v in r.items() if k not in ("initial_hz", "as_built_hz")} for r in zero_rows]),
        "## FRF log-magnitude cost, initial model vs noise-free as-built structure",
        f"input 1 column (8 FRFs × {settings.n_lines} lines): {cost_input1:.2f}; input 2 column: {cost_input2:.2f}",
        "",
        f"Run time {elapsed:.1f} s.",
    ]
    (out / "report.md").write_text("\n".join(report) + "\n")
    say(f"done in {elapsed:.1f} s; report in {out / 'report.md'}")
    return summary
