"""Particle export in formats other tools read (ASCII PLY for ParaView)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..physics.model import Simulation


def write_ply(path: Path, sim: Simulation) -> None:
    """Write every particle as a PLY vertex with velocity, density, pressure and kind."""
    x, v = sim.positions(), sim.velocities()
    rho, p, kind = sim.densities(), sim.pressures(), sim.kinds()
    n, dim = x.shape
    xyz = np.zeros((n, 3))
    xyz[:, :dim] = x
    vel = np.zeros((n, 3))
    vel[:, :dim] = v
    header = [
        "ply",
        "format ascii 1.0",
        f"comment snake_taichi t={sim.t!r}",
        f"element vertex {n}",
        *[f"property float {c}" for c in ("x", "y", "z", "vx", "vy", "vz", "rho", "p")],
        "property int kind",
        "end_header",
    ]
    table = np.column_stack([xyz, vel, rho, p, kind])
    with path.open("w") as fh:
        fh.write("\n".join(header) + "\n")
        np.savetxt(fh, table, fmt=["%.7g"] * 8 + ["%d"])
