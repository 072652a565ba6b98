"""Run folders and incremental data files (CSV rows flushed as written, atomic JSON
and PNG)."""

from __future__ import annotations

import csv
import functools
import json
import os
import struct
import time
import zlib
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from .config import ConfigError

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

    def write(self, row: Sequence[float]) -> None:
        """Append one row (floats written with repr, so they round-trip exactly)."""
        self._csv.writerow([repr(float(v)) if not isinstance(v, int) else v for v in row])
        self._fh.flush()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write JSON atomically (temp file, then rename)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=_jsonable) + "\n")
    os.replace(tmp, path)


PNG_PIECES = 16  # bands of rows deflated in parallel (zlib releases the GIL)


def encode_png(img: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 image as an 8-bit RGB PNG (PNG spec, ISO/IEC 15948).

    Every row uses filter type 0 (none) and the stream zlib level 1. Pillow's adaptive
    per-row filters cost 3 to 4 times as long on our frames (flat background, discs
    of a colormap) and the files came out larger: 18 against 69 ms and 85 against 93
    KB for a 1280 x 720 dam-break frame. The rows are deflated in ``PNG_PIECES``
    bands on all cores, each band a raw deflate stream ended by a sync flush (the last
    by the final block), which concatenate into one zlib stream (as pigz does): the
    bytes do not depend on the core count.
    """
    h, w, _ = img.shape
    raw = np.zeros((h, 3 * w + 1), dtype=np.uint8)  # each row: filter byte 0, then RGB
    raw[:, 1:] = img.reshape(h, 3 * w)
    bands = np.array_split(raw, min(PNG_PIECES, h))
    body = _deflater().map(_deflate, bands, [k == len(bands) - 1 for k in range(len(bands))])
    stream = b"\x78\x01" + b"".join(body) + struct.pack(">I", zlib.adler32(raw))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8 bits, RGB, no interlace
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", stream) + chunk(b"IEND", b"")
    )


@functools.cache
def _deflater() -> ThreadPoolExecutor:
    """The thread pool that deflates PNG bands, one thread per core."""
    return ThreadPoolExecutor(os.cpu_count() or 1)


def _deflate(band: np.ndarray, last: bool) -> bytes:
    """One band of rows as raw deflate (level 1), byte-aligned unless ``last``."""
    c = zlib.compressobj(1, zlib.DEFLATED, -15)
    return c.compress(band) + c.flush(zlib.Z_FINISH if last else zlib.Z_SYNC_FLUSH)


def write_png(path: Path, img: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 image as PNG atomically (temp file, then rename)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_bytes(encode_png(img))
    os.replace(tmp, path)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {value!r}")


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Read one of our CSVs into columns of float arrays."""
    with path.open() as fh:
        header = fh.readline().strip().split(",")
    if path.stat().st_size == 0:
        return {h: np.zeros(0) for h in header}
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, i] if len(data) else np.zeros(0) for i, h in enumerate(header)}
