"""PNG frames: RGB8 images deflated in bands of rows on every core.

Each band is a raw deflate stream ended by a sync flush (the last by the final
block), joined into one zlib stream as pigz does: the bytes do not depend on the core
count, and zlib releases the GIL while it deflates.
"""

from __future__ import annotations

import functools
import os
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

PNG_PIECES = 16  # bands of rows deflated in parallel (zlib releases the GIL)
# zlib level 6 rather than 1: on sea_snake_hd's 1280 x 536 frames 240 KB against 363 KB
# (-34%) for about 18 ms more per frame on 2 cores, 1% of the main job's wall time
# (filter "none" at every level: "sub" and "up" gave larger files on these frames)
PNG_LEVEL = 6


def encode_png(img: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 image as an 8-bit RGB PNG (PNG spec, ISO/IEC 15948).

    Every row uses filter type 0 (none) and the stream zlib level ``PNG_LEVEL``: on
    our frames (flat background, discs of a colormap) adaptive per-row filters took
    several times as long and gave larger files. The rows are deflated in
    ``PNG_PIECES`` bands (module docstring).
    """
    h, w, _ = img.shape
    raw = np.zeros((h, 3 * w + 1), dtype=np.uint8)  # each row: filter byte 0, then RGB
    raw[:, 1:] = img.reshape(h, 3 * w)
    bands = np.array_split(raw, min(PNG_PIECES, h))
    body = _deflater().map(_deflate, bands, [k == len(bands) - 1 for k in range(len(bands))])
    stream = b"\x78\x9c" + b"".join(body) + struct.pack(">I", zlib.adler32(raw))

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
    """One band of rows as raw deflate, byte-aligned unless ``last``."""
    c = zlib.compressobj(PNG_LEVEL, zlib.DEFLATED, -15)
    return c.compress(band) + c.flush(zlib.Z_FINISH if last else zlib.Z_SYNC_FLUSH)


def write_png(path: Path, img: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 image as PNG atomically (temp file, then rename)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_bytes(encode_png(img))
    os.replace(tmp, path)
