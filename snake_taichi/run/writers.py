"""Run folders and incremental data files: CSV rows flushed as written, atomic JSON."""

from __future__ import annotations

import csv
import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError

RENDERS = Path("renders")


def new_run_dir(scene_name: str, out: str | Path | None) -> Path:
    """A fresh run folder: ``out`` if given (refused if non-empty), else renders/<scene>-<time>."""
    if out is not None:
        path = Path(out)
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            raise ConfigError(
                "--out",
                str(path),
                "exists and is not empty; allowed: a new or "
                "empty folder (runs are never overwritten)",
            )
    else:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        path = RENDERS / f"{scene_name}-{stamp}"
        n = 1
        while path.exists():
            n += 1
            path = RENDERS / f"{scene_name}-{stamp}-{n}"
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise ConfigError(
            "--out", str(path), f"cannot be written ({err.strerror}); allowed: a writable folder"
        ) from None
    return path


def check_writable(out: str | Path | None) -> None:
    """Fail early (before any field exists) if the output location cannot be created."""
    target = Path(out) if out is not None else RENDERS
    parent = target
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(
            "--out",
            str(target),
            "cannot be written (permission denied); allowed: a writable folder",
        )
    if out is not None and target.exists() and (not target.is_dir() or any(target.iterdir())):
        raise ConfigError(
            "--out",
            str(target),
            "exists and is not empty; allowed: a new or empty folder (runs are never overwritten)",
        )


class CsvLog:
    """A CSV file written row by row and flushed, so a killed run keeps its rows."""

    def __init__(self, path: Path, columns: Sequence[str], append: bool = False) -> None:
        self.path, self.columns = path, list(columns)
        fresh = not (append and path.exists())
        self._fh = path.open("a" if not fresh else "w", newline="")
        self._csv = csv.writer(self._fh)
        if fresh:
            self._csv.writerow(self.columns)
            self._fh.flush()

    def write(self, row: Sequence[float | str]) -> None:
        """Append one row (floats written with repr, so they round-trip exactly;
        integers and strings as they are)."""
        self._csv.writerow([v if isinstance(v, int | str) else repr(float(v)) for v in row])
        self._fh.flush()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write JSON atomically (temp file, then rename)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=_jsonable) + "\n")
    os.replace(tmp, path)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {value!r}")
