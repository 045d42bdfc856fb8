"""What a study's report writer hands back: the summary it wrote and the files it made."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["StudyReport"]


@dataclass(frozen=True, eq=False)
class StudyReport:
    """The outputs of a report writer (``write_update_report``, ``write_detection_report``, ``write_fte_report``).

    Attributes
    ----------
    summary
        What the study's ``*summary.json`` holds (the dict the ``run_*_study`` wrappers return).
    paths
        Every file written, in the order written (tables as ``.csv`` and ``.md``, plots, HDF5
        catalogues, the JSON summary and the Markdown report).
    """

    summary: dict
    paths: list[Path] = field(default_factory=list)
