"""Make the README's figure: the tip accelerance of the README example's cantilever, with its
antiresonances marked.

    python scripts/readme_figure.py            # writes docs/images/tip_accelerance.png

The computation is the README's Python example; the figure is 700 × 350 px.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import frfdd as fd  # noqa: E402
from frfdd.structures import beams  # noqa: E402

DEFAULT = Path(__file__).resolve().parent.parent / "docs" / "images" / "tip_accelerance.png"


def make_figure(path=DEFAULT):
    """Write the figure to ``path`` and return the path."""
    system = beams.cantilever(length=1.0, n_elements=20).assemble()   # steel 20 × 10 mm bar, node 20 = tip
    freqs = np.linspace(1.0, 400.0, 2000)                              # Hz
    H = fd.frf(system, freqs, "20:uy", "20:uy", damping=fd.ModalDamping(0.01), quantity="accelerance")
    zeros = fd.antiresonances(system, "20:uy", "20:uy", fmax=400.0)

    fig, ax = plt.subplots(figsize=(7.0, 3.5), dpi=100)
    ax.semilogy(H.freqs, abs(H.get("20:uy", "20:uy")), lw=1.2, color="C0")
    for f in zeros.freqs:
        ax.axvline(f, ls=":", color="grey")
        ax.annotate(f"{f:.1f} Hz", (f, 0.03), xycoords=("data", "axes fraction"), ha="left", va="bottom",
                    fontsize=8, color="dimgrey", xytext=(3, 0), textcoords="offset points")
    ax.set_xlim(freqs[0], freqs[-1])
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|A| [m/(N s²)]")
    ax.set_title("Tip accelerance of a 1 m steel cantilever (1 % damping); dotted: its antiresonances",
                 fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(argv=None):
    """Command line: ``--out PATH`` (default ``docs/images/tip_accelerance.png``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT, help="PNG file to write")
    args = parser.parse_args(argv)
    path = make_figure(args.out)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KB)")


if __name__ == "__main__":
    main()
