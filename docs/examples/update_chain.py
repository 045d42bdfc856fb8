"""Updating with natural and antiresonant frequencies: three springs of a mass chain (penalty method)."""
import matplotlib.pyplot as plt
import numpy as np

import frfdd as fd
from frfdd.updating import LinearMatrixModel, Parameter, antiresonance_targets, frequency_targets, penalty_update


def spring(i, j=None):
    k = np.zeros((3, 3))
    k[i, i] = 1.0
    if j is not None:
        k[j, j] = 1.0
        k[i, j] = k[j, i] = -1.0
    return k


base = fd.System(M=np.diag([1.0, 2.0, 1.5]), K=np.zeros((3, 3)), dofs=["1:ux", "2:ux", "3:ux"])
model = LinearMatrixModel(base, {"k1": spring(0), "k2": spring(0, 1), "k3": spring(1, 2)})
truth = {"k1": 1000.0, "k2": 800.0, "k3": 600.0}       # N/m
measured = model(truth)
naturals = frequency_targets(fd.modes(measured).freqs, std=0.005)
zeros = antiresonance_targets(fd.antiresonances(measured, "1:ux", "1:ux").freqs, "1:ux", "1:ux", std=0.01)
start = {"k1": 1300.0, "k2": 600.0, "k3": 750.0}
parameters = [Parameter(n, v, std=0.3, lower=1.0, unit="N/m") for n, v in start.items()]
result = penalty_update(model, parameters, naturals, zeros, parameter_weight_scale=1e-6, max_step=0.3)
print(result.summary())

names = list(truth)
fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
x = np.arange(len(names))
ax.bar(x - 0.25, [start[n] for n in names], 0.25, label="initial")
ax.bar(x, [result.values[n] for n in names], 0.25, yerr=[2 * result.std[n] for n in names], label="updated ± 2σ")
ax.bar(x + 0.25, [truth[n] for n in names], 0.25, label="truth")
ax.set_xticks(x, names)
ax.set_ylabel("spring stiffness [N/m]")
ax.set_title(f"Penalty update: {result.iterations} iterations, 3 natural + {len(zeros)} antiresonant frequencies")
ax.legend()
