"""Every Python example in README.md runs (in a scratch folder, without a screen), the README keeps
its first screen, and the measured-data workflow of docs/measured.rst runs as a user would run it."""

import re
import textwrap
from pathlib import Path

import matplotlib
import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
MEASURED = ROOT / "docs" / "measured.rst"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def rst_code_blocks(text, language):
    """The bodies of the ``.. code-block:: LANGUAGE`` directives of an rst text, dedented."""
    blocks = []
    for match in re.finditer(rf"^\.\. code-block:: {language}\n((?:\n|[ \t]+.*\n)+)", text, flags=re.M):
        blocks.append(textwrap.dedent(match.group(1)).strip("\n") + "\n")
    return blocks


def test_readme_has_examples():
    assert len(BLOCKS) >= 1


def test_readme_first_screen():
    """At most 150 lines, and the two commands within the first 40."""
    lines = README.read_text().splitlines()
    assert len(lines) <= 150
    head = lines[:40]
    for command in ("python -m pip install -e . && frfdd study fte",
                    'python -m pip install -e ".[test]" && python -m pytest'):
        assert command in head, command


def test_readme_figure_exists():
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README.read_text())
    assert links, "the README shows a figure"
    for link in links:
        path = README.parent / link
        assert path.is_file(), link
        assert path.stat().st_size < 80_000, link


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, tmp_path, monkeypatch, capsys):
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    exec(compile(BLOCKS[index], f"README.md example {index + 1}", "exec"), {"__name__": "__readme__"})
    out = capsys.readouterr().out
    assert out.strip(), "an example should print what it shows"


def test_measured_data_workflow_runs_end_to_end(tmp_path, monkeypatch, capsys):
    """docs/measured.rst's UFF example and the two shell commands after it, as a user would run them."""
    import shlex
    import shutil

    from frfdd.cli import main

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    shutil.copytree(ROOT / "catalogues", tmp_path / "catalogues")
    text = MEASURED.read_text()
    block = next(b for b in rst_code_blocks(text, "python") if "write_uff" in b)
    exec(compile(block, "docs/measured.rst measured-data example", "exec"), {"__name__": "__docs__"})
    assert capsys.readouterr().out.strip(), "the example should print what it wrote"
    commands = next(b for b in rst_code_blocks(text, "bash") if "frfdd detect" in b and "--measured " in b)
    for line in commands.splitlines():
        words = shlex.split(line.split("#")[0])
        if words:
            assert words[0] == "frfdd"
            assert main(words[1:]) == 0, line
    out = capsys.readouterr().out
    first = next(line for line in out.splitlines() if line.strip().startswith("1 "))
    assert "D4F2" in first
