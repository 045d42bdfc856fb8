"""Writing result tables as Markdown and CSV."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

__all__ = ["write_table", "markdown_table"]


def _text(value, digits: int) -> str:
    if isinstance(value, float):
        if value != 0.0 and not 1e-3 <= abs(value) < 1e6:
            return f"{value:.{digits}e}"
        return f"{value:.{digits}f}"
    return str(value)


def markdown_table(rows: Sequence[dict], digits: int = 4) -> str:
    """A GitHub-flavoured Markdown table of dict rows (keys of the first row are the columns)."""
    if not rows:
        return "(no rows)\n"
    columns = list(rows[0])
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_text(row.get(c, ""), digits) for c in columns) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_table(rows: Sequence[dict], stem: str | Path, title: str = "", digits: int = 4) -> tuple[Path, Path]:
    """Write ``stem.csv`` (full precision) and ``stem.md`` (rounded); returns both paths."""
    stem = Path(stem)
    csv_path, md_path = stem.with_suffix(".csv"), stem.with_suffix(".md")
    columns = list(rows[0]) if rows else []
    with csv_path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    header = f"# {title}\n\n" if title else ""
    md_path.write_text(header + markdown_table(rows, digits))
    return csv_path, md_path
