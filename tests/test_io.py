"""Real data in and out: UFF 58 through pyuff, matrices of other FE codes, CSV, and `frfdd detect`."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import scipy.io

import frfdd as fd
from frfdd.catalogue import Baseline, Case, Change, TaggedModelCatalogue
from frfdd.cli import main
from frfdd.errors import FrequencyGridError, MatrixError
from frfdd.io import MatrixModel, UFFError, load_matrices, read_uff, resample, save_matrices, write_frf_csv, write_uff
from frfdd.io.matrices import matrix_model_from_fe
from frfdd.io.tables import write_modes_csv
from frfdd.structures import beams, fte
from frfdd.updating import LinearMatrixModel

pyuff = pytest.importorskip("pyuff")


def sample_frf(quantity="accelerance") -> fd.FRF:
    system = beams.cantilever(n_elements=6).assemble()
    return fd.frf(system, np.linspace(5, 200, 40), ["6:uy", "6:uz"], ["3:uy", "6:uy", "6:uz"],
                  damping=fd.ModalDamping(0.02), quantity=quantity)


# ------------------------------------------------------------------ UFF
@pytest.mark.parametrize("binary", [True, False])
def test_frfdd_written_uff_is_read_by_pyuff_with_identical_data(tmp_path, binary):
    H = sample_frf()
    coherence = np.linspace(0.5, 1.0, 40)[:, None] * np.ones((1, 3))
    path = write_uff(H, tmp_path / "set.uff", binary=binary, coherence=coherence)
    records = pyuff.UFF(str(path)).read_sets()
    frfs = [r for r in records if r["func_type"] == 4]
    assert len(frfs) == 6 and all(r["type"] == 58 for r in records)
    directions = {"ux": 1, "uy": 2, "uz": 3}
    for r in frfs:
        o = H.outputs.index((int(r["rsp_node"]), list(directions)[r["rsp_dir"] - 1]))
        i = H.inputs.index((int(r["ref_node"]), list(directions)[r["ref_dir"] - 1]))
        assert r["ordinate_spec_data_type"] == 12 and r["orddenom_spec_data_type"] == 13
        np.testing.assert_array_equal(r["x"], H.freqs)
        if binary:
            np.testing.assert_array_equal(r["data"], H.data[:, o, i])  # exact
        else:
            np.testing.assert_allclose(r["data"], H.data[:, o, i], rtol=1e-11)  # 12 digits of the ASCII format
    back = read_uff(path)
    assert back.frf.quantity == "accelerance" and back.frf.outputs == H.outputs and back.frf.inputs == H.inputs
    np.testing.assert_allclose(back.frf.data, H.data, rtol=0 if binary else 1e-11)
    np.testing.assert_allclose(back.coherence, coherence, rtol=1e-11)


def test_pyuff_written_files_are_read_by_frfdd_with_directions_and_multiple_files(tmp_path):
    H = sample_frf("receptance")
    folder = tmp_path / "measured"
    folder.mkdir()
    comps = {"ux": 1, "uy": 2, "uz": 3}
    for i, (in_node, in_comp) in enumerate(H.inputs):  # one file per input column, written by pyuff
        uff = pyuff.UFF(str(folder / f"input{i}.uff"))
        records = []
        for o, (out_node, out_comp) in enumerate(H.outputs):
            flip = -1 if out_comp == "uz" else 1  # a response measured in −z
            records.append(pyuff.prepare_58(binary=1, func_type=4, rsp_node=out_node, rsp_dir=flip * comps[out_comp],
                                            ref_node=in_node, ref_dir=comps[in_comp], data=flip * H.data[:, o, i],
                                            x=H.freqs, ord_data_type=6, abscissa_spacing=1,
                                            ordinate_spec_data_type=8, orddenom_spec_data_type=13))
        uff.write_sets(records, mode="add")
    measured = read_uff(folder)
    assert measured.frf.quantity == "receptance"
    assert [fd.format_dof(d) for d in measured.frf.inputs] == ["6:uy", "6:uz"]
    reordered = measured.frf.select(H.outputs, H.inputs)
    np.testing.assert_array_equal(reordered.data, H.data)
    np.testing.assert_array_equal(measured.coherence, 1.0)
    mapped = read_uff(folder, node_map={6: 106, 3: 103})
    assert (106, "uy") in mapped.frf.inputs and (103, "uy") in mapped.frf.outputs


def test_bad_uff_input_gives_specific_errors(tmp_path):
    H = sample_frf()
    # a file without dataset 58
    only_units = tmp_path / "units.uff"
    pyuff.UFF(str(only_units)).write_sets(pyuff.prepare_164(units_code=1, units_description="SI", temp_mode=1,
                                                            length=1.0, force=1.0, temp=1.0, temp_offset=273.15),
                                          mode="add")
    with pytest.raises(UFFError, match=r"dataset types found: \[164\]"):
        read_uff(only_units)
    # two files on different grids
    folder = tmp_path / "grids"
    folder.mkdir()
    write_uff(H.select(inputs=["6:uy"]), folder / "a.uff", binary=True)
    other = fd.FRF(H.freqs * 1.01, H.data, H.outputs, H.inputs, H.quantity)
    write_uff(other.select(inputs=["6:uz"]), folder / "b.uff", binary=True)
    with pytest.raises(FrequencyGridError, match="resample explicitly"):
        read_uff(folder)
    # an incomplete FRF matrix (a missing output of one input)
    partial = tmp_path / "partial"
    partial.mkdir()
    write_uff(H.select(inputs=["6:uy"]), partial / "a.uff", binary=True)
    write_uff(H.select(outputs=["3:uy"], inputs=["6:uz"]), partial / "b.uff", binary=True)
    with pytest.raises(UFFError, match="missing"):
        read_uff(partial)
    # NaN in the data (pyuff's writer replaces NaN, so the ASCII file is edited by hand)
    nan = tmp_path / "nan.uff"
    write_uff(H.select(outputs=["3:uy"], inputs=["6:uy"]), nan)
    lines = nan.read_text().splitlines()
    first_data = next(k for k, line in enumerate(lines) if k > 12 and "e" in line and "NONE" not in line)
    lines[first_data] = lines[first_data][:13] + "NaN".rjust(20) + lines[first_data][33:]  # the real part
    nan.write_text("\n".join(lines) + "\n")
    with pytest.raises(UFFError, match="NaN"):
        read_uff(nan)
    with pytest.raises(UFFError, match="does not exist"):
        read_uff(tmp_path / "nothing.uff")
    with pytest.raises(UFFError, match="exists"):
        write_uff(H, folder / "a.uff")


def test_resample_is_explicit_and_exact_on_the_original_lines():
    H = sample_frf()
    same = resample(H, H.freqs)
    np.testing.assert_array_equal(same.data, H.data)
    half = resample(H, 0.5 * (H.freqs[1:] + H.freqs[:-1]))
    np.testing.assert_allclose(half.data[0], 0.5 * (H.data[0] + H.data[1]))
    with pytest.raises(FrequencyGridError, match="outside"):
        resample(H, [1.0, 2.0])


# ------------------------------------------------------------------ matrices
@pytest.mark.parametrize("kind", ["npz", "mat", "mtx"])
def test_matrix_imported_copy_gives_the_same_modes_and_frfs(tmp_path, kind):
    model = beams.cantilever(n_elements=8)
    system = model.assemble()
    target = {"npz": tmp_path / "m.npz", "mat": tmp_path / "m.mat", "mtx": tmp_path / "mtx"}[kind]
    save_matrices(matrix_model_from_fe(model), target)
    if kind == "mtx":
        imported = load_matrices({"K": target / "K.mtx", "M": target / "M.mtx"}, dofs=target / "dofs.csv")
    else:
        imported = load_matrices(target)
    copy = imported.system
    assert copy.labels == system.labels
    np.testing.assert_allclose(fd.modes(copy).freqs, fd.modes(system).freqs, rtol=1e-12)
    lines = np.linspace(2, 300, 50)
    a = fd.frf(copy, lines, "8:uy", ["4:uy", "8:uy"], damping=fd.ModalDamping(0.01))
    b = fd.frf(system, lines, "8:uy", ["4:uy", "8:uy"], damping=fd.ModalDamping(0.01))
    np.testing.assert_allclose(a.data, b.data, rtol=1e-10)
    za = fd.antiresonances(copy, "8:uy", "8:uy", fmax=500).freqs
    zb = fd.antiresonances(system, "8:uy", "8:uy", fmax=500).freqs
    np.testing.assert_allclose(za, zb, rtol=1e-10)


def test_imported_elements_serve_group_updating_and_catalogues(tmp_path):
    model = beams.cantilever(n_elements=8)
    for eid in (2, 3):
        object.__setattr__(model.elements[eid], "tags", frozenset({"beam", "middle"}))
    save_matrices(matrix_model_from_fe(model), tmp_path / "m.npz")
    imported = load_matrices(tmp_path / "m.npz")
    assert imported.group("middle") == [2, 3]
    # analytic group scaling
    fe_param = LinearMatrixModel.from_groups(model, {"mid": "middle"})
    mx_param = LinearMatrixModel.from_groups(imported, {"mid": "middle"})
    for value in (0.5, 1.3):
        assert abs(fe_param({"mid": value}).K - mx_param({"mid": value}).K).max() <= 1e-9 * abs(model.assemble().K).max()
    # catalogue scenarios on element groups: Woodbury on the imported model equals the FE model's re-solve
    cases = [Case("undamaged", "undamaged"), Case("mid-50", "50%", (Change("middle", 0.5, 1.0),)),
             Case("E5-soft", "80%", (Change("E5", 0.2, 1.0),)), Case("E5-out", "100%", (Change("E5", 0.0, 0.0),))]
    imported_catalogue = TaggedModelCatalogue(imported, cases)
    fe_catalogue = TaggedModelCatalogue(model, cases)
    lines = np.linspace(2, 300, 40)
    base = Baseline(imported_catalogue.baseline(), lines, ["8:uy"], ["4:uy", "8:uy"], fd.ModalDamping(0.01))
    ref = Baseline(fe_catalogue.baseline(), lines, ["8:uy"], ["4:uy", "8:uy"], fd.ModalDamping(0.01))
    for case in cases[:3]:
        fast = base.run(imported_catalogue, case).data
        slow = ref.run(fe_catalogue, case, "resolve").data
        assert np.abs(fast - slow).max() <= 1e-8 * np.abs(slow).max()
    # removing an element of a cantilever leaves its tip loose: a mechanism, recorded for both models
    assert "mechanism" in base.run(imported_catalogue, cases[3]).failure
    assert "mechanism" in ref.run(fe_catalogue, cases[3]).failure


def test_bad_matrix_input_gives_specific_errors(tmp_path):
    with pytest.raises(MatrixError, match="not symmetric"):
        MatrixModel([[2.0, 1.0], [0.0, 2.0]], np.eye(2), ["1:ux", "2:ux"])
    np.savez(tmp_path / "rect.npz", K=np.ones((2, 3)), M=np.eye(2), dofs=np.array(["1:ux", "2:ux"]))
    with pytest.raises(MatrixError, match="not square"):
        load_matrices(tmp_path / "rect.npz")
    np.savez(tmp_path / "nan.npz", K=np.array([[np.nan, 0], [0, 1.0]]), M=np.eye(2), dofs=np.array(["1:ux", "2:ux"]))
    with pytest.raises(MatrixError, match="NaN"):
        load_matrices(tmp_path / "nan.npz")
    np.savez(tmp_path / "few.npz", K=np.eye(3), M=np.eye(3), dofs=np.array(["1:ux", "2:ux"]))
    with pytest.raises(MatrixError, match="2 DOF labels given for matrices of size 3"):
        load_matrices(tmp_path / "few.npz")
    np.savez(tmp_path / "nolabels.npz", K=np.eye(2), M=np.eye(2))
    with pytest.raises(MatrixError, match="no DOF labels"):
        load_matrices(tmp_path / "nolabels.npz")
    scipy.io.savemat(tmp_path / "nok.mat", {"M": np.eye(2)})
    with pytest.raises(MatrixError, match="no variable 'K'"):
        load_matrices(tmp_path / "nok.mat")
    (tmp_path / "m.txt").write_text("1")
    with pytest.raises(MatrixError, match="unknown matrix file type"):
        load_matrices(tmp_path / "m.txt")


# ------------------------------------------------------------------ CSV
def test_csv_export_round_trips(tmp_path):
    H = sample_frf()
    path = write_frf_csv(H, tmp_path / "frf.csv")
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 0], H.freqs)
    np.testing.assert_array_equal(table[:, 1] + 1j * table[:, 2], H.data[:, 0, 0])
    with path.open() as handle:
        header = next(csv.reader(handle))
    assert header[1] == "H(3:uy;6:uy) re" and len(header) == 1 + 2 * 6
    system = beams.cantilever(n_elements=6).assemble()
    m = fd.modes(system, n=4)
    modes_path = write_modes_csv(m, tmp_path / "modes.csv", dofs=["6:uy", "6:uz"])
    rows = list(csv.DictReader(modes_path.open()))
    assert float(rows[0]["freq_hz"]) == m.freqs[0] and float(rows[1]["6:uz"]) == m.shapes[system.index("6:uz"), 1]


# ------------------------------------------------------------------ frfdd detect
def test_detect_ranks_the_measured_configuration_first(tmp_path, capsys):
    from frfdd.structures.fte_rig import RigSettings, VirtualRig

    spec = tmp_path / "cat.toml"
    spec.write_text((fte_catalogue_toml()).replace("n = 400", "n = 80").replace('output = "fte.h5"', 'output = "cat.h5"'))
    assert main(["catalogue", "build", str(spec)]) == 0
    rig = VirtualRig(RigSettings(n_lines=80, base=None, reassembly_std=0.0, scatter_std=0.0,
                                 as_built=fte.INITIAL))
    measured = rig.measure(next(s for s in fte.damage_states() if s.label == "D4F2"), 1, seed=5)[0]
    folder = tmp_path / "measured"
    folder.mkdir()
    for k, column in enumerate(fte.INPUTS):
        write_uff(measured.frf.select(inputs=[column]), folder / f"input{k + 1}.uff", binary=bool(k))
    capsys.readouterr()
    assert main(["detect", "--catalogue", str(tmp_path / "cat.h5"), "--measured", str(folder),
                 "--csv", str(tmp_path / "rank.csv")]) == 0
    out = capsys.readouterr().out
    first = next(line for line in out.splitlines() if line.strip().startswith("1 "))
    assert "D4F2" in first and "100%" in first
    assert "16 FRFs × 80 lines against 113 cases" in out
    rows = list(csv.DictReader((tmp_path / "rank.csv").open()))
    assert rows[0]["case"] == "D4F2" and len(rows) == 113
    assert main(["detect", "--catalogue", str(tmp_path / "cat.h5"), "--measured", str(folder),
                 "--frfs", "driving", "--top", "2"]) == 0
    assert "2 FRFs" in capsys.readouterr().out
    # a measured set on other lines is refused unless resampling is asked for
    coarse = tmp_path / "coarse"
    coarse.mkdir()
    write_uff(resample(measured.frf, np.linspace(3, 50, 60)), coarse / "set.uff", binary=True)
    assert main(["detect", "--catalogue", str(tmp_path / "cat.h5"), "--measured", str(coarse)]) == 2
    assert "pass --resample" in capsys.readouterr().err


def fte_catalogue_toml() -> str:
    from pathlib import Path

    return (Path(__file__).parent.parent / "catalogues" / "fte.toml").read_text()
