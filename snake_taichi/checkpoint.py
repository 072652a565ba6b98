"""Snapshots (analysis) and checkpoints (exact restart).

A snapshot holds x, v, rho, p, kind in original-id order and the scalar t. A
checkpoint holds every field that the next step reads, in the solver's current
order, so that a resumed run continues bit for bit as if it had never stopped.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from .simulation import Simulation, SimulationError, stats_from

__all__ = ["FILENAME", "SimulationError", "load", "save", "snapshot_arrays"]

FILENAME = "checkpoint.npz"
_PARTICLE_FIELDS = ("x", "v", "rho", "pid", "kind", "mass", "a", "drho", "p", "vw", "fb", "where")
_BODY_FIELDS = ("X", "V", "phi", "omega", "F", "tau", "Ff", "Fa", "hbar")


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
    data: dict[str, Any] = {f"ps_{k}": getattr(sim.ps, k).to_numpy() for k in _PARTICLE_FIELDS}
    if sim.bodies.active:
        data.update({f"b_{k}": getattr(sim.bodies, k).to_numpy() for k in _BODY_FIELDS})
    data["grid_x_ref"] = sim.grid.x_ref.to_numpy()
    data["grid_shape"] = np.asarray(sim.grid.shape)
    s = sim.stats
    data.update(
        t=np.float64(sim.t),
        steps=np.int64(sim.steps),
        dt=np.float64(sim.dt),
        stats=np.asarray(dataclasses.astuple(s), dtype=np.float64),
        **{k: np.asarray(v) for k, v in extra.items()},
    )
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        np.savez(fh, **data)
    os.replace(tmp, path)


def load(sim: Simulation, path: Path) -> dict[str, Any]:
    """Restore a checkpoint into ``sim``; returns the extra values saved with it."""
    with np.load(path) as data:
        if data["ps_x"].shape != sim.ps.x.shape + (sim.dim,):
            raise ValueError(f"{path}: checkpoint does not match this scene's particle count")
        for k in _PARTICLE_FIELDS:
            getattr(sim.ps, k).from_numpy(data[f"ps_{k}"])
        if sim.bodies.active:
            for k in _BODY_FIELDS:
                getattr(sim.bodies, k).from_numpy(data[f"b_{k}"])
        # the saved order is sorted by the writer's cells: the lists are restored only
        # into the same cells (not, say, from the API with another neighbour skin)
        same_cells = "grid_shape" not in data.files or tuple(data["grid_shape"]) == sim.grid.shape
        if "grid_x_ref" in data.files and same_cells:
            sim.grid.x_ref.from_numpy(data["grid_x_ref"])
            sim.grid.rebuild_at_reference()
        else:  # written before the neighbour lists, or for other cells: rebuild them
            sim.state_changed()
        sim.t = float(data["t"])
        sim.steps = int(data["steps"])
        sim.dt = float(data["dt"])
        sim.stats = stats_from(data["stats"])
        known = {"t", "steps", "dt", "stats"}
        return {
            k: data[k].item()
            for k in data.files
            if k not in known and not k.startswith(("ps_", "b_", "grid_"))
        }
