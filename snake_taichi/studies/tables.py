"""A study's CSV tables, appended row by row and read back on resume."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any


class Table:
    """A CSV file with fixed columns: rows appended and flushed as they come."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path, self.columns = path, list(columns)
        if path.exists():
            with path.open() as fh:
                header = next(csv.reader(fh), [])
            if header != self.columns:
                raise ValueError(f"{path} has other columns; it belongs to another study")
        else:
            with path.open("w", newline="") as fh:
                csv.writer(fh).writerow(self.columns)

    def rows(self) -> list[dict[str, str]]:
        """Every row so far, as strings."""
        with self.path.open() as fh:
            return list(csv.DictReader(fh))

    def append(self, row: dict[str, Any]) -> None:
        """Append one row (missing columns empty; floats written exactly)."""
        values = [_cell(row.get(c)) for c in self.columns]
        with self.path.open("a", newline="") as fh:
            csv.writer(fh).writerow(values)


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):  # numpy's too, which repr as np.float64(...)
        return repr(float(value))
    return str(value)


def number(text: str) -> float | None:
    """A table cell as a number (None when empty or not a number)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return None
