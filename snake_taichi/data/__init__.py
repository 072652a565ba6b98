"""Published reference data shipped with the package, and the reader of our CSV tables.

``martin_moyce_1952_surge_front.csv``: Martin & Moyce (1952), Phil. Trans. R. Soc. A
244, Table 2, n^2 = 2: the surge front Z = x/a against T = t sqrt(2g/a).
"""

from __future__ import annotations

from collections.abc import Iterable
from importlib import resources
from pathlib import Path

import numpy as np


def read_reference(lines: Iterable[str]) -> np.ndarray:
    """A reference CSV: '#' source lines, one header line, then numbers."""
    rows = [ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
    return np.loadtxt(rows[1:], delimiter=",", ndmin=2)


def martin_moyce() -> np.ndarray:
    """Martin & Moyce (1952) Table 2, n^2 = 2: columns T, Z."""
    ref = resources.files("snake_taichi.data") / "martin_moyce_1952_surge_front.csv"
    with ref.open() as fh:
        return read_reference(fh.readlines())


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Read one of our CSVs (a header line, then numbers) into columns of float arrays."""
    with path.open() as fh:
        header = fh.readline().strip().split(",")
    if path.stat().st_size == 0:
        return {h: np.zeros(0) for h in header}
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, i] if len(data) else np.zeros(0) for i, h in enumerate(header)}
