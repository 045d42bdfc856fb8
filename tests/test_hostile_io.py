"""Hostile inputs to the readers (issue 33): model files checked against themselves, matrix files that
leak foreign errors, UFF records read and not used, truncated UFF files, python models that return
the wrong thing or never end, and antiresonance bands that are not numbers."""

from __future__ import annotations

import signal
import sys
import time
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import frfdd as fd
from frfdd.catalogue import load_spec
from frfdd.cli import main
from frfdd.dynamics.response import FRF
from frfdd.errors import FrequencyGridError, MatrixError, SpecError, UFFError
from frfdd.io import MatrixModel, load_matrices, save_matrices
from frfdd.io.matrices import matrix_model_from_fe
from frfdd.io.matrix_checks import check_matrix_model
from frfdd.structures import beams

SPEC = """\
[catalogue]
structure = "matrices"
model = "beam.npz"
inputs = ["6:uy"]
outputs = ["3:uy", "6:uy"]

[scenarios]
targets = ["E2"]
stiffness = [0.0, 0.6]

[lines]
n = 12
fmin = 5.0
fmax = 200.0
"""


def _arrays(folder: Path) -> dict:
    """The arrays of a consistent six-element cantilever's matrix file (E0 … E5)."""
    save_matrices(matrix_model_from_fe(beams.cantilever(n_elements=6)), folder / "ok.npz")
    with np.load(folder / "ok.npz") as data:
        return dict(data)


def _element(arrays: dict, name: str) -> int:
    return list(arrays["element_names"]).index(name)


def _write(folder: Path, arrays: dict, name: str = "beam.npz") -> Path:
    np.savez(folder / name, **arrays)
    return folder / name


def _build(folder: Path, capsys) -> tuple[int, str]:
    """``frfdd catalogue build beam.toml``: exit code and stderr."""
    (folder / "beam.toml").write_text(SPEC)
    code = main(["catalogue", "build", str(folder / "beam.toml")])
    return code, capsys.readouterr().err


# ------------------------------------------------------------------ model files checked against themselves
def test_an_element_at_three_times_its_share_of_K_is_refused_before_any_file_is_made(tmp_path, capsys):
    arrays = _arrays(tmp_path)
    k = _element(arrays, "E2")
    arrays[f"element_K_{k}"] = 3.0 * arrays[f"element_K_{k}"]
    path = _write(tmp_path, arrays)
    with pytest.raises(MatrixError) as refused:
        load_matrices(path)
    message = str(refused.value)
    assert message.startswith(f"{path}: the element contributions do not add up to K")
    assert f"element 'E2' (array element_K_{k}" in message and "3 times its share of K" in message
    assert "tolerance 1e-09" in message
    code, err = _build(tmp_path, capsys)
    assert code == 2 and err.count("\n") == 1 and "beam.npz" in err and "'E2'" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["beam.npz", "beam.toml", "ok.npz"]  # no .partial, no .h5


def test_a_difference_no_single_element_explains_names_the_entry_and_the_elements_on_it(tmp_path):
    arrays = _arrays(tmp_path)
    labels = list(arrays["dofs"])
    i = labels.index("3:uy")
    arrays["K"][i, i] += 1e3  # K itself holds more than the elements (an unstated support spring)
    with pytest.raises(MatrixError, match=r"largest difference 1000 at K\[3:uy, 3:uy\].*elements on these DOFs: "
                                          r"'E2', 'E3'.*rest_K"):
        load_matrices(_write(tmp_path, arrays))
    # stated as the rest part, the same spring is accepted, and saved back
    rest = np.zeros_like(arrays["K"])
    rest[i, i] = 1e3
    model = load_matrices(_write(tmp_path, {**arrays, "rest_K": rest}, "rest.npz"))
    assert model.rest_K.nnz == 1 and model.rest_M is None
    save_matrices(model, tmp_path / "again.npz")
    assert load_matrices(tmp_path / "again.npz").rest_K[i, i] == 1e3
    rest[i, i] = -1e3
    with pytest.raises(MatrixError, match=r"rest\.npz: the rest part rest_K .* negative diagonal entry -1000 at DOF "
                                          r"3:uy"):
        load_matrices(_write(tmp_path, {**arrays, "rest_K": rest, "K": arrays["K"] - 2e3 * (rest != 0)}, "rest.npz"))


def test_an_indefinite_or_asymmetric_element_is_refused_naming_it(tmp_path):
    arrays = _arrays(tmp_path)
    k = _element(arrays, "E4")
    bad = arrays[f"element_K_{k}"].copy()
    bad[0, 1] += 1e4  # symmetric and consistent with K, but no longer positive semi-definite
    bad[1, 0] += 1e4
    changed = {**arrays, f"element_K_{k}": bad}
    labels = list(arrays["dofs"])
    rows = [labels.index(d) for d in arrays[f"element_dofs_{k}"]]
    changed["K"] = arrays["K"].copy()
    changed["K"][np.ix_(rows, rows)] += bad - arrays[f"element_K_{k}"]
    with pytest.raises(MatrixError, match=rf"element 'E4' \(stiffness K_e, array element_K_{k}\) is not positive "
                                          r"semi-definite: eigenvalue -"):
        load_matrices(_write(tmp_path, changed))
    bad = arrays[f"element_K_{k}"].copy()
    bad[0, 1] += 1.0
    with pytest.raises(MatrixError, match=r"element 'E4' .* is not symmetric"):
        load_matrices(_write(tmp_path, {**arrays, f"element_K_{k}": bad}))


def test_a_negative_mass_is_refused_with_the_file_name_and_a_corrected_build_runs(tmp_path, capsys):
    arrays = _arrays(tmp_path)
    labels = list(arrays["dofs"])
    j = labels.index("4:uy")
    negative = {**arrays, "M": arrays["M"].copy()}
    negative["M"][j, j] = -negative["M"][j, j]
    path = _write(tmp_path, negative)
    with pytest.raises(MatrixError, match=rf"^{path}: M has a negative diagonal entry .* at DOF 4:uy: a negative mass"):
        load_matrices(path)
    code, err = _build(tmp_path, capsys)
    assert code == 2 and "beam.npz" in err and "negative mass" in err
    assert not list(tmp_path.glob("*.partial")) and not list(tmp_path.glob("*.h5"))
    _write(tmp_path, arrays)  # the corrected file: nothing left blocks the build
    assert main(["catalogue", "build", str(tmp_path / "beam.toml")]) == 0
    out = capsys.readouterr().out  # undamaged, E2@0 (a mechanism: failed, as it should) and E2@0.6
    assert "3 cases (0 resumed, 3 computed, 1 failed)" in out and (tmp_path / "beam.h5").exists()


def test_a_negative_point_mass_element_is_refused_naming_the_element():
    k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    parts = [("S1", "spring", ["1:ux", "2:ux"], k, np.zeros((2, 2))),
             ("m2", "mass", ["2:ux"], np.zeros((1, 1)), -np.ones((1, 1)))]
    model = MatrixModel(k, np.diag([1.0, 0.0]) + np.diag([0.0, 1.0]), ["1:ux", "2:ux"], elements=parts,
                        rest_M=np.diag([1.0, 2.0]))
    with pytest.raises(MatrixError, match=r"^frame\.npz: element 'm2' \(mass M_e\) has a negative diagonal entry -1 "
                                          r"at DOF 2:ux"):
        check_matrix_model(model, "frame.npz")


def test_matrix_files_that_leaked_keyerror_and_pickle_errors_name_the_file_and_entry(tmp_path):
    arrays = _arrays(tmp_path)
    missing = {key: value for key, value in arrays.items() if key != "element_M_3"}
    with pytest.raises(MatrixError, match=r"missing\.npz has no array 'element_M_3' \(mass of the element, a square "
                                          r"float matrix on its DOFs\); it holds K, M, dofs"):
        load_matrices(_write(tmp_path, missing, "missing.npz"))
    pickled = {**arrays, "dofs": np.array(list(arrays["dofs"]), dtype=object)}
    with pytest.raises(MatrixError, match=r"pickled\.npz: array 'dofs' is stored as Python objects \(a pickle\).*"
                                          r"DOF labels, n strings like '12:uz'"):
        load_matrices(_write(tmp_path, pickled, "pickled.npz"))
    (tmp_path / "text.npz").write_text("not an archive")
    with pytest.raises(MatrixError, match=r"text\.npz is not a readable \.npz file \(it is neither a zip archive"):
        load_matrices(tmp_path / "text.npz")
    raw = (tmp_path / "ok.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(MatrixError, match=r"cut\.npz"):
        load_matrices(tmp_path / "cut.npz")
    tags = {**arrays, "element_tags": arrays["element_tags"][:2]}
    with pytest.raises(MatrixError, match=r"'element_tags' holds 2 entries for 6 element names"):
        load_matrices(_write(tmp_path, tags, "tags.npz"))
    # through a specification: a SpecError naming the model, not a KeyError
    _write(tmp_path, missing)
    (tmp_path / "beam.toml").write_text(SPEC)
    with pytest.raises(SpecError, match=r"\[catalogue\] model = 'beam.npz'.*no array 'element_M_3'"):
        load_spec(tmp_path / "beam.toml")


# ------------------------------------------------------------------ UFF: records read and not used, truncated files
pyuff = pytest.importorskip("pyuff")

FREQS = np.linspace(5.0, 100.0, 10)
OUTPUTS = [(n, "uy") for n in range(1, 9)]


def _uff(path: Path, inputs, binary: bool = True) -> Path:
    data = (1.0 + np.random.default_rng(1).random((FREQS.size, len(OUTPUTS), len(inputs)))) * (1 + 1j)
    return fd.io.write_uff(FRF(FREQS, data, OUTPUTS, inputs, "accelerance"), path, binary=binary)


def test_frfs_outside_the_expected_ones_are_reported_or_refused_under_strict(tmp_path):
    path = _uff(tmp_path / "set.uff", [(1, "uy"), (999, "uy")])
    catalogue = SimpleNamespace(outputs=[f"{n}:uy" for n, _ in OUTPUTS], inputs=["1:uy"])
    with pytest.warns(UserWarning, match=r"8 dataset 58 record\(s\) read but not used: .*set\.uff, dataset 1 "
                                         r"\(FRF 1:uy / 999:uy\): not among the 8 FRFs expected") as caught:
        measured = read = fd.io.read_uff(path, expected=catalogue)
    assert len(caught) == 1 and "dataset 15 (FRF 8:uy / 999:uy)" in str(caught[0].message)
    assert read.frf.shape == (FREQS.size, 8, 1) and len(measured.meta["unused"]) == 8
    with pytest.raises(UFFError, match=r"8 dataset 58 record\(s\) read but not used.*strict=True"):
        fd.io.read_uff(path, expected=catalogue, strict=True)
    with pytest.raises(UFFError, match=r"none of the FRFs .* is among the 1 expected \(5:ux/1:uy\)"):
        fd.io.read_uff(path, expected=[("5:ux", "1:uy")])
    with warnings.catch_warnings():  # every record used: no warning, strict or not
        warnings.simplefilter("error")
        assert fd.io.read_uff(path, strict=True).frf.shape == (FREQS.size, 8, 2)
    assert fd.io.read_uff(path).meta["sources"]["8:uy/999:uy"].endswith("dataset 15")


def test_records_of_other_function_types_are_reported_by_both_readers(tmp_path):
    t = np.arange(16) / 64.0
    hist = fd.io.TimeHistories(np.sin(9 * t)[:, None], np.cos(9 * t)[:, None], 64.0, inputs=["1:uy"],
                               outputs=["2:uy"])
    times = fd.io.write_uff_time(hist, tmp_path / "time.uff", binary=True)
    frfs = _uff(tmp_path / "frf.uff", [(1, "uy")])
    with pytest.warns(UserWarning, match=r"2 dataset 58 record\(s\) read but not used: .*time\.uff, dataset 0: "
                                         r"function type 1 \(time response\)"):
        fd.io.read_uff([frfs, times])
    with pytest.raises(UFFError, match=r"8 dataset 58 record\(s\) read but not used: .*frf\.uff, dataset 0: function "
                                       r"type 4"):
        fd.io.read_uff_time([times, frfs], strict=True)


def test_a_second_coherence_and_a_coherence_without_frfs_are_reported(tmp_path):
    path = tmp_path / "coh.uff"
    records = [pyuff.prepare_58(binary=1, func_type=ft, rsp_node=node, rsp_dir=2, ref_node=1, ref_dir=2,
                                ordinate_spec_data_type=code, orddenom_spec_data_type=13, ord_data_type=6,
                                abscissa_spacing=0, x=FREQS, data=np.full(FREQS.size, 0.5 + 0.5j))
               for ft, node, code in ((4, 1, 12), (6, 1, 0), (6, 1, 0), (6, 7, 0))]
    pyuff.UFF(str(path)).write_sets(records, mode="add")
    with pytest.warns(UserWarning, match=r"dataset 2 \(coherence 1:uy\): a second coherence of this output.*"
                                         r"dataset 3 \(coherence 7:uy\): no FRF has this output"):
        measured = fd.io.read_uff(path)
    assert measured.meta["coherence_given"] == ["1:uy"]


@pytest.mark.parametrize("binary", [False, True])
def test_a_file_cut_inside_record_11_is_an_error_naming_the_file_and_record(tmp_path, binary):
    whole = _uff(tmp_path / "whole.uff", [(1, "uy"), (2, "uy")], binary=binary).read_bytes()
    starts = [k for k in range(len(whole)) if whole.startswith(b"    -1", k) and whole[k + 6:k + 7] in (b"\n", b"\r")]
    cut = tmp_path / "cut.uff"
    cut.write_bytes(whole[: starts[20] + (starts[21] - starts[20]) // 2])  # the middle of the 11th dataset
    with pytest.raises(UFFError, match=rf"^{cut}: the file ends inside dataset 10 \(dataset type 58\), record 11 of "
                                       r"the file \(opened at line \d+, never closed"):
        fd.io.read_uff(cut)
    with pytest.raises(UFFError, match=r"record 11 of the file"):
        fd.io.read_uff_time(cut)
    cut.write_bytes(whole + b"58\n  1.0 2.0\n")  # text after the last dataset
    with pytest.raises(UFFError, match=r"text after the last dataset .* is not inside a dataset"):
        fd.io.read_uff(cut)


# ------------------------------------------------------------------ python models
MODEL = '''\
import time
from frfdd.structures import beams
from frfdd.io import MatrixModel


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


def forever():
    while True:
        try:
            time.sleep(0.01)
        except Exception:
            pass


def inconsistent():
    k = [[1.0, -1.0], [-1.0, 1.0]]
    parts = [("S1", "spring", ["1:ux", "2:ux"], [[3.0, -3.0], [-3.0, 3.0]], [[0.0, 0.0], [0.0, 0.0]])]
    return MatrixModel(k, [[1.0, 0.0], [0.0, 1.0]], ["1:ux", "2:ux"], elements=parts,
                       rest_M=[[1.0, 0.0], [0.0, 1.0]])
'''

PYTHON_SPEC = """\
[catalogue]
structure = "python"
model = "user_model.py:{function}"
inputs = ["1:ux"]
outputs = ["1:ux"]

[python]
{python}

[scenarios]
targets = ["E0"]

[lines]
n = 10
fmin = 1.0
fmax = 10.0
"""


def _python_spec(folder: Path, function: str, python: str = "") -> Path:
    (folder / "user_model.py").write_text(MODEL)
    path = folder / "spec.toml"
    path.write_text(PYTHON_SPEC.format(function=function, python=python))
    return path


def test_an_assemble_that_returns_a_string_or_raises_is_a_spec_error_naming_the_script(tmp_path):
    with pytest.raises(SpecError, match=r'model = "user_model.py:fake": the model fake\(\) returned \(Fake\) has an '
                                        r"assemble\(\) that returned str 'K and M', not a frfdd.System with K and M"):
        load_spec(_python_spec(tmp_path, "fake"))
    with pytest.raises(SpecError, match=r'"user_model.py:raising": the model raising\(\) returned \(Raising\): its '
                                        r"elements or assemble\(\) raised RuntimeError: no stiffness yet \(at "
                                        r"user_model.py, line \d+\)"):
        load_spec(_python_spec(tmp_path, "raising"))
    with pytest.raises(SpecError, match=r"the MatrixModel inconsistent\(\) returned: the element contributions do not "
                                        r"add up to K .* element 'S1'"):
        load_spec(_python_spec(tmp_path, "inconsistent"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml", "user_model.py"]


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="the time limit is a POSIX timer (SIGALRM)")
def test_a_python_model_that_never_ends_is_stopped_by_its_timeout(tmp_path):
    started = time.monotonic()
    with pytest.raises(SpecError, match=r'"user_model.py:forever": loading, calling and assembling the model did not '
                                        r"end within \[python\] timeout = 0.2 s \(it was at user_model.py, line \d+\)"):
        load_spec(_python_spec(tmp_path, "forever", "timeout = 0.2"))
    assert time.monotonic() - started < 3.0
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # the timer and its handler are gone
    assert signal.getsignal(signal.SIGALRM) in (signal.SIG_DFL, signal.SIG_IGN, None, signal.default_int_handler)
    assert not [name for name in sys.modules if name.startswith("_frfdd_spec_user_model")]
    with pytest.raises(SpecError, match=r"\[python\] timeout = -1: must be a finite number > 0"):
        load_spec(_python_spec(tmp_path, "forever", "timeout = -1"))


# ------------------------------------------------------------------ antiresonance bands
@pytest.mark.parametrize("band, named", [({"fmax": "400"}, "fmax"), ({"fmin": None}, "fmin"),
                                         ({"fmax": True}, "fmax"), ({"fmin": "0"}, "fmin")])
def test_antiresonance_bands_that_are_not_numbers_are_refused_naming_the_argument(band, named):
    system = beams.cantilever(n_elements=4).assemble()
    with pytest.raises(FrequencyGridError, match=rf"antiresonances: {named} must be a number of Hz \(0 ≤ fmin < fmax, "
                                                 r"fmax may be inf\), got"):
        fd.antiresonances(system, "4:uy", "4:uy", **band)
    with pytest.raises(FrequencyGridError, match=rf"{named} must be a number"):
        fd.dynamics.antiresonance.modal_antiresonance_modes(system, fd.modes(system, method="dense"), "4:uy", "4:uy",
                                                            **band)
    assert fd.antiresonances(system, "4:uy", "4:uy", fmax=np.float64(400.0)).band == (0.0, 400.0)
