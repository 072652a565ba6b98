"""The transport velocity (Adami, Hu & Adams 2013, J. Comput. Phys. 241, 292).

Fluid particles drift with u~ = u + (dt/2) a_b, where a_b = -sum_j m_j p_b (1/rho_i^2
+ 1/rho_j^2) grad W_ij is the acceleration a background pressure p_b = rho0 c0^2
(their p0) would give them (their eq. 13, in the symmetric form of the pressure
term, which is theirs for equal masses). It pushes particles from where the kernel
sum is high to where it is low, so they stay evenly spaced under shear; the momentum
equation never sees it. Their eq. 14's extra stress rho u (u~ - u), of the order of
the velocity times this shift, is left out (docs/physics.md, section 2).

A scene with metaballs may not ask for it: their boundary particles do not complete
the kernel sum as the walls' layers do, and a_b's normal part beside them, p_b times
that deficit, drove the eel's fluid into the body (14 m/s in 0.5 s); dropped within
the kernel's reach (commit a9bfd02), it crowded particles at the reach and passed Ma
0.4 at L/dx = 100.
"""

import taichi as ti

from ..config.derived import Derived
from ..config.schema import Scene
from .kernels import Kernel
from .neighbours import Grid
from .particles import Particles


@ti.data_oriented
class TransportVelocity:
    """a_b for every fluid particle, by pid (``a``), when the scene asks for it."""

    def __init__(self, scene: Scene, der: Derived, ps: Particles, grid: Grid, kernel: Kernel):
        self.ps, self.grid, self.kernel, self.dim = ps, grid, kernel, der.dim
        self.enabled = scene.sph.transport_velocity
        self.m0 = der.mass
        self.pb = der.rho0 * der.c0 * der.c0  # Pa
        self.a = ti.Vector.field(der.dim, ti.f32, ps.n if self.enabled else 1)

    @ti.func
    def _task(self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()):
        mj = self.m0
        if ti.static(not fluid_j):
            mj = self.ps.mass[j]
        rho_i, rho_j = self.ps.rho[i], nb["rho"]
        coef = 1.0 / (rho_i * rho_i) + 1.0 / (rho_j * rho_j)
        acc -= self.pb * coef * mj * self.kernel.grad(rij, r)

    @ti.func
    def accelerate(self):
        """a_b of each fluid particle at the current positions and densities, over its
        fluid and wall neighbours (config/checks.py keeps metaballs out)."""
        ps = self.ps
        for i in range(ps.n_fluid):  # the fluid's range (Particles)
            a = ti.Vector.zero(ti.f32, self.dim)
            self.grid.for_each_neighbour(i, self._task, a, ("rho",))
            self.a[ps.pid[i]] = a
