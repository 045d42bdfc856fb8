"""The truss study, ``frfdd study fte``: sections 1–3 of ``shared/specs/fte-study.md``.

Stages: the analyst's (initial) model against the spec check, the
as-built structure with its model-form error (flexible base, diagonal scatter), their
modes paired by MAC, accelerances and antiresonances of the input-1 column, and then
the updating study (:mod:`frfdd.studies.fte_update`: virtual test, identification,
antiresonant and frequency-only updates, Tables 1–2), and the detection study
(:mod:`frfdd.studies.fte_detect`: catalogue of the updated model, test sets, detectors,
Table 3).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from frfdd.dynamics import ModalDamping, antiresonances, frf, modes, pair_modes
from frfdd.studies.fte_detect import DetectionSettings, fit_longeron_modulus, run_detection_study
from frfdd.studies.fte_update import UpdateStudySettings, frf_cost, run_update_study
from frfdd.studies.tables import markdown_table, write_table
from frfdd.structures import fte
from frfdd.settings_checks import (
    SettingCheck,
    check_settings,
    instance_of,
)
from frfdd.structures.fte_rig import AS_BUILT_DAMPING, RigSettings, member_scatter

__all__ = ["FteStudySettings", "run_fte_study"]

SPEC_FREQUENCIES_HZ = (8.031, 8.132, 11.356, 25.757, 25.790, 33.640)

#: The rules of :class:`FteStudySettings`: its sections validate their own values.
_FTE_CHECKS: dict[str, SettingCheck] = {
    "update": instance_of(UpdateStudySettings),
    "detection": instance_of(DetectionSettings),
}


@dataclass(frozen=True)
class FteStudySettings:
    """Settings of the truss study (defaults from ``shared/specs/fte-study.md``).

    Attributes
    ----------
    update
        The updating study, which holds the virtual rig's settings.
    detection
        The detection study (catalogue of the AR-updated model, test sets, detectors).

    Raises
    ------
    ModelError
        At construction, if a section is not of its settings class (each section refuses its
        own bad values when it is built).
    """

    update: UpdateStudySettings = field(default_factory=UpdateStudySettings)
    detection: DetectionSettings = field(default_factory=DetectionSettings)

    def __post_init__(self) -> None:
        check_settings(self, "", _FTE_CHECKS)

    @classmethod
    def quick(cls) -> "FteStudySettings":
        """A reduced run for CI: 2 realisations, 3 test sets per configuration in each draw, 8 training
        samples per damaged configuration and 100 of the undamaged one."""
        return cls(detection=DetectionSettings(sets_per_configuration=3, realisations=2, training_per_case=8,
                                               training_healthy=100))

    @property
    def rig(self) -> RigSettings:
        return self.update.rig

    def with_values(self, **values) -> "FteStudySettings":
        """A copy with some sections replaced (validated like a new instance)."""
        return replace(self, **values)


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
    rig = settings.rig
    lines = fte.frequency_lines(rig.n_lines, rig.fmin, rig.fmax)

    say("[1/6] analyst's model: spec check")
    initial = fte.build(fte.INITIAL).assemble()
    initial_modes = modes(initial)
    spec_rows = [{"mode": i + 1, "spec_hz": s, "model_hz": float(f), "diff_pct": 100 * (f / s - 1)}
                 for i, (s, f) in enumerate(zip(SPEC_FREQUENCIES_HZ, initial_modes.freqs))]
    write_table(spec_rows, out / "spec_check", "Initial model vs fte-truss.md spec check")

    say("[2/6] as-built structure (flexible base, diagonal scatter): modes paired by MAC")
    scatter = member_scatter(rig.scatter_seed, rig.scatter_std)
    as_built = fte.build(rig.as_built, base=rig.base, diagonal_modulus_factors=scatter).assemble()
    built_modes = modes(as_built)
    common = [d for d in initial.dofs if d in as_built.dofs]
    a, b = (m.select((m.freqs >= rig.fmin) & (m.freqs <= rig.fmax)) for m in (initial_modes, built_modes))
    pairing = pair_modes(a.at(common), b.at(common), threshold=0.7)
    mode_rows = [{"initial_mode": i + 1, "initial_hz": float(a.freqs[i]), "as_built_mode": j + 1,
                  "as_built_hz": float(b.freqs[j]), "mac": float(v)} for (i, j), v in zip(pairing.pairs, pairing.mac)]
    write_table(mode_rows, out / "modes", "Modes in the band: initial model vs as-built structure (MAC pairing)")

    say("[3/6] accelerances on the test lines and antiresonances of the input-1 column")
    damping_initial = ModalDamping(AS_BUILT_DAMPING, default=rig.damping_beyond)
    H_initial = frf(initial, lines, fte.INPUTS, fte.OUTPUTS, damping=damping_initial, quantity="accelerance",
                    modes=initial_modes)
    H_built = frf(as_built, lines, fte.INPUTS, fte.OUTPUTS, damping=damping_initial, quantity="accelerance",
                  modes=built_modes)
    zero_rows = []
    zeros = {}
    for output in fte.OUTPUTS:
        z_init = antiresonances(initial, output, fte.INPUTS[0], rig.fmin, rig.fmax)
        z_built = antiresonances(as_built, output, fte.INPUTS[0], rig.fmin, rig.fmax)
        zeros[output] = (z_init, z_built)
        zero_rows.append({"output": output, "input": fte.INPUTS[0], "kind": z_init.kind,
                          "n_initial": z_init.freqs.size, "n_as_built": z_built.freqs.size,
                          "initial_hz": " ".join(f"{f:.3f}" for f in z_init.freqs),
                          "as_built_hz": " ".join(f"{f:.3f}" for f in z_built.freqs)})
    write_table(zero_rows, out / "antiresonances", f"Antiresonances in {rig.fmin:g}–{rig.fmax:g} Hz, input {fte.INPUTS[0]}")

    say("[4/6] FRF cost (eq 10) and plots")
    column1 = [fte.INPUTS[0]]
    cost_input1 = frf_cost(H_built.select(inputs=column1), H_initial.select(inputs=column1))
    cost_input2 = frf_cost(H_built.select(inputs=[fte.INPUTS[1]]), H_initial.select(inputs=[fte.INPUTS[1]]))
    from frfdd.plot import plot_frf_overlay

    for output, input in fte.DRIVING_POINTS:
        markers = {"as-built antiresonances": zeros[output][1].freqs} if input == fte.INPUTS[0] else {}
        plot_frf_overlay({"as-built (noise-free)": H_built, "initial model": H_initial}, output, input,
                         out / f"frf_{output.replace(':', '')}_{input.replace(':', '')}.png", markers=markers,
                         title=f"Truss accelerance H({output}, {input})")

    say("[5/6] virtual test, identification, antiresonant and frequency-only updates")
    outcome = run_update_study(out, settings.update, progress=lambda message: say("  " + message))
    update = outcome.summary
    costs = update["costs"]
    say("[6/6] damage detection: catalogue of the AR model, test sets, detectors, Table 3")
    identified_f1 = update["first_identified_hz"]
    calibration = fit_longeron_modulus(identified_f1)
    detection = run_detection_study(out, rig, outcome.ar_params, outcome.ar_damping, outcome.measured,
                                    settings.detection, progress=lambda message: say("  " + message),
                                    calibration_params=calibration)

    elapsed = time.perf_counter() - started
    summary = {
        "stages_run": ["spec check", "as-built modes and MAC", "accelerances", "antiresonances", "FRF cost",
                       "virtual test", "identification", "antiresonant and frequency-only updates", "catalogue",
                       "test sets", "detection"],
        "spec_max_abs_diff_pct": max(abs(r["diff_pct"]) for r in spec_rows),
        "n_modes_in_band": {"initial": a.n_modes, "as_built": b.n_modes, "paired": len(pairing.pairs)},
        "n_antiresonances_input1": {"initial": int(sum(r["n_initial"] for r in zero_rows)),
                                    "as_built": int(sum(r["n_as_built"] for r in zero_rows))},
        "frf_cost_initial_vs_noise_free_as_built": {"input1": cost_input1, "input2": cost_input2},
        "update": update,
        "detection": detection,
        "elapsed_s": elapsed,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    cost_rows = [{"model": name, **{k: v for k, v in row.items()}} for name, row in costs.items()]
    report = [
        "# FTE truss study",
        "",
        "Stages run: " + ", ".join(summary["stages_run"]) + ".",
        "",
        "## Spec check (initial model)",
        markdown_table(spec_rows),
        "## Modes in the band (MAC pairing, threshold 0.7)",
        markdown_table(mode_rows),
        "## Antiresonances, input 81:ux",
        markdown_table([{k: v for k, v in r.items() if k not in ("initial_hz", "as_built_hz")} for r in zero_rows]),
        "## FRF log-magnitude cost, initial model vs noise-free as-built structure",
        f"input 1 column (8 FRFs × {rig.n_lines} lines): {cost_input1:.2f}; input 2 column: {cost_input2:.2f}",
        "",
        "## Updating (Tables 1–2; details in update_report.md)",
        f"AR update: {update['ar']['iterations']} iterations, {update['ar']['wall_time_s']:.1f} s; "
        f"non-AR update: {update['non_ar']['iterations']} iterations, {update['non_ar']['wall_time_s']:.1f} s.",
        f"Bounds: AR update — {update['ar']['bound_note']}; non-AR update — {update['non_ar']['bound_note']}.",
        "",
        markdown_table(cost_rows, digits=2),
        f"## Damage detection (Table 3 over {settings.detection.realisations} realisations of the as-built "
        "structure; details in detection_report.md)",
        "Each cell: mean [95 % interval] min over the realisations, % of test sets (false alarm and missed "
        "damage: max).",
        "",
        markdown_table(detection["table3"], digits=1),
        "Paper: curve fit 92.6 %, pattern classifier 76.1 % of tests. The default draw alone: "
        + ", ".join(f"{name} {acc['overall']:.1f} %" for name, acc in detection["default_draw"]["accuracy"].items())
        + " of tests (table3_default_draw.md).",
        "",
        f"Run time {elapsed:.1f} s.",
    ]
    (out / "report.md").write_text("\n".join(report) + "\n")
    say(f"done in {elapsed:.1f} s; report in {out / 'report.md'}")
    return summary
