"""Measured data in: raw force and response time histories to H1 FRFs with their coherence."""
import matplotlib.pyplot as plt
import numpy as np

import frfdd as fd
from frfdd.io import TimeHistories
from frfdd.structures import beams

system = beams.cantilever(n_elements=8).assemble()
fs, nperseg, blocks = 2048.0, 1024, 40                 # Hz, samples per segment, segments
lines = np.fft.rfftfreq(nperseg, 1 / fs)[1:]
H = fd.frf(system, lines, inputs="8:uy", outputs=["4:uy", "8:uy"], damping=fd.ModalDamping(0.02),
           quantity="accelerance").data
rng = np.random.default_rng(2)
force = rng.standard_normal(nperseg * blocks)          # N, white random excitation
spectrum = np.fft.rfft(force.reshape(blocks, nperseg), axis=1)[:, 1:]
responses = np.fft.irfft(np.concatenate([np.zeros((blocks, 1, 2)), spectrum[:, :, None] * H[None, :, :, 0]], axis=1),
                         nperseg, axis=1).reshape(-1, 2)
responses += 0.05 * responses.std(axis=0) * rng.standard_normal(responses.shape)  # sensor noise
histories = TimeHistories(force[:, None], responses, fs, inputs=["8:uy"], outputs=["4:uy", "8:uy"],
                          quantity="accelerance")
measured = histories.h1(nperseg, window="boxcar", overlap=0.0)
print(f"{measured.n_avg} averages, multiple coherence median {np.median(measured.coherence):.3f}")

fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True, constrained_layout=True)
top.semilogy(measured.frf.freqs, abs(measured.frf.data[:, 1, 0]), label="H1 from the time data")
top.semilogy(lines, abs(H[:, 1, 0]), "--", label="exact")
top.set_ylabel("|A(8:uy, 8:uy)| [m/(N s²)]")
top.legend()
bottom.plot(measured.frf.freqs, measured.coherence[:, 1])
bottom.set_xlabel("frequency [Hz]")
bottom.set_ylabel("coherence γ² [-]")
bottom.set_ylim(0, 1.05)
