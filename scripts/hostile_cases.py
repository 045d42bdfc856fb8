"""The cases of the hostile campaign (``scripts/hostile_campaign.py``): the fixtures and, per group, every input.

Each group's cases are made by a function of its own from small fixtures (:func:`make_fixtures`):
a six-element cantilever as a matrices file (``beam.npz``, elements E0 … E5, tag ``beam``), its
specification (``beam.toml``), the 4-case catalogue built from it (``cat.h5``), a detector trained
on that (``det.npz``), a measured set (``set/``, binary UFF, and ``set_ascii/``), a catalogue on
other lines and DOFs (``other.h5`` and ``other_set/``), python models (``user_model.py``), a truss
and an n-bay spec, and for the interrupts a 121-case build of a 30-element cantilever.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BILLION = str(10**9)
BEAM = {"catalogue": {"structure": '"matrices"', "model": '"beam.npz"', "inputs": '["6:uy"]',
                      "outputs": '["3:uy", "6:uy"]'},
        "scenarios": {"targets": '["E1", "E2", "E3"]', "stiffness": "[0.5]"},
        "damping": {"zeta": "0.02"},
        "lines": {"n": "12", "fmin": "5.0", "fmax": "200.0"}}
OTHER = {**BEAM, "catalogue": {**BEAM["catalogue"], "outputs": '["2:uy", "4:uy"]'},
         "lines": {"n": "16", "fmin": "10.0", "fmax": "150.0"}}
LONG = {"catalogue": {"structure": '"matrices"', "model": '"long.npz"', "inputs": '["30:uy"]',
                      "outputs": '["10:uy", "20:uy", "30:uy"]', "batch_size": "2"},
        "scenarios": {"each": '["beam"]', "stiffness": "[0.2, 0.4, 0.6, 0.8]"},
        "lines": {"n": "1500", "fmin": "5.0", "fmax": "200.0"}}
PYTHON = {"catalogue": {"structure": '"python"', "model": '"user_model.py:good"', "inputs": '["4:uy"]',
                        "outputs": '["2:uy", "4:uy"]'},
          "scenarios": {"targets": '["E1"]', "stiffness": "[0.5]"},
          "lines": {"n": "10", "fmin": "5.0", "fmax": "300.0"}}
MODEL = '''\
import time
from frfdd.structures import beams
from frfdd.io import MatrixModel


def good(n=4):
    return beams.cantilever(n_elements=n)


class Fake:
    elements = {0: "E0"}

    def assemble(self):
        return "K and M"

    def element_id(self, name):
        return 0

    def group(self, tag):
        return [0]

    def element_matrices(self, eid):
        return None


class Raising(Fake):
    def assemble(self):
        raise RuntimeError("no stiffness yet")


def fake():
    return Fake()


def raising():
    return Raising()


def returns_int():
    return 3


def returns_none():
    return None


def needs_argument(width):
    return beams.cantilever(n_elements=4)


def exits():
    raise SystemExit(3)


def recursion():
    return recursion()


def forever():
    while True:
        try:
            time.sleep(0.01)
        except Exception:
            pass


def inconsistent():
    k = [[1.0, -1.0], [-1.0, 1.0]]
    parts = [("S1", "spring", ["1:ux", "2:ux"], [[3.0, -3.0], [-3.0, 3.0]], [[0.0, 0.0], [0.0, 0.0]])]
    return MatrixModel(k, [[1.0, 0.0], [0.0, 1.0]], ["1:ux", "2:ux"], elements=parts, rest_M=[[1.0, 0.0], [0.0, 1.0]])


raise_at_import = False
'''


def toml(sections: dict) -> str:
    """A specification from ``{section: {key: raw TOML value}}`` (raw values as written)."""
    return "\n".join(f"[{s}]\n" + "".join(f"{k} = {v}\n" for k, v in keys.items()) for s, keys in sections.items())


def changed(base: dict, section: str, key: str, value: str | None, *, rename: str | None = None) -> dict:
    """``base`` with ``[section] key`` set to ``value`` (None: removed; ``rename``: the key renamed)."""
    out = {s: dict(k) for s, k in base.items()}
    keys = out.setdefault(section, {})
    if rename is not None:
        keys[rename] = keys.pop(key, "1")
    elif value is None:
        keys.pop(key, None)
    else:
        keys[key] = value
    return out


def _quiet(fn, *args, **kwargs):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return fn(*args, **kwargs)


def make_fixtures(folder: Path, shared: Path) -> dict:
    """The small inputs every case copies (``folder``), and the interrupt reference (``shared``)."""
    from frfdd.catalogue import Catalogue
    from frfdd.cli import main
    from frfdd.io import save_matrices, write_uff
    from frfdd.io.matrices import matrix_model_from_fe
    from frfdd.structures import beams

    save_matrices(matrix_model_from_fe(beams.cantilever(n_elements=6)), folder / "beam.npz")
    (folder / "beam.toml").write_text(toml(BEAM))
    (folder / "other.toml").write_text(toml({**OTHER, "catalogue": {**OTHER["catalogue"], "output": '"other.h5"'}}))
    (folder / "variability.toml").write_text(toml(BEAM) + "\n[variability]\nmodulus_std = 0.003\n")
    (folder / "user_model.py").write_text(MODEL)
    (folder / "python.toml").write_text(toml(PYTHON))
    fte_text = (ROOT / "catalogues" / "fte.toml").read_text().replace("n = 400", "n = 10")
    (folder / "fte.toml").write_text(fte_text)
    (folder / "nbay.toml").write_text('[catalogue]\nstructure = "nbay"\n\n[nbay]\nn_bays = 2\n\n'
                                      '[lines]\nn = 10\nfmin = 2.0\nfmax = 50.0\n')
    for argv in (["catalogue", "build", "beam.toml"], ["catalogue", "build", "other.toml"],
                 ["catalogue", "train-detector", "cat.h5", "-o", "det.npz", "--per-case", "8", "--healthy", "40"]):
        cwd = Path.cwd()
        try:
            os.chdir(folder)
            if argv[-1] == "beam.toml":
                argv = argv + ["-o", "cat.h5"]
            assert _quiet(main, argv) == 0, argv
        finally:
            os.chdir(cwd)
    for name, source, binary in (("set", "cat.h5", True), ("set_ascii", "cat.h5", False),
                                 ("other_set", "other.h5", True)):
        (folder / name).mkdir()
        write_uff(Catalogue.open(folder / source).frf(2), folder / name / "set.uff", binary=binary)
    from frfdd.io import TimeHistories, write_uff_time

    t = np.arange(256) / 256.0
    (folder / "time").mkdir()
    write_uff_time(TimeHistories(np.sin(40 * t)[:, None], np.stack([np.cos(40 * t), np.sin(41 * t)], axis=1), 256.0,
                                 inputs=["6:uy"], outputs=["3:uy", "6:uy"]), folder / "time" / "set.uff", binary=True)
    for p in folder.glob("*.lock"):
        p.unlink()
    # the interrupts' model and reference (outside the fixtures: only their cases copy them)
    shared.mkdir(parents=True, exist_ok=True)
    save_matrices(matrix_model_from_fe(beams.cantilever(n_elements=30)), shared / "long.npz")
    (shared / "long.toml").write_text(toml(LONG))
    return {"shared": shared, "fixtures": folder}


def _reference(shared: Path) -> Path:
    """The uninterrupted build of ``long.toml`` (made once, on first use)."""
    from frfdd.catalogue import build_catalogue, load_spec

    reference = shared / "reference.h5"
    if not reference.exists():
        spec, _, options = load_spec(shared / "long.toml")
        build_catalogue(spec, reference, batch_size=options["batch_size"], progress=None)
    return reference


def same_frfs(a: Path, b: Path) -> bool:
    """Every dataset and root attribute equal (the creation time aside), bit for bit."""
    import h5py

    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        attrs = [k for k in fa.attrs if k != "created"]
        if sorted(attrs) != sorted(k for k in fb.attrs if k != "created"):
            return False
        if any(not np.array_equal(np.asarray(fa.attrs[k]), np.asarray(fb.attrs[k])) for k in attrs):
            return False
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        if sorted(names_a) != sorted(names_b):
            return False
        for name in names_a:
            if isinstance(fa[name], h5py.Dataset):
                x, y = np.asarray(fa[name][()]), np.asarray(fb[name][()])
                same = (x.tolist() == y.tolist()) if x.dtype.kind == "O" else x.tobytes() == y.tobytes()
                if not same or x.dtype != y.dtype or x.shape != y.shape:
                    return False
    return True


#: The names of the fixture catalogue's datasets and attributes and of the detector's entries (:func:`_discover`).
CATALOGUE_DATASETS: list[str] = []
CATALOGUE_ATTRIBUTES: list[str] = []
DETECTOR_ENTRIES: list[str] = []


def _discover(fixtures: Path) -> None:
    """The names of the fixture catalogue's datasets and attributes and of the detector's entries."""
    import h5py

    if not CATALOGUE_DATASETS:
        with h5py.File(fixtures / "cat.h5", "r") as f:
            f.visititems(lambda n, o: CATALOGUE_DATASETS.append(n) if isinstance(o, h5py.Dataset)
                         and not n.startswith("seal") else None)
            CATALOGUE_ATTRIBUTES.extend(a for a in f.attrs)
        with np.load(fixtures / "det.npz", allow_pickle=False) as archive:
            DETECTOR_ENTRIES.extend(sorted(archive.files))


def all_cases(Case, rng, quick: bool, fixtures: Path | None = None) -> list:
    """Every case of every group, in a fixed order."""
    if fixtures is not None:
        _discover(fixtures)
    from hostile_cases_files import catalogue_file_cases, detector_file_cases, uff_cases
    from hostile_cases_inputs import matrices_file_cases, spec_matrices_cases, spec_python_cases, spec_truss_cases
    from hostile_cases_runs import cli_option_cases, huge_count_cases, interrupt_cases, mismatch_cases

    return [*spec_matrices_cases(Case), *spec_python_cases(Case), *spec_truss_cases(Case),
            *matrices_file_cases(Case), *catalogue_file_cases(Case), *detector_file_cases(Case), *uff_cases(Case),
            *cli_option_cases(Case), *huge_count_cases(Case), *mismatch_cases(Case), *interrupt_cases(Case, rng, quick)]
