"""The truss: catalogue FRFs of the 6-m FTE truss, undamaged and with one diagonal removed or halved."""
import matplotlib.pyplot as plt
import numpy as np

from frfdd.catalogue import Baseline
from frfdd.dynamics import ModalDamping
from frfdd.structures import fte
from frfdd.structures.fte_catalogue import FteCatalogue

catalogue = FteCatalogue()                             # the initial model's 113 configurations
lines = fte.frequency_lines()                          # 400 lines, 2–56 Hz
baseline = Baseline(catalogue.baseline(), lines, fte.INPUTS, fte.OUTPUTS, ModalDamping(0.01))
chosen = [c for c in catalogue.cases if c.label in ("undamaged", "D4F2", "D4F2-50")]
results = baseline.run_many(catalogue, chosen)
print(len(catalogue.cases), "configurations;", ", ".join(c.label for c in chosen), "shown")

fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
out = fte.OUTPUTS.index("81:ux")
for case, result in zip(chosen, results):
    ax.semilogy(lines, abs(result.data[:, out, 0]), label=case.label)
ax.set_xlabel("frequency [Hz]")
ax.set_ylabel("|A(81:ux, 81:ux)| [m/(N s²)]")
ax.set_title("Driving-point accelerance at the tip")
ax.legend()
