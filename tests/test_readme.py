"""Every Python example in README.md runs (in a scratch folder, without a screen)."""

import re
from pathlib import Path

import matplotlib
import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_examples():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, tmp_path, monkeypatch, capsys):
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    exec(compile(BLOCKS[index], f"README.md example {index + 1}", "exec"), {"__name__": "__readme__"})
    out = capsys.readouterr().out
    assert out.strip(), "an example should print what it shows"


def test_readme_measured_data_workflow_runs_end_to_end(tmp_path, monkeypatch, capsys):
    """The UFF example and the two shell commands after it, as a user would run them."""
    import shlex
    import shutil

    from frfdd.cli import main

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    shutil.copytree(README.parent / "catalogues", tmp_path / "catalogues")
    block = next(b for b in BLOCKS if "write_uff" in b)
    exec(compile(block, "README.md measured-data example", "exec"), {"__name__": "__readme__"})
    shell = re.findall(r"```bash\n(.*?)```", README.read_text(), flags=re.S)
    commands = next(b for b in shell if "frfdd detect" in b)
    capsys.readouterr()
    for line in commands.splitlines():
        words = shlex.split(line.split("#")[0])
        if words:
            assert words[0] == "frfdd"
            assert main(words[1:]) == 0, line
    out = capsys.readouterr().out
    first = next(line for line in out.splitlines() if line.strip().startswith("1 "))
    assert "D4F2" in first
