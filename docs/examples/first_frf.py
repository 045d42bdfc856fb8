"""A structure from scratch: a cantilever's tip accelerance and its antiresonances."""
import matplotlib.pyplot as plt
import numpy as np

import frfdd as fd
from frfdd.fe import Material, Model, Section

model = Model()
for k in range(11):                                    # 1 m steel bar, 20 × 10 mm, 10 beams
    model.add_node(k, (0.1 * k, 0.0, 0.0))
section = Section.rectangle(0.020, 0.010)
for k in range(10):
    model.add_beam(k, k + 1, Material(E=210e9, rho=7850.0), section, name=f"E{k + 1}")
model.fix(0)
system = model.assemble()

lines = np.linspace(1.0, 400.0, 2000)                  # Hz
H = fd.frf(system, lines, inputs="10:uy", outputs="10:uy", damping=fd.ModalDamping(0.01),
           quantity="accelerance")
zeros = fd.antiresonances(system, output="10:uy", input="10:uy", fmax=400.0)
print(fd.modes(system, n=3).freqs.round(2), "Hz (first three modes)")
print(zeros.summary())

fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
ax.semilogy(H.freqs, abs(H.get("10:uy", "10:uy")), label="|A(10:uy, 10:uy)|")
for f in zeros.freqs:
    ax.axvline(f, ls=":", color="grey")
ax.set_xlabel("frequency [Hz]")
ax.set_ylabel("|A| [m/(N s²)]")
ax.set_title("Tip accelerance; dotted: antiresonances")
ax.legend()
