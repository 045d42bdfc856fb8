"""Sphinx configuration of the frfdd documentation.

Build: ``python -m sphinx -n -W --keep-going -b html docs docs/_build`` (every cross-reference
must resolve: ``nitpicky`` is on and no warning category is suppressed).

There is no intersphinx: the build runs offline, where inventories cannot be fetched.  The
handful of external types frfdd's signatures name are linked by ``_ext/frfdd_sphinx.py``
(its ``EXTERNAL`` table), which also resolves other import paths of a documented frfdd object.
"""

import sys
from pathlib import Path

import frfdd

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "frfdd"
author = "the frfdd developers"
copyright = "2026, the frfdd developers"
release = frfdd.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "matplotlib.sphinxext.plot_directive",
    "frfdd_sphinx",
    "frfdd_gallery",
]
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True
napoleon_use_rtype = False
autodoc_default_options = {"show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
nitpicky = True
plot_include_source = True
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 90)]
html_theme = "alabaster"
html_static_path = []
exclude_patterns = ["_build"]
