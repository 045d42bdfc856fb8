"""Raw time data from UFF files (dataset 58, function type 1): round trip, units, refusals, H1 end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_time_data import (
    BAND,
    FORCE_STD,
    FS,
    INPUTS,
    NOISE,
    NPERSEG,
    OUTPUTS,
    exact_accelerance,
    row_error,
    sampled_accelerance,
    simulate,
)

from frfdd.errors import TimeDataError
from frfdd.io import TimeHistories, UFFError, read_uff, read_uff_time, write_uff, write_uff_time
from frfdd.measure import random_error

pyuff = pytest.importorskip("pyuff")

N = 512
G0, LBF = 9.80665, 4.4482216152605


def signals(seed: int = 0, n: int = N, channels: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, channels))


def histories(**change) -> TimeHistories:
    args = dict(forces=signals(1, channels=2), responses=signals(2, channels=3), fs=FS, inputs=["1:ux", "3:rz"],
                outputs=["1:ux", "2:uy", "3:rz"], quantity="accelerance")
    args.update(change)
    return TimeHistories(**args)


def record(node=1, direction=1, data=None, code=12, unit="m/s^2", fs=FS, n=N, start=0.0, binary=1, func_type=1,
           even=True, x=None, **fields) -> dict:
    """A dataset 58 record of one time history (default: an acceleration at 1:ux in m/s²)."""
    x = start + np.arange(n) / fs if x is None else np.asarray(x, dtype=float)
    fields = {"ord_data_type": 4, "abscissa_spec_data_type": 17, "abscissa_axis_units_lab": "s",
              "orddenom_spec_data_type": 0, "ordinate_axis_units_lab": unit, **fields}
    return pyuff.prepare_58(binary=binary, func_type=func_type, rsp_node=node, rsp_dir=direction, ref_node=0,
                            ref_dir=0, ordinate_spec_data_type=code, abscissa_spacing=int(even), x=x,
                            data=signals(node + 10 * abs(direction), n)[:, 0] if data is None else data, **fields)


def force(node=1, direction=1, **kwargs) -> dict:
    return record(node, direction, code=kwargs.pop("code", 13), unit=kwargs.pop("unit", "N"), **kwargs)


def write(path: Path, *records: dict) -> Path:
    pyuff.UFF(str(path)).write_sets(list(records), mode="add")
    return path


@pytest.mark.parametrize("binary", [True, False])
def test_round_trip_keeps_values_units_and_dofs(tmp_path, binary):
    hist = histories()
    path = write_uff_time(hist, tmp_path / "run.uff", binary=binary, node_map={3: 30})
    back = read_uff_time(path, node_map={30: 3})
    assert back.fs == FS and back.n_samples == N and back.quantity == "accelerance"
    assert back.inputs.labels == ["1:ux", "3:rz"] and back.outputs.labels == ["1:ux", "2:uy", "3:rz"]
    if binary:
        np.testing.assert_array_equal(back.forces, hist.forces)
        np.testing.assert_array_equal(back.responses, hist.responses)
    else:  # E20.11: 12 significant digits
        np.testing.assert_allclose(back.forces, hist.forces, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(back.responses, hist.responses, rtol=1e-11, atol=1e-12)
    sets = pyuff.UFF(str(path)).read_sets()
    units = [(s["rsp_node"], s["rsp_dir"], s["func_type"], s["ordinate_spec_data_type"], s["ordinate_axis_units_lab"],
              s["abscissa_axis_units_lab"]) for s in sets]
    assert units == [(1, 1, 1, 13, "N", "s"), (30, 6, 1, 13, "N*m", "s"), (1, 1, 1, 12, "m/s^2", "s"),
                     (2, 2, 1, 12, "m/s^2", "s"), (30, 6, 1, 12, "rad/s^2", "s")]
    assert back.meta["files"] == [str(path)] and back.meta["start_s"] == 0.0 and back.meta["skipped"] == []
    for quantity, unit in (("receptance", "m"), ("mobility", "m/s")):
        q = write_uff_time(histories(quantity=quantity), tmp_path / f"{quantity}.uff", binary=binary)
        assert read_uff_time(q).quantity == quantity
        assert pyuff.UFF(str(q)).read_sets(2)["ordinate_axis_units_lab"] == unit
    with pytest.raises(UFFError, match="exists; pass overwrite=True"):
        write_uff_time(hist, path)


@pytest.mark.parametrize("fs", [1024.0, 51200.0, 2000.0, 44100.0, 12800.0])
def test_sampling_rate_is_recovered_exactly_from_the_six_digit_increment(tmp_path, fs):
    path = write_uff_time(histories(fs=fs), tmp_path / "fs.uff", binary=True)
    assert read_uff_time(path).fs == fs


def test_g_lbf_mm_per_s_and_dataset_164_are_converted_to_si(tmp_path):
    a, f, m = signals(5)[:, 0], signals(6)[:, 0], signals(7)[:, 0]
    path = write(tmp_path / "imperial.uff", force(data=f / LBF, unit="lbf"), record(2, -3, data=a / G0, unit="g"),
                 force(4, 4, data=m / (LBF * 0.0254), unit="lbf*in"))
    back = read_uff_time(path)
    np.testing.assert_allclose(back.forces, np.column_stack([f, m]), rtol=1e-13)
    np.testing.assert_allclose(back.responses[:, 0], -a, rtol=1e-13)  # direction -3: the sign flips
    assert back.inputs.labels == ["1:ux", "4:rx"] and back.outputs.labels == ["2:uz"]
    velocity = write(tmp_path / "v.uff", force(code=0, data=f / 1e3, unit="kN"), record(2, 1, code=0, data=m * 1e3,
                                                                                       unit="mm/s"))
    back = read_uff_time(velocity)
    assert back.quantity == "mobility"
    np.testing.assert_allclose(back.forces[:, 0], f, rtol=1e-13)
    np.testing.assert_allclose(back.responses[:, 0], m, rtol=1e-13)
    units = pyuff.prepare_164(units_code=5, units_description="mm", temp_mode=1, length=1000.0, force=1.0, temp=1.0,
                              temp_offset=273.15)
    mm = write(tmp_path / "mm164.uff", units, force(unit="NONE", data=f), record(2, 1, code=8, unit="NONE",
                                                                                  data=a * 1e3))
    back = read_uff_time(mm)
    assert back.quantity == "receptance"
    np.testing.assert_allclose(back.responses[:, 0], a, rtol=1e-13)
    np.testing.assert_allclose(back.forces[:, 0], f, rtol=1e-13)
    ms = write(tmp_path / "ms.uff", force(abscissa_axis_units_lab="ms", x=np.arange(N) * 2.0),
               record(2, abscissa_axis_units_lab="ms", x=np.arange(N) * 2.0))
    assert read_uff_time(ms).fs == 500.0


def test_other_function_types_are_skipped_and_listed(tmp_path):
    path = write(tmp_path / "mixed.uff", force(), record(2),
                 pyuff.prepare_58(binary=1, func_type=4, rsp_node=2, rsp_dir=1, ref_node=1, ref_dir=1,
                                  ord_data_type=6, abscissa_spacing=0, ordinate_spec_data_type=12,
                                  orddenom_spec_data_type=13, x=np.linspace(1.0, 10.0, 8),
                                  data=np.ones(8, dtype=complex)))
    back = read_uff_time(path)
    assert back.meta["skipped"] == [f"{path}, dataset 2: function type 4 (frequency response function)"]
    assert back.meta["channels"] == {"force 1:ux": f"{path}, dataset 0", "response 2:ux": f"{path}, dataset 1"}
    assert read_uff(path).frf.shape == (8, 1, 1)  # and read_uff skips the time histories
    with pytest.raises(UFFError, match=r"function types 1 \(time response\) ×2 \(time histories are read by "
                                       r"frfdd\.io\.read_uff_time\)"):
        read_uff(write(tmp_path / "time.uff", force(), record(2)))


def test_uneven_abscissa_that_is_uniform_is_accepted(tmp_path):
    path = write(tmp_path / "uneven.uff", force(even=False, start=0.25), record(2, even=False, start=0.25))
    back = read_uff_time(path)
    assert back.fs == FS and back.meta["start_s"] == 0.25


# pyuff writes NaN as 0 and inf as a large number: these ASCII values become "nan" and "inf" in the file
NAN, INF = 12345.0, 54321.0
jitter = np.arange(N) / FS
jitter[100] += 0.05 / FS

REFUSALS = [  # (name, {file: records}, the message)
    ("frequency abscissa", {"a": [force(abscissa_spec_data_type=18), record(2)]},
     r"a\.uff, dataset 0 \(force 1:ux\): abscissa specific data type 18 \(frequency\) is not time \(17\)"),
    ("abscissa in Hz", {"a": [force(), record(2, abscissa_axis_units_lab="Hz")]},
     r"dataset 1 \(response 2:ux\): abscissa unit 'Hz' is not a time unit \(s, ms, us\)"),
    ("uneven spacing", {"a": [force(), record(2, even=False, x=jitter)]},
     r"abscissa is not equally spaced: sample 100 .* 0\.05 steps from .*within 0\.01 of a step"),
    ("decreasing time", {"a": [force(), record(2, even=False, x=1.0 - np.arange(N) / FS)]},
     r"abscissa is not increasing \(1 → 0\.500977 s\)"),
    ("sampling rates differ", {"a": [force(), record(2)], "b": [record(3, fs=2048.0, n=N)]},
     r"channels differ in sampling rate \(1024 Hz: .*a\.uff, dataset 0 \(force 1:ux\), .*; 2048 Hz: .*b\.uff, "
     r"dataset 0 \(response 3:ux\)\)"),
    ("lengths differ", {"a": [force(), record(2, n=N - 1)]},
     r"channels differ in number of samples \(512 samples: .*\(force 1:ux\); 511 samples: .*\(response 2:ux\)"),
    ("starts differ", {"a": [force(), record(2, start=1.0)]}, r"channels differ in start time \(0 s: .*; 1 s: "),
    ("NaN sample", {"a": [force(data=np.r_[1.0, NAN, np.ones(N - 2)], binary=0), record(2)]},
     r"dataset 0 \(force 1:ux\): 1 NaN or infinite samples \(first at sample 1\)"),
    ("infinite sample", {"a": [force(), record(2, data=np.r_[np.ones(N - 1), INF], binary=0)]},
     r"\(response 2:ux\): 1 NaN or infinite samples \(first at sample 511\)"),
    ("duplicate channel", {"a": [force(), record(2)], "b": [record(2)]},
     r"duplicate response 2:ux: in .*a\.uff, dataset 1 .* and in .*b\.uff, dataset 0"),
    ("no force", {"a": [record(1), record(2)]},
     r"no force channel \(ordinate specific data type 13 .*only response 1:ux, response 2:ux; H1 needs"),
    ("no response", {"a": [force(1), force(2)]}, r"no response channel .*only force 1:ux, force 2:ux"),
    ("mixed quantities", {"a": [force(), record(2), record(3, code=11, unit="m/s")]},
     r"responses of different quantities \(accelerance: .*\(response 2:ux\); mobility: .*\(response 3:ux\)"),
    ("scalar response", {"a": [force(), record(2, 0)]},
     r"dataset 1: response direction 0 \(scalar\) in a time history \(a force or response channel needs a direction"),
    ("scalar force", {"a": [force(1, 0), record(2)]}, r"dataset 0: force direction 0 \(scalar\) in a time history"),
    ("unknown unit", {"a": [force(), record(2, code=0, unit="furlong/s")]},
     r"ordinate unit 'furlong/s' is not a unit frfdd can convert; valid: force N, kN, lbf"),
    ("force type, response unit", {"a": [force(unit="g"), record(2)]},
     r"ordinate specific data type 13 \(excitation force\) but unit 'g' is a response \(accelerance\); .*contradicts"),
    ("acceleration type, velocity unit", {"a": [force(), record(2, unit="mm/s")]},
     r"specific data type 12 \(acceleration\) but unit 'mm/s' is a response \(mobility\)"),
    ("response type, force unit", {"a": [force(), record(2, unit="lbf")]},
     r"force 2:ux\): ordinate specific data type 12 \(acceleration\) but unit 'lbf' is a force"),
    ("nothing stated", {"a": [force(), record(2, code=0, unit="NONE")]},
     r"states neither what it measures \(ordinate specific data type 0\) nor a unit label"),
    ("strain channel", {"a": [force(), record(2, code=3, unit="NONE")]},
     r"ordinate specific data type 3 \(strain\) is not excitation force \(13\)"),
    ("angular unit at ux", {"a": [force(), record(2, unit="rad/s^2")]},
     r"unit 'rad/s\^2' is an angular response but the direction is ux, which needs a length"),
    ("force unit at rx", {"a": [force(1, 4), record(2)]},
     r"unit 'N' is a force but the direction is rx, which needs a moment: N\*m"),
    ("a denominator", {"a": [force(), record(2, orddenom_spec_data_type=13, orddenom_axis_units_lab="N")]},
     r"a time history has no denominator, but .* specific data type 13, unit 'N'"),
    ("complex samples", {"a": [force(), record(2, data=np.ones(N, dtype=complex), ord_data_type=6)]},
     r"complex ordinate \(ordinate data type 6\); a time history is real"),
    ("general exponents", {"a": [force(code=1, unit="N", ordinate_len_unit_exp=1), record(2)]},
     r"ordinate of general data type has length/force/temperature exponents \(1, 0, 0\); a force needs \(0, 1, 0\)"),
]


@pytest.mark.parametrize("files, match", [pytest.param(f, m, id=name) for name, f, m in REFUSALS])
def test_bad_time_files_are_refused_naming_file_dataset_and_valid_values(tmp_path, files, match):
    paths = [write(tmp_path / f"{name}.uff", *records) for name, records in files.items()]
    for path in paths:
        text = path.read_bytes()
        for value, word in ((NAN, b"nan"), (INF, b"inf")):
            text = text.replace(b"%.11e" % value, word.rjust(17))
        path.write_bytes(text)
    with pytest.raises(UFFError, match=match):
        read_uff_time(paths)


def test_files_without_time_histories_say_what_they_hold(tmp_path):
    frf = TimeHistories(signals(1), signals(2), FS, inputs=["1:ux"], outputs=["2:ux"]).h1(64).frf
    path = write_uff(frf, tmp_path / "frf.uff", binary=True)
    with pytest.raises(UFFError, match=r"no time history \(dataset 58, function type 1\) in .*frf\.uff'\]; dataset "
                                       r"types found: \[58\]; .*function types 4 \(frequency response function\) ×1 "
                                       r"\(FRFs are read by frfdd\.io\.read_uff\)"):
        read_uff_time(path)
    (tmp_path / "junk.uff").write_text("not a uff file\n")
    with pytest.raises(UFFError, match="junk.uff"):
        read_uff_time(tmp_path / "junk.uff")
    with pytest.raises(UFFError, match="does not exist"):
        read_uff_time(tmp_path / "missing.uff")


@pytest.mark.parametrize("change, error, match", [
    ({"fs": 0.0}, TimeDataError, r"fs \(sampling rate\) must be a finite number of Hz > 0"),
    ({"quantity": "velocity"}, TimeDataError, "quantity must be one of"),
    ({"inputs": ["1:ux"]}, TimeDataError, "inputs has 1 DOF labels but forces has 2 channels"),
    ({"responses": signals(2, n=N - 1, channels=3)}, TimeDataError, "forces have 512 samples but responses 511"),
    ({"forces": np.full((N, 2), np.nan)}, TimeDataError, "forces holds 1024 NaN or infinite samples"),
])
def test_time_histories_check_their_arrays(change, error, match):
    with pytest.raises(error, match=match):
        histories(**change)


def test_h1_takes_only_welch_settings():
    hist = histories()
    with pytest.raises(TimeDataError, match="quantity come from the time histories"):
        hist.h1(64, quantity="mobility")
    with pytest.raises(TimeDataError, match="unknown H1 setting.s. windw; valid: window, overlap"):
        hist.h1(64, windw="hann")
    with pytest.raises(UFFError, match="needs TimeHistories"):
        write_uff_time(np.zeros(3), "x.uff")


def test_simulated_two_input_test_through_uff_time_files_gives_the_exact_frfs(tmp_path):
    """The 3-DOF chain of test_time_data, driven at 1:ux and 3:ux, written as two UFF time files."""
    rng = np.random.default_rng(20240607)
    n = NPERSEG * 41 // 2  # 40 averages with half overlap
    u = rng.standard_normal((n, 2)) * FORCE_STD
    y = simulate(u)
    y = y + NOISE * y.std(axis=0) * rng.standard_normal(y.shape)
    part = [TimeHistories(u[:, :1], y[:, :2], FS, inputs=INPUTS[:1], outputs=OUTPUTS[:2]),
            TimeHistories(u[:, 1:], y[:, 2:], FS, inputs=INPUTS[1:], outputs=OUTPUTS[2:])]
    for k, hist in enumerate(part):
        write_uff_time(hist, tmp_path / f"input{k + 1}.uff", binary=True)
    hist = read_uff_time(tmp_path)
    assert hist.inputs.labels == INPUTS and hist.outputs.labels == OUTPUTS and hist.fs == FS
    np.testing.assert_array_equal(hist.forces, u)  # binary files are exact
    np.testing.assert_array_equal(hist.responses, y)
    est = hist.h1(NPERSEG, band=BAND)
    assert est.n_avg == 40 and est.frf.quantity == "accelerance"
    assert est.meta["files"] == [str(tmp_path / "input1.uff"), str(tmp_path / "input2.uff")]
    H = exact_accelerance(est.freqs)
    g_ff = np.diag(FORCE_STD**2)
    rel = row_error(est.frf.data, H, g_ff)
    hold = row_error(sampled_accelerance(est.freqs), H, g_ff)  # the sampled system differs by the hold
    expected = np.sqrt(2 * len(INPUTS)) * random_error(est.coherence, est.n_avg)
    assert np.all(rel <= 5.0 * expected + 2.0 * hold), float(np.max(rel / (expected + hold)))
    assert 0.6 < np.median(rel / expected) < 1.6
