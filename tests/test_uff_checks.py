"""UFF 58 checks: units and quantity, integrity of a measured set, files without FRFs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frfdd.errors import FrfddError
from frfdd.io import UFFError, read_uff

pyuff = pytest.importorskip("pyuff")

FREQS = np.linspace(5.0, 200.0, 12)
G0 = 9.80665


def values(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(size=FREQS.size) + 1j * rng.normal(size=FREQS.size) + 0.1


def record(rsp=(3, 2), ref=(6, 2), data=None, x=FREQS, binary=1, func_type=4, code=12, **fields) -> dict:
    fields = {"ord_data_type": 6, "abscissa_spacing": 0, "orddenom_spec_data_type": 13, **fields}
    return pyuff.prepare_58(binary=binary, func_type=func_type, rsp_node=rsp[0], rsp_dir=rsp[1], ref_node=ref[0],
                            ref_dir=ref[1], ordinate_spec_data_type=code, x=np.asarray(x, dtype=float),
                            data=values() if data is None else data, **fields)


def write(path: Path, *records: dict) -> Path:
    pyuff.UFF(str(path)).write_sets(list(records), mode="add")
    return path


def test_uff_error_is_an_frfdd_error():
    assert issubclass(UFFError, FrfddError) and issubclass(UFFError, ValueError)


@pytest.mark.parametrize("binary", [1, 0])
def test_g_per_newton_and_mm_per_newton_are_converted_to_si(tmp_path, binary):
    H = values(1)
    si = write(tmp_path / "si.uff", record(data=H, binary=binary, ordinate_axis_units_lab="m/s^2",
                                           orddenom_axis_units_lab="N"))
    in_g = write(tmp_path / "g.uff", record(data=H / G0, binary=binary, ordinate_axis_units_lab="g",
                                            orddenom_axis_units_lab="N"))
    one_label = write(tmp_path / "g1.uff", record(data=H / G0, binary=binary, code=0, ordinate_axis_units_lab="g/N"))
    reference = read_uff(si).frf
    assert reference.quantity == "accelerance"
    np.testing.assert_allclose(reference.data[:, 0, 0], H, rtol=1e-11)
    for path in (in_g, one_label):
        back = read_uff(path).frf
        assert back.quantity == "accelerance"
        np.testing.assert_allclose(back.data, reference.data, rtol=1e-11)
    mm = write(tmp_path / "mm.uff", record(data=H * 1e3, binary=binary, code=8, ordinate_axis_units_lab="mm/N"))
    inch = write(tmp_path / "in.uff", record(data=H / 0.0254 * 4.4482216152605, binary=binary, code=8,
                                             ordinate_axis_units_lab="in", orddenom_axis_units_lab="lbf"))
    for path in (mm, inch):
        back = read_uff(path).frf
        assert back.quantity == "receptance"
        np.testing.assert_allclose(back.data[:, 0, 0], H, rtol=1e-11)


def test_units_dataset_164_is_applied_when_the_labels_state_nothing(tmp_path):
    H = values(2)
    path = tmp_path / "mm164.uff"
    write(path, pyuff.prepare_164(units_code=5, units_description="mm", temp_mode=1, length=1000.0, force=1.0,
                                  temp=1.0, temp_offset=273.15),
          record(data=H * 1e3, code=8))
    np.testing.assert_allclose(read_uff(path).frf.data[:, 0, 0], H, rtol=1e-12)


def test_units_and_quantities_that_cannot_be_used_are_refused(tmp_path):
    bad = write(tmp_path / "bad.uff", record(ordinate_axis_units_lab="furlong/N"))
    with pytest.raises(UFFError, match=r"bad\.uff, dataset 0.*'furlong/N'.*valid: response m, mm"):
        read_uff(bad)
    bad_force = write(tmp_path / "bad_force.uff", record(ordinate_axis_units_lab="g", orddenom_axis_units_lab="lb"))
    with pytest.raises(UFFError, match=r"ordinate unit 'g/lb': excitation 'lb' .*lbf"):
        read_uff(bad_force)
    contradicts = write(tmp_path / "contra.uff", record(code=12, ordinate_axis_units_lab="mm/N"))
    with pytest.raises(UFFError, match=r"specific data type 12 \(accelerance\) but unit 'mm/N' is a receptance"):
        read_uff(contradicts)
    rotation = write(tmp_path / "rot.uff", record(rsp=(3, 4), ordinate_axis_units_lab="g/N"))
    with pytest.raises(UFFError, match=r"translational response but the response direction is rx"):
        read_uff(rotation)
    stiffness = write(tmp_path / "kdyn.uff", record(code=13, orddenom_spec_data_type=8))
    with pytest.raises(UFFError, match=r"ordinate specific data type 13 is not displacement \(8\)"):
        read_uff(stiffness)
    time_axis = write(tmp_path / "time.uff", record(abscissa_spec_data_type=17))
    with pytest.raises(UFFError, match=r"abscissa specific data type 17"):
        read_uff(time_axis)
    accelerance = write(tmp_path / "acc.uff", record())
    with pytest.raises(UFFError, match=r"acc\.uff, dataset 0.*holds accelerance FRFs .* quantity='receptance'"):
        read_uff(accelerance, quantity="receptance")
    with pytest.raises(UFFError, match=r"quantity must be one of \['accelerance', 'mobility', 'receptance'\]"):
        read_uff(accelerance, quantity="inertance")
    unstated = write(tmp_path / "unstated.uff", record(code=0))
    with pytest.raises(UFFError, match=r"states no quantity .*pass quantity="):
        read_uff(unstated)
    assert read_uff(unstated, quantity="mobility").frf.quantity == "mobility"  # SI assumed


def test_duplicate_frfs_are_refused_naming_the_pair_and_files(tmp_path):
    within = write(tmp_path / "twice.uff", record(), record())
    with pytest.raises(UFFError, match=r"duplicate FRF 3:uy / 6:uy .*twice\.uff, dataset 0 and in .*twice\.uff, "
                                       r"dataset 1"):
        read_uff(within)
    folder = tmp_path / "set"
    folder.mkdir()
    write(folder / "a.uff", record())
    write(folder / "b.uff", record(binary=0))
    with pytest.raises(UFFError, match=r"duplicate FRF 3:uy / 6:uy .*a\.uff, dataset 0 and in .*b\.uff"):
        read_uff(folder)


def test_incomplete_matrix_names_the_missing_pairs(tmp_path):
    path = write(tmp_path / "partial.uff", record(rsp=(3, 2), ref=(6, 2)), record(rsp=(6, 3), ref=(6, 2)),
                 record(rsp=(3, 2), ref=(6, 3)))
    with pytest.raises(UFFError, match=r"2 outputs × 2 inputs, 3 FRFs.*missing response / reference 6:uz / 6:uz$"):
        read_uff(path)


def test_abscissa_order_is_checked(tmp_path):
    reversed_ = write(tmp_path / "rev.uff", record(x=FREQS[::-1]))
    with pytest.raises(UFFError, match=r"rev\.uff, dataset 0: abscissa is decreasing \(200 → 5 Hz\)"):
        read_uff(reversed_)
    x = FREQS.copy()
    x[3] = x[2]
    repeated = write(tmp_path / "rep.uff", record(x=x))
    with pytest.raises(UFFError, match=r"not strictly increasing: line 3 is 40.4545 Hz after 40.4545 Hz at line 2"):
        read_uff(repeated)


@pytest.mark.parametrize("binary", [1, 0])
def test_an_exact_zero_is_refused_naming_file_frf_and_line(tmp_path, binary):
    data = values()
    data[2] = 0.0
    path = write(tmp_path / "zero.uff", record(data=data, binary=binary))
    with pytest.raises(UFFError, match=r"zero\.uff, dataset 0 \(FRF 3:uy / 6:uy\): value exactly 0 at line 2 "
                                       r"\(40\.4545 Hz\)"):
        read_uff(path)


def test_files_without_frfs_say_which_function_types_they_hold(tmp_path):
    t = np.linspace(0.0, 1.0, 12)
    path = write(tmp_path / "time.uff",
                 record(rsp=(3, 0), ref=(6, 0), func_type=1, code=12, ord_data_type=4, x=t, data=np.ones(12),
                        abscissa_spec_data_type=17),
                 record(rsp=(3, 2), ref=(3, 2), func_type=9, code=12, ord_data_type=4, data=np.ones(12)))
    with pytest.raises(UFFError, match=r"dataset types found: \[58\]; its dataset 58 records hold function types "
                                       r"1 \(time response\) ×1, 9 \(power spectral density\) ×1"):
        read_uff(path)
    # among FRFs they are skipped and listed
    mixed = write(tmp_path / "mixed.uff", record(), record(rsp=(3, 0), ref=(6, 0), func_type=1, ord_data_type=4,
                                                           x=t, data=np.ones(12)))
    measured = read_uff(mixed)
    assert measured.frf.shape == (12, 1, 1) and "function type 1 (time response)" in measured.meta["skipped"][0]
    scalar = write(tmp_path / "scalar.uff", record(rsp=(3, 0)))
    with pytest.raises(UFFError, match=r"response direction 0 \(scalar\)"):
        read_uff(scalar)


def test_pyuff_errors_become_uff_errors_naming_the_file(tmp_path):
    path = write(tmp_path / "broken.uff", record(binary=0))
    lines = path.read_text().splitlines()
    lines[-3] = "garbage " * 6
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(UFFError, match=r"broken\.uff.*(pyuff cannot read|not a readable UFF)"):
        read_uff(path)
