"""Validation probes written beside a run's data.

- ``dam_break``: the surge front and the water height at the left wall, every output
  interval, in physical and Martin & Moyce (1952) units: Z = x/a, T = t sqrt(2g/a),
  H = h/(2a), tau = t sqrt(g/a); plotted against the published data.
- ``hydrostatic``: the final pressure profile against depth beside rho0 g (H - y).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config.schema import Scene
from ..data import martin_moyce, read_csv
from ..setup.kinds import FLUID
from .writers import CsvLog

DAM_COLUMNS = ("t", "front_x", "height", "T", "Z", "tau", "H")
HYDRO_COLUMNS = ("y", "depth", "p_sph", "p_exact", "count")
FLOOR_LAYERS = 3.0  # the front is the furthest fluid particle within 3 dx of the floor


def column_width(scene: Scene) -> float:
    """The dam-break column width a: the first fluid block's extent along x, m."""
    block = scene.fluid.blocks[0]
    return block.upper[0] - block.lower[0]


def gravity_magnitude(scene: Scene) -> float:
    return float(np.linalg.norm(scene.sph.gravity))


class DamBreakProbe:
    """Samples the front and the wall height; writes ``dam_break.csv`` row by row."""

    def __init__(self, scene: Scene, run_dir: Path, append: bool) -> None:
        self.scene, self.a, self.g = scene, column_width(scene), gravity_magnitude(scene)
        self.x0 = scene.fluid.blocks[0].lower[0]
        self.y0 = scene.domain.lower[1]
        self.dx = scene.fluid.spacing
        self.log = CsvLog(run_dir / "dam_break.csv", DAM_COLUMNS, append=append)

    def sample(self, t: float, x: np.ndarray, kind: np.ndarray) -> None:
        fl = x[kind == FLUID]
        floor = fl[fl[:, 1] < self.y0 + FLOOR_LAYERS * self.dx]
        front = float(floor[:, 0].max() - self.x0) if len(floor) else 0.0
        wall = fl[fl[:, 0] < self.x0 + FLOOR_LAYERS * self.dx]
        height = float(wall[:, 1].max() - self.y0 + 0.5 * self.dx) if len(wall) else 0.0
        front += 0.5 * self.dx  # particle centre to the fluid's edge
        a, g = self.a, self.g
        self.log.write(
            [
                t,
                front,
                height,
                t * np.sqrt(2 * g / a),
                front / a,
                t * np.sqrt(g / a),
                height / (2 * a),
            ]
        )

    def close(self) -> None:
        self.log.close()


def front_error(run_csv: Path, t_max: float = 2.5) -> dict[str, float]:
    """Front error against Martin & Moyce for T <= t_max: the simulated Z interpolated
    at each measured T. Returns mean and max |dZ| and the mean signed dZ."""
    sim = read_csv(run_csv)
    ref = martin_moyce()
    ref = ref[(ref[:, 0] > 0) & (ref[:, 0] <= t_max + 1e-9) & (ref[:, 0] <= sim["T"].max())]
    z = np.interp(ref[:, 0], sim["T"], sim["Z"])
    dz = z - ref[:, 1]
    return {
        "mean_abs_dZ": float(np.mean(np.abs(dz))),
        "max_abs_dZ": float(np.max(np.abs(dz))),
        "mean_dZ": float(np.mean(dz)),
        "points": int(len(dz)),
    }


def hydrostatic_profile(
    scene: Scene, x: np.ndarray, p: np.ndarray, kind: np.ndarray, rho0: float
) -> np.ndarray:
    """Pressure binned by height (one bin per particle row) beside rho0 g (H - y)."""
    fl = kind == FLUID
    y, pf = x[fl, 1], p[fl]
    dx = scene.fluid.spacing
    top = scene.fluid.blocks[0].upper[1] if not scene.fluid.fill_domain else scene.domain.upper[1]
    g = gravity_magnitude(scene)
    edges = np.arange(scene.domain.lower[1], top + dx, dx)
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (y >= lo) & (y < hi)
        if sel.any():
            yc = float(np.mean(y[sel]))
            rows.append(
                [yc, top - yc, float(np.mean(pf[sel])), rho0 * g * (top - yc), int(sel.sum())]
            )
    return np.asarray(rows)


def analyse(run_dir: Path, scene: Scene, sim) -> None:
    """Write the end-of-run validation files for ``scene.run.analysis``."""
    if scene.run.analysis == "hydrostatic":
        prof = hydrostatic_profile(
            scene, sim.positions(), sim.pressures(), sim.kinds(), sim.der.rho0
        )
        log = CsvLog(run_dir / "hydrostatic.csv", HYDRO_COLUMNS)
        for row in prof:
            log.write([*row[:4], int(row[4])])
        log.close()
