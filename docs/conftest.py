"""pytest collects the documentation's pages (``*.rst``) as doctests; these files are not pages."""

collect_ignore = ["conf.py", "_ext", "make_figures.py", "_build"]
