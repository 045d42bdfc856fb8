"""Cases of the hostile campaign: CLI options, huge counts, mismatched files, interrupts and races."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from hostile_cases import BEAM, BILLION, _reference, changed, same_frfs, toml


def cli_option_cases(Case) -> list:
    group = "cli-options"
    build, detect = ["catalogue", "build", "beam.toml"], ["detect", "--catalogue", "cat.h5", "--measured", "set"]
    train = ["catalogue", "train-detector", "cat.h5", "-o", "d2.npz", "--per-case", "4", "--healthy", "20"]
    table = [("info", ["info"], "ok", None), ("build", build, "ok", None), ("detect", detect, "ok", None),
             ("train-detector", train, "ok", None), ("verify", ["catalogue", "verify", "cat.h5"], "ok", None)]
    for value in ("0", "-5", "x"):
        table += [(f"build --n-jobs {value}", build + ["--n-jobs", value], "refuse", "--n-jobs"),
                  (f"build --batch-size {value}", build + ["--batch-size", value], "refuse", "--batch-size"),
                  (f"--threads {value}", ["--threads", value, "info"], "refuse", "--threads"),
                  (f"detect --top {value}", detect + ["--top", value], "refuse", "--top"),
                  (f"train --per-case {value}", train + ["--per-case", value], "refuse", "--per-case"),
                  (f"train --healthy {value}", train + ["--healthy", value], "refuse", "--healthy")]
    table += [("build --method fast", build + ["--method", "fast"], "refuse", "--method"),
              ("build --backend ray", build + ["--backend", "ray"], "refuse", "--backend"),
              ("build --scheduler without dask", build + ["--scheduler", "tcp://127.0.0.1:1"], "refuse", "scheduler"),
              ("build -o /proc/x.h5 (unwritable)", build + ["-o", "/proc/x.h5"], "refuse", "/proc"),
              ("build -o in a missing folder (made: a control)", build + ["-o", "missing_dir/x.h5"], "ok", None),
              ("build -o a folder", build + ["-o", "set"], "refuse", "set"),
              ("build -o the model file", build + ["-o", "beam.npz"], "refuse", "beam.npz"),
              ("detect --frfs bogus", detect + ["--frfs", "bogus"], "refuse", "bogus"),
              ("detect --frfs on an unknown DOF", detect + ["--frfs", "99:uy/6:uy"], "refuse", "99:uy"),
              ("detect --frfs without a slash", detect + ["--frfs", "3:uy"], "refuse", "3:uy"),
              ("detect --csv a folder", detect + ["--csv", "set"], "refuse", "set"),
              ("detect --csv in a missing folder", detect + ["--csv", "missing_dir/x.csv"], "refuse", "missing_dir"),
              ("detect --csv /proc/x.csv (unwritable)", detect + ["--csv", "/proc/x.csv"], "refuse", "/proc"),
              ("detect --catalogue missing", ["detect", "--catalogue", "nope.h5", "--measured", "set"], "refuse",
               "nope.h5"),
              ("detect without --measured", ["detect", "--catalogue", "cat.h5"], "refuse", "--measured"),
              ("detect --catalogue and --detector", detect + ["--detector", "det.npz"], "refuse", "--detector"),
              ("detect --measured-time --nperseg 0", ["detect", "--catalogue", "cat.h5", "--measured-time", "set",
                                                      "--nperseg", "0"], "refuse", "--nperseg"),
              ("detect --measured-time --overlap 1.5", ["detect", "--catalogue", "cat.h5", "--measured-time", "set",
                                                        "--nperseg", "8", "--overlap", "1.5"], "refuse", "overlap"),
              ("detect --measured-time --window bogus", ["detect", "--catalogue", "cat.h5", "--measured-time", "time",
                                                         "--nperseg", "64", "--window", "bogus"], "refuse", "bogus"),
              ("detect --measured-time --overlap -0.5", ["detect", "--catalogue", "cat.h5", "--measured-time", "time",
                                                         "--nperseg", "64", "--overlap", "-0.5"], "refuse", "overlap"),
              ("detect --measured-time without --nperseg", ["detect", "--catalogue", "cat.h5", "--measured-time",
                                                            "set"], "refuse", "--nperseg"),
              ("train --pairs 0", train + ["--pairs", "0"], "refuse", "--pairs"),
              ("train --noise -1", train + ["--noise", "-1"], "refuse", "noise"),
              ("train --noise nan", train + ["--noise", "nan"], "refuse", "noise"),
              ("train --false-alarm 0", train + ["--false-alarm", "0"], "refuse", "false"),
              ("train --false-alarm 1.5", train + ["--false-alarm", "1.5"], "refuse", "false"),
              ("train --false-alarm nan", train + ["--false-alarm", "nan"], "refuse", "false"),
              ("train --frfs bogus", train + ["--frfs", "bogus"], "refuse", "bogus"),
              ("train --seed -1", train + ["--seed", "-1"], "refuse", "--seed"),
              ("train -o in a missing folder", train[:3] + ["-o", "missing_dir/d.npz"], "refuse", "missing_dir"),
              ("train -o /proc/d.npz (unwritable)", train[:3] + ["-o", "/proc/d.npz"], "refuse", "/proc"),
              ("train -o a folder", train[:3] + ["-o", "set"], "refuse", "set"),
              ("train a missing file", ["catalogue", "train-detector", "nope.h5", "-o", "d2.npz"], "refuse", "nope.h5"),
              ("train a text file", ["catalogue", "train-detector", "user_model.py", "-o", "d2.npz"], "refuse",
               "user_model.py"),
              ("study fte --sets 0", ["study", "fte", "--sets", "0"], "refuse", "--sets"),
              ("study fte --realisations -1", ["study", "fte", "--realisations", "-1"], "refuse", "--realisations"),
              ("study fte --noise -1", ["study", "fte", "--noise", "-1"], "refuse", "--noise"),
              ("study fte --as-built E_L=-1", ["study", "fte", "--as-built", "E_L=-1"], "refuse", "E_L"),
              ("study fte --as-built X=1", ["study", "fte", "--as-built", "X=1"], "refuse", "X"),
              ("study fte --as-built E_L", ["study", "fte", "--as-built", "E_L"], "refuse", "E_L"),
              ("study fte --n-avg 0", ["study", "fte", "--n-avg", "0"], "refuse", "--n-avg"),
              ("study fte --seed -1", ["study", "fte", "--seed", "-1"], "refuse", "--seed"),
              ("study fte --set rig.bogus=1", ["study", "fte", "--set", "rig.bogus=1"], "refuse", "bogus"),
              ("study fte --set detection.false_alarm=2", ["study", "fte", "--set", "detection.false_alarm=2"],
               "refuse", "false_alarm"),
              ("study fte -o /proc/x", ["study", "fte", "--quick", "-o", "/proc/x"], "refuse", "/proc"),
              ("study fte-robustness --sets 0", ["study", "fte-robustness", "--sets", "0"], "refuse", "--sets"),
              ("study fte-robustness --n-jobs 0", ["study", "fte-robustness", "--n-jobs", "0"], "refuse", "--n-jobs"),
              ("study fte-monitor --sets 0", ["study", "fte-monitor", "--sets", "0"], "refuse", "--sets"),
              ("study z24 --seeds -1", ["study", "z24", "--seeds", "-1"], "refuse", "--seeds"),
              ("study z24 --set bogus=1", ["study", "z24", "--set", "bogus=1"], "refuse", "bogus"),
              ("study z24 --set seed=x", ["study", "z24", "--set", "seed=x"], "refuse", "seed"),
              ("an unknown command", ["bogus"], "refuse", "bogus"),
              ("an unknown study", ["study", "bogus"], "refuse", "bogus"),
              ("an unknown option", ["detect", "--bogus"], "refuse", "--bogus"),
              ("an unknown option after a whole command", ["detect", "--catalogue", "cat.h5", "--measured", "set",
                                                           "--bogus"], "refuse", "--bogus"),
              ("catalogue info of a UFF file", ["catalogue", "info", "set/set.uff"], "refuse", "set.uff")]
    return [Case(group, name, "cli", argv, expect=expect, names=names, timeout=60.0) for name, argv, expect, names in table]


def huge_count_cases(Case) -> list:
    group = "huge-counts"

    def spec_with(text):
        return lambda folder: (folder / "huge.toml").write_text(text)

    table = [("study fte --sets 10**9", ["study", "fte", "-o", "out", "--sets", BILLION], None, "--sets", True),
             ("study fte --realisations 10**9", ["study", "fte", "-o", "out", "--realisations", BILLION], None,
              "realisations", False),
             ("study fte-robustness --sets 10**9", ["study", "fte-robustness", "-o", "out", "--sets", BILLION], None,
              "--sets", True),
             ("study z24 --seeds 10**9", ["study", "z24", "-o", "out", "--seeds", BILLION], None, "--seeds", False),
             ("study fte-monitor --realisations 10**9", ["study", "fte-monitor", "-o", "out", "--realisations",
                                                        BILLION], None, "realisations", False),
             ("study fte-monitor --sets 10**9", ["study", "fte-monitor", "-o", "out", "--sets", BILLION], None,
              "sets", False),
             ("[lines] n = 10**9", ["catalogue", "build", "huge.toml"],
              spec_with(toml(changed(BEAM, "lines", "n", BILLION))), "[lines] n", True),
             ("train --per-case 10**9 (.h5)", ["catalogue", "train-detector", "cat.h5", "-o", "d2.npz", "--per-case",
                                               BILLION], None, "--per-case", False),
             ("train --healthy 10**9 (.h5)", ["catalogue", "train-detector", "cat.h5", "-o", "d2.npz", "--healthy",
                                              BILLION], None, "--healthy", False),
             ("train --per-case 10**9 (.toml)", ["catalogue", "train-detector", "variability.toml", "-o", "d2.npz",
                                                 "--per-case", BILLION], None, "--per-case", False),
             ("train --pairs 10**9 (.toml)", ["catalogue", "train-detector", "variability.toml", "-o", "d2.npz",
                                              "--pairs", BILLION], None, "--pairs", False),
             ("train --healthy 10**9 (.toml)", ["catalogue", "train-detector", "variability.toml", "-o", "d2.npz",
                                                "--healthy", BILLION], None, "--healthy", False)]
    out = [Case(group, name, "cli", argv, names=names, prepare=prepare, memory=True, timeout=60.0, quick=quick)
           for name, argv, prepare, names, quick in table]
    out += [Case(group, "batch_size = 10**9 (a control)", "cli", ["catalogue", "build", "huge.toml"], expect="ok",
                 prepare=spec_with(toml(changed(BEAM, "catalogue", "batch_size", BILLION))), memory=True),
            Case(group, "detect --top 10**9 (a control)", "cli", ["detect", "--catalogue", "cat.h5", "--measured",
                                                                  "set", "--top", BILLION], expect="ok", memory=True)]
    return out


def mismatch_cases(Case) -> list:
    group = "mismatch"
    table = [("catalogue vs a set on other lines and DOFs", ["detect", "--catalogue", "cat.h5", "--measured",
                                                              "other_set"], "refuse", "other_set"),
             ("other catalogue vs the set", ["detect", "--catalogue", "other.h5", "--measured", "set"], "refuse", "set"),
             ("detector vs a set on other lines", ["detect", "--detector", "det.npz", "--measured", "other_set"],
              "refuse", "other_set"),
             ("detector with a baseline on other lines", ["detect", "--detector", "det.npz", "--baseline", "other_set",
                                                          "--measured", "set"], "refuse", "--baseline"),
             ("--catalogue given a detector file", ["detect", "--catalogue", "det.npz", "--measured", "set"],
              "refuse", "det.npz"),
             ("--detector given a catalogue file", ["detect", "--detector", "cat.h5", "--measured", "set"], "refuse",
              "cat.h5"),
             ("--monitor given a detector file", ["detect", "--monitor", "det.npz", "--measured", "set"], "refuse",
              "det.npz"),
             ("--frfs naming an FRF the set lacks", ["detect", "--catalogue", "cat.h5", "--measured", "set", "--frfs",
                                                     "2:uy/6:uy"], "refuse", "2:uy"),
             ("--baseline with --catalogue", ["detect", "--catalogue", "cat.h5", "--measured", "set", "--baseline",
                                              "set"], "refuse", "--baseline"),
             ("the set itself (a control)", ["detect", "--catalogue", "cat.h5", "--measured", "set", "--frfs",
                                             "3:uy/6:uy"], "ok", None)]
    return [Case(group, name, "cli", argv, expect=expect, names=names) for name, argv, expect, names in table]


# ------------------------------------------------------------------ interrupts and races
def _start(folder: Path, output: str, *extra: str) -> subprocess.Popen:
    """A build as a terminal starts it: SIGINT at its default disposition.  A campaign started in the background
    of a non-interactive shell inherits SIGINT ignored, and so would the build (frfdd keeps an inherited
    ignore, as POSIX programs do), which would read as a swallowed Ctrl-C."""
    return subprocess.Popen([sys.executable, "-m", "frfdd", "catalogue", "build", "long.toml", "-o", output, *extra],
                            cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            bufsize=0, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _finish(child: subprocess.Popen, timeout: float = 60.0) -> tuple[int | None, str]:
    try:
        _, err = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        import os

        os.killpg(child.pid, signal.SIGKILL)
        child.communicate()
        return None, ""
    return child.returncode, err.decode(errors="replace")


def _resume(folder: Path, runner: dict, output: str) -> tuple[str, str]:
    """The same command to the end (in a forked child), then bit for bit against the reference."""
    case = runner["Case"]("sigint", "resume", "cli", ["catalogue", "build", "long.toml", "-o", output, "--n-jobs", "1"],
                          expect="ok", timeout=120.0)
    outcome, detail = runner["classify"](case, runner["run_forked"](case, folder))
    if outcome != "CLEAR":
        return outcome, f"the resumed build: {detail}"
    if not same_frfs(folder / output, _reference(runner["shared"])):
        return "DIFFERENT", "the resumed file differs from an uninterrupted build"
    return "CLEAR", ""


def sigint_case(k: int, delay: float, group_signal: bool, n_jobs: str):
    def run(folder: Path, runner: dict) -> tuple[str, str]:
        import os

        from frfdd.catalogue import partial_path

        for name in ("long.npz", "long.toml"):
            shutil.copyfile(runner["shared"] / name, folder / name)
        child = _start(folder, "int.h5", "--n-jobs", n_jobs)
        first = child.stderr.read(1)  # the progress bar: cases are being stored
        time.sleep(delay)
        (os.killpg if group_signal else os.kill)(child.pid, signal.SIGINT)
        sent = time.monotonic()
        code, err = _finish(child)
        took = time.monotonic() - sent
        if code is None:
            return "HANG", "no end within 60 s of SIGINT"
        text = first.decode(errors="replace") + err
        hard, _ = runner["error_lines"](text) if "error_lines" in runner else (text.splitlines(), [])
        if "Traceback" in text:
            return "TRACEBACK", text.strip().splitlines()[-1][:300]
        if code == 0:
            return "SILENT", f"exit 0 after SIGINT at {delay:.2f} s (the build ran on, or had ended)"
        want = f"frfdd: interrupted; the partial catalogue at {partial_path(Path('int.h5'))} resumes with the same command"
        if code != 130 or len(hard) != 1 or not hard[0].startswith("frfdd: interrupted"):
            return "MESSY", f"exit {code}: {' | '.join(hard)[:300]}"
        if hard[0] != want and "int.h5.partial" not in hard[0]:
            return "UNNAMED", hard[0][:300]
        if took > 5.0:
            return "SLOW", f"ended {took:.1f} s after SIGINT"
        return _resume(folder, runner, "int.h5")
    return run


def race_case(k: int, stagger: float):
    def run(folder: Path, runner: dict) -> tuple[str, str]:
        for name in ("long.npz", "long.toml"):
            shutil.copyfile(runner["shared"] / name, folder / name)
        first = _start(folder, "race.h5", "--n-jobs", "1")
        time.sleep(stagger)
        second = _start(folder, "race.h5", "--n-jobs", "1")
        results = [_finish(first, 120.0), _finish(second, 120.0)]
        if any(code is None for code, _ in results):
            return "HANG", "a build did not end within 120 s"
        for code, err in results:
            hard, _ = runner["error_lines"](err)
            if "Traceback" in err:
                return "TRACEBACK", err.strip().splitlines()[-1][:300]
            if code not in (0, 2) or (code == 2 and (len(hard) != 1 or "another build" not in hard[0])):
                return "MESSY", f"exit {code}: {' | '.join(hard)[:300]}"
        if not any(code == 0 for code, _ in results):
            return "REFUSED", "neither build finished"
        if not same_frfs(folder / "race.h5", _reference(runner["shared"])):
            return "DIFFERENT", "the raced file differs from a single build"
        return "CLEAR", ""
    return run


def interrupt_cases(Case, rng, quick: bool) -> list:
    out = []
    for k in range(12):
        delay, group_signal, n_jobs = rng.uniform(0.05, 1.2), k % 2 == 1, ("2" if k % 3 == 0 else "1")
        out.append(Case("sigint", f"SIGINT {k + 1} at {delay:.2f} s ({'group' if group_signal else 'parent'}, "
                                  f"{n_jobs} worker{'s' if n_jobs != '1' else ''})", "proc",
                        sigint_case(k, delay, group_signal, n_jobs), quick=k < 2))
    for k in range(5):
        stagger = (0.0, 0.3, 0.0, 0.8, 0.1)[k]
        out.append(Case("race", f"race {k + 1}: two builds of one file, {stagger:g} s apart", "proc",
                        race_case(k, stagger), quick=k == 0))
    return out
