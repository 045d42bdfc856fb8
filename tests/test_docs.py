"""The documentation builds with warnings as errors and every cross-reference resolved (nitpicky),
and every public name has a docstring."""

import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ["frfdd", "frfdd.fe", "frfdd.dynamics", "frfdd.sensitivity", "frfdd.updating", "frfdd.measure",
            "frfdd.catalogue", "frfdd.detect", "frfdd.structures", "frfdd.structures.z24", "frfdd.io", "frfdd.plot",
            "frfdd.studies.z24", "frfdd.cli"]


def test_sphinx_build_has_no_warnings(tmp_path):
    pytest.importorskip("sphinx")
    result = subprocess.run([sys.executable, "-m", "sphinx", "-n", "-W", "--keep-going", "-q", "-b", "html",
                             str(ROOT / "docs"), str(tmp_path / "html")], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-3000:]
    for page in ("guide", "gallery", "structure", "data", "measured", "cli", "theory", "api/catalogue", "api/plot",
                 "api/cli", "api/studies"):
        assert (tmp_path / "html" / f"{page}.html").is_file(), page
    # the gallery's examples ran in the build: every one shows its figures
    gallery = (tmp_path / "html" / "gallery.html").read_text()
    for example in ("first_frf", "update_chain", "own_catalogue", "time_data", "truss", "bridge"):
        assert f'alt="{example} figure 1"' in gallery, example
    # the CLI and specification references are generated from the parser and the spec table
    cli = (tmp_path / "html" / "cli.html").read_text()
    assert "--as-built" in cli and "batch_size" in cli


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_has_a_docstring(package):
    module = importlib.import_module(package)
    assert (module.__doc__ or "").strip(), package
    missing = []
    for name in getattr(module, "__all__", []):
        obj = getattr(module, name)
        if inspect.ismodule(obj) or not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue
        if not (inspect.getdoc(obj) or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr.startswith("_") or not inspect.isfunction(member):
                    continue
                if member.__doc__ is None and not any(getattr(base, attr, None) is not None and
                                                      getattr(getattr(base, attr), "__doc__", None)
                                                      for base in obj.__mro__[1:]):
                    missing.append(f"{name}.{attr}")
    assert not missing, f"{package}: public names without a docstring: {missing}"
