"""Sphinx configuration of the frfdd documentation (build: python -m sphinx -W docs docs/_build)."""

import frfdd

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
nitpicky = False
suppress_warnings = ["ref.python"]
plot_include_source = True
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 90)]
html_theme = "alabaster"
html_static_path = []
exclude_patterns = ["_build"]
