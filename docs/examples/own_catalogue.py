"""A catalogue of your own structure and detection: which beam of a cantilever lost stiffness?"""
import matplotlib.pyplot as plt
import numpy as np

import frfdd as fd
from frfdd.catalogue import Baseline, TaggedModelCatalogue
from frfdd.catalogue.scenarios import single_cases
from frfdd.detect import CurveFitMatcher, log_magnitude_features
from frfdd.structures import beams

model = beams.cantilever(n_elements=8)                 # node 8 is the tip; beams E0 … E7
cases = single_cases([f"E{k}" for k in range(8)], stiffness=0.6, mass=1.0, category="40%")
catalogue = TaggedModelCatalogue(model, [fd.catalogue.Case("undamaged", "undamaged"), *cases])
lines = np.linspace(2.0, 600.0, 300)                   # Hz
baseline = Baseline(catalogue.baseline(), lines, ["8:uy"], ["4:uy", "8:uy"], fd.ModalDamping(0.01))
results = baseline.run_many(catalogue, catalogue.cases)  # exact Woodbury variants
data = np.stack([r.data for r in results])
labels = [c.label for c in catalogue.cases]

# a "measured" set: E3 at 60 % stiffness, with 2 % noise on every line
rng = np.random.default_rng(1)
measured = data[labels.index("E3")] * (1 + 0.02 * rng.standard_normal(data.shape[1:]))
pairs = [(0, 0), (1, 0)]
matcher = CurveFitMatcher(log_magnitude_features(data, pairs), labels)
ranked = matcher.rank(log_magnitude_features(measured, pairs), top=len(labels))[0]
print("ranking:", ", ".join(f"{label} ({cost:.2f})" for label, cost in zip(ranked.labels[:4], ranked.costs[:4])))

fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.5), constrained_layout=True)
for label in ("undamaged", "E0", "E3", "E6"):
    left.semilogy(lines, abs(data[labels.index(label)][:, 1, 0]), label=label)
left.set_xlabel("frequency [Hz]")
left.set_ylabel("|A(8:uy, 8:uy)| [m/(N s²)]")
left.set_title("Catalogue FRFs (stiffness × 0.6)")
left.legend()
right.bar(ranked.labels, ranked.costs)
right.set_ylabel("curve-fit cost (eq 11)")
right.set_title("The measured set against every case")
right.tick_params(axis="x", rotation=45)
