"""Particle export in formats other tools read: ASCII PLY, and ParaView's .vtu/.pvd."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..physics.model import Simulation


def check_vtu_export() -> None:
    """``--export-vtu`` needs pyevtk (the optional extra ``3d``): one line, exit 2."""
    try:
        import pyevtk  # noqa: F401
    except ImportError:
        raise ConfigError(
            "--export-vtu",
            "(extra)",
            "pyevtk is not installed; allowed: pip install 'snake_taichi[3d]' (make installs it)",
        ) from None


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


class VtuSeries:
    """ParaView files every K steps (``--export-vtu K``, through pyevtk): the particles
    with their fields in ``vtu/particles_<step>.vtu`` and the body's surface in
    ``vtu/body_<step>.vtu`` (curves in 2D, triangles in 3D; with scikit-image), each
    series listed with its times in ``particles.pvd`` / ``body.pvd``, rewritten after
    every file so that a run cut short opens too."""

    def __init__(self, run_dir: Path) -> None:
        check_vtu_export()
        self.dir = run_dir
        (run_dir / "vtu").mkdir(exist_ok=True)
        self.series: dict[str, list[tuple[float, str]]] = {"particles": [], "body": []}

    def write(self, sim: Simulation) -> None:
        """Export ``sim`` now."""
        from pyevtk.hl import pointsToVTK

        x, v, dim = sim.positions(), sim.velocities(), sim.dim
        xyz = [np.ascontiguousarray(x[:, a], dtype=np.float64) for a in range(dim)]
        vel = [np.ascontiguousarray(v[:, a], dtype=np.float64) for a in range(dim)]
        if dim == 2:
            xyz.append(np.zeros(len(x)))
            vel.append(np.zeros(len(x)))
        data = {
            "velocity": tuple(vel),
            "speed": np.sqrt(sum(c * c for c in vel)),
            "density": sim.densities().astype(np.float64),
            "pressure": sim.pressures().astype(np.float64),
            "kind": sim.kinds().astype(np.int32),
        }
        if dim == 2:
            data["vorticity"] = sim.vorticity().astype(np.float64)
        name = f"particles_{sim.steps:08d}"
        pointsToVTK(str(self.dir / "vtu" / name), *xyz, data=data)
        self._add("particles", sim.t, f"vtu/{name}.vtu")
        balls = sim.metaballs()
        if len(balls["X"]) and _have_skimage():
            name = f"body_{sim.steps:08d}"
            write_surface(self.dir / "vtu" / name, balls, 0.25 * float(balls["R"].min()))
            self._add("body", sim.t, f"vtu/{name}.vtu")

    def _add(self, series: str, t: float, file: str) -> None:
        self.series[series].append((t, file))
        rows = "".join(
            f'    <DataSet timestep="{time!r}" group="" part="0" file="{f}"/>\n'
            for time, f in self.series[series]
        )
        text = (
            '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
            f"  <Collection>\n{rows}  </Collection>\n</VTKFile>\n"
        )
        tmp = self.dir / f"{series}.pvd.tmp"
        tmp.write_text(text)
        tmp.replace(self.dir / f"{series}.pvd")


def _have_skimage() -> bool:
    try:
        import skimage  # noqa: F401
    except ImportError:
        return False
    return True


def write_surface(path: Path, balls: dict[str, np.ndarray], spacing: float) -> None:
    """The metaballs' surface (:func:`snake_taichi.render.surface.body_surface`) as an
    unstructured grid: closed polylines in 2D, triangles in 3D."""
    from pyevtk.hl import unstructuredGridToVTK
    from pyevtk.vtk import VtkPolyLine, VtkTriangle

    from ..render.surface import body_surface

    surface = body_surface(balls["X"], balls["R"], spacing)
    if balls["X"].shape[1] == 2:
        points = np.concatenate(surface) if surface else np.zeros((0, 2))
        points = np.column_stack([points, np.zeros(len(points))])
        sizes = np.array([len(c) for c in surface], dtype=np.int64)
        connectivity = np.arange(len(points), dtype=np.int64)
        cell_type = VtkPolyLine.tid
    else:
        points, faces = surface
        sizes = np.full(len(faces), 3, dtype=np.int64)
        connectivity = faces.astype(np.int64).ravel()
        cell_type = VtkTriangle.tid
    xyz = [np.ascontiguousarray(points[:, a], dtype=np.float64) for a in range(3)]
    offsets = np.cumsum(sizes).astype(np.int64)
    types = np.full(len(sizes), cell_type, dtype=np.uint8)
    unstructuredGridToVTK(str(path), *xyz, connectivity, offsets, types)
