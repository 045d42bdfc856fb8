"""The installed version of frfdd, in one place (:data:`__version__`).

Read from the package metadata, so it follows ``pyproject.toml`` without a second copy; a
source tree that is not installed reports ``"0+unknown"``.  This module imports nothing of
frfdd, so any layer (the catalogue's ``created_by``, the command's ``--version``) can read
the version without importing the package's public face.
"""

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__: str = version("frfdd")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
