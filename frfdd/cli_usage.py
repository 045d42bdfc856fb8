"""The ``frfdd`` command's refusals: :class:`UsageExit` and one-line messages.

Shared by :mod:`frfdd.cli` and its subcommand modules (``frfdd.cli_detect``,
``frfdd.cli_monitor``, …), which sit above this module and below :mod:`frfdd.cli`, so none
of them imports the command's entry point back.
"""

from __future__ import annotations

__all__ = ["UsageExit", "one_line", "check_output_folder"]


class UsageExit(SystemExit):
    """A command line that is refused: exit status 2, with the reason as the exception's text.

    :func:`frfdd.cli.main` prints it as one line ``frfdd: <reason>`` on stderr and re-raises it,
    as argparse does for its own usage errors.

    Parameters
    ----------
    message
        What is wrong and what is valid.
    """

    def __init__(self, message: str) -> None:
        super().__init__(2)
        self.message = message

    def __str__(self) -> str:
        return self.message


def one_line(message: str) -> str:
    """A message on one line (TOML and numpy errors may hold line breaks).

    Examples
    --------
    >>> one_line("bad value\\n  at line 2\\n")
    'bad value at line 2'
    """
    return " ".join(part.strip() for part in message.splitlines() if part.strip())


def check_output_folder(folder: str, option: str = "--output") -> None:
    """Refuse an output folder that cannot be made or written, before any work (nothing is made: the folder,
    or the nearest folder above it that exists, is probed with a temporary file).

    Raises
    ------
    UsageExit
        Naming ``option``, the folder and why.
    """
    import tempfile
    from pathlib import Path

    path = Path(folder).absolute()
    existing = next((p for p in (path, *path.parents) if p.exists()), None)
    if existing is not None and not existing.is_dir():
        raise UsageExit(f"{option} {folder!r}: {str(existing)!r} is a file; it must name a folder")
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as error:
        raise UsageExit(f"{option} {folder!r}: the folder cannot be written ({error.strerror or error}); choose "
                        f"another") from None
