"""The bridge study's family-wise secondary-loss test: false-flag rate and power (issue 31).

The numbers of the full nonlinear identification over many noise draws are in
``scripts/bench_z24_secondary.py``'s output (the report); this test runs its linearised path.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))

import bench_z24_secondary as bench

from frfdd.studies.z24_settings import Z24StudySettings


@pytest.mark.slow  # two noise-free bridge identifications (~40 s)
def test_secondary_test_keeps_its_level_and_finds_a_real_secondary_loss():
    """To first order about the noise-free fit (200 000 draws of z = z₀ + N(0, R)): without a
    secondary loss the test flags 4.9 % at its 5 % level with the model error allowed for (its
    default 0.4 posterior σ, between the root mean square of z₀ over the tested functions, 0.30,
    and its largest, 0.52), 7.8 % without it (the noise-free fit's bias of 0.52 posterior σ in
    bending at 7.25 m, which the crack draws out of the reference model's error near the
    abutment) and 20.7 % for the pointwise 2σ rule; with 15 % bending lost at 15 m (z₀ = 3.6 at
    14.5 m) it flags 85 %."""
    base = Z24StudySettings()
    null = bench.linearised(base, 200_000)
    power = bench.linearised(replace(base, **bench.SECONDARY), 200_000)
    assert null["rate"] <= 0.06 < null["noise_only_rate"]
    assert null["pointwise_2sigma_rate"] > 0.15
    assert power["rate"] >= 0.8
    assert max(null["bias_z"]) == pytest.approx(0.52, abs=0.05) and null["tested"][0] == "E at 7.25 m"
    rms = float(np.sqrt(np.mean(np.square(null["bias_z"]))))
    assert rms < base.secondary_model_error < max(null["bias_z"])
