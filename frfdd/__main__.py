"""``python -m frfdd``: the ``frfdd`` command (:func:`frfdd.cli.main`)."""

import sys

from frfdd.cli import main

if __name__ == "__main__":
    sys.exit(main())
