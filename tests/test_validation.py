"""Nothing wrong gets through: every malformed spec file or command line is refused up front.

Each case is one malformed input and the fragment of the one-line message it must give.
Spec files are variants of ``catalogues/fte.toml`` written into ``tmp_path``; command lines
go through :func:`frfdd.cli.main`.  Nothing here builds a catalogue or runs a study.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from frfdd.catalogue import CatalogueError, load_spec
from frfdd.catalogue.spec import SPEC_FIELDS, SpecError, check_spec
from frfdd.cli import UsageExit, _build_parser, main
from frfdd.errors import FrfddError

FTE_TOML = Path(__file__).parent.parent / "catalogues" / "fte.toml"


def fte_text() -> str:
    return FTE_TOML.read_text()


def variant(*edits: tuple[str, str]) -> str:
    """``catalogues/fte.toml`` with each ``(old, new)`` replaced once (``old`` must be there)."""
    text = fte_text()
    for old, new in edits:
        assert old in text, f"{old!r} is not in catalogues/fte.toml"
        text = text.replace(old, new, 1)
    return text


def add(section: str, line: str) -> tuple[str, str]:
    """An edit that adds ``line`` at the top of ``[section]``."""
    return f"[{section}]\n", f"[{section}]\n{line}\n"


# ------------------------------------------------------------------ malformed spec files
# (id, the file's text, the fragment of the message)
SPEC_CASES: list[tuple[str, str, str]] = [
    # [catalogue]
    ("unknown-key-n_job", variant(("n_jobs = 2", "n_job = 4")), "unknown key 'n_job' (did you mean 'n_jobs'?)"),
    ("unknown-key-lists-valid", variant(("n_jobs = 2", "n_job = 4")), "valid keys: structure, name, output"),
    ("unknown-key-threads", variant(add("catalogue", "threads = 2")), "[catalogue] unknown key 'threads'"),
    ("subtable-in-catalogue", fte_text() + "\n[catalogue.extra]\nx = 1\n", "[catalogue] unknown key 'extra'"),
    ("n_jobs-zero", variant(("n_jobs = 2", "n_jobs = 0")), "n_jobs = 0: must be an integer >= 1"),
    ("n_jobs-negative", variant(("n_jobs = 2", "n_jobs = -2")), "n_jobs = -2: must be an integer >= 1"),
    ("n_jobs-float", variant(("n_jobs = 2", "n_jobs = 2.0")), "n_jobs = 2.0: must be an integer >= 1 or \"auto\", not a float"),
    ("n_jobs-string", variant(("n_jobs = 2", 'n_jobs = "2"')), 'n_jobs = "2": must be an integer >= 1 or "auto", not "2"'),
    ("n_jobs-boolean", variant(("n_jobs = 2", "n_jobs = true")), "must be an integer >= 1 or \"auto\", not a boolean"),
    ("n_jobs-auto-typo", variant(("n_jobs = 2", 'n_jobs = "Auto"')), 'n_jobs = "Auto": must be an integer >= 1 or "auto"'),
    ("batch_size-zero", variant(("batch_size = 8", "batch_size = 0")), "batch_size = 0: must be an integer >= 1"),
    ("batch_size-float", variant(("batch_size = 8", "batch_size = 1.5")), "batch_size = 1.5: must be an integer"),
    ("batch_size-string", variant(("batch_size = 8", 'batch_size = "8"')), "not a string"),
    ("batch_size-array", variant(("batch_size = 8", "batch_size = [8]")), "batch_size = [8]: must be an integer >= 1, "
                                                                           "not an array"),
    ("quantity-unknown", variant(('quantity = "accelerance"', 'quantity = "velocity"')),
     "quantity = \"velocity\": not supported; supported: 'receptance', 'mobility', 'accelerance'"),
    ("quantity-case", variant(('quantity = "accelerance"', 'quantity = "Accelerance"')),
     "quantity = \"Accelerance\": not supported"),
    ("quantity-number", variant(('quantity = "accelerance"', "quantity = 2")),
     "quantity = 2: must be a string; supported: 'receptance'"),
    ("method-unknown", variant(('method = "woodbury"', 'method = "fast"')), "supported: 'woodbury', 'resolve'"),
    ("method-empty", variant(('method = "woodbury"', 'method = ""')), 'method = "": not supported'),
    ("backend-unknown", variant(add("catalogue", 'backend = "threads"')), "supported: 'loky', 'dask'"),
    ("scheduler-without-dask", variant(add("catalogue", 'scheduler = "tcp://127.0.0.1:8786"')),
     "scheduler is only used with backend = 'dask'"),
    ("scheduler-number", variant(add("catalogue", "backend = \"dask\"\nscheduler = 8786")),
     "scheduler = 8786: must be a non-empty string, not an integer"),
    ("structure-unknown", variant(('structure = "fte"', 'structure = "bridge"')), "supported: 'fte'"),
    ("structure-missing", variant(('structure = "fte"\n', "")), "[catalogue] structure is missing"),
    ("structure-number", variant(('structure = "fte"', "structure = 1")), "structure = 1: must be a string"),
    ("name-empty", variant(('name = "fte-initial"', 'name = ""')), 'name = "": must be a non-empty string'),
    ("name-number", variant(('name = "fte-initial"', "name = 3")), "must be a non-empty string, not an integer"),
    ("output-empty", variant(('output = "fte.h5"', 'output = "  "')), "must be a non-empty string"),
    ("output-number", variant(('output = "fte.h5"', "output = 5")), "output = 5: must be a non-empty string"),
    ("output-folder", variant(('output = "fte.h5"', 'output = "."')), "is a folder; it must name a file"),
    # [parameters]
    ("E_L-zero", variant(("E_L = 70e9", "E_L = 0")), "[parameters] E_L = 0: must be a finite number > 0"),
    ("E_L-negative", variant(("E_L = 70e9", "E_L = -70e9")), "E_L = -70000000000.0: must be a finite number > 0"),
    ("E_L-nan", variant(("E_L = 70e9", "E_L = nan")), "E_L = nan: must be a finite number > 0"),
    ("E_L-inf", variant(("E_L = 70e9", "E_L = inf")), "E_L = inf: must be a finite number > 0"),
    ("E_L-string", variant(("E_L = 70e9", 'E_L = "70e9"')), "must be a finite number > 0, not a string"),
    ("d_K-boolean", variant(("d_K = 0.051", "d_K = true")), "d_K = true: must be a finite number > 0, not a boolean"),
    ("I_batt-array", variant(("I_batt = 0.12e-8", "I_batt = [1e-9]")), "not an array"),
    ("parameter-unknown", variant(("E_L = 70e9", "E = 70e9")), "[parameters] unknown key 'E'"),
    ("parameter-unknown-lists-valid", variant(add("parameters", "d_X = 0.01")),
     "valid keys: E_L, I_batt, d_K, d_B, d_RB, d_TP, d_MP, d_L, d_M"),
    ("parameter-typo", variant(add("parameters", "d_TB = 0.01")), "unknown key 'd_TB' (did you mean"),
    # [damping]
    ("zeta-negative", variant(("zeta = [0.012, 0.010, 0.008, 0.009, 0.011, 0.007, 0.010, 0.008, 0.012, 0.009, 0.010]",
                               "zeta = -0.01")), "zeta = -0.01: must be a finite number >= 0 and < 1"),
    ("zeta-one", variant(("zeta = [0.012,", "zeta = 1.0 #")), "zeta = 1.0: must be a finite number >= 0 and < 1"),
    ("zeta-percent", variant(("zeta = [0.012,", "zeta = 5 #")), "zeta = 5: must be a finite number >= 0 and < 1"),
    ("zeta-nan", variant(("zeta = [0.012,", "zeta = nan #")), "zeta = nan: must be a finite number"),
    ("zeta-string", variant(("zeta = [0.012,", 'zeta = "0.01" #')), "not a string"),
    ("zeta-boolean", variant(("zeta = [0.012,", "zeta = false #")), "zeta = false: must be a finite number >= 0 and "
                                                                    "< 1, not a boolean"),
    ("zeta-empty", variant(("zeta = [0.012,", "zeta = [] #")), "zeta = []: must be a ratio"),
    ("zeta-item-negative", variant(("zeta = [0.012, 0.010", "zeta = [0.012, -0.02")),
     "item 2 (-0.02) must be a finite number >= 0 and < 1"),
    ("zeta-item-string", variant(("zeta = [0.012, 0.010", 'zeta = [0.012, "x"')), 'item 2 ("x") must be a finite '
                                                                                  'number >= 0 and < 1, not a string'),
    ("zeta-nested", variant(("zeta = [0.012, 0.010", "zeta = [[0.012], 0.010")), "item 1 ([0.012])"),
    ("zeta-item-inf", variant(("zeta = [0.012,", "zeta = [inf,")), "item 1 (inf) must be a finite number"),
    ("default-negative", variant(("default = 0.01", "default = -1")), "default = -1: must be a finite number >= 0"),
    ("default-too-big", variant(("default = 0.01", "default = 1.5")), "default = 1.5: must be a finite number >= 0 "
                                                                      "and < 1"),
    ("default-string", variant(("default = 0.01", 'default = "0.01"')), "not a string"),
    ("damping-unknown-key", variant(add("damping", "ratio = 0.01")), "[damping] unknown key 'ratio'"),
    # [lines]
    ("n-zero", variant(("n = 400", "n = 0")), "[lines] n = 0: must be an integer >= 1"),
    ("n-negative", variant(("n = 400", "n = -5")), "n = -5: must be an integer >= 1"),
    ("n-float", variant(("n = 400", "n = 400.0")), "n = 400.0: must be an integer >= 1, not a float"),
    ("n-string", variant(("n = 400", 'n = "400"')), 'n = "400": must be an integer >= 1, not a string'),
    ("fmin-zero", variant(("fmin = 2.0", "fmin = 0")), "fmin = 0: must be a finite number > 0"),
    ("fmin-negative", variant(("fmin = 2.0", "fmin = -2.0")), "fmin = -2.0: must be a finite number > 0"),
    ("fmin-nan", variant(("fmin = 2.0", "fmin = nan")), "fmin = nan: must be a finite number > 0"),
    ("fmax-inf", variant(("fmax = 56.0", "fmax = inf")), "fmax = inf: must be a finite number > 0"),
    ("fmax-string", variant(("fmax = 56.0", 'fmax = "56"')), 'fmax = "56": must be a finite number > 0, not a string'),
    ("fmin-above-fmax", variant(("fmin = 2.0", "fmin = 60.0")), "fmin (60.0) must be below fmax (56.0)"),
    ("fmin-equals-fmax", variant(("fmax = 56.0", "fmax = 2.0")), "fmin (2.0) must be below fmax (2.0)"),
    ("lines-unknown-key", variant(add("lines", "step = 1")), "[lines] unknown key 'step'"),
    ("lines-unknown-key-lists-valid", variant(add("lines", "nlines = 400")), "valid keys: n, fmin, fmax"),
    # sections
    ("section-typo", variant(("[lines]", "[line]")), "unknown section 'line' (did you mean 'lines'?)"),
    ("section-lists-valid", variant(("[lines]", "[frequencies]")),
     "valid sections: catalogue, damping, lines, variability, parameters"),
    ("top-level-key", "version = 1\n" + fte_text(), "unknown section 'version'"),
    ("catalogue-missing", variant(("[catalogue]\n", "[catalogue_]\n")), "the section [catalogue] is missing"),
    ("section-not-a-table", "lines = 3\n" + variant(("[lines]\nn = 400\nfmin = 2.0\nfmax = 56.0\n", "")),
     "lines = 3: must be a table ([lines]), not an integer"),
    ("empty-file", "", "the section [catalogue] is missing"),
    # the file itself
    ("not-toml", variant(("n = 400", "n = ")), "is not valid TOML"),
    ("duplicate-key", variant(("n = 400", "n = 400\nn = 300")), "is not valid TOML"),
    ("unquoted-string", variant(('method = "woodbury"', "method = woodbury")), "is not valid TOML"),
    # several problems at once are all named
    ("two-problems-first", variant(("n_jobs = 2", "n_jobs = 0"), ("n = 400", "n = 0")), "n_jobs = 0"),
    ("two-problems-second", variant(("n_jobs = 2", "n_jobs = 0"), ("n = 400", "n = 0")), "[lines] n = 0"),
]


def write_spec(folder: Path, text: str, name: str = "spec.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, fragment", [c[1:] for c in SPEC_CASES], ids=[c[0] for c in SPEC_CASES])
def test_malformed_spec_is_refused_by_load_spec(tmp_path, text, fragment):
    path = write_spec(tmp_path, text)
    with pytest.raises(SpecError) as refused:
        load_spec(path)
    message = str(refused.value)
    assert fragment in message
    assert str(path) in message and "\n" not in message.strip()
    assert isinstance(refused.value, CatalogueError) and isinstance(refused.value, FrfddError)
    assert isinstance(refused.value, ValueError)


@pytest.mark.parametrize("text, fragment", [c[1:] for c in SPEC_CASES], ids=[c[0] for c in SPEC_CASES])
def test_malformed_spec_makes_no_file(tmp_path, capsys, text, fragment):
    """``frfdd catalogue build`` refuses the spec in one line and leaves the folder as it was."""
    path = write_spec(tmp_path, text)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["catalogue", "build", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("frfdd: ") and fragment in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no NAME.partial, no NAME.h5
    out = tmp_path / "out"
    assert main(["catalogue", "build", str(path), "--output", str(out / "cat.h5")]) == 2
    assert not out.exists()


def test_unreadable_spec_files_are_named(tmp_path):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe[catalogue]\n")
    cases = [(tmp_path / "missing.toml", "does not exist"), (tmp_path, "is a folder, not a TOML file"),
             (binary, "it is not UTF-8 text")]
    for path, fragment in cases:
        with pytest.raises(SpecError, match=fragment) as refused:
            load_spec(path)
        assert str(path) in str(refused.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["binary.toml"]


def test_check_spec_rules_are_one_table():
    """Every key of every section has a field; the documented example keys are all in it."""
    from frfdd.catalogue.spec import structure_fields

    assert set(SPEC_FIELDS) == {"catalogue", "damping", "lines", "variability"}
    assert set(structure_fields("fte")) == {"catalogue", "damping", "lines", "variability", "parameters"}
    assert set(structure_fields("matrices")) == {"catalogue", "damping", "lines", "variability", "scenarios"}
    assert set(structure_fields("nbay")) == {"catalogue", "damping", "lines", "variability", "nbay", "parameters"}
    assert set(structure_fields("python")) == {"catalogue", "damping", "lines", "variability", "python", "scenarios"}
    assert {"structure", "n_jobs", "batch_size", "quantity", "method", "backend"} <= set(SPEC_FIELDS["catalogue"])
    values = check_spec({"catalogue": {"structure": "fte"}})
    assert values["catalogue"]["n_jobs"] == 1 and values["catalogue"]["quantity"] == "accelerance"
    assert values["lines"] == {"n": 400, "fmin": None, "fmax": None}  # the structure decides (truss: 2–56 Hz)
    assert values["damping"] == {"zeta": 0.01, "default": None}


# ------------------------------------------------------------------ valid spec files still load
def test_the_shipped_spec_loads():
    spec, output, options = load_spec(FTE_TOML)
    assert spec.name == "fte-initial" and spec.quantity == "accelerance" and spec.method == "woodbury"
    assert output == FTE_TOML.parent / "fte.h5"
    assert options == {"n_jobs": 2, "batch_size": 8, "backend": "loky", "scheduler": None}
    assert spec.freqs.size == 400 and spec.freqs[0] == 2.0 and spec.freqs[-1] == 56.0
    assert spec.damping.default == 0.01 and len(spec.damping.zeta) == 11
    assert spec.model.params.E_L == 70e9 and len(spec.cases) == 113


def test_other_valid_specs_load(tmp_path):
    path = write_spec(tmp_path, variant(('quantity = "accelerance"', 'quantity = "receptance"'),
                                        ('method = "woodbury"', 'method = "resolve"'),
                                        ("zeta = [0.012,", "zeta = 0.02 #"), ("fmin = 2.0", "fmin = 3"),
                                        add("catalogue", 'backend = "dask"\nscheduler = "tcp://127.0.0.1:8786"')))
    spec, output, options = load_spec(path)
    assert spec.quantity == "receptance" and spec.method == "resolve" and spec.damping.zeta == 0.02
    assert spec.freqs[0] == 3.0 and options["backend"] == "dask" and options["scheduler"] == "tcp://127.0.0.1:8786"
    minimal = write_spec(tmp_path, '[catalogue]\nstructure = "fte"\n', "minimal.toml")
    spec, output, options = load_spec(minimal)
    assert spec.name == "minimal" and output == tmp_path / "minimal.h5" and options["n_jobs"] == 1
    assert spec.freqs.size == 400 and spec.damping.zeta == 0.01
    assert sorted(p.name for p in tmp_path.iterdir()) == ["minimal.toml", "spec.toml"]


# ------------------------------------------------------------------ malformed command lines
SPEC = "{spec}"  # replaced by a valid spec file in tmp_path
# (id, argv, the fragment of the message)
CLI_CASES: list[tuple[str, list[str], str]] = [
    ("sets-zero", ["study", "fte", "--sets", "0"], "argument --sets: must be an integer >= 1, got 0"),
    ("sets-negative", ["study", "fte", "--sets", "-3"], "argument --sets: must be an integer >= 1, got -3"),
    ("sets-word", ["study", "fte", "--sets", "many"], "argument --sets: must be an integer >= 1, got 'many'"),
    ("sets-float", ["study", "fte", "--sets", "1.5"], "argument --sets: must be an integer >= 1, got '1.5'"),
    ("study-n-jobs-zero", ["study", "fte", "--n-jobs", "0"], "argument --n-jobs: must be an integer >= 1"),
    ("test-seed-negative", ["study", "fte", "--test-seed", "-1"], "argument --test-seed: must be an integer >= 0"),
    ("test-seed-word", ["study", "fte", "--test-seed", "abc"], "argument --test-seed: must be an integer >= 0, "
                                                               "got 'abc'"),
    ("fte-seed-negative", ["study", "fte", "--seed", "-1"], "argument --seed: must be an integer >= 0, got -1"),
    ("noise-negative", ["study", "fte", "--noise", "-0.1"], "argument --noise: must be a finite number >= 0"),
    ("noise-nan", ["study", "fte", "--noise", "nan"], "argument --noise: must be a finite number >= 0, got 'nan'"),
    ("noise-inf", ["study", "fte-update", "--noise", "inf"], "argument --noise: must be a finite number >= 0"),
    ("noise-word", ["study", "fte-update", "--noise", "low"], "argument --noise: must be a finite number >= 0, "
                                                              "got 'low'"),
    ("n-avg-zero", ["study", "fte-update", "--n-avg", "0"], "argument --n-avg: must be an integer >= 1"),
    ("as-built-unknown", ["study", "fte-update", "--as-built", "E_X=1"],
     "argument --as-built: unknown parameter 'E_X'; valid names: E_L, I_batt, d_K"),
    ("as-built-no-value", ["study", "fte-update", "--as-built", "E_L"], "argument --as-built: takes NAME=VALUE"),
    ("as-built-word", ["study", "fte", "--as-built", "E_L=high"], "E_L: the value must be a finite number > 0"),
    ("as-built-negative", ["study", "fte", "--as-built", "E_L=-5e9"], "got '-5e9'"),
    ("as-built-zero", ["study", "fte-update", "--as-built", "d_K=0"], "d_K: the value must be a finite number > 0"),
    ("z24-seed-negative", ["study", "z24", "--seed", "-1"], "argument --seed: must be an integer >= 0"),
    ("z24-seed-float", ["study", "z24", "--seed", "1.5"], "argument --seed: must be an integer >= 0, got '1.5'"),
    ("z24-set-unknown", ["study", "z24", "--output", "{tmp}/z24", "--set", "shape_wieght=0.2"],
     "--set shape_wieght: no setting 'shape_wieght' (known: bending_loss"),
    ("z24-set-bad-value", ["study", "z24", "--output", "{tmp}/z24", "--set", "max_iter=many"], "--set max_iter:"),
    ("fte-set-unknown", ["study", "fte", "--output", "{tmp}/fte", "--set", "detection.foo=1"], "no setting 'foo'"),
    ("fte-set-section", ["study", "fte", "--output", "{tmp}/fte", "--set", "plot.x=1"],
     "section must be rig, update or detection"),
    ("fte-set-no-dot", ["study", "fte", "--output", "{tmp}/fte", "--set", "detection"], "SECTION.NAME=VALUE"),
    ("build-n-jobs-zero", ["catalogue", "build", SPEC, "--n-jobs", "0"], "argument --n-jobs: must be an integer >= 1"),
    ("build-batch-size-zero", ["catalogue", "build", SPEC, "--batch-size", "0"],
     "argument --batch-size: must be an integer >= 1, got 0"),
    ("build-batch-size-word", ["catalogue", "build", SPEC, "--batch-size", "big"], "argument --batch-size:"),
    ("build-method", ["catalogue", "build", SPEC, "--method", "fast"], "argument --method: invalid choice: 'fast'"),
    ("build-backend", ["catalogue", "build", SPEC, "--backend", "threads"], "invalid choice: 'threads'"),
    ("build-scheduler-without-dask", ["catalogue", "build", SPEC, "--scheduler", "tcp://127.0.0.1:8786"],
     "--scheduler 'tcp://127.0.0.1:8786' is only used with --backend dask"),
    ("build-output-folder", ["catalogue", "build", SPEC, "--output", "{tmp}"], "is a folder; it must name the "
                                                                               "catalogue file"),
    ("build-no-spec", ["catalogue", "build"], "the following arguments are required: spec"),
    ("detect-top-zero", ["detect", "--catalogue", "c.h5", "--measured", "m", "--top", "0"],
     "argument --top: must be an integer >= 1, got 0"),
    ("detect-top-word", ["detect", "--catalogue", "c.h5", "--measured", "m", "--top", "all"], "argument --top:"),
    ("detect-no-catalogue", ["detect", "--measured", "m"], "one of the arguments --catalogue --detector --monitor is required"),
    ("threads-zero", ["--threads", "0", "info"], "argument --threads: must be an integer >= 1, got 0"),
    ("unknown-command", ["bogus"], "invalid choice: 'bogus'"),
    ("unknown-option", ["study", "fte", "--bogus"], "unrecognized arguments: --bogus"),
    ("unknown-option-first", ["detect", "--bogus"], "unrecognized arguments: --bogus"),
]


@pytest.fixture
def valid_spec(tmp_path: Path) -> Path:
    return write_spec(tmp_path, fte_text())


@pytest.mark.parametrize("argv, fragment", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_malformed_command_line_is_refused_in_one_line(tmp_path, valid_spec, capsys, argv, fragment):
    argv = [a.replace("{spec}", str(valid_spec)).replace("{tmp}", str(tmp_path)) for a in argv]
    with pytest.raises(SystemExit) as refused:
        main(argv)
    assert refused.value.code == 2 and isinstance(refused.value, UsageExit)
    assert fragment in str(refused.value)
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert captured.err.startswith("frfdd: ") and fragment in captured.err
    assert sorted(p.name for p in tmp_path.iterdir()) == [valid_spec.name]  # no work, no file


def test_command_errors_print_one_line_and_exit_2(monkeypatch, capsys):
    import frfdd.cli

    def refuse(args, parser):
        raise FrfddError("the setting x = 3 is not valid;\nvalid: 1, 2")

    monkeypatch.setattr(frfdd.cli, "_run", refuse)
    assert main(["info"]) == 2
    assert capsys.readouterr().err == "frfdd: the setting x = 3 is not valid; valid: 1, 2\n"


def test_valid_command_line_values_are_parsed():
    parser = _build_parser()
    args = parser.parse_args(["study", "fte", "--sets", "1", "--n-jobs", "2", "--test-seed", "0", "--seed", "0",
                              "--noise", "0", "--n-avg", "1", "--as-built", "E_L=55e9", "--as-built", "d_TP = 0.08"])
    assert (args.sets, args.n_jobs, args.test_seed, args.seed, args.noise, args.n_avg) == (1, 2, 0, 0, 0.0, 1)
    assert args.as_built == [("E_L", 55e9), ("d_TP", 0.08)]
    args = parser.parse_args(["catalogue", "build", "x.toml", "--n-jobs", "3", "--batch-size", "4"])
    assert (args.n_jobs, args.batch_size) == (3, 4)
    assert parser.parse_args(["detect", "--catalogue", "c", "--measured", "m", "--top", "1"]).top == 1


def test_python_dash_m_runs_the_command():
    run = subprocess.run([sys.executable, "-m", "frfdd", "--version"], capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0 and run.stdout.startswith("frfdd ")
    run = subprocess.run([sys.executable, "-m", "frfdd", "study", "fte", "--sets", "0"], capture_output=True,
                         text=True, timeout=60, check=False)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr == "frfdd: argument --sets: must be an integer >= 1, got 0 (see 'frfdd study fte --help')\n"
    imported = subprocess.run([sys.executable, "-c", "import frfdd, frfdd.cli"], capture_output=True, text=True,
                              timeout=60, check=False)
    assert imported.returncode == 0 and imported.stdout == "" and imported.stderr == ""
