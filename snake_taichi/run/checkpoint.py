"""Snapshots (analysis) and checkpoints (exact restart).

A snapshot holds x, v, rho, p, kind in original-id order and the scalar t. A
checkpoint holds every field that the next step reads, in the solver's current
order, so that a resumed run continues bit for bit as if it had never stopped.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SimulationError
from ..physics.model import Simulation
from ..physics.state import is_state_key

__all__ = ["FILENAME", "SimulationError", "load", "save", "snapshot_arrays"]

FILENAME = "checkpoint.npz"


def snapshot_arrays(sim: Simulation) -> dict[str, np.ndarray]:
    """Particle state for analysis: x (N x dim), v, rho, p, kind and t, in pid order."""
    return {
        "x": sim.positions(),
        "v": sim.velocities(),
        "rho": sim.densities(),
        "p": sim.pressures(),
        "kind": sim.kinds(),
        "t": np.asarray(sim.t),
    }


def save(sim: Simulation, path: Path, **extra: Any) -> None:
    """Write a checkpoint atomically (temp file, then rename)."""
    data: dict[str, Any] = sim.get_state()
    data.update({k: np.asarray(v) for k, v in extra.items()})
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        np.savez(fh, **data)
    os.replace(tmp, path)


def load(sim: Simulation, path: Path) -> dict[str, Any]:
    """Restore a checkpoint into ``sim``; returns the extra values saved with it."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    try:
        sim.set_state(arrays)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    return {k: v.item() for k, v in arrays.items() if not is_state_key(k)}
