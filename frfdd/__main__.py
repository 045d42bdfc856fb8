"""``python -m frfdd`` and the ``frfdd`` console command: :func:`main`.

This module and ``frfdd/__init__.py`` import only the standard library, so the command's own
imports (numpy, scipy, the subcommands) load inside :func:`main`, where a Ctrl-C ends as
it does anywhere else in the command: one line ``frfdd: interrupted`` on stderr, status 130.
"""

import signal
import sys


def main() -> int:
    """Run the ``frfdd`` command (:func:`frfdd.cli.main`) on ``sys.argv``; returns the exit status."""
    try:
        from frfdd.cli import main as run

        return run()
    except KeyboardInterrupt:  # while the command's modules load (afterwards frfdd.cli.main answers it)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C while Python shuts down is ignored
        print("frfdd: interrupted", file=sys.stderr, flush=True)
        return 130


if __name__ == "__main__":
    sys.exit(main())
