"""Monitoring from the TOML spec and the CLI alone, and the sealed monitor file, on a structure that is not the truss.

The structure is the clamped spring chain of ``tests/test_monitor.py``, given to frfdd as a matrices
file with a ``spring`` tag.  Its measured sets are the direct modal solve (:func:`frfdd.frf`) of the
as-built chain with seeded noise, written as UFF: independent of the variant engine the monitor is
built on.  ``frfdd monitor fit`` fits the baseline and saves the monitor; ``frfdd detect --monitor``
locates each later set; the file round-trips exactly and refuses every tampered entry and a changed
model.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from frfdd.cli import main
from frfdd.dynamics import FRF
from frfdd.errors import MonitorFileError
from frfdd.io import save_matrices, write_uff
from frfdd.io.matrices import matrix_model_from_fe
from frfdd.monitor import Monitor, monitor_baseline
from frfdd.variants.spec import training_from_spec
from test_monitor import FREQS, INPUTS, N, OUTPUTS, chain, measured

LOSSES = "0,0.05,0.1,0.15,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9"
TRUTH = 1.0 + 0.05 * np.random.default_rng(3).standard_normal(N)

SPEC = f"""
[catalogue]
structure = "matrices"
model = "chain.npz"
inputs = {json.dumps(INPUTS)}
outputs = {json.dumps(OUTPUTS)}

[scenarios]
each = ["spring"]
stiffness = [0.5]
mass = [1.0]

[damping]
zeta = 0.02

[lines]
n = {FREQS.size}
fmin = {FREQS[0]}
fmax = {FREQS[-1]}

[variability]
modulus_std = 0.002
damping_std = 0.05
noise = 2e-4
false_alarm = 0.01

[[variability.groups]]
target = "spring"
std = 0.05
per_element = true
"""


def _write_set(folder, data) -> None:
    folder.mkdir(parents=True)
    write_uff(FRF(FREQS, data, OUTPUTS, INPUTS, "accelerance"), folder / "set.uff", binary=True)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """The spec, the UFF sets, and ``frfdd monitor fit``'s file."""
    folder = tmp_path_factory.mktemp("monitored")
    save_matrices(matrix_model_from_fe(chain()), folder / "chain.npz")
    (folder / "chain.toml").write_text(SPEC)
    _write_set(folder / "baseline", measured(TRUTH, seed=1))
    for k, seed in enumerate((21, 22, 23)):
        _write_set(folder / "period" / f"retest{k}", measured(TRUTH, seed=seed))
    _write_set(folder / "sets" / "a-healthy", measured(TRUTH, seed=32))
    _write_set(folder / "sets" / "b-k3-40", measured(TRUTH, "k3", 0.4, seed=31))
    _write_set(folder / "sets" / "c-k5-75", measured(TRUTH, "k5", 0.75, seed=33))
    code = main(["monitor", "fit", str(folder / "chain.toml"), "--baseline", str(folder / "baseline"), "--period",
                 str(folder / "period"), "-o", str(folder / "chain_monitor.npz"), "--retests", "20",
                 "--losses", LOSSES])
    assert code == 0
    return folder


def test_the_cli_fits_the_baseline_and_locates_each_later_set(fitted, capsys):
    capsys.readouterr()
    assert main(["detect", "--monitor", str(fitted / "chain_monitor.npz"), "--batch", str(fitted / "sets"),
                 "--csv", str(fitted / "located.csv")]) == 0
    out = capsys.readouterr().out
    assert "set a-healthy: no change" in out and "set b-k3-40: damaged — k3" in out
    rows = {r["set"]: r for r in csv.DictReader(open(fitted / "located.csv"))}
    assert rows["a-healthy"]["state"] == "no change" and rows["a-healthy"]["member"] == ""
    assert rows["b-k3-40"]["member"] == "k3" and float(rows["b-k3-40"]["severity"]) == pytest.approx(0.4, abs=0.02)
    assert float(rows["b-k3-40"]["severity low"]) <= 0.4 <= float(rows["b-k3-40"]["severity high"])
    assert float(rows["b-k3-40"]["change statistic"]) > float(rows["b-k3-40"]["change threshold"])
    assert rows["c-k5-75"]["member"] == "k5" and float(rows["c-k5-75"]["severity"]) == pytest.approx(0.75, abs=0.03)


def test_the_file_is_the_monitor_python_makes_from_the_same_inputs(fitted):
    loaded = Monitor.load(fitted / "chain_monitor.npz")
    engine = training_from_spec(fitted / "chain.toml").engine
    period = np.stack([measured(TRUTH, seed=s) for s in (21, 22, 23)])
    made = monitor_baseline(engine, measured(TRUTH, seed=1), [f"k{i}" for i in range(1, N + 1)], period=period,
                            retests=20, false_alarm=0.01, losses=[float(x) for x in LOSSES.split(",")])
    assert loaded.members == made.members and loaded.pairs == made.pairs
    assert loaded.locator.change_threshold == made.locator.change_threshold
    np.testing.assert_array_equal(loaded.fit.values, made.fit.values)
    np.testing.assert_array_equal(loaded.changes.change, made.changes.change)
    test = measured(TRUTH, "k2", 0.25, seed=41)
    a, b = loaded.locate(test), made.locate(test)
    assert (a.state, a.member, a.group) == (b.state, b.member, b.group) == ("damaged", "k2", a.group)
    assert (a.severity, a.severity_std, a.change_statistic) == (b.severity, b.severity_std, b.change_statistic)


def test_the_seal_refuses_every_tampered_entry(fitted, tmp_path):
    source = fitted / "chain_monitor.npz"
    with np.load(source, allow_pickle=False) as archive:
        entries = {k: archive[k] for k in archive.files}
    for name in sorted(set(entries) - {"manifest", "seal", "format", "version"}):
        changed = dict(entries)
        value = entries[name]
        changed[name] = np.array(str(value) + " ") if value.dtype.kind == "U" else value * 1.0001 + 1e-9
        path = tmp_path / f"{name}.npz"
        np.savez(path, **changed)
        with pytest.raises(MonitorFileError, match=f"changed: {name}"):
            Monitor.load(path)
    added = dict(entries, extra=np.zeros(2))
    np.savez(tmp_path / "added.npz", **added)
    with pytest.raises(MonitorFileError, match="added: extra"):
        Monitor.load(tmp_path / "added.npz")
    (tmp_path / "cut.npz").write_bytes(source.read_bytes()[:500])
    with pytest.raises(MonitorFileError, match="not a monitor file"):
        Monitor.load(tmp_path / "cut.npz")


def test_a_changed_or_missing_model_is_refused(fitted, tmp_path):
    for name in ("chain.toml", "chain_monitor.npz"):
        (tmp_path / name).write_bytes((fitted / name).read_bytes())
    softer = np.ones(N)
    softer[1] = 0.9  # another model in the spec's matrices file: the fitted baseline no longer holds
    save_matrices(matrix_model_from_fe(chain(softer)), tmp_path / "chain.npz")
    with pytest.raises(MonitorFileError, match="no longer gives the fitted baseline"):
        Monitor.load(tmp_path / "chain_monitor.npz")
    (tmp_path / "chain.toml").unlink()
    with pytest.raises(MonitorFileError, match="'chain.toml'.*is not there"):
        Monitor.load(tmp_path / "chain_monitor.npz")


def _refused(argv, capsys) -> tuple[int, str]:
    """The exit status and stderr of a refused command (a usage error raises, any other returns 2)."""
    try:
        code = main(argv)
    except SystemExit as stop:
        code = stop.code
    return code, capsys.readouterr().err


def test_bad_commands_are_refused_before_any_work(fitted, tmp_path, capsys):
    spec, baseline = str(fitted / "chain.toml"), str(fitted / "baseline")
    fit = ["monitor", "fit", spec, "--baseline", baseline, "-o", str(tmp_path / "m.npz")]
    for extra, message in ((["--members", "k9"], "k9"), (["--losses", "0,0.5,2,3"], "up to 1"),
                           (["--losses", "0,a"], "--losses"), (["--false-alarm", "0.7"], "--false-alarm"),
                           (["--period", str(tmp_path / "none")], "none"), (["--frfs", "6:ux/2:ux"], "6:ux")):
        code, err = _refused(fit + extra, capsys)
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    code, err = _refused(["monitor", "fit", spec, "--baseline", baseline, "-o", str(tmp_path)], capsys)
    assert code == 2 and "must name a file" in err
    assert not (tmp_path / "m.npz").exists()
    code, err = _refused(["detect", "--monitor", str(tmp_path / "nope.npz"), "--measured", baseline], capsys)
    assert code == 2 and "no such monitor file" in err
    code, err = _refused(["detect", "--monitor", str(fitted / "chain_monitor.npz"), "--baseline", baseline,
                          "--measured", baseline], capsys)
    assert code == 2 and "holds its baseline" in err
