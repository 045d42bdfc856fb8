"""A detector for your own structure: physics variants of the model, a baseline, a verdict per measured set."""
import matplotlib.pyplot as plt
import numpy as np

import frfdd as fd
from frfdd.catalogue import Case, Change, TaggedModelCatalogue
from frfdd.detect.recipe import train_physics_detector
from frfdd.fe import Material, Model, Section
from frfdd.variants import UNDAMAGED_CASE, Scatter, Variability, VariantEngine

# a one-bay, two-storey braced frame: columns, floor beams, an X of rods on two faces, base springs
steel, column = Material(E=210e9, rho=7850.0, nu=0.3), Section(A=4e-3, Iy=2e-5, Iz=2e-5, J=1e-6)
frame = Model()
corners = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)]
for level in range(3):
    for c, (x, y) in enumerate(corners):
        frame.add_node(10 * level + c + 1, (x, y, 3.0 * level))
for level in (1, 2):
    for c in range(4):
        lower, upper = 10 * (level - 1) + c + 1, 10 * level + c + 1
        frame.add_beam(lower, upper, steel, column, reference=(1, 0, 0), name=f"C{level}{c}", tags=["column"])
        frame.add_beam(upper, 10 * level + (c + 1) % 4 + 1, steel, column, reference=(0, 0, 1), name=f"G{level}{c}")
        frame.add_mass(upper, 400.0)
    for face, (a, b) in enumerate([(0, 1), (1, 2)]):
        n1, n2 = 10 * (level - 1) + a + 1, 10 * (level - 1) + b + 1
        frame.add_rod(n1, n2 + 10, steel, 3e-4, name=f"S{level}F{face}a", tags=["brace"])
        frame.add_rod(n2, n1 + 10, steel, 3e-4, name=f"S{level}F{face}b", tags=["brace"])
for c in range(4):
    frame.add_spring(c + 1, [5e8] * 3 + [5e7] * 3, name=f"base{c}", tags=["base"])

braces = [n for n in ("S1F0a", "S1F0b", "S1F1a", "S1F1b", "S2F0a", "S2F0b", "S2F1a", "S2F1b")]
cases = [UNDAMAGED_CASE] + [Case(f"{b}@{s:g}", c, (Change(b, s, 1.0),)) for s, c in ((0.0, "100%"), (0.5, "50%"))
                            for b in braces]
variability = Variability((Scatter("brace", 0.05, per_element=True), Scatter("column", 0.02)), boundary="base",
                          boundary_range=(0.5, 2.0), modulus_std=0.003, damping_std=0.1, noise=0.01)
lines = np.linspace(2.0, 60.0, 100)
outputs, inputs = ["21:ux", "21:uy", "23:ux", "23:uy", "11:ux", "13:uy"], ["21:ux", "23:uy"]
engine = VariantEngine(TaggedModelCatalogue(frame, cases), variability, fd.ModalDamping(0.02), lines, outputs, inputs)
detector = train_physics_detector(engine, cases, n_per_case=12, n_healthy=80, n_pairs=200, n_held_out=4,
                                  ladder_variants=6, n_components=20, false_alarm=0.02, seed=1)
print("detector:", ", ".join(detector.kinds), "|", len(detector.classes), "classes | groups:", detector.groups)

# "measurements": one assembly of the frame, its baseline, then the healthy frame again and S2F0a at 70 % loss
rng = np.random.default_rng(7)
assembly = engine.draw(1, rng)
tests = engine.draw(20, rng)
for name in ("factors", "boundary"):  # the same assembly: members and base as they were
    tests[name] = np.repeat(assembly[name], 20, axis=0)
baseline = engine.measure(engine.noise_free(UNDAMAGED_CASE, assembly), rng)
healthy = engine.measure(engine.noise_free(UNDAMAGED_CASE, tests), rng)
damaged = engine.measure(engine.noise_free(Case("S2F0a@0.3", "70%", (Change("S2F0a", 0.3, 1.0),)), tests), rng)
verdicts = detector.verdicts(np.concatenate([healthy, damaged]), baseline)
v = verdicts[-1]
print(f"healthy sets unchanged: {sum(x.state == 'unchanged' for x in verdicts[:20])}/20")
print(f"damaged set: {v.state}, {v.group_label}; t = {v.change[0]:.1f} > tau = {v.change[1]:.2f}; "
      f"severity of {v.member} {100 * v.severity[0]:.0f} % [{100 * v.severity[1]:.0f}, {100 * v.severity[2]:.0f}]")

fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
t = np.array([x.change[0] for x in verdicts])
left.semilogy(np.arange(20), t[:20], "o", label="healthy, re-measured")
left.semilogy(np.arange(20, 40), t[20:], "s", label="S2F0a at 70 % loss")
left.axhline(detector.change_test.threshold_, color="k", lw=1, label="threshold (2 % false alarms)")
left.set(xlabel="measured set", ylabel="change statistic t", title="changed since the baseline?")
left.legend(fontsize=8)
s = np.array([[x.severity[0], x.severity[1], x.severity[2]] for x in verdicts[20:] if x.severity is not None])
right.errorbar(np.arange(len(s)), 100 * s[:, 0], yerr=100 * np.abs(s[:, 1:].T - s[:, 0]), fmt="o", capsize=2)
right.axhline(70.0, color="k", lw=1, label="true loss")
right.set(xlabel="damaged set", ylabel="stiffness loss, %", title="severity with its ±2σ interval", ylim=(0, 105))
right.legend(fontsize=8)
