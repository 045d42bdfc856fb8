"""How the Z24-type bridge's calibrated values place its first five modes:
python scripts/z24_calibration.py [--out DIR] [--step 0.05]

For every value of :class:`frfdd.structures.z24.BridgeParameters` that was calibrated (the
girder's inertias and torsion constant, the stiffening over the piers, the skew, the pier
footing and its effective transverse area, the abutment areas) and for the two soil values
the study updates, the logarithmic sensitivity ``d ln f_k / d ln v`` of the first five
frequencies, by central differences of ``±step`` in ``ln v`` with modes tracked by MAC.  A row
of zeros means the value does not reach the mode; the soil rows show how identifiable
``K_v,p`` and ``K_h,a`` are from the five modes.

Writes ``z24_calibration.md`` and ``.csv`` (the check and the sensitivities) into ``--out``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import frfdd as fd
from frfdd.structures import z24
from frfdd.io.tables import markdown_table, write_table

CALIBRATED = ("I_vertical", "I_lateral", "J", "I_polar", "pier_factor", "skew_deg", "pier_lateral_area",
              "abutment_lat_area", "abutment_long_area", "K_vp", "K_ha")
#: Units of the calibrated values (frfdd.structures.z24.BridgeParameters).
UNITS = {"I_vertical": "m^4", "I_lateral": "m^4", "J": "m^4", "I_polar": "m^4 (mass moment / density / length)",
         "pier_factor": "-", "skew_deg": "deg", "pier_lateral_area": "m^2", "abutment_lat_area": "m^2",
         "abutment_long_area": "m^2", "K_vp": "N/m^3", "K_ha": "N/m^3"}


def tracked_freqs(params: z24.BridgeParameters, reference_shapes: np.ndarray) -> np.ndarray:
    """Frequencies (Hz) of the modes that best match the reference shapes (MAC), in their order."""
    system = z24.build(params).assemble()
    modes = fd.modes(system, n=10)
    macs = fd.mac(reference_shapes, modes.shapes)
    return modes.freqs[np.argmax(macs, axis=1)]


def main() -> None:
    """Write the initial check and the sensitivity table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="frfdd-output/z24-calibration", help="output folder (default: %(default)s)")
    parser.add_argument("--step", type=float, default=0.05, help="relative step in ln v (default 0.05)")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    base = z24.BridgeParameters()
    system = z24.build(base).assemble()
    modes = fd.modes(system, n=5)
    check = z24.initial_check(system, modes)
    rows = []
    for name in CALIBRATED:
        value = getattr(base, name)
        up = tracked_freqs(base.with_values(**{name: value * math.exp(args.step)}), modes.shapes)
        down = tracked_freqs(base.with_values(**{name: value * math.exp(-args.step)}), modes.shapes)
        sensitivity = (np.log(up) - np.log(down)) / (2 * args.step)
        rows.append({"value": name, "unit": UNITS[name], "calibrated": float(value),
                     **{f"mode {k + 1} ({r['expected_type']})": float(s) for k, (s, r) in enumerate(zip(sensitivity, check))}})
    write_table(rows, out / "z24_calibration", "d ln f / d ln v of the first five modes (dimensionless)")
    text = ("# Z24-type bridge: initial check and calibration sensitivities\n\n" + markdown_table(check, 3) +
            "\nd ln f_k / d ln v, dimensionless (central differences, modes tracked by MAC):\n\n" + markdown_table(rows, 3))
    (out / "z24_calibration.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
