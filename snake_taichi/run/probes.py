"""``probes.csv``: the fluid at each ``[[probes]]`` point every ``run.output_interval``.

A fixed probe stays at ``at``. A body probe sits at ``offset`` in its chain's head
frame: from the head metaball's centre, ``offset[0]`` along the head direction (from
the second metaball's centre to the head's; the body's ``direction`` for a single
metaball) and ``offset[1]`` to its left. The values are Shepard-normalised SPH
interpolations (:mod:`snake_taichi.physics.sampling`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config.schema import Scene
from .writers import CsvLog

FILENAME = "probes.csv"


def probe_columns(dim: int) -> list[str]:
    """t, probe, the position, p, rho, the velocity."""
    axes = "xyz"[:dim]
    return ["t", "probe", *axes, "p", "rho", *(f"v{a}" for a in axes)]


def probe_points(scene: Scene, balls: dict[str, np.ndarray], starts: list[int]) -> np.ndarray:
    """(P, dim) positions of the scene's probes now; ``starts``: each chain's first
    metaball index in ``balls``."""
    points = np.zeros((len(scene.probes), scene.dim))
    for i, probe in enumerate(scene.probes):
        if probe.body < 0:
            points[i] = probe.at
            continue
        k = starts[probe.body]
        head = balls["X"][k]
        if scene.bodies[probe.body].count > 1:
            axis = head - balls["X"][k + 1]
        else:
            axis = np.asarray(scene.bodies[probe.body].direction, dtype=np.float64)
        e1 = axis / np.linalg.norm(axis)
        e2 = np.array([-e1[1], e1[0]])
        points[i] = head + probe.offset[0] * e1 + probe.offset[1] * e2
    return points


class ProbeLog:
    """Writes one row per probe at each output."""

    def __init__(self, scene: Scene, run_dir: Path, starts: list[int], append: bool = False):
        self.scene, self.starts = scene, starts
        self.log = CsvLog(run_dir / FILENAME, probe_columns(scene.dim), append=append)

    def sample(self, sim, balls: dict[str, np.ndarray]) -> None:
        """Sample the simulation ``sim`` (its metaballs ``balls``) at every probe."""
        points = probe_points(self.scene, balls, self.starts)
        got = sim.sample(points)
        for i, x in enumerate(points):
            self.log.write([sim.t, i, *x, got["p"][i], got["rho"][i], *got["v"][i]])

    def close(self) -> None:
        self.log.close()
