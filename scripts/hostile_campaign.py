"""The hostile-user campaign of issue 33: a few hundred malformed inputs and faults, each outcome classified.

Usage::

    python scripts/hostile_campaign.py [--quick] [--out summary.json|summary.md] [--keep DIR] [--groups a,b]

Every case runs in a folder of its own (a copy of small fixtures: a six-element cantilever as a
matrices file, a 4-case catalogue built from it, a detector trained on that, a measured UFF set,
python models), named relative to it, with fixed seeds, so that two runs give the same cases.
A CLI case runs ``frfdd.cli.main(argv)`` in a forked child (a real ``python -m frfdd`` process
for the huge counts, whose peak RSS is read, and for the interrupts and races); an API case
calls a function there.  Every child has a time limit.

Classes (a case whose input is valid, a *control*, must succeed):

``CLEAR``
    CLI: exit 2 (130 for SIGINT) with exactly one stderr line starting ``frfdd:`` (``frfdd:
    warning:`` lines allowed besides) and no traceback; API: a :class:`frfdd.errors.FrfddError`
    whose message names the input; a control that succeeds; a "warn" case that ends 0 with a
    warning; an interrupted build that resumes bit-identically; a race one build wins.
``SILENT``  no refusal (exit 0, no exception, no warning) where one is expected.
``TRACEBACK``  a traceback on stderr.
``FOREIGN``  a non-frfdd exception, or another exit status.
``HANG``  the time limit passed.
``LEFTOVER``  a refused run left a file (a ``.partial``, an output) that blocks the corrected run.
``UNNAMED``  a refusal whose message does not name the input.
``MESSY``  more than one error line, or one not starting ``frfdd:``.
``HEAVY``  a huge count refused only after allocating (peak RSS beyond the cap) or after seconds of work.
``REFUSED``  a control refused.
``DIFFERENT``  a resumed or raced build not bit-identical to the reference.
``SLOW``  an interrupted build that took more than 5 s to end.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import random  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
import warnings  # noqa: E402
from collections import Counter  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hostile_cases as cases_module  # noqa: E402

CLASSES = ("CLEAR", "SILENT", "TRACEBACK", "FOREIGN", "HANG", "LEFTOVER", "UNNAMED", "MESSY", "HEAVY", "REFUSED",
           "DIFFERENT", "SLOW")
#: Peak RSS a huge-count refusal may reach beyond a bare ``frfdd info`` run, and its time limit.
HEAVY_RSS_MB, HEAVY_SECONDS = 150.0, 15.0
_ALLOWED_NEW = (".lock",)  # a build's lock file stays and blocks nothing (frfdd.catalogue.build)


@dataclass
class Case:
    """One hostile input: how to run it and what a clear outcome is.

    Attributes
    ----------
    group, name
        Where it is counted, and what it is (unique in its group).
    kind
        ``"cli"`` (``action`` is the argv), ``"api"`` (``action(folder)`` is called), ``"proc"``
        (``action(folder, runner)`` returns ``(class, detail)`` itself: interrupts, races).
    expect
        ``"refuse"``, ``"ok"`` (a control), ``"warn"`` (exit 0 with a warning) or ``"notice"`` (a
        warning or a clear refusal).
    names
        A fragment the refusal must hold (the key, file or option it names).
    prepare
        ``prepare(folder)`` makes the case's input in its folder.
    memory
        A huge count: run as ``python -m frfdd``, its peak RSS and time checked.
    """

    group: str
    name: str
    kind: str
    action: object
    expect: str = "refuse"
    names: str | None = None
    prepare: object = None
    memory: bool = False
    timeout: float = 60.0
    quick: bool = False
    outcome: str = ""
    detail: str = ""
    seconds: float = 0.0
    rss_mb: float | None = None
    extra: dict = field(default_factory=dict)


# ------------------------------------------------------------------ running one case
def _child(case: Case, folder: Path) -> dict:
    """In the forked child: run the case, return what happened (exit code and stderr, or the exception)."""
    os.chdir(folder)
    if case.kind == "cli":
        from frfdd.cli import main

        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(case.action))
            except SystemExit as stop:
                code = stop.code if isinstance(stop.code, int) else 1
            except BaseException:  # what the console command would print before exit 1
                traceback.print_exc()
                code = 1
        return {"code": code, "out": out.getvalue()[-4000:], "err": err.getvalue()[-8000:]}
    from frfdd.errors import FrfddError

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            case.action(folder)
        except BaseException as error:  # noqa: BLE001 (classified, not handled)
            return {"exc": type(error).__name__, "frfdd": isinstance(error, FrfddError), "message": str(error)[:4000],
                    "tb": traceback.format_exc()[-3000:], "warnings": [str(w.message)[:500] for w in caught]}
    return {"exc": None, "warnings": [str(w.message)[:500] for w in caught]}


def run_forked(case: Case, folder: Path) -> dict:
    """:func:`_child` in a forked process, killed after ``case.timeout`` s (``{"hang": True}``)."""
    result_file = folder.parent / f"{folder.name}.result.json"
    pid = os.fork()
    if pid == 0:  # pragma: no cover (the child)
        try:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            result = _child(case, folder)
        except BaseException:  # noqa: BLE001
            result = {"code": 1, "err": traceback.format_exc(), "exc": "campaign", "frfdd": False, "message": ""}
        try:
            result_file.write_text(json.dumps(result, default=str))
            reusable = sys.modules.get("joblib.externals.loky.reusable_executor")
            if getattr(reusable, "_executor", None) is not None:  # workers a case started end with it
                reusable._executor.shutdown(wait=True, kill_workers=True)
        finally:
            os._exit(0)
    deadline = time.monotonic() + case.timeout
    while True:
        done, _ = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return {"hang": True}
        time.sleep(0.005)
    return json.loads(result_file.read_text()) if result_file.exists() else {"code": 1, "err": "no result"}


def run_process(argv: list[str], folder: Path, timeout: float) -> dict:
    """``python -m frfdd ARGV`` in ``folder``: exit code, stderr and peak RSS (MiB, ``os.wait4``)."""
    with tempfile.TemporaryFile() as err, tempfile.TemporaryFile() as out:
        child = subprocess.Popen([sys.executable, "-m", "frfdd", *argv], cwd=folder, stdout=out, stderr=err,
                                 start_new_session=True)
        deadline = time.monotonic() + timeout
        while True:
            pid, status, usage = os.wait4(child.pid, os.WNOHANG)
            if pid:
                child.returncode = os.waitstatus_to_exitcode(status)
                break
            if time.monotonic() > deadline:
                os.killpg(child.pid, signal.SIGKILL)
                child.wait()
                return {"hang": True}
            time.sleep(0.01)
        err.seek(0)
        return {"code": child.returncode, "err": err.read().decode(errors="replace")[-8000:],
                "rss_mb": usage.ru_maxrss / 1024.0}


def error_lines(err: str) -> tuple[list[str], list[str]]:
    """stderr's error lines and warning lines (progress bars, ``[…]``, left out)."""
    lines = [x for x in err.replace("\r", "\n").splitlines() if x.strip() and not x.startswith("[")]
    warns = [x for x in lines if x.startswith("frfdd: warning:")]
    return [x for x in lines if x not in warns], warns


def classify(case: Case, result: dict) -> tuple[str, str]:
    """The class of one outcome and a one-line detail (see the module notes)."""
    if result.get("hang"):
        return "HANG", f"no end within {case.timeout:g} s"
    if case.kind == "api":
        exc, message, warned = result.get("exc"), result.get("message", ""), result.get("warnings", [])
        detail = f"{exc}: {message}" if exc else ("warning: " + warned[0] if warned else "no error")
        detail = " ".join(detail.split())[:300]
        if case.expect == "ok":
            return ("CLEAR" if exc is None else "REFUSED" if result.get("frfdd") else "FOREIGN"), detail
        if exc is None:
            return ("CLEAR" if warned and case.expect in ("warn", "notice") else "SILENT"), detail
        if not result.get("frfdd"):
            return "FOREIGN", detail
        if case.expect == "warn":
            return "REFUSED", detail
        return ("UNNAMED" if case.names and case.names not in message else "CLEAR"), detail
    code, err = result.get("code"), result.get("err", "")
    hard, warns = error_lines(err)
    detail = " ".join((hard or warns or [f"exit {code}"])[-1].split())[:300]
    if "Traceback (most recent call last)" in err:
        return "TRACEBACK", " ".join(err.strip().splitlines()[-1].split())[:300]
    if case.expect == "ok":
        return ("CLEAR" if code == 0 else "REFUSED" if code == 2 else "FOREIGN"), detail
    if code == 0:
        return ("CLEAR" if warns and case.expect in ("warn", "notice") else "SILENT"), detail
    if code not in (2, 130):
        return "FOREIGN", f"exit {code}: {detail}"
    if case.expect == "warn":
        return "REFUSED", detail
    if len(hard) != 1 or not hard[0].startswith("frfdd: "):
        return "MESSY", " | ".join(hard)[:300]
    return ("UNNAMED" if case.names and case.names not in hard[0] else "CLEAR"), detail


def run_case(case: Case, root: Path, fixtures: Path, runner: dict) -> Case:
    """Run one case in a fresh copy of the fixtures and set its outcome."""
    folder = root / "cases" / f"{case.group}-{len(list((root / 'cases').iterdir())):04d}"
    shutil.copytree(fixtures, folder, symlinks=True)
    started = time.monotonic()
    try:
        if case.prepare is not None:
            case.prepare(folder)
        before = {p.relative_to(folder) for p in folder.rglob("*")}
        if case.kind == "proc":
            case.outcome, case.detail = case.action(folder, runner)
        else:
            result = (run_process(list(case.action), folder, case.timeout) if case.memory
                      else run_forked(case, folder))
            case.outcome, case.detail = classify(case, result)
            case.rss_mb = result.get("rss_mb")
            case.seconds = time.monotonic() - started
            if case.memory and case.outcome == "CLEAR" and case.expect == "refuse":
                grown = (case.rss_mb or 0.0) - runner.get("base_rss_mb", 0.0)
                if grown > HEAVY_RSS_MB or case.seconds > HEAVY_SECONDS:
                    case.outcome = "HEAVY"
                    case.detail = f"peak RSS +{grown:.0f} MiB, {case.seconds:.1f} s: {case.detail}"
            if case.outcome == "CLEAR" and case.expect == "refuse":
                new = sorted(str(p) for p in {p.relative_to(folder) for p in folder.rglob("*")} - before
                             if not str(p).endswith(_ALLOWED_NEW))
                if new:
                    case.outcome, case.detail = "LEFTOVER", f"left {', '.join(new)}: {case.detail}"
    except Exception as error:  # noqa: BLE001 (a broken case is reported, not the end of the campaign)
        case.outcome, case.detail = "FOREIGN", f"campaign error: {type(error).__name__}: {error}"[:300]
    for prefix in (f"{folder}/", f"{folder}", f"{root}/", f"{root}"):  # no machine paths in the summary
        case.detail = case.detail.replace(prefix, "")
    case.seconds = time.monotonic() - started
    if not runner.get("keep"):
        shutil.rmtree(folder, ignore_errors=True)
    return case


# ------------------------------------------------------------------ the campaign
def run_campaign(root: Path, *, quick: bool = False, groups: list[str] | None = None, keep: bool = False,
                 select=None, say=print) -> list[Case]:
    """Make the fixtures in ``root``, run every (or the quick) case of ``groups``; the cases with outcomes."""
    root = Path(root)
    fixtures = root / "fixtures"
    fixtures.mkdir(parents=True, exist_ok=True)
    (root / "cases").mkdir(exist_ok=True)
    started = time.monotonic()
    runner = cases_module.make_fixtures(fixtures, root / "shared")
    runner["keep"], runner["quick"], runner["run_forked"], runner["run_process"] = keep, quick, run_forked, run_process
    runner["classify"], runner["Case"], runner["error_lines"] = classify, Case, error_lines
    if groups is None or "huge-counts" in groups:
        runner["base_rss_mb"] = run_process(["info"], fixtures, 60.0).get("rss_mb", 0.0)
    cases = [c for c in cases_module.all_cases(Case, random.Random(33), quick, fixtures)
             if groups is None or c.group in groups]
    if quick:
        cases = [c for k, c in enumerate(cases) if c.quick or c.expect == "ok" or k % 4 == 0]
    if select is not None:
        cases = [c for c in cases if select(c)]
    say(f"{len(cases)} cases in {len({c.group for c in cases})} groups (fixtures in {time.monotonic() - started:.1f} s)")
    for k, case in enumerate(cases):
        run_case(case, root, fixtures, runner)
        if case.outcome != "CLEAR":
            say(f"  [{k + 1}/{len(cases)}] {case.outcome:9s} {case.group}: {case.name}: {case.detail}")
    return cases


def summary(cases: list[Case], seconds: float) -> dict:
    """Counts per group and class, and every non-CLEAR case."""
    groups: dict[str, Counter] = {}
    for c in cases:
        groups.setdefault(c.group, Counter())[c.outcome] += 1
    total = Counter(c.outcome for c in cases)
    return {"cases": len(cases), "seconds": round(seconds, 1), "total": dict(total),
            "groups": {g: dict(n) for g, n in groups.items()},
            "not_clear": [{"group": c.group, "case": c.name, "class": c.outcome, "detail": c.detail}
                          for c in cases if c.outcome != "CLEAR"]}


def markdown(report: dict) -> str:
    """The summary as a markdown table and list."""
    used = [k for k in CLASSES if any(k in n for n in report["groups"].values())]
    rows = ["| group | cases | " + " | ".join(used) + " |", "|---|---:|" + "---:|" * len(used)]
    for g, n in report["groups"].items():
        rows.append(f"| {g} | {sum(n.values())} | " + " | ".join(str(n.get(k, 0)) for k in used) + " |")
    rows.append(f"| all | {report['cases']} | " + " | ".join(str(report["total"].get(k, 0)) for k in used) + " |")
    listed = [f"- {x['class']} {x['group']}: {x['case']}: {x['detail']}" for x in report["not_clear"]]
    return "\n".join([f"# Hostile campaign: {report['cases']} cases in {report['seconds']} s", "", *rows, "",
                      "## Not clear", "", *(listed or ["(none)"]), ""])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="about a quarter of the cases, 2 interrupts, 1 race")
    parser.add_argument("--out", default=None, help="write the summary here (.json, or .md for markdown)")
    parser.add_argument("--keep", default=None, help="run in this folder and keep every case's files")
    parser.add_argument("--groups", default=None, help="comma-separated groups (default: all)")
    args = parser.parse_args(argv)
    started = time.monotonic()
    with contextlib.ExitStack() as stack:
        root = Path(args.keep) if args.keep else Path(stack.enter_context(tempfile.TemporaryDirectory()))
        cases = run_campaign(root, quick=args.quick, groups=args.groups.split(",") if args.groups else None,
                             keep=bool(args.keep))
    report = summary(cases, time.monotonic() - started)
    text = markdown(report)
    print(text)
    if args.out:
        Path(args.out).write_text(text if args.out.endswith(".md") else json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
