"""Velocity Verlet (paper, section 2.3) as its steps, and the domain's walls.

    1. half kick   v += a dt/2
    2. drift       x += v dt          then reflecting / periodic faces
    3. forces      a(x, v)            (done by the fluid and body models; with the
                                       continuity equation rho drifts like x first:
                                       rho += dt drho(x, v), see fluid.update_density)
    4. half kick   v += a dt/2

Reflecting faces follow the paper: a particle that leaves the field has its normal
velocity reversed and is mirrored back inside. Periodic faces wrap the position.
"""

import taichi as ti

from .particles import FLUID, Particles
from .schema import WALL_NAMES, Scene


@ti.data_oriented
class Integrator:
    """Kick and drift kernels for the fluid particles."""

    def __init__(self, scene: Scene, ps: Particles) -> None:
        self.ps, self.dim = ps, scene.dim
        dom = scene.domain
        self.lower, self.upper = tuple(dom.lower), tuple(dom.upper)
        self.modes = tuple(getattr(dom.walls, WALL_NAMES[i]) for i in range(2 * self.dim))

    @ti.func
    def kick(self, dt, damp):
        """v = (v + a dt) * damp (a half kick when called with dt/2; damp = 1 normally)."""
        ps = self.ps
        for i in range(ps.n):
            if ps.kind[i] == FLUID:
                ps.v[i] = (ps.v[i] + ps.a[i] * dt) * damp

    @ti.func
    def kick_drift(self, dt):
        """Steps 1 and 2: half kick, drift, then the domain faces."""
        ps = self.ps
        for i in range(ps.n):
            if ps.kind[i] == FLUID:
                v = ps.v[i] + ps.a[i] * (0.5 * dt)
                x = ps.x[i] + v * dt
                for a in ti.static(range(self.dim)):
                    lo, hi = self.lower[a], self.upper[a]
                    if ti.static(self.modes[2 * a] == "periodic"):
                        x[a] = lo + (x[a] - lo) % (hi - lo)
                    else:
                        if ti.static(self.modes[2 * a] == "reflect"):
                            if x[a] < lo:
                                x[a] = 2.0 * lo - x[a]
                                v[a] = ti.abs(v[a])
                        if ti.static(self.modes[2 * a + 1] == "reflect"):
                            if x[a] > hi:
                                x[a] = 2.0 * hi - x[a]
                                v[a] = -ti.abs(v[a])
                ps.x[i] = x
                ps.v[i] = v
