"""The transport velocity (Adami, Hu & Adams 2013, J. Comput. Phys. 241, 292).

Fluid particles drift with u~ = u + (dt/2) a_b, where a_b = -sum_j m_j p_b (1/rho_i^2
+ 1/rho_j^2) grad W_ij is the acceleration a background pressure p_b = rho0 c0^2
(their p0) would give them (their eq. 13, in the symmetric form of the pressure
term, which is theirs for equal masses). It pushes particles from where the kernel
sum is high to where it is low, so they stay evenly spaced under shear; the momentum
equation never sees it. Their eq. 14's extra stress rho u (u~ - u), of the order of
the velocity times this shift, is left out (docs/physics.md, section 2).
"""

import taichi as ti

from ..config.derived import Derived
from ..config.schema import Scene
from .kernels import Kernel
from .neighbours import Grid
from .particles import BODY, FLUID, Particles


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
        # acc[:dim] sums a_b, acc[dim:] the boundary particles' m_b grad W, the body's
        # direction. A boundary particle mirrors rho_i, as in the pressure term
        rho_i, rho_j, mj = self.ps.rho[i], nb["rho"], self.m0
        body = False
        if ti.static(not fluid_j):
            body = self.ps.kind[j] == BODY
            rho_j = ti.select(body, rho_i, rho_j)
            mj = self.ps.mass[j]
        coef = 1.0 / (rho_i * rho_i) + 1.0 / (rho_j * rho_j)
        mgw = mj * self.kernel.grad(rij, r)
        for d in ti.static(range(self.dim)):
            acc[d] -= self.pb * coef * mgw[d]
            if ti.static(not fluid_j):
                acc[self.dim + d] += ti.select(body, mgw[d], 0.0)

    @ti.func
    def accelerate(self):
        """a_b of each fluid particle at the current positions and densities.

        Within the kernel's reach of a metaball, a_b's part normal to the body is
        dropped. The boundary particles do not complete the kernel sum as the walls'
        layers do, and that normal part, p_b times their deficit, drives the fluid into
        the body far beyond any pressure the flow can raise: the eel's fluid reached 14
        m/s in 0.5 s with it, and blew up as well with it faded out over the reach
        (docs/physics.md, section 2)."""
        ps = self.ps
        for i in range(ps.n):
            if ps.kind[i] == FLUID:
                acc = ti.Vector.zero(ti.f32, 2 * self.dim)
                self.grid.for_each_neighbour(i, self._task, acc, ("rho",))
                a = ti.Vector([acc[d] for d in ti.static(range(self.dim))])
                g = ti.Vector([acc[self.dim + d] for d in ti.static(range(self.dim))])
                g2 = g.norm_sqr()
                if g2 > 0.0:
                    a -= a.dot(g) / g2 * g
                self.a[ps.pid[i]] = a
