"""Labels on frames: a built-in 5 x 7 bitmap font stamped with numpy."""

from __future__ import annotations

import numpy as np

# 5 x 7 bitmap glyphs, one string of 7 rows of 5 bits per character.
_GLYPHS = {
    "0": "01110 10001 10011 10101 11001 10001 01110",
    "1": "00100 01100 00100 00100 00100 00100 01110",
    "2": "01110 10001 00001 00010 00100 01000 11111",
    "3": "11110 00001 00001 01110 00001 00001 11110",
    "4": "00010 00110 01010 10010 11111 00010 00010",
    "5": "11111 10000 11110 00001 00001 10001 01110",
    "6": "00110 01000 10000 11110 10001 10001 01110",
    "7": "11111 00001 00010 00100 01000 01000 01000",
    "8": "01110 10001 10001 01110 10001 10001 01110",
    "9": "01110 10001 10001 01111 00001 00010 01100",
    ".": "00000 00000 00000 00000 00000 01100 01100",
    "-": "00000 00000 00000 11111 00000 00000 00000",
    "=": "00000 00000 11111 00000 11111 00000 00000",
    "/": "00001 00010 00010 00100 01000 01000 10000",
    " ": "00000 00000 00000 00000 00000 00000 00000",
    "t": "01000 01000 11110 01000 01000 01001 00110",
    "s": "00000 00000 01111 10000 01110 00001 11110",
    "m": "00000 00000 11010 10101 10101 10101 10101",
    "U": "10001 10001 10001 10001 10001 10001 01110",
    "e": "00000 00000 01110 10001 11111 10000 01110",
}


_BITMAPS = {c: np.array([[b == "1" for b in row] for row in g.split()]) for c, g in _GLYPHS.items()}


def stamp_text(img: np.ndarray, text: str, x: int, y: int, scale: int = 2) -> None:
    """Draw ``text`` in white with a dark outline on an (H, W, 3) uint8 image, in place."""
    cols = []
    for ch in text:
        cols.append(_BITMAPS.get(ch, _BITMAPS[" "]))
        cols.append(np.zeros((7, 1), dtype=bool))
    mask = np.kron(np.concatenate(cols, axis=1), np.ones((scale, scale), dtype=bool))
    h, w = mask.shape
    h, w = min(h, img.shape[0] - y), min(w, img.shape[1] - x)
    if h <= 0 or w <= 0:
        return
    mask = mask[:h, :w]
    region = img[y : y + h, x : x + w]
    halo = np.zeros_like(mask)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            halo |= np.roll(np.roll(mask, dy, axis=0), dx, axis=1)
    region[halo] = (region[halo] * 0.3).astype(img.dtype)
    region[mask] = 255
